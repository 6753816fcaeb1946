//! Bishop's simplified method of slices for 2D slope stability on circular slip
//! surfaces, with a grid-and-refinement search for the critical circle.
//!
//! # Conventions
//!
//! * SI units: metres, pascals, N/m^3; friction angles in degrees in the input structs.
//! * `x` to the right, `y` up. The slope faces `+x`: the ground is higher on the left, and
//!   only slip masses that move downslope (towards `+x`) are analysed. A circle whose net
//!   driving moment does not point downslope is rejected.
//! * Polylines (ground surface, layer bottoms, phreatic line) must have strictly increasing
//!   `x`. Layer bottoms and the phreatic line are extended horizontally beyond their end
//!   points. The slip mass must lie inside the `x` range of the ground surface. Where the
//!   lower half of the circle leaves the ground and re-enters it (e.g. just above the toe
//!   and again beyond it), it cuts separate masses; only the widest is analysed.
//! * Layer `k` occupies the region between the bottom of layer `k - 1` (or the ground
//!   surface for the first layer) and its own `bottom`; a bottom that rises above the
//!   boundary over it is clipped to that boundary (the layer pinches out there). An empty
//!   `bottom` means the layer extends down to `firm_base_y`.
//! * Circles that pass below `firm_base_y` are **rejected**, not clipped. Soil below the
//!   bottom of the last layer (when that bottom is given and lies above the firm base) is
//!   treated as firm too: a circle whose slice base lies below it is rejected (checked at
//!   the slice base mid-points).
//! * Total stress. A layer weighs `unit_weight` above the phreatic line and
//!   `saturated_unit_weight` below it. The pore pressure is `u = gamma_w (y_p - y)` where
//!   positive, or, where the section carries a sampled [`PoreField`] (a coupled run's water
//!   pressure), that field's value (suction ignored). Where the pore pressure at the ground is
//!   positive (the phreatic line above the ground: a pond), the water presses on the ground
//!   normal to it: its vertical part `p b` adds to the slice's weight, its horizontal part
//!   `p dy` enters the moment equation about the circle centre.
//!
//! # Method
//!
//! The slip mass between the circle's entry (crest side) and exit (toe side) is cut into
//! vertical slices. Slice edges are placed where the slip circle crosses a layer boundary,
//! so each slice base lies in one layer; the rest of the base is divided evenly. A slice's
//! weight `W` (with the pond on it), its moment about the circle centre, and the pore-water
//! force on its base `U = int u dx` are integrals over its width (3-point Gauss-Legendre on
//! each piece between kinks of the layered and phreatic geometry, so they are exact up to the
//! curvature of the arc). Base inclination and strength are taken at the base mid-point.
//!
//! Bishop's simplified method (Bishop, A. W. (1955), "The use of the slip circle in the
//! stability analysis of slopes", Géotechnique 5(1):7-17) neglects the vertical
//! inter-slice shear forces and satisfies moment equilibrium about the circle centre and
//! vertical equilibrium of each slice:
//!
//! ```text
//!     F = sum[ (c b + (W - U) tan phi) / m_alpha ] / (sum[ M_W ] + M_p) / R,
//!     m_alpha = cos alpha + sin alpha tan phi / F,
//! ```
//!
//! where `b` is the slice width, `alpha` the base inclination (positive where the base
//! descends towards the toe), `M_W = int w (x_c - x) dx` the moment of the slice's weight
//! (`W R sin alpha` for a weight acting at the base mid-point) and `M_p = int p (y_c - y_g)
//! y_g' dx` that of the pond's horizontal push on the ground `y_g(x)`. With the slope under
//! still water the pond and the base pore pressure add up to the buoyancy, and F is that of
//! the submerged unit weight. The equation is solved by fixed-point iteration from `F = 1`
//! until `|dF| < 1e-6`. The effective normal term `W - U` is floored at zero (no tension).
//!
//! **`m_alpha` guard.** For bases that rise steeply towards the exit (`alpha` strongly
//! negative) `m_alpha` tends to zero and the base normal force, hence `F`, becomes
//! unrealistically large, a known defect of the method (Whitman & Bailey 1967 suggest
//! distrusting any slice with `m_alpha < 0.2`). Here, during the iteration `m_alpha` of
//! frictional slices is floored at [`M_ALPHA_MIN`] to keep the iteration stable, and if at
//! the converged `F` any frictional slice still has `m_alpha < M_ALPHA_MIN` the circle is
//! rejected (`None`). Slices with `phi = 0` are exempt: there `c b / m_alpha` is just the
//! cohesion times the base length.
//!
//! # Search
//!
//! [`critical_circle`] scans a grid of centres. For each centre the radius ranges from the
//! distance to the ground surface (smallest circle that cuts it) to the circle tangent to
//! the firm base; it is sampled at [`SearchOptions::radii`] evenly spaced values and the
//! best sample is refined by golden-section search between its neighbours. The grid is then
//! re-centred on the best centre found so far and shrunk by [`SearchOptions::shrink`];
//! when the best centre of a level lies on the grid's edge, the grid is first moved
//! without shrinking (at most `refinements` times), so the search can leave its initial
//! grid.

pub use super::pore_field::PoreField;
use crate::scene::polyline::{height_at, is_function_of_x};
use serde::{Deserialize, Serialize};

/// Unit weight of water used when a serialized section does not give one (N/m^3).
pub const UNIT_WEIGHT_WATER: f64 = 9810.0;

/// Smallest admissible `m_alpha` for a frictional slice (see the module docs).
pub const M_ALPHA_MIN: f64 = 0.2;

/// Convergence tolerance on the factor of safety.
const FOS_TOLERANCE: f64 = 1e-6;
/// Iteration cap of the Bishop fixed point.
const MAX_ITERATIONS: usize = 200;
/// 3-point Gauss-Legendre rule on [-1, 1]: (node, weight).
const GAUSS3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];
/// 1 / golden ratio.
const INV_PHI: f64 = 0.618_033_988_749_894_8;

fn default_unit_weight_water() -> f64 {
    UNIT_WEIGHT_WATER
}

/// One Mohr-Coulomb soil layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SoilLayer {
    /// Label, for reports only.
    pub name: String,
    /// Lower boundary polyline (x increasing); empty: down to the firm base.
    #[serde(default)]
    pub bottom: Vec<[f64; 2]>,
    /// Effective cohesion c' (Pa).
    pub cohesion: f64,
    /// Effective friction angle phi' (degrees).
    pub friction_angle_deg: f64,
    /// Unit weight (N/m^3) above the phreatic line.
    pub unit_weight: f64,
    /// Unit weight (N/m^3) below the phreatic line; `None`: `unit_weight` there too.
    #[serde(default)]
    pub saturated_unit_weight: Option<f64>,
}

/// A 2D slope cross-section facing `+x`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlopeSection {
    /// Ground surface polyline, x strictly increasing, left to right.
    pub surface: Vec<[f64; 2]>,
    /// Layers from top to bottom.
    pub layers: Vec<SoilLayer>,
    /// Elevation of the firm base; circles passing below it are rejected.
    pub firm_base_y: f64,
    /// Phreatic line (x strictly increasing); `None` for a dry slope.
    #[serde(default)]
    pub phreatic_line: Option<Vec<[f64; 2]>>,
    /// Unit weight of water (N/m^3).
    #[serde(default = "default_unit_weight_water")]
    pub unit_weight_water: f64,
    /// Pore pressure sampled from a run; where given it replaces the phreatic line's
    /// hydrostatic `u` (the line still parts the dry unit weights from the saturated ones).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pore_field: Option<PoreField>,
}

