//! Pore water and soil in the same space: what the soil's grains do to the water passing them.
//!
//! Two particle sets share the space (Maeda & Sakai 2004; Bui et al. 2007, Bui & Nguyen 2017):
//! soil particles carry porosity n, hydraulic conductivity k and grain density ρs (mass
//! (1 − n) ρs dx²), and water particles are everywhere water is, inside the soil as pore water
//! (mass n ρw dx², seeded on the soil's lattice). Each step this module gives every water
//! particle the porosity it sees and the drag coefficient of the grains around it; the water's
//! projection then holds ∇·(n v) = 0 with the drag implicit ([`crate::fluid::seepage`]).
//!
//! - Porosity, an unnormalised kernel sum over the porous soil (a Shepard-normalised one would
//!   smear the soil up to 2h past each face): n_i = 1 − Σ_s (m_s/ρs) W_is / (S dx²), with S dx²
//!   the lattice's Σ W dx² (≈ 1), so that a particle inside the soil reads its material's n;
//!   where the soil fills the support, against the soil's own cell sum Σ_s (m_s/ρ_s) W_is
//!   instead ([`Coupling::support_sum`]), so that pore water between the soil's lattice points
//!   (seepage moves it there) does not read the solid up to 2.4e-3 off: the projection's
//!   volume-fraction term would take that for a volume error and compress the mixture (it did,
//!   on the Terzaghi column).
//!   Wall particles beside porous soil carry its solid fraction in this sum ((1 − n) dx² of the
//!   soil particle at their mirror image across the wall face), or pore water by a wall would
//!   see the grains only on one side
//!   (n = 0.53 instead of 0.40 beside a floor, measured) and a weaker drag.
//! - Drag, B_i = γw n_i² / k(n_i), with k's dependence on porosity from Kozeny–Carman
//!   (Carman 1937, Trans. Inst. Chem. Eng. 15:150), k(n) = k0 [n³/(1 − n)²] / [n0³/(1 − n0)²]
//!   for a material of conductivity k0 at porosity n0: B_i = k0-material's value inside the soil,
//!   falling to 0 as n_i → 1 across a face, and small in dilute soil (the constant n² γw/k0 would
//!   over-resist there).
//!
//! - The skeleton at each water particle: the solid density (1 − n_i) ρs (ρs the kernel-weighted
//!   mean over the porous soil around it; infinite where all of it is held in place, or where
//!   the grains are only those of the walls) and the soil's predicted velocity v_s*
//!   (kernel-weighted mean).
//!
//! The projection ([`crate::fluid::seepage`]) then gives, with the pressure, the water's velocity
//! and the skeleton's velocity at every water particle; the skeleton's correction there,
//! v_s − v_s*, is carried back to each soil particle as the kernel-weighted mean over the water
//! around it, times the share of its soil-filled support that is in water
//! ([`Coupling::correct_soil`]; the share is below 1 only beside dry soil, at a water table,
//! which would otherwise float on the water's buoyancy too). So the soil feels the pore pressure −(1 − n) ∇p (its
//! buoyancy) and the drag, implicitly, while its own momentum carries the effective stress σ'
//! alone. Then each water particle pulls the mean of the soil around it towards the skeleton
//! velocity there by the share of a slip that the drag removes in the step
//! ([`Coupling::correct_soil`]): the mean carries a correction back only in part, and fine soil
//! would slide through its pore water.
//!
//! Before the projection, the drag also acts on each soil particle's deviation from the
//! skeleton's mean at the water around it ([`Coupling::deviation_drag`]): the projection sees
//! the skeleton only through that mean, so a short wave of the soil (an odd–even row mode)
//! would escape both the pore pressure and the drag. Conservative, implicit per water particle.
//!
//! After the projection each soil particle also gets its pore pressure (the kernel mean of the
//! water's) and its degree of saturation S_r (the pore water's kernel sum over the porous
//! soil's, [`Coupling::wet_shares`]), which sets the weight a floor's wall stress carries
//! ([`crate::boundary`]).

