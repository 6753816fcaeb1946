//! Preconditioners for the conjugate-gradient solver.

use rayon::prelude::*;

use super::{CsrMatrix, Ic0, LinsolveError};

/// Entries per rayon task for the element-wise Jacobi scaling.
const JACOBI_MIN_LEN: usize = 4096;

/// A symmetric positive-definite approximation `M ≈ A`; applying it computes
/// `z = M⁻¹ r`.
#[derive(Debug, Clone)]
pub enum Preconditioner {
    /// `M = I` (plain CG).
    Identity,
    /// `M = diag(A)`.
    Jacobi(Jacobi),
    /// `M = L Lᵀ` from the zero-fill incomplete Cholesky factorisation.
    Ic0(Ic0),
}

impl Preconditioner {
    /// Jacobi preconditioner of `a`.
    pub fn jacobi(a: &CsrMatrix) -> Result<Self, LinsolveError> {
        Jacobi::new(a).map(Self::Jacobi)
    }

    /// IC(0) preconditioner of `a` (see [`Ic0::factor`]).
    pub fn ic0(a: &CsrMatrix) -> Result<Self, LinsolveError> {
        Ic0::factor(a).map(Self::Ic0)
    }

    /// `z = M⁻¹ r`. Identity and Jacobi are element-wise parallel; IC(0) is
    /// sequential. All are independent of the thread count.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        assert_eq!(r.len(), z.len(), "preconditioner: length mismatch");
        match self {
            Self::Identity => z.copy_from_slice(r),
            Self::Jacobi(j) => j.apply(r, z),
            Self::Ic0(ic) => ic.solve(r, z),
        }
    }
}

/// Diagonal (Jacobi) preconditioner: stores `1 / A_ii`.
#[derive(Debug, Clone)]
pub struct Jacobi {
    inv_diag: Vec<f64>,
}

impl Jacobi {
    /// Inverts the diagonal of `a`; fails if an entry is not positive.
    pub fn new(a: &CsrMatrix) -> Result<Self, LinsolveError> {
        Self::from_diagonal(a.diagonal())
    }

    /// From the diagonal of an operator (a matrix-free one computes it itself); fails if an
    /// entry is not positive.
    pub fn from_diagonal(diag: Vec<f64>) -> Result<Self, LinsolveError> {
        if let Some(row) = diag.iter().position(|&d| d <= 0.0) {
            return Err(LinsolveError::NonPositiveDiagonal { row });
        }
        Ok(Self {
            inv_diag: diag.into_iter().map(|d| 1.0 / d).collect(),
        })
    }

    /// `z = diag(A)⁻¹ r`.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        assert_eq!(r.len(), self.inv_diag.len(), "Jacobi: length mismatch");
        z.par_iter_mut()
            .with_min_len(JACOBI_MIN_LEN)
            .zip(r)
            .zip(&self.inv_diag)
            .for_each(|((zi, &ri), &di)| *zi = ri * di);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_scales_and_rejects_bad_diagonal() {
        let a =
            CsrMatrix::from_rows(&[vec![(0, 2.0), (1, -1.0)], vec![(0, -1.0), (1, 4.0)]]).unwrap();
        let mut z = [0.0; 2];
        Preconditioner::jacobi(&a)
            .unwrap()
            .apply(&[1.0, 1.0], &mut z);
        assert_eq!(z, [0.5, 0.25]);
        Preconditioner::Identity.apply(&[3.0, 4.0], &mut z);
        assert_eq!(z, [3.0, 4.0]);
        let bad = CsrMatrix::from_rows(&[vec![(0, 2.0)], vec![(1, 0.0)]]).unwrap();
        assert_eq!(
            Jacobi::new(&bad).unwrap_err(),
            LinsolveError::NonPositiveDiagonal { row: 1 }
        );
    }
}
