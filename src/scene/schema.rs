//! The case-file schema (TOML), deserialised with serde. Every table refuses unknown keys.
//! Units are SI throughout (m, s, kg, Pa); angles are in degrees. The README's case-file
//! reference documents each key; `validate.rs` checks ranges.

use crate::kernel::KernelKind;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Free text shown in outputs.
    #[serde(default)]
    pub title: String,
    pub time: TimeSection,
    #[serde(default)]
    pub physics: PhysicsSection,
    pub numerics: NumericsSection,
    #[serde(default)]
    pub initial_stress: InitialStress,
    #[serde(default)]
    pub material: Vec<MaterialSpec>,
    #[serde(default)]
    pub soil: Vec<BodySpec>,
    /// Water bodies (`[[water]]`), filled on the lattice after the soil bodies.
    #[serde(default)]
    pub water: Vec<WaterBodySpec>,
    /// The water's material (`[water_material]`; TOML cannot hold both a table `[water]` and the
    /// array of tables `[[water]]`, hence the separate name).
    #[serde(default)]
    pub water_material: WaterMaterial,
    #[serde(default)]
    pub wall: Vec<WallSpec>,
    #[serde(default)]
    pub probe: Vec<ProbeSpec>,
    /// Loads on the soil (`[[load]]`).
    #[serde(default)]
    pub load: Vec<LoadSpec>,
}

/// A load on the soil, applied from the start of the run.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LoadSpec {
    /// A uniform pressure (Pa, pushing down) on the soil's surface between `x_min` and `x_max`:
    /// the topmost soil particle of each lattice column there carries the force p dx (per
    /// metre of thickness), which follows it as it moves.
    Surface {
        pressure: f64,
        x_min: f64,
        x_max: f64,
    },
}

/// The largest Courant number a case may ask for.
pub const MAX_CFL: f64 = 0.4;

/// The largest Courant number with `time.allow_unstable_cfl`.
pub const MAX_UNSTABLE_CFL: f64 = 10.0;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// Simulated end time (s).
    pub end: f64,
    /// Interval between output frames (s).
    pub output_interval: f64,
    /// Courant number for the time step (0.2 by default, at most [`MAX_CFL`]).
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Lets `cfl` go past [`MAX_CFL`], up to [`MAX_UNSTABLE_CFL`]: for testing that an unstable
    /// run is caught (exit 3), never for results.
    #[serde(default)]
    pub allow_unstable_cfl: bool,
    /// Interval between probe samples (s); default a tenth of the output interval. A probe is
    /// sampled at the first step end at or after each multiple (steps are not shortened for it).
    #[serde(default)]
    pub probe_interval: Option<f64>,
    /// Stop after this many steps (a safety net; none by default).
    #[serde(default)]
    pub max_steps: Option<u64>,
}

