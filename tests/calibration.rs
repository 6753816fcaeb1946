//! The calibration table (`validation/data/calibration.csv`) lists every constant chosen by a
//! validation case's error; these tests keep it equal to the code, so a retuned constant cannot
//! leave the table (and the report's "tuned on this case" labels) behind.

mod common;

use geosph::fluid::{density_correction, free_surface};
use geosph::scene::FluidNumerics;
use geosph::validation::calibration::Calibration;

#[test]
fn calibration_table_matches_the_code() {
    let table = Calibration::read(&common::validation_paths()).unwrap();
    let defaults = FluidNumerics::default();
    let code: [(&str, f64); 10] = [
        ("scan_band_top", free_surface::SCAN_BAND_TOP),
        (
            "free_surface_density_ratio",
            defaults.free_surface_density_ratio,
        ),
        (
            "density_constraint_cg_iterations",
            density_correction::CG_ITERATIONS as f64,
        ),
        ("density_constraint_max_move", density_correction::MAX_MOVE),
        (
            "density_constraint_steps",
            f64::from(defaults.density_correction_iterations),
        ),
        (
            "density_constraint_tolerance",
            defaults.density_correction_tolerance,
        ),
        (
            "max_escaped_fraction",
            geosph::integrate::MAX_ESCAPED_FRACTION,
        ),
        ("blend_weight", defaults.blend_weight),
        ("contact_layer", geosph::fluid::walls::CONTACT_LAYER),
        ("max_energy_gain", geosph::integrate::MAX_ENERGY_GAIN),
    ];
    for (name, value) in code {
        assert_eq!(table.value(name).unwrap(), value, "{name}");
    }
    assert_eq!(
        table.value("push_back_layer").unwrap(),
        geosph::fluid::walls::PUSH_BACK_LAYER
    );
    assert_eq!(
        table.value("shift_wall_layer").unwrap(),
        geosph::fluid::walls::SHIFT_WALL_LAYER
    );
    // every row is checked above: a row added to the table needs its line here
    assert_eq!(table.count(), code.len() + 2);
}

#[test]
fn a_check_on_a_tuning_case_is_labelled_calibration() {
    let table = Calibration::read(&common::validation_paths()).unwrap();
    let mm = table.label("dam_break_martin_moyce");
    assert!(
        mm.starts_with("calibration") && mm.contains("scan_band_top"),
        "{mm}"
    );
    // a case listed second in tuned_on counts too
    assert!(table
        .tuned_on("dam_break_tank")
        .contains(&"push_back_layer".to_string()));
    assert_eq!(table.label("dam_break_1x2"), "case not used for tuning");
}
