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

use super::{CsrMatrix, LinsolveError};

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
}

impl Ic0 {
    /// Factors `a`, shifting the diagonal if the plain IC(0) breaks down.
    ///
    /// Fails with [`LinsolveError::NonPositiveDiagonal`] if some `A_ii <= 0`
    /// and with [`LinsolveError::Ic0Breakdown`] if even the largest shift
    /// breaks down (impossible for SPD `a` with at most 1000 off-diagonal
    /// entries per row).
    pub fn factor(a: &CsrMatrix) -> Result<Self, LinsolveError> {
        let mut ic = Self {
            n: 0,
            row_ptr: vec![0],
            col: Vec::new(),
            val: Vec::new(),
            inv_diag: Vec::new(),
            shift: 0.0,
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
            match self.factor_values(a, alpha) {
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
