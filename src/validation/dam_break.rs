//! Dam breaks: the Martin & Moyce (1952) surge front at three spacings (four in a full run),
//! against the experiment without a shift and at a shift fitted per run, and the differences
//! between successive spacings' fronts (their convergence); the Buchner (2002)
//! pressure at P1 on the downstream wall of the Zhou/Buchner tank, with the pressure there and
//! at the foot of the wall against a published SPH solution of the same tank (De Courcy et al.
//! 2024, Comput. Methods Appl. Mech. Eng. 420:116700), a code-to-code check that separates how
//! well the scheme solves the tank from where the experiment's sensor sat.

use super::calibration::Calibration;
use super::{Check, Paths, Section, ValidationError};
use crate::integrate::Simulation;
use crate::output::plot::{Series, SeriesStyle};
use crate::scene::Scene;
use crate::validation::water::{
    self, martin_moyce, wall_pressure, PressureFeatures, ShiftedComparison,
};

/// Base width of the Martin & Moyce column (m).
const A: f64 = 0.05715;

/// The p* drawn in the wall-pressure figures, at P1 and at the foot of the wall: the impact
/// spikes of a single-phase incompressible solution (up to 16 ρgH) would flatten the curves.
const P1_RANGE: (f64, f64) = (-0.5, 1.5);
const FOOT_RANGE: (f64, f64) = (-1.0, 4.0);

/// The metrics of the plateau and the rise of a wall-pressure record.
fn plateau_metric() -> String {
    let (lo, hi) = water::PLATEAU;
    format!("mean p* over t* ∈ [{lo}, {hi}]")
}

fn rise_metric() -> String {
    format!("t* where p* first reaches {}", water::RISE_LEVEL)
}

/// A record with its values clamped into `range`, for drawing.
fn clipped(series: &[(f64, f64)], (lo, hi): (f64, f64)) -> Vec<(f64, f64)> {
    series.iter().map(|&(t, p)| (t, p.clamp(lo, hi))).collect()
}