impl SlopeSection {
    /// A dry section of one soil down to the firm base.
    pub fn homogeneous(
        surface: Vec<[f64; 2]>,
        firm_base_y: f64,
        cohesion: f64,
        friction_angle_deg: f64,
        unit_weight: f64,
    ) -> Self {
        SlopeSection {
            surface,
            layers: vec![SoilLayer {
                name: "soil".to_string(),
                bottom: Vec::new(),
                cohesion,
                friction_angle_deg,
                unit_weight,
                saturated_unit_weight: None,
            }],
            firm_base_y,
            phreatic_line: None,
            unit_weight_water: UNIT_WEIGHT_WATER,
            pore_field: None,
        }
    }
}

/// A slip circle: centre `(xc, yc)`, radius `r`. Only its lower half is used.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    /// Centre x (m).
    pub xc: f64,
    /// Centre y (m).
    pub yc: f64,
    /// Radius (m).
    pub r: f64,
}

/// The critical circle found by [`critical_circle`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlipResult {
    /// Bishop simplified factor of safety.
    pub fos: f64,
    /// The critical circle.
    pub circle: Circle,
    /// Upslope (crest side) intersection of the circle with the ground surface.
    pub entry: [f64; 2],
    /// Downslope (toe side) intersection of the circle with the ground surface.
    pub exit: [f64; 2],
}

/// A rectangular grid of trial centres: `n` x `n` points spanning `x[0]..x[1]` and
/// `y[0]..y[1]` (at least 3 x 3 is used).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CentreGrid {
    /// Range of centre x (m).
    pub x: [f64; 2],
    /// Range of centre y (m).
    pub y: [f64; 2],
    /// Points per axis.
    pub n: usize,
}

/// Options of the critical-circle search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchOptions {
    /// Target number of slices (more are used when the base crosses many layers).
    pub slices: usize,
    /// Initial grid of centres.
    pub grid: CentreGrid,
    /// Number of grid refinements (each shrinks the grid by `shrink`).
    pub refinements: usize,
    /// Radii sampled per centre before golden-section refinement (at least 2 are used).
    pub radii: usize,
    /// Shrink factor of the grid per refinement (at least 1.5 is used).
    pub shrink: f64,
}

/// Bishop simplified factor of safety of one circle, with about `slices` slices
/// (at least one per stretch of base lying in one layer).
///
/// Returns `None` when the section is invalid or the circle does not cut a valid slip
/// mass: it misses the ground, its mass would extend past the ends of the surface
/// polyline or overhang (the ground rises above the centre inside the circle), it passes
/// below the firm base, the mass would move upslope, a frictional slice violates the
/// `m_alpha` guard, or the iteration fails to converge.
pub fn factor_of_safety(section: &SlopeSection, circle: &Circle, slices: usize) -> Option<f64> {
    Model::new(section)?
        .evaluate(circle, slices)
        .map(|trial| trial.fos)
}

/// The slices of one circle's slip mass with their loads (`None` as for [`factor_of_safety`]
/// before the iteration).
pub fn slices(section: &SlopeSection, circle: &Circle, slices: usize) -> Option<Vec<Slice>> {
    Model::new(section)?
        .slices(circle, slices)
        .map(|(_, _, s)| s)
}

/// Searches for the circle with the smallest factor of safety (see the module docs).
/// Returns `None` when no trial circle is valid.
pub fn critical_circle(section: &SlopeSection, opts: &SearchOptions) -> Option<SlipResult> {
    let model = Model::new(section)?;
    let n = opts.grid.n.max(3);
    let shrink = opts.shrink.max(1.5);
    let mut centre = [
        0.5 * (opts.grid.x[0] + opts.grid.x[1]),
        0.5 * (opts.grid.y[0] + opts.grid.y[1]),
    ];
    let mut half = [
        0.5 * (opts.grid.x[1] - opts.grid.x[0]).abs(),
        0.5 * (opts.grid.y[1] - opts.grid.y[0]).abs(),
    ];
    let mut best: Option<(f64, Circle)> = None;
    let (mut levels, mut shifts) = (0, 0);
    loop {
        let mut moved_to_edge = false;
        if let Some((fos, circle, on_edge)) = model.scan_grid(opts, centre, half, n) {
            if best.is_none_or(|(f, _)| fos < f) {
                best = Some((fos, circle));
                moved_to_edge = on_edge;
            }
        }
        let (_, circle) = best?;
        if levels >= opts.refinements {
            break;
        }
        centre = [circle.xc, circle.yc];
        if moved_to_edge && shifts < opts.refinements {
            shifts += 1;
        } else {
            half = [half[0] / shrink, half[1] / shrink];
            levels += 1;
        }
    }
    let (_, circle) = best?;
    let trial = model.evaluate(&circle, opts.slices)?;
    Some(SlipResult {
        fos: trial.fos,
        circle,
        entry: trial.entry,
        exit: trial.exit,
    })
}

/// Search options with a centre grid placed above the slope from its geometry: with `H`
/// the height of the ground surface and the crest/toe the last highest / first lowest
/// surface vertices, centres span from `H/2` left of the crest to `H/2` right of the toe
/// and from `0.2 H` to `2 max(H, L/2)` above the crest (`L` the horizontal extent of the
/// slope face). 50 slices, 10 x 10 centres, 6 refinements by 2.5x, 20 radii per centre.
pub fn default_search(section: &SlopeSection) -> SearchOptions {
    let s = &section.surface;
    let top = s.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let bottom = s.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let (x_first, x_last) = match (s.first(), s.last()) {
        (Some(a), Some(b)) => (a[0], b[0]),
        _ => (0.0, 0.0),
    };
    let height = top - bottom;
    let tol = 1e-6 * height.abs();
    let x_toe = s
        .iter()
        .find(|p| p[1] <= bottom + tol)
        .map_or(x_last, |p| p[0]);
    let x_crest = s
        .iter()
        .filter(|p| p[0] <= x_toe && p[1] >= top - tol)
        .map(|p| p[0])
        .fold(x_first, f64::max);
    let h = if height > 0.0 {
        height
    } else {
        0.25 * (x_last - x_first).abs().max(1.0)
    };
    let top = if top.is_finite() { top } else { 0.0 };
    let face = (x_toe - x_crest).max(0.0);
    SearchOptions {
        slices: 50,
        grid: CentreGrid {
            x: [x_crest - 0.5 * h, x_toe + 0.5 * h],
            y: [top + 0.2 * h, top + 2.0 * h.max(0.5 * face)],
            n: 10,
        },
        refinements: 6,
        radii: 20,
        shrink: 2.5,
    }
}

/// `v >= 0` and finite (false for NaN).
fn finite_non_negative(v: f64) -> bool {
    v >= 0.0 && v.is_finite()
}

/// `y` of the lower half of the circle at `x` (clamped to the centre height outside it).
fn arc_y(c: &Circle, x: f64) -> f64 {
    let dx = x - c.xc;
    c.yc - (c.r * c.r - dx * dx).max(0.0).sqrt()
}

/// Appends the `x` of every intersection of the lower half of the circle with `pts`.
fn arc_crossings(pts: &[[f64; 2]], c: &Circle, out: &mut Vec<f64>) {
    const T_TOL: f64 = 1e-9;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let f = [a[0] - c.xc, a[1] - c.yc];
        let qa = d[0] * d[0] + d[1] * d[1];
        let qb = 2.0 * (f[0] * d[0] + f[1] * d[1]);
        let qc = f[0] * f[0] + f[1] * f[1] - c.r * c.r;
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            continue;
        }
        let sq = disc.sqrt();
        for t in [(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)] {
            if (-T_TOL..=1.0 + T_TOL).contains(&t) {
                let t = t.clamp(0.0, 1.0);
                if a[1] + t * d[1] <= c.yc {
                    out.push(a[0] + t * d[0]);
                }
            }
        }
    }
}