use crate::fluid::seepage::Skeleton;
use crate::kernel::{Kernel, ShepardSum};
use crate::neighbours::{CellGrid, NeighbourList};
use crate::particles::{FluidSet, SoilSet, WallSet};
use crate::scene::{Pores, Scene, Slip};
use nalgebra::Vector2;
use rayon::prelude::*;

/// Smallest porosity a water particle may see (a water particle pushed onto a grain-dense spot
/// would otherwise see n ≤ 0 and an infinite drag).
const MIN_POROSITY: f64 = 0.01;

/// What the soil gives one water particle (see [`Skeleton`]).
struct AtWater {
    porosity: f64,
    drag: f64,
    solid_density: f64,
    velocity: Vector2<f64>,
    in_soil: bool,
}

/// The pore-water–soil interaction of a scene with water and porous soil.
pub struct Coupling {
    kernel: Kernel<2>,
    /// S dx², the kernel sum Σ W dx² of a particle with full support on the lattice.
    full_support: f64,
    /// (ε₋, ε₊), how far a full support's kernel sum reads low and high between lattice points
    /// ([`Kernel::lattice_offset_range`]).
    offset_range: (f64, f64),
    /// dx², the volume of a lattice cell.
    cell: f64,
    /// Pore constants of each material (`None` for a dry one).
    pores: Vec<Option<Pores>>,
    /// γw = ρw |g| (N/m³), ρw and g.
    unit_weight: f64,
    rho_w: f64,
    gravity: Vector2<f64>,
    /// g·x on the still water level (`physics.hydrostatic_level`): the hydrostatic pressure
    /// is ρw (g·x − g·x_level) below it.
    level_potential: f64,
    /// What the soil gives the water this step.
    pub skeleton: Skeleton,
    /// The water around each soil particle at the last update, with the kernel values.
    water_of_soil: Vec<Vec<(u32, f64)>>,
    /// The share of each soil particle's soil-filled support that is in water (at most 1).
    wet_share: Vec<f64>,
    /// The degree of saturation of each soil particle at the last update (0 without pores).
    saturation: Vec<f64>,
    /// The cell grid of the (fixed) wall particles.
    wall_grid: CellGrid<2>,
    /// Wall-clock seconds spent here.
    pub seconds: f64,
}

impl Coupling {
    /// The coupling of `scene`, when it has water and soil of a porous material (`None` else);
    /// gives the wall particles beside porous soil its porosity.
    pub fn new(
        scene: &Scene,
        kernel: Kernel<2>,
        soil: &SoilSet<2>,
        water: &FluidSet<2>,
        walls: &mut WallSet<2>,
    ) -> Option<Self> {
        let pores: Vec<Option<Pores>> = scene.case.material.iter().map(|m| m.pores()).collect();
        let porous_soil = soil.material.iter().any(|&m| pores[m as usize].is_some());
        if water.is_empty() || !porous_soil {
            return None;
        }
        let dx = scene.spacing();
        let g = &scene.case.physics.gravity;
        let radius = kernel.support();
        let grid = CellGrid::new(&soil.position, radius);
        // the porosity of the soil at a wall particle's mirror image across its face, if any
        for b in 0..walls.len() {
            let mirror = walls.position[b] + walls.normal[b] * (2.0 * walls.face_distance[b]);
            grid.for_each_within(&soil.position, &mirror, 0.5 * dx, |s| {
                if let Some(p) = pores[soil.material[s] as usize] {
                    walls.porosity[b] = p.porosity;
                }
            });
        }
        let gravity = Vector2::new(g[0], g[1]);
        let up = -gravity.normalize();
        // by default the top water particle's centre, where the pressure solve puts p = 0
        let level = (scene.case.physics.hydrostatic_level).unwrap_or_else(|| {
            (water.position.iter().map(|x| x.dot(&up))).fold(f64::MIN, f64::max)
        });
        Some(Coupling {
            kernel,
            full_support: kernel.lattice_sum(dx) * dx * dx,
            offset_range: kernel.lattice_offset_range(dx),
            cell: dx * dx,
            pores,
            unit_weight: scene.case.water_material.density * (g[0] * g[0] + g[1] * g[1]).sqrt(),
            rho_w: scene.case.water_material.density,
            gravity,
            level_potential: -gravity.norm() * level,
            skeleton: Skeleton::default(),
            water_of_soil: Vec::new(),
            wet_share: Vec::new(),
            saturation: Vec::new(),
            wall_grid: CellGrid::new(&walls.position, radius),
            seconds: 0.0,
        })
    }

