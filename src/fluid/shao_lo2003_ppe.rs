//! The pressure Poisson equation (PPE) of incompressible SPH as a sparse symmetric
//! positive-definite system.
//!
//! Shao & Lo (2003), Adv. Water Resour. 26:787, write the Laplacian of the pressure over the
//! density (after Cummins & Rudman 1999, J. Comput. Phys. 152:584) as
//!
//! ```text
//! L_i(p) = Σ_j m_j 8/(ρ_i + ρ_j)² (p_i − p_j) F_ij,    F_ij = x_ij·∇_i W_ij / (|x_ij|² + η²),
//! ```
//!
//! with η = 0.1 h. F_ij ≤ 0 (the kernel gradient points from i towards j), so L is negative
//! semi-definite. Multiplying row i by −m_i gives
//!
//! ```text
//! Σ_j w_ij (−F_ij) (p_i − p_j) = −m_i s_i,     w_ij = m_i m_j 8/(ρ_i + ρ_j)²,
//! ```
//!
//! a weighted graph Laplacian: symmetric because w_ij and F_ij are, diagonally dominant with
//! non-positive off-diagonal entries (an M-matrix), and positive definite once every connected
//! group of unknowns touches a node of known pressure. This module assembles it for any
//! symmetric pair weight w_ij: the water uses the mass form above; porous soil will use the
//! volume form w_ij = V_i V_j 2 c_ij with c_ij the pair-mean porosity over ρ_w, which is the same
//! operator for water of uniform density (c = 1/ρ). Rows scaled by the mass (not the volume)
//! keep the matrix symmetric when densities differ.
//!
//! Nodes of known pressure (the free surface, p = 0, or the ghost values of a manufactured
//! problem) are eliminated: their columns move to the right-hand side. Excluded nodes do not
//! take part at all (a homogeneous Neumann condition across them).

use crate::kernel::Kernel;
use crate::linsolve::{CsrMatrix, LinsolveError};
use crate::neighbours::NeighbourList;
use nalgebra::Vector2;
use rayon::prelude::*;

/// The role of a node in the pressure system.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Node {
    /// Its pressure is solved for.
    Unknown,
    /// Its pressure is known (Dirichlet): free-surface particles (0) or ghost values.
    Fixed(f64),
    /// Not part of the system.
    Excluded,
}

/// η² = (0.1 h)², the regularisation of F_ij.
pub fn eta2(kernel: &Kernel<2>) -> f64 {
    (0.1 * kernel.h).powi(2)
}

/// F_ij = x_ij·∇_i W_ij / (|x_ij|² + η²) = r ∂W/∂r / (r² + η²) (≤ 0).
#[inline]
pub fn pair_factor(kernel: &Kernel<2>, r: f64, eta2: f64) -> f64 {
    r * kernel.dw_dr(r) / (r * r + eta2)
}

/// An assembled pressure system A p = b over the unknown nodes.
pub struct PpeSystem {
    pub matrix: CsrMatrix,
    pub rhs: Vec<f64>,
    /// Node of each unknown (row/column order of the matrix).
    pub node_of_unknown: Vec<u32>,
    /// Unknown index of each node, `u32::MAX` for fixed and excluded nodes.
    pub unknown_of_node: Vec<u32>,
}

impl PpeSystem {
    /// Scatters a solution over the unknowns back to the nodes (fixed nodes get their value,
    /// excluded nodes 0).
    pub fn scatter(&self, nodes: &[Node], x: &[f64], out: &mut [f64]) {
        out.par_iter_mut().enumerate().for_each(|(n, o)| {
            *o = match nodes[n] {
                Node::Unknown => x[self.unknown_of_node[n] as usize],
                Node::Fixed(v) => v,
                Node::Excluded => 0.0,
            }
        });
    }

    /// Gathers a node field onto the unknowns (the warm start).
    pub fn gather(&self, field: &[f64]) -> Vec<f64> {
        self.node_of_unknown
            .iter()
            .map(|&n| field[n as usize])
            .collect()
    }
}

