//! The limit-equilibrium cross-section of a slope case: its soil bodies' upper outline as the
//! ground surface, the lowest soil level as the firm base, its one Drucker–Prager material's
//! c, φ and unit weights (for a porous material (1 − n) ρs g above the water, as the SPH soil
//! weighs there, and (1 − n) ρs g + n ρw g below), and its water: a phreatic surface, or the
//! level of a rectangle of still water spanning the soil (the slope under water: a pond over
//! the ground). A right end of the soil that no wall box confines is a free face dropping to
//! the firm base (slope 1, the Bui collapse).

use super::bishop::SlopeSection;
use super::StabilityError;
use crate::scene::{MaterialSpec, Scene, WallSpec, WaterBodySpec};

/// The top of the soil at `x`: the highest crossing of the vertical line with any body outline.
fn top_at(outlines: &[Vec<[f64; 2]>], x: f64) -> Option<f64> {
    let mut top: Option<f64> = None;
    for poly in outlines {
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            if (a[0] - x) * (b[0] - x) <= 0.0 && a[0] != b[0] {
                let y = a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]);
                top = Some(top.map_or(y, |t: f64| t.max(y)));
            }
        }
    }
    top
}

/// The section of a slope case, or why it has none.
pub fn section_of(scene: &Scene) -> Result<SlopeSection, StabilityError> {
    let case = &scene.case;
    if case.soil.is_empty() {
        return Err(StabilityError::NoSoil);
    }
    let material = case.soil[0].material();
    if case.soil.iter().any(|b| b.material() != material) {
        return Err(StabilityError::SeveralMaterials);
    }
    let spec = &case.material[scene.material_index(material).expect("checked at load")];
    let MaterialSpec::DruckerPrager {
        cohesion,
        friction_angle,
        ..
    } = spec
    else {
        return Err(StabilityError::NoStrength);
    };
    let g = case
        .physics
        .gravity
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    let outlines: Vec<Vec<[f64; 2]>> = case.soil.iter().map(|b| b.outline()).collect();
    let mut xs: Vec<f64> = outlines.iter().flatten().map(|v| v[0]).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let base = outlines
        .iter()
        .flatten()
        .map(|v| v[1])
        .fold(f64::INFINITY, f64::min);
    let eps = 1e-9 * (xs[xs.len() - 1] - xs[0]).max(1.0);
    let mut surface: Vec<[f64; 2]> = Vec::new();
    for (k, &x) in xs.iter().enumerate() {
        // on each side of a breakpoint (a vertical face has two tops)
        let left = if k > 0 {
            top_at(&outlines, x - eps)
        } else {
            None
        };
        let right = if k + 1 < xs.len() {
            top_at(&outlines, x + eps)
        } else {
            None
        };
        for y in [left, right].into_iter().flatten() {
            let dx = if surface.last().is_some_and(|p| p[0] >= x) {
                eps
            } else {
                0.0
            };
            let same = |p: &[f64; 2]| (p[0] - x).abs() <= 2.0 * eps && (p[1] - y).abs() <= 1e-12;
            if surface.last().is_none_or(|p| !same(p)) {
                surface.push([x + dx, y]);
            }
        }
    }
    // the soil's right end: confined by a wall box, or a free face dropping to the firm base
    let (first, last) = (xs[0], xs[xs.len() - 1]);
    let end_top = surface.last().map_or(base, |p| p[1]);
    let probe_x = last + 0.5 * scene.spacing();
    let confined = case.wall.iter().any(|w| match w {
        WallSpec::Box { min, max, .. } => {
            min[0] <= probe_x && probe_x <= max[0] && min[1] < end_top && max[1] > base
        }
        WallSpec::Segment { .. } => false,
    });
    if !confined && end_top > base {
        surface.push([last + eps, base]);
        surface.push([last + 0.5 * (last - first), base]);
    }
    let steepest = surface
        .windows(2)
        .map(|w| {
            ((w[0][1] - w[1][1]) / (w[1][0] - w[0][0]))
                .atan()
                .to_degrees()
        })
        .fold(0.0, f64::max);
    if *cohesion == 0.0 && steepest > *friction_angle {
        return Err(StabilityError::CohesionlessFace {
            steepest,
            friction_angle: *friction_angle,
        });
    }
    let rho_w = case.water_material.density;
    let (dry, saturated) = match spec.pores() {
        Some(p) => {
            let solid = (1.0 - p.porosity) * p.grain_density;
            (solid * g, (solid + p.porosity * rho_w) * g)
        }
        None => (spec.density() * g, spec.density() * g),
    };
    let mut section = SlopeSection::homogeneous(surface, base, *cohesion, *friction_angle, dry);
    section.layers[0].saturated_unit_weight = Some(saturated);
    section.unit_weight_water = rho_w * g;
    section.phreatic_line = match case.water.as_slice() {
        [] => None,
        [WaterBodySpec::Phreatic { surface }] => Some(surface.clone()),
        [WaterBodySpec::Rectangle { min, max }]
            if min[0] <= first && max[0] >= last && min[1] <= base + eps =>
        {
            Some(vec![[min[0], max[1]], [max[0], max[1]]])
        }
        _ => return Err(StabilityError::FreeWater),
    };
    Ok(section)
}
