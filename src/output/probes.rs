//! Probes: time series written to `probes/<name>.csv` (header row, SI units).

use super::{soil_scalar, OutputError};
use crate::kernel::{Kernel, ShepardSum};
use crate::neighbours::CellGrid;
use crate::particles::{FluidSet, SoilSet};
use crate::scene::{ProbeSet, ProbeSpec, SoilField};
use nalgebra::Vector2;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

/// The furthest extent of a particle set along `direction`: the furthest particle centre with at
/// least 3 neighbours within 1.5 spacings (so lone spray does not count), plus half a spacing.
pub fn front(points: &[Vector2<f64>], direction: &Vector2<f64>, dx: f64) -> f64 {
    let d = direction.normalize();
    let radius = 1.5 * dx;
    let grid = CellGrid::new(points, radius);
    let mut best = f64::NEG_INFINITY;
    for x in points {
        let along = x.dot(&d);
        if along <= best {
            continue;
        }
        let mut count = 0;
        grid.for_each_within(points, x, radius, |_| count += 1);
        if count > 3 {
            // the particle itself is among the points found
            best = along;
        }
    }
    best + 0.5 * dx
}

/// Shepard interpolation of a soil field at a point: Σ f_j V_j W / Σ V_j W (NaN if no soil near).
pub fn shepard(
    soil: &SoilSet<2>,
    field: SoilField,
    point: &Vector2<f64>,
    kernel: &Kernel<2>,
) -> f64 {
    let mut average = ShepardSum::new();
    for i in 0..soil.len() {
        let r = (soil.position[i] - point).norm();
        if r < kernel.support() {
            let volume = soil.mass[i] / soil.density[i];
            average.add(soil_scalar(soil, field, i), volume * kernel.w(r));
        }
    }
    average.mean().unwrap_or(f64::NAN)
}

/// Shepard interpolation of the water pressure at a point: Σ p_j V_j W / Σ V_j W with
/// V_j = m_j/ρ_j (NaN if no water is near), so a point on a wall face is not halved by the
/// missing half of the kernel support.
pub fn water_pressure(water: &FluidSet<2>, point: &Vector2<f64>, kernel: &Kernel<2>) -> f64 {
    let mut average = ShepardSum::new();
    for i in 0..water.len() {
        let r = (water.position[i] - point).norm();
        if r < kernel.support() {
            let volume = water.mass[i] / water.density[i];
            average.add(water.pressure[i], volume * kernel.w(r));
        }
    }
    average.mean().unwrap_or(f64::NAN)
}

/// The water's discharge through the segment `from` → `to` (m²/s per unit thickness, positive
/// towards the left of from → to): the segment's length L times the mean of the Darcy flux
/// q·n = n (v_w − v_s)·n over the water particles within `h` of it (NaN if none). The mean over
/// a band of the lattice is what a window of a steady flow field reads; a band cut by a free
/// surface reads the wet part's mean.
pub fn discharge(water: &FluidSet<2>, from: &Vector2<f64>, to: &Vector2<f64>, h: f64) -> f64 {
    let length = (to - from).norm();
    let along = (to - from) / length;
    let normal = Vector2::new(-along.y, along.x);
    let (mut sum, mut count) = (0.0, 0usize);
    for i in 0..water.len() {
        let r = water.position[i] - from;
        let s = r.dot(&along);
        if (0.0..=length).contains(&s) && r.dot(&normal).abs() <= h {
            sum += water.porosity[i] * water.seepage_velocity(i).dot(&normal);
            count += 1;
        }
    }
    if count == 0 {
        return f64::NAN;
    }
    length * sum / count as f64
}

/// Top of the water in the band x_min ≤ x ≤ x_max: the highest particle centre with at least 3
/// neighbours within 1.5 spacings (neighbours from the whole set), plus half a spacing (NaN if
/// the band holds no such particle).
pub fn column_height(points: &[Vector2<f64>], x_min: f64, x_max: f64, dx: f64) -> f64 {
    let radius = 1.5 * dx;
    let grid = CellGrid::new(points, radius);
    let mut best = f64::NEG_INFINITY;
    for x in points {
        if x.x < x_min || x.x > x_max || x.y <= best {
            continue;
        }
        let mut count = 0;
        grid.for_each_within(points, x, radius, |_| count += 1);
        if count > 3 {
            best = x.y;
        }
    }
    if best.is_finite() {
        best + 0.5 * dx
    } else {
        f64::NAN
    }
}

/// Open probe files of a run.
pub struct ProbeWriters {
    probes: Vec<(ProbeSpec, PathBuf, BufWriter<File>)>,
    /// The particle set each `front` probe follows (resolved from the case).
    sets: Vec<ProbeSet>,
}

