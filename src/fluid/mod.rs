//! Water: incompressible SPH (ISPH) by a projection method.
//!
//! One step from t^n to t^{n+1} = t^n + Δt (Shao & Lo 2003, Adv. Water Resour. 26:787; Cummins &
//! Rudman 1999, J. Comput. Phys. 152:584; Lind et al. 2012, J. Comput. Phys. 231:1499), in the
//! order [`FluidStage::step`] takes its phases:
//!
//! 1. neighbours of the water particles among water and wall particles at x^n (one cell grid
//!    over both; walls ask for none), and each pair's kernel value, gradient and Laplacian
//!    factor F_ij, computed once and read by every sweep below;
//! 2. geometry: kernel-summed density, position divergence ∇·r (free surface, see
//!    [`free_surface`]) and concentration gradient ∇C (shifting); then, optionally, the
//!    position-based density constraint ([`density_correction`]): the free water is moved
//!    (water with n < 1, in the soil or within 2h of it, is not: the projection holds its
//!    volume), velocities unchanged, until the kernel-summed density of the interior (no particle within 2h on the
//!    surface by ∇·r alone) is within `density_correction_tolerance` of ρ0 and no band
//!    particle's exceeds it (or after `density_correction_iterations` Gauss–Newton steps), and
//!    the pairs and the geometry are computed again at the moved positions;
//! 3. predictor v* = v^n + Δt (g + ν ∇²v^n), the laminar viscosity of Morris, Fox & Zhu (1997),
//!    J. Comput. Phys. 136:214: ν ∇²v_i = Σ_j m_j 2ν/ρ0 F_ij v_ij with F_ij as in
//!    [`shao_lo2003_ppe`]; at a no-slip wall v_ij is Morris's extrapolated relative velocity
//!    ([`crate::boundary::relative_velocity`]), a free-slip wall adds no shear; then wall
//!    contact ([`walls`]);
//! 4. the pressure Poisson equation ∇·(∇p/ρ0) = s_i, s_i = ∇·v*_i/Δt (+ γ (ρ0 − ρ_i)/(ρ0 Δt²),
//!    see [`crate::scene::PpeSource`]), with the SPH divergence
//!    ∇·v*_i = Σ_j V_j (v*_j − v*_i)·∇_i W_ij, written for p − ρ0 g·x and with the mobility of
//!    water in soil ([`seepage`]: in free water the same equation; a row whose support holds both
//!    free and pore water takes the divergence adjoint to the corrector's), assembled in the volume form
//!    A = −V_i L_ij (unknowns in the cell grid's order), with the walls' push-back on the
//!    diagonal ([`walls`]), and solved by
//!    CG preconditioned by IC(0) or MIC(0), warm-started from the last pressure (or Jacobi-CG,
//!    or faer's Cholesky);
//! 5. corrector v^{n+1} = v* − Δt ∇p/ρ0 (in soil with the drag and the skeleton, [`seepage`])
//!    with ∇p_i = L_i Σ_j V_j (p_j − p_i) ∇_i W_ij (the difference form, with the kernel-gradient
//!    correction L_i of Bonet & Lok 1999, Comput. Methods Appl. Mech. Eng. 180:97, so a truncated
//!    kernel at the surface reads a linear field exactly; where the mobility changes between
//!    the pair, the difference beyond hydrostatic is weighted by the pair mobility,
//!    `FluidStage::pair_difference`), plus the walls' push-back ([`walls`]);
//! 6. x^{n+1} = x^n + Δt v^{n+1}, then Lind et al. (2012) shifting ([`lind2012_shifting`]) from
//!    ∇C at x^n, never into a wall face a particle is close to ([`walls`]);
//! 7. no-penetration backstop: a particle that would end behind the face of a neighbouring wall
//!    particle is reflected and counted in `wall_guard_hits` ([`walls`]); it should rarely act
//!    (it is not the wall treatment). Last, the wall pressures for output ([`walls`]).
//!
//! In the code the phases are `Neighbourhood::new` (1.), `FluidStage::mark_free_surface` and
//! `correct_density` (2.), `predict` (3.), `assemble` and `solve` (4.), and `correct` (5.–7.,
//! with `pressure_gradient` and `shift`); they share the step's data through `StepData`.
//!
//! Walls (the soil's `WallSet`, volume dx², mass ρ0 dx²) are a Neumann condition for the
//! pressure, ∂p/∂n = ρ0 g·n for walls at rest: they are not unknowns of the PPE. Every pair term
//! is measured from the hydrostatic difference, w_ij(−F_ij)[(p_i − p_j) − ρ0 g·x_ij], so that the
//! hydrostatic part moves to the right-hand side, and a wall neighbour b, the hydrostatic mirror
//! p_b = p_i − ρ0 g·x_ib, drops out. The matrix is the water's own weighted graph Laplacian
//! (symmetric, an M-matrix), and a linear hydrostatic field under a level surface is an exact
//! discrete solution on any truncated support, also where the mobility jumps at a soil face. In
//! the divergence a wall particle moves as water at rest would after the predictor (the flux
//! beyond the hydrostatic one is 0 there), so water moving into a wall is compressed and its
//! pressure rises: the Neumann wall lets no pressure flux out of
//! the water, so that rise pushes the water away from the wall through the water–water pressure
//! gradient. The corrector uses the same mirror pressure for wall neighbours (consistent with the
//! PPE; with the kernel-gradient correction it reads the hydrostatic gradient exactly next to a
//! wall), not the Adami, Hu & Adams (2012) wall pressures kept for output, which pulled water
//! onto the wall ([`walls`]). What else keeps water off the walls — wall contact, the walls'
//! push-back, the shifting's wall clamp and the backstop — is in [`walls`]. Pressure on the
//! free surface is zero; every connected body of water keeps at least one such particle.
//!
//! Source term: the cases use the `blend` source, ∇·v*/Δt + 0.1 (ρ0 − ρ)/(ρ0 Δt Δt_s): with
//! the velocity divergence alone nothing restores a density error once made; the weight 0.1 is
//! not from a paper (`validation/data/calibration.csv`). Δt_s is the
//! stable step, which Δt equals except on a step shortened to land on an output time: the
//! density term moves a particle by a fixed fraction of its density error per step whatever
//! the step, so with Δt² a very short step turned that move into a velocity of metres per
//! second (measured: the Buchner tank at −10 MPa after a step of 8 µs); with Δt Δt_s the term's
//! velocity does not depend on how short the step is. The density term is taken in the
//! interior only (no particle within 2h on the free surface): in the free-surface band the
//! kernel sum is cut by the surface, not a volume error, and the term pulled the top rows down
//! until still water blew up (the stability section's still-water run watches it).
//!
//! Time step (no sound speed): Δt = min(CFL h/|v|_max, 0.1 √(h/|a|_max), 0.125 h²/ν), with
//! |a|_max the largest explicit (body force and viscous) acceleration of the last step, at least
//! |g|; the pressure is implicit and does not limit Δt (counting it, pressure spikes at the
//! toe of the 1 m × 2 m dam break cost 16% more steps and put the front 2% further back;
//! measured).

