//! The dry soil's energy balance, a blow-up detector that needs no speed bound.
//!
//! Gravity and surface loads are the only physical sources of energy of a dry soil body between
//! fixed walls; plastic flow, artificial viscosity and wall friction only dissipate. The
//! artificial stress (Gray et al. 2001) is a numerical force that stores no energy, and is
//! counted as a source too. So the kinetic energy K = Σ ½ m v² plus the elastic strain energy
//! U = Σ (m/ρ) w(σ) cannot exceed their value at the start plus the work
//! W = Σ_steps Σ m (g + a_load + a_art)·Δx done since. An explicit
//! step past its stability limit creates energy from nothing, and the gain
//! G = K + U − (K0 + U0) − W shows it although the particles stay inside the domain and below
//! any speed bound. G is measured against M g L + K0 + U0 + max(W, 0) (M g L: the soil's weight
//! times its extent along gravity, the potential energy a slide can release).
//!
//! Not paired exactly, so left in G as small numerical terms: the explicit Jaumann update's
//! O(Δt²) growth of the stress norm, the wall pairs, whose velocity gradient uses the
//! extrapolated wall velocity while their momentum uses the wall stress, and the normalisation
//! K⁻¹ of the velocity gradient where the kernel is cut (the stress power uses it, the momentum
//! sweep's plain form does not).

use crate::particles::{kinetic_energy, SoilSet};
use crate::soil::MaterialModel;
use nalgebra::Vector2;

/// A gain above this share of the scale is energy the run created: a blow-up. Sound runs keep
/// the gain near or below zero (their energy dissipates); `validation/data/calibration.csv`
/// names the runs that set it.
pub const MAX_ENERGY_GAIN: f64 = 0.05;

/// The running balance since the budget's start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyBudget {
    /// K0 + U0 (J per metre of thickness).
    pub start: f64,
    /// W: the work of gravity, surface loads and the artificial stress since the start (J/m).
    pub external_work: f64,
    /// M g L + K0 + U0 (J/m), the budget's scale before the work done.
    pub scale: f64,
    /// The largest share [`EnergyBudget::gain`] seen so far (0 at the start).
    pub largest_gain: f64,
}

impl EnergyBudget {
    /// A budget starting from the soil's present state, under gravity `g`.
    pub fn new(soil: &SoilSet<2>, materials: &[MaterialModel], g: &Vector2<f64>) -> Self {
        let down = g.try_normalize(0.0).unwrap_or_default();
        let depth = soil.position.iter().map(|x| x.dot(&down));
        let (lo, hi) = depth.fold((f64::INFINITY, f64::NEG_INFINITY), |r, d| {
            (r.0.min(d), r.1.max(d))
        });
        let mass: f64 = soil.mass.iter().sum();
        let start = kinetic_energy(&soil.mass, &soil.velocity) + elastic(soil, materials);
        EnergyBudget {
            start,
            external_work: 0.0,
            scale: mass * g.norm() * (hi - lo).max(0.0) + start,
            largest_gain: 0.0,
        }
    }

    /// Adds the work of the accelerations `external` (gravity, loads, artificial stress) over
    /// one particle's displacement `dx`.
    #[inline]
    pub fn add_work(&mut self, mass: f64, external: &Vector2<f64>, dx: &Vector2<f64>) {
        self.external_work += mass * external.dot(dx);
    }

    /// G / (scale + max(W, 0)) now; 0 while nothing has energy (no gravity, no motion, no
    /// stress, no work done).
    pub fn gain(&self, soil: &SoilSet<2>, materials: &[MaterialModel]) -> f64 {
        let g = kinetic_energy(&soil.mass, &soil.velocity) + elastic(soil, materials)
            - self.start
            - self.external_work;
        let scale = self.scale + self.external_work.max(0.0);
        if scale > 0.0 {
            g / scale
        } else {
            0.0
        }
    }
}

fn elastic(soil: &SoilSet<2>, materials: &[MaterialModel]) -> f64 {
    (0..soil.len())
        .map(|i| {
            let volume = soil.mass[i] / soil.density[i];
            volume * materials[soil.material[i] as usize].strain_energy_density(&soil.stress[i])
        })
        .sum()
}
