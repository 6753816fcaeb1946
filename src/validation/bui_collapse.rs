//! Bui et al. (2008) aluminium-bar collapse: runout, final free surface and failure line
//! against the experiment (validation/data/bui2008_collapse_*.csv; the runout is the toe of the
//! digitised final surface).

use super::figures::{self, Snapshot};
use super::{Check, Paths, Section, ValidationError};
use crate::output::plot::Polyline;
use crate::output::probes::front;
use crate::run::{run_with, RunOptions};
use crate::scene::Scene;
use nalgebra::Vector2;

/// The digitised final surface of the experiment (x, y in m).
pub const FINAL_SURFACE: &str = "bui2008_collapse_final_surface.csv";
/// The simulated runout passes within this fraction of the experiment's.
const RUNOUT_TOLERANCE: f64 = 0.15;

/// The experiment's runout (m): the toe, the furthest point of the digitised final surface
/// ([`FINAL_SURFACE`], good to about ±2 mm).
pub fn experiment_runout(surface: &[(f64, f64)]) -> f64 {
    surface
        .iter()
        .map(|p| p.0)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Height of the deposit surface at `x`: the top of the highest particle within half a
/// spacing of x (its centre plus dx/2), 0 where there is none.
pub fn surface_height(x: &[f64], y: &[f64], at: f64, dx: f64) -> f64 {
    x.iter()
        .zip(y)
        .filter(|(px, _)| (*px - at).abs() <= 0.5 * dx)
        .map(|(_, py)| py + 0.5 * dx)
        .fold(0.0, f64::max)
}

/// The failure line in the initial configuration: at `x`, the lowest initial position of the
/// particles that moved more than `threshold` (None if none moved there).
pub fn failure_line_height(snap: &Snapshot, at: f64, dx: f64, threshold: f64) -> Option<f64> {
    (0..snap.x.len())
        .filter(|&i| (snap.x0[i] - at).abs() <= 0.5 * dx)
        .filter(|&i| {
            ((snap.x[i] - snap.x0[i]).powi(2) + (snap.y[i] - snap.y0[i]).powi(2)).sqrt() > threshold
        })
        .map(|i| snap.y0[i] - 0.5 * dx)
        .reduce(f64::min)
}

fn rms(pairs: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (sum, n) = pairs.fold((0.0, 0usize), |(s, n), (a, b)| (s + (a - b).powi(2), n + 1));
    (sum / n.max(1) as f64).sqrt()
}

pub fn validate(quick: bool, paths: &Paths) -> Result<Section, ValidationError> {
    let run_error = |e: String| ValidationError::run("bui2008_collapse", e);
    let dx = if quick { 0.005 } else { 0.002 };
    let scene = Scene::load(
        &paths.case("bui2008_collapse"),
        &[format!("numerics.spacing={dx}")],
    )
    .map_err(|e| run_error(e.to_string()))?;
    let mut snaps = Vec::new();
    let outcome = run_with(
        scene,
        &RunOptions {
            out_dir: paths.scratch("bui2008_collapse"),
            quiet: false,
            frames: false,
            checkpoint_every: None,
        },
        |sim| snaps.push(Snapshot::of(sim)),
    )
    .map_err(|e| run_error(e.to_string()))?;
    if let Some(b) = &outcome.breakdown {
        return Err(run_error(format!("the run stopped: {b}")));
    }
    let sim = &outcome.simulation;
    let last = snaps
        .last()
        .cloned()
        .ok_or_else(|| run_error("no output".into()))?;
    let surface_table = paths.reference(FINAL_SURFACE)?;
    let failure_table = paths.reference("bui2008_collapse_failure_line.csv")?;
    let (surface, failure) = (surface_table.xy()?, failure_table.xy()?);
    let toe = experiment_runout(&surface);
    let runout = front(&sim.soil.position, &Vector2::new(1.0, 0.0), dx);
    let surface_rms = rms(surface
        .iter()
        .map(|&(x, y)| (surface_height(&last.x, &last.y, x, dx), y)));
    let threshold = 0.005;
    let sim_failure: Vec<(f64, f64)> = failure
        .iter()
        .filter_map(|&(x, _)| failure_line_height(&last, x, dx, threshold).map(|y| (x, y)))
        .collect();
    let failure_rms = rms(failure
        .iter()
        .filter_map(|&(x, y)| failure_line_height(&last, x, dx, threshold).map(|s| (s, y))));
    let dir = paths.figures();
    let mut section = Section {
        name: "bui2008_collapse".into(),
        title: "Bui et al. (2008) aluminium-bar collapse".into(),
        ..Default::default()
    };
    section.text.push(format!(
        "Block 0.20 m × 0.10 m, φ = 19.8°, c = 0, ψ = 0, E = 0.84 MPa, ν = 0.3, ρ = 2650 kg/m³, \
         spacing {dx} m ({} particles), cubic spline h = 1.2 dx, no-slip floor, stress-free start, \
         run to {:.2} s ({} steps, {:.0} s wall). Runout: the furthest particle with at least 3 \
         neighbours within 1.5 dx, plus dx/2. Simulated failure line: the lowest initial position \
         of particles displaced more than {threshold} m.",
        sim.soil.len(),
        sim.time,
        sim.steps,
        outcome.summary.wall_time_s
    ));
    section.checks.push(Check {
        name: "bui2008_collapse runout".into(),
        reference: format!(
            "{toe:.3} m, the toe of the final surface: {}",
            surface_table.cite()
        ),
        metric: "runout (m)".into(),
        value: format!("{runout:.3}"),
        tolerance: format!("±{}%", 100.0 * RUNOUT_TOLERANCE),
        pass: Some((runout - toe).abs() <= RUNOUT_TOLERANCE * toe),
    });
    section.checks.push(Check {
        name: "bui2008_collapse final surface".into(),
        reference: format!(
            "{} digitised points: {}",
            surface.len(),
            surface_table.cite()
        ),
        metric: "RMS height error (m)".into(),
        value: format!("{surface_rms:.4}"),
        tolerance: "—".into(),
        pass: None,
    });
    section.checks.push(Check {
        name: "bui2008_collapse failure line".into(),
        reference: format!(
            "{} digitised points: {}",
            failure.len(),
            failure_table.cite()
        ),
        metric: "RMS height error (m)".into(),
        value: format!(
            "{failure_rms:.4} ({} of {} points)",
            sim_failure.len(),
            failure.len()
        ),
        tolerance: "—".into(),
        pass: None,
    });
    let walls = figures::wall_points(sim);
    for snap in snaps.iter().filter(|s| {
        [0.1, 0.25, 0.5].iter().any(|t| (s.time - t).abs() < 1e-6) || s.time == last.time
    }) {
        section.figures.extend(figures::fields(
            &dir,
            "bui2008_collapse",
            "Bui 2008 collapse",
            snap,
            &walls,
            dx,
        )?);
    }
    let line = |label: &str, pts: &[(f64, f64)], colour, dashed| Polyline {
        label: label.into(),
        points: pts.to_vec(),
        colour,
        dashed,
    };
    section.figures.push(figures::final_over_initial(
        &dir,
        "bui2008_collapse",
        "Bui 2008 collapse",
        &last,
        dx,
        &[
            line("experiment: final surface", &surface, (0, 0, 0), false),
            line("experiment: failure line", &failure, (200, 30, 30), true),
            line("simulated failure line", &sim_failure, (30, 150, 30), true),
        ],
    )?);
    Ok(section)
}