pub mod density_correction;
pub mod density_error;
pub mod free_surface;
pub mod lind2012_shifting;
pub mod seepage;
pub mod shao_lo2003_ppe;
mod state;
pub mod walls;

use crate::boundary;
use crate::kernel::{self, Kernel};
use crate::linsolve::{
    cholesky_solve, CgOptions, CgWorkspace, CsrMatrix, Ic0, LinsolveError, Preconditioner,
    MIC0_RELAXATION,
};
use crate::neighbours::{CellGrid, NeighbourList};
use crate::particles::{FluidSet, WallSet};
use crate::scene::{FluidNumerics, PpeSolver, PpeSource, Slip, WaterMaterial};
use nalgebra::{Matrix2, Vector2};
use rayon::prelude::*;
use shao_lo2003_ppe::{pair_factor, Node, PpeSystem};
use std::time::Instant;

/// Δt ≤ ACCELERATION_FACTOR √(h/|a|).
const ACCELERATION_FACTOR: f64 = 0.1;

/// Pressure-solve statistics of a run.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct SolveStats {
    pub solves: u64,
    pub iterations_total: u64,
    pub iterations_max: u64,
    /// Iterations and true relative residual of the last solve.
    pub last_iterations: u64,
    pub last_residual: f64,
    /// Largest true relative residual of any solve.
    pub residual_max: f64,
    /// Unknowns of the last solve.
    pub last_unknowns: usize,
    /// Solves that stopped at the iteration limit.
    pub not_converged: u64,
}

impl SolveStats {
    pub fn mean_iterations(&self) -> f64 {
        if self.solves == 0 {
            0.0
        } else {
            self.iterations_total as f64 / self.solves as f64
        }
    }

    /// Counts one solve.
    fn record(&mut self, iterations: u64, residual: f64, converged: bool, unknowns: usize) {
        self.solves += 1;
        self.iterations_total += iterations;
        self.iterations_max = self.iterations_max.max(iterations);
        self.last_iterations = iterations;
        self.last_residual = residual;
        self.residual_max = self.residual_max.max(residual);
        self.last_unknowns = unknowns;
        self.not_converged += u64::from(!converged);
    }
}

/// Position-based density constraint ([`density_correction`]) over a run.
#[derive(Clone, Copy, Debug, Default)]
pub struct CorrectionStats {
    /// Gauss–Newton steps, and CG iterations within them.
    pub gauss_newton_steps: u64,
    pub cg_iterations: u64,
    /// Largest constrained error before the correction, over all steps: interior |ρ/ρ0 − 1|
    /// and the free-surface band's excess over ρ0 (what the last step's projection, shifting
    /// and wall contact left).
    pub max_error_before: f64,
}

/// Wall-clock seconds in the parts of the fluid stage.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct FluidTimers {
    pub neighbours: f64,
    /// Density, free surface, predictor and divergence.
    pub predict: f64,
    /// PPE assembly and preconditioner factorisation.
    pub assemble: f64,
    /// CG (or direct) solve.
    pub solve: f64,
    /// Corrector, positions, shifting, backstop.
    pub correct: f64,
    /// Position-based density constraint, with its pairs and geometry again.
    pub density_correction: f64,
}

impl FluidTimers {
    pub fn total(&self) -> f64 {
        self.neighbours
            + self.predict
            + self.assemble
            + self.solve
            + self.correct
            + self.density_correction
    }

    /// The pressure Poisson equation's part (assembly and solve).
    pub fn ppe(&self) -> f64 {
        self.assemble + self.solve
    }
}

/// Why a fluid step failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FluidError {
    #[error("pressure solve failed: {0}")]
    Solver(#[source] LinsolveError),
}

/// The water phase's stage: options, work arrays and statistics. Exists only when the scene has
/// water.
pub struct FluidStage {
    pub kernel: Kernel<2>,
    pub spacing: f64,
    pub rest_density: f64,
    pub viscosity: f64,
    pub options: FluidNumerics,
    /// Σ_j W_ij of a particle with full support on the initial lattice (density normalisation).
    lattice_sum: f64,
    /// Pressure of every wall particle (Adami et al. 2012 from the new water pressures; 0 where no
    /// water is near). For output: the corrector uses the hydrostatic mirror.
    pub wall_pressure: Vec<f64>,
    workspace: CgWorkspace,
    ic0: Option<Ic0>,
    pub stats: SolveStats,
    pub timers: FluidTimers,
    /// Largest explicit (body force and viscous) acceleration of the last step.
    pub max_acceleration: f64,
    /// Interior |ρ/ρ0 − 1| over all steps ([`density_error`]).
    pub density_error: density_error::DensityErrorStats,
    /// Water particles the no-penetration backstop had to reflect (over the run).
    pub wall_guard_hits: u64,
    /// What the position-based density constraint did over the run.
    pub correction: CorrectionStats,
}

/// Kernel quantities of one water–node neighbour pair (i, j), computed once per step and read
/// by every sweep of the step.
#[derive(Clone, Copy)]
struct PairKernel {
    /// x_i − x_j.
    x_ij: Vector2<f64>,
    w: f64,
    /// ∇_i W_ij.
    grad: Vector2<f64>,
    /// F_ij of the Shao–Lo Laplacian ([`pair_factor`]).
    f: f64,
}

/// Per-particle geometry at the start of a step.
#[derive(Clone, Copy, Default)]
struct Geometry {
    kernel_sum: f64,
    /// Σ_j (m_j/ρ0) W_ij over water (itself included) and walls (water volume n_b dx²): the
    /// water's volume fraction times S dx² (S the lattice sum).
    water_sum: f64,
    div_r: f64,
    /// ∇C with Lind et al.'s anti-pairing term (drives the shifting).
    grad_c: Vector2<f64>,
    /// Σ_j V_j ∇_i W_ij, the plain concentration gradient: −(its direction) is the outward
    /// surface normal.
    grad_c_plain: Vector2<f64>,
    /// Kernel-gradient correction L_i = (Σ_j V_j x_ji ⊗ ∇_i W_ij)⁻¹ (Bonet & Lok 1999), the
    /// identity where that matrix is near singular ([`kernel::gradient_correction`]).
    correction: Matrix2<f64>,
    /// Distance in front of the nearest wall face among the wall neighbours (∞ without any).
    wall_face: f64,
}

