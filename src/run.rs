//! Running a case: the time loop with frames, probes, progress and `summary.json`.

use crate::integrate::{Breakdown, RampReport, Simulation, StageTimers, StepLimit};
use crate::output::probes::ProbeWriters;
use crate::output::progress::Progress;
use crate::output::vtk::{self, Series};
use crate::output::OutputError;
use crate::scene::{CaseError, Scene};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub struct RunOptions {
    pub out_dir: PathBuf,
    /// No progress output.
    pub quiet: bool,
    /// Write VTU frames and the PVD series (off for benchmarks).
    pub frames: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct ParticleCounts {
    pub soil: usize,
    pub water: usize,
    /// Water particles in soil (porosity below 1) at the end, and the rest.
    pub pore_water: usize,
    pub free_water: usize,
    pub wall: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct StageWallTime {
    pub neighbours: f64,
    pub soil: f64,
    pub fluid: f64,
    pub coupling: f64,
    pub output: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct PressureSolve {
    pub solves: u64,
    pub cg_iterations_mean: f64,
    pub cg_iterations_max: u64,
    /// Solves that stopped at the iteration limit.
    pub not_converged: u64,
    /// Largest true relative residual ‖b − Ax‖/‖b‖ a solve ended with, and the last one's.
    pub relative_residual_max: f64,
    pub relative_residual_last: f64,
}

/// The contents of `summary.json` (CONTRACT.md).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub case: String,
    pub title: String,
    pub finished: bool,
    pub exit_reason: String,
    pub message: String,
    pub particles: ParticleCounts,
    pub steps: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub dt_min_s: f64,
    pub dt_max_s: f64,
    /// The limit that set the stable time step on most steps (soil_wave_speed,
    /// soil_acceleration, water_speed, water_acceleration, water_viscosity; empty when none
    /// did), and the steps each one set (steps shortened to land on an output time count for
    /// none).
    pub time_step_limit: String,
    pub time_step_limit_steps: std::collections::BTreeMap<&'static str, u64>,
    pub stage_wall_time_s: StageWallTime,
    /// The soil stage split as the benchmark reports it.
    pub soil_stage_detail_s: StageTimers,
    pub pressure_solve: PressureSolve,
    /// The fluid stage split (neighbours, predictor, PPE assembly, solve, corrector); absent
    /// without water.
    pub fluid_stage_detail_s: Option<crate::fluid::FluidTimers>,
    /// Largest |ρ/ρ0 − 1| of interior water particles over the run (kernel-summed density;
    /// interior: no particle within 2h on the free surface by the position divergence alone).
    pub water_density_error_max: f64,
    /// Its 99.9th percentile over every interior particle at every step.
    pub water_density_error_p999: f64,
    /// Share of particle-steps put on the free surface by the density criterion alone.
    pub water_density_criterion_share: f64,
    /// The same before each step's position-based density constraint, with the
    /// free-surface band's excess over ρ0 (0 when the correction is off).
    pub water_density_error_before_correction_max: f64,
    /// Gauss–Newton steps of the density correction over the run.
    pub water_density_correction_steps: u64,
    /// Water particles the no-penetration backstop had to put back in front of a wall face
    /// (the wall treatment normally keeps them off it; see `crate::fluid`).
    pub water_wall_guard_hits: u64,
    /// Water spray removed after leaving the domain over its top or sides, and its fastest
    /// speed (m/s; see `Simulation::remove_escaped_water`).
    pub water_particles_escaped: u64,
    pub water_escape_speed_max_m_s: f64,
    #[serde(rename = "kinetic_energy_final_J")]
    pub kinetic_energy_final: f64,
    pub max_displacement_m: f64,
    pub max_plastic_strain: f64,
    pub initial_state: Option<RampReport>,
    /// Where a run that stopped itself broke down (`None` otherwise).
    pub breakdown: Option<BreakdownReport>,
    pub threads: usize,
}

/// The step, time and particle of a breakdown (`summary.json`).
#[derive(Clone, Debug, Serialize)]
pub struct BreakdownReport {
    pub step: u64,
    pub time_s: f64,
    /// The particle set, id, position and bad field, where one particle is to blame.
    pub particle: Option<crate::integrate::Culprit>,
}

/// How a run ended.
pub struct RunOutcome {
    pub summary: Summary,
    pub breakdown: Option<Breakdown>,
    pub simulation: Simulation,
}

/// Why a run did not start or did not write its output.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad input: nothing was written.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// Output failed (the summary was still attempted).
    #[error(transparent)]
    Output(#[from] OutputError),
}

fn summarise(
    sim: &Simulation,
    finished: bool,
    reason: &str,
    message: String,
    wall: f64,
) -> Summary {
    let t = sim.timers;
    let fluid = sim.fluid_stage.as_ref();
    let fluid_time = fluid.map_or(0.0, |f| f.timers.total());
    let pore_water = sim.water.porosity.iter().filter(|&&n| n < 1.0).count();
    Summary {
        case: sim.scene.name.clone(),
        title: sim.scene.case.title.clone(),
        finished,
        exit_reason: reason.into(),
        message,
        particles: ParticleCounts {
            soil: sim.soil.len(),
            water: sim.water.len(),
            pore_water,
            free_water: sim.water.len() - pore_water,
            wall: sim.walls.len(),
        },
        steps: sim.steps,
        sim_time_s: sim.time,
        wall_time_s: wall,
        dt_min_s: if sim.dt_min.is_finite() {
            sim.dt_min
        } else {
            0.0
        },
        dt_max_s: sim.dt_max,
        time_step_limit: (StepLimit::ALL.iter().zip(&sim.steps_by_limit))
            .filter(|(_, &n)| n > 0)
            .max_by_key(|(_, &n)| n)
            .map_or(String::new(), |(l, _)| l.name().to_string()),
        time_step_limit_steps: (StepLimit::ALL.iter().zip(&sim.steps_by_limit))
            .map(|(l, &n)| (l.name(), n))
            .collect(),
        stage_wall_time_s: StageWallTime {
            neighbours: t.neighbours,
            soil: t.soil_strain_stress + t.soil_momentum + t.integrate,
            fluid: fluid_time,
            coupling: sim.coupling.as_ref().map_or(0.0, |c| c.seconds),
            output: t.output,
        },
        soil_stage_detail_s: t,
        pressure_solve: fluid.map_or_else(PressureSolve::default, |f| PressureSolve {
            solves: f.stats.solves,
            cg_iterations_mean: f.stats.mean_iterations(),
            cg_iterations_max: f.stats.iterations_max,
            not_converged: f.stats.not_converged,
            relative_residual_max: f.stats.residual_max,
            relative_residual_last: f.stats.last_residual,
        }),
        fluid_stage_detail_s: fluid.map(|f| f.timers),
        water_density_error_max: fluid.map_or(0.0, |f| f.density_error.max),
        water_density_error_p999: fluid.map_or(0.0, |f| f.density_error.quantile(0.999)),
        water_density_criterion_share: fluid
            .map_or(0.0, |f| f.density_error.density_criterion_share()),
        water_density_error_before_correction_max: fluid
            .map_or(0.0, |f| f.correction.max_error_before),
        water_density_correction_steps: fluid.map_or(0, |f| f.correction.gauss_newton_steps),
        water_wall_guard_hits: fluid.map_or(0, |f| f.wall_guard_hits),
        water_particles_escaped: sim.water_escaped,
        water_escape_speed_max_m_s: sim.water_escape_speed_max,
        kinetic_energy_final: sim.kinetic_energy() + sim.water_kinetic_energy(),
        max_displacement_m: sim.max_displacement(),
        max_plastic_strain: sim.soil.plastic_strain.iter().copied().fold(0.0, f64::max),
        initial_state: sim.ramp,
        breakdown: None,
        threads: rayon::current_num_threads(),
    }
}

fn write_summary(dir: &Path, summary: &Summary) -> Result<(), OutputError> {
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(|source| OutputError::Json {
        path: path.clone(),
        source,
    })?;
    crate::output::write_atomically(&path, |tmp| {
        std::fs::write(tmp, text + "\n").map_err(OutputError::io(&path))
    })
}

/// Frame writer: VTU files under `frames/` and the PVD series.
struct Frames {
    dir: PathBuf,
    series: Series,
    count: usize,
}

impl Frames {
    fn write(&mut self, sim: &Simulation) -> Result<(), OutputError> {
        let n = self.count;
        if !sim.soil.is_empty() {
            let file = format!("frames/soil_{n:05}.vtu");
            vtk::write_soil(&self.dir.join(&file), &sim.soil)?;
            self.series.add(sim.time, 0, "soil", &file);
        }
        if !sim.water.is_empty() {
            let file = format!("frames/water_{n:05}.vtu");
            vtk::write_water(&self.dir.join(&file), &sim.water)?;
            self.series.add(sim.time, 2, "water", &file);
        }
        if !sim.walls.is_empty() {
            let file = format!("frames/wall_{n:05}.vtu");
            vtk::write_walls(&self.dir.join(&file), &sim.walls)?;
            self.series.add(sim.time, 1, "wall", &file);
        }
        self.count += 1;
        self.series.write()
    }
}

/// Builds the simulation (refusing bad input before anything is written), settles it under
/// gravity if asked, and runs it to the end time.
pub fn run(scene: Scene, opts: &RunOptions) -> Result<RunOutcome, RunError> {
    run_with(scene, opts, |_| {})
}

/// As `run`, calling `on_output` with the state at every output time (t = 0 included), whether
/// or not VTU frames are written.
pub fn run_with(
    scene: Scene,
    opts: &RunOptions,
    mut on_output: impl FnMut(&Simulation),
) -> Result<RunOutcome, RunError> {
    let started = Instant::now();
    let mut sim = Simulation::new(scene)?;
    let dir = &opts.out_dir;
    let folder = if opts.frames {
        dir.join("frames")
    } else {
        dir.clone()
    };
    std::fs::create_dir_all(&folder).map_err(OutputError::io(&folder))?;
    let name = sim.scene.name.clone();
    let mut progress = Progress::new(&name, opts.quiet);
    progress.println(&format!(
        "{name}: {} soil, {} water, {} wall particles; output in {}",
        sim.soil.len(),
        sim.water.len(),
        sim.walls.len(),
        dir.display()
    ));
    let mut breakdown = None;
    let mut io_error = None;
    let mut ramp_progress = Progress::new(&format!("{name} (gravity ramp)"), opts.quiet);
    let mut ramp_steps = 0;
    if let Err(b) = sim.settle_under_gravity(|t, end| {
        ramp_steps += 1;
        ramp_progress.update(t, end, ramp_steps)
    }) {
        breakdown = Some(b);
    }
    ramp_progress.finish();
    let case = sim.scene.case.clone();
    let end = case.time.end;
    let probe_dt = case
        .time
        .probe_interval
        .unwrap_or(case.time.output_interval / 10.0);
    let mut frames = Frames {
        dir: dir.clone(),
        series: Series::new(dir.join(format!("{name}.pvd"))),
        count: 0,
    };
    let mut probes =
        ProbeWriters::create(&dir.join("probes"), &case.probe, |set| case.front_set(set));
    let dx = sim.spacing();
    if breakdown.is_none() {
        let mut next_frame = 0.0;
        let mut next_probe = 0.0;
        let max_steps = case.time.max_steps.unwrap_or(u64::MAX);
        loop {
            let t_out = Instant::now();
            if sim.time >= next_frame - 1e-12 * end {
                // the probe lines so far reach the disk with each frame
                let flushed = probes.as_mut().map_or(Ok(()), |p| p.flush());
                let written = if opts.frames {
                    frames.write(&sim)
                } else {
                    Ok(())
                };
                if let Err(e) = flushed.and(written) {
                    io_error = Some(e);
                    break;
                }
                on_output(&sim);
                next_frame += case.time.output_interval;
            }
            if sim.time >= next_probe - 1e-12 * end {
                if let Ok(p) = probes.as_mut() {
                    if let Err(e) = p.sample(sim.time, &sim.soil, &sim.water, &sim.kernel, dx) {
                        io_error = Some(e);
                        break;
                    }
                }
                // probes sample at the first step end at or after each probe time (the CSV
                // carries the actual time); they do not shorten steps as frames do, which on
                // the 1 m × 2 m dam break cost a third more steps
                while next_probe <= sim.time + 1e-12 * end {
                    next_probe += probe_dt;
                }
            }
            sim.timers.output += t_out.elapsed().as_secs_f64();
            if sim.time >= end * (1.0 - 1e-12) || sim.steps >= max_steps {
                break;
            }
            let stop = next_frame.min(end);
            if let Err(b) = sim.step(stop) {
                breakdown = Some(b);
                break;
            }
            progress.update(sim.time, end, sim.steps);
        }
    }
    progress.finish();
    if let Err(e) = probes.and_then(|mut p| p.flush()) {
        io_error.get_or_insert(e);
    }
    let wall = started.elapsed().as_secs_f64();
    let (finished, reason, message) = match (&breakdown, &io_error) {
        (Some(b), _) => (false, b.exit_reason().to_string(), b.to_string()),
        (None, Some(e)) => (false, "io_error".to_string(), e.to_string()),
        (None, None) if sim.time >= end * (1.0 - 1e-12) => {
            (true, "end_time".to_string(), String::new())
        }
        (None, None) => (false, "max_steps".to_string(), String::new()),
    };
    let mut summary = summarise(&sim, finished, &reason, message, wall);
    summary.breakdown = breakdown.as_ref().map(|b| BreakdownReport {
        step: b.at().0,
        time_s: b.at().1,
        particle: b.culprit().cloned(),
    });
    if let Err(e) = write_summary(dir, &summary) {
        io_error.get_or_insert(e);
    }
    match io_error {
        Some(e) => Err(e.into()),
        None => Ok(RunOutcome {
            summary,
            breakdown,
            simulation: sim,
        }),
    }
}
