//! Water seeping through soil held in place: the projection with the Darcy drag inside it.
//!
//! Per unit volume of mixture, water of porosity n in a skeleton at rest (Bui et al. 2007,
//! Bui & Nguyen 2017; drag coefficient B = n² γw / k, k the hydraulic conductivity in m/s):
//!
//! ```text
//! n ρw Dv/Dt = −n ∇p + n ρw g − B v,      ∇·(n v) = 0.
//! ```
//!
//! The drag is stiff (explicit it needs Δt < 0.4 k s), so it is implicit: with v* the predicted
//! velocity (gravity and viscosity) and a = n ρw/Δt, a (v − v*) = −n ∇p − B v gives
//!
//! ```text
//! v = (v* − Δt ∇p/ρw) / (1 + β),   β = B Δt/(n ρw) (the drag number),
//! ```
//!
//! and the flux J = n v = J* − M ∇p with J* = n v*/(1 + β) and the mobility
//! M = n Δt/(ρw (1 + β)) (s·m³/kg). Incompressibility ∇·J = 0 is the projection
//! ∇·(M ∇p) = ∇·J*; in free water (n = 1, B = 0) it is the Shao–Lo PPE ∇·(∇p/ρw) = ∇·v*/Δt,
//! and the time step never depends on k. Where M jumps (from dt/ρw in free water to ~ k/γw in
//! fine soil) hydrostatic pressure is an exact discrete solution only if the equation is written
//! for p − ρw g·x: J* − M ρw g = n (v* − g Δt)/(1 + β), which vanishes at rest, so the rows
//! carry ∇·(J* − M ρw g) and every pair term is measured from the hydrostatic difference
//! ρw g·x_ij (`FluidStage::row_sources`). The pair mobility is the harmonic mean of the two
//! particles', the usual choice for a coefficient that jumps across an interface (it keeps the
//! flux continuous in a layered medium).
//!
//! Steady, this is Darcy's law n v = −(k/γw)(∇p − ρw g) (β v = Δt (g − ∇p/ρw)).
//!
//! Two choices keep pore water at rest where the mobility is small (each measured on a held
//! submerged layer, `tests/coupling.rs`): in row i's divergence a neighbour's flux is taken with
//! the pair's mobility, (M_ij u_j − M_i u_i)·∇W_ij with u = ρw (v* − g Δt), so that free water
//! moving against a soil face of k = 1e-6 m/s is stopped by pressure in the free water instead
//! of being pushed into the soil (with J*_j at full weight that layer blew up within four
//! steps); and the PPE's density term is weighted by ρw M_i/Δt = n_i/(1 + β_i), so that a volume
//! error of the pore water asks for the pressure it would in free water (unweighted, an error of
//! 1e-5 at k = 1e-6 m/s asked for ~800 Pa). In free water both are the usual terms.

use crate::particles::FluidSet;

/// 1/(1 + β_i) and M_i/Δt = n_i/(ρ0 (1 + β_i)) of every water particle.
pub(super) fn relief_and_mobility(water: &FluidSet<2>, rho0: f64, dt: f64) -> (Vec<f64>, Vec<f64>) {
    water
        .porosity
        .iter()
        .zip(&water.drag)
        .map(|(&n, &b)| {
            let relief = 1.0 / (1.0 + b * dt / (n * rho0));
            (relief, n * relief / rho0)
        })
        .unzip()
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
