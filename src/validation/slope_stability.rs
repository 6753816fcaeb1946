//! Factors of safety of the slope cases by Bishop's simplified method and by SPH strength
//! reduction, side by side; the published references for Griffiths & Lane (1999) and ACADS
//! EX1(a), read from `validation/data/slope_fos_references.csv`; the SPH slip band with the Bishop
//! critical circle drawn on it and the distances between their entry and exit points.

use super::references::Quoted;
use super::{Check, Paths, Section, Table, ValidationError};
use crate::output::plot::{self, ParticleField, Polyline};
use crate::scene::Scene;
use crate::stability::{bishop, section, srm};

/// The published factors of safety, one row per case.
pub const FOS_REFERENCES: &str = "slope_fos_references.csv";

/// Bishop's answer passes within this fraction of the limit-equilibrium reference.
const BISHOP_TOLERANCE: f64 = 0.03;
/// The SRM's answer passes within this fraction of the strength-reduction reference.
const SRM_TOLERANCE: f64 = 0.10;

/// A case's published factors of safety, read from [`FOS_REFERENCES`].
pub struct FosReferences {
    /// The limit-equilibrium reference (`fos_reference`).
    pub limit_equilibrium: Quoted,
    /// The finite-element strength-reduction reference (`fos_srm_reference`), where published.
    pub strength_reduction: Option<Quoted>,
}

impl FosReferences {
    /// The references of `case` (`None` for a case the table does not list).
    pub fn read(table: &Table, case: &str) -> Result<Option<Self>, ValidationError> {
        if !table.has_row(case) {
            return Ok(None);
        }
        let method = |column: &str| table.text(case, column).map(str::to_string);
        Ok(Some(FosReferences {
            limit_equilibrium: table.quote(case, "fos_reference", &method("reference_method")?)?,
            strength_reduction: table.optional_quote(
                case,
                "fos_srm_reference",
                &method("srm_reference_method")?,
            )?,
        }))
    }

    /// The checks of Bishop's and the SRM's factors of safety against these references.
    fn checks(&self, case: &str, dx: f64, bishop: f64, srm: f64) -> [Check; 2] {
        let le = &self.limit_equilibrium;
        let srm_ref = self.strength_reduction.as_ref();
        [
            Check {
                name: format!("{case} Bishop"),
                reference: le.text.clone(),
                metric: "factor of safety".into(),
                value: format!("{bishop:.3}"),
                tolerance: format!("±{}% of {}", 100.0 * BISHOP_TOLERANCE, le.written),
                pass: Some((bishop - le.value).abs() <= BISHOP_TOLERANCE * le.value),
            },
            Check {
                name: format!("{case} SRM (dx = {dx} m)"),
                reference: srm_ref.unwrap_or(le).text.clone(),
                metric: "factor of safety".into(),
                value: format!("{srm:.3}"),
                tolerance: srm_ref.map_or("—".into(), |r| {
                    format!("±{}% of {}", 100.0 * SRM_TOLERANCE, r.written)
                }),
                pass: srm_ref.map(|r| (srm - r.value).abs() <= SRM_TOLERANCE * r.value),
            },
        ]
    }
}

struct Case {
    name: &'static str,
    /// Spacing of the SPH strength reduction (full, quick).
    spacing: (f64, f64),
}

const CASES: [Case; 5] = [
    Case {
        name: "griffiths_lane_1999_ex1",
        spacing: (0.25, 0.5),
    },
    Case {
        name: "acads_ex1a",
        spacing: (0.25, 0.5),
    },
    Case {
        name: "thesis_slope2_cohesive",
        spacing: (0.2, 0.4),
    },
    Case {
        name: "thesis_slope3_foundation",
        spacing: (0.25, 0.5),
    },
    Case {
        name: "thesis_slope3_foundation_2to1",
        spacing: (0.25, 0.5),
    },
];

/// Points of the lower arc of a circle between two x values.
fn arc(c: &bishop::Circle, x0: f64, x1: f64) -> Vec<(f64, f64)> {
    (0..=100)
        .map(|k| {
            let x = x0 + (x1 - x0) * k as f64 / 100.0;
            (x, c.yc - (c.r * c.r - (x - c.xc).powi(2)).max(0.0).sqrt())
        })
        .collect()
}

