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
//! symmetric pair weight w_ij. The water uses the volume form of DESIGN.md, rows scaled by V_i,
//!
//! ```text
//! Σ_j w_ij (−F_ij) (p_i − p_j) = −V_i s_i,     w_ij = V_i V_j 2 c_ij,
//! ```
//!
//! with c_ij the pair's mobility over Δt (`fluid::seepage`; 1/ρ0 in free water, where it is the mass form
//! divided by ρ0): it stays symmetric when porosity varies from pair to pair, which is what pore
//! water needs.
//!
//! Nodes of known pressure (the free surface, p = 0, or the ghost values of a manufactured
//! problem) are eliminated: their columns move to the right-hand side. Excluded nodes do not
//! take part at all (a homogeneous Neumann condition across them).

use crate::kernel::Kernel;
use crate::linsolve::{CsrMatrix, LinsolveError};
use crate::neighbours::{CellGrid, NeighbourList};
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
/// w_ij, and the pair coefficient is w_ij F_ij with F_ij from `kernel`. The unknowns are
/// numbered in the cell order of a grid of cells of side 2h.
pub fn assemble(
    positions: &[Vector2<f64>],
    neighbours: &NeighbourList,
    kernel: &Kernel<2>,
    nodes: &[Node],
    row_source: &[f64],
    pair_weight: impl Fn(usize, usize) -> f64 + Sync,
) -> Result<PpeSystem, LinsolveError> {
    let e2 = eta2(kernel);
    let grid = CellGrid::new(positions, kernel.support());
    assemble_with(
        grid.points_in_cell_order(),
        neighbours,
        nodes,
        row_source,
        |_, i, j| {
            let r = (positions[i] - positions[j]).norm();
            pair_weight(i, j) * pair_factor(kernel, r, e2)
        },
    )
}

/// Assembles A p = b from the off-diagonal coefficient a_ij = w_ij F_ij (≤ 0) of each
/// neighbour pair, given as `coefficient(pair index in the neighbour list, i, j)`, so a caller
/// that has the pairs' kernel values already does not recompute them. The unknowns are
/// numbered in the order of `node_order` (a permutation of the nodes): a cell order keeps
/// IC(0) effective however the particles have moved, and when the neighbour lists come from
/// the same cell grid their entries arrive in column order and need no sorting.
pub fn assemble_with(
    node_order: &[u32],
    neighbours: &NeighbourList,
    nodes: &[Node],
    row_source: &[f64],
    coefficient: impl Fn(usize, usize, usize) -> f64 + Sync,
) -> Result<PpeSystem, LinsolveError> {
    let node_of_unknown: Vec<u32> = node_order
        .iter()
        .copied()
        .filter(|&n| nodes[n as usize] == Node::Unknown)
        .collect();
    let mut unknown_of_node = vec![u32::MAX; nodes.len()];
    for (k, &n) in node_of_unknown.iter().enumerate() {
        unknown_of_node[n as usize] = k as u32;
    }
    // pass 1: entries per row (unknown neighbours and the diagonal)
    let mut row_ptr = vec![0usize; node_of_unknown.len() + 1];
    row_ptr[1..]
        .par_iter_mut()
        .zip(&node_of_unknown)
        .for_each(|(len, &i)| {
            let unknowns = neighbours
                .of(i as usize)
                .iter()
                .filter(|&&j| nodes[j as usize] == Node::Unknown);
            *len = 1 + unknowns.count();
        });
    for k in 1..row_ptr.len() {
        row_ptr[k] += row_ptr[k - 1];
    }
    // pass 2: every row fills its own slice of the entry arrays
    let nnz = row_ptr[node_of_unknown.len()];
    let mut col = vec![0u32; nnz];
    let mut val = vec![0.0; nnz];
    let mut rhs = vec![0.0; node_of_unknown.len()];
    let mut row_slices = Vec::with_capacity(node_of_unknown.len());
    let (mut col_rest, mut val_rest) = (&mut col[..], &mut val[..]);
    for k in 0..node_of_unknown.len() {
        let len = row_ptr[k + 1] - row_ptr[k];
        let (c, cr) = std::mem::take(&mut col_rest).split_at_mut(len);
        let (v, vr) = std::mem::take(&mut val_rest).split_at_mut(len);
        (col_rest, val_rest) = (cr, vr);
        row_slices.push((c, v));
    }
    row_slices
        .par_iter_mut()
        .zip(rhs.par_iter_mut())
        .enumerate()
        .for_each(|(k, ((cols, vals), b))| {
            let i = node_of_unknown[k] as usize;
            let first = neighbours.start[i] as usize;
            let mut diag = 0.0;
            *b = row_source[i];
            // the diagonal's slot: before the first larger column, if the columns come sorted
            let mut diag_slot = None;
            let mut e = 0;
            for (p, &j) in neighbours.of(i).iter().enumerate() {
                let j = j as usize;
                let a_ij = match nodes[j] {
                    Node::Excluded => continue,
                    _ => coefficient(first + p, i, j),
                };
                diag -= a_ij;
                match nodes[j] {
                    Node::Unknown => {
                        if diag_slot.is_none() && unknown_of_node[j] > k as u32 {
                            diag_slot = Some(e);
                            e += 1;
                        }
                        cols[e] = unknown_of_node[j];
                        vals[e] = a_ij;
                        e += 1;
                    }
                    Node::Fixed(v) => *b -= a_ij * v,
                    Node::Excluded => unreachable!("skipped above"),
                }
            }
            let d = diag_slot.unwrap_or(e);
            cols[d] = k as u32;
            vals[d] = diag;
            if !cols.is_sorted() {
                let mut entries: Vec<(u32, f64)> =
                    cols.iter().copied().zip(vals.iter().copied()).collect();
                entries.sort_unstable_by_key(|e| e.0);
                for (m, (c, v)) in entries.into_iter().enumerate() {
                    (cols[m], vals[m]) = (c, v);
                }
            }
        });
    drop(row_slices);
    let matrix = CsrMatrix::from_parts(row_ptr, col, val)?;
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
