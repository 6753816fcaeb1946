//! Progress of a long run: a bar on a terminal (simulated time, step, steps/s, ETA), plain lines
//! every few seconds otherwise (or when `CI` is set), nothing when quiet.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

pub struct Progress {
    bar: Option<ProgressBar>,
    plain: bool,
    started: Instant,
    last_line: Instant,
    label: String,
}

impl Progress {
    /// `quiet` suppresses all output (tests, benchmarks).
    pub fn new(label: &str, quiet: bool) -> Self {
        let terminal = std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
        let bar = (!quiet && terminal).then(|| {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] {msg} ETA {eta}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            bar.set_prefix(label.to_string());
            bar
        });
        Progress {
            plain: !quiet && !terminal,
            bar,
            started: Instant::now(),
            last_line: Instant::now(),
            label: label.to_string(),
        }
    }

    /// Reports simulated time `t` of `t_end` after `steps` steps.
    pub fn update(&mut self, t: f64, t_end: f64, steps: u64) {
        let elapsed = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = steps as f64 / elapsed;
        let msg = format!("t = {t:.4} / {t_end} s, step {steps}, {rate:.0} steps/s");
        if let Some(bar) = &self.bar {
            bar.set_position((1000.0 * t / t_end).round() as u64);
            bar.set_message(msg);
        } else if self.plain && self.last_line.elapsed().as_secs_f64() > 5.0 {
            self.last_line = Instant::now();
            let eta = if t > 0.0 {
                elapsed * (t_end - t) / t
            } else {
                0.0
            };
            eprintln!("{}: {msg}, ETA {eta:.0} s", self.label);
        }
    }

    /// A log line that does not break the bar.
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None if self.plain => eprintln!("{line}"),
            None => {}
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