    /// Sets every water particle's porosity and the skeleton around it ([`Skeleton`]) from the
    /// porous soil (and the walls' solid fraction) at their current positions; the soil's
    /// velocities are its predicted ones, at `time`, and take the deviation drag over the step
    /// `dt` here ([`Coupling::deviation_drag`]).
    pub fn update(
        &mut self,
        water: &mut FluidSet<2>,
        soil: &mut SoilSet<2>,
        walls: &WallSet<2>,
        (time, dt): (f64, f64),
    ) {
        let t0 = std::time::Instant::now();
        let radius = self.kernel.support();
        let soil_grid = CellGrid::new(&soil.position, radius);
        let by_soil =
            NeighbourList::build(&water.position, &soil_grid, &soil.position, radius, false);
        let by_wall = NeighbourList::build(
            &water.position,
            &self.wall_grid,
            &walls.position,
            radius,
            false,
        );
        let this = &*self;
        let at_water: Vec<AtWater> = (0..water.len())
            .into_par_iter()
            .map(|i| {
                this.skeleton_at(
                    &water.position[i],
                    by_soil.of(i),
                    by_wall.of(i),
                    soil,
                    walls,
                    time,
                )
            })
            .collect();
        water.porosity = at_water.iter().map(|a| a.porosity).collect();
        self.skeleton = Skeleton {
            drag: at_water.iter().map(|a| a.drag).collect(),
            solid_density: at_water.iter().map(|a| a.solid_density).collect(),
            velocity: at_water.iter().map(|a| a.velocity).collect(),
            in_soil: at_water.iter().map(|a| a.in_soil).collect(),
        };
        // the soil's water neighbours: the same pairs, gathered per soil particle
        self.water_of_soil = vec![Vec::new(); soil.len()];
        for i in 0..water.len() {
            for &s in by_soil.of(i) {
                let w = self
                    .kernel
                    .w((soil.position[s as usize] - water.position[i]).norm());
                self.water_of_soil[s as usize].push((i as u32, w));
            }
        }
        (self.wet_share, self.saturation) = self.wet_shares(soil, walls, &soil_grid);
        self.deviation_drag(soil, dt, time);
        self.seconds += t0.elapsed().as_secs_f64();
    }

    /// The drag on each soil particle's deviation from the skeleton's mean at the water around
    /// it, the part of the pairwise drag that the projection (which sees the skeleton only
    /// through that mean) cannot. Water particle i is a node with the skeleton mass
    /// m_i = Σ_s g_is, g_is = m_s ω_s W_is / Σ_i' W_i's (ω_s the wet share), and mean velocity
    /// ū_i = Σ_s g_is v_s / m_i; the pair drag B_i dx² (g_is/m_i)(ū_i − v_s), implicit per node
    /// over `dt`, gives Δv_s = Σ_i θ_i (g_is/m_s)(ū_i − v_s), θ_i = β_i/(1 + β_i),
    /// β_i = B_i dx² Δt/m_i (dx² the lattice cell, the water's volume inside the soil). Each
    /// node's share of the momentum change sums to zero, and no velocity overshoots its nodes'
    /// means. The target ū_i counts only the moving soil: soil beside held soil is not dragged
    /// towards it. An odd–even (row by row) soil velocity in the Terzaghi column (dx 0.02 m,
    /// k = 1e-7 m/s), nearly invisible to the projection, keeps 0.03 of itself after one step
    /// (0.97 without). The skeleton's velocity at the water ([`Skeleton::velocity`]) follows.
    fn deviation_drag(&mut self, soil: &mut SoilSet<2>, dt: f64, time: f64) {
        let nw = self.skeleton.drag.len();
        let porous = |s: usize| self.pores[soil.material[s] as usize].is_some();
        let moving = self.moving(soil, time);
        let share: Vec<f64> = (0..soil.len())
            .map(|s| {
                let total: f64 = self.water_of_soil[s].iter().map(|&(_, w)| w).sum();
                if moving[s] && total > 0.0 {
                    self.wet_share[s] * soil.mass[s] / total
                } else {
                    0.0
                }
            })
            .collect();
        let drag_dt = |i: usize| self.skeleton.drag[i] * self.cell * dt;
        let soil_state = (&soil.mass[..], &soil.velocity[..]);
        let dv = relaxed_deviations(&self.water_of_soil, &share, soil_state, drag_dt, nw);
        // the skeleton's mean at the water (`skeleton_at`'s weights) follows the soil's change
        let (mut change, mut weight) = (vec![Vector2::zeros(); nw], vec![0.0; nw]);
        for (s, near) in self.water_of_soil.iter().enumerate() {
            soil.velocity[s] += dv[s];
            if porous(s) {
                for &(i, w) in near {
                    change[i as usize] += dv[s] * w;
                    weight[i as usize] += w;
                }
            }
        }
        for i in 0..nw {
            if weight[i] > 0.0 && self.skeleton.solid_density[i].is_finite() {
                self.skeleton.velocity[i] += change[i] / weight[i];
            }
        }
    }

