//! Particle sets as plain structs of arrays, and their generation from a scene.
//!
//! Stress is stored as a full 3×3 tensor even in 2D (plane strain carries σ_zz); sign convention:
//! tension positive (Bui et al. 2008).

use crate::scene::lattice::{cell_centre, LatticePolygon};
use crate::scene::polyline;
use crate::scene::{Scene, Slip, WallSpec, WaterBodySpec};
use nalgebra::{Matrix3, SVector};
use std::collections::{HashMap, HashSet};

/// Kinetic energy Σ ½ m |v|² of a particle set (J per metre of thickness).
pub fn kinetic_energy<const D: usize>(mass: &[f64], velocity: &[SVector<f64, D>]) -> f64 {
    (mass.iter().zip(velocity))
        .map(|(m, v)| 0.5 * m * v.norm_squared())
        .sum()
}

/// The largest particle speed max |v| (0 for no particles, NaN if a speed is not a number).
pub fn max_speed<const D: usize>(velocity: &[SVector<f64, D>]) -> f64 {
    (velocity.iter().map(|v| v.norm())).fold(0.0, |a, b| if b > a || b.is_nan() { b } else { a })
}

/// Soil particles.
#[derive(Clone, Debug, Default)]
pub struct SoilSet<const D: usize> {
    pub position: Vec<SVector<f64, D>>,
    /// Positions at the start of the run (displacement = position − initial_position).
    pub initial_position: Vec<SVector<f64, D>>,
    pub velocity: Vec<SVector<f64, D>>,
    pub density: Vec<f64>,
    pub mass: Vec<f64>,
    /// Cauchy stress σ (Pa), tension positive.
    pub stress: Vec<Matrix3<f64>>,
    /// Accumulated equivalent plastic strain (see `soil::bui2008_drucker_prager`).
    pub plastic_strain: Vec<f64>,
    /// Index into the scene's material table.
    pub material: Vec<u16>,
    /// Held in place (velocity zero, position fixed) until this time (s).
    pub held_until: Vec<f64>,
    /// Degree of saturation S_r of the pores around the particle: 1 where pore water was laid
    /// on its cell at the start, 0 else; then set by the coupling each water step (the water's
    /// kernel sum over the porous soil's, at most 1).
    pub saturation: Vec<f64>,
    /// The pore water's pressure at the particle (Pa; kernel mean over the water around it, set
    /// by the coupling each step; 0 in dry soil).
    pub pore_pressure: Vec<f64>,
    /// The pore pressure beyond the hydrostatic one below the still water level (Pa; set with
    /// `pore_pressure`).
    pub excess_pore_pressure: Vec<f64>,
    /// Density of the grains ρs (0 for a material without pores).
    pub grain_density: Vec<f64>,
    pub id: Vec<u32>,
}

impl<const D: usize> SoilSet<D> {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Water particles (incompressible SPH, `fluid`).
#[derive(Clone, Debug, Default)]
pub struct FluidSet<const D: usize> {
    pub position: Vec<SVector<f64, D>>,
    pub velocity: Vec<SVector<f64, D>>,
    /// Kernel-summed density Σ_j m_j W_ij over water and wall neighbours, normalised so that a
    /// particle with full support on the initial lattice reads ρ0 (a diagnostic of compression and
    /// the density-invariance source term; the momentum and pressure equations use ρ0).
    pub density: Vec<f64>,
    pub mass: Vec<f64>,
    /// Pressure (Pa), positive in compression; 0 on the free surface.
    pub pressure: Vec<f64>,
    /// Porosity n the particle sees (1 in free water; set by the coupling each step in pores).
    pub porosity: Vec<f64>,
    /// Whether the particle was on the free surface (p = 0 imposed) in the last pressure solve.
    pub free_surface: Vec<bool>,
    /// The soil skeleton's velocity v_s at the particle after the last projection (0 in free
    /// water and where the soil is held); empty in a scene without porous soil.
    pub skeleton_velocity: Vec<SVector<f64, D>>,
    pub id: Vec<u32>,
}

impl<const D: usize> FluidSet<D> {
    /// v_w − v_s of particle i: its velocity relative to the soil skeleton (v_w in free water).
    pub fn seepage_velocity(&self, i: usize) -> SVector<f64, D> {
        self.velocity[i]
            - self
                .skeleton_velocity
                .get(i)
                .copied()
                .unwrap_or(SVector::zeros())
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Keeps the particles whose entry of `keep` is true, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        retain(&mut self.position, keep);
        retain(&mut self.velocity, keep);
        retain(&mut self.density, keep);
        retain(&mut self.mass, keep);
        retain(&mut self.pressure, keep);
        retain(&mut self.porosity, keep);
        retain(&mut self.free_surface, keep);
        if !self.skeleton_velocity.is_empty() {
            retain(&mut self.skeleton_velocity, keep);
        }
        retain(&mut self.id, keep);
    }
}

/// Keeps the entries of `v` whose flag in `keep` is set.
fn retain<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter();
    v.retain(|_| *k.next().unwrap());
}

