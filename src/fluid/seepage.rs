//! Water seeping through soil: the projection with the Darcy drag and the skeleton inside it.
//!
//! Per unit volume of mixture, water of porosity n and a skeleton of grain density ρs
//! (Bui et al. 2007, Bui & Nguyen 2017; drag coefficient B = n² γw / k, k the hydraulic
//! conductivity in m/s; σ' the effective stress):
//!
//! ```text
//! n ρw Dv_w/Dt       = −n ∇p       + n ρw g       − B (v_w − v_s),
//! (1 − n) ρs Dv_s/Dt = −(1 − n) ∇p + (1 − n) ρs g + B (v_w − v_s) + ∇·σ',
//! ∇·(n v_w + (1 − n) v_s) = 0.
//! ```
//!
//! The drag is stiff (explicit it needs Δt < 0.4 k s), so it is implicit together with the
//! pressure. With v_w*, v_s* the predicted velocities (gravity, viscosity, effective stress:
//! everything but p and the drag), a = n ρw/Δt and b = (1 − n) ρs/Δt, the two momentum
//! equations solve for v_w and v_s at a given ∇p; with the drag number β = B/a, the inertia
//! ratio λ = b/a and D = λ + β (1 + λ):
//!
//! ```text
//! v_w = [(λ + β) v_w* + βλ v_s* − (nλ + β) (Δt/(n ρw)) ∇p] / D,
//! v_s = [β v_w* + (1 + β) λ v_s* − ((1 − n) + β) (Δt/(n ρw)) ∇p] / D,
//! ```
//!
//! and the mixture flux J = n v_w + (1 − n) v_s = J* − M ∇p with the mobility
//! M/Δt = (n²λ + (1 − n)² + β)/(n ρw D) and J* = [(nλ + β) v_w* + λ((1 − n) + β) v_s*]/D.
//! Incompressibility ∇·J = 0 is the projection ∇·(M ∇p) = ∇·J* (Böttcher et al. 2025,
//! arXiv 2504.07739, eliminate both velocities the same way). Limits: in free water (n = 1)
//! M/Δt = 1/ρw and J* = v_w*, the Shao–Lo PPE; soil held in place (λ → ∞) gives
//! M/Δt = n/(ρw (1 + β)), J* = n v_w*/(1 + β); fine soil (β → ∞) the undrained mixture,
//! M/Δt = 1/(n ρw + (1 − n) ρs). The time step never depends on k. Steady flow through held
//! soil is Darcy's law n v_w = −(k/γw)(∇p − ρw g).
//!
//! Where M jumps (from Δt/ρw in free water to ~ k Δt/(γw Δt) in fine soil) hydrostatic
//! pressure is an exact discrete solution only if the equation is written for p − ρw g·x: the
//! rows carry ∇·(J* − M ρw g), which vanishes at rest (also with the skeleton carrying its
//! buoyant weight by effective stress), and every pair term is measured from the hydrostatic
//! difference ρw g·x_ij (`FluidStage::row_sources`). The pair mobility is the harmonic mean of
//! the two particles', the usual choice for a coefficient that jumps across an interface.
//!
//! Two choices keep pore water at rest where the mobility is small (each measured on a held
//! submerged layer, `tests/coupling.rs`): in row i's divergence a neighbour's flux is taken with
//! the pair's mobility, (M_ij u_j − M_i u_i)·∇W_ij with J*_j − M_j ρw g = M_j u_j, so that free
//! water moving against a soil face of k = 1e-6 m/s is stopped by pressure in the free water
//! instead of being pushed into the soil (with J*_j at full weight that layer blew up within
//! four steps); and the PPE's density term is weighted by ρw M_i/Δt (n/(1 + β) in held soil), so
//! that a volume error of the pore water asks for the pressure it would in free water
//! (unweighted, an error of 1e-5 at k = 1e-6 m/s asked for ~800 Pa). In free water away from
//! soil both are the usual terms. The velocity correction takes each pair's pressure difference beyond
//! hydrostatic with the same pair mobility, weighted M_ij/M_i (`FluidStage::pair_difference`):
//! free water beside fine soil then does not take the pore water's steep excess pressure a
//! kernel width into the soil as its own gradient (measured on the undrained Terzaghi column,
//! `tests/coupling.rs`). Pore water, like free
//! water, takes the density term only in the interior (no
//! free-surface particle within 2h): beside a free surface in the soil (a water table, a
//! seepage face) the volume fractions' kernel sum is cut by the surface, not wrong, and the
//! term kept pulling (measured on a sand layer with a water
//! table at k = 1e-6 m/s: the pore pressure fell from hydrostatic to 0 within 0.3 s).
//!
//! A row whose support holds both free water and pore water (either side of a soil face) takes
//! the divergence adjoint to the velocity correction instead (`FluidStage::adjoint_divergence`:
//! Σ V_j M_ij (L_iᵀ u_i + L_jᵀ u_j)·∇W_ij over the water, the negative transpose of the
//! corrector's M ∇π). With the difference form there, the free water over a soil face carries a
//! row-by-row pressure mode that grows (measured on the free sand of the submerged layer and on
//! the stiff Terzaghi column, `geosph validate coupling`); rows inside the soil or in open water
//! keep the difference form, and water-only scenes have no such rows. Water with n < 1 (pore
//! water, and free water within 2h of the soil) is never moved by the position-based density
//! constraint (`fluid::density_correction`): the projection's
//! volume-fraction term holds its volume, and a move without velocity would be a seepage that
//! no drag resists. Its free-surface density criterion reads the volume fractions,
//! Σ_j (m_j/ρw) W_ij/(S dx²) + 1 − n_i, not the particle count: free water that has entered the
//! soil (mass ρw dx², against the pore water's n ρw dx²) stands more sparsely there.