pub fn validate(quick: bool, paths: &Paths) -> Result<Section, ValidationError> {
    let mut sec = Section {
        name: "dam_break".into(),
        title: "Dam break: Martin & Moyce front, Buchner wall pressure".into(),
        ..Default::default()
    };
    sec.text.push(
        "Martin & Moyce: T = t√(2g/a), Z = x_front/a. Each run's front is compared with the \
         experiment twice: at ΔT = 0 (released at the experiment's T = 0), and at the shift \
         ΔT ∈ [0, 0.3] fitted afresh to that run, the simulation at T − ΔT against the \
         experiment at T for the ΔT that minimises the squared error (the experiment's release \
         was not instantaneous). A shift fitted to each run takes up part of whatever changes \
         with the spacing, so the convergence below is judged at ΔT = 0. No release delay fixed \
         in advance is used: a search of stored public pages, documentation, code and issue \
         threads (Martin & Moyce release delay, gate or diaphragm removal time, time shift or \
         time origin of comparisons with their surge front) found no paper, equation or table \
         giving one; the only fixed shift found, the time correction of the post-processing \
         script of the Lethe dam-break example, names no source. Front: the furthest water \
         particle with at least 3 neighbours within 1.5 dx, plus dx/2. Density: the worst \
         interior particle over the run (interior: no particle within 2h on the free surface by \
         the position divergence ∇·r alone, so an expanded particle stays in the metric), at \
         the positions each step works from, after the position-based density constraint \
         (tolerance 0.005); its 99.9th percentile over every interior particle at every step; \
         the share of particle-steps put on the surface by the density criterion alone; before \
         the constraint, the worst the last step left, counting also the free-surface band's \
         excess over ρ0. CG: iterations per pressure solve, solves that stopped at the \
         iteration limit, and the largest true relative residual ‖b − Ap‖/‖b‖."
            .into(),
    );
    let calibration = Calibration::read(paths)?;
    let (mm_tuning, tank_tuning) = (
        calibration.label("dam_break_martin_moyce"),
        calibration.label("dam_break_tank"),
    );
    sec.text.push(format!(
        "Constants chosen by a case's error (`validation/data/calibration.csv`); a check on a \
         case named here is calibration, not validation, and its name says so:\n\n{}",
        calibration.markdown()
    ));
    martin_moyce_runs(quick, paths, &mut sec, &mm_tuning)?;

    // Buchner (2002) P1
    let p1_table = paths.reference("buchner_2002_pressure_p1.csv")?;
    let p1 = p1_table.xy()?;
    let dx = if quick { 0.02 } else { 0.01 };
    let scene = Scene::load(
        &paths.case("dam_break_tank"),
        &[format!("numerics.spacing={dx}")],
    )
    .map_err(|e| ValidationError::run("dam_break_tank", e))?;
    let sim = Simulation::new(scene).map_err(|e| ValidationError::run("dam_break_tank", e))?;
    // P1, and the bottom of the wall, where De Courcy et al. (2024) put their first sensor
    let (y_p1, y_low) = (0.160, 0.006);
    let w = wall_pressure(sim, 0.6, &[[3.22, y_p1], [3.22, y_low]], 0.002, &p1);
    let low = &w.further[0];
    let (f, e) = (w.features, w.reference_features);
    // a feature the record does not reach (the run stopped first) fails, and says so
    let unreached = match &w.stopped {
        Some((t, b)) => format!("not reached: the run stopped at t* = {t:.2} ({b})"),
        None => "not reached".to_string(),
    };
    let reached = |feature: f64, value: String| {
        if feature.is_finite() {
            value
        } else {
            unreached.clone()
        }
    };
    if let Some((t, b)) = &w.stopped {
        sec.checks.push(Check {
            name: format!("Buchner tank run, dx = {dx} m ({tank_tuning})"),
            reference: "—".into(),
            metric: "reaches its end, t* = 6.9".into(),
            value: format!("stopped at t* = {t:.2}: {b}"),
            tolerance: "—".into(),
            pass: Some(false),
        });
    }
    sec.checks.push(Check {
        name: format!("Buchner P1 rise time, dx = {dx} m ({tank_tuning})"),
        reference: p1_table.cite(),
        metric: rise_metric(),
        value: reached(
            f.rise_time,
            format!("{:.2} (experiment {:.2})", f.rise_time, e.rise_time),
        ),
        tolerance: "±0.10".into(),
        pass: Some((f.rise_time - e.rise_time).abs() <= 0.10),
    });
    sec.checks.push(Check {
        name: format!("Buchner P1 plateau, dx = {dx} m ({tank_tuning})"),
        reference: p1_table.cite(),
        metric: plateau_metric(),
        value: reached(
            f.plateau,
            format!("{:.3} (experiment {:.3})", f.plateau, e.plateau),
        ),
        tolerance: "±10%".into(),
        pass: Some((f.plateau - e.plateau).abs() <= 0.10 * e.plateau),
    });
    sec.checks.push(Check {
        name: format!("Buchner P1 second peak, dx = {dx} m ({tank_tuning})"),
        reference: p1_table.cite(),
        metric: format!(
            "largest p* over t* ∈ [{}, {}] (at t*)",
            water::SECOND_PEAK.0,
            water::SECOND_PEAK.1
        ),
        value: format!(
            "{}; RMS of p* over the record {:.3}",
            reached(
                f.second_peak.1,
                format!(
                    "{:.2} at {:.2} (experiment {:.2} at {:.2})",
                    f.second_peak.1, f.second_peak.0, e.second_peak.1, e.second_peak.0
                )
            ),
            w.rms
        ),
        tolerance: "—".into(),
        pass: None,
    });
    // code-to-code: the same tank simulated by De Courcy et al. (2024) at H/dx = 400
    let peer = |y: &str| paths.reference(&format!("decourcy_2024_wall_pressure_y{y}.csv"));
    let (peer_p1_table, peer_low_table) = (peer("0p160")?, peer("0p006")?);
    let (peer_p1, peer_low) = (peer_p1_table.xy()?, peer_low_table.xy()?);
    let compared = [
        (y_p1, &w.pressure, &peer_p1_table, &peer_p1),
        (y_low, low, &peer_low_table, &peer_low),
    ];
    for (y, ours, table, theirs) in compared {
        let (f, e) = (PressureFeatures::of(ours), PressureFeatures::of(theirs));
        sec.checks.push(Check {
            name: format!("wall pressure {y:.3} m above the floor, dx = {dx} m ({tank_tuning})"),
            reference: table.cite(),
            metric: format!("{}; {}", plateau_metric(), rise_metric()),
            value: reached(
                f.plateau,
                format!(
                    "{:.3} (De Courcy {:.3}); {:.2} ({:.2})",
                    f.plateau, e.plateau, f.rise_time, e.rise_time
                ),
            ),
            tolerance: "—".into(),
            pass: None,
        });
    }
    let label = match &w.stopped {
        Some((t, _)) => format!("geosph, dx = {dx} m (stopped at t* = {t:.2})"),
        None => format!("geosph, dx = {dx} m"),
    };
    sec.text.push(
        "Buchner tank: the pressure is the Shepard average of the water pressure at a point on \
         the wall face. De Courcy et al. (2024) simulated the same tank at H/dx = 400 and \
         averaged over 8.4 mm sensors centred 0.160 m and 0.006 m above the floor (digitised \
         by TrixiParticles.jl): the rows against them compare two solutions of the same \
         equations, where the experiment's rows also depend on where its sensor sat. The \
         digitised points alternate between two nearby curves of their figure, so their means \
         mix the two; their curve at 0.160 m rises smoothly, without the impact spike that \
         first takes ours past 0.3, so the rise times there compare different events."
            .to_string(),
    );
    let peer_series = |points: Vec<(f64, f64)>| Series {
        label: "De Courcy et al. (2024), δ-SPH".into(),
        points,
        colour: (30, 90, 200),
        style: SeriesStyle::Markers,
    };
    sec.line_figure(
        paths,
        "dam_break_buchner_p1.png",
        "Dam break: pressure at P1 (0.16 m) on the downstream wall",
        ("t* = t √(g/H)", "p* = p / (ρ g H)"),
        &[
            Series {
                label: label.clone(),
                points: clipped(&w.pressure, P1_RANGE),
                colour: (200, 30, 30),
                style: SeriesStyle::Line,
            },
            Series {
                label: "Buchner (2002)".into(),
                points: p1,
                colour: (0, 0, 0),
                style: SeriesStyle::Markers,
            },
            peer_series(peer_p1),
        ],
        &format!(
            "Wall pressure at P1, the measurements drawn on top (geosph's values beyond p* ∈ \
             [{}, {}] drawn at its edges; the rows above use the unclipped record)",
            P1_RANGE.0, P1_RANGE.1
        ),
    )?;
    sec.line_figure(
        paths,
        "dam_break_wall_pressure_6mm.png",
        "Dam break: pressure 6 mm above the floor on the downstream wall",
        ("t* = t √(g/H)", "p* = p / (ρ g H)"),
        &[
            Series {
                label,
                points: clipped(low, FOOT_RANGE),
                colour: (200, 30, 30),
                style: SeriesStyle::Line,
            },
            peer_series(peer_low),
        ],
        &format!(
            "Wall pressure at the foot of the wall, against a published SPH solution drawn on \
             top (geosph's values beyond p* ∈ [{}, {}] drawn at its edges)",
            FOOT_RANGE.0, FOOT_RANGE.1
        ),
    )?;
    Ok(sec)
}