/// Every water–node pair's kernel quantities at the positions `nodes_x` (water, then walls).
fn pair_kernels(
    nl: &NeighbourList,
    nodes_x: &[Vector2<f64>],
    kernel: &Kernel<2>,
    e2: f64,
) -> Vec<PairKernel> {
    nl.pair_rows()
        .par_iter()
        .zip(&nl.targets)
        .map(|(&i, &j)| {
            let x_ij = nodes_x[i as usize] - nodes_x[j as usize];
            let r = x_ij.norm();
            PairKernel {
                x_ij,
                w: kernel.w(r),
                grad: kernel.grad(&x_ij, r),
                f: pair_factor(kernel, r, e2),
            }
        })
        .collect()
}

/// The neighbours j of water particle i with their pair data.
fn neighbours_of<'a>(
    nl: &'a NeighbourList,
    pairs: &'a [PairKernel],
    i: usize,
) -> impl Iterator<Item = (usize, &'a PairKernel)> {
    let range = nl.start[i] as usize..nl.start[i + 1] as usize;
    nl.targets[range.clone()]
        .iter()
        .map(|&j| j as usize)
        .zip(&pairs[range])
}

/// Per-particle geometry of the water (the rows of `nl`) from its pairs; `volume` and
/// `water_volume` are every node's V_j and m_j/ρ0 ([`Neighbourhood`]).
fn geometry_of(
    nl: &NeighbourList,
    pairs: &[PairKernel],
    walls: &WallSet<2>,
    nodes_x: &[Vector2<f64>],
    kernel: &Kernel<2>,
    (volume, water_volume): (&[f64], &[f64]),
    dx: f64,
) -> Vec<Geometry> {
    let nw = nl.start.len() - 1;
    let w_dx = kernel.w(dx);
    (0..nw)
        .into_par_iter()
        .map(|i| {
            let mut geo = Geometry {
                kernel_sum: kernel.w(0.0),
                water_sum: water_volume[i] * kernel.w(0.0),
                wall_face: f64::INFINITY,
                ..Geometry::default()
            };
            let mut m = Matrix2::zeros();
            for (j, pk) in neighbours_of(nl, pairs, i) {
                if j >= nw {
                    let face = walls.distance_in_front(j - nw, &nodes_x[i]);
                    geo.wall_face = geo.wall_face.min(face);
                }
                let vol = volume[j];
                m -= pk.x_ij * pk.grad.transpose() * vol;
                geo.kernel_sum += pk.w;
                geo.water_sum += water_volume[j] * pk.w;
                geo.div_r -= vol * pk.x_ij.dot(&pk.grad);
                let pairing = 1.0
                    + lind2012_shifting::PAIRING_R
                        * (pk.w / w_dx).powi(lind2012_shifting::PAIRING_N);
                geo.grad_c += pk.grad * (vol * pairing);
                geo.grad_c_plain += pk.grad * vol;
            }
            geo.correction = kernel::gradient_correction(&m);
            geo
        })
        .collect()
}

/// Phase 1 and what every later phase reads from it: the nodes (water, then walls) at x^n, the
/// water's neighbours among them, every pair's kernel quantities and every water particle's
/// geometry.
struct Neighbourhood {
    /// Positions of the nodes: the water particles 0..n_water, then the wall particles.
    nodes_x: Vec<Vector2<f64>>,
    /// Every node's volume V_j: m_j/(n_j ρ0) for water (the mixture volume it stands for; dx²
    /// in free water), dx² for walls.
    volume: Vec<f64>,
    /// Every node's water volume m_j/ρ0 (n_b dx² for walls, [`WallSet::porosity`]).
    water_volume: Vec<f64>,
    n_water: usize,
    /// The cell grid over all nodes (its cell order numbers the pressure unknowns).
    grid: CellGrid<2>,
    /// Neighbours of the water particles (only the water asks for neighbours).
    nl: NeighbourList,
    pairs: Vec<PairKernel>,
    geometry: Vec<Geometry>,
}

impl Neighbourhood {
    fn new(
        water: &FluidSet<2>,
        walls: &WallSet<2>,
        kernel: &Kernel<2>,
        dx: f64,
        rho0: f64,
    ) -> Self {
        let nodes_x: Vec<Vector2<f64>> = water
            .position
            .iter()
            .chain(&walls.position)
            .copied()
            .collect();
        let water_volume: Vec<f64> = (water.mass.iter().map(|m| m / rho0))
            .chain(walls.porosity.iter().map(|n| n * dx * dx))
            .collect();
        let volume: Vec<f64> = (water.mass.iter().zip(&water.porosity))
            .map(|(m, n)| m / (n * rho0))
            .chain(std::iter::repeat_n(dx * dx, walls.len()))
            .collect();
        // only the water asks for neighbours (water and walls): wall–wall pairs are never used
        let grid = CellGrid::new(&nodes_x, kernel.support());
        let nl = NeighbourList::build(&water.position, &grid, &nodes_x, kernel.support(), true);
        let mut hood = Neighbourhood {
            nodes_x,
            volume,
            water_volume,
            n_water: water.len(),
            grid,
            nl,
            pairs: Vec::new(),
            geometry: Vec::new(),
        };
        hood.evaluate(walls, kernel, dx);
        hood
    }

    /// The pairs' kernel quantities and the geometry at the current `nodes_x`.
    fn evaluate(&mut self, walls: &WallSet<2>, kernel: &Kernel<2>, dx: f64) {
        let e2 = shao_lo2003_ppe::eta2(kernel);
        self.pairs = pair_kernels(&self.nl, &self.nodes_x, kernel, e2);
        let volumes = (&self.volume[..], &self.water_volume[..]);
        self.geometry = geometry_of(
            &self.nl,
            &self.pairs,
            walls,
            &self.nodes_x,
            kernel,
            volumes,
            dx,
        );
    }

    /// The pairs and the geometry again after the water moved to `water_x` (the neighbour
    /// list and the cell grid stay).
    fn water_moved(
        &mut self,
        water_x: &[Vector2<f64>],
        walls: &WallSet<2>,
        kernel: &Kernel<2>,
        dx: f64,
    ) {
        self.nodes_x[..self.n_water].copy_from_slice(water_x);
        self.evaluate(walls, kernel, dx);
    }

    /// The neighbours j (node indices) of water particle i with their pair data.
    fn row(&self, i: usize) -> impl Iterator<Item = (usize, &PairKernel)> {
        neighbours_of(&self.nl, &self.pairs, i)
    }

    /// The wall neighbours b (wall indices) of water particle i with their pair data.
    fn wall_pairs(&self, i: usize) -> impl Iterator<Item = (usize, &PairKernel)> {
        let nw = self.n_water;
        self.row(i)
            .filter_map(move |(j, pk)| j.checked_sub(nw).map(|b| (b, pk)))
    }

