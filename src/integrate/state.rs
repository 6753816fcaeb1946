//! A simulation's evolving state to and from a checkpoint ([`crate::checkpoint`]): every
//! particle array, the clock and counters, the neighbour search's reference positions and the
//! fluid stage's statistics, the walls' extrapolated stress and velocity (refreshed only by
//! steps that move soil). Everything else (wall geometry, materials, kernels, loads) is rebuilt
//! from the case, and what each step recomputes from the particles (neighbour lists, the
//! coupling's skeleton) is not stored. Wall-clock timers are not stored either.

use super::{EnergyBudget, RampReport, Simulation, StepLimit};
use crate::checkpoint::{CheckpointError, Reader, Writer};
use crate::particles::{FluidSet, SoilSet};

/// Integers widened for the checkpoint.
fn wide<T: Copy + Into<u64>>(values: &[T]) -> Vec<u64> {
    values.iter().map(|&v| v.into()).collect()
}

fn write_soil(w: &mut Writer, s: &SoilSet<2>) {
    w.vectors("soil.position", &s.position);
    w.vectors("soil.initial_position", &s.initial_position);
    w.vectors("soil.velocity", &s.velocity);
    w.f64s("soil.density", &s.density);
    w.f64s("soil.mass", &s.mass);
    w.matrices("soil.stress", &s.stress);
    w.f64s("soil.plastic_strain", &s.plastic_strain);
    w.u64s("soil.material", &wide(&s.material));
    w.f64s("soil.held_until", &s.held_until);
    w.f64s("soil.saturation", &s.saturation);
    w.f64s("soil.pore_pressure", &s.pore_pressure);
    w.f64s("soil.excess_pore_pressure", &s.excess_pore_pressure);
    w.f64s("soil.grain_density", &s.grain_density);
    w.u64s("soil.id", &wide(&s.id));
}

fn read_soil(r: &mut Reader) -> Result<SoilSet<2>, CheckpointError> {
    let s = SoilSet {
        position: r.vectors("soil.position")?,
        initial_position: r.vectors("soil.initial_position")?,
        velocity: r.vectors("soil.velocity")?,
        density: r.f64s("soil.density")?,
        mass: r.f64s("soil.mass")?,
        stress: r.matrices("soil.stress")?,
        plastic_strain: r.f64s("soil.plastic_strain")?,
        material: (r.u64s("soil.material")?.into_iter())
            .map(|m| u16::try_from(m).map_err(|_| CheckpointError::mismatch("material index")))
            .collect::<Result<_, _>>()?,
        held_until: r.f64s("soil.held_until")?,
        saturation: r.f64s("soil.saturation")?,
        pore_pressure: r.f64s("soil.pore_pressure")?,
        excess_pore_pressure: r.f64s("soil.excess_pore_pressure")?,
        grain_density: r.f64s("soil.grain_density")?,
        id: ids(r.u64s("soil.id")?)?,
    };
    let n = s.position.len();
    let lengths = [
        s.initial_position.len(),
        s.velocity.len(),
        s.density.len(),
        s.mass.len(),
        s.stress.len(),
        s.plastic_strain.len(),
        s.material.len(),
        s.held_until.len(),
        s.saturation.len(),
        s.pore_pressure.len(),
        s.excess_pore_pressure.len(),
        s.grain_density.len(),
        s.id.len(),
    ];
    same_lengths(n, &lengths, "soil arrays")?;
    Ok(s)
}

/// Every array of a particle set holds `n` values.
fn same_lengths(n: usize, lengths: &[usize], what: &str) -> Result<(), CheckpointError> {
    if lengths.iter().all(|&l| l == n) {
        Ok(())
    } else {
        Err(CheckpointError::mismatch(what))
    }
}

fn ids(raw: Vec<u64>) -> Result<Vec<u32>, CheckpointError> {
    raw.into_iter()
        .map(|i| u32::try_from(i).map_err(|_| CheckpointError::mismatch("particle ids")))
        .collect()
}

fn write_water(w: &mut Writer, f: &FluidSet<2>) {
    w.vectors("water.position", &f.position);
    w.vectors("water.velocity", &f.velocity);
    w.f64s("water.density", &f.density);
    w.f64s("water.mass", &f.mass);
    w.f64s("water.pressure", &f.pressure);
    w.f64s("water.porosity", &f.porosity);
    w.u64s("water.free_surface", &wide(&f.free_surface));
    w.vectors("water.skeleton_velocity", &f.skeleton_velocity);
    w.u64s("water.id", &wide(&f.id));
}

fn read_water(r: &mut Reader) -> Result<FluidSet<2>, CheckpointError> {
    let f = FluidSet {
        position: r.vectors("water.position")?,
        velocity: r.vectors("water.velocity")?,
        density: r.f64s("water.density")?,
        mass: r.f64s("water.mass")?,
        pressure: r.f64s("water.pressure")?,
        porosity: r.f64s("water.porosity")?,
        free_surface: (r.u64s("water.free_surface")?.into_iter())
            .map(|b| b != 0)
            .collect(),
        skeleton_velocity: r.vectors("water.skeleton_velocity")?,
        id: ids(r.u64s("water.id")?)?,
    };
    let mut lengths = vec![
        f.velocity.len(),
        f.density.len(),
        f.mass.len(),
        f.pressure.len(),
        f.porosity.len(),
        f.free_surface.len(),
        f.id.len(),
    ];
    // the skeleton's velocity at the water is empty without soil
    if !f.skeleton_velocity.is_empty() {
        lengths.push(f.skeleton_velocity.len());
    }
    same_lengths(f.position.len(), &lengths, "water arrays")?;
    Ok(f)
}

