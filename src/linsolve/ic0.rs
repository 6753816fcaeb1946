//! Zero-fill incomplete Cholesky factorisation, IC(0), with Manteuffel's
//! diagonal shift on breakdown.
//!
//! IC(0) (Meijerink & van der Vorst, "An iterative solution method for linear
//! systems of which the coefficient matrix is a symmetric M-matrix", Math.
//! Comp. 31 (1977) 148–162) computes a lower-triangular `L` with the sparsity
//! pattern of the lower triangle of `A` such that `(L Lᵀ)_ij = A_ij` on that
//! pattern. It exists for M-matrices (such as SPH Laplacians), but can break
//! down (non-positive pivot) for general SPD matrices. Then, following
//! Manteuffel ("An incomplete factorization technique for positive definite
//! linear systems", Math. Comp. 34 (1980) 473–497), the factorisation is
//! retried on `A + α diag(A)` for growing `α`. For SPD `A`,
//! `|a_ij| < sqrt(a_ii a_jj)`, so once `α` reaches the largest number of
//! off-diagonal entries per row the diagonally scaled shifted matrix is
//! strictly diagonally dominant (an H-matrix) and IC(0) exists.
//!
//! Row-oriented algorithm, for `i = 0..n` and each `k < i` in row `i` of `L`:
//!
//! ```text
//! l_ik = (a_ik − Σ_{j<k} l_ij l_kj) / l_kk,     l_ii = sqrt(a_ii − Σ_{k<i} l_ik²)
//! ```
//!
//! The sums run over the intersection of two sorted rows of `L`, found by a
//! merge, so the cost is `O(Σ_i Σ_{k ∈ row i} (len_i + len_k))`, i.e.
//! `O(nnz · row length)` with no dependence on `n` beyond that.
//!
//! Modified IC(0), MIC(0) (Gustafsson, "A class of first order factorization
//! methods", BIT 18 (1978) 142–156): the fill-in that IC(0) drops is instead
//! subtracted from the diagonals of the two rows it would have entered, times
//! a relaxation τ ≤ 1, so that for τ = 1 the factor keeps A's row sums,
//! `L Lᵀ e = A e`. For Poisson matrices this lowers the condition number of
//! the preconditioned system from O(h⁻²) to O(h⁻¹); τ slightly below 1 guards
//! against pivots near zero. It is computed right-looking, column by column
//! (the column's rank-one update of the trailing rows is where the fill-in
//! appears), on `Lᵀ` stored by rows, then transposed.

use super::{CsrMatrix, LinsolveError};

/// The MIC(0) relaxation τ the solver uses: 0.97, as is usual for Poisson problems (measured
/// on a 5000-unknown SPH pressure matrix: 28 CG iterations against IC(0)'s 50; τ = 1 took 37).
pub const MIC0_RELAXATION: f64 = 0.97;

/// Diagonal shifts `α` tried in turn (`A + α diag(A)`).
const SHIFTS: [f64; 8] = [0.0, 1e-3, 1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3];

/// A pivot `a_ii − Σ l_ik²` at most this fraction of `a_ii` is within a few
/// rounding errors of zero (or negative) and counts as a breakdown.
const MIN_PIVOT_RATIO: f64 = 64.0 * f64::EPSILON;

/// IC(0) factor `L` of a symmetric matrix; only the lower triangle of the
/// input is read. The strictly lower part is stored by rows, the diagonal as
/// reciprocals (the substitutions then multiply instead of divide, which
/// shortens their latency-bound dependency chain).
#[derive(Debug, Clone)]
pub struct Ic0 {
    n: usize,
    row_ptr: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
    inv_diag: Vec<f64>,
    shift: f64,
    /// τ of MIC(0); 0 for plain IC(0).
    relaxation: f64,
    /// MIC(0) work arrays: `Lᵀ` by rows and the running diagonal.
    upper: Upper,
}

/// `Lᵀ` by rows (the strictly upper pattern of `A`) during a MIC(0)
/// factorisation, and the trailing diagonal.
#[derive(Debug, Clone, Default)]
struct Upper {
    row_ptr: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
    diag: Vec<f64>,
}

