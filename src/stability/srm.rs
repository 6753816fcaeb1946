//! SPH shear-strength reduction: the factor F by which tan φ and c must be divided for the
//! slope to fail under gravity (Dawson, Roth & Drescher 1999; Griffiths & Lane 1999 for the
//! finite-element version), tan φ_F = tan φ / F, c_F = c / F, found by bisection.
//!
//! The factor is held against limit equilibrium (Mohr–Coulomb), so for non-dilatant soil
//! (ψ = 0) the trials use the exact plane-strain Drucker–Prager match, α = sin φ/3, k = c cos φ
//! (Bui et al. 2008's match, the cases' default, is some 2% weaker at φ = 20°). The search
//! starts from Bishop's factor of the same section where it has one (only as a first guess:
//! the bracket widens in steps of 5%, 7.5%, … until it holds the change from standing to
//! failing) and bisects until the bracket is narrower than [`BRACKET_WIDTH`].
//!
//! Each trial starts stress-free and brings the soil to rest with the `gravity_ramp` start
//! (gravity ramped over 2 T1 with velocity damping ζ = 2π/T1, held for 4 T1; T1 = 4H/c_s the
//! fundamental shear period). Failure criterion: the soil has not come to rest, i.e. its kinetic
//! energy at the end of the hold is still above 1% of its peak during the ramp. (A soil at rest
//! loses its kinetic energy by e^(−2ζt) under the damping: 10⁻⁵–10⁻³ of the peak in the runs
//! here; a failing slope slides on at a steady damped speed: 2·10⁻² and more. The largest
//! particle displacement over the last quarter of the hold, also reported, is not a usable
//! criterion: a few jittering surface particles of a slope at rest move as far.) F < 1
//! strengthens the soil, so the bracket reaches below 1 for slopes that fail under gravity.

use super::{bishop, failure, section, StabilityError};
use crate::integrate::{RampReport, Simulation};
use crate::neighbours::CellGrid;
use crate::particles::WallSet;
use crate::scene::{InitialStress, MaterialSpec, Scene, YieldMatch};
use nalgebra::Vector2;
use serde::Serialize;

/// Kinetic energy at the end of the hold, relative to its peak, above which a trial has failed.
pub const AT_REST_KINETIC_ENERGY: f64 = 0.01;

/// Width of the final bracket [standing, failing] on F.
pub const BRACKET_WIDTH: f64 = 0.005;

/// A soil particle's initial position and its plastic strain in a failing trial.
pub type BandPoint = ([f64; 2], f64);

/// One trial of the bisection.
#[derive(Clone, Debug, Serialize)]
pub struct Trial {
    pub factor: f64,
    pub failed: bool,
    pub max_displacement_m: f64,
    pub third_quarter_displacement_m: f64,
    pub last_quarter_displacement_m: f64,
    /// Kinetic energy at the end of the hold over its peak during the ramp.
    pub kinetic_energy_ratio: f64,
    /// Mean particle displacement over the last quarter of the hold.
    pub last_quarter_mean_displacement_m: f64,
    /// The failure criterion's verdict on the trial's end state (`failure::judge`), beside the
    /// kinetic-energy test that drives the bisection.
    pub criterion: failure::Verdict,
}

/// The strength-reduction factor of safety and the slip band of the first failing trial.
#[derive(Clone, Debug, Serialize)]
pub struct SrmResult {
    pub fos: f64,
    /// Bracket [stable, failing] at the end of the bisection.
    pub bracket: [f64; 2],
    /// The Drucker–Prager match of the trials' soil (of the first Drucker–Prager material).
    pub yield_match: Option<YieldMatch>,
    /// Where the slip band meets the ground surface, crest side and toe side, in the initial
    /// configuration (see `slip_band`: the ends of the sliding mass on the surface).
    pub entry: [f64; 2],
    pub exit: [f64; 2],
    /// The largest plastic strain of the failing trial farther than [`WALL_BAND`] spacings from
    /// the side walls (soil sheared along a no-slip wall carries plastic strain that is not the
    /// slip band).
    pub band_scale: f64,
    pub trials: Vec<Trial>,
    /// Soil state of the failing trial nearest to F.
    #[serde(skip)]
    pub band: Vec<BandPoint>,
}

