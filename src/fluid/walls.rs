//! What keeps the water off the walls, beyond the Neumann condition of the pressure (the
//! hydrostatic mirror, see [`super`]): wall contact in the predictor, the walls' push-back in the
//! pressure system and the corrector, the shifting's wall clamp, the no-penetration backstop,
//! and the Adami wall pressure for output.
//!
//! Wall contact: a particle that comes closer than [`CONTACT_LAYER`] = 0.4 dx to a wall face
//! (the lattice puts water dx/2 in front of it) may not move further in: in v* its velocity
//! into the face is replaced by a recovery velocity [`CONTACT_RECOVERY`] (0.4 dx − d)/Δt out of
//! it, before the pressure solve, so the PPE sees that particle stopped by the wall and the
//! water behind it builds the impact pressure. It is what a free-slip wall's v·n = 0 means for
//! the first layer: without it a surface particle (p = 0) reaches the face before any pressure
//! can act (measured: a block thrown at a wall ended on the face), and a layer of 0.5 dx, the
//! lattice's own standoff, holds the hydrostatic tank's bottom layer kinematically (measured).
//! The contact is a kinematic constraint, not a force: the time step's acceleration limit
//! counts only gravity and viscosity, since the recovery velocity grows as 1/Δt and, counted as
//! an acceleration, shortened the next step, which raised it again (measured: a runaway to
//! 360 m/s).
//!
//! Walls' push-back: the corrector's difference form reads no force from a wall whose pressure
//! mirrors the particle's own, so nothing but the water behind it keeps a particle off a wall,
//! and a film one or two particles thick on a wall (the walls filling most of its support) is
//! driven into the face and along it (measured in the Buchner tank). A particle with a wall
//! particle in its support and p_i > 0 therefore takes the extra term of the symmetric
//! (momentum-conserving) form Σ_j V_j (p_i + p_j) ∇_i W_ij, that is 2 p_i ∇C_i with
//! ∇C_i = Σ_j V_j ∇_i W_ij over water and walls, as Adami et al.'s walls do in weakly
//! compressible SPH. It vanishes on a lattice (∇C = 0) and pushes a particle that comes closer
//! to a face than the lattice's dx/2 back out. The PPE knows of it: the push-back changes
//! particle i's own divergence by −(2Δt/ρ0)|∇C_i|² p_i (the wall neighbours do not move, so
//! Σ_j V_j ∇W_ij over water and walls is ∇C_i), so a particle that may take it gets
//! V_i 2|∇C_i|²/ρ0 on its diagonal, which keeps the matrix symmetric and positive definite;
//! applied only after the solve, the push-back was partly undone by the next solve (measured:
//! 5 of 12 impact landings kept every particle, 10 of 12 with the diagonal term). A particle
//! may take it when p_i ≥ 0 in the last step, so that one leaving the free surface (p = 0) next
//! to a wall has the diagonal term in its first solve as an unknown (measured: without it,
//! 17 m/s from the push-back). In the free-surface band (on the surface or next to it) ∇C comes
//! from the missing air and the term lifts the top layers along a wall (measured: the
//! hydrostatic tank), so there it acts only within [`PUSH_BACK_LAYER`] dx of a face. Wall
//! contact and push-back are needed together (measured: only both kept every particle in every
//! run of a Buchner tank ensemble, which `geosph bench impact` reruns).
//!
//! Shifting and walls: within [`SHIFT_WALL_LAYER`] = 0.5 dx of a wall face the shift keeps no
//! component into that face ([`lind2012_shifting::keep_off_faces`]). In a film on a wall the
//! shift's tangential part (the surface normal comes from ∇C over water and walls) points into
//! the wall, by more than the contact's recovery (measured: a particle crept to 0.04 dx off the
//! face).
//!
//! No-penetration backstop: a particle that would end behind the face of a neighbouring wall
//! particle is reflected (position mirrored about the face, normal velocity reversed) and
//! counted in `wall_guard_hits`. The wall pressure normally keeps water off the face, so this
//! should rarely act (it is not the wall treatment).
//!
//! Wall pressure for output (Adami, Hu & Adams 2012, J. Comput. Phys. 231:7057): interpolated
//! from the new water pressures, p_w = Σ_f [p_f + ρ0 g·(x_w − x_f)] W_wf / Σ_f W_wf (0 where no
//! water is near), kept in `FluidStage::wall_pressure`. The corrector uses the hydrostatic mirror
//! instead: used there, p_w lowers the wall's pressure next to a compressed particle (p_w below
//! the mirror of p_i), which pulls water onto the wall (measured: the 1 m × 2 m dam break went
//! unstable and lost a particle).

use super::lind2012_shifting;
use super::shao_lo2003_ppe::PpeSystem;
use super::{Geometry, Neighbourhood};
use crate::kernel::ShepardSum;
use crate::particles::WallSet;
use nalgebra::Vector2;

/// Wall contact: a particle closer than CONTACT_LAYER dx to a wall face may not move further in,
/// and moves out at CONTACT_RECOVERY of its shortfall per step (see the module documentation).
pub const CONTACT_LAYER: f64 = 0.4;
pub const CONTACT_RECOVERY: f64 = 0.1;

/// A particle in the free-surface band takes the walls' push-back only this close to a wall
/// face, in spacings (the lattice puts water dx/2 in front of it); see the module documentation.
pub const PUSH_BACK_LAYER: f64 = 0.45;

/// Within this many spacings of a wall face (the lattice's own standoff) shifting keeps no
/// component into the face (see the module documentation).
pub const SHIFT_WALL_LAYER: f64 = 0.5;

