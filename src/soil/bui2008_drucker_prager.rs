//! Stress update at one soil particle: Jaumann stress rate with Drucker–Prager elasto-plasticity,
//! then the tension-cracking treatment and the scaling return of Bui et al. (2008), IJNAMG
//! 32:1537–1570, sections 2.2–3 (restated in THESIS.md with its typos corrected). Tension positive.
//!
//! dσ/dt = ωσ − σω + 2G e + K ε̇_kk I − λ̇ [3K α_ψ I + (G/√J2) s]                  (Bui 2008, eq. 27)
//! λ̇ = [3 α_φ K ε̇_kk + (G/√J2) s:ε̇] / (9 α_φ α_ψ K + G)                          (eq. 28)
//! with ε̇ = sym L, ω = skew L (L^{ab} = ∂v^a/∂x^b), e = dev ε̇, s = dev σ; λ̇ applied only when the
//! state is on the yield surface and loading.
//!
//! Accumulated equivalent plastic strain ε̄_p: the integral of √(2/3 ė_p:ė_p) with
//! ė_p = λ̇ ∂g/∂s = λ̇ s/(2√J2), i.e. λ̇/√3 per unit time, plus the deviatoric strain the scaling
//! return removes, |Δs|/(2G) in the same norm: (1 − r)√J2/(√3 G).

use super::material::{DruckerPrager, MaterialModel};
use nalgebra::Matrix3;

/// √J2 below this fraction of the strength scale counts as the cone apex (0/0 in λ̇).
const APEX_TOL: f64 = 1e-12;

/// First invariant I1 and √J2 of a stress tensor.
pub fn invariants(sigma: &Matrix3<f64>) -> (f64, f64) {
    let i1 = sigma.trace();
    let s = deviator(sigma, i1);
    (i1, (0.5 * s.component_mul(&s).sum()).max(0.0).sqrt())
}

fn deviator(sigma: &Matrix3<f64>, i1: f64) -> Matrix3<f64> {
    sigma - Matrix3::identity() * (i1 / 3.0)
}

/// The yield function f = α_φ I1 + √J2 − k_c (f > 0 is outside the surface).
pub fn yield_function(dp: &DruckerPrager, sigma: &Matrix3<f64>) -> f64 {
    let (i1, sqrt_j2) = invariants(sigma);
    dp.alpha_phi * i1 + sqrt_j2 - dp.k_c
}

/// Advances σ by one time step `dt` under velocity gradient `l` (3×3, zero third row/column in
/// plane strain). Returns the increment of accumulated equivalent plastic strain.
pub fn update_stress(
    sigma: &mut Matrix3<f64>,
    l: &Matrix3<f64>,
    dt: f64,
    mat: &MaterialModel,
) -> f64 {
    let (k, g) = (mat.bulk_modulus, mat.shear_modulus);
    let strain_rate = (l + l.transpose()) * 0.5;
    let spin = (l - l.transpose()) * 0.5;
    let vol_rate = strain_rate.trace();
    let e = deviator(&strain_rate, vol_rate);
    let mut rate =
        spin * *sigma - *sigma * spin + e * (2.0 * g) + Matrix3::identity() * (k * vol_rate);
    let mut plastic = 0.0;
    if let Some(dp) = &mat.yield_criterion {
        let (i1, sqrt_j2) = invariants(sigma);
        let scale = dp.k_c.max((dp.alpha_phi * i1).abs());
        let f = dp.alpha_phi * i1 + sqrt_j2 - dp.k_c;
        if sqrt_j2 > APEX_TOL * scale && f >= -1e-9 * scale {
            let s = deviator(sigma, i1);
            let lambda_dot = (3.0 * dp.alpha_phi * k * vol_rate
                + g / sqrt_j2 * s.component_mul(&strain_rate).sum())
                / (9.0 * dp.alpha_phi * dp.alpha_psi * k + g);
            if lambda_dot > 0.0 {
                rate -= (Matrix3::identity() * (3.0 * k * dp.alpha_psi) + s * (g / sqrt_j2))
                    * lambda_dot;
                plastic += lambda_dot * dt / 3f64.sqrt();
            }
        }
    }
    *sigma += rate * dt;
    if let Some(dp) = &mat.yield_criterion {
        plastic += return_to_yield_surface(sigma, dp, g);
    }
    plastic
}

