//! Initial stress states: geostatic (K0) and the gravity ramp.

use super::{Breakdown, Simulation};
use crate::scene::{CaseError, InitialStress};
use crate::soil::bui2008_drucker_prager::yield_function;
use nalgebra::Matrix3;
use std::collections::HashMap;

/// What the gravity ramp did before the run proper started.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct RampReport {
    pub ramp_time_s: f64,
    pub settle_time_s: f64,
    pub damping_per_s: f64,
    pub steps: u64,
    /// Kinetic energy at the end of settling over its peak during the ramp.
    pub kinetic_energy_ratio: f64,
    /// Largest accumulated plastic strain reached while settling (reset to zero afterwards).
    pub max_plastic_strain: f64,
    /// Largest displacement while settling (reset to zero afterwards).
    pub max_displacement_m: f64,
    /// Largest displacement over the third and over the last quarter of the settling time: a
    /// soil at rest shows decaying increments, a failing one steady (or growing) ones.
    pub third_quarter_displacement_m: f64,
    pub last_quarter_displacement_m: f64,
    /// Mean particle displacement over the last quarter of the settling time.
    pub last_quarter_mean_displacement_m: f64,
}

impl RampReport {
    /// The report of a ramp that broke down before its end: every measure unknown (NaN).
    pub fn unfinished() -> Self {
        RampReport {
            ramp_time_s: f64::NAN,
            settle_time_s: f64::NAN,
            damping_per_s: f64::NAN,
            steps: 0,
            kinetic_energy_ratio: f64::NAN,
            max_plastic_strain: f64::NAN,
            max_displacement_m: f64::NAN,
            third_quarter_displacement_m: f64::NAN,
            last_quarter_displacement_m: f64::NAN,
            last_quarter_mean_displacement_m: f64::NAN,
        }
    }
}

/// σ_yy = −g Σ ρ dz over the soil above each particle in its lattice column (half its own
/// cell included), σ_xx = σ_zz = K0 σ_yy; K0 = 1 − sin φ (Jaky) unless given, ν/(1−ν) for a
/// linear elastic material. σ is the effective stress: saturated soil weighs its buoyant
/// (1 − n)(ρs − ρw) (the pore water carries the rest as hydrostatic pressure), soil above the
/// water its dry (1 − n) ρs. Refused when a particle's state lies outside its yield surface.
pub(super) fn apply_geostatic(sim: &mut Simulation) -> Result<(), CaseError> {
    let InitialStress::Geostatic { k0 } = sim.scene.case.initial_stress else {
        return Ok(());
    };
    let dx = sim.spacing();
    let g = -sim.gravity.y;
    let rho_w = sim.scene.case.water_material.density;
    let buoyancy: Vec<f64> = (sim.scene.case.material.iter())
        .map(|m| m.pores().map_or(0.0, |p| (1.0 - p.porosity) * rho_w))
        .collect();
    let soil = &mut sim.soil;
    let mut columns: HashMap<i64, Vec<usize>> = HashMap::new();
    for (i, x) in soil.position.iter().enumerate() {
        columns
            .entry((x.x / dx).floor() as i64)
            .or_default()
            .push(i);
    }
    let stage = sim.soil_stage.as_ref().expect("soil present");
    let mut column_keys: Vec<_> = columns.keys().copied().collect();
    column_keys.sort();
    for key in column_keys {
        let column = columns.get_mut(&key).expect("key from map");
        column.sort_by(|&a, &b| soil.position[b].y.total_cmp(&soil.position[a].y));
        let mut sigma_v = 0.0;
        for &i in column.iter() {
            let lift = soil.saturation[i] * buoyancy[soil.material[i] as usize];
            let half = 0.5 * g * (soil.density[i] - lift) * dx;
            sigma_v -= half;
            let mat = &stage.materials[soil.material[i] as usize];
            let k0 = k0.unwrap_or_else(|| match mat.yield_criterion {
                Some(_) => 1.0 - mat.friction_angle.to_radians().sin(),
                None => mat.poisson_ratio / (1.0 - mat.poisson_ratio),
            });
            let sigma = Matrix3::from_diagonal(&nalgebra::Vector3::new(
                k0 * sigma_v,
                sigma_v,
                k0 * sigma_v,
            ));
            if let Some(dp) = &mat.yield_criterion {
                let f = yield_function(dp, &sigma);
                if f > 1e-9 * sigma_v.abs() {
                    let sa = 3f64.sqrt() * dp.alpha_phi;
                    let hint = if dp.k_c == 0.0 {
                        format!(
                            "for c = 0 and this friction angle K0 must lie in [{:.3}, {:.3}]",
                            (1.0 - sa) / (1.0 + 2.0 * sa),
                            (1.0 + sa) / (1.0 - 2.0 * sa).max(1e-12)
                        )
                    } else {
                        "choose a K0 nearer 1".to_string()
                    };
                    return Err(CaseError::Invalid {
                        file: sim.scene.path.clone(),
                        key: "initial_stress.k0".into(),
                        reason: format!(
                            "K0 = {k0:.3} puts the soil at ({:.3}, {:.3}) m outside the \
                             Drucker-Prager yield surface (f = {f:.3e} Pa); {hint}, or start \
                             with kind = \"gravity_ramp\"",
                            soil.position[i].x, soil.position[i].y
                        ),
                    });
                }
            }
            soil.stress[i] = sigma;
            sigma_v -= half;
        }
    }
    Ok(())
}

