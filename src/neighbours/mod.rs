//! Neighbour search: a cell grid built by counting sort, and compressed neighbour lists
//! (one per relation between two particle sets, e.g. soil–soil or soil–wall).
//!
//! The grid's cell size is the kernel support, so every neighbour of a point lies in the 3^D cells
//! around it: the search is O(N). Lists are built in parallel over fixed-size chunks of the query
//! particles and stitched in chunk order, so the result (including the order of each particle's
//! neighbours) does not depend on the number of threads.

use nalgebra::SVector;
use rayon::prelude::*;

/// Points binned into cubic cells of side `cell`, sorted by cell (counting sort).
pub struct CellGrid<const D: usize> {
    origin: SVector<f64, D>,
    cell: f64,
    dims: [usize; D],
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for the points in cell `c`.
    cell_start: Vec<u32>,
    /// Point indices ordered by cell (by index within a cell).
    sorted: Vec<u32>,
}

impl<const D: usize> CellGrid<D> {
    /// Bins `points` into cells of side `cell` (normally the kernel support 2h).
    pub fn new(points: &[SVector<f64, D>], cell: f64) -> Self {
        let mut lo = SVector::<f64, D>::repeat(f64::INFINITY);
        let mut hi = SVector::<f64, D>::repeat(f64::NEG_INFINITY);
        for p in points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if points.is_empty() {
            lo = SVector::zeros();
            hi = SVector::zeros();
        }
        let mut dims = [1usize; D];
        for d in 0..D {
            dims[d] = (((hi[d] - lo[d]) / cell).floor() as usize + 1).max(1);
        }
        let n_cells: usize = dims.iter().product();
        let mut grid = CellGrid {
            origin: lo,
            cell,
            dims,
            cell_start: vec![0; n_cells + 1],
            sorted: vec![0; points.len()],
        };
        let cell_of: Vec<u32> = points
            .iter()
            .map(|p| grid.linear(&grid.coords(p)) as u32)
            .collect();
        for &c in &cell_of {
            grid.cell_start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            grid.cell_start[c + 1] += grid.cell_start[c];
        }
        let mut fill = grid.cell_start.clone();
        for (i, &c) in cell_of.iter().enumerate() {
            grid.sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        grid
    }

    /// The point indices in cell order (cells row by row, points by index within a cell): the
    /// order in which [`Self::for_each_within`] meets them.
    pub fn points_in_cell_order(&self) -> &[u32] {
        &self.sorted
    }

    /// Integer cell coordinates of a point, clamped into the grid.
    fn coords(&self, p: &SVector<f64, D>) -> [isize; D] {
        let mut c = [0isize; D];
        for d in 0..D {
            c[d] = ((p[d] - self.origin[d]) / self.cell).floor() as isize;
        }
        c
    }

    fn linear(&self, c: &[isize; D]) -> usize {
        let mut idx = 0usize;
        for d in (0..D).rev() {
            let cd = c[d].clamp(0, self.dims[d] as isize - 1) as usize;
            idx = idx * self.dims[d] + cd;
        }
        idx
    }

    /// Calls `f(j)` for every grid point j within distance `radius` (≤ cell size) of `x`,
    /// in a fixed order (cells in lexicographic order, points by index within a cell).
    pub fn for_each_within(
        &self,
        points: &[SVector<f64, D>],
        x: &SVector<f64, D>,
        radius: f64,
        mut f: impl FnMut(usize),
    ) {
        let c = self.coords(x);
        let r2 = radius * radius;
        let n_off = 3usize.pow(D as u32);
        'offsets: for o in 0..n_off {
            let mut cc = [0isize; D];
            let mut rem = o;
            for d in 0..D {
                cc[d] = c[d] + (rem % 3) as isize - 1;
                rem /= 3;
                if cc[d] < 0 || cc[d] >= self.dims[d] as isize {
                    continue 'offsets;
                }
            }
            let cell = self.linear(&cc);
            for &j in
                &self.sorted[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize]
            {
                if (points[j as usize] - x).norm_squared() < r2 {
                    f(j as usize);
                }
            }
        }
    }
}

/// Compressed neighbour lists of a relation "query set → target set": the neighbours of query
/// particle i are `targets[start[i]..start[i + 1]]`.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    pub start: Vec<u32>,
    pub targets: Vec<u32>,
}

impl NeighbourList {
    /// A list of `queries` particles with no neighbours.
    pub fn none(queries: usize) -> Self {
        NeighbourList {
            start: vec![0; queries + 1],
            targets: Vec::new(),
        }
    }

