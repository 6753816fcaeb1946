//! Fixed wall particles seen from the soil.
//!
//! - Velocity: Morris, Fox & Zhu (1997), J. Comput. Phys. 136:214. A wall particle b at distance
//!   d_b behind the wall face mirrors the velocity of the soil particle a at distance d_a in front
//!   of it, v_b = −(d_b/d_a) v_a, so the relative velocity is v_a − v_b = β v_a with
//!   β = min(1.5, 1 + d_b/d_a) (no-slip), or only its normal part β (v_a·n) n (free-slip).
//! - Stress: each wall particle takes the Shepard average of the stress of the soil around it,
//!   σ_b = Σ_a σ_a W_ab / Σ_a W_ab (zero if no soil is near), the "wall stress taken from the
//!   neighbouring soil" of Bui et al. (2008).

use crate::kernel::Kernel;
use crate::neighbours::NeighbourList;
use crate::particles::{SoilSet, WallSet};
use crate::scene::Slip;
use nalgebra::{Matrix3, SVector};
use rayon::prelude::*;

/// The largest velocity extrapolation factor (Morris et al. 1997 cap it to keep the wall stable).
pub const BETA_MAX: f64 = 1.5;

/// v_a − v_b for soil particle a (position `x_a`, velocity `v_a`) and wall particle `b`.
#[inline]
pub fn relative_velocity<const D: usize>(
    walls: &WallSet<D>,
    b: usize,
    x_a: &SVector<f64, D>,
    v_a: &SVector<f64, D>,
    dx: f64,
) -> SVector<f64, D> {
    let n = &walls.normal[b];
    let d_b = walls.face_distance[b];
    // distance of the soil particle in front of the face (kept ≥ dx/2 so β stays bounded)
    let d_a = (n.dot(&(x_a - walls.position[b])) - d_b).max(0.5 * dx);
    let beta = (1.0 + d_b / d_a).min(BETA_MAX);
    match walls.slip[b] {
        Slip::NoSlip => v_a * beta,
        Slip::FreeSlip => n * (beta * v_a.dot(n)),
    }
}

/// Refreshes every wall particle's stress from the soil within its kernel support.
pub fn extrapolate_wall_stress<const D: usize>(
    walls: &mut WallSet<D>,
    soil: &SoilSet<D>,
    wall_to_soil: &NeighbourList,
    kernel: &Kernel<D>,
) {
    let positions = &walls.position;
    walls
        .stress
        .par_iter_mut()
        .enumerate()
        .for_each(|(b, sigma_b)| {
            let (mut sum, mut weight) = (Matrix3::zeros(), 0.0);
            for &a in wall_to_soil.of(b) {
                let a = a as usize;
                let w = kernel.w((positions[b] - soil.position[a]).norm());
                sum += soil.stress[a] * w;
                weight += w;
            }
            *sigma_b = if weight > 0.0 { sum / weight } else { sum };
        });
}