fn default_cfl() -> f64 {
    0.2
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSection {
    /// Gravitational acceleration (m/s²), [gx, gy].
    #[serde(default = "default_gravity")]
    pub gravity: Vec<f64>,
    /// Height (m, measured against gravity) of the still water level that the soil's
    /// `excess_pore_pressure` is measured from; when left out, the centre of the initial water's
    /// highest particle (the free surface, where the pressure solve puts p = 0).
    #[serde(default)]
    pub hydrostatic_level: Option<f64>,
}

impl Default for PhysicsSection {
    fn default() -> Self {
        PhysicsSection {
            gravity: default_gravity(),
            hydrostatic_level: None,
        }
    }
}

fn default_gravity() -> Vec<f64> {
    vec![0.0, -9.81]
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsSection {
    /// Particle spacing dx (m): soil and walls are laid on the square lattice of this spacing.
    pub spacing: f64,
    #[serde(default = "default_kernel")]
    pub kernel: KernelKind,
    /// Smoothing length over spacing; default 1.2 (cubic spline) or 1.5 (Wendland C2).
    #[serde(default)]
    pub h_over_dx: Option<f64>,
    #[serde(default)]
    pub artificial_viscosity: ArtificialViscosity,
    #[serde(default)]
    pub artificial_stress: ArtificialStress,
    /// Incompressible SPH options of the water phase (`[numerics.fluid]`).
    #[serde(default)]
    pub fluid: FluidNumerics,
}

/// Water: a Newtonian incompressible fluid.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WaterMaterial {
    /// Rest density ρ0 (kg/m³).
    #[serde(default = "default_water_density")]
    pub density: f64,
    /// Kinematic viscosity ν (m²/s).
    #[serde(default = "default_water_viscosity")]
    pub kinematic_viscosity: f64,
}

impl Default for WaterMaterial {
    fn default() -> Self {
        WaterMaterial {
            density: default_water_density(),
            kinematic_viscosity: default_water_viscosity(),
        }
    }
}

fn default_water_density() -> f64 {
    1000.0
}
fn default_water_viscosity() -> f64 {
    1e-6
}

/// The right-hand side of the pressure Poisson equation ∇·(∇p/ρ) = s (see `fluid::shao_lo2003_ppe`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PpeSource {
    /// s = ∇·v*/Δt (Cummins & Rudman 1999; Lind et al. 2012).
    #[default]
    VelocityDivergence,
    /// Shao & Lo (2003)'s s = (ρ0 − ρ*)/(ρ0 Δt²), ρ* the density after the predictor, taken to
    /// first order: ρ* ≈ ρ^n − Δt ρ0 ∇·v*, so s = ∇·v*/Δt + (ρ0 − ρ^n)/(ρ0 Δt Δt_s) with ρ^n
    /// kernel-summed at the step's positions (after the density constraint, if on; the `blend`
    /// source at γ = 1; Δt_s as there); the density term in the interior only, as there.
    DensityInvariance,
    /// s = ∇·v*/Δt + γ (ρ0 − ρ^n)/(ρ0 Δt Δt_s), γ = `blend_weight`, Δt_s the stable step (Δt
    /// except on a step shortened to land on an output time), the density term in the interior
    /// only (no particle within 2h on the free surface; see `fluid`).
    Blend,
}

/// Which solver the pressure Poisson equation uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PpeSolver {
    /// Conjugate gradients preconditioned by incomplete Cholesky IC(0).
    #[default]
    Ic0,
    /// Conjugate gradients preconditioned by modified incomplete Cholesky MIC(0), relaxation
    /// `crate::linsolve::MIC0_RELAXATION` (row sums kept; fewer iterations on Poisson matrices).
    Mic0,
    /// Conjugate gradients preconditioned by the diagonal.
    Jacobi,
    /// faer's sparse Cholesky factorisation (exact; slow, for checks).
    Direct,
}

/// Options of the incompressible SPH water phase.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidNumerics {
    #[serde(default)]
    pub ppe_source: PpeSource,
    /// γ of the `blend` source term (0 = velocity divergence, 1 = density invariance).
    #[serde(default = "default_blend_weight")]
    pub blend_weight: f64,
    /// A water particle is on the free surface when its position divergence ∇·r (2 inside the
    /// fluid in 2D) is below this value (Lee et al. 2008; Lind et al. 2012).
    #[serde(default = "default_free_surface_threshold")]
    pub free_surface_threshold: f64,
    /// A water particle is also on the free surface when its kernel-summed density (water and
    /// wall neighbours; in soil the volume fractions of water and grains) is below this
    /// fraction of ρ0: a film one or two particles thick on a
    /// wall, whose support the walls fill, reads ∇·r near 2 (0 turns the test off).
    #[serde(default = "default_free_surface_density_ratio")]
    pub free_surface_density_ratio: f64,
    /// CG stops when ‖b − A p‖ ≤ tolerance ‖b‖.
    #[serde(default = "default_cg_tolerance")]
    pub cg_tolerance: f64,
    #[serde(default = "default_cg_max_iterations")]
    pub cg_max_iterations: usize,
    #[serde(default)]
    pub preconditioner: PpeSolver,
    /// Start CG from the previous step's pressure.
    #[serde(default = "default_true")]
    pub warm_start: bool,
    /// Particle shifting (Lind et al. 2012) after every step.
    #[serde(default = "default_true")]
    pub shifting: bool,
    /// A of the shifting coefficient D = A h |v| Δt (Skillen et al. 2013).
    #[serde(default = "default_shifting_coefficient")]
    pub shifting_coefficient: f64,
    /// Most Gauss–Newton iterations of the position-based density constraint per step
    /// (0 turns it off).
    #[serde(default = "default_density_correction_iterations")]
    pub density_correction_iterations: u32,
    /// The correction stops when every interior |ρ/ρ0 − 1|, and every other particle's excess
    /// of density over ρ0, is below this.
    #[serde(default = "default_density_correction_tolerance")]
    pub density_correction_tolerance: f64,
}