/// A copy of `scene` with every Drucker–Prager strength divided by `factor`, the plane-strain
/// match for ψ = 0 (in place of the case's own match, whichever it names), and the gravity ramp as its start (its own ramp keys kept if it had them).
pub fn reduced(scene: &Scene, factor: f64) -> Scene {
    let mut s = scene.clone();
    for m in &mut s.case.material {
        if let MaterialSpec::DruckerPrager {
            cohesion,
            friction_angle,
            dilatancy_angle,
            yield_match,
            ..
        } = m
        {
            *cohesion /= factor;
            *friction_angle = (friction_angle.to_radians().tan() / factor)
                .atan()
                .to_degrees();
            *dilatancy_angle = dilatancy_angle.min(*friction_angle);
            if *dilatancy_angle == 0.0 {
                *yield_match = YieldMatch::PlaneStrainPsi0;
            }
        }
    }
    if !matches!(s.case.initial_stress, InitialStress::GravityRamp { .. }) {
        s.case.initial_stress = InitialStress::GravityRamp {
            ramp_time: None,
            settle_time: None,
            damping: None,
        };
    }
    s
}

/// The height of the slope's face: the rise of its section's ground surface, or without a
/// section that of the soil.
pub fn face_height(scene: &Scene) -> f64 {
    let points: Vec<[f64; 2]> = match section::section_of(scene) {
        Ok(sec) => sec.surface,
        Err(_) => scene.case.soil.iter().flat_map(|b| b.outline()).collect(),
    };
    let rise = |points: &[[f64; 2]]| {
        let y = points.iter().map(|p| p[1]);
        y.clone().fold(f64::NEG_INFINITY, f64::max) - y.fold(f64::INFINITY, f64::min)
    };
    match rise(&points) {
        h if h > 0.0 => h,
        _ => rise(
            &(scene.case.soil.iter())
                .flat_map(|b| b.outline())
                .collect::<Vec<_>>(),
        ),
    }
}

/// Runs one trial at `factor`.
pub fn trial(scene: &Scene, factor: f64) -> Result<(Trial, Simulation), StabilityError> {
    let mut sim = Simulation::new(reduced(scene, factor))?;
    let period = sim.fundamental_shear_period();
    if let InitialStress::GravityRamp {
        settle_time: settle_time @ None,
        ..
    } = &mut sim.scene.case.initial_stress
    {
        // twice the default hold: the criterion compares the end with the ramp's peak
        *settle_time = Some(4.0 * period);
    }
    let broke = sim.ramp_gravity(|_, _| {}).err();
    // a trial that broke down (its ramp unfinished) has failed
    let r = match (sim.ramp, &broke) {
        (Some(r), _) => r,
        (None, Some(_)) => RampReport::unfinished(),
        (None, None) => return Err(StabilityError::NotSettled),
    };
    let failed = broke.is_some() || r.kinetic_energy_ratio > AT_REST_KINETIC_ENERGY;
    let criterion = failure::judge(&sim.soil, face_height(scene), sim.spacing());
    Ok((
        Trial {
            factor,
            failed,
            max_displacement_m: r.max_displacement_m,
            third_quarter_displacement_m: r.third_quarter_displacement_m,
            last_quarter_displacement_m: r.last_quarter_displacement_m,
            kinetic_energy_ratio: r.kinetic_energy_ratio,
            last_quarter_mean_displacement_m: r.last_quarter_mean_displacement_m,
            criterion,
        },
        sim,
    ))
}

/// Bishop's factor of the scene's section, the search's first guess (`None` without one, or
/// where it is below the search's floor of 0.05).
fn first_guess(scene: &Scene) -> Option<f64> {
    let sec = section::section_of(scene).ok()?;
    let f = bishop::critical_circle(&sec, &bishop::default_search(&sec))?.fos;
    (f.is_finite() && f >= 0.05).then_some(f)
}

