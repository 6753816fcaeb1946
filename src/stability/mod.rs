//! Limit-equilibrium slope stability by the method of slices (circular slip surfaces),
//! a classical reference for the factors of safety of the SPH simulations.

pub mod bishop;