impl Ic0 {
    /// Factors `a`, shifting the diagonal if the plain IC(0) breaks down.
    ///
    /// Fails with [`LinsolveError::NonPositiveDiagonal`] if some `A_ii <= 0`
    /// and with [`LinsolveError::Ic0Breakdown`] if even the largest shift
    /// breaks down (impossible for SPD `a` with at most 1000 off-diagonal
    /// entries per row).
    pub fn factor(a: &CsrMatrix) -> Result<Self, LinsolveError> {
        Self::factor_modified(a, 0.0)
    }

    /// Factors `a` by MIC(0) with relaxation `tau` in (0, 1] (0: plain
    /// IC(0)), with the same shift retry.
    pub fn factor_modified(a: &CsrMatrix, tau: f64) -> Result<Self, LinsolveError> {
        assert!(
            (0.0..=1.0).contains(&tau),
            "MIC(0) relaxation outside [0, 1]"
        );
        let mut ic = Self {
            n: 0,
            row_ptr: vec![0],
            col: Vec::new(),
            val: Vec::new(),
            inv_diag: Vec::new(),
            shift: 0.0,
            relaxation: tau,
            upper: Upper::default(),
        };
        ic.refactor(a)?;
        Ok(ic)
    }

    /// Re-factors for a new matrix, reusing the allocations. The pattern may
    /// differ from the previous one; the shift search restarts at `α = 0`.
    /// On error the factor is emptied (applying it then panics).
    pub fn refactor(&mut self, a: &CsrMatrix) -> Result<(), LinsolveError> {
        if let Err(err) = self.build_pattern(a) {
            self.clear();
            return Err(err);
        }
        let mut failed_row = 0;
        for alpha in SHIFTS {
            let result = if self.relaxation > 0.0 {
                self.factor_values_modified(a, alpha)
            } else {
                self.factor_values(a, alpha)
            };
            match result {
                Ok(()) => {
                    self.shift = alpha;
                    return Ok(());
                }
                Err(row) => failed_row = row,
            }
        }
        self.clear();
        Err(LinsolveError::Ic0Breakdown {
            row: failed_row,
            last_shift: SHIFTS[SHIFTS.len() - 1],
        })
    }

    /// The shift `α` of the factored matrix `A + α diag(A)` (0 if none).
    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// Dimension of the factored matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Non-zeros of `L`, diagonal included.
    pub fn nnz(&self) -> usize {
        self.val.len() + self.n
    }

    /// `z = (L Lᵀ)⁻¹ r` by a forward and a backward substitution. Both are
    /// sequential (each unknown depends on the previous ones), so the result
    /// is independent of the thread count.
    pub fn solve(&self, r: &[f64], z: &mut [f64]) {
        assert_eq!(r.len(), self.n, "IC(0) solve: r has the wrong length");
        assert_eq!(z.len(), self.n, "IC(0) solve: z has the wrong length");
        // L y = r (y stored in z).
        for i in 0..self.n {
            let (cols, vals) = self.row(i);
            let s: f64 = cols
                .iter()
                .zip(vals)
                .map(|(&j, &l)| l * z[j as usize])
                .sum();
            z[i] = (r[i] - s) * self.inv_diag[i];
        }
        // Lᵀ z = y, column-oriented: scatter each solved unknown upwards.
        for i in (0..self.n).rev() {
            let (cols, vals) = self.row(i);
            let zi = z[i] * self.inv_diag[i];
            z[i] = zi;
            for (&j, &l) in cols.iter().zip(vals) {
                z[j as usize] -= l * zi;
            }
        }
    }

