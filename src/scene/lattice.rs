//! Filling shapes on the square particle lattice. Cell (i, j) has its centre at
//! ((i + ½) dx, (j + ½) dx). Inside/outside is decided in exact integer arithmetic on lattice
//! coordinates (vertices rounded to 2⁻²⁰ of a half-cell), so a centre lying exactly on an edge
//! (e.g. the 45° face x + y = 20 m of thesis slope 2) is reliably out, whatever the float
//! rounding of dx.

/// Scale from half-cell units to the integer grid.
const SUB: f64 = (1u64 << 20) as f64;

/// A polygon in integer half-cell coordinates: a vertex at x has 2x/dx · 2²⁰.
pub struct LatticePolygon {
    vertices: Vec<[i128; 2]>,
}

impl LatticePolygon {
    pub fn new(vertices: &[[f64; 2]], dx: f64) -> Self {
        let vertices = vertices
            .iter()
            .map(|v| [to_grid(v[0], dx), to_grid(v[1], dx)])
            .collect();
        LatticePolygon { vertices }
    }

    /// Whether the centre of cell (i, j) lies strictly inside (points on an edge are outside).
    pub fn contains_cell(&self, i: i64, j: i64) -> bool {
        let s = SUB as i128;
        let p = [(2 * i as i128 + 1) * s, (2 * j as i128 + 1) * s];
        let n = self.vertices.len();
        let mut inside = false;
        for k in 0..n {
            let a = self.vertices[k];
            let b = self.vertices[(k + 1) % n];
            let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
            let within = p[0] >= a[0].min(b[0])
                && p[0] <= a[0].max(b[0])
                && p[1] >= a[1].min(b[1])
                && p[1] <= a[1].max(b[1]);
            if cross == 0 && within {
                return false;
            }
            if (a[1] > p[1]) != (b[1] > p[1]) {
                // the edge crosses the horizontal line through p: is the crossing right of p?
                let t = (p[1] - a[1]) * (b[0] - a[0]) - (p[0] - a[0]) * (b[1] - a[1]);
                if (t > 0) == (b[1] > a[1]) {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// The range of cell indices that can hold inside centres: ([i0, i1), [j0, j1)).
    pub fn cell_range(&self) -> ([i64; 2], [i64; 2]) {
        let s = 2.0 * SUB;
        let lo = |d: usize| {
            let m = self.vertices.iter().map(|v| v[d]).min().unwrap_or(0);
            (m as f64 / s).floor() as i64 - 1
        };
        let hi = |d: usize| {
            let m = self.vertices.iter().map(|v| v[d]).max().unwrap_or(0);
            (m as f64 / s).ceil() as i64 + 1
        };
        ([lo(0), hi(0)], [lo(1), hi(1)])
    }

    /// Cells whose centres are strictly inside, row by row from the bottom.
    pub fn cells(&self) -> Vec<(i64, i64)> {
        let ([i0, i1], [j0, j1]) = self.cell_range();
        let mut out = Vec::new();
        for j in j0..j1 {
            for i in i0..i1 {
                if self.contains_cell(i, j) {
                    out.push((i, j));
                }
            }
        }
        out
    }

    /// Twice the signed area in half-cell units (non-zero for a proper polygon).
    pub fn doubled_area(&self) -> i128 {
        let n = self.vertices.len();
        (0..n)
            .map(|k| {
                let (a, b) = (self.vertices[k], self.vertices[(k + 1) % n]);
                (a[0] * b[1] - b[0] * a[1]) / (SUB as i128)
            })
            .sum()
    }
}

fn to_grid(x: f64, dx: f64) -> i128 {
    (2.0 * x / dx * SUB).round() as i128
}

/// Centre of lattice cell (i, j).
pub fn cell_centre(i: i64, j: i64, dx: f64) -> [f64; 2] {
    [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_slope2_trapezoid_has_3725_cells() {
        let p = LatticePolygon::new(&[[0.0, 0.0], [20.0, 0.0], [10.0, 10.0], [0.0, 10.0]], 0.2);
        let cells = p.cells();
        assert_eq!(cells.len(), 3725);
        assert!(cells.iter().all(|&(i, j)| i + j <= 98));
    }

    #[test]
    fn rectangle_count_and_clockwise_polygon() {
        let ccw = LatticePolygon::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], 0.025);
        let cw = LatticePolygon::new(&[[0.0, 0.0], [0.0, 1.0], [2.0, 1.0], [2.0, 0.0]], 0.025);
        assert_eq!(ccw.cells().len(), 3200);
        assert_eq!(cw.cells().len(), 3200);
        assert!(ccw.doubled_area() > 0 && cw.doubled_area() < 0);
    }

    #[test]
    fn centre_on_vertex_or_edge_is_outside() {
        // a triangle whose hypotenuse passes through cell centres
        let p = LatticePolygon::new(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0.1);
        // centre (0.45, 0.55) lies on x + y = 1
        assert!(!p.contains_cell(4, 5));
        assert!(p.contains_cell(4, 4));
    }
}
