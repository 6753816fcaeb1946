//! Pore water and soil: the submerged layer at rest and the Darcy column ([`pore_water`]), then
//! Terzaghi's one-dimensional consolidation of `cases/terzaghi_consolidation`
//! against the Fourier series (validation/data/terzaghi_1d_consolidation.csv): the degree of
//! consolidation U(T_v), the isochrones u/u0(z) and the initial excess pore pressure; the same
//! for the stiff column (H = 0.25 m, dx = 0.01 m, k = 1e-5 m/s: the drag's relaxation time
//! k/(n g) is a tenth of the soil's step); the undrained limit (k = 1e-7 m/s, 0.2 s: the pore
//! water carries the load, the column barely settles); and the time step at conductivities 100
//! and 10 000 times smaller (reported: no limit of the step depends on k).

use super::figures::line;
use super::{pore_water, Check, Paths, Section, ValidationError};
use crate::integrate::Simulation;
use crate::output::plot::{Series, SeriesStyle};
use crate::scene::{LoadSpec, MaterialSpec};

/// The reference series.
pub const SERIES: &str = "terzaghi_1d_consolidation.csv";
/// |U − U_series| over 0.05 ≤ T_v ≤ 1.
const U_TOLERANCE: f64 = 0.03;
/// |u/u0 − series| on the isochrones, below the top three layers.
const ISOCHRONE_TOLERANCE: f64 = 0.05;
/// |u0/Δσ − 1|.
const U0_TOLERANCE: f64 = 0.03;
/// The isochrones compared.
const ISOCHRONE_TV: [f64; 2] = [0.1, 0.5];
/// The stiff column (the issue's): 0.25 m of soil at dx = 0.01 m under three layers of free
/// water, k = 1e-5 m/s.
const STIFF: [&str; 5] = [
    "numerics.spacing=0.01",
    "soil.0.max=[0.2,0.25]",
    "water.0.max=[0.2,0.28]",
    "material.0.hydraulic_conductivity=1e-5",
    "time.end=5.0",
];
/// The undrained limit: the column at k = 1e-7 m/s for 0.2 s.
const UNDRAINED_K: f64 = 1e-7;
const UNDRAINED_TIME: f64 = 0.2;
/// |u_mid/Δσ − 1| in the undrained limit.
const UNDRAINED_TOLERANCE: f64 = 0.05;
/// The settlement there may exceed the series' by this many spacings.
const SETTLEMENT_SLACK_DX: f64 = 0.05;

/// The column's constants from its case: load Δσ, height H (the drainage length: impermeable
/// base), c_v = k E_oed/γw and the final settlement Δσ H/E_oed.
struct Column {
    load: f64,
    /// The column's base and height (the drainage length: impermeable base).
    base: f64,
    height: f64,
    cv: f64,
    final_settlement: f64,
    /// The water's surface, where the excess pore pressure is measured from hydrostatic.
    water_surface: f64,
}

impl Column {
    fn of(sim: &Simulation) -> Result<Column, ValidationError> {
        let case = &sim.scene.case;
        let bad = |why: &str| ValidationError::run("coupling", why.to_string());
        let Some(LoadSpec::Surface { pressure, .. }) = case.load.first() else {
            return Err(bad("the Terzaghi case has no surface load"));
        };
        let Some(MaterialSpec::LinearElastic {
            youngs_modulus: e,
            poisson_ratio: nu,
            hydraulic_conductivity: Some(k),
            ..
        }) = case.material.first()
        else {
            return Err(bad(
                "the Terzaghi case needs a porous linear elastic material",
            ));
        };
        let dx = sim.spacing();
        let top = |y: &[f64]| y.iter().fold(f64::MIN, |a, &b| a.max(b)) + 0.5 * dx;
        let soil_y: Vec<f64> = sim.soil.position.iter().map(|x| x.y).collect();
        let water_y: Vec<f64> = sim.water.position.iter().map(|x| x.y).collect();
        let base = soil_y.iter().fold(f64::MAX, |a, &b| a.min(b)) - 0.5 * dx;
        let e_oed = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let gamma_w = case.water_material.density * sim.gravity.norm();
        let height = top(&soil_y) - base;
        Ok(Column {
            load: *pressure,
            base,
            height,
            cv: k * e_oed / gamma_w,
            final_settlement: pressure * height / e_oed,
            water_surface: top(&water_y),
        })
    }