impl Default for FluidNumerics {
    fn default() -> Self {
        FluidNumerics {
            ppe_source: PpeSource::default(),
            blend_weight: default_blend_weight(),
            free_surface_threshold: default_free_surface_threshold(),
            free_surface_density_ratio: default_free_surface_density_ratio(),
            cg_tolerance: default_cg_tolerance(),
            cg_max_iterations: default_cg_max_iterations(),
            preconditioner: PpeSolver::default(),
            warm_start: true,
            shifting: true,
            shifting_coefficient: default_shifting_coefficient(),
            density_correction_iterations: default_density_correction_iterations(),
            density_correction_tolerance: default_density_correction_tolerance(),
        }
    }
}

fn default_density_correction_iterations() -> u32 {
    2
}
fn default_density_correction_tolerance() -> f64 {
    0.005
}
fn default_blend_weight() -> f64 {
    0.1
}
fn default_free_surface_threshold() -> f64 {
    1.5
}
fn default_free_surface_density_ratio() -> f64 {
    0.95
}
fn default_cg_tolerance() -> f64 {
    1e-6
}
fn default_cg_max_iterations() -> usize {
    1000
}
fn default_true() -> bool {
    true
}
fn default_shifting_coefficient() -> f64 {
    2.0
}

fn default_kernel() -> KernelKind {
    KernelKind::CubicSpline
}

impl Default for InitialStress {
    fn default() -> Self {
        InitialStress::StressFree {}
    }
}

/// Monaghan's artificial viscosity Π_ij = (−α c̄ φ_ij + β φ_ij²)/ρ̄.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialViscosity {
    #[serde(default = "default_av_alpha")]
    pub alpha: f64,
    #[serde(default = "default_av_beta")]
    pub beta: f64,
}

impl Default for ArtificialViscosity {
    fn default() -> Self {
        ArtificialViscosity {
            alpha: default_av_alpha(),
            beta: default_av_beta(),
        }
    }
}

fn default_av_alpha() -> f64 {
    0.1
}
fn default_av_beta() -> f64 {
    0.1
}

/// Monaghan (2000) / Gray et al. (2001) artificial stress against tensile instability.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialStress {
    #[serde(default = "default_as_epsilon")]
    pub epsilon: f64,
    /// Exponent n of f_ij = W(r)/W(dx); default W(0)/W(dx) (2.55 for the cubic spline at 1.2 dx).
    #[serde(default)]
    pub n: Option<f64>,
}

impl Default for ArtificialStress {
    fn default() -> Self {
        ArtificialStress {
            epsilon: default_as_epsilon(),
            n: None,
        }
    }
}

fn default_as_epsilon() -> f64 {
    0.5
}