    /// The share of each soil particle's support filled with porous soil that is in water,
    /// (C_w + C_b)/(C_s + C_b), and its degree of saturation C_p/C_s, each at most 1, with
    /// C_w = Σ_i W_si over the water, C_p the same over the pore water alone
    /// ([`Skeleton::in_soil`]: free water beyond a face does not wet the soil's pores),
    /// C_s = Σ_s' W_ss' over the porous soil (itself included) and C_b = Σ_b W_sb over the
    /// walls and the soil without pores (a boundary, counted on both sides); every particle
    /// stands for one lattice cell, pore water as much as free water. Both are 1 inside
    /// saturated soil; the wet share is 1 also beside walls and at a face to open air or free
    /// water, below 1 where part of the support is dry soil (at a water table); the saturation
    /// is 0 in soil with no pore water around (it drained, or never came).
    fn wet_shares(
        &self,
        soil: &SoilSet<2>,
        walls: &WallSet<2>,
        soil_grid: &CellGrid<2>,
    ) -> (Vec<f64>, Vec<f64>) {
        let radius = self.kernel.support();
        (0..soil.len())
            .into_par_iter()
            .map(|s| {
                let x = &soil.position[s];
                let (in_water, in_pores) =
                    (self.water_of_soil[s].iter()).fold((0.0, 0.0), |(all, pores), &(i, w)| {
                        let in_pores = self.skeleton.in_soil[i as usize];
                        (all + w, pores + if in_pores { w } else { 0.0 })
                    });
                // soil without pores counts as a boundary, like the walls
                let (mut in_soil, mut in_walls) = (0.0, 0.0);
                soil_grid.for_each_within(&soil.position, x, radius, |o| {
                    let w = self.kernel.w((x - soil.position[o]).norm());
                    match self.pores[soil.material[o] as usize] {
                        Some(_) => in_soil += w,
                        None => in_walls += w,
                    }
                });
                self.wall_grid
                    .for_each_within(&walls.position, x, radius, |b| {
                        in_walls += self.kernel.w((x - walls.position[b]).norm());
                    });
                let wet_share = ((in_water + in_walls) / (in_soil + in_walls)).min(1.0);
                let saturation = match self.pores[soil.material[s] as usize] {
                    Some(_) => (in_pores / in_soil).min(1.0),
                    None => 0.0,
                };
                (wet_share, saturation)
            })
            .unzip()
    }

