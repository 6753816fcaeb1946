//! Preconditioned conjugate gradients with deterministic parallel kernels.
//!
//! Algorithm (Hestenes & Stiefel, "Methods of conjugate gradients for solving
//! linear systems", J. Res. Nat. Bur. Standards 49 (1952) 409–436), with a
//! symmetric positive-definite preconditioner `M`:
//!
//! ```text
//! r = b − A x,  z = M⁻¹ r,  p = z
//! repeat:  q = A p,  α = (r·z)/(p·q),  x += α p,  r −= α q
//!          stop if ‖r‖ <= tol ‖b‖
//!          z = M⁻¹ r,  β = (r·z)_new/(r·z)_old,  p = z + β p
//! ```
//!
//! When the recursively updated residual meets the tolerance, the true
//! residual `b − A x` is computed; if it does not meet it (rounding drift),
//! CG restarts from it. The reported residual is always the true one.
//!
//! Determinism: every reduction is split into fixed chunks of [`CHUNK`]
//! entries whose partial sums are computed in parallel and then added
//! sequentially in chunk order, so the result is bit-identical for any
//! number of threads (rayon's own `sum()` is not).

use rayon::prelude::*;

use super::{CsrMatrix, Preconditioner};

/// A symmetric positive-definite operator `y = A x` that CG can solve with: an assembled
/// [`CsrMatrix`] (the PPE), or a matrix-free product such as the density correction's J Jᵀ
/// ([`crate::fluid::density_correction`]). `apply` must not depend on the thread count.
pub trait LinearOperator: Sync {
    /// Number of unknowns.
    fn n(&self) -> usize;
    /// `y = A x`.
    fn apply(&self, x: &[f64], y: &mut [f64]);
    /// The operator as an assembled matrix, whose rows CG evaluates one by one to fuse the
    /// product with its dot products; `None` for a matrix-free operator.
    fn as_csr(&self) -> Option<&CsrMatrix> {
        None
    }
}

impl LinearOperator for CsrMatrix {
    fn n(&self) -> usize {
        CsrMatrix::n(self)
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.matvec(x, y);
    }
    fn as_csr(&self) -> Option<&CsrMatrix> {
        Some(self)
    }
}

/// Entries per partial sum in the deterministic reductions.
const CHUNK: usize = 1024;

/// Fewest chunks a thread takes in the vector updates and dot products: they cost about a
/// nanosecond an entry, less than waking a second thread for a few thousand entries (measured
/// on a 5000-unknown PPE: 0.33 ms a CG iteration with every operation split across 2 threads).
const VECTOR_MIN_CHUNKS: usize = 16;

/// Stopping criteria.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgOptions {
    /// Stop when `‖b − A x‖₂ <= rel_tol · ‖b‖₂`.
    pub rel_tol: f64,
    /// Upper bound on the number of iterations (matrix-vector products).
    pub max_iter: usize,
}

impl Default for CgOptions {
    fn default() -> Self {
        Self {
            rel_tol: 1e-8,
            max_iter: 1000,
        }
    }
}

/// Outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgReport {
    /// CG iterations performed.
    pub iterations: usize,
    /// True relative residual `‖b − A x‖₂ / ‖b‖₂` of the returned `x`.
    pub relative_residual: f64,
    /// Whether `relative_residual <= rel_tol`. `false` after `max_iter`
    /// iterations or a breakdown (`p·Ap <= 0`: `A` or `M` is not SPD).
    pub converged: bool,
}

/// Work vectors of a solve; keep one alive to reuse its allocations across
/// time steps (they are resized when `n` changes).
#[derive(Debug, Clone, Default)]
pub struct CgWorkspace {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    partials: Vec<f64>,
}

/// Solves `A x = b` with a fresh workspace; `x` holds the initial guess on
/// entry and the solution on exit. See [`CgWorkspace::solve`].
pub fn conjugate_gradient(
    a: &impl LinearOperator,
    b: &[f64],
    x: &mut [f64],
    precond: &Preconditioner,
    opts: &CgOptions,
) -> CgReport {
    CgWorkspace::new().solve(a, b, x, precond, opts)
}

