//! Free-surface detection and the anchoring of every connected body of water.
//!
//! Criterion: the SPH position divergence ∇·r_i = −Σ_j V_j x_ij·∇_i W_ij (water and wall
//! neighbours) is 2 inside a 2D fluid and drops towards 1 at a flat surface; a particle with
//! ∇·r_i below a threshold (1.5 by default) is on the free surface (Lee et al. 2008, J. Comput.
//! Phys. 227:8417; Lind et al. 2012, J. Comput. Phys. 231:1499). Unlike a kernel-summed density
//! test it stays selective when the particles are disordered (ECOSYSTEM.md: a density ratio
//! of 0.99 flags 41% of jittered particles). A particle between the threshold and
//! [`SCAN_BAND_TOP`] is also on the surface when the scan region on its open side is empty
//! ([`scan_region_is_empty`]): wall particles fill the support of a particle in a corner, which
//! then never falls below the threshold although air touches it. Last, a particle whose
//! kernel-summed density (walls included; for water with n < 1 the volume fractions instead,
//! see [`super::seepage`]) is below `free_surface_density_ratio` ρ0 (0.95 by default; the thesis's density criterion, Shao & Lo 2003, at a low ratio) is on the surface:
//! the thin front of a surge along the floor reads ∇·r near 2 but ρ 0.7–0.9 ρ0, and as an
//! unknown it took the density-invariance term's suction (−60 kPa at the toe of the Buchner
//! tank at 0.02 m, which stopped at 0.86 s). Measured with the ratio 0.95 against none (interior then: outside the free-surface band): Martin
//! & Moyce a/20 front RMS 0.052 against 0.087, max interior |ρ/ρ0 − 1| 0.054 against 0.141.
//!
//! A water unknown none of whose water neighbours is an unknown is in the surface band itself
//! and goes on the surface too ([`pin_lone_unknowns`]).
//!
//! A connected group of pressure unknowns that touches no node of known pressure makes the
//! pressure system singular (pressure is then defined up to a constant). Such a group — a drop
//! that every particle of which looks interior, or water sealed in a full box — gets its
//! highest particle (against gravity) set to p = 0.

use super::shao_lo2003_ppe::Node;
use crate::neighbours::NeighbourList;
use nalgebra::Vector2;

/// Upper end of the band of ∇·r in which a particle is tested by [`scan_region_is_empty`]:
/// walls fill part of a particle's support, so a particle in a floor or wall corner, or in a
/// film one or two particles thick on a wall, reads ∇·r of 1.5–1.8 with open air beside it.
/// Measured on Martin & Moyce (a/20, to T = 3; interior then: outside the free-surface band):
/// without the scan, max interior |ρ/ρ0 − 1| 0.23
/// and a/40 lost a particle; band top 1.6: 0.14, front errors 9.5 / 0.0 / 1.6% at T = 1.5 / 2 /
/// 2.5, a/40 kept every particle; 1.8: 0.12 but 12% at T = 1.5; 1.7 lost a particle at a/20.
pub const SCAN_BAND_TOP: f64 = 1.6;

/// The scan-region test of Marrone et al. (2010), Comput. Phys. Commun. 181:1303 ("Fast
/// free-surface detection and level-set function definition in SPH solvers"): with n the unit
/// vector towards the emptiest side (−∇C/|∇C|), the particle is on the free surface when no
/// neighbour (water or wall) lies in the umbrella-shaped region made of the cone of half-angle
/// π/4 about n within √2 h and the disc of radius h about x_i + h n. `offsets` are x_j − x_i
/// of the neighbours.
pub fn scan_region_is_empty(
    normal: &Vector2<f64>,
    h: f64,
    offsets: impl IntoIterator<Item = Vector2<f64>>,
) -> bool {
    let tip = normal * h;
    let cone_reach = std::f64::consts::SQRT_2 * h;
    !offsets.into_iter().any(|x_ji| {
        let r = x_ji.norm();
        if r < cone_reach {
            normal.dot(&x_ji) > r * std::f64::consts::FRAC_1_SQRT_2
        } else {
            (x_ji - tip).norm() < h
        }
    })
}