    /// The sum the solid fraction Σ_s (m_s/ρs) W_is is measured against, given the cell sum
    /// C = Σ_s V_s W_is over the porous soil (V_s = m_s/ρ_s the soil particle's volume in the
    /// mixture, ρ_s its continuity density; walls do not count) and d = 1 − C/(S dx²): C itself
    /// where the soil fills the support (−ε₊ ≤ d ≤ ε₋, the kernel's
    /// [`Kernel::lattice_offset_range`], wherever the water sits on the soil's lattice), S dx²
    /// where the support is cut (d > 2ε₋: a face, a wall, a distorted lattice; or d < −2ε₊), the weight of
    /// C linear in d in between. A water particle between the soil's lattice points then reads
    /// its material's n (the bare Σ_s (m_s/ρs) W_is/(S dx²) is off by up to (1 − n) ε₊, 2.4e-3 at
    /// n = 0.4 with the cubic spline at h = 1.2 dx), a uniformly compressed skeleton its true
    /// solid fraction (solid/C is (1 − n)/(1 − ε_v) at a volumetric strain ε_v, C staying the
    /// lattice sum), and a face the bare sum.
    fn support_sum(&self, cells: f64) -> f64 {
        let d = 1.0 - cells / self.full_support;
        let (low, high) = self.offset_range;
        // how far d lies beyond the lattice's own range, and the width of the ramp there
        let (beyond, width) = if d > 0.0 {
            (d - low, low)
        } else {
            (-d - high, high)
        };
        let share = if beyond <= 0.0 {
            1.0
        } else if beyond >= width {
            0.0
        } else {
            1.0 - beyond / width
        };
        self.full_support * (1.0 - share * d)
    }

    /// What the soil gives a water particle at `x` with soil neighbours `near_soil` and wall
    /// neighbours `near_walls`.
    fn skeleton_at(
        &self,
        x: &Vector2<f64>,
        near_soil: &[u32],
        near_walls: &[u32],
        soil: &SoilSet<2>,
        walls: &WallSet<2>,
        time: f64,
    ) -> AtWater {
        let (mut solid, mut weight, mut k0, mut n0, mut rho_s) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut cells = 0.0;
        let (mut velocity, mut all_held) = (Vector2::zeros(), true);
        for &s in near_soil {
            let s = s as usize;
            let Some(p) = self.pores[soil.material[s] as usize] else {
                continue;
            };
            let w = self.kernel.w((x - soil.position[s]).norm());
            solid += soil.mass[s] / p.grain_density * w;
            cells += soil.mass[s] / soil.density[s] * w;
            weight += w;
            k0 += w * p.hydraulic_conductivity;
            n0 += w * p.porosity;
            rho_s += w * p.grain_density;
            velocity += soil.velocity[s] * w;
            all_held &= w == 0.0 || soil.held_until[s] > time;
        }
        for &b in near_walls {
            let b = b as usize;
            let wall_solid = (1.0 - walls.porosity[b]) * self.cell;
            solid += wall_solid * self.kernel.w((x - walls.position[b]).norm());
        }
        let n = (1.0 - solid / self.support_sum(cells)).clamp(MIN_POROSITY, 1.0);
        let mut at = AtWater {
            porosity: n,
            drag: 0.0,
            solid_density: 0.0,
            velocity: Vector2::zeros(),
            in_soil: false,
        };
        if n == 1.0 {
            return at;
        }
        if weight == 0.0 {
            // grains only in the walls beside it: fixed solid, no drag
            at.solid_density = f64::INFINITY;
            return at;
        }
        let (k0, n0) = (k0 / weight, n0 / weight);
        at.in_soil = 1.0 - n >= 0.5 * (1.0 - n0);
        at.drag = self.unit_weight * n * n / kozeny_carman(k0, n0, n);
        if all_held {
            at.solid_density = f64::INFINITY;
            return at;
        }
        at.solid_density = (1.0 - n) * rho_s / weight;
        at.velocity = velocity / weight;
        at
    }