/// The ramp's report as ten numbers (NaN-safe: stored as bits).
fn ramp_numbers(r: &RampReport) -> [f64; 10] {
    [
        r.ramp_time_s,
        r.settle_time_s,
        r.damping_per_s,
        r.steps as f64,
        r.kinetic_energy_ratio,
        r.max_plastic_strain,
        r.max_displacement_m,
        r.third_quarter_displacement_m,
        r.last_quarter_displacement_m,
        r.last_quarter_mean_displacement_m,
    ]
}

fn ramp_from(v: &[f64]) -> Result<Option<RampReport>, CheckpointError> {
    match v.len() {
        0 => return Ok(None),
        10 => {}
        _ => return Err(CheckpointError::mismatch("ramp report")),
    }
    Ok(Some(RampReport {
        ramp_time_s: v[0],
        settle_time_s: v[1],
        damping_per_s: v[2],
        steps: v[3] as u64,
        kinetic_energy_ratio: v[4],
        max_plastic_strain: v[5],
        max_displacement_m: v[6],
        third_quarter_displacement_m: v[7],
        last_quarter_displacement_m: v[8],
        last_quarter_mean_displacement_m: v[9],
    }))
}

impl Simulation {
    /// Writes the state that the case does not determine (see the module documentation).
    pub fn write_state(&self, w: &mut Writer) {
        write_soil(w, &self.soil);
        write_water(w, &self.water);
        w.f64("time", self.time);
        w.u64("steps", self.steps);
        w.f64s("dt_range", &[self.dt_min, self.dt_max]);
        w.u64s("steps_by_limit", &self.steps_by_limit);
        w.f64s(
            "ramp_state",
            &[self.damping, self.gravity_scale, self.max_acceleration],
        );
        w.vectors("positions_at_search", &self.positions_at_search);
        w.f64s(
            "ramp",
            &self.ramp.iter().flat_map(ramp_numbers).collect::<Vec<_>>(),
        );
        w.f64s(
            "energy",
            &(self.energy.iter())
                .flat_map(|e| [e.start, e.external_work, e.scale, e.largest_gain])
                .collect::<Vec<_>>(),
        );
        w.u64("water_escaped", self.water_escaped);
        w.f64("water_escape_speed_max", self.water_escape_speed_max);
        // refreshed only by steps that move the soil: kept from the last one
        w.matrices("walls.stress", &self.walls.stress);
        w.vectors("walls.velocity", &self.walls.velocity);
        if let Some(fluid) = &self.fluid_stage {
            fluid.write_state(w);
        }
    }

    /// Restores what [`Simulation::write_state`] wrote into a simulation freshly built from the
    /// same case, and the neighbour lists of the last search (none yet where the soil has not
    /// moved: the first step that moves it searches).
    pub fn read_state(&mut self, r: &mut Reader) -> Result<(), CheckpointError> {
        let soil = read_soil(r)?;
        let water = read_water(r)?;
        if soil.len() != self.soil.len() || water.len() > self.water.len() {
            return Err(CheckpointError::mismatch("particle count"));
        }
        (self.soil, self.water) = (soil, water);
        self.time = r.f64("time")?;
        self.steps = r.u64("steps")?;
        let dt = r.f64s("dt_range")?;
        let limits = r.u64s("steps_by_limit")?;
        let ramp_state = r.f64s("ramp_state")?;
        if dt.len() != 2 || limits.len() != StepLimit::ALL.len() || ramp_state.len() != 3 {
            return Err(CheckpointError::mismatch("clock"));
        }
        (self.dt_min, self.dt_max) = (dt[0], dt[1]);
        self.steps_by_limit.copy_from_slice(&limits);
        (self.damping, self.gravity_scale, self.max_acceleration) =
            (ramp_state[0], ramp_state[1], ramp_state[2]);
        self.positions_at_search = r.vectors("positions_at_search")?;
        let searched = !self.positions_at_search.is_empty();
        if searched && self.positions_at_search.len() != self.soil.len() {
            return Err(CheckpointError::mismatch("neighbour search"));
        }
        self.ramp = ramp_from(&r.f64s("ramp")?)?;
        self.energy = match (r.f64s("energy")?.as_slice(), self.energy) {
            (&[start, external_work, scale, largest_gain], Some(_)) => Some(EnergyBudget {
                start,
                external_work,
                scale,
                largest_gain,
            }),
            ([], None) => None,
            _ => return Err(CheckpointError::mismatch("energy balance")),
        };
        self.water_escaped = r.u64("water_escaped")?;
        self.water_escape_speed_max = r.f64("water_escape_speed_max")?;
        let (stress, velocity) = (r.matrices("walls.stress")?, r.vectors("walls.velocity")?);
        if stress.len() != self.walls.len() || velocity.len() != self.walls.len() {
            return Err(CheckpointError::mismatch("walls"));
        }
        (self.walls.stress, self.walls.velocity) = (stress, velocity);
        if let Some(fluid) = self.fluid_stage.as_mut() {
            fluid.read_state(r)?;
        }
        if searched {
            self.build_neighbour_lists();
        }
        Ok(())
    }
}
