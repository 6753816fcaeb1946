//! Sparse direct Cholesky solve (faer), the exact reference for the
//! iterative solvers.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::LltError;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{ColMut, Side};

use super::{CsrMatrix, LinsolveError};

/// Solves `A x = b` for symmetric positive-definite `A` by a sparse
/// supernodal/simplicial `L Lᵀ` factorisation with a fill-reducing ordering
/// (faer's `sp_cholesky`).
///
/// For symmetric `A` the CSR arrays are also the CSC arrays of `A`, so no
/// transpose is formed; faer reads the entries with row ≥ column of that
/// CSC view, i.e. the upper triangle of each CSR row. Factorising costs far
/// more than a warm-started CG solve; use it for tests and small systems.
pub fn cholesky_solve(a: &CsrMatrix, b: &[f64]) -> Result<Vec<f64>, LinsolveError> {
    let n = a.n();
    assert_eq!(b.len(), n, "cholesky_solve: b has the wrong length");
    let row_idx: Vec<usize> = a.col_idx().iter().map(|&j| j as usize).collect();
    let symbolic = SymbolicSparseColMatRef::new_checked(n, n, a.row_ptr(), None, &row_idx);
    let llt = SparseColMatRef::new(symbolic, a.values())
        .sp_cholesky(Side::Lower)
        .map_err(|e| {
            LinsolveError::DirectFactorization(match e {
                LltError::Numeric(num) => num.to_string(),
                LltError::Generic(gen) => format!("{gen:?}"),
            })
        })?;
    let mut x = b.to_vec();
    llt.solve_in_place(ColMut::from_slice_mut(&mut x));
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_spd_system_and_rejects_an_indefinite_one() {
        // A = [[4, 1, 0], [1, 3, 1], [0, 1, 2]], x = [1, 2, 3] -> b = A x.
        let a = CsrMatrix::from_rows(&[
            vec![(0, 4.0), (1, 1.0)],
            vec![(0, 1.0), (1, 3.0), (2, 1.0)],
            vec![(1, 1.0), (2, 2.0)],
        ])
        .unwrap();
        let x = cholesky_solve(&a, &[6.0, 10.0, 8.0]).unwrap();
        for (xi, ei) in x.iter().zip([1.0, 2.0, 3.0]) {
            assert!((xi - ei).abs() < 1e-14, "{x:?}");
        }
        let indefinite =
            CsrMatrix::from_rows(&[vec![(0, 1.0), (1, 2.0)], vec![(0, 2.0), (1, 1.0)]]).unwrap();
        assert!(matches!(
            cholesky_solve(&indefinite, &[1.0, 1.0]),
            Err(LinsolveError::DirectFactorization(_))
        ));
    }
}
