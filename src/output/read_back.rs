//! Reading a run's output back: the frame of one particle set nearest a time, from the PVD
//! series the run wrote (CONTRACT.md: `DIR/<case stem>.pvd`, `DIR/frames/<set>_<NNNNN>.vtu`).

use std::path::{Path, PathBuf};
use vtkio::model::{Attribute, DataSet, Piece};

/// Why a run's frame could not be read.
#[derive(Debug, thiserror::Error)]
#[error("cannot read the run in {}: {reason}", dir.display())]
pub struct ReadError {
    pub dir: PathBuf,
    pub reason: String,
}

impl ReadError {
    fn new(dir: &Path, reason: String) -> Self {
        ReadError {
            dir: dir.to_path_buf(),
            reason,
        }
    }
}

/// One particle set at one output time: positions and one point field.
pub struct Frame {
    pub time: f64,
    pub position: Vec<[f64; 2]>,
    pub values: Vec<f64>,
}

/// The `(time, file)` entries of set `name` in the one PVD file in `dir`.
fn series(dir: &Path, name: &str) -> Result<Vec<(f64, PathBuf)>, ReadError> {
    let fail = |reason: String| ReadError::new(dir, reason);
    let pvds: Vec<PathBuf> = (std::fs::read_dir(dir).map_err(|e| fail(e.to_string()))?)
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "pvd"))
        .collect();
    let [pvd] = pvds.as_slice() else {
        return Err(fail(format!(
            "expected one .pvd file, found {}",
            pvds.len()
        )));
    };
    let text = std::fs::read_to_string(pvd).map_err(|e| fail(e.to_string()))?;
    let attr = |line: &str, key: &str| {
        let start = line.find(&format!("{key}=\""))? + key.len() + 2;
        Some(line[start..].split('"').next()?.to_string())
    };
    Ok((text.lines())
        .filter(|l| attr(l, "name").as_deref() == Some(name))
        .filter_map(|l| {
            Some((
                attr(l, "timestep")?.parse().ok()?,
                dir.join(attr(l, "file")?),
            ))
        })
        .collect())
}

/// The frame of set `name` (e.g. "water") nearest `time` (the last one for `None`), with its
/// point field `field`.
pub fn frame_near(
    dir: &Path,
    name: &str,
    field: &str,
    time: Option<f64>,
) -> Result<Frame, ReadError> {
    let fail = |reason: String| ReadError::new(dir, reason);
    let entries = series(dir, name)?;
    let distance = |t: f64| time.map_or(-t, |target| (t - target).abs());
    let (t, file) = (entries.iter())
        .min_by(|a, b| distance(a.0).total_cmp(&distance(b.0)))
        .ok_or_else(|| fail(format!("its series has no \"{name}\" frames")))?;
    let vtk = vtkio::Vtk::import(file).map_err(|e| fail(format!("{}: {e}", file.display())))?;
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        return Err(fail(format!(
            "{}: not an unstructured grid",
            file.display()
        )));
    };
    let piece = match pieces.into_iter().next() {
        Some(Piece::Inline(p)) => *p,
        _ => return Err(fail(format!("{}: no inline piece", file.display()))),
    };
    let xyz: Vec<f64> = piece.points.cast_into().unwrap_or_default();
    let values = (piece.data.point.iter())
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == field => d.data.cast_into::<f64>(),
            _ => None,
        })
        .ok_or_else(|| fail(format!("{}: no point field \"{field}\"", file.display())))?;
    let position: Vec<[f64; 2]> = xyz.chunks_exact(3).map(|p| [p[0], p[1]]).collect();
    if position.len() != values.len() {
        return Err(fail(format!(
            "{}: {} points, {} values",
            file.display(),
            position.len(),
            values.len()
        )));
    }
    Ok(Frame {
        time: *t,
        position,
        values,
    })
}