/// Puts on the free surface (p = 0) every water unknown none of whose water neighbours is an
/// unknown: a particle all of whose water neighbours are on the surface lies in the surface
/// band itself (a sheet one particle thick, or a drop landing on the surface). As an unknown
/// its row couples to p = 0 nodes only, and the difference form of the pressure gradient, which
/// sees its neighbours on the water side alone, drives it into the water it lands on, the
/// opposite of what its pressure should do: a drop falling back onto the Buchner tank at
/// 6.9 m/s took 721 kPa, was driven in at 14.5 m/s and took 914 kPa the next step (dx = 0.01 m,
/// measured). Returns how many were put on the surface.
pub fn pin_lone_unknowns(
    nodes: &mut [Node],
    neighbours: &NeighbourList,
    is_water: impl Fn(usize) -> bool,
) -> usize {
    let lone: Vec<usize> = (0..nodes.len())
        .filter(|&i| {
            is_water(i)
                && nodes[i] == Node::Unknown
                && !neighbours
                    .of(i)
                    .iter()
                    .any(|&j| is_water(j as usize) && nodes[j as usize] == Node::Unknown)
        })
        .collect();
    for &i in &lone {
        nodes[i] = Node::Fixed(0.0);
    }
    lone.len()
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let up = parent[parent[a as usize] as usize];
        parent[a as usize] = up;
        a = up;
    }
    a
}