/// `x` where the piecewise-linear functions `a` and `b` cross.
fn polyline_crossings(a: &[[f64; 2]], b: &[[f64; 2]], out: &mut Vec<f64>) {
    let mut xs: Vec<f64> = a.iter().chain(b).map(|p| p[0]).collect();
    sort_dedup(&mut xs, 0.0);
    for w in xs.windows(2) {
        let d0 = height_at(a, w[0]) - height_at(b, w[0]);
        let d1 = height_at(a, w[1]) - height_at(b, w[1]);
        if d0 * d1 < 0.0 {
            out.push(w[0] + (w[1] - w[0]) * d0 / (d0 - d1));
        }
    }
}

/// Sorts and removes values closer than `tol` to their predecessor.
fn sort_dedup(xs: &mut Vec<f64>, tol: f64) {
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|b, a| *b - *a <= tol);
}

fn distance_to_polyline(pts: &[[f64; 2]], p: [f64; 2]) -> f64 {
    pts.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1]))
                .clamp(0.0, 1.0);
            (p[0] - a[0] - t * d[0]).hypot(p[1] - a[1] - t * d[1])
        })
        .fold(f64::INFINITY, f64::min)
}

#[derive(Clone, Copy)]
struct Soil {
    cohesion: f64,
    tan_phi: f64,
    unit_weight: f64,
    saturated_unit_weight: f64,
}

/// The integrals over (a piece of) one slice's width.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
pub struct SliceLoads {
    /// Weight of the soil column and the pond on it, `W` (N/m).
    pub weight: f64,
    /// Its moment about the circle centre, `int w (x_c - x) dx` (N m/m).
    pub weight_moment: f64,
    /// The pond's horizontal push on the ground, its moment about the circle centre (N m/m).
    pub pond_moment: f64,
    /// Pore-water force on the base, `U = int u dx` (N/m).
    pub pore_force: f64,
}

impl std::ops::AddAssign for SliceLoads {
    fn add_assign(&mut self, o: Self) {
        self.weight += o.weight;
        self.weight_moment += o.weight_moment;
        self.pond_moment += o.pond_moment;
        self.pore_force += o.pore_force;
    }
}

/// One slice of a trial circle: its edges and loads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slice {
    /// Left and right edge `x` (m).
    pub x: [f64; 2],
    pub loads: SliceLoads,
}

/// What one slice base contributes to the Bishop sums.
#[derive(Clone, Copy)]
struct BaseSlice {
    /// c b + max(W - U, 0) tan phi.
    numerator: f64,
    sin_a: f64,
    cos_a: f64,
    tan_phi: f64,
}

struct Trial {
    fos: f64,
    entry: [f64; 2],
    exit: [f64; 2],
}

/// A validated section, prepared for repeated evaluation.
struct Model<'a> {
    surface: &'a [[f64; 2]],
    /// Layer bottoms, extended to cover the surface's x range (empty: the firm base).
    bottoms: Vec<Vec<[f64; 2]>>,
    soils: Vec<Soil>,
    phreatic: Option<&'a [[f64; 2]]>,
    pore_field: Option<&'a PoreField>,
    unit_weight_water: f64,
    firm_base_y: f64,
    /// Sorted x of every kink of the layered geometry (vertices and crossings).
    kinks: Vec<f64>,
    /// Geometric tolerance (m).
    eps: f64,
}

impl<'a> Model<'a> {
    fn new(section: &'a SlopeSection) -> Option<Self> {
        let surface = section.surface.as_slice();
        if surface.len() < 2 || !is_function_of_x(surface) || section.layers.is_empty() {
            return None;
        }
        if !section.firm_base_y.is_finite() || !finite_non_negative(section.unit_weight_water) {
            return None;
        }
        let phreatic = section.phreatic_line.as_deref();
        if phreatic.is_some_and(|p| !is_function_of_x(p)) {
            return None;
        }
        let (x0, xn) = (surface[0][0], surface[surface.len() - 1][0]);
        let mut bottoms = Vec::with_capacity(section.layers.len());
        let mut soils = Vec::with_capacity(section.layers.len());
        for layer in &section.layers {
            let phi = layer.friction_angle_deg;
            let saturated = layer.saturated_unit_weight.unwrap_or(layer.unit_weight);
            let valid = finite_non_negative(layer.cohesion)
                && (0.0..90.0).contains(&phi)
                && finite_non_negative(layer.unit_weight)
                && finite_non_negative(saturated);
            if !valid {
                return None;
            }
            soils.push(Soil {
                cohesion: layer.cohesion,
                tan_phi: phi.to_radians().tan(),
                unit_weight: layer.unit_weight,
                saturated_unit_weight: saturated,
            });
            let mut bottom = if layer.bottom.is_empty() {
                vec![[x0, section.firm_base_y], [xn, section.firm_base_y]]
            } else if is_function_of_x(&layer.bottom) {
                layer.bottom.clone()
            } else {
                return None;
            };
            let (first, last) = (bottom[0], bottom[bottom.len() - 1]);
            if first[0] > x0 {
                bottom.insert(0, [x0, first[1]]);
            }
            if last[0] < xn {
                bottom.push([xn, last[1]]);
            }
            bottoms.push(bottom);
        }
        let mut kinks: Vec<f64> = surface.iter().map(|p| p[0]).collect();
        for (k, bottom) in bottoms.iter().enumerate() {
            kinks.extend(bottom.iter().map(|p| p[0]));
            polyline_crossings(surface, bottom, &mut kinks);
            for upper in &bottoms[..k] {
                polyline_crossings(upper, bottom, &mut kinks);
            }
        }
        if let Some(line) = phreatic {
            kinks.extend(line.iter().map(|p| p[0]));
            for boundary in bottoms.iter().map(Vec::as_slice).chain([surface]) {
                polyline_crossings(boundary, line, &mut kinks);
            }
        }
        kinks.retain(|x| (x0..=xn).contains(x));
        let y_span = surface
            .iter()
            .map(|p| (p[1] - section.firm_base_y).abs())
            .fold(0.0, f64::max);
        let eps = 1e-9 * ((xn - x0) + y_span);
        sort_dedup(&mut kinks, eps);
        Some(Model {
            surface,
            bottoms,
            soils,
            phreatic,
            pore_field: section.pore_field.as_ref(),
            unit_weight_water: section.unit_weight_water,
            firm_base_y: section.firm_base_y,
            kinks,
            eps,
        })
    }