/// The spacing of the common T grid on which successive fronts are compared (the runs sample
/// the front every 0.02 in T).
const FRONT_GRID_STEP: f64 = 0.02;

/// A shifting run's spacing (a/n) and its front (T, Z) at ΔT = 0, `None` where it stopped.
type SpacingFront = (u32, Option<Vec<(f64, f64)>>);

/// The front's relative error at the experimental point nearest to `t` (NaN without one).
fn error_near(c: &ShiftedComparison, t: f64) -> f64 {
    c.relative_error_near(t).unwrap_or(f64::NAN)
}

/// "RMS, error at T = 1.5, 2.0, 2.5" of a comparison, as table cells.
fn front_cells(c: &ShiftedComparison) -> String {
    format!(
        "{:.3} | {:.1}% | {:.1}% | {:.1}%",
        c.rms,
        100.0 * error_near(c, 1.5),
        100.0 * error_near(c, 2.0),
        100.0 * error_near(c, 2.5)
    )
}

/// A list of numbers at `digits` decimals, joined by `sep`.
fn joined(values: &[f64], digits: usize, sep: &str) -> String {
    values
        .iter()
        .map(|v| format!("{v:.digits$}"))
        .collect::<Vec<_>>()
        .join(sep)
}

/// Martin & Moyce at a/10, a/20, a/40 (and a/80 in a full run) with the case's shifting and at
/// a/20 without it: the front at ΔT = 0 and at the shift fitted per run, the differences
/// between successive spacings' fronts at ΔT = 0, the residual height and the solver's numbers.
fn martin_moyce_runs(
    quick: bool,
    paths: &Paths,
    sec: &mut Section,
    mm_tuning: &str,
) -> Result<(), ValidationError> {
    let front_table = paths.reference("martin_moyce_1952_front.csv")?;
    let (reference, height_reference) = (
        front_table.xy()?,
        paths.reference("martin_moyce_1952_height.csv")?.xy()?,
    );
    // the spacings with the case's shifting, halving, and a/20 without it (the case keeps
    // shifting on: without it the density error exceeds 1%); a/80 only in a full run
    let mut runs: Vec<(u32, bool)> = vec![(10, true), (20, true), (40, true)];
    if !quick {
        runs.push((80, true));
    }
    runs.push((20, false));
    let mut rows = vec![
        "| spacing | water particles | RMS Δη (height, at the run's fitted ΔT) | max abs(ρ/ρ0 − 1) | 99.9th percentile | share on the surface by the density criterion | max before the density correction | CG iterations mean / max | unconverged solves | largest relative residual | particles gone (lost or thrown out) | steps | wall (s) |".to_string(),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|".to_string(),
    ];
    let mut front_rows = vec![
        "| spacing | RMS ΔZ, ΔT = 0 | error T=1.5, ΔT = 0 | error T=2.0, ΔT = 0 | error T=2.5, ΔT = 0 | ΔT fitted per run | RMS ΔZ, fitted ΔT | error T=1.5, fitted ΔT | error T=2.0, fitted ΔT | error T=2.5, fitted ΔT |".to_string(),
        "|---|---|---|---|---|---|---|---|---|---|".to_string(),
    ];
    let experiment = |points: &[(f64, f64)]| Series {
        label: "Martin & Moyce (1952)".into(),
        points: points.to_vec(),
        colour: (0, 0, 0),
        style: SeriesStyle::Markers,
    };
    let mut height_series = vec![experiment(&height_reference)];
    let mut series = vec![experiment(&reference)];
    let mut unshifted_series = vec![experiment(&reference)];
    // the shifting runs' fronts at ΔT = 0, coarse to fine (None where the run stopped)
    let mut fronts: Vec<SpacingFront> = Vec::new();
    let colours = [(200, 30, 30), (30, 120, 30), (30, 60, 200), (150, 60, 170)];
    for (k, &(n, shifting)) in runs.iter().enumerate() {
        let dx = A / n as f64;
        let label = if shifting {
            format!("a/{n}")
        } else {
            format!("a/{n}, no shifting")
        };
        let scene = Scene::load(
            &paths.case("dam_break_martin_moyce"),
            &[
                format!("numerics.spacing={dx}"),
                "time.end=0.16".into(),
                format!("numerics.fluid.shifting={shifting}"),
            ],
        )
        .map_err(|e| ValidationError::run("dam_break_martin_moyce", e))?;
        let sim = Simulation::new(scene)
            .map_err(|e| ValidationError::run("dam_break_martin_moyce", e))?;
        let r = match martin_moyce(sim, A, &reference, &height_reference, 0.3) {
            Ok(r) => r,
            Err(b) => {
                rows.push(format!("| {label} | stopped: {b} | | | | | | | | | | | |"));
                front_rows.push(format!("| {label} | stopped: {b} | | | | | | | | |"));
                if shifting {
                    fronts.push((n, None));
                }
                if n == 20 && shifting {
                    sec.checks.push(Check {
                        name: format!("Martin & Moyce front, a/20 ({mm_tuning})"),
                        reference: front_table.cite(),
                        metric: "run".into(),
                        value: format!("stopped: {b}"),
                        tolerance: "—".into(),
                        pass: Some(false),
                    });
                }
                continue;
            }
        };
        let (c, u) = (&r.comparison, &r.unshifted);
        front_rows.push(format!(
            "| {label} | {} | {:.3} | {} |",
            front_cells(u),
            c.shift,
            front_cells(c)
        ));
        rows.push(format!(
            "| {label} | {} | {:.3} | {:.3} | {:.4} | {:.2}% | {:.3} | {:.1} / {} | {} | {:.1e} | {} | {} | {:.1} |",
            r.water_particles_start,
            r.height_rms,
            r.density_error_max,
            r.density_error_p999,
            100.0 * r.density_criterion_share,
            r.density_error_before_correction,
            r.solves.mean_iterations(),
            r.solves.iterations_max,
            r.solves.not_converged,
            r.solves.residual_max,
            r.water_particles_start - r.water_particles_end,
            r.steps,
            r.wall_time_s
        ));
        if !shifting {
            continue;
        }
        fronts.push((n, Some(r.front.clone())));
        if n == 20 {
            // an error that cannot be read (no matched point near T) counts as a failure
            let worst = [1.5, 2.0, 2.5]
                .iter()
                .map(|&t| error_near(c, t))
                .fold(
                    0.0,
                    |w: f64, e| if e.is_nan() { f64::INFINITY } else { w.max(e) },
                );
            sec.checks.push(Check {
                name: format!("Martin & Moyce front, a/20 ({mm_tuning})"),
                reference: front_table.cite(),
                metric: "largest front error at T = 1.5, 2, 2.5 (shift fitted per run)".into(),
                value: format!("{:.1}% (ΔT = {:.3})", 100.0 * worst, c.shift),
                tolerance: "10%".into(),
                pass: Some(worst <= 0.10),
            });
            sec.checks.push(Check {
                name: format!("Martin & Moyce incompressibility, a/20 ({mm_tuning})"),
                reference: "ρ = ρ0".into(),
                metric: "max abs(ρ/ρ0 − 1), interior (no particle within 2h on the surface by ∇·r)"
                    .into(),
                value: format!("{:.3}", r.density_error_max),
                tolerance: "0.01".into(),
                pass: Some(r.density_error_max < 0.01),
            });
        }
        let colour = colours[k % colours.len()];
        let tau_shift = c.shift / 2f64.sqrt();
        height_series.push(Series {
            label: format!("geosph, a/{n} (shifted by Δτ = {tau_shift:.2})"),
            points: r.height.iter().map(|&(t, h)| (t + tau_shift, h)).collect(),
            colour,
            style: SeriesStyle::Line,
        });
        series.push(Series {
            label: format!("geosph, a/{n} (shifted by ΔT = {:.2})", c.shift),
            points: r.front.iter().map(|&(t, z)| (t + c.shift, z)).collect(),
            colour,
            style: SeriesStyle::Line,
        });
        unshifted_series.push(Series {
            label: format!("geosph, a/{n} (ΔT = 0)"),
            points: r.front,
            colour,
            style: SeriesStyle::Line,
        });
    }
    // the measurements drawn over the runs
    for s in [&mut series, &mut unshifted_series, &mut height_series] {
        s.rotate_left(1);
    }
    sec.line_figure(
        paths,
        "dam_break_martin_moyce_front.png",
        "Dam break: surge front, Martin & Moyce (1952), shift fitted per run",
        ("T = t √(2g/a)", "Z = x / a"),
        &series,
        "Surge front Z(T), each run shifted by the ΔT fitted to it",
    )?;
    sec.line_figure(
        paths,
        "dam_break_martin_moyce_front_unshifted.png",
        "Dam break: surge front, Martin & Moyce (1952), ΔT = 0",
        ("T = t √(2g/a)", "Z = x / a"),
        &unshifted_series,
        "Surge front Z(T) at every spacing without a shift (ΔT = 0)",
    )?;
    sec.line_figure(
        paths,
        "dam_break_martin_moyce_height.png",
        "Dam break: residual column height at the back wall, Martin & Moyce (1952)",
        ("τ = t √(g/a)", "η = h / 2a"),
        &height_series,
        "Residual height η(τ) within a/10 of the back wall",
    )?;
    sec.text.push(front_rows.join("\n"));
    sec.text.push(rows.join("\n"));
    front_convergence(sec, &fronts, mm_tuning);
    Ok(())
}