    /// The wall neighbours b (wall indices) of water particle i.
    fn wall_neighbours(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.wall_pairs(i).map(|(b, _)| b)
    }
}

/// The free surface as [`FluidStage::mark_free_surface`] finds it.
struct SurfaceMarks {
    /// The role of every node in the pressure system (walls are excluded).
    nodes: Vec<Node>,
    /// On the free surface or next to it (a free-surface neighbour): the free-surface band.
    near_surface: Vec<bool>,
    /// No particle within the support (2h), itself included, on the free surface by the
    /// position divergence alone: where the density error is measured and held
    /// ([`density_error`]).
    interior: Vec<bool>,
    /// Particles on the free surface by the density criterion alone.
    density_only: usize,
}

/// What the phases from the predictor on share.
struct StepData<'a> {
    walls: &'a WallSet<2>,
    hood: Neighbourhood,
    /// The role of every node in the pressure system.
    nodes: Vec<Node>,
    /// The free-surface band of the water ([`SurfaceMarks::near_surface`]).
    near_surface: Vec<bool>,
    /// Who takes the PPE's density (volume-fraction) term: the interior, free and pore water
    /// alike ([`SurfaceMarks::interior`]; see the module documentation and [`seepage`]).
    volume_term: Vec<bool>,
    /// Who takes the walls' push-back (when its pressure is positive), see [`walls`].
    pushed_back: Vec<bool>,
    /// Every water particle's response to the pressure with the drag and the skeleton
    /// ([`seepage`]; its mobility over Δt M_i/Δt is 1/ρ0 in free water).
    response: Vec<seepage::Response>,
    /// The skeleton's predicted velocity at every water particle (none in free water).
    skeleton_velocity: Option<&'a [Vector2<f64>]>,
    g: Vector2<f64>,
    dt: f64,
}

impl StepData<'_> {
    /// The skeleton's predicted velocity at water particle i (0 in free water).
    fn skeleton_velocity(&self, i: usize) -> Vector2<f64> {
        self.skeleton_velocity.map_or_else(Vector2::zeros, |v| v[i])
    }
}

/// The predictor's result: v* and |a| of the explicit (body force and viscous) acceleration of
/// every water particle.
struct Prediction {
    v_star: Vec<Vector2<f64>>,
    explicit_accel: Vec<f64>,
}

/// The instants that divide a step among the [`FluidTimers`].
struct StepClock {
    start: Instant,
    neighbours_done: Instant,
    /// Seconds in the position-based density constraint (within the predict part).
    density_correction: f64,
    /// After the row sources (the divergence of v*, timed with the predictor).
    predict_done: Instant,
    /// After the assembly and the preconditioner's factorisation.
    solve_started: Instant,
    /// After the solve and the scatter of the pressures.
    solve_done: Instant,
}

impl StepClock {
    fn start() -> Self {
        let now = Instant::now();
        StepClock {
            start: now,
            neighbours_done: now,
            density_correction: 0.0,
            predict_done: now,
            solve_started: now,
            solve_done: now,
        }
    }

    /// Adds the step's parts to `timers`, the corrector's ending now.
    fn record(&self, timers: &mut FluidTimers) {
        let end = Instant::now();
        timers.neighbours += (self.neighbours_done - self.start).as_secs_f64();
        timers.predict +=
            (self.predict_done - self.neighbours_done).as_secs_f64() - self.density_correction;
        timers.density_correction += self.density_correction;
        timers.assemble += (self.solve_started - self.predict_done).as_secs_f64();
        timers.solve += (self.solve_done - self.solve_started).as_secs_f64();
        timers.correct += (end - self.solve_done).as_secs_f64();
    }
}

impl FluidStage {
    pub fn new(
        material: &WaterMaterial,
        options: &FluidNumerics,
        kernel: Kernel<2>,
        dx: f64,
        walls: usize,
    ) -> Self {
        let lattice_sum = kernel.lattice_sum(dx);
        FluidStage {
            kernel,
            spacing: dx,
            rest_density: material.density,
            viscosity: material.kinematic_viscosity,
            options: options.clone(),
            lattice_sum,
            wall_pressure: vec![0.0; walls],
            workspace: CgWorkspace::new(),
            ic0: None,
            stats: SolveStats::default(),
            timers: FluidTimers::default(),
            max_acceleration: 0.0,
            density_error: density_error::DensityErrorStats::default(),
            wall_guard_hits: 0,
            correction: CorrectionStats::default(),
        }
    }

    /// ρ_i = ρ0 (Σ_j (m_j/ρ0) W_ij / (S dx²) + 1 − n_i): ρ0 times the volume fractions of water
    /// and grains at i, ρ0 Σ_j W_ij / S in free water (n_i = 1, m_j = ρ0 dx²).
    fn set_density(&self, density: &mut [f64], geometry: &[Geometry], porosity: &[f64]) {
        let full = self.lattice_sum * self.volume();
        for ((rho, geo), n) in density.iter_mut().zip(geometry).zip(porosity) {
            *rho = self.rest_density * (geo.water_sum / full + 1.0 - n);
        }
    }

    /// The fluid's stable time step for CFL number `cfl` (see the module documentation).
    pub fn stable_dt(&self, water: &FluidSet<2>, cfl: f64, gravity: f64) -> f64 {
        (self.step_limits(water, cfl, gravity).into_iter()).fold(f64::INFINITY, f64::min)
    }

    /// The three limits of [`FluidStage::stable_dt`]: CFL h/|v|_max, the acceleration limit
    /// over max(|a|, g) and 0.125 h²/ν (infinite where a limit does not apply).
    pub fn step_limits(&self, water: &FluidSet<2>, cfl: f64, gravity: f64) -> [f64; 3] {
        let h = self.kernel.h;
        let vmax = crate::particles::max_speed(&water.velocity);
        let a = self.max_acceleration.max(gravity);
        let bound = |ok: bool, dt: f64| if ok { dt } else { f64::INFINITY };
        [
            bound(vmax > 0.0, cfl * h / vmax),
            bound(a > 0.0, ACCELERATION_FACTOR * (h / a).sqrt()),
            bound(self.viscosity > 0.0, 0.125 * h * h / self.viscosity),
        ]
    }

