//! The scene: a case file read, overridden (`--set`), and checked, in SI units, before any
//! particle exists. Errors name the file, the key and the reason.

pub mod lattice;
pub mod polyline;
mod read;
pub mod schema;
mod validate;

pub use schema::*;

pub use read::CaseError;

use std::path::{Path, PathBuf};

/// A validated case.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The case file's path and stem (used to name outputs).
    pub path: PathBuf,
    pub name: String,
    /// The `--set` overrides applied to the file (a checkpoint reloads the case with them).
    pub overrides: Vec<String>,
    pub case: CaseFile,
}

impl Scene {
    /// Reads `path`, applies `overrides` ("key.path=value", TOML values; a bare word is a
    /// string), deserialises and validates.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, CaseError> {
        let case = read::read_case(path, overrides)?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "case".into());
        let scene = Scene {
            path: path.to_path_buf(),
            name,
            overrides: overrides.to_vec(),
            case,
        };
        validate::check(&scene).map_err(|(key, reason)| CaseError::Invalid {
            file: path.to_path_buf(),
            key,
            reason,
        })?;
        Ok(scene)
    }

    /// Particle spacing dx.
    pub fn spacing(&self) -> f64 {
        self.case.numerics.spacing
    }

    /// Smoothing length h.
    pub fn smoothing_length(&self) -> f64 {
        let n = &self.case.numerics;
        n.spacing * n.h_over_dx.unwrap_or(n.kernel.default_h_over_dx())
    }

    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.case.material.iter().position(|m| m.name() == name)
    }
}