use nalgebra::Vector2;

/// What the soil gives the water particles it surrounds, per water particle (built by the
/// coupling each step; no skeleton means free water everywhere).
#[derive(Clone, Debug, Default)]
pub struct Skeleton {
    /// Drag coefficient B (kg/(m³ s)), 0 in free water.
    pub drag: Vec<f64>,
    /// (1 − n) ρs of the grains around the particle (kg/m³); infinite where the soil is held
    /// in place, 0 in free water.
    pub solid_density: Vec<f64>,
    /// The skeleton's predicted velocity v_s* at the particle, after the deviation drag (0
    /// where held).
    pub velocity: Vec<Vector2<f64>>,
    /// In the soil: the solid fraction the particle sees, 1 − n, is at least half that of the
    /// soil around it (1 − n0); false in free water, also beside a soil face.
    pub in_soil: Vec<bool>,
}

/// The linear response of one water particle's velocities to ∇p (see the module
/// documentation): v_w = water_w v_w* + water_s v_s* − water_p ∇p, the skeleton's velocity at
/// the particle v_s = solid_w v_w* + solid_s v_s* − solid_p ∇p, and J* = flux_w v_w* +
/// flux_s v_s*, J = J* − M ∇p.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Response {
    /// M/Δt (1/ρ0 in free water).
    pub mobility: f64,
    pub flux_w: f64,
    pub flux_s: f64,
    pub water_w: f64,
    pub water_s: f64,
    pub water_p: f64,
    pub solid_w: f64,
    pub solid_s: f64,
    pub solid_p: f64,
}

impl Response {
    /// Whether this is free water's response (n = 1, no skeleton).
    pub fn is_free(&self) -> bool {
        self.flux_w >= 1.0
    }

    /// Free water: v = v* − Δt ∇p/ρ0.
    fn free(rho0: f64, dt: f64) -> Self {
        Response {
            mobility: 1.0 / rho0,
            flux_w: 1.0,
            flux_s: 0.0,
            water_w: 1.0,
            water_s: 0.0,
            water_p: dt / rho0,
            solid_w: 0.0,
            solid_s: 0.0,
            solid_p: 0.0,
        }
    }

