//! Factor of safety: Bishop on the shipped slope cases, SPH strength reduction on the Griffiths &
//! Lane slope at a coarse spacing, and the refusal for cohesionless vertical faces.

mod common;

use geosph::scene::YieldMatch;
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
    let r = srm::strength_reduction(&scene, srm::BRACKET_WIDTH).unwrap();
    assert_eq!(r.yield_match, Some(YieldMatch::PlaneStrainPsi0));
    println!(
        "SRM at 0.5 m: F = {} {:?}, {} trials",
        r.fos,
        r.bracket,
        r.trials.len()
    );
    // a trial that came to rest stands by the failure criterion too (a real standing slope);
    // the failing trials' slide is too short for it (cm against 5% of H = 0.5 m)
    for t in &r.trials {
        println!(
            "  F = {:.4}: kinetic energy {}, criterion {:?}",
            t.factor, t.failed, t.criterion
        );
        assert!(t.failed || !t.criterion.failed, "{t:?}");
    }
    let table = common::validation_paths()
        .reference(FOS_REFERENCES)
        .unwrap();
    let reference = FosReferences::read(&table, "griffiths_lane_1999_ex1")
        .unwrap()
        .and_then(|r| r.strength_reduction)
        .unwrap()
        .value;
    assert!(
        (r.fos - reference).abs() <= 0.1 * reference,
        "F = {} ({:?}) against {reference}",
        r.fos,
        r.bracket
    );
    assert!(r.trials.iter().any(|t| t.failed) && r.trials.iter().any(|t| !t.failed));
    // the sliding mass reaches the surface behind the crest, within 2.5 m of where Bishop's
    // critical circle does (x = 9.5 m; 8.2 m measured), and exits near the toe (x = 32 m)
    assert!(
        (7.0..12.0).contains(&r.entry[0]) && r.exit[0] > 28.0,
        "entry {:?} exit {:?}",
        r.entry,
        r.exit
    );
}

/// A slope case with a water table gives Bishop its phreatic surface, the dry unit weight
/// (1 − n) ρs g above it and the saturated one below (the dry Griffiths & Lane slope's): the
/// water-table slope's F is the dry slope's lowered by the pore pressure. Still water over the
/// whole slope (`submerged_slope`) gives the factor of the submerged unit weight; water that
/// does not span the soil is refused, and so is water in the SPH strength reduction.
#[test]
fn bishop_takes_the_cases_water_level_and_refuses_other_free_water() {
    let dry = section::section_of(&common::shipped("griffiths_lane_1999_ex1", &[])).unwrap();
    let wet = section::section_of(&common::shipped("water_table_slope", &[])).unwrap();
    assert!(wet.phreatic_line.is_some());
    let (gamma_sat, gamma_w) = (
        wet.layers[0].saturated_unit_weight.unwrap(),
        wet.unit_weight_water,
    );
    assert!((gamma_sat / dry.layers[0].unit_weight - 1.0).abs() < 1e-3);
    assert!((wet.layers[0].unit_weight / (gamma_sat - 0.4 * gamma_w) - 1.0).abs() < 1e-9);
    let f = |s: &bishop::SlopeSection| {
        bishop::critical_circle(s, &bishop::default_search(s))
            .unwrap()
            .fos
    };
    let (f_dry, f_wet) = (f(&dry), f(&wet));
    assert!(f_wet < 0.8 * f_dry, "wet {f_wet} vs dry {f_dry}");
    let submerged = section::section_of(&common::shipped("submerged_slope", &[])).unwrap();
    let mut buoyant = submerged.clone();
    buoyant.phreatic_line = None;
    buoyant.layers[0].unit_weight = gamma_sat - gamma_w;
    buoyant.layers[0].saturated_unit_weight = None;
    let (f_submerged, f_buoyant) = (f(&submerged), f(&buoyant));
    println!("Bishop: dry {f_dry:.4}, water table {f_wet:.4}, submerged {f_submerged:.4}, γ' {f_buoyant:.4}");
    assert!(
        (f_submerged / f_buoyant - 1.0).abs() < 1e-4,
        "{f_submerged} vs {f_buoyant}"
    );
    let reservoir = common::shipped("submerged_slope", &["water.0.min=[20.0, 0.0]"]);
    let err = section::section_of(&reservoir).unwrap_err().to_string();
    assert!(err.contains("free water"), "{err}");
    let err = srm::strength_reduction(
        &common::shipped("water_table_slope", &[]),
        srm::BRACKET_WIDTH,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("water"), "{err}");
}

/// `geosph fos --pore-pressure-from DIR[:TIME]` reads a coupled run's water frame: at t = 0 the
/// run's pressure is still zero everywhere (the solve has not run), so F is that of the
/// section without pore water (γw = 0: no pond, no u); at the end it holds the run's u, and F
/// is near the hydrostatic answer (the sampled field of a hydrostatic u reproduces it exactly:
/// `bishop::tests`, `pore_field::tests`).
#[test]
fn fos_reads_the_pore_pressure_of_a_coupled_run() {
    let dir = common::temp_dir("fos_pore_pressure_from");
    let out = dir.to_str().unwrap();
    let case = "cases/submerged_slope.toml";
    let end = [
        "--set",
        "time.end=0.05",
        "--set",
        "time.output_interval=0.05",
    ];
    common::geosph(&[&["run", case, "--quiet", "--out", out][..], &end[..]].concat());
    let fos = |from: &str| -> serde_json::Value {
        let stdout = common::geosph(&["fos", case, "--pore-pressure-from", from]).stdout;
        serde_json::from_slice(&stdout).unwrap()
    };
    let (start, last) = (fos(&format!("{out}:0")), fos(out));
    assert_eq!(start["pore_pressure_from"]["time"].as_f64(), Some(0.0));
    assert_eq!(last["pore_pressure_from"]["time"].as_f64(), Some(0.05));
    let scene = common::shipped("submerged_slope", &[]);
    let mut no_water = section::section_of(&scene).unwrap();
    let hydrostatic = bishop::critical_circle(&no_water, &bishop::default_search(&no_water))
        .unwrap()
        .fos;
    no_water.unit_weight_water = 0.0;
    let unloaded = bishop::critical_circle(&no_water, &bishop::default_search(&no_water))
        .unwrap()
        .fos;
    let (f_start, f_last) = (
        start["fos"].as_f64().unwrap(),
        last["fos"].as_f64().unwrap(),
    );
    println!("F: run's u at 0 {f_start:.4} (no water {unloaded:.4}), at 0.05 s {f_last:.4} (hydrostatic {hydrostatic:.4})");
    assert!(
        (f_start / unloaded - 1.0).abs() < 1e-9,
        "{f_start} vs {unloaded}"
    );
    assert!(
        (f_last / hydrostatic - 1.0).abs() < 0.05,
        "{f_last} vs {hydrostatic}"
    );
    let missing = Command::new(env!("CARGO_BIN_EXE_geosph"))
        .args([
            "fos",
            case,
            "--pore-pressure-from",
            &format!("{out}/nowhere"),
        ])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("cannot read the run"));
}
