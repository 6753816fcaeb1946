//! A pore-pressure field sampled from a run, for limit equilibrium on a coupled run's water: the
//! water particles' pressures fitted onto a regular grid and read back by bilinear
//! interpolation. Each node takes the value at the node of the weighted least-squares plane
//! through the particles within three spacings (weights (1 − r/3s)²): a linear (hydrostatic)
//! field is reproduced exactly, also at nodes on the edge of the water or up to 1.5 spacings
//! past it (beside a wall, at the firm base), where a weighted mean would be biased.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A water particle's position and pressure.
pub type Sample = ([f64; 2], f64);

/// Pore pressure on a regular grid of nodes (`None` where no water was near).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoreField {
    /// Position of node (0, 0) (m).
    pub origin: [f64; 2],
    /// Node spacing (m).
    pub spacing: f64,
    /// Nodes along x and y.
    pub nodes: [usize; 2],
    /// Node values (Pa), x fastest.
    pub values: Vec<Option<f64>>,
}

/// The fitted plane's value at `node` from the samples around it (`None`: none within 1.5
/// spacings, or too few to fix a plane).
fn fit_at(node: [f64; 2], near: &[Sample], spacing: f64) -> Option<f64> {
    let (mut a, mut b) = (Matrix3::<f64>::zeros(), Vector3::<f64>::zeros());
    let mut closest = f64::INFINITY;
    for &(x, p) in near {
        let d = [(x[0] - node[0]) / spacing, (x[1] - node[1]) / spacing];
        let r = d[0].hypot(d[1]);
        closest = closest.min(r);
        if r < 3.0 {
            let w = (1.0 - r / 3.0).powi(2);
            let basis = Vector3::new(1.0, d[0], d[1]);
            a += w * basis * basis.transpose();
            b += w * p * basis;
        }
    }
    if closest > 1.5 {
        return None;
    }
    // a plane needs samples spread in both directions: refuse a near-singular fit
    let scale = a[(0, 0)];
    (a.determinant() > 1e-6 * scale * scale * scale)
        .then(|| a.lu().solve(&b))
        .flatten()
        .map(|c| c[0])
}

/// The most grid nodes a field may have.
pub const MAX_NODES: usize = 10_000_000;

/// The median distance from every 50th sample to its nearest neighbour: the run's particle
/// spacing (`None` for fewer than two samples).
pub fn typical_spacing(samples: &[Sample]) -> Option<f64> {
    let mut nearest: Vec<f64> = (samples.iter().step_by(50))
        .map(|a| {
            (samples.iter())
                .map(|b| (a.0[0] - b.0[0]).hypot(a.0[1] - b.0[1]))
                .filter(|&d| d > 0.0)
                .fold(f64::INFINITY, f64::min)
        })
        .filter(|d| d.is_finite())
        .collect();
    nearest.sort_by(f64::total_cmp);
    nearest.get(nearest.len() / 2).copied()
}

impl PoreField {
    /// The field of `samples` (position, pressure) on a grid of `spacing` covering them and
    /// one spacing beyond (`None` if that grid would have more than [`MAX_NODES`] nodes).
    pub fn from_samples(samples: &[Sample], spacing: f64) -> Option<Self> {
        let lo = |k: usize| samples.iter().map(|s| s.0[k]).fold(f64::INFINITY, f64::min);
        let hi = |k: usize| (samples.iter().map(|s| s.0[k])).fold(f64::NEG_INFINITY, f64::max);
        if samples.is_empty() {
            return Some(PoreField {
                origin: [0.0, 0.0],
                spacing,
                nodes: [0, 0],
                values: Vec::new(),
            });
        }
        let origin = [lo(0) - spacing, lo(1) - spacing];
        let count = |k: usize| ((hi(k) - origin[k]) / spacing).ceil() + 2.0;
        let small = count(0) * count(1) <= MAX_NODES as f64;
        if spacing <= 0.0 || spacing.is_nan() || !small {
            return None;
        }
        let nodes = [count(0) as usize, count(1) as usize];
        let bucket = |x: [f64; 2]| {
            let cell = |k: usize| ((x[k] - origin[k]) / spacing).floor() as i64;
            (cell(0), cell(1))
        };
        let mut buckets: HashMap<(i64, i64), Vec<Sample>> = HashMap::new();
        for &s in samples {
            buckets.entry(bucket(s.0)).or_default().push(s);
        }
        let mut values = Vec::with_capacity(nodes[0] * nodes[1]);
        let mut near = Vec::new();
        for j in 0..nodes[1] {
            for i in 0..nodes[0] {
                let node = [
                    origin[0] + i as f64 * spacing,
                    origin[1] + j as f64 * spacing,
                ];
                near.clear();
                for bj in j as i64 - 3..=j as i64 + 2 {
                    for bi in i as i64 - 3..=i as i64 + 2 {
                        near.extend(buckets.get(&(bi, bj)).into_iter().flatten());
                    }
                }
                values.push(fit_at(node, &near, spacing));
            }
        }
        Some(PoreField {
            origin,
            spacing,
            nodes,
            values,
        })
    }

    /// The bilinear interpolant at `(x, y)` over the cell's nodes that have a value (exact for a
    /// linear field where all four have one; nearer a constant where some lack one, at the
    /// water's edge); 0 outside the grid or where none of them has one.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let s = [
            (x - self.origin[0]) / self.spacing,
            (y - self.origin[1]) / self.spacing,
        ];
        let inside = |k: usize| s[k] >= 0.0 && s[k] <= (self.nodes[k] - 1) as f64;
        if self.nodes[0] < 2 || self.nodes[1] < 2 || !inside(0) || !inside(1) {
            return 0.0;
        }
        let i = (s[0].floor() as usize).min(self.nodes[0] - 2);
        let j = (s[1].floor() as usize).min(self.nodes[1] - 2);
        let (fx, fy) = (s[0] - i as f64, s[1] - j as f64);
        let (mut sum, mut weight) = (0.0, 0.0);
        for (di, dj, w) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            if let Some(v) = self.values[(j + dj) * self.nodes[0] + i + di] {
                sum += w * v;
                weight += w;
            }
        }
        if weight > 0.0 {
            sum / weight
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of a linear field on a jittered lattice: read back exactly between them and half
    /// a spacing past their edge (they span about 0..2.9 × 0..1.9), 0 far beyond.
    #[test]
    fn a_linear_field_is_read_back_exactly_up_to_its_edges() {
        let u = |x: f64, y: f64| 1000.0 + 300.0 * x - 9810.0 * y;
        let mut samples = Vec::new();
        for j in 0..20 {
            for i in 0..30 {
                let jitter = 0.02 * (((i * 7 + j * 13) % 5) as f64 - 2.0);
                let x = [0.1 * i as f64 + jitter, 0.1 * j as f64 - jitter];
                samples.push((x, u(x[0], x[1])));
            }
        }
        let field = PoreField::from_samples(&samples, 0.1).unwrap();
        assert!((typical_spacing(&samples).unwrap() / 0.1 - 1.0).abs() < 0.4);
        for &(x, y) in &[
            (0.55, 0.73),
            (1.234, 1.5),
            (2.0, 0.3),
            (-0.05, 0.5),
            (2.95, 1.95),
            (1.0, -0.05),
        ] {
            let err = (field.at(x, y) - u(x, y)).abs();
            assert!(err < 1e-6 * 9810.0, "({x}, {y}): {err}");
        }
        assert_eq!(field.at(-1.0, 0.5), 0.0);
        assert_eq!(field.at(0.5, 5.0), 0.0);
    }
}
