//! Soil material constants derived from a case's material entry.

use crate::scene::{MaterialSpec, YieldMatch};
use nalgebra::Matrix3;

/// Drucker–Prager constants: yield f = α_φ I1 + √J2 − k_c, plastic potential g = α_ψ I1 + √J2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DruckerPrager {
    pub alpha_phi: f64,
    pub k_c: f64,
    pub alpha_psi: f64,
}

impl DruckerPrager {
    /// Bui et al. (2008) eq. 20: α_φ = tan φ / √(9 + 12 tan²φ), k_c = 3c / √(9 + 12 tan²φ), and α_ψ
    /// the same function of ψ; or the exact plane-strain match for ψ = 0: α = sin φ / 3, k = c cos φ.
    pub fn new(cohesion: f64, phi_deg: f64, psi_deg: f64, matching: YieldMatch) -> Self {
        let bui = |angle_deg: f64| {
            let t = angle_deg.to_radians().tan();
            (
                t / (9.0 + 12.0 * t * t).sqrt(),
                3.0 / (9.0 + 12.0 * t * t).sqrt(),
            )
        };
        let (alpha_psi, _) = bui(psi_deg);
        match matching {
            YieldMatch::Bui2008 => {
                let (alpha_phi, kc_per_c) = bui(phi_deg);
                DruckerPrager {
                    alpha_phi,
                    k_c: kc_per_c * cohesion,
                    alpha_psi,
                }
            }
            YieldMatch::PlaneStrainPsi0 => {
                let phi = phi_deg.to_radians();
                DruckerPrager {
                    alpha_phi: phi.sin() / 3.0,
                    k_c: cohesion * phi.cos(),
                    alpha_psi: psi_deg.to_radians().sin() / 3.0,
                }
            }
        }
    }
}

/// Elastic constants, density and (for soil) the yield criterion of one material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialModel {
    pub density: f64,
    pub bulk_modulus: f64,
    pub shear_modulus: f64,
    /// Poisson's ratio (kept for K0 = ν/(1−ν) and reports).
    pub poisson_ratio: f64,
    /// Friction angle (degrees; 0 for a linear elastic material).
    pub friction_angle: f64,
    pub cohesion: f64,
    /// `None` for a linear elastic material.
    pub yield_criterion: Option<DruckerPrager>,
}

impl MaterialModel {
    pub fn from_spec(spec: &MaterialSpec) -> Self {
        let elastic = |density: f64, e: f64, nu: f64| MaterialModel {
            density,
            bulk_modulus: e / (3.0 * (1.0 - 2.0 * nu)),
            shear_modulus: e / (2.0 * (1.0 + nu)),
            poisson_ratio: nu,
            friction_angle: 0.0,
            cohesion: 0.0,
            yield_criterion: None,
        };
        let density = spec.density();
        match spec {
            MaterialSpec::LinearElastic {
                youngs_modulus,
                poisson_ratio,
                ..
            } => elastic(density, *youngs_modulus, *poisson_ratio),
            MaterialSpec::DruckerPrager {
                youngs_modulus,
                poisson_ratio,
                cohesion,
                friction_angle,
                dilatancy_angle,
                yield_match,
                ..
            } => MaterialModel {
                friction_angle: *friction_angle,
                cohesion: *cohesion,
                yield_criterion: Some(DruckerPrager::new(
                    *cohesion,
                    *friction_angle,
                    *dilatancy_angle,
                    *yield_match,
                )),
                ..elastic(density, *youngs_modulus, *poisson_ratio)
            },
        }
    }

    pub fn density(&self) -> f64 {
        self.density
    }

    /// P-wave speed √((K + 4G/3)/ρ), the signal speed that limits the explicit time step.
    pub fn p_wave_speed(&self) -> f64 {
        ((self.bulk_modulus + 4.0 / 3.0 * self.shear_modulus) / self.density).sqrt()
    }

    /// Shear-wave speed √(G/ρ).
    pub fn shear_wave_speed(&self) -> f64 {
        (self.shear_modulus / self.density).sqrt()
    }

    /// Elastic strain energy per unit volume of a stress σ (tension positive, 3×3 with σ_zz):
    /// w = p²/(2K) + s:s/(4G), p = tr σ/3, s = σ − p I (isotropic linear elasticity).
    pub fn strain_energy_density(&self, stress: &Matrix3<f64>) -> f64 {
        let p = stress.trace() / 3.0;
        let s = stress - Matrix3::identity() * p;
        p * p / (2.0 * self.bulk_modulus) + s.norm_squared() / (4.0 * self.shear_modulus)
    }
}