/// The pressure of wall particle b seen from water particle i at x_i = x_b + x_ib: the
/// hydrostatic mirror p_b = p_i − ρ0 g·x_ib of the Neumann wall (see [`super`]).
#[inline]
pub(super) fn hydrostatic_mirror(
    p_i: f64,
    rho0: f64,
    g: &Vector2<f64>,
    x_ib: &Vector2<f64>,
) -> f64 {
    p_i - rho0 * g.dot(x_ib)
}

/// Wall contact on the predicted velocity `v` of a water particle at `x` against wall
/// particle `b`: within CONTACT_LAYER dx of b's face the velocity into the face is replaced by
/// a recovery velocity CONTACT_RECOVERY (CONTACT_LAYER dx − d)/Δt out of it.
pub(super) fn keep_off_wall(
    v: &mut Vector2<f64>,
    walls: &WallSet<2>,
    b: usize,
    x: &Vector2<f64>,
    dx: f64,
    dt: f64,
) {
    let d = walls.distance_in_front(b, x);
    if d < CONTACT_LAYER * dx {
        let n = walls.normal[b];
        let out = CONTACT_RECOVERY * (CONTACT_LAYER * dx - d) / dt;
        let vn = v.dot(&n);
        if vn < out {
            *v += n * (out - vn);
        }
    }
}

/// Who takes the walls' push-back (when its pressure is positive): a free-water particle
/// (porosity 1) with a wall neighbour, in the free-surface band only within PUSH_BACK_LAYER dx
/// of a face. Water in or at the edge of soil does not: its ∇C carries the porosity's smearing
/// across the soil face, and 2 p ∇C then pulls on it (measured: the pore pressure of a held
/// submerged layer 0.04 γw D off after one step, 0.002 without).
pub(super) fn takes_push_back(
    geometry: &[Geometry],
    near_surface: &[bool],
    porosity: &[f64],
    dx: f64,
) -> Vec<bool> {
    (geometry.iter().zip(near_surface).zip(porosity))
        .map(|((geo, &near), &n)| {
            let face = geo.wall_face;
            n == 1.0 && face.is_finite() && (!near || face < PUSH_BACK_LAYER * dx)
        })
        .collect()
}

/// The push-back's share of particle i's own divergence, 2 |∇C_i|² p_i (M_i/Δt) (M_i/Δt = 1/ρ0
/// in free water, the mobility in pores: [`super::seepage`]), on the diagonal of every unknown
/// that may take it (`pushed_back` and p_i ≥ 0 in the last step, `pressure`).
pub(super) fn add_push_back_diagonal(
    system: &mut PpeSystem,
    pushed_back: &[bool],
    pressure: &[f64],
    geometry: &[Geometry],
    volume: &[f64],
    mobility: impl Fn(usize) -> f64,
) {
    for (k, &n) in system.node_of_unknown.iter().enumerate() {
        let i = n as usize;
        if pushed_back[i] && pressure[i] >= 0.0 {
            let diagonal = volume[i] * 2.0 * geometry[i].grad_c_plain.norm_squared() * mobility(i);
            system.matrix.add_to_diagonal(k, diagonal);
        }
    }
}

/// The push-back's force term in ∇p_i: the symmetric form's extra 2 p_i ∇C_i.
#[inline]
pub(super) fn push_back(grad_c: &Vector2<f64>, p_i: f64) -> Vector2<f64> {
    grad_c * (2.0 * p_i)
}

/// Removes from the shift `dr` of a particle at `x` its component into every face of its wall
/// neighbours `near_walls` closer than SHIFT_WALL_LAYER dx, when the nearest face (`wall_face`)
/// is that close.
pub(super) fn keep_shift_off_walls(
    dr: &mut Vector2<f64>,
    walls: &WallSet<2>,
    near_walls: impl Iterator<Item = usize>,
    x: &Vector2<f64>,
    wall_face: f64,
    dx: f64,
) {
    if wall_face < SHIFT_WALL_LAYER * dx {
        let near_faces = near_walls
            .filter(|&b| walls.distance_in_front(b, x) < SHIFT_WALL_LAYER * dx)
            .map(|b| walls.normal[b]);
        lind2012_shifting::keep_off_faces(dr, near_faces);
    }
}

/// The no-penetration backstop: a particle that would end at `x` behind the face of one of its
/// wall neighbours `near_walls` is mirrored about that face and its velocity into it reversed.
/// Returns whether it had to act.
pub(super) fn backstop(
    x: &mut Vector2<f64>,
    v: &mut Vector2<f64>,
    walls: &WallSet<2>,
    near_walls: impl Iterator<Item = usize>,
) -> bool {
    let mut hit = false;
    for b in near_walls {
        let n = walls.normal[b];
        let s = walls.distance_in_front(b, x);
        if s < 0.0 {
            *x -= n * (2.0 * s);
            let vn = v.dot(&n);
            if vn < 0.0 {
                *v -= n * (2.0 * vn);
            }
            hit = true;
        }
    }
    hit
}

/// The Adami et al. (2012) pressure of every wall particle from the new water pressures
/// (`node_pressure`, water first), gathered over the water–wall pairs in a fixed order; 0 where no
/// water is near.
pub(super) fn adami_pressure(
    wall_pressure: &mut [f64],
    walls: &WallSet<2>,
    hood: &Neighbourhood,
    node_pressure: &[f64],
    rho0: f64,
    g: &Vector2<f64>,
) {
    let mut averages = vec![ShepardSum::new(); walls.len()];
    for (i, &p_i) in node_pressure[..hood.n_water].iter().enumerate() {
        for (b, pk) in hood.wall_pairs(i) {
            // x_b − x_f = −x_ij
            averages[b].add(hydrostatic_mirror(p_i, rho0, g, &pk.x_ij), pk.w);
        }
    }
    for (p, average) in wall_pressure.iter_mut().zip(&averages) {
        *p = average.mean().unwrap_or(0.0);
    }
}
