//! Output: VTU frames with a PVD series (ParaView), probe CSVs, `summary.json`, progress lines,
//! and PNG figures (`plot`).

pub mod plot;
pub mod probes;
pub mod progress;
pub mod read_back;
pub mod vtk;

use crate::particles::SoilSet;
use crate::scene::SoilField;
use crate::soil::bui2008_drucker_prager::invariants;
use std::path::{Path, PathBuf};

/// An output file that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Creating, writing or renaming `path` failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A JSON file (`summary.json`) could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// vtkio refused to export `path`.
    #[error("cannot write {}: {source}", path.display())]
    Vtk {
        path: PathBuf,
        #[source]
        source: vtkio::Error,
    },
}

/// Test hook: a run aborts between writing the file of this name and renaming it into place.
pub const ABORT_BEFORE_RENAME: &str = "GEOSPH_TEST_ABORT_BEFORE_RENAME";

/// Writes `path` by `write` to a hidden name beside it (`.NAME`, the same extension) and
/// renames it into place, so that a run killed mid-write leaves the old file or the new one,
/// never half of one.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), OutputError>,
) -> Result<(), OutputError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}"));
    write(&tmp)?;
    if std::env::var_os(ABORT_BEFORE_RENAME).is_some_and(|v| v.to_string_lossy() == name) {
        std::process::abort();
    }
    std::fs::rename(&tmp, path).map_err(OutputError::io(path))
}

impl OutputError {
    /// A closure that wraps an io::Error with `path` (for `map_err`).
    pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
        move |source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The value of soil field `field` at soil particle `i`.
pub fn soil_scalar(soil: &SoilSet<2>, field: SoilField, i: usize) -> f64 {
    let s = &soil.stress[i];
    match field {
        SoilField::StressXx => s[(0, 0)],
        SoilField::StressYy => s[(1, 1)],
        SoilField::StressXy => s[(0, 1)],
        SoilField::StressZz => s[(2, 2)],
        SoilField::MeanStress => s.trace() / 3.0,
        SoilField::SqrtJ2 => invariants(s).1,
        SoilField::PlasticStrain => soil.plastic_strain[i],
        SoilField::Density => soil.density[i],
        SoilField::VelocityX => soil.velocity[i].x,
        SoilField::VelocityY => soil.velocity[i].y,
        SoilField::PorePressure => soil.pore_pressure[i],
        SoilField::TotalStressXx => s[(0, 0)] - soil.pore_pressure[i],
        SoilField::TotalStressYy => s[(1, 1)] - soil.pore_pressure[i],
        SoilField::TotalStressXy => s[(0, 1)],
        SoilField::TotalStressZz => s[(2, 2)] - soil.pore_pressure[i],
        SoilField::ExcessPorePressure => soil.excess_pore_pressure[i],
        SoilField::Porosity => match soil.grain_density[i] {
            rho_s if rho_s > 0.0 => 1.0 - soil.density[i] / rho_s,
            _ => 0.0,
        },
        SoilField::Saturation => soil.saturation[i],
    }
}