impl CgWorkspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// Solves `A x = b` (A symmetric positive definite) by preconditioned CG,
    /// warm-started from `x`. If `b = 0`, returns `x = 0` after 0 iterations.
    pub fn solve(
        &mut self,
        a: &impl LinearOperator,
        b: &[f64],
        x: &mut [f64],
        precond: &Preconditioner,
        opts: &CgOptions,
    ) -> CgReport {
        let n = a.n();
        assert_eq!(b.len(), n, "conjugate_gradient: b has the wrong length");
        assert_eq!(x.len(), n, "conjugate_gradient: x has the wrong length");
        for v in [&mut self.r, &mut self.z, &mut self.p, &mut self.q] {
            v.resize(n, 0.0);
        }
        self.partials.resize(n.div_ceil(CHUNK), 0.0);
        let Self {
            r,
            z,
            p,
            q,
            partials,
        } = self;

        let b_norm = dot(b, b, partials).sqrt();
        if b_norm == 0.0 {
            x.fill(0.0);
            return CgReport {
                iterations: 0,
                relative_residual: 0.0,
                converged: true,
            };
        }
        let target = opts.rel_tol * b_norm;
        // from x = 0 (the density correction's start) the residual is b itself
        let mut r_norm = if x.iter().all(|&v| v == 0.0) {
            r.copy_from_slice(b);
            b_norm
        } else {
            residual(a, b, x, r, partials).sqrt()
        };
        let mut converged = r_norm <= target;
        let mut r_is_true = true;
        let mut iterations = 0;
        let mut rz = if converged {
            0.0
        } else {
            restart(precond, r, z, p, partials)
        };
        while !converged && iterations < opts.max_iter {
            let pq = matvec_dot(a, p, q, partials);
            if pq.is_nan() || pq <= 0.0 {
                break;
            }
            let alpha = rz / pq;
            r_norm = update_x_r(alpha, p, q, x, r, partials).sqrt();
            r_is_true = false;
            iterations += 1;
            if r_norm <= target {
                r_norm = residual(a, b, x, r, partials).sqrt();
                r_is_true = true;
                converged = r_norm <= target;
                if !converged {
                    rz = restart(precond, r, z, p, partials);
                }
                continue;
            }
            precond.apply(r, z);
            let rz_new = dot(r, z, partials);
            let beta = rz_new / rz;
            rz = rz_new;
            update_p(beta, z, p);
        }
        if !r_is_true {
            r_norm = residual(a, b, x, r, partials).sqrt();
        }
        CgReport {
            iterations,
            relative_residual: r_norm / b_norm,
            converged: r_norm <= target,
        }
    }
}

/// `z = M⁻¹ r`, `p = z`; returns `r·z`.
fn restart(
    precond: &Preconditioner,
    r: &[f64],
    z: &mut [f64],
    p: &mut [f64],
    partials: &mut [f64],
) -> f64 {
    precond.apply(r, z);
    p.copy_from_slice(z);
    dot(r, z, partials)
}

/// Sum of the chunk partial sums, in chunk order.
fn ordered_sum(partials: &[f64]) -> f64 {
    partials.iter().sum()
}

