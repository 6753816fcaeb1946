//! Timing of a water case, as a library function for `geosph bench`: water particle-steps per
//! second, the PPE's share of the fluid stage, CG iterations (with the case's warm-start
//! setting; run twice with `numerics.fluid.warm_start` overridden to compare), and the front.

use crate::integrate::{Breakdown, Simulation};
use crate::output::probes::front;
use nalgebra::Vector2;

/// One timed run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FluidBench {
    pub water_particles: usize,
    pub steps: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Water particles × steps / wall time.
    pub particle_steps_per_s: f64,
    /// (PPE assembly + solve) / fluid stage time.
    pub ppe_share: f64,
    pub cg_iterations_mean: f64,
    pub cg_iterations_max: u64,
    pub warm_start: bool,
    /// The water front along +x at the end (m).
    pub front_m: f64,
    pub threads: usize,
    /// Wall-clock seconds in the parts of the fluid stage.
    pub timers: crate::fluid::FluidTimers,
}

/// Runs `sim` to its end time without output and times it.
pub fn run(mut sim: Simulation) -> Result<FluidBench, Breakdown> {
    let started = std::time::Instant::now();
    let end = sim.scene.case.time.end;
    sim.advance_to(end)?;
    let wall = started.elapsed().as_secs_f64();
    let n = sim.water.len();
    let fluid = sim.fluid_stage.as_ref();
    let timers = fluid.map(|f| f.timers).unwrap_or_default();
    let stats = fluid.map(|f| f.stats).unwrap_or_default();
    Ok(FluidBench {
        water_particles: n,
        steps: sim.steps,
        sim_time_s: sim.time,
        wall_time_s: wall,
        particle_steps_per_s: n as f64 * sim.steps as f64 / wall,
        ppe_share: timers.ppe() / timers.total().max(1e-300),
        cg_iterations_mean: stats.mean_iterations(),
        cg_iterations_max: stats.iterations_max,
        warm_start: sim.scene.case.numerics.fluid.warm_start,
        front_m: front(&sim.water.position, &Vector2::new(1.0, 0.0), sim.spacing()),
        threads: rayon::current_num_threads(),
        timers,
    })
}