    /// Advances the water by `dt` under gravity `g`; walls are fixed. `stable_dt` is the step
    /// the stability limits allow (`dt` is shorter when a step lands on an output time): the
    /// PPE's density term relaxes over it (see the module documentation). With a `skeleton`
    /// (soil around the water, [`seepage`]) the projection carries the drag and the soil's
    /// response, and `water.skeleton_velocity` holds the soil's velocity at every water particle
    /// after it.
    pub fn step(
        &mut self,
        water: &mut FluidSet<2>,
        walls: &WallSet<2>,
        g: &Vector2<f64>,
        (dt, stable_dt): (f64, f64),
        skeleton: Option<&seepage::Skeleton>,
    ) -> Result<(), FluidError> {
        let mut clock = StepClock::start();
        // 1. neighbours, pair kernels and geometry at x^n
        let mut hood =
            Neighbourhood::new(water, walls, &self.kernel, self.spacing, self.rest_density);
        clock.neighbours_done = Instant::now();

        // 2. density, free surface, position-based density constraint
        self.set_density(&mut water.density, &hood.geometry, &water.porosity);
        let marks = self.mark_free_surface(
            &hood,
            (&water.density, &water.porosity),
            &mut water.free_surface,
            g,
        );
        let correction_started = Instant::now();
        self.correct_density(water, walls, &mut hood, &marks.interior);
        clock.density_correction = correction_started.elapsed().as_secs_f64();
        let pushed_back = walls::takes_push_back(
            &hood.geometry,
            &marks.near_surface,
            &water.porosity,
            self.spacing,
        );
        self.record_density_error(&marks, &water.density);
        let response = seepage::responses(&water.porosity, skeleton, self.rest_density, dt);
        let skeleton_velocity = skeleton.map(|s| &s.velocity[..]);
        let step = StepData {
            walls,
            hood,
            nodes: marks.nodes,
            near_surface: marks.near_surface,
            volume_term: marks.interior,
            pushed_back,
            response,
            skeleton_velocity,
            g: *g,
            dt,
        };

        // 3. predictor; 4. pressure Poisson equation
        let prediction = self.predict(&step, water);
        let system = self.assemble(&step, water, &prediction.v_star, stable_dt, &mut clock)?;
        let node_pressure = self.solve(&system, &step.nodes, &water.pressure, &mut clock)?;
        clock.solve_done = Instant::now();

        // 5.–7. corrector, positions, shifting, backstop; the wall pressure for output
        self.correct(&step, water, &prediction, &node_pressure);
        walls::adami_pressure(
            &mut self.wall_pressure,
            walls,
            &step.hood,
            &node_pressure,
            self.rest_density,
            g,
        );
        water
            .pressure
            .copy_from_slice(&node_pressure[..step.hood.n_water]);
        clock.record(&mut self.timers);
        Ok(())
    }

    /// V = dx², the volume of a particle.
    fn volume(&self) -> f64 {
        self.spacing * self.spacing
    }

    /// The pair weight of the volume form ([`shao_lo2003_ppe`]) between water particle i and
    /// water node j, w_ij = V_i V_j 2 c_ij with c_ij the harmonic mean of the mobilities over
    /// Δt ([`seepage`]): 2 V²/ρ0 in free water.
    fn pair_weight(step: &StepData, i: usize, j: usize) -> f64 {
        let (v, r) = (&step.hood.volume, &step.response);
        v[i] * v[j] * 2.0 * seepage::harmonic_mean(r[i].mobility, r[j].mobility)
    }

    /// Phase 2: the free surface and the roles of the nodes ([`free_surface`]): a water particle
    /// is on the surface by its position divergence, by an empty scan region on its open side or
    /// by its density (free water: the kernel sum; pore water: the volume fractions, `density`
    /// from [`Self::set_density`], see [`seepage`]); lone unknowns are pinned and every connected
    /// body of water is anchored. Sets the water's free-surface flags `on_surface`.
    fn mark_free_surface(
        &self,
        hood: &Neighbourhood,
        (density, porosity): (&[f64], &[f64]),
        on_surface: &mut [bool],
        g: &Vector2<f64>,
    ) -> SurfaceMarks {
        let (geometry, nw) = (&hood.geometry, hood.n_water);
        let threshold = self.options.free_surface_threshold;
        let ratio = self.options.free_surface_density_ratio;
        let sparse_sum = ratio * self.lattice_sum;
        let by_divergence: Vec<bool> = geometry.iter().map(|g| g.div_r < threshold).collect();
        let by_density = |n: usize| {
            if porosity[n] < 1.0 {
                density[n] < ratio * self.rest_density
            } else {
                geometry[n].kernel_sum < sparse_sum
            }
        };
        let by_scan = |n: usize| {
            geometry[n].div_r < free_surface::SCAN_BAND_TOP
                && geometry[n]
                    .grad_c_plain
                    .try_normalize(0.0)
                    .is_some_and(|c| {
                        let open_side = -c;
                        let offsets = hood.row(n).map(|(_, pk)| -pk.x_ij);
                        free_surface::scan_region_is_empty(&open_side, self.kernel.h, offsets)
                    })
        };
        let mut density_only = 0;
        let mut nodes: Vec<Node> = (0..hood.nodes_x.len())
            .map(|n| {
                if n >= nw {
                    Node::Excluded
                } else if by_divergence[n] || by_scan(n) {
                    Node::Fixed(0.0)
                } else if by_density(n) {
                    density_only += 1;
                    Node::Fixed(0.0)
                } else {
                    Node::Unknown
                }
            })
            .collect();
        free_surface::pin_lone_unknowns(&mut nodes, &hood.nl, |n| n < nw);
        let up = -g.try_normalize(0.0).unwrap_or(Vector2::new(0.0, -1.0));
        let height = |n: usize| hood.nodes_x[n].dot(&up);
        free_surface::anchor_components(&mut nodes, &hood.nl, height, |n| n < nw);
        for (i, fs) in on_surface.iter_mut().enumerate() {
            *fs = matches!(nodes[i], Node::Fixed(_));
        }
        // one sweep over the water neighbours for the band and the interior
        let on_surface = &*on_surface;
        let (near_surface, interior): (Vec<bool>, Vec<bool>) = (0..nw)
            .into_par_iter()
            .map(|i| {
                let (mut near, mut inside) = (on_surface[i], !by_divergence[i]);
                for (j, _) in hood.row(i).filter(|&(j, _)| j < nw) {
                    near |= on_surface[j];
                    inside &= !by_divergence[j];
                }
                (near, inside)
            })
            .unzip();
        SurfaceMarks {
            nodes,
            near_surface,
            interior,
            density_only,
        }
    }