pub fn validate(quick: bool, paths: &Paths) -> Result<Section, ValidationError> {
    let references = paths.reference(FOS_REFERENCES)?;
    let mut sec = Section {
        name: "slope_stability".into(),
        title: "Slope stability: Bishop and SPH strength reduction".into(),
        ..Default::default()
    };
    sec.text.push(
        "Bishop: simplified method, circular slips, grid-and-refinement search of the centre \
         (`src/stability/bishop.rs`). SRM: tan φ and c divided by F, each trial brought to rest by \
         the gravity ramp; failed when its kinetic energy at the end of the hold is still above 1% of \
         its peak during the ramp; the soil's Drucker–Prager surface the exact plane-strain \
         Mohr–Coulomb match (α = sin φ/3, k = c cos φ, ψ = 0); bisection from Bishop's factor to \
         a bracket narrower than 0.005 (`src/stability/srm.rs`). \
         The failure criterion (`src/stability/failure.rs`, the thesis slopes' verdict) judges \
         each trial's end state beside the kinetic-energy test; the table counts the trials on \
         which the two agree. \
         Slip band: particles whose plastic strain exceeds a tenth of its maximum in the failing \
         trial nearest to F, drawn in the initial configuration."
            .into(),
    );
    let mut rows = vec![
        "| case | Bishop F | SRM F | SRM / Bishop | SRM bracket | SRM spacing (m) | SRM trials | trials the failure criterion judges alike | entry distance (m) | exit distance (m) |".to_string(),
        "|---|---|---|---|---|---|---|---|---|---|".to_string(),
    ];
    for case in &CASES {
        let dx = if quick {
            case.spacing.1
        } else {
            case.spacing.0
        };
        let run_error = |e: &dyn std::fmt::Display| ValidationError::run(case.name, e);
        let scene = Scene::load(&paths.case(case.name), &[format!("numerics.spacing={dx}")])
            .map_err(|e| run_error(&e))?;
        let section = section::section_of(&scene).map_err(|e| run_error(&e))?;
        let b = bishop::critical_circle(&section, &bishop::default_search(&section))
            .ok_or_else(|| run_error(&"no Bishop circle"))?;
        let s = srm::strength_reduction(&scene, srm::BRACKET_WIDTH).map_err(|e| run_error(&e))?;
        let entry_distance = (s.entry[0] - b.entry[0]).hypot(s.entry[1] - b.entry[1]);
        let exit_distance = (s.exit[0] - b.exit[0]).hypot(s.exit[1] - b.exit[1]);
        let alike = (s.trials.iter())
            .filter(|t| t.failed == t.criterion.failed)
            .count();
        rows.push(format!(
            "| {} | {:.3} | {:.3} | {:.3} | [{:.4}, {:.4}] | {dx} | {} | {alike} of {} | {entry_distance:.2} | {exit_distance:.2} |",
            case.name,
            b.fos,
            s.fos,
            s.fos / b.fos,
            s.bracket[0],
            s.bracket[1],
            s.trials.len(),
            s.trials.len()
        ));
        if let Some(r) = FosReferences::read(&references, case.name)? {
            sec.checks.extend(r.checks(case.name, dx, b.fos, s.fos));
        }
        let xs: Vec<f64> = s.band.iter().map(|(p, _)| p[0]).collect();
        let ys: Vec<f64> = s.band.iter().map(|(p, _)| p[1]).collect();
        let eps: Vec<f64> = s.band.iter().map(|(_, e)| *e).collect();
        let pmax = eps.iter().copied().fold(1e-9, f64::max);
        let file = format!("{}_slip_band_over_bishop.png", case.name);
        let caption = format!(
            "{}: SPH slip band (plastic strain at F = {:.3}) with the Bishop critical circle \
             (red, F = {:.3})",
            case.name, s.bracket[1], b.fos
        );
        let circle = Polyline {
            label: format!("Bishop circle, F = {:.3}", b.fos),
            points: arc(&b.circle, b.entry[0], b.exit[0]),
            colour: (200, 30, 30),
            dashed: false,
        };
        plot::particle_field(
            paths.figures().join(&file),
            &ParticleField {
                title: &caption,
                xs: &xs,
                ys: &ys,
                values: &eps,
                spacing: dx,
                colour_label: "plastic strain (-)",
                range: Some((0.0, pmax)),
                background: &[],
                lines: std::slice::from_ref(&circle),
            },
        )?;
        let overlay = format!("{}_bishop_circle.png", case.name);
        plot::shapes_overlay(
            paths.figures().join(&overlay),
            &format!(
                "{}: Bishop critical circle and SPH slip-band ends",
                case.name
            ),
            &[plot::ShapeLayer {
                label: "soil (initial)",
                xs: &xs,
                ys: &ys,
                colour: (200, 200, 200),
                spacing: dx,
            }],
            &[
                circle,
                Polyline {
                    label: format!("SRM band ends, F = {:.3}", s.fos),
                    points: vec![(s.entry[0], s.entry[1]), (s.exit[0], s.exit[1])],
                    colour: (30, 60, 200),
                    dashed: true,
                },
            ],
        )?;
        sec.figures.push((format!("figures/{file}"), caption));
        sec.figures.push((
            format!("figures/{overlay}"),
            format!(
                "{}: Bishop circle (red) and the ends of the SPH slip band (blue)",
                case.name
            ),
        ));
    }
    sec.text.push(rows.join("\n"));
    Ok(sec)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn references(case: &str) -> FosReferences {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/data");
        let table = Table::read(&path.join(FOS_REFERENCES)).unwrap();
        FosReferences::read(&table, case).unwrap().unwrap()
    }

    #[test]
    fn griffiths_lane_checks_are_built_on_the_published_values() {
        let r = references("griffiths_lane_1999_ex1");
        assert_eq!(r.limit_equilibrium.value, 1.38);
        assert!(r.limit_equilibrium.text.contains("Griffiths & Lane (1999)"));
        let srm = r.strength_reduction.as_ref().unwrap();
        assert_eq!(srm.value, 1.4);
        // inside and just outside the tolerances, which quote the values read
        let [bishop, s] = r.checks("g", 0.5, 1.38 * 1.029, 1.4 * 1.099);
        assert_eq!((bishop.pass, s.pass), (Some(true), Some(true)));
        assert_eq!(
            (bishop.tolerance.as_str(), s.tolerance.as_str()),
            ("±3% of 1.38", "±10% of 1.4")
        );
        let [bishop, s] = r.checks("g", 0.5, 1.38 * 0.969, 1.4 * 0.899);
        assert_eq!((bishop.pass, s.pass), (Some(false), Some(false)));
    }

    #[test]
    fn acads_has_no_strength_reduction_reference() {
        let r = references("acads_ex1a");
        assert_eq!(r.limit_equilibrium.value, 1.0);
        assert!(r.limit_equilibrium.text.starts_with("1.00, referee value"));
        let [bishop, s] = r.checks("a", 0.5, 1.0, 5.0);
        assert_eq!((bishop.pass, s.pass), (Some(true), None));
        assert_eq!(bishop.tolerance, "±3% of 1.00");
        assert!(s.reference.contains("ACADS"));
    }
}