/// Bui et al. (2008) section 3: (1) tension cracking — a state beyond the cone apex
/// (−α_φ I1 + k_c < 0) has its mean stress shifted back to the apex; (2) a state outside the
/// surface has its deviator scaled by r = (k_c − α_φ I1)/√J2 (r = 0 at J2 = 0). Returns the
/// plastic strain the scaling removes.
pub fn return_to_yield_surface(sigma: &mut Matrix3<f64>, dp: &DruckerPrager, g: f64) -> f64 {
    let (mut i1, _) = invariants(sigma);
    if dp.alpha_phi > 0.0 && dp.k_c - dp.alpha_phi * i1 < 0.0 {
        let shift = (i1 - dp.k_c / dp.alpha_phi) / 3.0;
        for a in 0..3 {
            sigma[(a, a)] -= shift;
        }
        i1 = dp.k_c / dp.alpha_phi;
    }
    let (_, sqrt_j2) = invariants(sigma);
    let capacity = dp.k_c - dp.alpha_phi * i1;
    if sqrt_j2 > capacity {
        let r = if sqrt_j2 > 0.0 {
            (capacity / sqrt_j2).max(0.0)
        } else {
            0.0
        };
        let mean = Matrix3::identity() * (i1 / 3.0);
        *sigma = mean + (*sigma - mean) * r;
        return (1.0 - r) * sqrt_j2 / (3f64.sqrt() * g);
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{MaterialSpec, YieldMatch};

    fn soil(c: f64, phi: f64, matching: YieldMatch) -> MaterialModel {
        MaterialModel::from_spec(&MaterialSpec::DruckerPrager {
            name: "s".into(),
            density: Some(2000.0),
            porosity: None,
            hydraulic_conductivity: None,
            grain_density: None,
            youngs_modulus: 10e6,
            poisson_ratio: 0.3,
            cohesion: c,
            friction_angle: phi,
            dilatancy_angle: 0.0,
            yield_match: matching,
        })
    }

    /// Pure shear without spin: v_x = γ̇ y/2, v_y = γ̇ x/2, so ε̇_xy = γ̇/2 and ω = 0.
    fn pure_shear(rate: f64) -> Matrix3<f64> {
        let mut l = Matrix3::zeros();
        l[(0, 1)] = rate / 2.0;
        l[(1, 0)] = rate / 2.0;
        l
    }

    #[test]
    fn elastic_step_matches_hooke_below_yield() {
        let mat = soil(50e3, 30.0, YieldMatch::Bui2008);
        let mut sigma = Matrix3::identity() * -100e3;
        let mut l = Matrix3::zeros();
        l[(0, 0)] = -1e-3; // compression along x (plane strain: ε_zz = 0)
        l[(0, 1)] = 4e-4;
        l[(1, 0)] = 4e-4;
        let dt = 1e-2;
        let dp = update_stress(&mut sigma, &l, dt, &mat);
        let (k, g) = (mat.bulk_modulus, mat.shear_modulus);
        let lambda = k - 2.0 * g / 3.0;
        let eps = [-1e-5, 0.0, 0.0];
        let tr: f64 = eps.iter().sum();
        let expected_xx = -100e3 + lambda * tr + 2.0 * g * eps[0];
        let expected_yy = -100e3 + lambda * tr;
        let expected_xy = 2.0 * g * 4e-6;
        assert_eq!(dp, 0.0);
        assert!((sigma[(0, 0)] - expected_xx).abs() < 1e-6 * expected_xx.abs());
        assert!((sigma[(1, 1)] - expected_yy).abs() < 1e-6 * expected_yy.abs());
        assert!((sigma[(2, 2)] - expected_yy).abs() < 1e-6 * expected_yy.abs());
        assert!((sigma[(0, 1)] - expected_xy).abs() < 1e-6 * expected_xy);
    }

    fn shear_to_failure(mat: &MaterialModel, p: f64) -> (Matrix3<f64>, f64, f64) {
        let mut sigma = Matrix3::identity() * -p;
        let l = pure_shear(1e-2);
        let dt = 1e-3;
        let mut worst_f: f64 = 0.0;
        let mut eps_p = 0.0;
        let dp = mat.yield_criterion.unwrap();
        for _ in 0..20000 {
            eps_p += update_stress(&mut sigma, &l, dt, mat);
            let (i1, sqrt_j2) = invariants(&sigma);
            if eps_p > 0.0 {
                let rel = yield_function(&dp, &sigma) / (dp.k_c - dp.alpha_phi * i1);
                worst_f = worst_f.max(rel.abs());
                assert!(sqrt_j2 > 0.0);
            }
        }
        (sigma, worst_f, eps_p)
    }

    #[test]
    fn monotonic_shear_stays_on_the_surface_at_the_drucker_prager_limit() {
        let mat = soil(20e3, 25.0, YieldMatch::Bui2008);
        let p = 150e3;
        let (sigma, worst_f, eps_p) = shear_to_failure(&mat, p);
        assert!(eps_p > 0.1, "the soil yielded ({eps_p})");
        assert!(worst_f <= 1e-9, "|f| relative {worst_f}");
        // pure shear at constant mean stress: the limit is √J2 = |τ| = k_c + 3 α_φ p
        let dp = mat.yield_criterion.unwrap();
        let tau_limit = dp.k_c + 3.0 * dp.alpha_phi * p;
        assert!((sigma[(0, 1)] - tau_limit).abs() < 1e-9 * tau_limit);
        assert!(
            (sigma.trace() + 3.0 * p).abs() < 1e-6 * p,
            "mean stress unchanged"
        );
    }

    #[test]
    fn plane_strain_match_reproduces_mohr_coulomb_in_pure_shear() {
        // with α = sin φ/3, k = c cos φ the Mohr circle radius at failure is c cos φ + p sin φ
        let (c, phi, p) = (10e3, 20.0f64, 80e3);
        let mat = soil(c, phi, YieldMatch::PlaneStrainPsi0);
        let (sigma, _, _) = shear_to_failure(&mat, p);
        let radius =
            ((0.5 * (sigma[(0, 0)] - sigma[(1, 1)])).powi(2) + sigma[(0, 1)].powi(2)).sqrt();
        let mc = c * phi.to_radians().cos() + p * phi.to_radians().sin();
        assert!((radius - mc).abs() < 1e-6 * mc, "{radius} vs {mc}");
        // the default (Bui 2008) match is weaker here by a few per cent
        let (sigma_bui, _, _) = shear_to_failure(&soil(c, phi, YieldMatch::Bui2008), p);
        assert!(sigma_bui[(0, 1)] < 0.99 * mc && sigma_bui[(0, 1)] > 0.9 * mc);
    }

    #[test]
    fn cohesionless_soil_carries_no_tensile_mean_stress() {
        let mat = soil(0.0, 20.0, YieldMatch::Bui2008);
        let mut sigma = Matrix3::zeros();
        let mut l = Matrix3::zeros();
        l[(0, 0)] = 0.05; // stretching from the stress-free apex
        l[(1, 1)] = 0.02;
        l[(0, 1)] = 0.01;
        for _ in 0..50 {
            update_stress(&mut sigma, &l, 1e-3, &mat);
            assert!(sigma.iter().all(|v| v.is_finite()));
            let (i1, sqrt_j2) = invariants(&sigma);
            assert!(i1 <= 1e-9, "tensile mean stress {i1}");
            assert!(sqrt_j2 <= 1e-9, "no strength at the apex: √J2 = {sqrt_j2}");
        }
    }

    #[test]
    fn apex_start_under_compression_gives_finite_stress() {
        // the slope-1 case: c = 0, stress-free, first step under compression
        let mat = soil(0.0, 20.0, YieldMatch::Bui2008);
        let mut sigma = Matrix3::zeros();
        let mut l = Matrix3::zeros();
        l[(1, 1)] = -0.01;
        let dp = update_stress(&mut sigma, &l, 1e-3, &mat);
        assert!(sigma.iter().all(|v| v.is_finite()) && dp.is_finite());
        assert!(sigma[(1, 1)] < 0.0);
        assert!(yield_function(&mat.yield_criterion.unwrap(), &sigma) <= 1e-9 * sigma.norm());
    }
}