    /// Neighbours of query particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.targets[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// All targets within `radius` of each query point, excluding `i` itself when `same_set`.
    pub fn build<const D: usize>(
        queries: &[SVector<f64, D>],
        grid: &CellGrid<D>,
        target_points: &[SVector<f64, D>],
        radius: f64,
        same_set: bool,
    ) -> Self {
        const CHUNK: usize = 512;
        let pieces: Vec<(Vec<u32>, Vec<u32>)> = queries
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let mut counts = Vec::with_capacity(chunk.len());
                let mut targets = Vec::with_capacity(chunk.len() * 24);
                for (k, x) in chunk.iter().enumerate() {
                    let i = c * CHUNK + k;
                    let before = targets.len();
                    grid.for_each_within(target_points, x, radius, |j| {
                        if !(same_set && j == i) {
                            targets.push(j as u32);
                        }
                    });
                    counts.push((targets.len() - before) as u32);
                }
                (counts, targets)
            })
            .collect();
        let total: usize = pieces.iter().map(|p| p.1.len()).sum();
        let mut list = NeighbourList {
            start: Vec::with_capacity(queries.len() + 1),
            targets: Vec::with_capacity(total),
        };
        list.start.push(0);
        for (counts, targets) in pieces {
            for n in counts {
                let last = *list.start.last().unwrap();
                list.start.push(last + n);
            }
            list.targets.extend_from_slice(&targets);
        }
        list
    }

    /// The O(N²) reference: every pair tested. For tests only.
    pub fn brute_force<const D: usize>(
        queries: &[SVector<f64, D>],
        target_points: &[SVector<f64, D>],
        radius: f64,
        same_set: bool,
    ) -> Self {
        let mut list = NeighbourList {
            start: vec![0],
            targets: vec![],
        };
        for (i, x) in queries.iter().enumerate() {
            for (j, y) in target_points.iter().enumerate() {
                if !(same_set && i == j) && (x - y).norm_squared() < radius * radius {
                    list.targets.push(j as u32);
                }
            }
            list.start.push(list.targets.len() as u32);
        }
        list
    }

    pub fn total_pairs(&self) -> usize {
        self.targets.len()
    }

    /// The query particle of each pair, in the order of `targets`.
    pub fn pair_rows(&self) -> Vec<u32> {
        let mut rows = Vec::with_capacity(self.targets.len());
        for i in 0..self.start.len().saturating_sub(1) {
            rows.resize(self.start[i + 1] as usize, i as u32);
        }
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic pseudo-random generator (xorshift) for test point clouds.
    fn cloud<const D: usize>(n: usize, seed: u64, size: f64) -> Vec<SVector<f64, D>> {
        let mut s = seed;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| SVector::<f64, D>::from_fn(|_, _| next() * size))
            .collect()
    }

    fn sorted_lists(l: &NeighbourList, n: usize) -> Vec<Vec<u32>> {
        (0..n)
            .map(|i| {
                let mut v = l.of(i).to_vec();
                v.sort();
                v
            })
            .collect()
    }

    #[test]
    fn grid_search_equals_brute_force_2d() {
        for seed in 1..6u64 {
            let pts = cloud::<2>(700, seed, 1.0);
            let other = cloud::<2>(300, seed + 100, 1.2);
            let r = 0.07;
            let grid = CellGrid::new(&pts, r);
            let fast = NeighbourList::build(&pts, &grid, &pts, r, true);
            let slow = NeighbourList::brute_force(&pts, &pts, r, true);
            assert_eq!(sorted_lists(&fast, 700), sorted_lists(&slow, 700));
            // cross relation: queries outside the grid's box are clamped correctly
            let fast = NeighbourList::build(&other, &grid, &pts, r, false);
            let slow = NeighbourList::brute_force(&other, &pts, r, false);
            assert_eq!(sorted_lists(&fast, 300), sorted_lists(&slow, 300));
            assert!(slow.total_pairs() > 1000);
        }
    }

    #[test]
    fn grid_search_equals_brute_force_3d() {
        let pts = cloud::<3>(800, 7, 1.0);
        let r = 0.15;
        let grid = CellGrid::new(&pts, r);
        let fast = NeighbourList::build(&pts, &grid, &pts, r, true);
        let slow = NeighbourList::brute_force(&pts, &pts, r, true);
        assert_eq!(sorted_lists(&fast, 800), sorted_lists(&slow, 800));
    }

    #[test]
    fn lists_do_not_depend_on_thread_count() {
        let pts = cloud::<2>(3000, 11, 1.0);
        let build = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let grid = CellGrid::new(&pts, 0.03);
                    NeighbourList::build(&pts, &grid, &pts, 0.03, true)
                })
        };
        let (a, b) = (build(1), build(2));
        assert_eq!(a.start, b.start);
        assert_eq!(a.targets, b.targets);
    }
}