    /// Entry and exit `x` of the slip mass cut by the lower arc, or `None`.
    ///
    /// Where the arc leaves the ground and re-enters it, it cuts several separate masses;
    /// the widest one is analysed (each mass can only move on its own). The firm base is
    /// checked along the whole part of the arc that lies under the ground.
    fn slip_mass(&self, c: &Circle) -> Option<(f64, f64)> {
        let s = self.surface;
        let lo = (c.xc - c.r).max(s[0][0]);
        let hi = (c.xc + c.r).min(s[s.len() - 1][0]);
        if hi - lo <= self.eps {
            return None;
        }
        let gap = |x: f64| height_at(s, x) - arc_y(c, x);
        // Ground above the arc at an end of the range: the mass would overhang (surface
        // above the centre inside the circle) or be cut off by the end of the section.
        if gap(lo) > self.eps || gap(hi) > self.eps {
            return None;
        }
        let mut xs = vec![lo, hi];
        arc_crossings(s, c, &mut xs);
        xs.retain(|x| (lo..=hi).contains(x));
        sort_dedup(&mut xs, self.eps);
        // Contiguous stretches with ground above the arc (touching stretches merged).
        let mut masses: Vec<(f64, f64)> = Vec::new();
        for w in xs.windows(2) {
            if w[1] - w[0] > self.eps && gap(0.5 * (w[0] + w[1])) > 0.0 {
                match masses.last_mut() {
                    Some(last) if w[0] - last.1 <= self.eps => last.1 = w[1],
                    _ => masses.push((w[0], w[1])),
                }
            }
        }
        let below_firm_base = |&(entry, exit): &(f64, f64)| {
            let lowest = if (entry..=exit).contains(&c.xc) {
                c.yc - c.r
            } else {
                arc_y(c, entry).min(arc_y(c, exit))
            };
            lowest < self.firm_base_y - self.eps
        };
        if masses.iter().any(below_firm_base) {
            return None;
        }
        masses
            .into_iter()
            .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)))
    }

    /// Weight per unit width of the soil column above the arc level `y_arc` at `x` (dry
    /// above the phreatic line, saturated below it), and of the pond on it.
    fn column_load(&self, x: f64, y_arc: f64) -> f64 {
        let mut top = height_at(self.surface, x);
        let y_p = self.phreatic.map_or(f64::NEG_INFINITY, |p| height_at(p, x));
        let mut load = self.pore_pressure(x, top);
        for (soil, bottom) in self.soils.iter().zip(&self.bottoms) {
            if top <= y_arc {
                break;
            }
            let bot = height_at(bottom, x).min(top);
            let low = bot.max(y_arc);
            let wet_top = y_p.clamp(low, top);
            load +=
                soil.unit_weight * (top - wet_top) + soil.saturated_unit_weight * (wet_top - low);
            top = bot;
        }
        load
    }

    /// The loads of the piece `a..b` of a slice (the ground is straight on it). A sampled u
    /// is integrated on sub-pieces a quarter of its grid spacing long (it has kinks between
    /// the nodes and where it turns to suction).
    fn column_loads(&self, c: &Circle, a: f64, b: f64) -> SliceLoads {
        let parts = self.pore_field.map_or(1, |f| {
            ((b - a) / (0.25 * f.spacing)).ceil().max(1.0) as usize
        });
        let ground_slope = (height_at(self.surface, b) - height_at(self.surface, a)) / (b - a);
        let half = 0.5 * (b - a) / parts as f64;
        let mut loads = SliceLoads::default();
        for (part, &(t, w)) in (0..parts).flat_map(|k| GAUSS3.iter().map(move |g| (k, g))) {
            let x = a + (2 * part + 1) as f64 * half + half * t;
            let y_arc = arc_y(c, x);
            let ground = height_at(self.surface, x);
            let load = w * half * self.column_load(x, y_arc);
            loads += SliceLoads {
                weight: load,
                weight_moment: load * (c.xc - x),
                pond_moment: w
                    * half
                    * self.pore_pressure(x, ground)
                    * ground_slope
                    * (c.yc - ground),
                pore_force: w * half * self.pore_pressure(x, y_arc),
            };
        }
        loads
    }

    /// The layer containing the point, or `None` below the deepest layer.
    fn soil_at(&self, x: f64, y: f64) -> Option<Soil> {
        let mut top = height_at(self.surface, x);
        for (soil, bottom) in self.soils.iter().zip(&self.bottoms) {
            let bot = height_at(bottom, x).min(top);
            if y >= bot - self.eps {
                return Some(*soil);
            }
            top = bot;
        }
        None
    }

    /// `u` at the point: the sampled field's where there is one, else hydrostatic below the
    /// phreatic line; never below zero.
    fn pore_pressure(&self, x: f64, y: f64) -> f64 {
        match (self.pore_field, self.phreatic) {
            (Some(field), _) => field.at(x, y).max(0.0),
            (None, Some(p)) => self.unit_weight_water * (height_at(p, x) - y).max(0.0),
            (None, None) => 0.0,
        }
    }

    /// Slice edges: `slices` spread over the stretches of base between its crossings with the
    /// layer boundaries and the phreatic line.
    fn slice_edges(&self, c: &Circle, entry: f64, exit: f64, slices: usize) -> Vec<f64> {
        let mut stops = vec![entry, exit];
        for bottom in self
            .bottoms
            .iter()
            .chain(self.phreatic.map(<[_]>::to_vec).as_ref())
        {
            arc_crossings(bottom, c, &mut stops);
        }
        stops.retain(|x| (entry..=exit).contains(x));
        sort_dedup(&mut stops, self.eps);
        let total = exit - entry;
        let ideal: Vec<f64> = stops
            .windows(2)
            .map(|w| slices as f64 * (w[1] - w[0]) / total)
            .collect();
        let mut counts: Vec<usize> = ideal.iter().map(|v| (v.floor() as usize).max(1)).collect();
        let mut missing = slices.saturating_sub(counts.iter().sum());
        let mut order: Vec<usize> = (0..counts.len()).collect();
        order.sort_by(|&i, &j| {
            (ideal[j] - ideal[j].floor()).total_cmp(&(ideal[i] - ideal[i].floor()))
        });
        for &i in order.iter().cycle() {
            if missing == 0 {
                break;
            }
            counts[i] += 1;
            missing -= 1;
        }
        let mut edges = vec![entry];
        for (w, &m) in stops.windows(2).zip(&counts) {
            let step = (w[1] - w[0]) / m as f64;
            edges.extend((1..m).map(|j| w[0] + step * j as f64));
            edges.push(w[1]);
        }
        edges
    }

    /// The slices of the mass the circle cuts, with their loads (`None`: no slip mass).
    fn slices(&self, c: &Circle, slices: usize) -> Option<(f64, f64, Vec<Slice>)> {
        if !(c.r > 0.0 && c.r.is_finite() && c.xc.is_finite() && c.yc.is_finite()) {
            return None;
        }
        let (entry, exit) = self.slip_mass(c)?;
        let edges = self.slice_edges(c, entry, exit, slices.max(1));
        // the geometry's kinks, and where the base crosses the phreatic line (u's kink there)
        let mut breaks = self.kinks[self.kinks.partition_point(|x| *x <= entry)
            ..self.kinks.partition_point(|x| *x < exit)]
            .to_vec();
        if let Some(line) = self.phreatic {
            arc_crossings(line, c, &mut breaks);
            breaks.retain(|x| entry < *x && *x < exit);
            sort_dedup(&mut breaks, self.eps);
        }
        let mut next_break = 0;
        let mut out = Vec::with_capacity(edges.len());
        for w in edges.windows(2) {
            let (xa, xb) = (w[0], w[1]);
            let mut loads = SliceLoads::default();
            let mut start = xa;
            while next_break < breaks.len() && breaks[next_break] < xb {
                if breaks[next_break] > start {
                    loads += self.column_loads(c, start, breaks[next_break]);
                    start = breaks[next_break];
                }
                next_break += 1;
            }
            loads += self.column_loads(c, start, xb);
            out.push(Slice { x: [xa, xb], loads });
        }
        Some((entry, exit, out))
    }

    fn evaluate(&self, c: &Circle, slices: usize) -> Option<Trial> {
        let (entry, exit, slices) = self.slices(c, slices)?;
        let mut driving = 0.0;
        let mut bases = Vec::with_capacity(slices.len());
        for slice in &slices {
            let [xa, xb] = slice.x;
            let (xm, width, loads) = (0.5 * (xa + xb), xb - xa, &slice.loads);
            let y_base = arc_y(c, xm);
            driving += (loads.weight_moment + loads.pond_moment) / c.r;
            let soil = self.soil_at(xm, y_base)?;
            let effective = (loads.weight - loads.pore_force).max(0.0);
            bases.push(BaseSlice {
                numerator: soil.cohesion * width + effective * soil.tan_phi,
                sin_a: (c.xc - xm) / c.r,
                cos_a: (c.yc - y_base) / c.r,
                tan_phi: soil.tan_phi,
            });
        }
        if driving <= 0.0 {
            return None;
        }
        Some(Trial {
            fos: bishop_iteration(&bases, driving)?,
            entry: [entry, arc_y(c, entry)],
            exit: [exit, arc_y(c, exit)],
        })
    }

    /// Best circle over radii for one centre: `(fos, r)`.
    fn best_radius(&self, xc: f64, yc: f64, opts: &SearchOptions) -> Option<(f64, f64)> {
        let r_lo = distance_to_polyline(self.surface, [xc, yc]);
        let r_hi = yc - self.firm_base_y;
        if r_hi <= r_lo {
            return None;
        }
        let fos = |r: f64| {
            self.evaluate(&Circle { xc, yc, r }, opts.slices)
                .map_or(f64::INFINITY, |t| t.fos)
        };
        let m = opts.radii.max(2);
        let step = (r_hi - r_lo) / m as f64;
        let radius = |j: usize| if j == m { r_hi } else { r_lo + step * j as f64 };
        let (mut best_f, mut best_r, mut best_j) = (f64::INFINITY, r_hi, m);
        for j in 1..=m {
            let f = fos(radius(j));
            if f < best_f {
                (best_f, best_r, best_j) = (f, radius(j), j);
            }
        }
        if !best_f.is_finite() {
            return None;
        }
        let (mut a, mut b) = (radius(best_j - 1), radius((best_j + 1).min(m)));
        let mut x1 = b - INV_PHI * (b - a);
        let mut x2 = a + INV_PHI * (b - a);
        let (mut f1, mut f2) = (fos(x1), fos(x2));
        while b - a > 1e-4 * step {
            if f1 <= f2 {
                (b, x2, f2) = (x2, x1, f1);
                x1 = b - INV_PHI * (b - a);
                f1 = fos(x1);
            } else {
                (a, x1, f1) = (x1, x2, f2);
                x2 = a + INV_PHI * (b - a);
                f2 = fos(x2);
            }
        }
        for (f, r) in [(f1, x1), (f2, x2)] {
            if f < best_f {
                (best_f, best_r) = (f, r);
            }
        }
        Some((best_f, best_r))
    }

    /// Best circle over an `n` x `n` grid: `(fos, circle, centre on the grid's edge)`.
    fn scan_grid(
        &self,
        opts: &SearchOptions,
        centre: [f64; 2],
        half: [f64; 2],
        n: usize,
    ) -> Option<(f64, Circle, bool)> {
        let mut best: Option<(f64, Circle, bool)> = None;
        let coord = |k: usize, axis: usize| {
            centre[axis] - half[axis] + 2.0 * half[axis] * k as f64 / (n - 1) as f64
        };
        for i in 0..n {
            for j in 0..n {
                let (xc, yc) = (coord(i, 0), coord(j, 1));
                if let Some((f, r)) = self.best_radius(xc, yc, opts) {
                    if best.is_none_or(|b| f < b.0) {
                        let edge = i == 0 || j == 0 || i == n - 1 || j == n - 1;
                        best = Some((f, Circle { xc, yc, r }, edge));
                    }
                }
            }
        }
        best
    }
}

