//! VTU files (one per particle set per frame, written with vtkio as base64 binary XML, one
//! vertex cell per particle so ParaView draws points directly) and the PVD collection that
//! ParaView opens as an animation (hand-written: vtkio has no PVD support).

use super::{soil_scalar, OutputError};
use crate::particles::{FluidSet, SoilSet, WallSet};
use crate::scene::SoilField;
use std::path::{Path, PathBuf};
use vtkio::model::*;

fn points(xs: impl Iterator<Item = [f64; 2]>) -> IOBuffer {
    let flat: Vec<f64> = xs.flat_map(|p| [p[0], p[1], 0.0]).collect();
    IOBuffer::F64(flat)
}

fn vertex_cells(n: usize) -> Cells {
    Cells {
        cell_verts: VertexNumbers::XML {
            connectivity: (0..n as u64).collect(),
            offsets: (1..=n as u64).collect(),
        },
        types: vec![CellType::Vertex; n],
    }
}

fn scalar(name: &str, data: Vec<f64>) -> Attribute {
    Attribute::scalars(name, 1).with_data(data)
}

fn vector(name: &str, data: impl Iterator<Item = [f64; 2]>) -> Attribute {
    Attribute::vectors(name).with_data(data.flat_map(|v| [v[0], v[1], 0.0]).collect::<Vec<f64>>())
}

fn write_vtu(path: &Path, title: &str, piece: UnstructuredGridPiece) -> Result<(), OutputError> {
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        title: title.to_string(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    };
    super::write_atomically(path, |tmp| {
        vtk.export(tmp).map_err(|source| OutputError::Vtk {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// Writes the soil set with the fields of CONTRACT.md.
pub fn write_soil(path: &Path, soil: &SoilSet<2>) -> Result<(), OutputError> {
    let n = soil.len();
    let field = |f: SoilField| (0..n).map(|i| soil_scalar(soil, f, i)).collect();
    let mut attributes = vec![
        vector("velocity", soil.velocity.iter().map(|v| [v.x, v.y])),
        vector(
            "displacement",
            soil.position
                .iter()
                .zip(&soil.initial_position)
                .map(|(x, x0)| [x.x - x0.x, x.y - x0.y]),
        ),
    ];
    for f in SoilField::ALL
        .into_iter()
        .filter(|f| !f.is_vector_component())
    {
        attributes.push(scalar(f.name(), field(f)));
    }
    attributes.push(Attribute::scalars("id", 1).with_data(soil.id.clone()));
    attributes.push(
        Attribute::scalars("material", 1).with_data(
            soil.material
                .iter()
                .map(|&m| m as u32)
                .collect::<Vec<u32>>(),
        ),
    );
    let piece = UnstructuredGridPiece {
        points: points(soil.position.iter().map(|x| [x.x, x.y])),
        cells: vertex_cells(n),
        data: Attributes {
            point: attributes,
            cell: vec![],
        },
    };
    write_vtu(path, "soil", piece)
}

/// Writes the water set: velocity, pressure, density, free_surface (0/1), porosity (1 in free
/// water), seepage_velocity v_w − v_s (v_s the soil skeleton's velocity; v_w in free water),
/// darcy_flux q = n (v_w − v_s) (the discharge through the soil), id.
pub fn write_water(path: &Path, water: &FluidSet<2>) -> Result<(), OutputError> {
    let n = water.len();
    let seepage: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let u = water.seepage_velocity(i);
            [u.x, u.y]
        })
        .collect();
    let piece = UnstructuredGridPiece {
        points: points(water.position.iter().map(|x| [x.x, x.y])),
        cells: vertex_cells(n),
        data: Attributes {
            point: vec![
                vector("velocity", water.velocity.iter().map(|v| [v.x, v.y])),
                scalar("pressure", water.pressure.clone()),
                scalar("density", water.density.clone()),
                scalar("porosity", water.porosity.clone()),
                vector(
                    "darcy_flux",
                    (seepage.iter().zip(&water.porosity)).map(|(u, n)| [n * u[0], n * u[1]]),
                ),
                vector("seepage_velocity", seepage.iter().copied()),
                Attribute::scalars("free_surface", 1).with_data(
                    water
                        .free_surface
                        .iter()
                        .map(|&f| u8::from(f))
                        .collect::<Vec<u8>>(),
                ),
                Attribute::scalars("id", 1).with_data(water.id.clone()),
            ],
            cell: vec![],
        },
    };
    write_vtu(path, "water", piece)
}

/// Writes the wall set (position, extrapolated stress, normal, id, sieve 1 or 0).
pub fn write_walls(path: &Path, walls: &WallSet<2>) -> Result<(), OutputError> {
    let n = walls.len();
    let comp = |a: usize, b: usize| walls.stress.iter().map(|s| s[(a, b)]).collect();
    let piece = UnstructuredGridPiece {
        points: points(walls.position.iter().map(|x| [x.x, x.y])),
        cells: vertex_cells(n),
        data: Attributes {
            point: vec![
                vector("normal", walls.normal.iter().map(|v| [v.x, v.y])),
                scalar("stress_xx", comp(0, 0)),
                scalar("stress_yy", comp(1, 1)),
                scalar("stress_xy", comp(0, 1)),
                scalar("stress_zz", comp(2, 2)),
                Attribute::scalars("id", 1).with_data(walls.id.clone()),
                scalar(
                    "sieve",
                    walls
                        .sieve
                        .iter()
                        .map(|&s| f64::from(u8::from(s)))
                        .collect(),
                ),
            ],
            cell: vec![],
        },
    };
    write_vtu(path, "wall", piece)
}

/// The PVD collection: one entry per frame and particle set, rewritten after every frame so
/// that a run stopped early still opens.
pub struct Series {
    path: PathBuf,
    entries: Vec<(f64, usize, String, String)>,
}

impl Series {
    pub fn new(path: PathBuf) -> Self {
        Series {
            path,
            entries: Vec::new(),
        }
    }

    /// The series' entries (time, part, set name, file), in order.
    pub fn entries(&self) -> &[(f64, usize, String, String)] {
        &self.entries
    }

    /// A series that already holds `entries` (a run resumed from a checkpoint).
    pub fn with_entries(path: PathBuf, entries: Vec<(f64, usize, String, String)>) -> Self {
        Series { path, entries }
    }

    /// Adds `file` (relative to the PVD's folder) for particle set `name` (part `part`) at `time`.
    pub fn add(&mut self, time: f64, part: usize, name: &str, file: &str) {
        self.entries
            .push((time, part, name.to_string(), file.to_string()));
    }

    pub fn write(&self) -> Result<(), OutputError> {
        let mut text = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, part, name, file) in &self.entries {
            text.push_str(&format!(
                "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"{part}\" name=\"{name}\" file=\"{file}\"/>\n"
            ));
        }
        text.push_str("  </Collection>\n</VTKFile>\n");
        super::write_atomically(&self.path, |tmp| {
            std::fs::write(tmp, text).map_err(OutputError::io(&self.path))
        })
    }
}