/// How the soil's stress starts.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InitialStress {
    /// Zero stress, full gravity at once (the thesis's start). (A struct variant, so that
    /// stray keys are refused like everywhere else.)
    StressFree {},
    /// Gravity raised linearly over `ramp_time`, then held for `settle_time`, with velocity
    /// damping `damping` (1/s); the soil then starts the run at rest. Defaults follow the
    /// fundamental shear period of the soil body.
    GravityRamp {
        #[serde(default)]
        ramp_time: Option<f64>,
        #[serde(default)]
        settle_time: Option<f64>,
        #[serde(default)]
        damping: Option<f64>,
    },
    /// σ_yy = −Σ ρ g dz above each particle, σ_xx = σ_zz = K0 σ_yy; K0 default 1 − sin φ (Jaky).
    Geostatic {
        #[serde(default)]
        k0: Option<f64>,
    },
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum MaterialSpec {
    /// Elasto-plastic Drucker–Prager soil (Bui et al. 2008).
    DruckerPrager {
        name: String,
        /// Bulk density ρ (kg/m³) of a dry material; a porous material leaves it out (its
        /// skeleton weighs (1 − n) ρs).
        #[serde(default)]
        density: Option<f64>,
        /// Porosity n, hydraulic conductivity k (m/s) and grain density ρs (kg/m³) of a porous
        /// material ([`Pores`]); all three or none.
        #[serde(default)]
        porosity: Option<f64>,
        #[serde(default)]
        hydraulic_conductivity: Option<f64>,
        #[serde(default)]
        grain_density: Option<f64>,
        youngs_modulus: f64,
        poisson_ratio: f64,
        cohesion: f64,
        /// Friction angle φ (degrees).
        friction_angle: f64,
        /// Dilatancy angle ψ (degrees), 0 by default.
        #[serde(default)]
        dilatancy_angle: f64,
        #[serde(default)]
        yield_match: YieldMatch,
    },
    /// Linear elastic solid (for verification).
    LinearElastic {
        name: String,
        #[serde(default)]
        density: Option<f64>,
        #[serde(default)]
        porosity: Option<f64>,
        #[serde(default)]
        hydraulic_conductivity: Option<f64>,
        #[serde(default)]
        grain_density: Option<f64>,
        youngs_modulus: f64,
        poisson_ratio: f64,
    },
}

/// How the Drucker–Prager constants α_φ, k_c are matched to Mohr–Coulomb's c, φ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum YieldMatch {
    /// α = tan φ / √(9 + 12 tan² φ), k = 3c / √(9 + 12 tan² φ) (plane strain, associated flow).
    #[default]
    Bui2008,
    /// α = sin φ / 3, k = c cos φ (exact plane-strain match for non-dilatant flow, ψ = 0).
    PlaneStrainPsi0,
}

impl MaterialSpec {
    pub fn name(&self) -> &str {
        match self {
            MaterialSpec::DruckerPrager { name, .. } | MaterialSpec::LinearElastic { name, .. } => {
                name
            }
        }
    }

    /// The density of the skeleton in the mixture (kg/m³): the bulk density of a dry material,
    /// (1 − n) ρs of a porous one (NaN when neither is given; the scene check refuses that).
    pub fn density(&self) -> f64 {
        match (self.given_density(), self.pores()) {
            (Some(rho), _) => rho,
            (None, Some(p)) => (1.0 - p.porosity) * p.grain_density,
            (None, None) => f64::NAN,
        }
    }

    /// The `density` key as given.
    pub fn given_density(&self) -> Option<f64> {
        match self {
            MaterialSpec::DruckerPrager { density, .. }
            | MaterialSpec::LinearElastic { density, .. } => *density,
        }
    }

    /// The pore keys as given: (porosity, hydraulic_conductivity, grain_density).
    pub fn pore_keys(&self) -> [Option<f64>; 3] {
        match self {
            MaterialSpec::DruckerPrager {
                porosity,
                hydraulic_conductivity,
                grain_density,
                ..
            }
            | MaterialSpec::LinearElastic {
                porosity,
                hydraulic_conductivity,
                grain_density,
                ..
            } => [*porosity, *hydraulic_conductivity, *grain_density],
        }
    }

    /// The pore constants when all three keys are given.
    pub fn pores(&self) -> Option<Pores> {
        match self.pore_keys() {
            [Some(porosity), Some(hydraulic_conductivity), Some(grain_density)] => Some(Pores {
                porosity,
                hydraulic_conductivity,
                grain_density,
            }),
            _ => None,
        }
    }
}

/// The pore constants of a porous material: porosity n, hydraulic conductivity k (m/s, Darcy's
/// q = −(k/γw)(∇p − ρw g)) and grain density ρs (kg/m³).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pores {
    pub porosity: f64,
    pub hydraulic_conductivity: f64,
    pub grain_density: f64,
}

/// A soil body: a shape filled with particles of one material. Lattice cells whose centres lie
/// strictly inside the shape are filled; a cell already claimed by an earlier body is skipped.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum BodySpec {
    Rectangle {
        material: String,
        min: [f64; 2],
        max: [f64; 2],
        /// Held in place (kinematically fixed, still giving porosity and drag) until this time
        /// (s); never held when left out.
        #[serde(default)]
        held_until: Option<f64>,
    },
    Polygon {
        material: String,
        vertices: Vec<[f64; 2]>,
        #[serde(default)]
        held_until: Option<f64>,
    },
}

