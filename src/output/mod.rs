//! Output: VTU frames with a PVD series (ParaView), probe CSVs, `summary.json`, progress lines,
//! and PNG figures (`plot`).

pub mod plot;
pub mod probes;
pub mod progress;
pub mod vtk;

use crate::particles::SoilSet;
use crate::soil::bui2008_drucker_prager::invariants;

/// Scalar point fields of the soil set, by the names written into the VTU files.
pub const SOIL_SCALAR_FIELDS: [&str; 10] = [
    "stress_xx",
    "stress_yy",
    "stress_xy",
    "stress_zz",
    "mean_stress",
    "sqrt_j2",
    "plastic_strain",
    "density",
    "velocity_x",
    "velocity_y",
];

/// The value of scalar field `name` at soil particle `i` (`None` for an unknown name).
pub fn soil_scalar(soil: &SoilSet<2>, name: &str, i: usize) -> Option<f64> {
    let s = &soil.stress[i];
    Some(match name {
        "stress_xx" => s[(0, 0)],
        "stress_yy" => s[(1, 1)],
        "stress_xy" => s[(0, 1)],
        "stress_zz" => s[(2, 2)],
        "mean_stress" => s.trace() / 3.0,
        "sqrt_j2" => invariants(s).1,
        "plastic_strain" => soil.plastic_strain[i],
        "density" => soil.density[i],
        "velocity_x" => soil.velocity[i].x,
        "velocity_y" => soil.velocity[i].y,
        _ => return None,
    })
}