    fn time_of(&self, tv: f64) -> f64 {
        tv * self.height * self.height / self.cv
    }
}

/// The mean settlement of the soil's top row over the final one.
fn degree_of_consolidation(sim: &Simulation, top_row: &[usize], column: &Column) -> f64 {
    let s = &sim.soil;
    let settlement = -top_row
        .iter()
        .map(|&i| s.position[i].y - s.initial_position[i].y)
        .sum::<f64>()
        / top_row.len() as f64;
    settlement / column.final_settlement
}

/// The excess pore pressure over the load, u/Δσ, of each lattice row of pore water (mean over
/// the row), as (z/H from the drained top, u/Δσ).
fn isochrone(sim: &Simulation, column: &Column) -> Vec<(f64, f64)> {
    let (w, dx) = (&sim.water, sim.spacing());
    let gamma_w = sim.scene.case.water_material.density * sim.gravity.norm();
    let rows = (column.height / dx).round() as usize;
    (0..rows)
        .filter_map(|r| {
            let y = column.base + (r as f64 + 0.5) * dx;
            let near: Vec<usize> = (0..w.len())
                .filter(|&i| w.porosity[i] < 1.0 && (w.position[i].y - y).abs() < 0.5 * dx)
                .collect();
            (!near.is_empty()).then(|| {
                let u = near
                    .iter()
                    .map(|&i| w.pressure[i] - gamma_w * (column.water_surface - w.position[i].y))
                    .sum::<f64>()
                    / near.len() as f64;
                (
                    (column.base + column.height - y) / column.height,
                    u / column.load,
                )
            })
        })
        .collect()
}

/// What one run of the column gives: U(T_v) at the series' times, the isochrones, u0.
struct Consolidation {
    u_avg: Vec<(f64, f64)>,
    /// The fastest free-water particle (n = 1) at each T_v of `u_avg` (m/s).
    free_water_speed: Vec<(f64, f64)>,
    isochrones: Vec<(f64, Vec<(f64, f64)>)>,
    u0: f64,
    steps: u64,
    dt_min: f64,
    wall_s: f64,
}

/// The Terzaghi column's simulation (`set`: overrides), its constants and its top row of soil.
fn load_column(
    paths: &Paths,
    set: &[String],
) -> Result<(Simulation, Column, Vec<usize>), ValidationError> {
    let sim = pore_water::load(paths, "terzaghi_consolidation", set)?;
    let column = Column::of(&sim)?;
    let top = (sim.soil.position.iter())
        .map(|x| x.y)
        .fold(f64::MIN, f64::max);
    let top_row: Vec<usize> = (0..sim.soil.len())
        .filter(|&i| sim.soil.position[i].y > top - 0.5 * sim.spacing())
        .collect();
    Ok((sim, column, top_row))
}