    /// Phase 2, optional: the position-based density constraint on the free water's `interior`
    /// (the band holds a one-sided constraint; pore water is held), then the pairs and the geometry again at the corrected positions
    /// (the free surface stays as marked).
    fn correct_density(
        &mut self,
        water: &mut FluidSet<2>,
        walls: &WallSet<2>,
        hood: &mut Neighbourhood,
        interior: &[bool],
    ) {
        if self.options.density_correction_iterations == 0 {
            return;
        }
        // pore water (n < 1) is held by the projection alone, and not moved: a move without
        // velocity would carry it through the grains (the constraint counts particles, not
        // volume fractions)
        let porosity = &water.porosity;
        let report = density_correction::correct(
            &mut water.position,
            walls,
            &hood.nl,
            interior,
            &self.kernel,
            self.lattice_sum,
            self.spacing,
            self.options.density_correction_iterations,
            self.options.density_correction_tolerance,
            &|i| porosity[i] < 1.0,
        );
        self.correction.gauss_newton_steps += u64::from(report.steps);
        self.correction.cg_iterations += report.cg_iterations;
        self.correction.max_error_before =
            self.correction.max_error_before.max(report.error_before);
        if report.steps > 0 {
            hood.water_moved(&water.position, walls, &self.kernel, self.spacing);
            self.set_density(&mut water.density, &hood.geometry, &water.porosity);
        }
    }

    /// The interior density error of the step ([`density_error`]): no particle within 2h on the
    /// surface by ∇·r alone.
    fn record_density_error(&mut self, marks: &SurfaceMarks, density: &[f64]) {
        let rho0 = self.rest_density;
        let errors = (density.iter().zip(&marks.interior))
            .filter(|(_, &inside)| inside)
            .map(|(rho, _)| (rho / rho0 - 1.0).abs());
        self.density_error
            .record(errors, marks.density_only, density.len());
    }

    /// Phase 3, the predictor: v* = v^n + Δt (g + ν ∇²v^n) with the Morris et al. (1997)
    /// laminar viscosity (no shear from a free-slip wall), then wall contact
    /// ([`walls::CONTACT_LAYER`]).
    fn predict(&self, step: &StepData, water: &FluidSet<2>) -> Prediction {
        let (nw, walls, dt, g) = (step.hood.n_water, step.walls, step.dt, &step.g);
        let (dx, nu) = (self.spacing, self.viscosity);
        let (v_star, explicit_accel) = (0..nw)
            .into_par_iter()
            .map(|i| {
                let x_i = &step.hood.nodes_x[i];
                let mut lap = Vector2::zeros();
                if nu > 0.0 {
                    for (j, pk) in step.hood.row(i) {
                        let v_ij = if j < nw {
                            water.velocity[i] - water.velocity[j]
                        } else {
                            let b = j - nw;
                            if walls.slip[b] == Slip::FreeSlip {
                                continue;
                            }
                            boundary::relative_velocity(walls, b, x_i, &water.velocity[i], dx)
                        };
                        lap += v_ij * (step.hood.volume[j] * 2.0 * pk.f);
                    }
                }
                let a = g + lap * nu;
                let mut v = water.velocity[i] + a * dt;
                for b in step.hood.wall_neighbours(i) {
                    walls::keep_off_wall(&mut v, walls, b, x_i, dx, dt);
                }
                (v, a.norm())
            })
            .unzip();
        Prediction {
            v_star,
            explicit_accel,
        }
    }

    /// The right-hand side of every row before the fixed columns move over: −V_i s_i,
    /// s_i = D_i/Δt (+ the density term of the `blend` or `density_invariance` source), D_i the
    /// divergence of J̃* ([`Self::difference_divergence`]; where the support holds both free and
    /// pore water [`Self::adjoint_divergence`]), less the hydrostatic part of the pair terms
    /// Σ_j w_ij F_ij ρ0 g·x_ij over the water neighbours (the equation is written for p − ρ0 g·x,
    /// see [`seepage`]; wall pairs then drop out with the mirror).
    fn row_sources(
        &self,
        step: &StepData,
        density: &[f64],
        v_star: &[Vector2<f64>],
        stable_dt: f64,
    ) -> Vec<f64> {
        let gamma = match self.options.ppe_source {
            PpeSource::VelocityDivergence => 0.0,
            PpeSource::DensityInvariance => 1.0,
            PpeSource::Blend => self.options.blend_weight,
        };
        let (nw, dt, g) = (step.hood.n_water, step.dt, &step.g);
        let (rho0, vol) = (self.rest_density, &step.hood.volume);
        let relaxation_dt = stable_dt.max(dt);
        // J̃*_j = J*_j − M_j ρ0 g = (M_j/Δt) u_j; walls are at rest (u = 0)
        let flux: Vec<Vector2<f64>> = (0..nw)
            .map(|j| {
                let r = &step.response[j];
                v_star[j] * r.flux_w + step.skeleton_velocity(j) * r.flux_s
                    - g * (r.mobility * dt * rho0)
            })
            .collect();
        (0..step.nodes.len())
            .into_par_iter()
            .map(|i| {
                if step.nodes[i] != Node::Unknown {
                    return 0.0;
                }
                let mut hydrostatic = 0.0;
                for (j, pk) in step.hood.row(i).filter(|&(j, _)| j < nw) {
                    hydrostatic += Self::pair_weight(step, i, j) * pk.f * rho0 * g.dot(&pk.x_ij);
                }
                let div = if Self::straddles_soil_face(step, i) {
                    Self::adjoint_divergence(step, &flux, i)
                } else {
                    Self::difference_divergence(step, &flux, i)
                };
                let mut s = div / dt;
                if gamma > 0.0 && step.volume_term[i] {
                    // in soil weighted by n_i/(1 + β_i) = ρ0 M_i/Δt, so that a volume error
                    // asks for the pressure it would in free water (see `seepage`)
                    let relaxation = gamma * rho0 * step.response[i].mobility;
                    s += relaxation * (rho0 - density[i]) / (rho0 * dt * relaxation_dt);
                }
                -vol[i] * s - hydrostatic
            })
            .collect()
    }

    /// Whether water particle i's support holds both free water and pore water: free water
    /// beside pore water, or pore water beside free water (never in a scene without a
    /// skeleton).
    fn straddles_soil_face(step: &StepData, i: usize) -> bool {
        let nw = step.hood.n_water;
        let free = step.response[i].is_free();
        step.skeleton_velocity.is_some()
            && (step.hood.row(i)).any(|(j, _)| j < nw && step.response[j].is_free() != free)
    }

    /// D_i = Σ_j V_j (c_ij u_j − J̃*_i)·∇_i W_ij over water and wall neighbours (walls at rest,
    /// u = 0), with c = M/Δt the mobility, J̃*_j = c_j u_j and c_ij the pair's (see
    /// [`seepage`]): the difference form, ∇·v*_i in free water.
    fn difference_divergence(step: &StepData, flux: &[Vector2<f64>], i: usize) -> f64 {
        let (nw, vol, r) = (step.hood.n_water, &step.hood.volume, &step.response);
        let mut div = 0.0;
        for (j, pk) in step.hood.row(i) {
            let flux_j = if j < nw {
                flux[j] / r[j].mobility * seepage::harmonic_mean(r[i].mobility, r[j].mobility)
            } else {
                Vector2::zeros()
            };
            div += vol[j] * (flux_j - flux[i]).dot(&pk.grad);
        }
        div
    }