/// Sequential dot product with four accumulators (fixed order).
#[inline]
fn local_dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let tail: f64 = xc
        .remainder()
        .iter()
        .zip(yc.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (a, b) in xc.zip(yc) {
        for ((s, &u), &v) in acc.iter_mut().zip(a).zip(b) {
            *s += u * v;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Deterministic `x·y`.
fn dot(x: &[f64], y: &[f64], partials: &mut [f64]) -> f64 {
    partials
        .par_iter_mut()
        .zip(x.par_chunks(CHUNK).zip(y.par_chunks(CHUNK)))
        .with_min_len(VECTOR_MIN_CHUNKS)
        .for_each(|(s, (xc, yc))| *s = local_dot(xc, yc));
    ordered_sum(partials)
}

/// `q = A p`; returns `p·q` (deterministic).
fn matvec_dot(a: &impl LinearOperator, p: &[f64], q: &mut [f64], partials: &mut [f64]) -> f64 {
    let Some(a) = a.as_csr() else {
        a.apply(p, q);
        return dot(p, q, partials);
    };
    partials
        .par_iter_mut()
        .zip(q.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (s, qc))| {
            let start = c * CHUNK;
            for (k, qi) in qc.iter_mut().enumerate() {
                *qi = a.row_dot(start + k, p);
            }
            *s = local_dot(&p[start..start + qc.len()], qc);
        });
    ordered_sum(partials)
}

/// `r = b − A x`; returns `r·r` (deterministic).
fn residual(
    a: &impl LinearOperator,
    b: &[f64],
    x: &[f64],
    r: &mut [f64],
    partials: &mut [f64],
) -> f64 {
    let Some(a) = a.as_csr() else {
        a.apply(x, r);
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        return dot(r, r, partials);
    };
    partials
        .par_iter_mut()
        .zip(r.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (s, rc))| {
            let start = c * CHUNK;
            for (k, ri) in rc.iter_mut().enumerate() {
                *ri = b[start + k] - a.row_dot(start + k, x);
            }
            *s = local_dot(rc, rc);
        });
    ordered_sum(partials)
}

/// `x += α p`, `r −= α q`; returns `r·r` (deterministic).
fn update_x_r(
    alpha: f64,
    p: &[f64],
    q: &[f64],
    x: &mut [f64],
    r: &mut [f64],
    partials: &mut [f64],
) -> f64 {
    partials
        .par_iter_mut()
        .zip(x.par_chunks_mut(CHUNK).zip(r.par_chunks_mut(CHUNK)))
        .zip(p.par_chunks(CHUNK).zip(q.par_chunks(CHUNK)))
        .with_min_len(VECTOR_MIN_CHUNKS)
        .for_each(|((s, (xc, rc)), (pc, qc))| {
            for (xi, &pi) in xc.iter_mut().zip(pc) {
                *xi += alpha * pi;
            }
            for (ri, &qi) in rc.iter_mut().zip(qc) {
                *ri -= alpha * qi;
            }
            *s = local_dot(rc, rc);
        });
    ordered_sum(partials)
}

/// `p = z + β p`.
fn update_p(beta: f64, z: &[f64], p: &mut [f64]) {
    p.par_chunks_mut(CHUNK)
        .zip(z.par_chunks(CHUNK))
        .with_min_len(VECTOR_MIN_CHUNKS)
        .for_each(|(pc, zc)| {
            for (pi, &zi) in pc.iter_mut().zip(zc) {
                *pi = zi + beta * *pi;
            }
        });
}

#[cfg(test)]
mod tests {
    use super::super::test_matrices::laplacian_5pt;
    use super::*;

    #[test]
    fn zero_rhs_returns_zero() {
        let a = laplacian_5pt(10);
        let mut x = vec![1.0; a.n()];
        let rep = conjugate_gradient(
            &a,
            &vec![0.0; a.n()],
            &mut x,
            &Preconditioner::Identity,
            &CgOptions::default(),
        );
        assert_eq!(rep.iterations, 0);
        assert!(rep.converged);
        assert!(x.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn plain_cg_is_exact_in_n_steps_on_a_small_system() {
        // In exact arithmetic CG terminates in at most n steps.
        let a = laplacian_5pt(3);
        let b: Vec<f64> = (0..9).map(|i| 1.0 + i as f64).collect();
        let mut x = vec![0.0; 9];
        let opts = CgOptions {
            rel_tol: 1e-13,
            max_iter: 9,
        };
        let rep = conjugate_gradient(&a, &b, &mut x, &Preconditioner::Identity, &opts);
        assert!(rep.converged, "{rep:?}");
        let mut ax = vec![0.0; 9];
        a.matvec(&x, &mut ax);
        let err = ax.iter().zip(&b).map(|(u, v)| (u - v).powi(2)).sum::<f64>();
        let bb = b.iter().map(|v| v * v).sum::<f64>();
        assert!((err / bb).sqrt() <= 1e-13);
        assert!(((err / bb).sqrt() - rep.relative_residual).abs() < 1e-15);
    }

    #[test]
    fn reports_non_convergence() {
        let a = laplacian_5pt(20);
        let b = vec![1.0; a.n()];
        let mut x = vec![0.0; a.n()];
        let opts = CgOptions {
            rel_tol: 1e-12,
            max_iter: 5,
        };
        let rep = conjugate_gradient(&a, &b, &mut x, &Preconditioner::Identity, &opts);
        assert_eq!(rep.iterations, 5);
        assert!(!rep.converged);
        assert!(rep.relative_residual > 1e-12);
    }
}