    /// Strictly lower columns and values of row `i`.
    #[inline]
    fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let range = self.row_ptr[i]..self.row_ptr[i + 1];
        (&self.col[range.clone()], &self.val[range])
    }

    /// Copies the strictly-lower pattern of `a` (a prefix of each sorted
    /// row, ending just before the diagonal).
    fn build_pattern(&mut self, a: &CsrMatrix) -> Result<(), LinsolveError> {
        self.n = a.n();
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.col.clear();
        for i in 0..a.n() {
            let (k, a_ii) = a.diagonal_position(i);
            if a_ii <= 0.0 {
                return Err(LinsolveError::NonPositiveDiagonal { row: i });
            }
            self.col.extend_from_slice(&a.row(i).0[..k]);
            self.row_ptr.push(self.col.len());
        }
        self.val.clear();
        self.val.resize(self.col.len(), 0.0);
        self.inv_diag.clear();
        self.inv_diag.resize(self.n, 0.0);
        Ok(())
    }

    /// Numeric IC(0) of `A + α diag(A)` on the current pattern; returns the
    /// row of a breakdown.
    fn factor_values(&mut self, a: &CsrMatrix, alpha: f64) -> Result<(), usize> {
        for i in 0..self.n {
            let (start, end) = (self.row_ptr[i], self.row_ptr[i + 1]);
            // A's strictly lower entries of row i, then its diagonal.
            let a_lower = &a.values()[a.row_ptr()[i]..][..=end - start];
            self.val[start..end].copy_from_slice(&a_lower[..end - start]);
            let a_ii = a_lower[end - start] * (1.0 + alpha);
            let mut pivot = a_ii;
            for p in start..end {
                let k = self.col[p] as usize;
                let row_k = self.row_ptr[k]..self.row_ptr[k + 1];
                let l_ik = (self.val[p] - self.sparse_dot(start..p, row_k)) * self.inv_diag[k];
                self.val[p] = l_ik;
                pivot -= l_ik * l_ik;
            }
            if pivot.is_nan() || pivot <= MIN_PIVOT_RATIO * a_ii {
                return Err(i);
            }
            self.inv_diag[i] = 1.0 / pivot.sqrt();
        }
        Ok(())
    }

    /// Numeric MIC(0) of `A + α diag(A)` on the current pattern (see the
    /// module documentation); returns the row of a breakdown.
    fn factor_values_modified(&mut self, a: &CsrMatrix, alpha: f64) -> Result<(), usize> {
        let n = self.n;
        let tau = self.relaxation;
        let u = &mut self.upper;
        u.row_ptr.clear();
        u.row_ptr.push(0);
        u.col.clear();
        u.val.clear();
        u.diag.clear();
        for i in 0..n {
            let (k, a_ii) = a.diagonal_position(i);
            let (cols, vals) = a.row(i);
            u.col.extend_from_slice(&cols[k + 1..]);
            u.val.extend_from_slice(&vals[k + 1..]);
            u.row_ptr.push(u.col.len());
            u.diag.push(a_ii * (1.0 + alpha));
        }
        for j in 0..n {
            let a_jj = a.diagonal_position(j).1 * (1.0 + alpha);
            let pivot = u.diag[j];
            if pivot.is_nan() || pivot <= MIN_PIVOT_RATIO * a_jj {
                return Err(j);
            }
            let inv = 1.0 / pivot.sqrt();
            self.inv_diag[j] = inv;
            let row_j = u.row_ptr[j]..u.row_ptr[j + 1];
            for p in row_j.clone() {
                u.val[p] *= inv;
            }
            // rank-one update of the trailing rows by column j of L
            for p in row_j.clone() {
                let k = u.col[p] as usize;
                let l_kj = u.val[p];
                u.diag[k] -= l_kj * l_kj;
                for q in p + 1..row_j.end {
                    let m = u.col[q];
                    let update = l_kj * u.val[q];
                    let row_k = &u.col[u.row_ptr[k]..u.row_ptr[k + 1]];
                    match row_k.binary_search(&m) {
                        Ok(pos) => u.val[u.row_ptr[k] + pos] -= update,
                        Err(_) => {
                            u.diag[k] -= tau * update;
                            u.diag[m as usize] -= tau * update;
                        }
                    }
                }
            }
        }
        // L by rows from Lᵀ by rows: row i of L holds column i of Lᵀ, and the
        // pattern (built by `build_pattern`) is already that of A's lower part
        let mut fill: Vec<usize> = self.row_ptr[..n].to_vec();
        for j in 0..n {
            for p in u.row_ptr[j]..u.row_ptr[j + 1] {
                let i = u.col[p] as usize;
                debug_assert_eq!(self.col[fill[i]] as usize, j);
                self.val[fill[i]] = u.val[p];
                fill[i] += 1;
            }
        }
        Ok(())
    }

    /// `Σ val[p] val[q]` over positions `p ∈ a`, `q ∈ b` with equal columns
    /// (a merge of two sorted column ranges).
    #[inline]
    fn sparse_dot(&self, a: std::ops::Range<usize>, b: std::ops::Range<usize>) -> f64 {
        let (mut p, mut q) = (a.start, b.start);
        let mut sum = 0.0;
        while p < a.end && q < b.end {
            let (cp, cq) = (self.col[p], self.col[q]);
            if cp < cq {
                p += 1;
            } else if cp > cq {
                q += 1;
            } else {
                sum += self.val[p] * self.val[q];
                p += 1;
                q += 1;
            }
        }
        sum
    }

    /// Empties the factor after a failed (re)factorisation.
    fn clear(&mut self) {
        self.n = 0;
        self.row_ptr.truncate(1);
        self.col.clear();
        self.val.clear();
        self.inv_diag.clear();
        self.shift = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_matrices::{kershaw_chain, laplacian_5pt, sph_laplacian};
    use super::*;

    /// `(L Lᵀ)_ij = Σ_{k<j} l_ik l_jk + l_ij l_jj` for `j <= i`.
    fn llt_entry(ic: &Ic0, i: usize, j: usize) -> f64 {
        let strict = |r: usize| ic.row_ptr[r]..ic.row_ptr[r + 1];
        let l_jj = 1.0 / ic.inv_diag[j];
        let l_ij = if i == j {
            l_jj
        } else {
            let (cols, vals) = ic.row(i);
            vals[cols.binary_search(&(j as u32)).unwrap()]
        };
        ic.sparse_dot(strict(i), strict(j)) + l_ij * l_jj
    }

    #[test]
    fn reproduces_a_on_its_lower_pattern() {
        let a = sph_laplacian(30, 7);
        let ic = Ic0::factor(&a).unwrap();
        assert_eq!(ic.shift(), 0.0, "an M-matrix needs no shift");
        assert_eq!(ic.n(), a.n());
        assert_eq!(ic.nnz(), (a.nnz() + a.n()) / 2);
        for i in 0..a.n() {
            let (cols, vals) = a.row(i);
            for (&j, &a_ij) in cols.iter().zip(vals).filter(|(&j, _)| j as usize <= i) {
                let llt = llt_entry(&ic, i, j as usize);
                assert!(
                    (llt - a_ij).abs() <= 1e-12 * a_ij.abs().max(1.0),
                    "({i},{j}): LLᵀ = {llt}, A = {a_ij}"
                );
            }
        }
    }

    /// `L Lᵀ x` for the factor.
    fn llt_times(ic: &Ic0, x: &[f64]) -> Vec<f64> {
        // y = Lᵀ x, then L y
        let n = ic.n();
        let mut y: Vec<f64> = (0..n).map(|i| x[i] / ic.inv_diag[i]).collect();
        for (i, x_i) in x.iter().enumerate() {
            let (cols, vals) = ic.row(i);
            for (&j, &l) in cols.iter().zip(vals) {
                y[j as usize] += l * x_i;
            }
        }
        (0..n)
            .map(|i| {
                let (cols, vals) = ic.row(i);
                let strict: f64 = cols
                    .iter()
                    .zip(vals)
                    .map(|(&j, &l)| l * y[j as usize])
                    .sum();
                strict + y[i] / ic.inv_diag[i]
            })
            .collect()
    }

    #[test]
    fn mic0_keeps_row_sums_and_the_pattern_off_the_diagonal() {
        let a = sph_laplacian(30, 7);
        let ic = Ic0::factor_modified(&a, 1.0).unwrap();
        assert_eq!(ic.shift(), 0.0);
        let ones = vec![1.0; a.n()];
        let mut a_e = vec![0.0; a.n()];
        a.matvec(&ones, &mut a_e);
        let llt_e = llt_times(&ic, &ones);
        let scale = a.diagonal().iter().fold(0.0_f64, |m, d| m.max(*d));
        for (i, (x, y)) in llt_e.iter().zip(&a_e).enumerate() {
            assert!(
                (x - y).abs() <= 1e-10 * scale,
                "row {i}: LLᵀe = {x}, Ae = {y}"
            );
        }
        // off the diagonal, L Lᵀ matches A on A's pattern as plain IC(0) does
        for i in 0..a.n() {
            let (cols, vals) = a.row(i);
            for (&j, &a_ij) in cols.iter().zip(vals).filter(|(&j, _)| (j as usize) < i) {
                let llt = llt_entry(&ic, i, j as usize);
                assert!(
                    (llt - a_ij).abs() <= 1e-12 * scale,
                    "({i},{j}): {llt} vs {a_ij}"
                );
            }
        }
    }

    #[test]
    fn mic0_cg_converges_in_fewer_iterations_than_ic0() {
        use crate::linsolve::{conjugate_gradient, CgOptions, Preconditioner};
        let a = sph_laplacian(60, 3);
        let b: Vec<f64> = (0..a.n()).map(|i| ((i * 7) % 13) as f64 - 6.0).collect();
        let opts = CgOptions {
            rel_tol: 1e-8,
            max_iter: 5000,
        };
        let mut iterations = Vec::new();
        for tau in [0.0, MIC0_RELAXATION] {
            let pc = Preconditioner::Ic0(Ic0::factor_modified(&a, tau).unwrap());
            let mut x = vec![0.0; a.n()];
            let rep = conjugate_gradient(&a, &b, &mut x, &pc, &opts);
            assert!(rep.converged, "τ = {tau}: {rep:?}");
            iterations.push(rep.iterations);
        }
        println!(
            "IC(0) {} vs MIC(0) {} iterations",
            iterations[0], iterations[1]
        );
        assert!(
            4 * iterations[1] <= 3 * iterations[0],
            "MIC(0) {} not clearly fewer than IC(0) {}",
            iterations[1],
            iterations[0]
        );
    }

    #[test]
    fn exact_for_a_tridiagonal_matrix() {
        // No fill for a tridiagonal matrix: IC(0) is the exact Cholesky factor.
        let n = 50;
        let rows: Vec<Vec<(usize, f64)>> = (0..n)
            .map(|i| {
                let mut row = Vec::new();
                if i > 0 {
                    row.push((i - 1, -1.0));
                }
                row.push((i, 2.0 + 0.01 * i as f64));
                if i + 1 < n {
                    row.push((i + 1, -1.0));
                }
                row
            })
            .collect();
        let a = CsrMatrix::from_rows(&rows).unwrap();
        let ic = Ic0::factor(&a).unwrap();
        let r: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut z = vec![0.0; n];
        ic.solve(&r, &mut z);
        let mut az = vec![0.0; n];
        a.matvec(&z, &mut az);
        for (x, y) in az.iter().zip(&r) {
            assert!((x - y).abs() < 1e-12, "{x} vs {y}");
        }
    }

    #[test]
    fn breakdown_is_cured_by_a_shift() {
        let a = kershaw_chain(1);
        let mut ic = Ic0::factor(&a).unwrap();
        assert!(
            ic.shift() > 0.0,
            "unshifted IC(0) of Kershaw's matrix breaks down"
        );
        // The plain factorisation really fails there.
        ic.build_pattern(&a).unwrap();
        assert_eq!(ic.factor_values(&a, 0.0), Err(3));
        // And the shift is the smallest of the list that works.
        let k = SHIFTS
            .iter()
            .position(|&s| s == Ic0::factor(&a).unwrap().shift());
        assert!(ic.factor_values(&a, SHIFTS[k.unwrap() - 1]).is_err());
    }

    #[test]
    fn refactor_matches_a_fresh_factor() {
        let mut ic = Ic0::factor(&kershaw_chain(1)).unwrap();
        let b = laplacian_5pt(12);
        ic.refactor(&b).unwrap();
        let fresh = Ic0::factor(&b).unwrap();
        assert_eq!(ic.shift(), 0.0);
        assert_eq!(ic.row_ptr, fresh.row_ptr);
        assert_eq!(ic.col, fresh.col);
        assert_eq!(ic.val, fresh.val);
        assert_eq!(ic.inv_diag, fresh.inv_diag);
    }

    #[test]
    fn reports_breakdown_beyond_the_largest_shift() {
        // Indefinite: the pivot (1 + α) − 1e8 / (1 + α) stays negative.
        let a =
            CsrMatrix::from_rows(&[vec![(0, 1.0), (1, 1e4)], vec![(0, 1e4), (1, 1.0)]]).unwrap();
        assert_eq!(
            Ic0::factor(&a).unwrap_err(),
            LinsolveError::Ic0Breakdown {
                row: 1,
                last_shift: 1e3
            }
        );
    }

    #[test]
    fn rejects_non_positive_diagonal() {
        let a =
            CsrMatrix::from_rows(&[vec![(0, 1.0), (1, 0.5)], vec![(0, 0.5), (1, -1.0)]]).unwrap();
        assert_eq!(
            Ic0::factor(&a).unwrap_err(),
            LinsolveError::NonPositiveDiagonal { row: 1 }
        );
    }
}