/// Assembles A p = b. `row_source[n]` is the right-hand side of node n's row before the fixed
/// columns are moved over (−m_n s_n in the mass form); `pair_weight(i, j)` is the symmetric
/// w_ij. The unknowns are numbered in cell order (cells of side 2h, row by row), which keeps
/// IC(0) effective however the particles have moved.
pub fn assemble(
    positions: &[Vector2<f64>],
    neighbours: &NeighbourList,
    kernel: &Kernel<2>,
    nodes: &[Node],
    row_source: &[f64],
    pair_weight: impl Fn(usize, usize) -> f64 + Sync,
) -> Result<PpeSystem, LinsolveError> {
    let cell = kernel.support();
    let key = |n: usize| {
        let x = positions[n];
        ((x.y / cell).floor() as i64, (x.x / cell).floor() as i64, n)
    };
    let mut node_of_unknown: Vec<u32> = (0..nodes.len())
        .filter(|&n| nodes[n] == Node::Unknown)
        .map(|n| n as u32)
        .collect();
    node_of_unknown.par_sort_unstable_by_key(|&n| key(n as usize));
    let mut unknown_of_node = vec![u32::MAX; nodes.len()];
    for (k, &n) in node_of_unknown.iter().enumerate() {
        unknown_of_node[n as usize] = k as u32;
    }
    let e2 = eta2(kernel);
    let rows: Vec<(Vec<(usize, f64)>, f64)> = node_of_unknown
        .par_iter()
        .enumerate()
        .map(|(k, &i)| {
            let i = i as usize;
            let mut row = Vec::with_capacity(neighbours.of(i).len() + 1);
            let mut diag = 0.0;
            let mut b = row_source[i];
            for &j in neighbours.of(i) {
                let j = j as usize;
                if nodes[j] == Node::Excluded {
                    continue;
                }
                let r = (positions[i] - positions[j]).norm();
                let a_ij = pair_weight(i, j) * pair_factor(kernel, r, e2);
                diag -= a_ij;
                match nodes[j] {
                    Node::Unknown => row.push((unknown_of_node[j] as usize, a_ij)),
                    Node::Fixed(v) => b -= a_ij * v,
                    Node::Excluded => unreachable!("skipped above"),
                }
            }
            row.push((k, diag));
            row.sort_unstable_by_key(|e| e.0);
            (row, b)
        })
        .collect();
    let rhs = rows.iter().map(|r| r.1).collect();
    let matrix = CsrMatrix::from_rows(&rows.iter().map(|r| &r.0[..]).collect::<Vec<_>>())?;
    Ok(PpeSystem {
        matrix,
        rhs,
        node_of_unknown,
        unknown_of_node,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelKind;
    use crate::neighbours::CellGrid;

    #[test]
    fn a_lattice_block_gives_a_symmetric_m_matrix() {
        let dx = 0.1;
        let kernel = Kernel::<2>::new(KernelKind::CubicSpline, 1.2 * dx);
        let pts: Vec<Vector2<f64>> = (0..100)
            .map(|k| Vector2::new((k % 10) as f64 * dx, (k / 10) as f64 * dx))
            .collect();
        let grid = CellGrid::new(&pts, kernel.support());
        let nl = NeighbourList::build(&pts, &grid, &pts, kernel.support(), true);
        let nodes: Vec<Node> = (0..100)
            .map(|k| {
                if k >= 90 {
                    Node::Fixed(0.0)
                } else {
                    Node::Unknown
                }
            })
            .collect();
        let sys = assemble(&pts, &nl, &kernel, &nodes, &vec![1.0; 100], |_, _| 2.0).unwrap();
        assert_eq!(sys.matrix.n(), 90);
        assert!(sys.matrix.is_symmetric(1e-14));
        for k in 0..90 {
            let (cols, vals) = sys.matrix.row(k);
            let off: f64 = cols
                .iter()
                .zip(vals)
                .filter(|(&c, _)| c as usize != k)
                .map(|(_, v)| {
                    assert!(*v <= 0.0);
                    -v
                })
                .sum();
            let diag = sys.matrix.diagonal()[k];
            assert!(diag >= off * (1.0 - 1e-12));
        }
    }
}