impl Simulation {
    /// The `gravity_ramp` start: gravity rises linearly from 0 to g over the ramp time, is held
    /// over the settling time, with velocity damping a −= ζ v throughout. Defaults follow the
    /// fundamental shear period of the soil body, T1 = 4H/c_s (H its height): ramp 2 T1,
    /// settle 2 T1, ζ = 2π/T1 (half the critical damping of that mode). Afterwards velocities,
    /// displacements, plastic strain and the clock are reset: the run starts at rest from the
    /// settled stress. Does nothing for the other starts.
    pub fn settle_under_gravity(&mut self, on_step: impl FnMut(f64, f64)) -> Result<(), Breakdown> {
        self.ramp_gravity(on_step)?;
        if self.ramp.is_some() {
            self.release_at_rest();
        }
        Ok(())
    }

    /// T1 = 4H/c_s: the fundamental shear period of the soil body (H its height plus one
    /// spacing, c_s the smallest shear-wave speed of its materials); infinite without soil.
    pub fn fundamental_shear_period(&self) -> f64 {
        let Some(stage) = &self.soil_stage else {
            return f64::INFINITY;
        };
        let (lo, hi) = self
            .soil
            .position
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x.y), hi.max(x.y))
            });
        let height = (hi - lo + self.spacing()).max(self.spacing());
        let c_s = stage
            .materials
            .iter()
            .map(|m| m.shear_wave_speed())
            .fold(f64::INFINITY, f64::min);
        4.0 * height / c_s
    }

    /// The ramp and settling of `settle_under_gravity`, leaving the settled state (velocities,
    /// displacements and plastic strain of the settling) in place for inspection.
    pub fn ramp_gravity(&mut self, mut on_step: impl FnMut(f64, f64)) -> Result<(), Breakdown> {
        let InitialStress::GravityRamp {
            ramp_time,
            settle_time,
            damping,
        } = self.scene.case.initial_stress
        else {
            return Ok(());
        };
        if self.soil_stage.is_none() {
            return Ok(());
        }
        let period = self.fundamental_shear_period();
        let ramp = ramp_time.unwrap_or(2.0 * period);
        let settle = settle_time.unwrap_or(2.0 * period);
        self.damping = damping.unwrap_or(2.0 * std::f64::consts::PI / period);
        let total = ramp + settle;
        let (mut ke_peak, mut ke): (f64, f64) = (0.0, 0.0);
        let start_steps = self.steps;
        let quarters = [ramp + 0.5 * settle, ramp + 0.75 * settle, total];
        let mut marks: Vec<Vec<nalgebra::Vector2<f64>>> = Vec::new();
        for stop in quarters {
            while self.time < stop * (1.0 - 1e-12) {
                self.gravity_scale = (self.time / ramp).min(1.0);
                self.step(stop)?;
                ke = self.kinetic_energy();
                ke_peak = ke_peak.max(ke);
                on_step(self.time, total);
            }
            marks.push(self.soil.position.clone());
        }
        let moved = |a: &[nalgebra::Vector2<f64>], b: &[nalgebra::Vector2<f64>]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).norm())
                .fold(0.0, f64::max)
        };
        self.ramp = Some(RampReport {
            ramp_time_s: ramp,
            settle_time_s: settle,
            damping_per_s: self.damping,
            steps: self.steps - start_steps,
            kinetic_energy_ratio: if ke_peak > 0.0 { ke / ke_peak } else { 0.0 },
            max_plastic_strain: self.soil.plastic_strain.iter().copied().fold(0.0, f64::max),
            max_displacement_m: self.max_displacement(),
            third_quarter_displacement_m: moved(&marks[1], &marks[0]),
            last_quarter_displacement_m: moved(&marks[2], &marks[1]),
            last_quarter_mean_displacement_m: marks[2]
                .iter()
                .zip(&marks[1])
                .map(|(x, y)| (x - y).norm())
                .sum::<f64>()
                / marks[2].len().max(1) as f64,
        });
        Ok(())
    }

    /// Starts the run proper from the current state at rest: gravity in full, no damping,
    /// clock, velocities, displacements and plastic strain reset.
    pub fn release_at_rest(&mut self) {
        self.damping = 0.0;
        self.gravity_scale = 1.0;
        self.time = 0.0;
        self.steps = 0;
        self.dt_min = f64::INFINITY;
        self.dt_max = 0.0;
        self.steps_by_limit = Default::default();
        let soil = &mut self.soil;
        soil.initial_position.clone_from(&soil.position);
        soil.velocity
            .iter_mut()
            .for_each(|v| *v = nalgebra::Vector2::zeros());
        soil.plastic_strain.iter_mut().for_each(|e| *e = 0.0);
        self.start_energy_budget();
    }
}
