//! Checkpoint and resume (`geosph run --checkpoint-every`, `geosph resume`): a run interrupted
//! mid-run and resumed gives the uninterrupted run's frames, probes and summary bit for bit
//! (wall-clock fields aside), for a soil, a water and a coupled case; a damaged checkpoint, one
//! of another format, or one whose case changed is refused with exit 2.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Every output file under `dir` but the summary and the checkpoint, with its bytes.
fn outputs(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let rel = path.strip_prefix(root).unwrap().to_path_buf();
            if path.is_dir() {
                if rel != Path::new("checkpoint") {
                    walk(root, &path, out);
                }
            } else if rel != Path::new("summary.json") {
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// `summary.json` without its wall-clock fields.
fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let map = value.as_object_mut().unwrap();
    for key in [
        "wall_time_s",
        "stage_wall_time_s",
        "soil_stage_detail_s",
        "fluid_stage_detail_s",
    ] {
        map.remove(key);
    }
    value
}

/// The frames at t = 0 (index 00000).
fn first_frames(dir: &Path) -> Vec<PathBuf> {
    (outputs(dir).into_keys())
        .filter(|p| p.to_string_lossy().contains("_00000.vtu"))
        .collect()
}

/// The time of the last line of the first probe file.
fn last_probe_time(dir: &Path) -> f64 {
    let probes = std::fs::read_dir(dir.join("probes")).unwrap();
    let first = probes.map(|e| e.unwrap().path()).min().unwrap();
    let text = std::fs::read_to_string(first).unwrap();
    let last = text.lines().last().unwrap();
    last.split(',').next().unwrap().parse().unwrap()
}

fn run_args(case: &str, out: &Path, sets: &[&str], every: &str) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_geosph"));
    cmd.args(["run", case, "--quiet", "--checkpoint-every", every, "--out"])
        .arg(out);
    for s in sets {
        cmd.args(["--set", s]);
    }
    cmd
}

/// Runs `case` uninterrupted and again cut off after step `abort_at` (the test hook exits as
/// if killed), resumes the second, and compares the two.
fn resumed_run_matches_the_uninterrupted_one(
    case: &str,
    sets: &[&str],
    every: &str,
    abort_at: u64,
) {
    let dir = common::temp_dir(&format!(
        "checkpoint-{}",
        Path::new(case).file_stem().unwrap().to_string_lossy()
    ));
    let (whole, cut) = (dir.join("whole"), dir.join("cut"));
    assert!(run_args(case, &whole, sets, every)
        .status()
        .unwrap()
        .success());
    let status = (run_args(case, &cut, sets, every))
        .env(geosph::run::ABORT_AT_STEP, abort_at.to_string())
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(9), "{case}: the run was not cut off");
    assert!(
        !cut.join("summary.json").exists(),
        "{case}: cut off before its end"
    );
    // probe lines past the checkpoint are on disk: the resume must cut them back
    let at = geosph::run::checkpoint_time(&cut).unwrap();
    assert!(
        last_probe_time(&cut) > at,
        "{case}: no probe line past the checkpoint at {at} s"
    );
    // the first frames are not written again: the resume starts from the checkpoint
    let first = first_frames(&cut);
    first
        .iter()
        .for_each(|f| std::fs::remove_file(cut.join(f)).unwrap());
    common::geosph(&["resume", cut.to_str().unwrap(), "--quiet"]);
    assert!(
        first.iter().all(|f| !cut.join(f).exists()),
        "{case}: frames rewritten"
    );
    let mut a = outputs(&whole);
    first.iter().for_each(|f| assert!(a.remove(f).is_some()));
    let b = outputs(&cut);
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{case}: the files differ"
    );
    for (path, bytes) in &a {
        assert!(
            bytes == &b[path],
            "{case}: {} differs after the resume",
            path.display()
        );
    }
    assert_eq!(summary(&whole), summary(&cut), "{case}: summaries differ");
    let steps = summary(&whole)["steps"].as_u64().unwrap();
    assert!(
        steps > abort_at,
        "{case}: cut at step {abort_at} of {steps}"
    );
}

