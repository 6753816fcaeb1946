//! Factor of safety: Bishop on the shipped slope cases, SPH strength reduction on the Griffiths &
//! Lane slope at a coarse spacing, and the refusal for cohesionless vertical faces.

mod common;

use geosph::stability::{bishop, section, srm};
use geosph::validation::slope_stability::{FosReferences, FOS_REFERENCES};
use std::process::Command;

#[test]
fn fos_command_prints_the_bishop_json_for_the_shipped_references() {
    let table = common::validation_paths()
        .reference(FOS_REFERENCES)
        .unwrap();
    for case in ["griffiths_lane_1999_ex1", "acads_ex1a"] {
        let reference = FosReferences::read(&table, case)
            .unwrap()
            .unwrap()
            .limit_equilibrium
            .value;
        let path = format!("{}/cases/{case}.toml", env!("CARGO_MANIFEST_DIR"));
        let out = common::geosph(&["fos", &path, "--method", "bishop"]);
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(json["method"], "bishop");
        let fos = json["fos"].as_f64().unwrap();
        assert!((fos - reference).abs() <= 0.03 * reference, "{case}: {fos}");
        for key in ["xc", "yc", "r"] {
            assert!(
                json["circle"][key].as_f64().is_some(),
                "{case}: circle.{key}"
            );
        }
        assert!(json["entry_x"].as_f64().unwrap() < json["exit_x"].as_f64().unwrap());
    }
}

#[test]
fn cohesionless_vertical_faces_get_a_message_not_a_number() {
    for case in ["thesis_slope1_granular", "bui2008_collapse"] {
        let err = section::section_of(&common::shipped(case, &[]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("cohesionless"), "{case}: {err}");
        let path = format!("{}/cases/{case}.toml", env!("CARGO_MANIFEST_DIR"));
        let out = Command::new(env!("CARGO_BIN_EXE_geosph"))
            .args(["fos", &path])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn thesis_45_degree_slopes_have_bishop_factors_below_one_and_the_2to1_above() {
    for (case, below_one) in [
        ("thesis_slope2_cohesive", true),
        ("thesis_slope3_foundation", true),
        ("thesis_slope3_foundation_2to1", false),
    ] {
        let sec = section::section_of(&common::shipped(case, &[])).unwrap();
        let r = bishop::critical_circle(&sec, &bishop::default_search(&sec)).unwrap();
        assert_eq!(r.fos < 1.0, below_one, "{case}: F = {}", r.fos);
    }
}

#[test]
fn strength_reduction_on_griffiths_lane_at_coarse_spacing() {
    let scene = common::shipped("griffiths_lane_1999_ex1", &["numerics.spacing=0.5"]);
    let r = srm::strength_reduction(&scene, 0.02).unwrap();
    assert!(
        (r.fos - 1.4).abs() <= 0.1 * 1.4,
        "F = {} ({:?})",
        r.fos,
        r.bracket
    );
    assert!(r.trials.iter().any(|t| t.failed) && r.trials.iter().any(|t| !t.failed));
    // the slip band reaches the surface behind the crest and exits near the toe (x = 32 m)
    assert!(
        r.entry[0] < 12.0 && r.exit[0] > 26.0,
        "entry {:?} exit {:?}",
        r.entry,
        r.exit
    );
}

/// A slope case with a water table gives Bishop its phreatic surface and saturated unit weight:
/// the water-table slope's F is the dry slope's lowered by the pore pressure (the same section
/// with the line by hand, `bishop::tests::phreatic_line_lowers_fos`, gives 1.03 against 1.38);
/// free water over a slope is refused, and so is water in the SPH strength reduction.
#[test]
fn bishop_takes_the_cases_phreatic_surface_and_refuses_free_water() {
    let dry = section::section_of(&common::shipped("griffiths_lane_1999_ex1", &[])).unwrap();
    let wet = section::section_of(&common::shipped("water_table_slope", &[])).unwrap();
    assert!(wet.phreatic_line.is_some());
    assert!((wet.layers[0].unit_weight / dry.layers[0].unit_weight - 1.0).abs() < 1e-3);
    let f = |s: &bishop::SlopeSection| {
        bishop::critical_circle(s, &bishop::default_search(s))
            .unwrap()
            .fos
    };
    let (f_dry, f_wet) = (f(&dry), f(&wet));
    assert!(f_wet < 0.8 * f_dry, "wet {f_wet} vs dry {f_dry}");
    let submerged = common::shipped("submerged_slope", &[]);
    let err = section::section_of(&submerged).unwrap_err().to_string();
    assert!(err.contains("free water"), "{err}");
    let err = srm::strength_reduction(&common::shipped("water_table_slope", &[]), 0.02)
        .unwrap_err()
        .to_string();
    assert!(err.contains("water"), "{err}");
}