    /// Sets every porous soil particle's pore pressure to the kernel mean of the water's
    /// pressure beyond hydrostatic around it, p − ρw g·x, plus its own hydrostatic part (so a
    /// hydrostatic field reads exactly also beside a floor), and its excess pore pressure
    /// p − ρw max(0, g·x − g·x_level) over the still water level. At the water's edge (less
    /// than half its support in water: soil above a water table) the pore pressure is not below
    /// 0 and the excess is 0; soil with no water around reads 0 for both. Its degree of
    /// saturation is the last update's ([`Coupling::wet_shares`]).
    pub fn pore_water_of_soil(&self, soil: &mut SoilSet<2>, water: &FluidSet<2>) {
        let beyond =
            |i: usize| water.pressure[i] - self.rho_w * self.gravity.dot(&water.position[i]);
        for (s, near) in self.water_of_soil.iter().enumerate() {
            if self.pores[soil.material[s] as usize].is_none() {
                continue;
            }
            let mut mean = ShepardSum::new();
            near.iter()
                .for_each(|&(i, w)| mean.add(beyond(i as usize), w));
            soil.saturation[s] = self.saturation[s];
            let potential = self.gravity.dot(&soil.position[s]);
            let hydrostatic = self.rho_w * (potential - self.level_potential).max(0.0);
            // at the water's edge (less than half the support in water: soil above a water
            // table) the extrapolated hydrostatic part would read suction the water lacks
            let edge = mean.weight() * self.cell < 0.5 * self.full_support;
            let p = mean.mean().map(|beyond| beyond + self.rho_w * potential);
            (soil.pore_pressure[s], soil.excess_pore_pressure[s]) = match (p, edge) {
                (Some(p), false) => (p, p - hydrostatic),
                (Some(p), true) => (p.max(0.0), 0.0),
                (None, _) => (0.0, 0.0),
            };
        }
    }

    /// Carries the projection's skeleton velocity at the water particles (`skeleton_velocity`)
    /// back to every porous soil particle not held at `time`, as means over the water around it
    /// weighted by W (1 − n) (the solid there, `porosity` of each water particle) times its wet
    /// share ω ([`Coupling::wet_shares`]), in two parts:
    /// - the correction, after − before ([`Skeleton::velocity`]): a FLIP update;
    /// - the drag on what the soil's mean then still slips from the skeleton velocity: each
    ///   water particle i pulls by θ_i (v_i − v̄_i), v̄_i the mean of the moving porous soil's
    ///   updated velocities around it (weights W alone, as [`Skeleton::velocity`]'s),
    ///   θ_i = B_i Δt/(B_i Δt + (1 − n_i) ρs) the share of a slip that the drag removes in the
    ///   step `dt` (implicit, against fixed water); none where porous soil is held in its
    ///   support. A particle moves by at most θ times the largest slip among its water.
    ///
    /// A gather and a mean carry a correction back only in its smooth part, so with FLIP alone
    /// fine soil slid through its pore water undragged. The pull is a PIC part blended into
    /// FLIP (Zhu & Bridson 2005, ACM Trans. Graph. 24:965, blend PIC and FLIP), here on the
    /// means only and with the drag's fraction (ours): the deviations that
    /// [`Coupling::deviation_drag`] relaxed are not dragged twice.
    pub fn correct_soil(
        &mut self,
        soil: &mut SoilSet<2>,
        water: &FluidSet<2>,
        (time, dt): (f64, f64),
    ) {
        let t0 = std::time::Instant::now();
        let porous = |s: usize| self.pores[soil.material[s] as usize].is_some();
        let moving = self.moving(soil, time);
        let solid = |i: usize| 1.0 - water.porosity[i];
        let (after, before) = (&water.skeleton_velocity, &self.skeleton.velocity);
        for (s, near) in self.water_of_soil.iter().enumerate() {
            if let Some(c) = moving[s]
                .then(|| weighted_mean(near, solid, |i| after[i] - before[i]))
                .flatten()
            {
                soil.velocity[s] += c * self.wet_share[s];
            }
        }
        let nw = water.porosity.len();
        let (mut mean, mut weight) = (vec![Vector2::zeros(); nw], vec![0.0; nw]);
        let mut held = vec![false; nw];
        for (s, near) in self.water_of_soil.iter().enumerate() {
            if !porous(s) {
                continue;
            }
            for &(i, w) in near {
                let i = i as usize;
                if moving[s] {
                    mean[i] += soil.velocity[s] * w;
                    weight[i] += w;
                } else {
                    held[i] |= w > 0.0;
                }
            }
        }
        let (drag, solid_density) = (&self.skeleton.drag, &self.skeleton.solid_density);
        let pull: Vec<Vector2<f64>> = (0..nw)
            .map(|i| match held[i] || weight[i] == 0.0 {
                true => Vector2::zeros(),
                false => {
                    let theta = drag[i] * dt / (drag[i] * dt + solid_density[i]);
                    (after[i] - mean[i] / weight[i]) * theta
                }
            })
            .collect();
        for (s, near) in self.water_of_soil.iter().enumerate() {
            if let Some(p) = (moving[s])
                .then(|| weighted_mean(near, solid, |i| pull[i]))
                .flatten()
            {
                soil.velocity[s] += p * self.wet_share[s];
            }
        }
        self.seconds += t0.elapsed().as_secs_f64();
    }
}

