//! When a slope has failed: one rule for the thesis slopes, the strength-reduction trials and
//! (later) the time of failure of a seepage run. A slope has failed when the soil particles
//! displaced more than [`DISPLACED_FRACTION_OF_HEIGHT`] of its face height, counting only those
//! that lie in or above one connected band of plastic strain, carry more than
//! [`FAILED_MASS_SHARE`] of its mass. Displacement is measured from the initial configuration, so
//! a slope that failed and came to rest has failed; a single spalled particle, or a few, carry too
//! little mass; soil that moved without a plastic band under it (an elastic bounce) has not failed.
//!
//! The band: the particles whose accumulated plastic strain exceeds [`BAND_PLASTIC_STRAIN`]
//! (elastic strains at yield are c/E ≈ 1e-4 in the cases here; a slip band carries tens of
//! percent), linked where they lay within 1.5 spacings of each other in the initial
//! configuration. A displaced particle lies above a band when it is in it, or when the band has a
//! particle below it in its initial lattice column.

use crate::neighbours::CellGrid;
use crate::particles::SoilSet;
use serde::Serialize;
use std::collections::HashMap;

/// Displacement, as a share of the face height, beyond which a particle counts as displaced.
pub const DISPLACED_FRACTION_OF_HEIGHT: f64 = 0.05;
/// Mass share of the displaced soil above one band beyond which the slope has failed.
pub const FAILED_MASS_SHARE: f64 = 0.01;
/// Accumulated plastic strain of a band particle.
pub const BAND_PLASTIC_STRAIN: f64 = 0.01;

/// The verdict and what it rests on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Verdict {
    pub failed: bool,
    /// Mass share of all displaced particles.
    pub displaced_share: f64,
    /// Mass share of the displaced particles in or above the band that holds most of them.
    pub above_band_share: f64,
}

/// The connected components (labels) of the particles flagged in `member`, linked within
/// `reach` of each other at `points`.
fn components(points: &[nalgebra::Vector2<f64>], member: &[bool], reach: f64) -> Vec<usize> {
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let grid = CellGrid::new(points, reach);
    let mut parent: Vec<usize> = (0..points.len()).collect();
    for i in (0..points.len()).filter(|&i| member[i]) {
        grid.for_each_within(points, &points[i], reach, |j| {
            if member[j] {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            }
        });
    }
    (0..points.len()).map(|i| root(&mut parent, i)).collect()
}

/// Judges the soil's present state against its initial configuration.
pub fn judge(soil: &SoilSet<2>, face_height: f64, spacing: f64) -> Verdict {
    let x0 = &soil.initial_position;
    let total: f64 = soil.mass.iter().sum();
    let displaced: Vec<bool> = (soil.position.iter().zip(x0))
        .map(|(x, x0)| (x - x0).norm() > DISPLACED_FRACTION_OF_HEIGHT * face_height)
        .collect();
    let in_band: Vec<bool> = (soil.plastic_strain.iter())
        .map(|&e| e > BAND_PLASTIC_STRAIN)
        .collect();
    let label = components(x0, &in_band, 1.5 * spacing);
    // the lowest initial height of each band in each lattice column
    let column = |i: usize| (x0[i].x / spacing).floor() as i64;
    let mut lowest: HashMap<(usize, i64), f64> = HashMap::new();
    for i in (0..x0.len()).filter(|&i| in_band[i]) {
        let y = lowest.entry((label[i], column(i))).or_insert(f64::INFINITY);
        *y = y.min(x0[i].y);
    }
    let mut above: HashMap<usize, f64> = HashMap::new();
    let mut bands_of_column: HashMap<i64, Vec<(usize, f64)>> = HashMap::new();
    for (&(band, col), &y) in &lowest {
        bands_of_column.entry(col).or_default().push((band, y));
    }
    for i in (0..x0.len()).filter(|&i| displaced[i]) {
        let bands = bands_of_column.get(&column(i)).into_iter().flatten();
        let mut under: Vec<usize> = (bands.filter(|&&(_, y)| y <= x0[i].y))
            .map(|&(b, _)| b)
            .collect();
        under.sort_unstable();
        under.dedup();
        for b in under {
            *above.entry(b).or_default() += soil.mass[i];
        }
    }
    let share = |m: f64| if total > 0.0 { m / total } else { 0.0 };
    let displaced_mass = (0..x0.len())
        .filter(|&i| displaced[i])
        .fold(0.0, |m, i| m + soil.mass[i]);
    let above_band_share = share(above.values().copied().fold(0.0, f64::max));
    Verdict {
        failed: above_band_share > FAILED_MASS_SHARE,
        displaced_share: share(displaced_mass),
        above_band_share,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// A 40 × 20 block of unit spacing (face height 20): every particle at rest, elastic.
    fn block() -> SoilSet<2> {
        let mut soil = SoilSet::<2>::default();
        for j in 0..20 {
            for i in 0..40 {
                let x = Vector2::new(i as f64 + 0.5, j as f64 + 0.5);
                soil.position.push(x);
                soil.initial_position.push(x);
                soil.mass.push(1.0);
                soil.plastic_strain.push(0.0);
            }
        }
        soil
    }

    /// The particles outside the circle of radius 15 about (10, 25) but inside that of 16:
    /// a circular band through the block's top; those inside it slide 3 m down the face.
    fn slide(soil: &mut SoilSet<2>, with_band: bool) {
        let c = Vector2::new(10.0, 25.0);
        for i in 0..soil.len() {
            let r = (soil.initial_position[i] - c).norm();
            if with_band && (15.0..16.0).contains(&r) {
                soil.plastic_strain[i] = 0.3;
            }
            if r < 15.5 {
                soil.position[i] += Vector2::new(2.0, -2.0);
            }
        }
    }

    #[test]
    fn a_slope_at_rest_stands() {
        let v = judge(&block(), 20.0, 1.0);
        assert!(!v.failed && v.displaced_share == 0.0, "{v:?}");
    }

    #[test]
    fn a_mass_that_slid_on_a_plastic_band_and_stopped_has_failed() {
        let mut soil = block();
        slide(&mut soil, true);
        let v = judge(&soil, 20.0, 1.0);
        assert!(v.failed && v.above_band_share > 0.05, "{v:?}");
    }

    /// The same displacement without a plastic band (an elastic bounce, a rigid drift) is not
    /// a failure.
    #[test]
    fn soil_that_moved_without_a_band_under_it_stands() {
        let mut soil = block();
        slide(&mut soil, false);
        let v = judge(&soil, 20.0, 1.0);
        assert!(!v.failed && v.displaced_share > 0.05, "{v:?}");
    }

    /// One particle thrown 5 m off the face, on a plastic band of its own, is 1/800 of the mass.
    #[test]
    fn a_single_spalled_particle_stands() {
        let mut soil = block();
        let i = 19 * 40 + 39; // the top right corner
        soil.position[i] += Vector2::new(5.0, 0.0);
        soil.plastic_strain[i] = 1.0;
        soil.plastic_strain[i - 1] = 1.0;
        let v = judge(&soil, 20.0, 1.0);
        assert!(!v.failed && v.displaced_share > 0.0, "{v:?}");
    }
}