/// Runs the column (`set`: overrides) to the last T_v of `tv_avg`, sampling U there and the
/// isochrones at [`ISOCHRONE_TV`]; u0 is the mean u/Δσ over the lower half at T_v = 0.01.
fn consolidate(
    paths: &Paths,
    set: &[String],
    tv_avg: &[f64],
) -> Result<(Consolidation, Column), ValidationError> {
    let run_error = |e: String| ValidationError::run("coupling", e);
    let started = std::time::Instant::now();
    let (mut sim, column, top_row) = load_column(paths, set)?;
    let mut samples: Vec<f64> = tv_avg
        .iter()
        .copied()
        .chain(ISOCHRONE_TV)
        .chain([0.01])
        .collect();
    samples.sort_by(f64::total_cmp);
    samples.dedup();
    let mut out = Consolidation {
        u_avg: Vec::new(),
        free_water_speed: Vec::new(),
        isochrones: Vec::new(),
        u0: f64::NAN,
        steps: 0,
        dt_min: 0.0,
        wall_s: 0.0,
    };
    for tv in samples {
        let t = column.time_of(tv);
        sim.advance_to(t)
            .map_err(|b| run_error(format!("the column stopped at T_v = {tv}: {b}")))?;
        if tv_avg.contains(&tv) {
            out.u_avg
                .push((tv, degree_of_consolidation(&sim, &top_row, &column)));
            out.free_water_speed.push((tv, fastest_free_water(&sim)));
        }
        if ISOCHRONE_TV.contains(&tv) {
            out.isochrones.push((tv, isochrone(&sim, &column)));
        }
        if tv == 0.01 {
            let lower: Vec<f64> = (isochrone(&sim, &column).into_iter())
                .filter(|(z, _)| *z > 0.5)
                .map(|(_, u)| u)
                .collect();
            out.u0 = lower.iter().sum::<f64>() / lower.len().max(1) as f64;
        }
    }
    out.steps = sim.steps;
    out.dt_min = sim.dt_min;
    out.wall_s = started.elapsed().as_secs_f64();
    Ok((out, column))
}

/// The speed of the fastest free-water particle (porosity 1), m/s.
fn fastest_free_water(sim: &Simulation) -> f64 {
    let w = &sim.water;
    (0..w.len())
        .filter(|&i| w.porosity[i] >= 1.0)
        .map(|i| w.velocity[i].norm())
        .fold(0.0, f64::max)
}

/// The series' U(T_v) rows, and its isochrone at `tv` as (z/H, u/u0).
fn series(paths: &Paths) -> Result<(super::Table, Vec<(f64, f64)>), ValidationError> {
    let table = paths.reference(SERIES)?;
    let (kind, tv, value) = (
        table.column("kind")?,
        table.column("Tv")?,
        table.column("value")?,
    );
    let number = |s: &str| {
        s.parse::<f64>()
            .map_err(|_| ValidationError::run("coupling", format!("`{s}` in {SERIES}")))
    };
    let mut u = Vec::new();
    for row in table.rows().iter().filter(|r| r[kind] == "Uavg") {
        u.push((number(&row[tv])?, number(&row[value])?));
    }
    Ok((table, u))
}

fn isochrone_series(table: &super::Table, at: f64) -> Result<Vec<(f64, f64)>, ValidationError> {
    let (kind, tv, z, value) = (
        table.column("kind")?,
        table.column("Tv")?,
        table.column("z_over_Hdr")?,
        table.column("value")?,
    );
    let number = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
    Ok((table.rows().iter())
        .filter(|r| r[kind] == "iso" && (number(&r[tv]) - at).abs() < 1e-12)
        .map(|r| (number(&r[z]), number(&r[value])))
        .collect())
}