impl Coupling {
    /// Whether each soil particle is porous and not held at `time`.
    fn moving(&self, soil: &SoilSet<2>, time: f64) -> Vec<bool> {
        (0..soil.len())
            .map(|s| self.pores[soil.material[s] as usize].is_some() && soil.held_until[s] <= time)
            .collect()
    }
}

/// Σ_i w_i c_i v_i / Σ_i w_i c_i over the water pairs (i, w_i) of a soil particle, c_i =
/// `weight(i)`; `None` where that sum is 0.
fn weighted_mean(
    near: &[(u32, f64)],
    weight: impl Fn(usize) -> f64,
    value: impl Fn(usize) -> Vector2<f64>,
) -> Option<Vector2<f64>> {
    let (mut sum, mut total) = (Vector2::zeros(), 0.0);
    for &(i, w) in near {
        let w = w * weight(i as usize);
        if w != 0.0 {
            sum += value(i as usize) * w;
            total += w;
        }
    }
    (total > 0.0).then(|| sum / total)
}

/// The velocity change of each soil particle s from the implicit deviation drag (see
/// [`Coupling::deviation_drag`]): `pairs[s]` its water nodes (i, W_is), g_is = W_is `share[s]`,
/// `drag_dt(i)` = B_i dx² Δt; Σ_s m_s Δv_s = 0 at every node.
fn relaxed_deviations(
    pairs: &[Vec<(u32, f64)>],
    share: &[f64],
    (mass_s, velocity): (&[f64], &[Vector2<f64>]),
    drag_dt: impl Fn(usize) -> f64,
    nodes: usize,
) -> Vec<Vector2<f64>> {
    let (mut mass, mut momentum) = (vec![0.0; nodes], vec![Vector2::zeros(); nodes]);
    for (s, near) in pairs.iter().enumerate() {
        for &(i, w) in near {
            mass[i as usize] += w * share[s];
            momentum[i as usize] += velocity[s] * (w * share[s]);
        }
    }
    let theta: Vec<f64> = (0..nodes)
        .map(|i| match mass[i] > 0.0 {
            true => drag_dt(i) / (mass[i] + drag_dt(i)),
            false => 0.0,
        })
        .collect();
    (pairs.iter().enumerate())
        .map(|(s, near)| {
            let mut dv = Vector2::zeros();
            for &(i, w) in near.iter().filter(|&&(i, _)| mass[i as usize] > 0.0) {
                let i = i as usize;
                let mean = momentum[i] / mass[i];
                dv += (mean - velocity[s]) * (theta[i] * w * share[s] / mass_s[s]);
            }
            dv
        })
        .collect()
}

/// A no-slip side wall particle (any wall whose normal is not straight up, against gravity
/// `g`) within the support of saturated soil that is not held for the whole run (`end`), if
/// there is one: such a wall is refused for now. Measured on the submerged layer (elastic sand,
/// k = 1e-3 m/s): free-slip walls keep |σ'_v − γ' z| within 0.061 γ' H over 0.5 s, a no-slip
/// floor within 0.067 (0.068 at k = 1e-6), no-slip side walls drift to 0.128 and the full
/// no-slip box grows to 2.2 γ' H by 0.2 s (the same box dry grows too, to 1.1 γ' H by 0.4 s:
/// the corner of two no-slip walls is unstable in the soil itself, the coupling speeds it up).
pub fn no_slip_side_wall_beside_moving_saturated_soil(
    soil: &SoilSet<2>,
    walls: &WallSet<2>,
    kernel: &Kernel<2>,
    g: &Vector2<f64>,
    end: f64,
) -> Option<Vector2<f64>> {
    let moving: Vec<Vector2<f64>> = (0..soil.len())
        .filter(|&s| soil.saturation[s] > 0.0 && soil.held_until[s] < end)
        .map(|s| soil.position[s])
        .collect();
    if moving.is_empty() {
        return None;
    }
    let up = -g.normalize();
    let grid = CellGrid::new(&moving, kernel.support());
    (0..walls.len())
        .filter(|&b| walls.slip[b] == Slip::NoSlip && walls.normal[b].dot(&up) < 1.0 - 1e-9)
        .find(|&b| {
            let mut near = false;
            grid.for_each_within(&moving, &walls.position[b], kernel.support(), |_| {
                near = true
            });
            near
        })
        .map(|b| walls.position[b])
}