impl ProbeWriters {
    /// `front_set` resolves the set a `front` probe without `set` follows.
    pub fn create(
        dir: &Path,
        specs: &[ProbeSpec],
        front_set: impl Fn(Option<ProbeSet>) -> ProbeSet,
    ) -> Result<Self, OutputError> {
        Self::open(dir, specs, front_set, None)
    }

    /// The files of a run resumed from a checkpoint, cut back to the `lengths` they had then
    /// ([`Self::lengths`], one per probe) and appended to.
    pub fn reopen(
        dir: &Path,
        specs: &[ProbeSpec],
        front_set: impl Fn(Option<ProbeSet>) -> ProbeSet,
        lengths: &[u64],
    ) -> Result<Self, OutputError> {
        Self::open(dir, specs, front_set, Some(lengths))
    }

    /// Every probe file's length in bytes (after [`Self::flush`]).
    pub fn lengths(&self) -> Result<Vec<u64>, OutputError> {
        (self.probes.iter())
            .map(|(_, path, w)| Ok(w.get_ref().metadata().map_err(OutputError::io(path))?.len()))
            .collect()
    }

    fn open(
        dir: &Path,
        specs: &[ProbeSpec],
        front_set: impl Fn(Option<ProbeSet>) -> ProbeSet,
        resume_at: Option<&[u64]>,
    ) -> Result<Self, OutputError> {
        let sets = specs
            .iter()
            .map(|s| match s {
                ProbeSpec::Front { set, .. } => front_set(*set),
                _ => ProbeSet::Water,
            })
            .collect();
        if specs.is_empty() {
            return Ok(ProbeWriters {
                probes: vec![],
                sets,
            });
        }
        std::fs::create_dir_all(dir).map_err(OutputError::io(dir))?;
        let mut probes = Vec::new();
        for (k, spec) in specs.iter().enumerate() {
            let path = dir.join(format!("{}.csv", spec.name()));
            let file = match resume_at {
                None => File::create(&path),
                Some(lengths) => std::fs::OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .and_then(|mut f| {
                        f.set_len(lengths[k])?;
                        f.seek(std::io::SeekFrom::End(0))?;
                        Ok(f)
                    }),
            }
            .map_err(OutputError::io(&path))?;
            let mut w = BufWriter::new(file);
            if resume_at.is_none() {
                let column = match spec {
                    ProbeSpec::Front { .. } => "x",
                    ProbeSpec::FieldAt { field, .. } => field.name(),
                    ProbeSpec::PointPressure { .. } => "p",
                    ProbeSpec::Discharge { .. } => "q",
                    ProbeSpec::ColumnHeight { .. } => "h",
                };
                writeln!(w, "t,{column}").map_err(OutputError::io(&path))?;
            }
            probes.push((spec.clone(), path, w));
        }
        Ok(ProbeWriters { probes, sets })
    }

    /// Samples every probe at time `t`.
    pub fn sample(
        &mut self,
        t: f64,
        soil: &SoilSet<2>,
        water: &FluidSet<2>,
        kernel: &Kernel<2>,
        dx: f64,
    ) -> Result<(), OutputError> {
        for ((spec, path, w), set) in self.probes.iter_mut().zip(&self.sets) {
            let value = match spec {
                ProbeSpec::Front { direction, .. } => front(
                    match set {
                        ProbeSet::Soil => &soil.position,
                        ProbeSet::Water => &water.position,
                    },
                    &Vector2::new(direction[0], direction[1]),
                    dx,
                ),
                ProbeSpec::FieldAt { field, point, .. } => {
                    shepard(soil, *field, &Vector2::new(point[0], point[1]), kernel)
                }
                ProbeSpec::PointPressure { point, .. } => {
                    water_pressure(water, &Vector2::new(point[0], point[1]), kernel)
                }
                ProbeSpec::ColumnHeight { x_min, x_max, .. } => {
                    column_height(&water.position, *x_min, *x_max, dx)
                }
                ProbeSpec::Discharge { from, to, .. } => discharge(
                    water,
                    &Vector2::new(from[0], from[1]),
                    &Vector2::new(to[0], to[1]),
                    kernel.h,
                ),
            };
            // one write per line: a buffer flushed when full never splits a line
            let line = format!("{t:.6e},{value:.9e}\n");
            w.write_all(line.as_bytes())
                .map_err(OutputError::io(path))?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> Result<(), OutputError> {
        for (_, path, w) in &mut self.probes {
            w.flush().map_err(OutputError::io(path))?;
        }
        Ok(())
    }
}