#[test]
fn a_soil_run_resumes_bit_for_bit() {
    resumed_run_matches_the_uninterrupted_one(
        "cases/bui2008_collapse.toml",
        &["time.end=0.05", "time.output_interval=0.01"],
        "0.02",
        1500,
    );
}

#[test]
fn a_water_run_resumes_bit_for_bit() {
    resumed_run_matches_the_uninterrupted_one(
        "cases/dam_break_1x2.toml",
        &["time.end=0.3", "time.output_interval=0.05"],
        "0.07",
        50,
    );
}

/// The coupled case: sand free to move under water, with its pore-pressure probe.
#[test]
fn a_coupled_run_resumes_bit_for_bit() {
    resumed_run_matches_the_uninterrupted_one(
        "cases/submerged_layer.toml",
        &["time.end=0.06", "time.output_interval=0.02"],
        "0.015",
        800,
    );
}

/// A checkpoint of `cases/bui2008_collapse.toml` copied into a folder of its own, its case
/// beside it, and the checkpoint's path.
fn checkpointed_copy(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = common::temp_dir(name);
    let case = dir.join("collapse.toml");
    std::fs::copy("cases/bui2008_collapse.toml", &case).unwrap();
    let out = dir.join("out");
    let sets = ["time.end=0.01", "time.output_interval=0.005"];
    assert!(run_args(case.to_str().unwrap(), &out, &sets, "0.004")
        .status()
        .unwrap()
        .success());
    let state = geosph::run::checkpoint_path(&out);
    assert!(state.exists());
    (case, out, state)
}

fn refused(out: &Path, expect: &str) {
    let o = Command::new(env!("CARGO_BIN_EXE_geosph"))
        .args(["resume", out.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(expect), "expected {expect:?} in {err}");
}

#[test]
fn a_damaged_foreign_or_stale_checkpoint_is_refused() {
    let (case, out, state) = checkpointed_copy("checkpoint-refused");
    let good = std::fs::read(&state).unwrap();
    let mut damaged = good.clone();
    let k = damaged.len() / 2;
    damaged[k] ^= 0x10;
    std::fs::write(&state, &damaged).unwrap();
    refused(&out, "damaged");
    let mut foreign = good.clone();
    foreign[8] = foreign[8].wrapping_add(1); // the format number, after the magic
    std::fs::write(&state, &foreign).unwrap();
    refused(&out, "format");
    std::fs::write(&state, &good).unwrap();
    let text = std::fs::read_to_string(&case).unwrap();
    std::fs::write(&case, text.replace("[time]", "[time]\nmax_steps = 1000000")).unwrap();
    refused(&out, "changed since the checkpoint");
    std::fs::remove_file(&state).unwrap();
    refused(&out, "cannot read the checkpoint");
}

/// Killed by SIGKILL after its first checkpoint, a run resumes from it to the end with the
/// uninterrupted run's frames, probes and summary.
#[test]
fn a_run_killed_by_sigkill_resumes_from_its_checkpoint() {
    let dir = common::temp_dir("checkpoint-killed");
    let (whole, cut) = (dir.join("whole"), dir.join("cut"));
    let case = "cases/dam_break_1x2.toml";
    let sets = ["time.end=0.6", "time.output_interval=0.05"];
    assert!(run_args(case, &whole, &sets, "0.1")
        .status()
        .unwrap()
        .success());
    let mut child = run_args(case, &cut, &sets, "0.1").spawn().unwrap();
    let state = geosph::run::checkpoint_path(&cut);
    let started = std::time::Instant::now();
    while !state.exists() && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !cut.join("summary.json").exists(),
        "the run ended before it was killed"
    );
    common::geosph(&["resume", cut.to_str().unwrap(), "--quiet"]);
    let (a, b) = (outputs(&whole), outputs(&cut));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (path, bytes) in &a {
        assert!(
            bytes == &b[path],
            "{} differs after the resume",
            path.display()
        );
    }
    assert_eq!(summary(&whole), summary(&cut));
}