/// k(n) = k0 [n³/(1 − n)²] / [n0³/(1 − n0)²] (Kozeny–Carman), for n < 1.
pub fn kozeny_carman(k0: f64, n0: f64, n: f64) -> f64 {
    let shape = |n: f64| n.powi(3) / ((1.0 - n) * (1.0 - n));
    k0 * shape(n) / shape(n0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each soil particle's water nodes and weights.
    type Pairs = Vec<Vec<(u32, f64)>>;

    /// Five soil particles of unequal masses over three water nodes (made-up weights): the
    /// pairs, the shares m_s/Σ_i W_is and the masses.
    fn deviation_case() -> (Pairs, Vec<f64>, Vec<f64>) {
        let pairs = vec![
            vec![(0, 0.9), (1, 0.2)],
            vec![(0, 0.4), (1, 0.7), (2, 0.1)],
            vec![(1, 0.5), (2, 0.8)],
            vec![(2, 0.6)],
            vec![(0, 0.3), (2, 0.3)],
        ];
        let mass = vec![1.0, 2.0, 1.5, 0.7, 1.2];
        let share = (pairs.iter().zip(&mass))
            .map(|(p, m)| m / p.iter().map(|&(_, w)| w).sum::<f64>())
            .collect();
        (pairs, share, mass)
    }

    #[test]
    fn the_deviation_drag_conserves_momentum_and_leaves_a_uniform_motion_alone() {
        let (pairs, share, mass) = deviation_case();
        let velocity: Vec<Vector2<f64>> = (0..5)
            .map(|s| Vector2::new((s as f64 * 1.7).sin(), (s as f64 * 0.9).cos()))
            .collect();
        for drag_dt in [1e-3, 1.0, 1e6] {
            let dv = relaxed_deviations(&pairs, &share, (&mass, &velocity), |_| drag_dt, 3);
            let net: Vector2<f64> = (0..5).map(|s| dv[s] * mass[s]).sum();
            let scale: f64 = (0..5).map(|s| dv[s].norm() * mass[s]).sum();
            assert!(net.norm() <= 1e-12 * scale, "net {net} of {scale}");
            assert!(scale > 0.0);
        }
        let uniform = vec![Vector2::new(0.3, -0.2); 5];
        let dv = relaxed_deviations(&pairs, &share, (&mass, &uniform), |_| 1.0, 3);
        assert!(dv.iter().all(|d| d.norm() < 1e-15));
        // one node, stiff drag: every particle takes the node's mean velocity
        let one = vec![vec![(0, 1.0)]; 2];
        let two = vec![Vector2::new(1.0, 0.0), Vector2::new(-1.0, 0.0)];
        let dv = relaxed_deviations(&one, &[1.0, 1.0], (&[1.0, 1.0], &two), |_| 1e12, 1);
        assert!((two[0] + dv[0]).norm() < 1e-9 && (two[1] + dv[1]).norm() < 1e-9);
    }

    #[test]
    fn kozeny_carman_gives_k0_at_n0_and_grows_with_porosity() {
        assert!((kozeny_carman(1e-4, 0.4, 0.4) / 1e-4 - 1.0).abs() < 1e-14);
        // (0.5³/0.25)/(0.4³/0.36) = 0.5/0.17778 = 2.8125
        assert!((kozeny_carman(1e-4, 0.4, 0.5) / 1e-4 - 2.8125).abs() < 1e-12);
        assert!(kozeny_carman(1e-4, 0.4, 0.999) > 1e3 * 1e-4);
    }
}
