//! `geosph bench coupling`: the cost of a coupled step on `submerged_slope` split into soil,
//! projection (the water stage) and coupling; its water particle-step against one of
//! `dam_break_1x2` and its soil particle-step against the same slope dry; the pressure solve
//! across conductivities from 1e-2 to 1e-7 m/s.

use super::BenchError;
use crate::integrate::Simulation;
use crate::scene::Scene;
use crate::validation::references::{Target, TARGETS};
use crate::validation::Paths;

/// Steps each run takes (the coupled slope's step is the soil's, 4e-4 s at dx = 0.5 m).
const STEPS: u64 = 300;

/// One timed run of `STEPS` steps without output.
struct Timed {
    soil: usize,
    water: usize,
    steps: u64,
    dt: f64,
    wall: f64,
    /// Soil stage, water stage (the projection with its neighbours and corrector), coupling.
    soil_s: f64,
    water_s: f64,
    coupling_s: f64,
    solve_s: f64,
    cg_mean: f64,
    cg_max: u64,
}

fn timed(paths: &Paths, case: &str, overrides: &[String]) -> Result<Timed, BenchError> {
    let scene = Scene::load(&paths.case(case), overrides).map_err(|e| BenchError::run(case, e))?;
    let mut sim = Simulation::new(scene).map_err(|e| BenchError::run(case, e))?;
    let started = std::time::Instant::now();
    for _ in 0..STEPS {
        sim.step(f64::INFINITY)
            .map_err(|e| BenchError::run(case, e))?;
    }
    let wall = started.elapsed().as_secs_f64();
    let t = sim.timers;
    let fluid = sim.fluid_stage.as_ref();
    let (timers, stats) = fluid.map(|f| (f.timers, f.stats)).unwrap_or_default();
    Ok(Timed {
        soil: sim.soil.len(),
        water: sim.water.len(),
        steps: sim.steps,
        dt: sim.dt_min,
        wall,
        soil_s: t.neighbours + t.soil_strain_stress + t.soil_momentum + t.integrate,
        water_s: timers.total(),
        coupling_s: sim.coupling.as_ref().map_or(0.0, |c| c.seconds),
        solve_s: timers.ppe(),
        cg_mean: stats.mean_iterations(),
        cg_max: stats.iterations_max,
    })
}

impl Timed {
    /// Seconds per water particle-step of the water stage and the coupling.
    fn water_step_cost(&self) -> f64 {
        (self.water_s + self.coupling_s) / (self.water * self.steps as usize) as f64
    }

    /// Seconds per soil particle-step of the soil stage.
    fn soil_step_cost(&self) -> f64 {
        self.soil_s / (self.soil * self.steps as usize) as f64
    }
}

pub fn coupling_bench(paths: &Paths) -> Result<String, BenchError> {
    let targets = paths.reference(TARGETS)?;
    let ratio_target = Target::read(&targets, "coupled_water_step_ratio")?;
    let solve_target = Target::read(&targets, "conductivity_solve_degradation")?;
    let coupled = timed(paths, "submerged_slope", &[])?;
    let geostatic = "initial_stress.kind=\"geostatic\"".to_string();
    let dry = timed(
        paths,
        "griffiths_lane_1999_ex1",
        &["numerics.spacing=0.5".into(), geostatic],
    )?;
    let water_only = timed(paths, "dam_break_1x2", &[])?;
    let mut md = format!(
        "## Coupling: a coupled step (submerged_slope, dx = 0.5 m, {STEPS} steps, {} threads)\n\n\
         | run | soil | water | dt (s) | wall (s) | soil stage | water stage (projection) | \
         coupling | particle-steps/s (soil + water) |\n|---|---|---|---|---|---|---|---|---|\n",
        rayon::current_num_threads()
    );
    for (name, t) in [
        ("submerged_slope (k = 1e-5 m/s)", &coupled),
        (
            "the same slope dry (griffiths_lane_1999_ex1 at dx 0.5 m, geostatic)",
            &dry,
        ),
        ("dam_break_1x2 (water only)", &water_only),
    ] {
        md.push_str(&format!(
            "| {name} | {} | {} | {:.2e} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3e} |\n",
            t.soil,
            t.water,
            t.dt,
            t.wall,
            t.soil_s,
            t.water_s,
            t.coupling_s,
            ((t.soil + t.water) * t.steps as usize) as f64 / t.wall
        ));
    }
    let water_ratio = coupled.water_step_cost() / water_only.water_step_cost();
    let soil_ratio = coupled.soil_step_cost() / dry.soil_step_cost();
    md.push_str(&format!(
        "\nA coupled water particle-step (water stage and coupling) costs {:.2e} s, {water_ratio:.2}× \
         one of dam_break_1x2 ({:.2e} s; target ({}): at most {}×); a soil particle-step of the \
         coupled slope costs {soil_ratio:.2}× one of the dry slope. The dry slope weighs its \
         saturated 20 kN/m³ and the submerged skeleton (1 − n) ρs, so the latter's elastic \
         waves are faster and its step shorter.\n\n",
        coupled.water_step_cost(),
        water_only.water_step_cost(),
        ratio_target.where_from,
        ratio_target.value
    ));
    md.push_str(&conductivity_sweep(paths, &solve_target)?);
    Ok(md)
}

/// The pressure solve of `submerged_slope` at conductivities from 1e-2 to 1e-7 m/s.
fn conductivity_sweep(paths: &Paths, target: &Target) -> Result<String, BenchError> {
    let mut md = String::from(
        "### The pressure solve across conductivities (submerged_slope)\n\n\
         | k (m/s) | dt (s) | CG mean / max | solve per step (ms) | water stage per step (ms) |\n\
         |---|---|---|---|---|\n",
    );
    let mut costs = Vec::new();
    for k in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7] {
        let t = timed(
            paths,
            "submerged_slope",
            &[format!("material.0.hydraulic_conductivity={k}")],
        )?;
        let per_step = |s: f64| 1e3 * s / t.steps as f64;
        md.push_str(&format!(
            "| {k:.0e} | {:.2e} | {:.1} / {} | {:.2} | {:.2} |\n",
            t.dt,
            t.cg_mean,
            t.cg_max,
            per_step(t.solve_s),
            per_step(t.water_s)
        ));
        costs.push(t.solve_s);
    }
    let (lo, hi) = (costs.iter()).fold((f64::MAX, 0.0f64), |(lo, hi), &c| (lo.min(c), hi.max(c)));
    md.push_str(&format!(
        "\nThe dearest solve over the cheapest: {:.2}× (target ({}): at most {}×).\n",
        hi / lo,
        target.where_from,
        target.value
    ));
    Ok(md)
}