/// Makes every connected group of `Node::Unknown` nodes touch a fixed node, fixing the highest
/// water node (largest `elevation`, ties to the lower index) of each group that does not.
/// `is_water(n)` tells which nodes may be fixed. Returns the number of nodes fixed.
pub fn anchor_components(
    nodes: &mut [Node],
    neighbours: &NeighbourList,
    elevation: impl Fn(usize) -> f64,
    is_water: impl Fn(usize) -> bool,
) -> usize {
    let mut added = 0;
    // fixing a cut vertex can split a group: repeat until every group is anchored
    loop {
        let n = nodes.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        for i in 0..n {
            if nodes[i] != Node::Unknown {
                continue;
            }
            for &j in neighbours.of(i) {
                if nodes[j as usize] == Node::Unknown {
                    let (a, b) = (find(&mut parent, i as u32), find(&mut parent, j));
                    if a != b {
                        parent[a.max(b) as usize] = a.min(b);
                    }
                }
            }
        }
        let mut anchored = vec![false; n];
        let mut best: Vec<Option<usize>> = vec![None; n];
        for i in 0..n {
            if nodes[i] != Node::Unknown {
                continue;
            }
            let root = find(&mut parent, i as u32) as usize;
            if neighbours
                .of(i)
                .iter()
                .any(|&j| matches!(nodes[j as usize], Node::Fixed(_)))
            {
                anchored[root] = true;
            }
            if is_water(i) && best[root].is_none_or(|b| elevation(i) > elevation(b)) {
                best[root] = Some(i);
            }
        }
        let mut fixed_now = 0;
        for root in 0..n {
            if nodes[root] == Node::Unknown && parent[root] as usize == root && !anchored[root] {
                if let Some(b) = best[root] {
                    nodes[b] = Node::Fixed(0.0);
                    fixed_now += 1;
                } else {
                    // a group without water (walls only) cannot carry pressure: leave it out
                    for (i, node) in nodes.iter_mut().enumerate() {
                        if *node == Node::Unknown && find(&mut parent, i as u32) as usize == root {
                            *node = Node::Excluded;
                        }
                    }
                }
            }
        }
        if fixed_now == 0 {
            return added;
        }
        added += fixed_now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Kernel, KernelKind};
    use crate::neighbours::CellGrid;
    use nalgebra::Vector2;

    #[test]
    fn scan_region_sees_air_above_a_flat_surface_but_not_below_it() {
        let (dx, h) = (0.1, 0.12);
        // a particle on top of a half-plane lattice (rows y ≤ 0), and one two rows below the top
        let lattice = |top: i32| {
            let mut v = Vec::new();
            for j in -3..=top {
                for i in -3..=3 {
                    if (i, j) != (0, 0) {
                        v.push(Vector2::new(i as f64 * dx, j as f64 * dx));
                    }
                }
            }
            v
        };
        let up = Vector2::new(0.0, 1.0);
        assert!(scan_region_is_empty(&up, h, lattice(0)));
        assert!(!scan_region_is_empty(&up, h, lattice(2)));
        // a neighbour inside the cone, and one only in the disc beyond it
        assert!(!scan_region_is_empty(&up, h, [Vector2::new(0.05, 0.1)]));
        assert!(!scan_region_is_empty(&up, h, [Vector2::new(0.08, 0.17)]));
        assert!(scan_region_is_empty(&up, h, [Vector2::new(0.15, 0.05)]));
    }

    #[test]
    fn an_unknown_among_surface_particles_only_goes_on_the_surface() {
        // a row of five particles: the two ends on the surface, then the middle three unknowns
        // coupled to each other stay; alone between surface particles, one goes on the surface
        let dx = 0.1;
        let kernel = Kernel::<2>::new(KernelKind::CubicSpline, 1.2 * dx);
        let pts: Vec<Vector2<f64>> = (0..5).map(|i| Vector2::new(i as f64 * dx, 0.0)).collect();
        let grid = CellGrid::new(&pts, kernel.support());
        let nl = NeighbourList::build(&pts, &grid, &pts, kernel.support(), true);
        let mut nodes = vec![Node::Unknown; 5];
        nodes[0] = Node::Fixed(0.0);
        nodes[4] = Node::Fixed(0.0);
        assert_eq!(pin_lone_unknowns(&mut nodes, &nl, |_| true), 0);
        // with 2.4 dx of support, particle 2 alone among fixed 0, 1, 3, 4
        nodes[1] = Node::Fixed(0.0);
        nodes[3] = Node::Fixed(0.0);
        assert_eq!(pin_lone_unknowns(&mut nodes, &nl, |_| true), 1);
        assert_eq!(nodes[2], Node::Fixed(0.0));
        // a wall neighbour (not water) does not count as an unknown neighbour
        let mut nodes = vec![
            Node::Fixed(0.0),
            Node::Unknown,
            Node::Unknown,
            Node::Fixed(0.0),
            Node::Fixed(0.0),
        ];
        assert_eq!(pin_lone_unknowns(&mut nodes, &nl, |i| i != 2), 1);
        assert_eq!(nodes[1], Node::Fixed(0.0));
        assert_eq!(nodes[2], Node::Unknown);
    }

    #[test]
    fn two_sealed_blobs_get_one_anchor_each() {
        let dx = 0.1;
        let kernel = Kernel::<2>::new(KernelKind::CubicSpline, 1.2 * dx);
        let mut pts = Vec::new();
        for (x0, n) in [(0.0, 5), (10.0, 4)] {
            for k in 0..n * n {
                pts.push(Vector2::new(x0 + (k % n) as f64 * dx, (k / n) as f64 * dx));
            }
        }
        let grid = CellGrid::new(&pts, kernel.support());
        let nl = NeighbourList::build(&pts, &grid, &pts, kernel.support(), true);
        let mut nodes = vec![Node::Unknown; pts.len()];
        let added = anchor_components(&mut nodes, &nl, |i| pts[i].y, |_| true);
        assert_eq!(added, 2);
        // the highest row, lowest index among equals
        assert_eq!(nodes[20], Node::Fixed(0.0));
        assert_eq!(nodes[25 + 12], Node::Fixed(0.0));
        assert_eq!(
            anchor_components(&mut nodes, &nl, |i| pts[i].y, |_| true),
            0
        );
    }
}
