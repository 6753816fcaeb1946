//! Running a case: the time loop with frames, probes, progress and `summary.json`.

use crate::checkpoint;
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
    /// Write a checkpoint to `out_dir/checkpoint/` at the first step end past every multiple
    /// of this simulated time (s); `None`: never.
    pub checkpoint_every: Option<f64>,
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
    /// The dry soil's largest energy gain over the run beyond the work of gravity, loads and
    /// the artificial stress, as a share of its energy scale (`integrate::EnergyBudget`; ≥ 0,
    /// absent with water): tiny in a sound run; a run stops above
    /// `integrate::MAX_ENERGY_GAIN`.
    pub energy_gain_max: Option<f64>,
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
    /// A checkpoint that cannot be resumed from: nothing was written.
    #[error(transparent)]
    Checkpoint(#[from] checkpoint::CheckpointError),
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
        energy_gain_max: sim.energy.map(|e| e.largest_gain),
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

/// Where the time loop stands: the next frame, probe sample and checkpoint times.
struct Clock {
    next_frame: f64,
    next_probe: f64,
    next_checkpoint: f64,
}

/// What the time loop writes to.
struct Outputs {
    frames: Frames,
    probes: Result<ProbeWriters, OutputError>,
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
    // a checkpoint left by an earlier run into this folder is not this run's
    let stale = checkpoint_path(dir);
    if stale.exists() {
        std::fs::remove_file(&stale).map_err(OutputError::io(&stale))?;
    }
    let folder = if opts.frames {
        dir.join("frames")
    } else {
        dir.clone()
    };
    std::fs::create_dir_all(&folder).map_err(OutputError::io(&folder))?;
    let name = sim.scene.name.clone();
    let progress = Progress::new(&name, opts.quiet);
    progress.println(&format!(
        "{name}: {} soil, {} water, {} wall particles; output in {}",
        sim.soil.len(),
        sim.water.len(),
        sim.walls.len(),
        dir.display()
    ));
    let mut breakdown = None;
    let mut ramp_progress = Progress::new(&format!("{name} (gravity ramp)"), opts.quiet);
    let mut ramp_steps = 0;
    if let Err(b) = sim.settle_under_gravity(|t, end| {
        ramp_steps += 1;
        ramp_progress.update(t, end, ramp_steps)
    }) {
        breakdown = Some(b);
    }
    ramp_progress.finish();
    let case = &sim.scene.case;
    let outputs = Outputs {
        frames: Frames {
            dir: dir.clone(),
            series: Series::new(dir.join(format!("{name}.pvd"))),
            count: 0,
        },
        probes: ProbeWriters::create(&dir.join("probes"), &case.probe, |set| case.front_set(set)),
    };
    let clock = Clock {
        next_frame: 0.0,
        next_probe: 0.0,
        next_checkpoint: opts.checkpoint_every.unwrap_or(f64::INFINITY),
    };
    let looped = TimeLoop {
        sim,
        opts,
        outputs,
        progress,
    };
    looped.run(clock, breakdown, started, &mut on_output)
}

/// Continues the run whose output folder `dir` holds a checkpoint
/// ([`checkpoint::Writer`]): reloads its case (refused if the file changed since), restores
/// the state, cuts the probe files back to the checkpoint and runs to the end time.
pub fn resume(dir: &Path, quiet: bool) -> Result<RunOutcome, RunError> {
    let started = Instant::now();
    let mut r = checkpoint::Reader::open(&checkpoint_path(dir))?;
    let header = Header::read(&mut r)?;
    let scene = Scene::load(&header.case_path, &header.overrides)?;
    if header.case_fingerprint != case_fingerprint(&scene) {
        return Err(RunError::Checkpoint(checkpoint::CheckpointError::Invalid(
            format!(
                "the case {} (with its overrides) changed since the checkpoint was written",
                header.case_path.display()
            ),
        )));
    }
    let every = r.f64("checkpoint_every")?;
    let frames = r.u64("frames")? != 0;
    let mut sim = Simulation::new(scene)?;
    sim.read_state(&mut r)?;
    let clock = r.f64s("run.clock")?;
    let [next_frame, next_probe, next_checkpoint] = clock[..] else {
        return Err(checkpoint::CheckpointError::Invalid("bad run clock".into()).into());
    };
    let count = r.u64("run.frames")? as usize;
    let entries = read_series(&mut r)?;
    let lengths = r.u64s("run.probe_lengths")?;
    r.finish()?;
    let name = sim.scene.name.clone();
    let case = &sim.scene.case;
    if lengths.len() != case.probe.len() {
        return Err(checkpoint::CheckpointError::mismatch("probe files").into());
    }
    let outputs = Outputs {
        frames: Frames {
            dir: dir.to_path_buf(),
            series: Series::with_entries(dir.join(format!("{name}.pvd")), entries),
            count,
        },
        probes: ProbeWriters::reopen(
            &dir.join("probes"),
            &case.probe,
            |set| case.front_set(set),
            &lengths,
        ),
    };
    let opts = RunOptions {
        out_dir: dir.to_path_buf(),
        quiet,
        frames,
        checkpoint_every: Some(every),
    };
    let progress = Progress::new(&name, quiet);
    progress.println(&format!(
        "{name}: resumed at t = {:.4} s, step {}",
        sim.time, sim.steps
    ));
    let looped = TimeLoop {
        sim,
        opts: &opts,
        outputs,
        progress,
    };
    let clock = Clock {
        next_frame,
        next_probe,
        next_checkpoint,
    };
    looped.run(clock, None, started, &mut |_| {})
}

/// Test hook: a run exits (code 9, writing nothing more) right after this step, as if killed.
pub const ABORT_AT_STEP: &str = "GEOSPH_TEST_ABORT_AT_STEP";

/// The first entries of a checkpoint: which case it belongs to, and its simulated time.
struct Header {
    case_path: PathBuf,
    overrides: Vec<String>,
    case_fingerprint: u64,
    time: f64,
}

impl Header {
    fn read(r: &mut checkpoint::Reader) -> Result<Header, checkpoint::CheckpointError> {
        Ok(Header {
            case_path: PathBuf::from(r.text("case_path")?),
            overrides: (r.text("overrides")?.lines()).map(String::from).collect(),
            case_fingerprint: r.u64("case_fingerprint")?,
            time: r.f64("checkpoint_time")?,
        })
    }
}

/// The simulated time of the checkpoint in `dir`.
pub fn checkpoint_time(dir: &Path) -> Result<f64, checkpoint::CheckpointError> {
    let mut r = checkpoint::Reader::open(&checkpoint_path(dir))?;
    Ok(Header::read(&mut r)?.time)
}

/// The checkpoint of the run writing to `dir`.
pub fn checkpoint_path(dir: &Path) -> PathBuf {
    dir.join("checkpoint").join("state.bin")
}

/// A fingerprint of the case as loaded (file and overrides, resolved).
fn case_fingerprint(scene: &Scene) -> u64 {
    let text = serde_json::to_string(&scene.case).expect("a case file serialises");
    checkpoint::fingerprint(text.as_bytes())
}

fn read_series(
    r: &mut checkpoint::Reader,
) -> Result<Vec<(f64, usize, String, String)>, checkpoint::CheckpointError> {
    let times = r.f64s("run.series_times")?;
    let parts = r.u64s("run.series_parts")?;
    let names = r.text("run.series_names")?;
    let files = r.text("run.series_files")?;
    let entries: Vec<_> = (times
        .iter()
        .zip(&parts)
        .zip(names.lines().zip(files.lines())))
    .map(|((&t, &p), (n, f))| (t, p as usize, n.to_string(), f.to_string()))
    .collect();
    if entries.len() != times.len() {
        return Err(checkpoint::CheckpointError::Invalid(
            "bad frame series".into(),
        ));
    }
    Ok(entries)
}

/// The time loop and what it writes to.
struct TimeLoop<'a> {
    sim: Simulation,
    opts: &'a RunOptions,
    outputs: Outputs,
    progress: Progress,
}