    /// Water of porosity `n` in soil of solid density (1 − n) ρs = `solid_density` (infinite:
    /// held in place) with drag coefficient `drag`.
    pub fn of(n: f64, drag: f64, solid_density: f64, rho0: f64, dt: f64) -> Self {
        if n >= 1.0 {
            return Self::free(rho0, dt);
        }
        let beta = drag * dt / (n * rho0);
        let step = dt / (n * rho0);
        if solid_density.is_infinite() || solid_density <= 0.0 {
            // held in place (or no grains of its own to move: fixed)
            let relief = 1.0 / (1.0 + beta);
            return Response {
                mobility: n * relief / rho0,
                flux_w: n * relief,
                flux_s: 0.0,
                water_w: relief,
                water_s: 0.0,
                water_p: n * step * relief,
                solid_w: 0.0,
                solid_s: 0.0,
                solid_p: 0.0,
            };
        }
        let lambda = solid_density / (n * rho0);
        let d = lambda + beta * (1.0 + lambda);
        Response {
            mobility: (n * n * lambda + (1.0 - n) * (1.0 - n) + beta) / (n * rho0 * d),
            flux_w: (n * lambda + beta) / d,
            flux_s: lambda * ((1.0 - n) + beta) / d,
            water_w: (lambda + beta) / d,
            water_s: beta * lambda / d,
            water_p: (n * lambda + beta) * step / d,
            solid_w: beta / d,
            solid_s: (1.0 + beta) * lambda / d,
            solid_p: ((1.0 - n) + beta) * step / d,
        }
    }
}

/// Every water particle's response for porosities `porosity` and the skeleton (free water
/// without one).
pub(super) fn responses(
    porosity: &[f64],
    skeleton: Option<&Skeleton>,
    rho0: f64,
    dt: f64,
) -> Vec<Response> {
    match skeleton {
        None => vec![Response::free(rho0, dt); porosity.len()],
        Some(s) => (0..porosity.len())
            .map(|i| Response::of(porosity[i], s.drag[i], s.solid_density[i], rho0, dt))
            .collect(),
    }
}

/// The harmonic mean 2ab/(a + b) of two mobilities (0 when either is 0).
#[inline]
pub(super) fn harmonic_mean(a: f64, b: f64) -> f64 {
    if a == b {
        a
    } else if a + b > 0.0 {
        2.0 * a * b / (a + b)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The response solves the two momentum equations: a (v_w − v_w*) = −n ∇p − B (v_w − v_s),
    /// b (v_s − v_s*) = −(1 − n) ∇p + B (v_w − v_s), and J = n v_w + (1 − n) v_s = J* − M ∇p.
    #[test]
    fn the_response_solves_both_momentum_equations_with_the_implicit_drag() {
        let (n, drag, rho_s, rho0, dt) = (0.4, 3e5, 2650.0, 1000.0, 1e-3);
        let solid = (1.0 - n) * rho_s;
        let r = Response::of(n, drag, solid, rho0, dt);
        let (vw, vs, gp) = (
            Vector2::new(0.3, -0.2),
            Vector2::new(-0.1, 0.05),
            Vector2::new(2e3, -7e3),
        );
        let w = vw * r.water_w + vs * r.water_s - gp * r.water_p;
        let s = vw * r.solid_w + vs * r.solid_s - gp * r.solid_p;
        let (a, b) = (n * rho0 / dt, solid / dt);
        let water = (w - vw) * a + gp * n + (w - s) * drag;
        let soil = (s - vs) * b + gp * (1.0 - n) - (w - s) * drag;
        assert!(water.norm() < 1e-9 * (gp.norm() + a), "{water}");
        assert!(soil.norm() < 1e-9 * (gp.norm() + b), "{soil}");
        let flux = w * n + s * (1.0 - n);
        let predicted = vw * r.flux_w + vs * r.flux_s - gp * (r.mobility * dt);
        assert!((flux - predicted).norm() < 1e-12, "{flux} vs {predicted}");
    }

    #[test]
    fn held_soil_and_free_water_are_the_limits() {
        let (rho0, dt) = (1000.0, 1e-3);
        let held = Response::of(0.4, 3e5, f64::INFINITY, rho0, dt);
        let nearly = Response::of(0.4, 3e5, 1e15, rho0, dt);
        assert!((held.mobility / nearly.mobility - 1.0).abs() < 1e-9);
        assert!((held.water_w / nearly.water_w - 1.0).abs() < 1e-9);
        let free = Response::of(1.0, 0.0, 0.0, rho0, dt);
        assert_eq!(free.mobility, 1.0 / rho0);
        assert_eq!(free.water_p, dt / rho0);
        // fine soil moves with its water: the undrained mixture's mobility
        let fine = Response::of(0.4, 1e15, 0.6 * 2650.0, rho0, dt);
        let mixture = 1.0 / (0.4 * rho0 + 0.6 * 2650.0);
        assert!((fine.mobility / mixture - 1.0).abs() < 1e-6);
    }
}