/// Solves Bishop's equation for `F` (see the module docs for the `m_alpha` guard).
fn bishop_iteration(bases: &[BaseSlice], driving: f64) -> Option<f64> {
    let m_alpha = |s: &BaseSlice, f: f64| s.cos_a + s.sin_a * s.tan_phi / f;
    // Only frictional bases are floored; without friction m_alpha = cos(alpha) > 0.
    let floor = |s: &BaseSlice| if s.tan_phi > 0.0 { M_ALPHA_MIN } else { 0.0 };
    let mut fos = 1.0;
    for _ in 0..MAX_ITERATIONS {
        let resisting: f64 = bases
            .iter()
            .map(|s| s.numerator / m_alpha(s, fos).max(floor(s)))
            .sum();
        let next = resisting / driving;
        if next <= 0.0 {
            return Some(0.0); // no strength at all
        }
        if (next - fos).abs() < FOS_TOLERANCE {
            let guarded = bases
                .iter()
                .all(|s| s.numerator == 0.0 || m_alpha(s, next) >= floor(s));
            return guarded.then_some(next);
        }
        fos = next;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const KPA: f64 = 1e3;
    const KN: f64 = 1e3;

    /// griffiths_lane_1999_ex1 from shared/validation-data/slope_fos_references.csv.
    fn griffiths_lane() -> SlopeSection {
        SlopeSection::homogeneous(
            vec![[0.0, 10.0], [12.0, 10.0], [32.0, 0.0], [44.0, 0.0]],
            0.0,
            10.0 * KPA,
            20.0,
            20.0 * KN,
        )
    }

    /// acads_ex1a from shared/validation-data/slope_fos_references.csv.
    fn acads() -> SlopeSection {
        SlopeSection::homogeneous(
            vec![[0.0, 35.0], [20.0, 35.0], [40.0, 25.0], [50.0, 25.0]],
            20.0,
            3.0 * KPA,
            19.6,
            20.0 * KN,
        )
    }

    fn report(name: &str, r: &SlipResult) {
        println!(
            "{name}: F = {:.5}, centre = ({:.3}, {:.3}), r = {:.3}, entry = ({:.3}, {:.3}), exit = ({:.3}, {:.3})",
            r.fos, r.circle.xc, r.circle.yc, r.circle.r, r.entry[0], r.entry[1], r.exit[0], r.exit[1]
        );
    }

    /// Area and first moment `int x dA` of a simple closed polygon (shoelace).
    fn area_and_moment(poly: &[[f64; 2]]) -> (f64, f64) {
        let (mut area, mut moment) = (0.0, 0.0);
        for (i, a) in poly.iter().enumerate() {
            let b = poly[(i + 1) % poly.len()];
            let cross = a[0] * b[1] - b[0] * a[1];
            area += 0.5 * cross;
            moment += (a[0] + b[0]) * cross / 6.0;
        }
        (area.abs(), moment * area.signum())
    }

    /// Sutherland-Hodgman clip of a polygon to the half-plane `keep_above == (y >= y0)`.
    fn clip(poly: &[[f64; 2]], y0: f64, keep_above: bool) -> Vec<[f64; 2]> {
        let inside = |p: [f64; 2]| (p[1] >= y0) == keep_above;
        let mut out = Vec::new();
        for (i, &a) in poly.iter().enumerate() {
            let b = poly[(i + 1) % poly.len()];
            if inside(a) {
                out.push(a);
            }
            if inside(a) != inside(b) {
                let t = (y0 - a[1]) / (b[1] - a[1]);
                out.push([a[0] + t * (b[0] - a[0]), y0]);
            }
        }
        out
    }

    /// Hand-check circle on the Griffiths & Lane profile: centre (22, 18) through the toe
    /// (32, 0); it enters the crest at x = 22 - sqrt(360) and cuts the face only at the toe.
    fn hand_circle() -> Circle {
        Circle {
            xc: 22.0,
            yc: 18.0,
            r: 424f64.sqrt(),
        }
    }

    /// The slip mass of `hand_circle` as a dense polygon (arc in 20 000 chords).
    fn hand_mass() -> Vec<[f64; 2]> {
        let c = hand_circle();
        let entry = [c.xc - 360f64.sqrt(), 10.0];
        let mut poly = vec![entry, [12.0, 10.0], [32.0, 0.0]];
        let (t_exit, t_entry) = (
            ((32.0 - c.xc) / c.r).asin(),
            ((entry[0] - c.xc) / c.r).asin(),
        );
        let n = 20_000;
        for k in 1..n {
            let t = t_exit + (t_entry - t_exit) * k as f64 / n as f64;
            poly.push([c.xc + c.r * t.sin(), c.yc - c.r * t.cos()]);
        }
        poly
    }

    /// Base angle range (measured from the downward vertical) of `hand_circle`.
    fn hand_angles() -> (f64, f64) {
        let c = hand_circle();
        (
            ((-(360f64.sqrt())) / c.r).asin(),
            ((32.0 - c.xc) / c.r).asin(),
        )
    }

    /// With phi = 0 Bishop's F is the moment ratio c L r / (W d); here L, W and W d come from
    /// the exact arc angles and a dense polygon of the slip mass.
    #[test]
    fn phi_zero_matches_moment_ratio() {
        let c = hand_circle();
        let (cohesion, gamma) = (20.0 * KPA, 18.0 * KN);
        let mut s = griffiths_lane();
        s.firm_base_y = -10.0;
        s.layers[0].cohesion = cohesion;
        s.layers[0].friction_angle_deg = 0.0;
        s.layers[0].unit_weight = gamma;
        let (t_entry, t_exit) = hand_angles();
        let length = c.r * (t_exit - t_entry);
        let (area, moment_x) = area_and_moment(&hand_mass());
        let expected = cohesion * length * c.r / (gamma * (c.xc * area - moment_x));
        let fos = factor_of_safety(&s, &c, 50).expect("valid circle");
        let fine = factor_of_safety(&s, &c, 800).expect("valid circle");
        println!("phi = 0 hand check: F = {fos:.6} (50 slices), {fine:.6} (800), moment ratio = {expected:.6}");
        assert!((fos / expected - 1.0).abs() < 1e-3, "{fos} vs {expected}");
        // The slice discretisation error falls as 1/n^2.
        assert!((fine / expected - 1.0).abs() < 1e-5, "{fine} vs {expected}");
    }

    /// Two layers (boundary y = 5) with different c and unit weight, phi = 0:
    /// F = r (c1 L1 + c2 L2) / (gamma1 M1 + gamma2 M2), each part computed independently.
    #[test]
    fn layered_phi_zero_matches_moment_ratio() {
        let c = hand_circle();
        let (c1, g1, c2, g2) = (20.0 * KPA, 18.0 * KN, 45.0 * KPA, 21.0 * KN);
        let mut s = griffiths_lane();
        s.firm_base_y = -10.0;
        s.layers = vec![
            SoilLayer {
                name: "upper".into(),
                bottom: vec![[0.0, 5.0], [44.0, 5.0]],
                cohesion: c1,
                friction_angle_deg: 0.0,
                unit_weight: g1,
                saturated_unit_weight: None,
            },
            SoilLayer {
                name: "lower".into(),
                bottom: Vec::new(),
                cohesion: c2,
                friction_angle_deg: 0.0,
                unit_weight: g2,
                saturated_unit_weight: None,
            },
        ];
        // The arc is above y = 5 where |angle| > acos((yc - 5) / r); only on the crest side.
        let (t_entry, t_exit) = hand_angles();
        let t5 = ((c.yc - 5.0) / c.r).acos();
        assert!(t_exit < t5 && t_entry < -t5);
        let l1 = c.r * (-t5 - t_entry);
        let l2 = c.r * (t_exit + t5);
        let mass = hand_mass();
        let moment = |poly: Vec<[f64; 2]>| {
            let (a, mx) = area_and_moment(&poly);
            c.xc * a - mx
        };
        let (m1, m2) = (
            moment(clip(&mass, 5.0, true)),
            moment(clip(&mass, 5.0, false)),
        );
        let expected = c.r * (c1 * l1 + c2 * l2) / (g1 * m1 + g2 * m2);
        let fos = factor_of_safety(&s, &c, 50).expect("valid circle");
        let fine = factor_of_safety(&s, &c, 800).expect("valid circle");
        println!("layered phi = 0 hand check: F = {fos:.6} (50 slices), {fine:.6} (800), moment ratio = {expected:.6}");
        assert!((fos / expected - 1.0).abs() < 1e-3, "{fos} vs {expected}");
        assert!((fine / expected - 1.0).abs() < 1e-5, "{fine} vs {expected}");
    }

    /// A circle that exits the face 0.2 m above the toe and dips 0.3 m below the toe
    /// ground further on cuts a second, thin mass there; only the main mass counts, so
    /// lowering the toe ground out of the circle's reach must not change F.
    #[test]
    fn second_mass_beyond_toe_is_ignored() {
        let (r, xc) = (25.0f64, 37.0);
        let circle = Circle {
            xc,
            yc: 0.2 + (r * r - (xc - 32.0f64).powi(2)).sqrt(),
            r,
        };
        assert!(circle.yc - r < -0.3);
        let mut s = griffiths_lane();
        s.firm_base_y = -10.0;
        s.surface = vec![[0.0, 10.0], [12.0, 10.0], [32.0, 0.0], [60.0, 0.0]];
        let mut lowered = s.clone();
        lowered.surface = vec![
            [0.0, 10.0],
            [12.0, 10.0],
            [32.0, 0.0],
            [32.9, 0.0],
            [33.0, -1.0],
            [60.0, -1.0],
        ];
        let f = factor_of_safety(&s, &circle, 50).expect("main mass");
        let f_lowered = factor_of_safety(&lowered, &circle, 50).expect("main mass");
        println!("two masses: F = {f:.6}, without the second mass: F = {f_lowered:.6}");
        assert!((f - f_lowered).abs() < 1e-12, "{f} vs {f_lowered}");
    }

    /// Cohesionless soil: the critical surface is the shallow infinite-slope limit,
    /// F = tan(phi) / tan(beta) (here 2:1, tan(beta) = 0.5).
    #[test]
    fn cohesionless_slope_tends_to_infinite_slope() {
        let s = SlopeSection::homogeneous(
            vec![[0.0, 10.0], [20.0, 10.0], [40.0, 0.0], [60.0, 0.0]],
            -5.0,
            0.0,
            35.0,
            20.0 * KN,
        );
        let r = critical_circle(&s, &default_search(&s)).expect("critical circle");
        report("cohesionless 2:1 slope", &r);
        let expected = 35f64.to_radians().tan() / 0.5;
        assert!(
            (r.fos / expected - 1.0).abs() < 2e-3,
            "{} vs {expected}",
            r.fos
        );
    }

    /// One slice: Bishop's equation F m_alpha(F) W sin(a) = N has the closed form
    /// F = (N / D - sin(a) tan(phi)) / cos(a) with D = W sin(a).
    #[test]
    fn iteration_matches_single_slice_closed_form() {
        let (a, tan_phi) = (0.6f64, 0.4f64);
        let (numerator, driving) = (3.0, 1.2);
        let slice = BaseSlice {
            numerator,
            sin_a: a.sin(),
            cos_a: a.cos(),
            tan_phi,
        };
        let expected = (numerator / driving - a.sin() * tan_phi) / a.cos();
        let fos = bishop_iteration(&[slice], driving).expect("converges");
        assert!((fos - expected).abs() < 1e-5, "{fos} vs {expected}");
    }

    /// A base rising at 70 degrees with tan(phi) / F > 0.15 has m_alpha < 0.2: rejected.
    /// (Here the clamped iteration settles at F = 0.5 / 0.2 = 2.5, where m_alpha = 0.13.)
    #[test]
    fn m_alpha_guard_rejects() {
        let a = (-70f64).to_radians();
        let steep = BaseSlice {
            numerator: 0.5,
            sin_a: a.sin(),
            cos_a: a.cos(),
            tan_phi: 30f64.to_radians().tan(),
        };
        assert_eq!(bishop_iteration(&[steep], 1.0), None);
        // The same base without friction is accepted.
        let frictionless = BaseSlice {
            tan_phi: 0.0,
            ..steep
        };
        assert!(bishop_iteration(&[frictionless], 1.0).is_some());
        // On a section: weak purely cohesive soil (F well below 1) with a frictional zone
        // at x > 50 where a deep circle exits the toe ground rising at up to 70 degrees.
        let (xc, yc) = (10.0, 20.0);
        let circle = Circle {
            xc,
            yc,
            r: yc / 70f64.to_radians().cos(),
        };
        let toe_zone = |friction_angle_deg: f64| SlopeSection {
            surface: vec![[-100.0, 20.0], [0.0, 20.0], [20.0, 0.0], [200.0, 0.0]],
            layers: vec![
                SoilLayer {
                    name: "weak clay".into(),
                    bottom: vec![[49.0, -300.0], [50.0, 0.0]],
                    cohesion: 5.0 * KPA,
                    friction_angle_deg: 0.0,
                    unit_weight: 20.0 * KN,
                    saturated_unit_weight: None,
                },
                SoilLayer {
                    name: "toe zone".into(),
                    bottom: Vec::new(),
                    cohesion: 5.0 * KPA,
                    friction_angle_deg,
                    unit_weight: 20.0 * KN,
                    saturated_unit_weight: None,
                },
            ],
            firm_base_y: -200.0,
            phreatic_line: None,
            unit_weight_water: UNIT_WEIGHT_WATER,
            pore_field: None,
        };
        let f_undrained = factor_of_safety(&toe_zone(0.0), &circle, 50).expect("phi = 0");
        assert!(f_undrained < 0.5, "{f_undrained}");
        assert_eq!(factor_of_safety(&toe_zone(30.0), &circle, 50), None);
    }

    #[test]
    fn invalid_circles_are_rejected() {
        let s = griffiths_lane();
        let mut deep = s.clone();
        deep.firm_base_y = -10.0;
        // Above the ground.
        let high = Circle {
            xc: 20.0,
            yc: 30.0,
            r: 5.0,
        };
        assert_eq!(factor_of_safety(&s, &high, 50), None);
        // Dips 2.6 m below the firm base at y = 0, fine with the base at y = -10.
        assert_eq!(factor_of_safety(&s, &hand_circle(), 50), None);
        assert!(factor_of_safety(&deep, &hand_circle(), 50).is_some());
        // Mirrored slope (facing -x) with the mirrored circle: the mass would move upslope.
        let mut mirrored = deep.clone();
        mirrored.surface = deep
            .surface
            .iter()
            .rev()
            .map(|p| [44.0 - p[0], p[1]])
            .collect();
        let c = hand_circle();
        let mirrored_circle = Circle {
            xc: 44.0 - c.xc,
            ..c
        };
        assert_eq!(factor_of_safety(&mirrored, &mirrored_circle, 50), None);
        // Entry beyond the left end of the section.
        let wide = Circle {
            xc: 20.0,
            yc: 20.0,
            r: 544f64.sqrt(),
        };
        assert_eq!(factor_of_safety(&deep, &wide, 50), None);
    }

    #[test]
    fn phreatic_line_lowers_fos() {
        let dry = griffiths_lane();
        let critical = critical_circle(&dry, &default_search(&dry)).expect("dry");
        let mut wet = dry.clone();
        wet.phreatic_line = Some(vec![[0.0, 8.0], [12.0, 8.0], [32.0, 0.0], [44.0, 0.0]]);
        let f_dry = factor_of_safety(&dry, &critical.circle, 50).expect("dry circle");
        let f_wet = factor_of_safety(&wet, &critical.circle, 50).expect("wet circle");
        let wet_critical = critical_circle(&wet, &default_search(&wet)).expect("wet");
        report("griffiths_lane with phreatic line", &wet_critical);
        println!("same circle: dry F = {f_dry:.4}, wet F = {f_wet:.4}");
        assert!(f_wet < 0.95 * f_dry, "{f_wet} vs {f_dry}");
        assert!(wet_critical.fos <= f_wet + 1e-9);
        // A phreatic line below the whole slip mass changes nothing.
        let mut low = dry.clone();
        low.phreatic_line = Some(vec![[0.0, -1.0], [44.0, -1.0]]);
        assert_eq!(factor_of_safety(&low, &critical.circle, 50), Some(f_dry));
    }

    /// Under still water above the crest (every circle submerged) total stress with the pond
    /// on the face gives the factor of the submerged unit weight γ' = γsat − γw: the pond's
    /// vertical and horizontal push and the base pore force add up to the buoyancy. Without
    /// the pond's horizontal part, or with u capped at the ground, it does not.
    #[test]
    fn a_submerged_slope_has_the_factor_of_its_submerged_unit_weight() {
        let (gamma_sat, gamma_w) = (20.0 * KN, UNIT_WEIGHT_WATER);
        let mut wet = griffiths_lane();
        wet.layers[0].unit_weight = 17.0 * KN; // above the water: unused here
        wet.layers[0].saturated_unit_weight = Some(gamma_sat);
        wet.phreatic_line = Some(vec![[0.0, 11.0], [44.0, 11.0]]);
        let mut buoyant = griffiths_lane();
        buoyant.layers[0].unit_weight = gamma_sat - gamma_w;
        let f_wet = critical_circle(&wet, &default_search(&wet)).expect("submerged");
        let f_buoyant = critical_circle(&buoyant, &default_search(&buoyant)).expect("buoyant");
        report("submerged griffiths_lane", &f_wet);
        report("griffiths_lane with γ'", &f_buoyant);
        assert!((f_wet.fos / f_buoyant.fos - 1.0).abs() < 1e-4);
        let circle = f_buoyant.circle;
        let same = factor_of_safety(&wet, &circle, 50).expect("submerged circle");
        let reference = factor_of_safety(&buoyant, &circle, 50).expect("circle");
        assert!(
            (same / reference - 1.0).abs() < 1e-9,
            "{same} vs {reference}"
        );
        // the pond's horizontal push is what balances the weight of the water on the face
        let slices = slices(&wet, &circle, 50).expect("slices");
        let pond: f64 = slices.iter().map(|s| s.loads.pond_moment).sum();
        let weight: f64 = slices.iter().map(|s| s.loads.weight_moment).sum();
        assert!(pond < -0.05 * weight, "pond {pond} vs weight {weight}");
    }

    /// Water standing at y = 3 m inside and in front of the slope (the toe ponded): total
    /// stress with the pond is the effective-stress answer of a dry section weighing γ above
    /// y = 3 and γ' = γsat − γw below it (Archimedes on the part below the water; the pressure
    /// is zero on its top). A sign error at the toe, or the pond's push left out, breaks it.
    #[test]
    fn a_ponded_toe_is_the_dry_answer_with_the_submerged_unit_weight_below_the_water() {
        let (gamma, gamma_sat, gamma_w) = (17.0 * KN, 20.0 * KN, UNIT_WEIGHT_WATER);
        let mut wet = griffiths_lane();
        wet.layers[0].unit_weight = gamma;
        wet.layers[0].saturated_unit_weight = Some(gamma_sat);
        wet.phreatic_line = Some(vec![[0.0, 3.0], [44.0, 3.0]]);
        let mut layered = griffiths_lane();
        layered.layers = vec![
            SoilLayer {
                name: "above the water".into(),
                bottom: vec![[0.0, 3.0], [44.0, 3.0]],
                unit_weight: gamma,
                ..wet.layers[0].clone()
            },
            SoilLayer {
                name: "below the water".into(),
                bottom: Vec::new(),
                unit_weight: gamma_sat - gamma_w,
                saturated_unit_weight: None,
                ..wet.layers[0].clone()
            },
        ];
        let c = hand_circle();
        let mut deep = (wet.clone(), layered.clone());
        deep.0.firm_base_y = -10.0;
        deep.1.firm_base_y = -10.0;
        let same = factor_of_safety(&deep.0, &c, 50).expect("ponded");
        let reference = factor_of_safety(&deep.1, &c, 50).expect("layered");
        println!("ponded toe on the hand circle: F = {same:.6}, layered γ/γ' {reference:.6}");
        assert!(
            (same / reference - 1.0).abs() < 1e-9,
            "{same} vs {reference}"
        );
        let pond: f64 = (slices(&deep.0, &c, 50).expect("slices").iter())
            .map(|s| s.loads.pond_moment)
            .sum();
        assert!(pond < 0.0, "{pond}");
        let (a, b) = (
            critical_circle(&wet, &default_search(&wet)).expect("ponded"),
            critical_circle(&layered, &default_search(&layered)).expect("layered"),
        );
        assert!((a.fos / b.fos - 1.0).abs() < 1e-4, "{} vs {}", a.fos, b.fos);
    }

    /// A water table below the slip mass, given or not, changes nothing.
    #[test]
    fn a_water_table_below_the_toe_is_the_dry_answer() {
        let dry = griffiths_lane();
        let mut low = dry.clone();
        low.layers[0].saturated_unit_weight = Some(21.0 * KN);
        low.phreatic_line = Some(vec![[0.0, -3.0], [44.0, -3.0]]);
        let (a, b) = (
            critical_circle(&dry, &default_search(&dry)).expect("dry"),
            critical_circle(&low, &default_search(&low)).expect("low water"),
        );
        assert_eq!(a.fos, b.fos);
    }

    /// One circle's slices, partly ponded (the toe under water to y = 3 m) and with a
    /// non-hydrostatic pore pressure u = γw (3 − y) + 500 (x − 20) Pa sampled on a grid: each
    /// slice's weight, moments and base force against the same integrals by a fine midpoint
    /// rule written out here, and F against Bishop's equation solved on those.
    #[test]
    fn slice_loads_match_a_hand_calculation_with_a_pond_and_a_sampled_u() {
        let (gamma, gamma_sat, gw) = (17.0 * KN, 20.0 * KN, UNIT_WEIGHT_WATER);
        let u = |x: f64, y: f64| (gw * (3.0 - y) + 500.0 * (x - 20.0)).max(0.0);
        let ground = |x: f64| {
            if x < 12.0 {
                10.0
            } else if x < 32.0 {
                10.0 - (x - 12.0) / 2.0
            } else {
                0.0
            }
        };
        let ground_slope = |x: f64| if (12.0..32.0).contains(&x) { -0.5 } else { 0.0 };
        let mut s = griffiths_lane();
        s.firm_base_y = -10.0;
        s.layers[0].unit_weight = gamma;
        s.layers[0].saturated_unit_weight = Some(gamma_sat);
        s.phreatic_line = Some(vec![[0.0, 3.0], [44.0, 3.0]]);
        let mut samples = Vec::new();
        for j in 0..=100 {
            for i in 0..=200 {
                let x = [-2.0 + 0.25 * i as f64, -12.0 + 0.25 * j as f64];
                samples.push((x, gw * (3.0 - x[1]) + 500.0 * (x[0] - 20.0)));
            }
        }
        s.pore_field = PoreField::from_samples(&samples, 0.25);
        let c = hand_circle();
        let got = slices(&s, &c, 50).expect("slices");
        let mut bases = Vec::new();
        let mut driving = 0.0;
        for slice in &got {
            let [a, b] = slice.x;
            let n = 20_000;
            let h = (b - a) / n as f64;
            let mut hand = SliceLoads::default();
            for k in 0..n {
                let x = a + (k as f64 + 0.5) * h;
                let (g, y) = (ground(x), arc_y(&c, x));
                let w = gamma * (g - g.min(3.0).max(y))
                    + gamma_sat * (g.min(3.0) - y).max(0.0)
                    + u(x, g);
                hand += SliceLoads {
                    weight: w * h,
                    weight_moment: w * (c.xc - x) * h,
                    pond_moment: u(x, g) * ground_slope(x) * (c.yc - g) * h,
                    pore_force: u(x, y) * h,
                };
            }
            let scale = hand.weight.max(1.0);
            let close = |p: f64, q: f64, unit: f64| (p - q).abs() < 1e-4 * unit;
            let l = &slice.loads;
            assert!(close(l.weight, hand.weight, scale), "{l:?} vs {hand:?}");
            assert!(
                close(l.pore_force, hand.pore_force, scale),
                "{l:?} vs {hand:?}"
            );
            assert!(
                close(l.weight_moment, hand.weight_moment, scale * c.r),
                "{l:?} vs {hand:?}"
            );
            assert!(
                close(l.pond_moment, hand.pond_moment, scale * c.r),
                "{l:?} vs {hand:?}"
            );
            let xm = 0.5 * (a + b);
            let tan_phi = 20f64.to_radians().tan();
            driving += (hand.weight_moment + hand.pond_moment) / c.r;
            bases.push(BaseSlice {
                numerator: 10.0 * KPA * (b - a)
                    + (hand.weight - hand.pore_force).max(0.0) * tan_phi,
                sin_a: (c.xc - xm) / c.r,
                cos_a: (c.yc - arc_y(&c, xm)) / c.r,
                tan_phi,
            });
        }
        let pond: f64 = got.iter().map(|s| s.loads.pond_moment).sum();
        assert!(pond < 0.0, "the toe is ponded: {pond}");
        let expected = bishop_iteration(&bases, driving).expect("hand F");
        let fos = factor_of_safety(&s, &c, 50).expect("F");
        println!("ponded, sampled u: F = {fos:.6}, by hand {expected:.6}");
        assert!((fos / expected - 1.0).abs() < 1e-4, "{fos} vs {expected}");
    }

    /// Runs the search from the default grid and from `other`; F must agree within 0.2 %
    /// and the entry and exit points within 0.1 H.
    fn check_grid_independence(s: &SlopeSection, other: CentreGrid, height: f64) {
        let a = critical_circle(s, &default_search(s)).expect("default grid");
        let opts = SearchOptions {
            grid: other,
            ..default_search(s)
        };
        let b = critical_circle(s, &opts).expect("other grid");
        report("  default grid", &a);
        report("  other grid", &b);
        assert!((a.fos / b.fos - 1.0).abs() < 2e-3, "{} vs {}", a.fos, b.fos);
        for (p, q) in [(a.entry, b.entry), (a.exit, b.exit)] {
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            assert!(d < 0.1 * height, "{p:?} vs {q:?}");
        }
    }

    #[test]
    fn search_is_grid_independent_griffiths_lane() {
        let grid = CentreGrid {
            x: [20.0, 42.0],
            y: [12.0, 32.0],
            n: 7,
        };
        check_grid_independence(&griffiths_lane(), grid, 10.0);
    }

    #[test]
    fn search_is_grid_independent_acads() {
        let grid = CentreGrid {
            x: [28.0, 56.0],
            y: [38.0, 75.0],
            n: 8,
        };
        check_grid_independence(&acads(), grid, 10.0);
    }
}