/// Fixed wall particles. Each knows its wall face: the unit normal into the domain and its own
/// distance behind the face (for Morris et al. 1997 velocity extrapolation).
#[derive(Clone, Debug, Default)]
pub struct WallSet<const D: usize> {
    pub position: Vec<SVector<f64, D>>,
    pub normal: Vec<SVector<f64, D>>,
    pub face_distance: Vec<f64>,
    pub slip: Vec<Slip>,
    /// Stress extrapolated from the neighbouring soil each step (times `stress_share`).
    pub stress: Vec<Matrix3<f64>>,
    /// Velocity extrapolated from the neighbouring soil each step (free-slip walls).
    pub velocity: Vec<SVector<f64, D>>,
    /// How much soil the mirror image a wall particle stands for holds, refreshed with the
    /// stress (recomputed before each use, so not checkpointed): 1 beside and below the soil,
    /// on floors and lids and without gravity, 0 a spacing above the soil's surface (the mirror
    /// of empty space). The soil's wall pairs are weighted by it.
    pub stress_share: Vec<f64>,
    /// Porosity of the mixture cell a wall particle stands for: 1, or that of the porous soil
    /// beside it (set by the coupling), so that pore water by a wall sees grains on both sides.
    pub porosity: Vec<f64>,
    /// A sieve's particle: it holds the soil, the water does not see it.
    pub sieve: Vec<bool>,
    pub id: Vec<u32>,
}