/// Linear interpolation in a table of (x, y) sorted by x (at least two rows).
fn interpolate(table: &[(f64, f64)], x: f64) -> f64 {
    let k = table
        .partition_point(|p| p.0 < x)
        .clamp(1, table.len().max(2) - 1);
    let ((x0, y0), (x1, y1)) = (table[k - 1], table[k]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

pub fn validate(quick: bool, paths: &Paths) -> Result<Section, ValidationError> {
    let (table, u_series) = series(paths)?;
    let wanted: Vec<f64> = (u_series.iter().map(|p| p.0))
        .filter(|&tv| (0.05..=1.0).contains(&tv))
        .collect();
    let spacing = if quick { 0.04 } else { 0.02 };
    let set = vec![format!("numerics.spacing={spacing}")];
    let (run, column) = consolidate(paths, &set, &wanted)?;
    let mut section = Section {
        name: "coupling".into(),
        title: "Pore water and soil: at rest, Darcy seepage, Terzaghi consolidation".into(),
        ..Section::default()
    };
    at_rest_and_seepage(&mut section, quick, paths)?;
    let reference = (&table, &u_series[..]);
    consolidation_checks(&mut section, "", &run, &column, spacing, reference)?;
    time_steps(&mut section, paths, &set, &run)?;
    section
        .text
        .push(column_text("Column", &column, spacing, &run));
    let mut stiff_run = None;
    if !quick {
        let stiff_set: Vec<String> = STIFF.iter().map(|s| s.to_string()).collect();
        let (stiff, stiff_column) = consolidate(paths, &stiff_set, &wanted)?;
        consolidation_checks(
            &mut section,
            " (stiff)",
            &stiff,
            &stiff_column,
            0.01,
            reference,
        )?;
        section.text.push(column_text(
            "Stiff column (the same checks, marked stiff)",
            &stiff_column,
            0.01,
            &stiff,
        ));
        undrained(&mut section, paths, &set, &run, &u_series)?;
        stiff_run = Some(stiff);
    }
    figures(
        &mut section,
        paths,
        &table,
        &u_series,
        (&run, stiff_run.as_ref()),
    )?;
    Ok(section)
}

/// The submerged layer (free sand, k = 1e-3 and 1e-6 m/s, 0.5 s; `quick`: k = 1e-3 m/s, 0.1 s)
/// and the Darcy column (k = 1e-2 and 1e-3 m/s, 0.1 s), with a figure each.
fn at_rest_and_seepage(
    section: &mut Section,
    quick: bool,
    paths: &Paths,
) -> Result<(), ValidationError> {
    let (ks, t_end) = if quick {
        (&[1e-3][..], 0.1)
    } else {
        (&[1e-3, 1e-6][..], 0.5)
    };
    let mut layers = Vec::new();
    for &k in ks {
        let started = std::time::Instant::now();
        let set = [format!("material.0.hydraulic_conductivity={k}")];
        let layer = pore_water::submerged_layer(paths, &set, t_end)?;
        let label = format!("k = {k:e} m/s, {t_end} s");
        section
            .checks
            .extend(pore_water::layer_checks(&layer, &label));
        section.text.push(format!(
            "Submerged layer ({label}): {} steps, smallest {:.2e} s, {:.0} s wall time.",
            layer.steps,
            layer.dt_min,
            started.elapsed().as_secs_f64()
        ));
        layers.push((k, layer));
    }
    let mut columns = Vec::new();
    for k in [1e-2, 1e-3] {
        let seepage = pore_water::darcy_column(paths, k, 0.1)?;
        section.checks.extend(pore_water::seepage_checks(&seepage));
        columns.push(seepage);
    }
    at_rest_figures(section, paths, &layers, &columns)
}

/// The submerged layer's pressure and stress rows against the closed forms, and the Darcy
/// columns' heads.
fn at_rest_figures(
    section: &mut Section,
    paths: &Paths,
    layers: &[(f64, pore_water::LayerAtRest)],
    columns: &[pore_water::Seepage],
) -> Result<(), ValidationError> {
    let colours = [(200, 30, 30), (30, 90, 200), (30, 150, 60)];
    // value on x, depth on y, as the isochrones
    let flip = |rows: &[(f64, f64)]| rows.iter().map(|&(d, v)| (v, d)).collect();
    let mut series = vec![line("γw d, γ' z", vec![(0.0, 0.0), (1.0, 1.0)], (0, 0, 0))];
    series.push(markers(
        &format!("p/(γw D), k = {:e}", layers[0].0),
        flip(&layers[0].1.pressure_rows),
        colours[2],
    ));
    for (c, (k, layer)) in layers.iter().enumerate() {
        // the second run's crosses stay visible over the first's circles
        let mut stress = markers(
            &format!("σ'_v/(γ' H), k = {k:e}"),
            flip(&layer.stress_rows),
            colours[c % 2],
        );
        if c % 2 == 1 {
            stress.style = SeriesStyle::Crosses;
        }
        series.push(stress);
    }
    section.line_figure(
        paths,
        "coupling_submerged_layer.png",
        "Submerged sand layer at rest",
        (
            "pressure or stress / (unit weight × height)",
            "depth / height",
        ),
        &series,
        "The submerged layer free to move, at the end of its run: row means of the pore \
         pressure over γw D (the first run's) against the depth below the water's surface over \
         D, and of the vertical effective stress over γ' H against the depth below the sand's \
         surface over H (circles, crosses for the second conductivity); the hydrostatic and buoyant-weight closed forms are the \
         diagonal.",
    )?;
    let c = &columns[0];
    let mut series = vec![line(
        "Darcy: head linear in the sand",
        vec![(c.surface, c.surface), (c.surface, c.top), (c.base, c.base)],
        (0, 0, 0),
    )];
    for (n, column) in columns.iter().enumerate() {
        series.push(markers(
            &format!("geosph, k = {:e}", column.conductivity),
            column
                .head_rows
                .iter()
                .map(|&(y, head)| (head, y))
                .collect(),
            colours[n % 2],
        ));
    }
    section.line_figure(
        paths,
        "coupling_darcy_heads.png",
        "Darcy column: hydraulic head",
        ("head p/γw + y (m)", "y (m)"),
        &series,
        "The Darcy column after 0.1 s: row means of the head p/γw + y of the water between the \
         window's sides (circles) against the head falling linearly through the held sand from \
         the ponded water's surface to the open base (line).",
    )
}

/// A series of circles.
fn markers(label: &str, points: Vec<(f64, f64)>, colour: (u8, u8, u8)) -> Series {
    Series {
        label: label.into(),
        points,
        colour,
        style: SeriesStyle::Markers,
    }
}

/// The checks of one consolidation run against the series (`reference`: its table and U rows):
/// U(T_v), the isochrones below the top three layers, u0.
fn consolidation_checks(
    section: &mut Section,
    label: &str,
    run: &Consolidation,
    column: &Column,
    dx: f64,
    (table, u_series): (&super::Table, &[(f64, f64)]),
) -> Result<(), ValidationError> {
    let cite = table.cite();
    let u_err = (run.u_avg.iter())
        .map(|&(tv, u)| (u - interpolate(u_series, tv)).abs())
        .fold(0.0, f64::max);
    section.checks.push(Check {
        name: format!("degree of consolidation{label}"),
        reference: cite.clone(),
        metric: "max \\|U − U_series\\|, 0.05 ≤ T_v ≤ 1".into(),
        value: format!("{u_err:.3}"),
        tolerance: format!("{U_TOLERANCE}"),
        pass: Some(u_err <= U_TOLERANCE),
    });
    for (tv, profile) in &run.isochrones {
        let reference = isochrone_series(table, *tv)?;
        if reference.len() < 2 {
            return Err(ValidationError::run(
                "coupling",
                format!("{SERIES} has no isochrone at T_v = {tv}"),
            ));
        }
        let err = (profile.iter())
            .filter(|(z, _)| *z > 3.0 * dx / column.height)
            .map(|&(z, u)| (u - interpolate(&reference, z)).abs())
            .fold(0.0, f64::max);
        section.checks.push(Check {
            name: format!("isochrone T_v = {tv}{label}"),
            reference: cite.clone(),
            metric: "max \\|u/Δσ − series\\| below the top 3 layers".into(),
            value: format!("{err:.3}"),
            tolerance: format!("{ISOCHRONE_TOLERANCE}"),
            pass: Some(err <= ISOCHRONE_TOLERANCE),
        });
    }
    section.checks.push(Check {
        name: format!("initial excess pore pressure{label}"),
        reference: "the load Δσ".into(),
        metric: "u0/Δσ (lower half, T_v = 0.01)".into(),
        value: format!("{:.3}", run.u0),
        tolerance: format!("±{U0_TOLERANCE}"),
        pass: Some((run.u0 - 1.0).abs() <= U0_TOLERANCE),
    });
    Ok(())
}

/// The sentence that describes one column's run.
fn column_text(what: &str, column: &Column, dx: f64, run: &Consolidation) -> String {
    let speeds: Vec<String> = (run.free_water_speed.iter())
        .map(|(tv, v)| format!("{v:.1e} ({tv})"))
        .collect();
    format!(
        "{what}: H = {:.2} m, dx = {dx} m, c_v = {:.4} m²/s (T_v = 1 at t = {:.3} s), final \
         settlement Δσ H/E_oed = {:.2} mm under Δσ = {:.0} kPa; {} steps, smallest {:.2e} s, \
         {:.0} s wall time. U is the top row's mean settlement over the final one; u the pore \
         water's pressure over hydrostatic, row means. The fastest free-water particle, m/s \
         (T_v): {} — the seepage out of the soil is ~k Δσ/(γw dx); a free water that moves \
         much faster has gone unstable over the soil's face.",
        column.height,
        column.cv,
        column.time_of(1.0),
        1e3 * column.final_settlement,
        column.load / 1e3,
        run.steps,
        run.dt_min,
        run.wall_s,
        speeds.join(", ")
    )
}

/// The undrained limit: the column at k = 1e-7 m/s for 0.2 s, where the series has barely
/// started (T_v ~ 3e-5): the excess pore pressure at mid-depth within 5% of the load, the
/// settlement within the series' + 0.05 dx, the time step that of the k = 1e-3 run.
fn undrained(
    section: &mut Section,
    paths: &Paths,
    set: &[String],
    drained: &Consolidation,
    u_series: &[(f64, f64)],
) -> Result<(), ValidationError> {
    let run_error = |e: String| ValidationError::run("coupling", e);
    let mut overrides = set.to_vec();
    overrides.push(format!("material.0.hydraulic_conductivity={UNDRAINED_K}"));
    let started = std::time::Instant::now();
    let (mut sim, column, top_row) = load_column(paths, &overrides)?;
    sim.advance_to(UNDRAINED_TIME)
        .map_err(|b| run_error(format!("the undrained column stopped: {b}")))?;
    let dx = sim.spacing();
    let profile = isochrone(&sim, &column);
    let mid = (profile.iter())
        .min_by(|a, b| (a.0 - 0.5).abs().total_cmp(&(b.0 - 0.5).abs()))
        .map_or(f64::NAN, |p| p.1);
    let tv = UNDRAINED_TIME * column.cv / (column.height * column.height);
    // the series' U rows start above this T_v: U = 2 √(T_v/π) there (its early-time form)
    let u_expected = if tv < u_series[0].0 {
        2.0 * (tv / std::f64::consts::PI).sqrt()
    } else {
        interpolate(u_series, tv)
    };
    let settlement = degree_of_consolidation(&sim, &top_row, &column) * column.final_settlement;
    let bound = u_expected * column.final_settlement + SETTLEMENT_SLACK_DX * dx;
    let label = format!("k = {UNDRAINED_K:e} m/s, t = {UNDRAINED_TIME} s");
    section.checks.push(Check {
        name: format!("undrained excess pore pressure ({label})"),
        reference: "the load Δσ".into(),
        metric: "u/Δσ at mid-depth".into(),
        value: format!("{mid:.3}"),
        tolerance: format!("±{UNDRAINED_TOLERANCE}"),
        pass: Some((mid - 1.0).abs() <= UNDRAINED_TOLERANCE),
    });
    section.checks.push(Check {
        name: format!("undrained settlement ({label})"),
        reference: format!("the series' U(T_v = {tv:.1e}) Δσ H/E_oed + {SETTLEMENT_SLACK_DX} dx"),
        metric: "top row's mean settlement (mm)".into(),
        value: format!("{:.4}", 1e3 * settlement),
        tolerance: format!("≤ {:.4}", 1e3 * bound),
        pass: Some(settlement <= bound),
    });
    section.checks.push(Check {
        name: format!("undrained time step ({label})"),
        reference: format!("the step at k = 1e-3 m/s ({:.3e} s)", drained.dt_min),
        metric: "smallest step / reference".into(),
        value: format!("{:.3}", sim.dt_min / drained.dt_min),
        tolerance: "±0.1".into(),
        pass: Some((sim.dt_min / drained.dt_min - 1.0).abs() <= 0.1),
    });
    section.text.push(format!(
        "Undrained column (k = {UNDRAINED_K:e} m/s to {UNDRAINED_TIME} s): {} steps, {:.0} s \
         wall time.",
        sim.steps,
        started.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// The time step at k/100 and k/10 000 (a few steps each) beside the consolidation run's.
fn time_steps(
    section: &mut Section,
    paths: &Paths,
    set: &[String],
    run: &Consolidation,
) -> Result<(), ValidationError> {
    for k in [1e-5, 1e-7] {
        let mut overrides = set.to_vec();
        overrides.push(format!("material.0.hydraulic_conductivity={k}"));
        let (mut sim, _, _) = load_column(paths, &overrides)?;
        for _ in 0..20 {
            sim.step(f64::INFINITY)
                .map_err(|b| ValidationError::run("coupling", b.to_string()))?;
        }
        // reported, not checked: no limit of the step depends on k (the drag is implicit), so
        // this row shows the property rather than tests it
        section.checks.push(Check {
            name: format!("time step at k = {k:e} m/s"),
            reference: format!("the step at k = 1e-3 m/s ({:.3e} s)", run.dt_min),
            metric: "smallest step over 20 steps / reference".into(),
            value: format!("{:.3}", sim.dt_min / run.dt_min),
            tolerance: "—".into(),
            pass: None,
        });
    }
    Ok(())
}

fn figures(
    section: &mut Section,
    paths: &Paths,
    table: &super::Table,
    u_series: &[(f64, f64)],
    (run, stiff): (&Consolidation, Option<&Consolidation>),
) -> Result<(), ValidationError> {
    let within = |p: &&(f64, f64)| p.0 <= 1.1;
    let mut degree = vec![
        line(
            "Terzaghi series",
            u_series.iter().filter(within).copied().collect(),
            (0, 0, 0),
        ),
        markers("geosph", run.u_avg.clone(), (200, 30, 30)),
    ];
    if let Some(stiff) = stiff {
        degree.push(markers("geosph, stiff", stiff.u_avg.clone(), (30, 90, 200)));
    }
    section.line_figure(
        paths,
        "coupling_terzaghi_degree.png",
        "Terzaghi consolidation: degree of consolidation",
        ("T_v", "U"),
        &degree,
        "Degree of consolidation U against the time factor T_v: the series (line), the SPH \
         column (red circles) and the stiff column (blue, k = 1e-5 m/s, dx = 0.01 m; not in the \
         quick run).",
    )?;
    let mut series = Vec::new();
    for (k, (tv, profile)) in run.isochrones.iter().enumerate() {
        let colour = [(200, 30, 30), (30, 90, 200)][k % 2];
        let flip = |v: Vec<(f64, f64)>| v.into_iter().map(|(z, u)| (u, z)).collect();
        series.push(line(
            &format!("series T_v = {tv}"),
            flip(isochrone_series(table, *tv)?),
            colour,
        ));
        series.push(markers(
            &format!("geosph T_v = {tv}"),
            flip(profile.clone()),
            colour,
        ));
    }
    section.line_figure(
        paths,
        "coupling_terzaghi_isochrones.png",
        "Terzaghi consolidation: isochrones",
        ("u/Δσ", "z/H (from the drained top)"),
        &series,
        "Excess pore pressure over the load against depth from the drained top at T_v = 0.1 and \
         0.5: the series (lines) and the SPH column's row means (circles).",
    )
}
