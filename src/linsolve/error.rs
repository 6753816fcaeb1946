//! Error type shared by the sparse linear-algebra module.

use std::fmt;

/// Everything that can go wrong when building a matrix, a preconditioner or a
/// direct factorisation.
#[derive(Debug, Clone, PartialEq)]
pub enum LinsolveError {
    /// The matrix dimension does not fit the 32-bit column indices.
    TooLarge { n: usize },
    /// A row's columns are not strictly increasing (unsorted or duplicated).
    UnsortedRow { row: usize },
    /// A column index is not below the matrix dimension.
    ColumnOutOfRange { row: usize, col: usize },
    /// A row has no diagonal entry.
    MissingDiagonal { row: usize },
    /// An entry is NaN or infinite.
    NonFiniteValue { row: usize, col: usize },
    /// A diagonal entry is not positive, so the matrix cannot be SPD.
    NonPositiveDiagonal { row: usize },
    /// IC(0) broke down even with the largest diagonal shift tried.
    Ic0Breakdown { row: usize, last_shift: f64 },
    /// The sparse direct Cholesky factorisation failed.
    DirectFactorization(String),
}

impl fmt::Display for LinsolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooLarge { n } => write!(f, "matrix dimension {n} exceeds u32 indices"),
            Self::UnsortedRow { row } => {
                write!(f, "row {row}: columns are not strictly increasing")
            }
            Self::ColumnOutOfRange { row, col } => {
                write!(f, "row {row}: column {col} is out of range")
            }
            Self::MissingDiagonal { row } => write!(f, "row {row}: diagonal entry missing"),
            Self::NonFiniteValue { row, col } => {
                write!(f, "entry ({row}, {col}) is not finite")
            }
            Self::NonPositiveDiagonal { row } => {
                write!(f, "row {row}: diagonal entry is not positive")
            }
            Self::Ic0Breakdown { row, last_shift } => write!(
                f,
                "IC(0) breakdown at row {row} even with diagonal shift {last_shift:e}"
            ),
            Self::DirectFactorization(msg) => write!(f, "sparse Cholesky failed: {msg}"),
        }
    }
}

impl std::error::Error for LinsolveError {}