/// The differences between successive spacings' fronts at ΔT = 0, their observed orders, and
/// the check that they shrink.
fn front_convergence(sec: &mut Section, fronts: &[SpacingFront], mm_tuning: &str) {
    let spacings: Vec<String> = fronts.iter().map(|(n, _)| format!("a/{n}")).collect();
    let name = format!("Martin & Moyce front converges (ΔT = 0) ({mm_tuning})");
    let reference = format!("the runs at {}", spacings.join(", "));
    let metric = format!(
        "RMS over T of abs(Z_fine − Z_coarse) between successive spacings (T every {FRONT_GRID_STEP}, no shift)"
    );
    let tolerance = "each smaller than the one before".to_string();
    let all: Option<Vec<&[(f64, f64)]>> = fronts.iter().map(|(_, f)| f.as_deref()).collect();
    let Some(all) = all else {
        let stopped: Vec<&str> = fronts
            .iter()
            .zip(&spacings)
            .filter(|((_, f), _)| f.is_none())
            .map(|(_, s)| s.as_str())
            .collect();
        sec.checks.push(Check {
            name,
            reference,
            metric,
            value: format!("not computed: {} stopped", stopped.join(", ")),
            tolerance,
            pass: Some(false),
        });
        return;
    };
    let d = water::successive_differences(&all, FRONT_GRID_STEP);
    let rms: Vec<f64> = d.iter().map(|d| d.rms).collect();
    let max: Vec<f64> = d.iter().map(|d| d.max).collect();
    let (p_rms, p_max) = (water::observed_orders(&rms), water::observed_orders(&max));
    let grid = water::common_grid(&all, FRONT_GRID_STEP);
    let range = match (grid.first(), grid.last()) {
        (Some(lo), Some(hi)) => format!("T ∈ [{lo:.2}, {hi:.2}]"),
        _ => "no common T".to_string(),
    };
    let mut rows = vec![
        "| spacings | max abs(ΔZ) | RMS abs(ΔZ) | observed order p, max | observed order p, RMS | grid points |".to_string(),
        "|---|---|---|---|---|---|".to_string(),
    ];
    for (k, diff) in d.iter().enumerate() {
        let order = |p: &[f64]| {
            k.checked_sub(1)
                .map_or("—".to_string(), |j| format!("{:.2}", p[j]))
        };
        rows.push(format!(
            "| {} → {} | {:.4} | {:.4} | {} | {} | {} |",
            spacings[k],
            spacings[k + 1],
            diff.max,
            diff.rms,
            order(&p_max),
            order(&p_rms),
            diff.points
        ));
    }
    let pass = water::shrinking(&rms);
    let verdict = |d: &[f64]| {
        if water::shrinking(d) {
            "shrink at each halving of the spacing"
        } else {
            "do not shrink at each halving of the spacing"
        }
    };
    sec.text.push(format!(
        "Convergence of the front at ΔT = 0: successive spacings' fronts interpolated linearly \
         on one grid of T every {FRONT_GRID_STEP} over the range all of them cover ({range}); \
         p = log2(d_coarse/d_fine) from consecutive differences d. The RMS differences {} ({}), \
         the largest differences {} ({}).\n\n{}",
        verdict(&rms),
        joined(&rms, 4, " → "),
        verdict(&max),
        joined(&max, 4, " → "),
        rows.join("\n")
    ));
    sec.checks.push(Check {
        name,
        reference,
        metric,
        value: format!(
            "{} (p = {})",
            joined(&rms, 4, ", "),
            if p_rms.is_empty() {
                "—".to_string()
            } else {
                joined(&p_rms, 2, ", ")
            }
        ),
        tolerance,
        pass: Some(pass),
    });
}
