//! Test matrices: 2D 5-point Laplacian, SPH-like Laplacian on jittered
//! points, and a chain of Kershaw blocks on which plain IC(0) breaks down.

use rayon::prelude::*;

use super::CsrMatrix;

/// SplitMix64 pseudo-random generator (deterministic, no dependency).
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `m² × m²` 5-point Laplacian (4 on the diagonal, −1 to grid neighbours,
/// homogeneous Dirichlet outside), row-major grid order.
pub fn laplacian_5pt(m: usize) -> CsrMatrix {
    let rows: Vec<Vec<(usize, f64)>> = (0..m * m)
        .into_par_iter()
        .map(|i| {
            let (ix, iy) = (i % m, i / m);
            let mut row = Vec::with_capacity(5);
            if iy > 0 {
                row.push((i - m, -1.0));
            }
            if ix > 0 {
                row.push((i - 1, -1.0));
            }
            row.push((i, 4.0));
            if ix + 1 < m {
                row.push((i + 1, -1.0));
            }
            if iy + 1 < m {
                row.push((i + m, -1.0));
            }
            row
        })
        .collect();
    CsrMatrix::from_rows(&rows).unwrap()
}

/// SPH-like pressure-Poisson matrix on `m²` points of the unit square:
/// a row-major grid of spacing `dx = 1/m` jittered by up to ±0.25 dx,
/// smoothing length `h = 1.3 dx`, weights `w_ij = (1 − q/2)³` with
/// `q = |x_i − x_j| / h < 2` (the radial factor of a Wendland C2 kernel
/// Laplacian), `A_ij = −w_ij`, `A_ii = Σ_j w_ij`, plus `Σ_j w_ij` again on
/// the top layer (a free-surface Dirichlet condition; the other walls are
/// Neumann). An irreducibly diagonally dominant M-matrix, hence SPD.
pub fn sph_laplacian(m: usize, seed: u64) -> CsrMatrix {
    let dx = 1.0 / m as f64;
    let h = 1.3 * dx;
    let support = 2.0 * h;
    let mut rng = SplitMix64(seed);
    let points: Vec<[f64; 2]> = (0..m * m)
        .map(|i| {
            let (ix, iy) = ((i % m) as f64, (i / m) as f64);
            [
                (ix + 0.5 + 0.5 * (rng.next_f64() - 0.5)) * dx,
                (iy + 0.5 + 0.5 * (rng.next_f64() - 0.5)) * dx,
            ]
        })
        .collect();
    // Cell list with cells of the support size.
    let cells = ((1.0 / support).floor() as usize).max(1);
    let cell_of = |p: &[f64; 2]| {
        let c = |v: f64| ((v * cells as f64) as usize).min(cells - 1);
        (c(p[0]), c(p[1]))
    };
    let mut members = vec![Vec::new(); cells * cells];
    for (i, p) in points.iter().enumerate() {
        let (cx, cy) = cell_of(p);
        members[cy * cells + cx].push(i);
    }
    let rows: Vec<Vec<(usize, f64)>> = points
        .par_iter()
        .enumerate()
        .map(|(i, pi)| {
            let (cx, cy) = cell_of(pi);
            let mut row = Vec::new();
            for ny in cy.saturating_sub(1)..(cy + 2).min(cells) {
                for nx in cx.saturating_sub(1)..(cx + 2).min(cells) {
                    for &j in &members[ny * cells + nx] {
                        let r = ((pi[0] - points[j][0]).powi(2) + (pi[1] - points[j][1]).powi(2))
                            .sqrt();
                        if j != i && r < support {
                            row.push((j, -(1.0 - r / support).powi(3)));
                        }
                    }
                }
            }
            let mut diag: f64 = -row.iter().map(|&(_, w)| w).sum::<f64>();
            if i / m == m - 1 {
                diag *= 2.0;
            }
            row.push((i, diag));
            row.sort_by_key(|&(j, _)| j);
            row
        })
        .collect();
    CsrMatrix::from_rows(&rows).unwrap()
}

/// `blocks` copies of Kershaw's 4×4 SPD matrix (eigenvalues 3 ± 2√2) on the
/// diagonal, plus `0.05 ·` the 1D Laplacian (tridiagonal 2, −1) over all
/// `4 · blocks` unknowns, which couples the blocks and keeps the sum SPD.
/// Plain IC(0) gets a negative pivot in row 3 (D. S. Kershaw, J. Comput.
/// Phys. 26 (1978) 43–65).
pub fn kershaw_chain(blocks: usize) -> CsrMatrix {
    const K: [[f64; 4]; 4] = [
        [3.0, -2.0, 0.0, 2.0],
        [-2.0, 3.0, -2.0, 0.0],
        [0.0, -2.0, 3.0, -2.0],
        [2.0, 0.0, -2.0, 3.0],
    ];
    let n = 4 * blocks;
    let rows: Vec<Vec<(usize, f64)>> = (0..n)
        .map(|i| {
            let base = i - i % 4;
            let mut row: Vec<(usize, f64)> = (0..4)
                .filter(|&c| K[i % 4][c] != 0.0)
                .map(|c| (base + c, K[i % 4][c]))
                .collect();
            for (j, t) in [(i.wrapping_sub(1), -0.05), (i, 0.1), (i + 1, -0.05)] {
                if j < n {
                    match row.iter_mut().find(|(c, _)| *c == j) {
                        Some(entry) => entry.1 += t,
                        None => row.push((j, t)),
                    }
                }
            }
            row.sort_by_key(|&(j, _)| j);
            row
        })
        .collect();
    CsrMatrix::from_rows(&rows).unwrap()
}
