//! geosph: large-deformation geomechanics with smoothed particle hydrodynamics.
//!
//! Data flow of one run: case file → [`scene`] (validated) → [`particles`] (structs of arrays) →
//! [`neighbours`] (cell grid, neighbour lists) → per-phase physics ([`soil`]; [`fluid`], incompressible SPH
//! water; walls from [`boundary`]) → [`integrate`] (time step, stage order) → [`output`] (VTU/PVD, probes,
//! summary). [`run`] drives a case from start to end; [`checkpoint`] is the file a run's state
//! is saved in and resumed from.
//!
//! Layers, bottom to top (a module imports only from its own layer or lower ones; soil and fluid
//! never import each other; `tests/layers.rs` checks it):
//!
//! kernel · linsolve · scene · checkpoint → particles · neighbours → boundary → soil · fluid → coupling → integrate → output · run · stability → validation · bench → main
//!
//! ([`coupling`] is the pore-water–soil interaction: porosity, drag and the skeleton's response
//! inside the water's projection.)
//!
//! Sign convention: stress tension positive (Bui et al. 2008); SI units throughout.

pub mod bench;
pub mod boundary;
pub mod checkpoint;
pub mod coupling;
pub mod fluid;
pub mod integrate;
pub mod kernel;
pub mod linsolve;
pub mod neighbours;
pub mod output;
pub mod particles;
pub mod run;
pub mod scene;
pub mod soil;
pub mod stability;
pub mod validation;