impl BodySpec {
    pub fn material(&self) -> &str {
        match self {
            BodySpec::Rectangle { material, .. } | BodySpec::Polygon { material, .. } => material,
        }
    }

    /// Until when the body is held in place (s; 0 when it is never held).
    pub fn held_until(&self) -> f64 {
        match self {
            BodySpec::Rectangle { held_until, .. } | BodySpec::Polygon { held_until, .. } => {
                held_until.unwrap_or(0.0)
            }
        }
    }

    /// The body's outline as a polygon (counter-clockwise for rectangles).
    pub fn outline(&self) -> Vec<[f64; 2]> {
        match self {
            BodySpec::Rectangle { min, max, .. } => vec![
                [min[0], min[1]],
                [max[0], min[1]],
                [max[0], max[1]],
                [min[0], max[1]],
            ],
            BodySpec::Polygon { vertices, .. } => vertices.clone(),
        }
    }
}

/// A water body: a shape filled with water particles. Lattice cells already claimed by soil or
/// an earlier water body are skipped.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum WaterBodySpec {
    Rectangle {
        min: [f64; 2],
        max: [f64; 2],
    },
    Polygon {
        vertices: Vec<[f64; 2]>,
    },
    /// The initial phreatic surface: pore water in every cell of porous soil whose centre lies
    /// below the polyline `surface` (x strictly increasing, held level beyond its ends); no
    /// free water.
    Phreatic {
        surface: Vec<[f64; 2]>,
    },
}

impl WaterBodySpec {
    /// The body's outline as a polygon (counter-clockwise for rectangles); `None` for a
    /// phreatic surface, which saturates soil and has no outline of its own.
    pub fn outline(&self) -> Option<Vec<[f64; 2]>> {
        match self {
            WaterBodySpec::Rectangle { min, max } => Some(vec![
                [min[0], min[1]],
                [max[0], min[1]],
                [max[0], max[1]],
                [min[0], max[1]],
            ]),
            WaterBodySpec::Polygon { vertices } => Some(vertices.clone()),
            WaterBodySpec::Phreatic { .. } => None,
        }
    }
}

/// Boundary condition that wall particles impose on the soil's velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Slip {
    #[default]
    NoSlip,
    FreeSlip,
}

/// Fixed wall particles.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallSpec {
    /// A box filled on the lattice; `normal` is the unit axis direction from the box into the
    /// domain (its wall face is the box side facing that way).
    Box {
        min: [f64; 2],
        max: [f64; 2],
        normal: [f64; 2],
        #[serde(default)]
        slip: Slip,
        /// A sieve: it holds the soil and the water passes through it (the water does not see
        /// it, and water bodies fill its cells).
        #[serde(default)]
        sieve: bool,
    },
    /// `layers` rows of particles behind the segment from → to; the domain lies on the left of
    /// the direction from → to.
    Segment {
        from: [f64; 2],
        to: [f64; 2],
        layers: u32,
        #[serde(default)]
        slip: Slip,
    },
}

/// Time series written to `probes/<name>.csv`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ProbeSpec {
    /// The furthest extent of a particle set along `direction` (columns t,x). `set` defaults to
    /// water when the scene has water and no soil, to soil otherwise.
    Front {
        name: String,
        direction: [f64; 2],
        #[serde(default)]
        set: Option<ProbeSet>,
    },
    /// Water pressure at `point`, Shepard-normalised over water particles (columns t,p).
    PointPressure { name: String, point: [f64; 2] },
    /// Top of the water within x_min ≤ x ≤ x_max: the highest particle centre with at least 3
    /// neighbours within 1.5 spacings, plus half a spacing (columns t,h; h is the y coordinate).
    ColumnHeight {
        name: String,
        x_min: f64,
        x_max: f64,
    },
    /// The water's discharge through the segment from → to (m²/s per unit thickness, columns
    /// t,q): Q = L × the mean of q·n over the water particles within h of the segment, with
    /// q = n (v_w − v_s) the Darcy flux, n the unit normal on the left of from → to and L the
    /// segment's length (at least 2h).
    Discharge {
        name: String,
        from: [f64; 2],
        to: [f64; 2],
    },
    /// A point field, Shepard-interpolated over soil particles at `point` (columns t,<field>).
    FieldAt {
        name: String,
        field: SoilField,
        point: [f64; 2],
    },
}