impl TimeLoop<'_> {
    /// Writes the checkpoint: the case, the simulation's state and the loop's.
    fn write_checkpoint(&mut self, clock: &Clock, every: f64) -> Result<(), OutputError> {
        let (sim, out) = (&self.sim, &mut self.outputs);
        let mut w = checkpoint::Writer::default();
        // absolute, so that `resume` works from any folder
        let case_path = std::fs::canonicalize(&sim.scene.path).unwrap_or(sim.scene.path.clone());
        w.text("case_path", &case_path.to_string_lossy());
        w.text("overrides", &sim.scene.overrides.join("\n"));
        w.u64("case_fingerprint", case_fingerprint(&sim.scene));
        w.f64("checkpoint_time", sim.time);
        w.f64("checkpoint_every", every);
        w.u64("frames", u64::from(self.opts.frames));
        sim.write_state(&mut w);
        w.f64s(
            "run.clock",
            &[clock.next_frame, clock.next_probe, clock.next_checkpoint],
        );
        w.u64("run.frames", out.frames.count as u64);
        let entries = out.frames.series.entries();
        w.f64s(
            "run.series_times",
            &entries.iter().map(|e| e.0).collect::<Vec<_>>(),
        );
        w.u64s(
            "run.series_parts",
            &entries.iter().map(|e| e.1 as u64).collect::<Vec<_>>(),
        );
        let column = |f: fn(&(f64, usize, String, String)) -> &str| {
            entries.iter().map(f).collect::<Vec<_>>().join("\n")
        };
        w.text("run.series_names", &column(|e| &e.2));
        w.text("run.series_files", &column(|e| &e.3));
        // probe files that failed to open end the run with that error: no checkpoint then
        let Ok(probes) = out.probes.as_mut() else {
            return Ok(());
        };
        probes.flush()?;
        let lengths = probes.lengths()?;
        w.u64s("run.probe_lengths", &lengths);
        let path = checkpoint_path(&self.opts.out_dir);
        let folder = path.parent().expect("a file in a folder");
        std::fs::create_dir_all(folder).map_err(OutputError::io(folder))?;
        let bytes = w.into_bytes();
        crate::output::write_atomically(&path, |tmp| {
            std::fs::write(tmp, &bytes).map_err(OutputError::io(&path))
        })
    }

    /// Runs from `clock` to the end time (or the first breakdown), then writes the summary.
    fn run(
        mut self,
        mut clock: Clock,
        mut breakdown: Option<Breakdown>,
        started: Instant,
        on_output: &mut dyn FnMut(&Simulation),
    ) -> Result<RunOutcome, RunError> {
        let mut io_error = None;
        let case = self.sim.scene.case.clone();
        let end = case.time.end;
        let probe_dt = case
            .time
            .probe_interval
            .unwrap_or(case.time.output_interval / 10.0);
        let dx = self.sim.spacing();
        let every = self.opts.checkpoint_every.unwrap_or(f64::INFINITY);
        let abort_at = std::env::var(ABORT_AT_STEP)
            .ok()
            .and_then(|s| s.parse::<u64>().ok());
        if breakdown.is_none() {
            let max_steps = case.time.max_steps.unwrap_or(u64::MAX);
            loop {
                let sim = &self.sim;
                let t_out = Instant::now();
                if sim.time >= clock.next_frame - 1e-12 * end {
                    // the probe lines so far reach the disk with each frame
                    let probes = &mut self.outputs.probes;
                    let flushed = probes.as_mut().map_or(Ok(()), |p| p.flush());
                    let written = if self.opts.frames {
                        self.outputs.frames.write(sim)
                    } else {
                        Ok(())
                    };
                    if let Err(e) = flushed.and(written) {
                        io_error = Some(e);
                        break;
                    }
                    on_output(sim);
                    clock.next_frame += case.time.output_interval;
                }
                if sim.time >= clock.next_probe - 1e-12 * end {
                    if let Ok(p) = self.outputs.probes.as_mut() {
                        if let Err(e) = p.sample(sim.time, &sim.soil, &sim.water, &sim.kernel, dx) {
                            io_error = Some(e);
                            break;
                        }
                    }
                    // probes sample at the first step end at or after each probe time (the CSV
                    // carries the actual time); they do not shorten steps as frames do, which on
                    // the 1 m × 2 m dam break cost a third more steps
                    while clock.next_probe <= sim.time + 1e-12 * end {
                        clock.next_probe += probe_dt;
                    }
                }
                let done = sim.time >= end * (1.0 - 1e-12) || sim.steps >= max_steps;
                if !done && sim.time >= clock.next_checkpoint - 1e-12 * end {
                    // at the first step end past each interval: steps are never shortened for it
                    while clock.next_checkpoint <= self.sim.time + 1e-12 * end {
                        clock.next_checkpoint += every;
                    }
                    if let Err(e) = self.write_checkpoint(&clock, every) {
                        io_error = Some(e);
                        break;
                    }
                }
                self.sim.timers.output += t_out.elapsed().as_secs_f64();
                if done {
                    break;
                }
                let stop = clock.next_frame.min(end);
                if let Err(b) = self.sim.step(stop) {
                    breakdown = Some(b);
                    break;
                }
                self.progress.update(self.sim.time, end, self.sim.steps);
                if abort_at == Some(self.sim.steps) {
                    std::process::exit(9);
                }
            }
        }
        self.progress.finish();
        if let Err(e) = self.outputs.probes.and_then(|mut p| p.flush()) {
            io_error.get_or_insert(e);
        }
        finish(self.sim, &self.opts.out_dir, breakdown, io_error, started)
    }
}

/// The summary of a run that ended (with its breakdown or output error, if any).
fn finish(
    sim: Simulation,
    dir: &Path,
    breakdown: Option<Breakdown>,
    mut io_error: Option<OutputError>,
    started: Instant,
) -> Result<RunOutcome, RunError> {
    let end = sim.scene.case.time.end;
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
