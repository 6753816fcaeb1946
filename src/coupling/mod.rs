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
//!   the lattice's Σ W dx² (≈ 1), so that a particle inside the soil reads its material's n.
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
//! The soil is held in place for now (`held_until` covers the run, checked when the scene
//! loads): the skeleton's response to the pore pressure and the drag's reaction on the soil are
//! the next stage of the coupling.

use crate::kernel::Kernel;
use crate::neighbours::{CellGrid, NeighbourList};
use crate::particles::{FluidSet, SoilSet, WallSet};
use crate::scene::{Pores, Scene};
use rayon::prelude::*;

/// Smallest porosity a water particle may see (a water particle pushed onto a grain-dense spot
/// would otherwise see n ≤ 0 and an infinite drag).
const MIN_POROSITY: f64 = 0.01;

/// The pore-water–soil interaction of a scene with water and porous soil.
pub struct Coupling {
    kernel: Kernel<2>,
    /// S dx², the kernel sum Σ W dx² of a particle with full support on the lattice.
    full_support: f64,
    /// dx², the volume of a lattice cell.
    cell: f64,
    /// Pore constants of each material (`None` for a dry one).
    pores: Vec<Option<Pores>>,
    /// γw = ρw |g| (N/m³).
    unit_weight: f64,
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
        Some(Coupling {
            kernel,
            full_support: kernel.lattice_sum(dx) * dx * dx,
            cell: dx * dx,
            pores,
            unit_weight: scene.case.water_material.density * (g[0] * g[0] + g[1] * g[1]).sqrt(),
            seconds: 0.0,
        })
    }

    /// Sets every water particle's porosity and drag coefficient from the porous soil (and the
    /// walls' solid fraction) at their current positions.
    pub fn update(&mut self, water: &mut FluidSet<2>, soil: &SoilSet<2>, walls: &WallSet<2>) {
        let t0 = std::time::Instant::now();
        let radius = self.kernel.support();
        let soil_grid = CellGrid::new(&soil.position, radius);
        let by_soil =
            NeighbourList::build(&water.position, &soil_grid, &soil.position, radius, false);
        let wall_grid = CellGrid::new(&walls.position, radius);
        let by_wall =
            NeighbourList::build(&water.position, &wall_grid, &walls.position, radius, false);
        let this = &*self;
        let (porosity, drag): (Vec<f64>, Vec<f64>) = (0..water.len())
            .into_par_iter()
            .map(|i| {
                let x = &water.position[i];
                let (mut solid, mut weight, mut k0, mut n0) = (0.0, 0.0, 0.0, 0.0);
                for &s in by_soil.of(i) {
                    let s = s as usize;
                    let Some(p) = this.pores[soil.material[s] as usize] else {
                        continue;
                    };
                    let w = this.kernel.w((x - soil.position[s]).norm());
                    solid += soil.mass[s] / p.grain_density * w;
                    weight += w;
                    k0 += w * p.hydraulic_conductivity;
                    n0 += w * p.porosity;
                }
                for &b in by_wall.of(i) {
                    let b = b as usize;
                    let wall_solid = (1.0 - walls.porosity[b]) * this.cell;
                    solid += wall_solid * this.kernel.w((x - walls.position[b]).norm());
                }
                let n = (1.0 - solid / this.full_support).clamp(MIN_POROSITY, 1.0);
                let drag = if weight > 0.0 && n < 1.0 {
                    this.unit_weight * n * n / kozeny_carman(k0 / weight, n0 / weight, n)
                } else {
                    0.0
                };
                (n, drag)
            })
            .unzip();
        water.porosity = porosity;
        water.drag = drag;
        self.seconds += t0.elapsed().as_secs_f64();
    }
}

/// k(n) = k0 [n³/(1 − n)²] / [n0³/(1 − n0)²] (Kozeny–Carman), for n < 1.
pub fn kozeny_carman(k0: f64, n0: f64, n: f64) -> f64 {
    let shape = |n: f64| n.powi(3) / ((1.0 - n) * (1.0 - n));
    k0 * shape(n) / shape(n0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kozeny_carman_gives_k0_at_n0_and_grows_with_porosity() {
        assert!((kozeny_carman(1e-4, 0.4, 0.4) / 1e-4 - 1.0).abs() < 1e-14);
        // (0.5³/0.25)/(0.4³/0.36) = 0.5/0.17778 = 2.8125
        assert!((kozeny_carman(1e-4, 0.4, 0.5) / 1e-4 - 2.8125).abs() < 1e-12);
        assert!(kozeny_carman(1e-4, 0.4, 0.999) > 1e3 * 1e-4);
    }
}
