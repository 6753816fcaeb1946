//! geosph: large-deformation geomechanics with smoothed particle hydrodynamics.
//!
//! Data flow of one run: case file → [`scene`] (validated) → [`particles`] (structs of arrays) →
//! [`neighbours`] (cell grid, neighbour lists) → per-phase physics ([`soil`]; [`fluid`], incompressible SPH
//! water; walls from [`boundary`]) → [`integrate`] (time step, stage order) → [`output`] (VTU/PVD, probes,
//! summary). [`run`] drives a case from start to end.
//!
//! Layers, bottom to top (a module imports only from its own layer or lower ones; soil and fluid
//! never import each other; `tests/layers.rs` checks it):
//!
//! kernel · linsolve · scene → particles · neighbours → boundary → soil · fluid → coupling → integrate → output · run · stability → validation · bench → main
//!
//! ([`coupling`], the pore-water–soil interaction, gives the water the porosity and drag of
//! soil held in place; the moving skeleton's side is still to come.)
//!
//! Sign convention: stress tension positive (Bui et al. 2008); SI units throughout.

pub mod bench;
pub mod boundary;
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