/// Bisection on F until the bracket [standing, failing] is narrower than `width`.
pub fn strength_reduction(scene: &Scene, width: f64) -> Result<SrmResult, StabilityError> {
    if !scene.case.water.is_empty() {
        return Err(StabilityError::WaterInTrials);
    }
    let mut trials = Vec::new();
    let run = |f: f64, trials: &mut Vec<Trial>| -> Result<(bool, Simulation), StabilityError> {
        let (t, sim) = trial(scene, f)?;
        let failed = t.failed;
        trials.push(t);
        Ok((failed, sim))
    };
    let guess = first_guess(scene).unwrap_or(1.0);
    let (failed_at_guess, sim_guess) = run(guess, &mut trials)?;
    let mut step = 0.05;
    let (mut lo, mut hi, mut failing_sim) = if failed_at_guess {
        let (mut hi, mut sim_hi) = (guess, sim_guess);
        loop {
            let lo = hi * (1.0 - step);
            if lo < 0.05 {
                return Err(StabilityError::FailsAtAnyStrength);
            }
            let (failed, sim) = run(lo, &mut trials)?;
            if !failed {
                break (lo, hi, sim_hi);
            }
            (hi, sim_hi) = (lo, sim);
            step = (1.5 * step).min(0.5);
        }
    } else {
        let mut lo = guess;
        loop {
            let hi = lo * (1.0 + step);
            if hi > 20.0 {
                return Err(StabilityError::StandsAtAnyStrength);
            }
            let (failed, sim) = run(hi, &mut trials)?;
            if failed {
                break (lo, hi, sim);
            }
            lo = hi;
            step *= 1.5;
        }
    };
    while hi - lo > width.max(1e-9) {
        let mid = 0.5 * (lo + hi);
        let (failed, sim) = run(mid, &mut trials)?;
        if failed {
            hi = mid;
            failing_sim = sim;
        } else {
            lo = mid;
        }
    }
    let yield_match = reduced(scene, 1.0)
        .case
        .material
        .iter()
        .find_map(|m| match m {
            MaterialSpec::DruckerPrager { yield_match, .. } => Some(*yield_match),
            MaterialSpec::LinearElastic { .. } => None,
        });
    let (entry, exit, band_scale, band) = slip_band(&failing_sim);
    Ok(SrmResult {
        fos: 0.5 * (lo + hi),
        bracket: [lo, hi],
        yield_match,
        entry,
        exit,
        band_scale,
        trials,
        band,
    })
}

/// Soil within this many spacings of a side wall's particles (the first of which sit dx/2
/// behind the wall face) is not looked at for the slip band.
pub const WALL_BAND: f64 = 3.0;

/// The share of the fastest surface speed above which a surface particle belongs to the
/// sliding mass.
pub const SLIDING: f64 = 0.5;

/// Whether each point of `x` lies within `reach` of a side wall (a wall particle whose normal
/// is closer to horizontal than to vertical; floors do not count, the toe may sit on one).
fn near_side_walls(x: &[Vector2<f64>], walls: &WallSet<2>, reach: f64) -> Vec<bool> {
    let sides: Vec<Vector2<f64>> = (walls.position.iter().zip(&walls.normal))
        .filter(|(_, n)| n.x.abs() > n.y.abs())
        .map(|(p, _)| *p)
        .collect();
    if sides.is_empty() {
        return vec![false; x.len()];
    }
    let grid = CellGrid::new(&sides, reach);
    (x.iter())
        .map(|p| {
            let mut near = false;
            grid.for_each_within(&sides, p, reach, |_| near = true);
            near
        })
        .collect()
}