    /// D_i = Σ_water V_j c_ij (L_iᵀ u_i + L_jᵀ u_j)·∇_i W_ij, u = J̃*/c (c = M/Δt, c_ij the
    /// pair's), L the kernel-gradient correction: the divergence adjoint to the velocity
    /// correction's flux c_i ∇π_i = L_i Σ_water V_j c_ij (π_j − π_i) ∇_i W_ij (π = p − ρ0 g·x,
    /// the pair difference of [`Self::pair_difference`]; a wall's mirror adds nothing).
    /// Swapping i and j in the double sum gives Σ_i V_i u_i·(c ∇π)_i = −Σ_i V_i π_i D_i(u). Not
    /// an exact projection (only some rows take it, the matrix is the Shao–Lo Laplacian, and the
    /// walls' push-back and [`Self::gradient_over_water`] are outside the identity), and unlike
    /// the difference form not zero for a uniform flux where the support is cut (free surface,
    /// walls, a soil face). Taken where the support holds both free and pore water (see
    /// [`seepage`]).
    fn adjoint_divergence(step: &StepData, flux: &[Vector2<f64>], i: usize) -> f64 {
        let (nw, vol, r) = (step.hood.n_water, &step.hood.volume, &step.response);
        let geo = &step.hood.geometry;
        let corrected = |j: usize| geo[j].correction.transpose() * (flux[j] / r[j].mobility);
        let a_i = corrected(i);
        let mut div = 0.0;
        for (j, pk) in step.hood.row(i).filter(|&(j, _)| j < nw) {
            let m_ij = seepage::harmonic_mean(r[i].mobility, r[j].mobility);
            div += vol[j] * m_ij * (a_i + corrected(j)).dot(&pk.grad);
        }
        div
    }

    /// Phase 4, the pressure system: the row sources, the Shao–Lo matrix of the water's
    /// unknowns (in the cell grid's order) and the walls' push-back on its diagonal.
    fn assemble(
        &self,
        step: &StepData,
        water: &FluidSet<2>,
        v_star: &[Vector2<f64>],
        stable_dt: f64,
        clock: &mut StepClock,
    ) -> Result<PpeSystem, FluidError> {
        let row_source = self.row_sources(step, &water.density, v_star, stable_dt);
        clock.predict_done = Instant::now();
        let pairs = &step.hood.pairs;
        let mut system = shao_lo2003_ppe::assemble_with(
            step.hood.grid.points_in_cell_order(),
            &step.hood.nl,
            &step.nodes,
            &row_source,
            |p, i, j| Self::pair_weight(step, i, j) * pairs[p].f,
        )
        .map_err(FluidError::Solver)?;
        walls::add_push_back_diagonal(
            &mut system,
            &step.pushed_back,
            &water.pressure,
            &step.hood.geometry,
            &step.hood.volume,
            |i| step.response[i].mobility,
        );
        Ok(system)
    }

    /// Phase 4, the solve: CG preconditioned as the options say (warm-started from the last
    /// pressure) or the direct solver; counts the solve in `stats`. Returns every node's
    /// pressure (water, then walls at 0).
    fn solve(
        &mut self,
        system: &PpeSystem,
        nodes: &[Node],
        water_pressure: &[f64],
        clock: &mut StepClock,
    ) -> Result<Vec<f64>, FluidError> {
        let mut node_pressure: Vec<f64> = water_pressure
            .iter()
            .chain(&self.wall_pressure)
            .copied()
            .collect();
        let mut x = if self.options.warm_start {
            system.gather(&node_pressure)
        } else {
            vec![0.0; system.matrix.n()]
        };
        let cg = CgOptions {
            rel_tol: self.options.cg_tolerance,
            max_iter: self.options.cg_max_iterations,
        };
        clock.solve_started = Instant::now();
        if system.matrix.n() > 0 {
            let (iterations, residual, converged) = match self.options.preconditioner {
                PpeSolver::Direct => {
                    clock.solve_started = Instant::now();
                    x = cholesky_solve(&system.matrix, &system.rhs).map_err(FluidError::Solver)?;
                    (0, 0.0, true)
                }
                kind => {
                    let pc = self.preconditioner(kind, &system.matrix)?;
                    clock.solve_started = Instant::now();
                    let rep = self
                        .workspace
                        .solve(&system.matrix, &system.rhs, &mut x, &pc, &cg);
                    if let Preconditioner::Ic0(ic) = pc {
                        self.ic0 = Some(ic);
                    }
                    (rep.iterations as u64, rep.relative_residual, rep.converged)
                }
            };
            self.stats
                .record(iterations, residual, converged, system.matrix.n());
        }
        system.scatter(nodes, &x, &mut node_pressure);
        Ok(node_pressure)
    }

    /// The CG preconditioner of `kind`: the diagonal, or IC(0)/MIC(0), refactored in the last
    /// step's factor when there is one (the factor is put back after the solve).
    fn preconditioner(
        &mut self,
        kind: PpeSolver,
        matrix: &CsrMatrix,
    ) -> Result<Preconditioner, FluidError> {
        if kind == PpeSolver::Jacobi {
            return Preconditioner::jacobi(matrix).map_err(FluidError::Solver);
        }
        let tau = if kind == PpeSolver::Mic0 {
            MIC0_RELAXATION
        } else {
            0.0
        };
        let ic = match self.ic0.take() {
            Some(mut ic) => {
                ic.refactor(matrix).map_err(FluidError::Solver)?;
                ic
            }
            _ => Ic0::factor_modified(matrix, tau).map_err(FluidError::Solver)?,
        };
        Ok(Preconditioner::Ic0(ic))
    }