/// A scalar point field of the soil set, by the name written into VTU files and probe headers.
/// Stresses are tension positive; `stress_*` is the effective stress σ' (all of it in dry soil),
/// `total_stress_*` is σ' − p I with p the pore pressure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SoilField {
    StressXx,
    StressYy,
    StressXy,
    StressZz,
    /// p = tr σ / 3 (tension positive).
    MeanStress,
    /// √J2 of the stress deviator.
    SqrtJ2,
    PlasticStrain,
    Density,
    VelocityX,
    VelocityY,
    /// The pore water's pressure at the particle (Pa, compression positive; 0 in dry soil).
    PorePressure,
    /// The pore pressure beyond hydrostatic below `physics.hydrostatic_level` (Pa).
    ExcessPorePressure,
    TotalStressXx,
    TotalStressYy,
    TotalStressXy,
    TotalStressZz,
    /// 1 − ρ/ρs of porous soil (ρ the skeleton's density, ρs its grains'); 0 without pores.
    Porosity,
    /// Degree of saturation S_r of the pores (0–1; 0 without pores), see `SoilSet::saturation`.
    Saturation,
}

impl SoilField {
    /// Every soil field, in the order written to a frame.
    pub const ALL: [SoilField; 18] = [
        SoilField::StressXx,
        SoilField::StressYy,
        SoilField::StressXy,
        SoilField::StressZz,
        SoilField::MeanStress,
        SoilField::SqrtJ2,
        SoilField::PlasticStrain,
        SoilField::Density,
        SoilField::VelocityX,
        SoilField::VelocityY,
        SoilField::PorePressure,
        SoilField::ExcessPorePressure,
        SoilField::TotalStressXx,
        SoilField::TotalStressYy,
        SoilField::TotalStressXy,
        SoilField::TotalStressZz,
        SoilField::Porosity,
        SoilField::Saturation,
    ];

    /// The field's name in case files, frames and probe headers.
    pub fn name(self) -> &'static str {
        match self {
            SoilField::StressXx => "stress_xx",
            SoilField::StressYy => "stress_yy",
            SoilField::StressXy => "stress_xy",
            SoilField::StressZz => "stress_zz",
            SoilField::MeanStress => "mean_stress",
            SoilField::SqrtJ2 => "sqrt_j2",
            SoilField::PlasticStrain => "plastic_strain",
            SoilField::Density => "density",
            SoilField::VelocityX => "velocity_x",
            SoilField::VelocityY => "velocity_y",
            SoilField::PorePressure => "pore_pressure",
            SoilField::TotalStressXx => "total_stress_xx",
            SoilField::TotalStressYy => "total_stress_yy",
            SoilField::ExcessPorePressure => "excess_pore_pressure",
            SoilField::TotalStressXy => "total_stress_xy",
            SoilField::TotalStressZz => "total_stress_zz",
            SoilField::Porosity => "porosity",
            SoilField::Saturation => "saturation",
        }
    }

    /// True for a component of a vector that frames write whole (velocity).
    pub fn is_vector_component(self) -> bool {
        matches!(self, SoilField::VelocityX | SoilField::VelocityY)
    }
}

impl ProbeSpec {
    pub fn name(&self) -> &str {
        match self {
            ProbeSpec::Front { name, .. }
            | ProbeSpec::FieldAt { name, .. }
            | ProbeSpec::PointPressure { name, .. }
            | ProbeSpec::Discharge { name, .. }
            | ProbeSpec::ColumnHeight { name, .. } => name,
        }
    }
}

/// The particle set a probe looks at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ProbeSet {
    Water,
    Soil,
}

impl CaseFile {
    /// The set a `front` probe follows: as given, else water for a scene with water and no soil.
    pub fn front_set(&self, set: Option<ProbeSet>) -> ProbeSet {
        set.unwrap_or(if self.soil.is_empty() && !self.water.is_empty() {
            ProbeSet::Water
        } else {
            ProbeSet::Soil
        })
    }
}
