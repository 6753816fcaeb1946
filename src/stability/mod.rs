//! Slope stability: Bishop's simplified limit equilibrium (independent of the SPH code, so that
//! it can check it) and SPH shear-strength reduction.

pub mod bishop;
pub mod section;
pub mod srm;