impl<const D: usize> WallSet<D> {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Signed distance of the point `x` in front of the face of wall particle `b` (negative
    /// behind it).
    pub fn distance_in_front(&self, b: usize, x: &SVector<f64, D>) -> f64 {
        self.normal[b].dot(&(x - self.position[b])) - self.face_distance[b]
    }

    /// The walls the water sees: a copy without the sieves' particles, `None` when there are
    /// none (then the water sees them all).
    pub fn without_sieves(&self) -> Option<WallSet<D>> {
        if !self.sieve.contains(&true) {
            return None;
        }
        let keep: Vec<bool> = self.sieve.iter().map(|s| !s).collect();
        let mut walls = self.clone();
        retain(&mut walls.position, &keep);
        retain(&mut walls.normal, &keep);
        retain(&mut walls.face_distance, &keep);
        retain(&mut walls.slip, &keep);
        retain(&mut walls.stress, &keep);
        retain(&mut walls.velocity, &keep);
        retain(&mut walls.stress_share, &keep);
        retain(&mut walls.porosity, &keep);
        retain(&mut walls.sieve, &keep);
        retain(&mut walls.id, &keep);
        Some(walls)
    }

    fn push(&mut self, x: SVector<f64, D>, n: SVector<f64, D>, d: f64, slip: Slip, sieve: bool) {
        self.sieve.push(sieve);
        self.id.push(self.position.len() as u32);
        self.position.push(x);
        self.normal.push(n);
        self.face_distance.push(d);
        self.slip.push(slip);
        self.stress.push(Matrix3::zeros());
        self.velocity.push(SVector::zeros());
        self.stress_share.push(1.0);
        self.porosity.push(1.0);
    }
}

fn vec2(p: [f64; 2]) -> SVector<f64, 2> {
    SVector::<f64, 2>::new(p[0], p[1])
}

/// Lattice cells already claimed, and the porosity of those holding porous soil (where water
/// bodies lay pore water).
#[derive(Default)]
pub struct Claimed {
    cells: HashSet<(i64, i64)>,
    /// Porosity and soil particle of each cell of porous soil.
    porous: HashMap<(i64, i64), (f64, usize)>,
    /// Cells of free water (a sieve's wall particles may share them).
    water: HashSet<(i64, i64)>,
}

impl Claimed {
    /// Claims a cell; false when it was already claimed.
    fn claim(&mut self, cell: (i64, i64)) -> bool {
        self.cells.insert(cell)
    }
}

/// Lays the soil bodies on the lattice (a cell claimed by an earlier body is skipped) with the
/// material's density (the skeleton's (1 − n) ρs for a porous material), mass ρ dx² (per unit
/// thickness), zero velocity and stress.
pub fn build_soil(scene: &Scene) -> (SoilSet<2>, Claimed) {
    let dx = scene.spacing();
    let mut soil = SoilSet::<2>::default();
    let mut taken = Claimed::default();
    for body in &scene.case.soil {
        let mat = scene
            .material_index(body.material())
            .expect("materials are checked when the scene loads");
        let density = scene.case.material[mat].density();
        let pores = scene.case.material[mat].pores();
        for (i, j) in LatticePolygon::new(&body.outline(), dx).cells() {
            if !taken.claim((i, j)) {
                continue;
            }
            if let Some(p) = pores {
                taken
                    .porous
                    .insert((i, j), (p.porosity, soil.position.len()));
            }
            soil.held_until.push(body.held_until());
            soil.saturation.push(0.0);
            soil.pore_pressure.push(0.0);
            soil.excess_pore_pressure.push(0.0);
            soil.grain_density
                .push(pores.map_or(0.0, |p| p.grain_density));
            let x = vec2(cell_centre(i, j, dx));
            soil.id.push(soil.position.len() as u32);
            soil.position.push(x);
            soil.initial_position.push(x);
            soil.velocity.push(SVector::zeros());
            soil.density.push(density);
            soil.mass.push(density * dx * dx);
            soil.stress.push(Matrix3::zeros());
            soil.plastic_strain.push(0.0);
            soil.material.push(mat as u16);
        }
    }
    (soil, taken)
}

/// Lays the water bodies on the lattice with density ρ0, at rest and at zero pressure: in an
/// empty cell free water of mass ρ0 dx² (per unit thickness); in a cell of porous soil pore water
/// of mass n ρ0 dx², co-located with the soil particle (the overlap is saturated soil). Cells of
/// dry soil and cells of earlier water are skipped.
pub fn build_water(scene: &Scene, taken: &mut Claimed, soil: &mut SoilSet<2>) -> FluidSet<2> {
    let dx = scene.spacing();
    let rho0 = scene.case.water_material.density;
    let mut water = FluidSet::<2>::default();
    let mut wet = HashSet::new();
    for body in &scene.case.water {
        let cells = match body {
            WaterBodySpec::Phreatic { surface } => {
                let mut below: Vec<(i64, i64)> = (taken.porous.keys().copied())
                    .filter(|&(i, j)| {
                        let [x, y] = cell_centre(i, j, dx);
                        y < polyline::height_at(surface, x)
                    })
                    .collect();
                below.sort_unstable_by_key(|&(i, j)| (j, i));
                below
            }
            _ => LatticePolygon::new(&body.outline().expect("shapes have outlines"), dx).cells(),
        };
        for (i, j) in cells {
            let porosity = match taken.porous.get(&(i, j)).copied() {
                Some((n, s)) if wet.insert((i, j)) => {
                    soil.saturation[s] = 1.0;
                    n
                }
                Some(_) => continue,
                None if taken.claim((i, j)) => {
                    taken.water.insert((i, j));
                    1.0
                }
                None => continue,
            };
            water.id.push(water.position.len() as u32);
            water.position.push(vec2(cell_centre(i, j, dx)));
            water.velocity.push(SVector::zeros());
            water.density.push(rho0);
            water.mass.push(porosity * rho0 * dx * dx);
            water.pressure.push(0.0);
            water.porosity.push(porosity);
            water.free_surface.push(false);
        }
    }
    water
}

/// Builds the wall particles: boxes on the lattice (cells already holding soil, water or an
/// earlier wall are skipped; a sieve box also takes the cells of free water), segments as
/// layers behind the segment.
pub fn build_walls(scene: &Scene, taken: &mut Claimed) -> WallSet<2> {
    let dx = scene.spacing();
    let mut walls = WallSet::<2>::default();
    for w in &scene.case.wall {
        match w {
            WallSpec::Box {
                min,
                max,
                normal,
                slip,
                sieve,
            } => {
                let n = vec2(*normal);
                let centre = (vec2(*min) + vec2(*max)) * 0.5;
                let half = (vec2(*max) - vec2(*min)) * 0.5;
                let face = centre + half.component_mul(&n);
                let outline = [
                    [min[0], min[1]],
                    [max[0], min[1]],
                    [max[0], max[1]],
                    [min[0], max[1]],
                ];
                for (i, j) in LatticePolygon::new(&outline, dx).cells() {
                    // a sieve shares its cells with water (water bodies are laid first)
                    let water_cell = *sieve && taken.water.remove(&(i, j));
                    if taken.claim((i, j)) || water_cell {
                        let x = vec2(cell_centre(i, j, dx));
                        walls.push(x, n, (face - x).dot(&n), *slip, *sieve);
                    }
                }
            }
            WallSpec::Segment {
                from,
                to,
                layers,
                slip,
            } => {
                let (a, b) = (vec2(*from), vec2(*to));
                let t = (b - a).normalize();
                let n = SVector::<f64, 2>::new(-t[1], t[0]);
                let count = ((b - a).norm() / dx).round().max(1.0) as usize;
                for l in 0..*layers {
                    let d = (l as f64 + 0.5) * dx;
                    for k in 0..count {
                        let x = a + t * ((k as f64 + 0.5) * dx) - n * d;
                        walls.push(x, n, d, *slip, false);
                    }
                }
            }
        }
    }
    walls
}