    /// Phases 5–7: v^{n+1} = v* − Δt ∇p/ρ0 (with the drag and the skeleton, [`seepage`]),
    /// x^{n+1} = x^n + Δt v^{n+1}, shifting and the no-penetration backstop; sets the water's
    /// positions, velocities and skeleton velocities, `max_acceleration` and
    /// `wall_guard_hits`.
    fn correct(
        &mut self,
        step: &StepData,
        water: &mut FluidSet<2>,
        prediction: &Prediction,
        node_pressure: &[f64],
    ) {
        let dt = step.dt;
        let this = &*self;
        type Updated = (Vector2<f64>, Vector2<f64>, Vector2<f64>, f64, bool);
        let updated: Vec<Updated> = (0..step.hood.n_water)
            .into_par_iter()
            .map(|i| {
                let grad_p = this.pressure_gradient(step, node_pressure, i);
                let (r, v_s) = (&step.response[i], step.skeleton_velocity(i));
                let v_star = &prediction.v_star[i];
                let mut v = v_star * r.water_w + v_s * r.water_s - grad_p * r.water_p;
                let solid = v_star * r.solid_w + v_s * r.solid_s - grad_p * r.solid_p;
                // the explicit (body force and viscous) acceleration; the pressure is implicit
                // and the wall contact a kinematic constraint (see [`walls`])
                let accel = prediction.explicit_accel[i];
                let mut x = step.hood.nodes_x[i] + v * dt;
                if this.options.shifting {
                    x += this.shift(step, i, &v);
                }
                let hit = walls::backstop(&mut x, &mut v, step.walls, step.hood.wall_neighbours(i));
                (x, v, solid, accel, hit)
            })
            .collect();
        let mut amax: f64 = 0.0;
        water.skeleton_velocity.clear();
        for (i, (x, v, solid, accel, hit)) in updated.into_iter().enumerate() {
            amax = amax.max(accel);
            water.position[i] = x;
            water.velocity[i] = v;
            if step.skeleton_velocity.is_some() {
                water.skeleton_velocity.push(solid);
            }
            self.wall_guard_hits += u64::from(hit);
        }
        self.max_acceleration = amax;
    }

    /// The pressure difference p_j − p_i of water neighbour j as particle i's velocity
    /// correction takes it: where the pair's mobility M_ij (the harmonic mean, as in the
    /// pressure equation) differs from M_i, the part beyond hydrostatic is weighted by
    /// M_ij/M_i, (M_ij/M_i)[(p_j − p_i) + ρ0 g·x_ij] − ρ0 g·x_ij, so that the correction's flux
    /// M_i ∇p is the one the pressure equation's pair terms assumed (the multi-phase form of
    /// Hu & Adams 2007, J. Comput. Phys. 227:264, there with the pair's density). Free water
    /// beside fine soil then does not feel the steep pore pressure a kernel width into the
    /// soil as its own gradient.
    fn pair_difference(
        &self,
        step: &StepData,
        p: &[f64],
        i: usize,
        j: usize,
        pk: &PairKernel,
    ) -> f64 {
        let (m_i, m_j) = (step.response[i].mobility, step.response[j].mobility);
        let difference = p[j] - p[i];
        if m_i == m_j {
            return difference;
        }
        let hydrostatic = pk.x_ij.dot(&step.g) * self.rest_density;
        (difference + hydrostatic) * (seepage::harmonic_mean(m_i, m_j) / m_i) - hydrostatic
    }

    /// ∇p_i = L_i Σ_j V_j (p_j − p_i) ∇_i W_ij (the difference form with the Bonet & Lok
    /// correction, each water pair's difference as [`Self::pair_difference`] gives it; a wall
    /// neighbour's p_j is the hydrostatic mirror of p_i), plus the walls' push-back 2 p_i ∇C_i
    /// where particle i takes it.
    fn pressure_gradient(&self, step: &StepData, node_pressure: &[f64], i: usize) -> Vector2<f64> {
        let (nw, vol, rho0) = (step.hood.n_water, &step.hood.volume, self.rest_density);
        let geo = &step.hood.geometry[i];
        let mut grad_p = Vector2::zeros();
        let p_i = node_pressure[i];
        for (j, pk) in step.hood.row(i) {
            let difference = if j < nw {
                self.pair_difference(step, node_pressure, i, j, pk)
            } else {
                // the wall as the hydrostatic mirror of particle i (Neumann condition)
                walls::hydrostatic_mirror(p_i, rho0, &step.g, &pk.x_ij) - p_i
            };
            grad_p += pk.grad * (vol[j] * difference);
        }
        let mut grad_p = geo.correction * grad_p;
        let in_soil = !step.response[i].is_free();
        if in_soil && geo.wall_face.is_finite() {
            if let Some(along) = self.gradient_over_water(step, node_pressure, i) {
                // the wall's normal component from the mirror, the rest from the water
                let x_i = &step.hood.nodes_x[i];
                let nearest = step.hood.wall_neighbours(i).min_by(|&a, &b| {
                    let d = |w: usize| step.walls.distance_in_front(w, x_i);
                    d(a).total_cmp(&d(b))
                });
                if let Some(b) = nearest {
                    let n = step.walls.normal[b];
                    grad_p = n * n.dot(&grad_p) + (along - n * n.dot(&along));
                }
            }
        }
        if step.pushed_back[i] && p_i > 0.0 {
            grad_p += walls::push_back(&geo.grad_c_plain, p_i);
        }
        grad_p
    }

    /// ∇p_i from the water neighbours alone, with their own kernel-gradient correction (exact
    /// for a linear field on the truncated support where the mobility is uniform; the pair
    /// differences as [`Self::pair_difference`] gives them), for pore water beside a wall: the wall's
    /// hydrostatic mirror also imposes the hydrostatic gradient along the wall, which seepage
    /// does not follow (measured: the Terzaghi column's initial excess pore pressure 1.06 Δσ
    /// with the mirror, 1.00 without). `None` where that correction is near singular
    /// ([`kernel::corrected_inverse`]).
    fn gradient_over_water(
        &self,
        step: &StepData,
        node_pressure: &[f64],
        i: usize,
    ) -> Option<Vector2<f64>> {
        let (nw, vol) = (step.hood.n_water, &step.hood.volume);
        let (mut sum, mut m) = (Vector2::zeros(), Matrix2::zeros());
        for (j, pk) in step.hood.row(i).filter(|&(j, _)| j < nw) {
            sum += pk.grad * (vol[j] * self.pair_difference(step, node_pressure, i, j, pk));
            m -= pk.x_ij * pk.grad.transpose() * vol[j];
        }
        Some(kernel::corrected_inverse(&m)? * sum)
    }

    /// The Lind et al. (2012) shift of water particle i moving at `v` ([`lind2012_shifting`]),
    /// from ∇C at x^n, tangential in the free-surface band and never into a wall face the
    /// particle is close to ([`walls::SHIFT_WALL_LAYER`]).
    fn shift(&self, step: &StepData, i: usize, v: &Vector2<f64>) -> Vector2<f64> {
        let (geo, dx) = (&step.hood.geometry[i], self.spacing);
        let d = self.options.shifting_coefficient * self.kernel.h * v.norm() * step.dt;
        let surface_gradient = step.near_surface[i].then_some(&geo.grad_c_plain);
        let mut dr = lind2012_shifting::shift(&geo.grad_c, surface_gradient, d, dx);
        walls::keep_shift_off_walls(
            &mut dr,
            step.walls,
            step.hood.wall_neighbours(i),
            &step.hood.nodes_x[i],
            geo.wall_face,
            dx,
        );
        dr
    }
}