/// The slip band of a failing trial, where it meets the initial ground surface and the
/// largest plastic strain away from the side walls.
///
/// A slip surface bounds the mass that slides on it: its ends are the ends of the unbroken
/// run of ground-surface particles (the top of each lattice column, in the initial
/// configuration, away from the side walls) around the fastest of them that still move at the
/// end of the trial faster than [`SLIDING`] of the fastest (the settling under gravity has died
/// out by then; a failing trial is one whose sliding mass still moves). A creeping column
/// beyond a slower one is not part of the slide.
fn slip_band(sim: &Simulation) -> ([f64; 2], [f64; 2], f64, Vec<BandPoint>) {
    let soil = &sim.soil;
    let dx = sim.spacing();
    let band: Vec<BandPoint> = soil
        .initial_position
        .iter()
        .zip(&soil.plastic_strain)
        .map(|(x, &e)| ([x.x, x.y], e))
        .collect();
    let by_wall = near_side_walls(&soil.initial_position, &sim.walls, WALL_BAND * dx);
    // the ground surface: the top particle of each lattice column
    let column = |x: f64| (x / dx).floor() as i64;
    let mut top: std::collections::BTreeMap<i64, usize> = Default::default();
    for (i, (p, _)) in band.iter().enumerate().filter(|&(i, _)| !by_wall[i]) {
        let t = top.entry(column(p[0])).or_insert(i);
        if p[1] > band[*t].0[1] {
            *t = i;
        }
    }
    let surface: Vec<usize> = top.into_values().collect();
    let speeds: Vec<f64> = surface.iter().map(|&i| soil.velocity[i].norm()).collect();
    let run = sliding_run(&speeds);
    let end = |c: Option<usize>| c.map_or([f64::NAN; 2], |c| band[surface[c]].0);
    let (first, last) = (run.map(|r| r.0), run.map(|r| r.1));
    let scale = (soil.plastic_strain.iter().zip(&by_wall))
        .filter(|(_, &w)| !w)
        .map(|(&e, _)| e)
        .fold(0.0, f64::max);
    (end(first), end(last), scale, band)
}

/// The first and last index of the unbroken run of `speeds` above [`SLIDING`] of the fastest
/// finite one, around it; `None` when nothing moves (non-finite speeds never slide).
fn sliding_run(speeds: &[f64]) -> Option<(usize, usize)> {
    let finite = |c: &usize| speeds[*c].is_finite();
    let fastest = (0..speeds.len())
        .filter(finite)
        .max_by(|&a, &b| speeds[a].total_cmp(&speeds[b]))?;
    let sliding = |c: &usize| finite(c) && speeds[*c] > SLIDING * speeds[fastest];
    sliding(&fastest).then(|| {
        let first = (0..fastest).rev().take_while(sliding).last();
        let last = (fastest + 1..speeds.len()).take_while(sliding).last();
        (first.unwrap_or(fastest), last.unwrap_or(fastest))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slide_is_the_unbroken_run_of_fast_columns_around_the_fastest() {
        assert_eq!(sliding_run(&[0.0, 1.0, 0.2, 0.9]), Some((1, 1)));
        assert_eq!(sliding_run(&[0.6, 0.7, 1.0, 0.8, 0.1]), Some((0, 3)));
        assert_eq!(sliding_run(&[0.1, 0.9, 1.0]), Some((1, 2)));
        assert_eq!(sliding_run(&[0.0, 0.0]), None);
        assert_eq!(sliding_run(&[]), None);
        assert_eq!(
            sliding_run(&[f64::NAN, 0.8, 1.0, f64::NAN, 0.9]),
            Some((1, 2))
        );
    }

    fn yield_match_of(scene: &Scene) -> YieldMatch {
        match &scene.case.material[0] {
            MaterialSpec::DruckerPrager { yield_match, .. } => *yield_match,
            MaterialSpec::LinearElastic { .. } => panic!("a Drucker–Prager case"),
        }
    }

    /// Trials of non-dilatant soil take the plane-strain match and the reduced strength; a
    /// dilatant soil keeps its own match.
    #[test]
    fn trials_of_non_dilatant_soil_take_the_plane_strain_match() {
        let path = "cases/griffiths_lane_1999_ex1.toml";
        let scene = Scene::load(path.as_ref(), &[]).unwrap();
        assert_eq!(yield_match_of(&scene), YieldMatch::Bui2008);
        let trial = reduced(&scene, 2.0);
        assert_eq!(yield_match_of(&trial), YieldMatch::PlaneStrainPsi0);
        let MaterialSpec::DruckerPrager {
            cohesion,
            friction_angle,
            ..
        } = &trial.case.material[0]
        else {
            unreachable!()
        };
        assert!((cohesion - 5e3).abs() < 1e-9);
        assert!((friction_angle.to_radians().tan() - 20f64.to_radians().tan() / 2.0).abs() < 1e-12);
        let dilatant =
            Scene::load(path.as_ref(), &["material.0.dilatancy_angle=5".into()]).unwrap();
        assert_eq!(
            yield_match_of(&reduced(&dilatant, 1.2)),
            YieldMatch::Bui2008
        );
    }
}
