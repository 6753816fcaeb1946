//! Bad case files are refused before anything runs: a message naming the file, the key and the
//! reason; exit code 2; nothing written.

mod common;

use std::process::Command;

const GOOD: &str = r#"
[time]
end = 0.1
output_interval = 0.05
[numerics]
spacing = 0.05
[[material]]
name = "sand"
model = "drucker_prager"
density = 2000.0
youngs_modulus = 1e6
poisson_ratio = 0.3
cohesion = 0.0
friction_angle = 30.0
[[soil]]
material = "sand"
shape = "rectangle"
min = [0.0, 0.0]
max = [0.5, 0.5]
[[wall]]
shape = "box"
min = [-0.2, -0.2]
max = [1.0, 0.0]
normal = [0.0, 1.0]
"#;

/// (name, edit of the good case, text the message must contain)
fn bad_cases() -> Vec<(&'static str, String, &'static str)> {
    let replace = |from: &str, to: &str| {
        assert!(GOOD.contains(from), "{from}");
        GOOD.replacen(from, to, 1)
    };
    // the good case's sand made porous, geostatic, with a phreatic surface `surface`
    let phreatic = |surface: &str| {
        replace(
            "density = 2000.0",
            "porosity = 0.4\nhydraulic_conductivity = 1e-4\ngrain_density = 2650.0",
        )
        .replace(
            "[[wall]]",
            &format!(
                "[initial_stress]\nkind = \"geostatic\"\n[[water]]\nshape = \"phreatic\"\n\
                 surface = {surface}\n[[wall]]"
            ),
        )
    };
    vec![
        (
            "unknown_key",
            replace("end = 0.1", "end = 0.1\nfinish = 3"),
            "`time.finish`",
        ),
        (
            "missing_key",
            replace("spacing = 0.05\n", ""),
            "`numerics.spacing`: missing field `spacing`",
        ),
        (
            // inside an internally tagged table (serde buffers it, the path stops at it)
            "missing_nested_key",
            replace("youngs_modulus = 1e6\n", ""),
            "`material.0.youngs_modulus`: missing field `youngs_modulus`",
        ),
        (
            "wrong_type",
            replace("end = 0.1", "end = \"soon\""),
            "`time.end`: invalid type",
        ),
        ("syntax", replace("[time]", "[time"), "TOML"),
        (
            "negative_spacing",
            replace("spacing = 0.05", "spacing = -0.05"),
            "numerics.spacing",
        ),
        ("zero_end", replace("end = 0.1", "end = 0.0"), "time.end"),
        (
            // 0.49 m² (soil and wall box) at 0.1 mm is 4.9e7 particles: refused before any lattice
            "too_many_particles",
            replace("spacing = 0.05", "spacing = 0.0001"),
            "`numerics.spacing`: would build about 4.90e7 particles",
        ),
        (
            "output_after_end",
            replace("output_interval = 0.05", "output_interval = 5.0"),
            "time.output_interval",
        ),
        (
            "cfl_too_large",
            replace("end = 0.1", "end = 0.1\ncfl = 0.9"),
            "time.cfl",
        ),
        (
            "poisson_half",
            replace("poisson_ratio = 0.3", "poisson_ratio = 0.5"),
            "material.0.poisson_ratio",
        ),
        (
            "negative_modulus",
            replace("youngs_modulus = 1e6", "youngs_modulus = -1e6"),
            "material.0.youngs_modulus",
        ),
        (
            "friction_90",
            replace("friction_angle = 30.0", "friction_angle = 95.0"),
            "material.0.friction_angle",
        ),
        (
            "dilatancy_above_friction",
            replace(
                "friction_angle = 30.0",
                "friction_angle = 30.0\ndilatancy_angle = 40.0",
            ),
            "dilatancy_angle",
        ),
        (
            "unknown_material",
            replace("material = \"sand\"", "material = \"clay\""),
            "soil.0.material",
        ),
        (
            "empty_rectangle",
            replace("max = [0.5, 0.5]", "max = [0.0, 0.5]"),
            "soil.0.max",
        ),
        (
            "tiny_shape",
            replace("max = [0.5, 0.5]", "max = [0.01, 0.01]"),
            "soil.0.shape",
        ),
        (
            "unknown_kernel",
            replace("spacing = 0.05", "spacing = 0.05\nkernel = \"gaussian\""),
            "`numerics.kernel`: unknown variant `gaussian`",
        ),
        (
            "wall_normal",
            replace("normal = [0.0, 1.0]", "normal = [0.5, 0.5]"),
            "wall.0.normal",
        ),
        // the elastic K0 = ν/(1 − ν) of ν = 0.3 lies outside the φ = 30° cone at c = 0
        (
            "elastic_k0_outside_yield",
            replace(
                "[[material]]",
                "[initial_stress]\nkind = \"geostatic\"\nk0 = 0.4286\n[[material]]",
            ),
            "initial_stress.k0",
        ),
        (
            "stray_ramp_key",
            replace(
                "[[material]]",
                "[initial_stress]\nkind = \"stress_free\"\nramp_time = 1.0\n[[material]]",
            ),
            "`initial_stress.ramp_time`: unknown field",
        ),
        (
            "no_strength",
            replace("friction_angle = 30.0", "friction_angle = 0.0"),
            "no strength",
        ),
        (
            "density_correction_tolerance",
            replace(
                "spacing = 0.05",
                "spacing = 0.05\n[numerics.fluid]\ndensity_correction_tolerance = 0.0",
            ),
            "numerics.fluid.density_correction_tolerance",
        ),
        (
            "unknown_shape",
            replace("shape = \"rectangle\"", "shape = \"circle\""),
            "`soil.0.shape`: unknown variant `circle`",
        ),
        // the full dotted key inside nested tables, tagged tables and arrays of tables
        (
            "nested_unknown_key",
            replace(
                "spacing = 0.05",
                "spacing = 0.05\n[numerics.fluid]\ncg_tolerence = 1e-8",
            ),
            "`numerics.fluid.cg_tolerence`: unknown field",
        ),
        (
            "nested_wrong_type",
            replace("cohesion = 0.0", "cohesion = \"none\""),
            "`material.0.cohesion`: invalid type",
        ),
        (
            // two keys of one tagged table with the same fault: one of them is named, not the tag
            "two_wrong_types",
            replace(
                "cohesion = 0.0\nfriction_angle = 30.0",
                "cohesion = \"none\"\nfriction_angle = \"none\"",
            ),
            "`material.0.friction_angle`: invalid type",
        ),
        (
            "probe_field_variant",
            replace(
                "[[wall]]",
                "[[probe]]\nkind = \"field_at\"\nname = \"p\"\nfield = \"stress_yx\"\n\
                 point = [0.1, 0.1]\n[[wall]]",
            ),
            "`probe.0.field`: unknown variant `stress_yx`",
        ),
        (
            "missing_density",
            replace("density = 2000.0\n", ""),
            "`material.0.density`: is missing",
        ),
        (
            "porosity_out_of_range",
            replace(
                "density = 2000.0",
                "porosity = 1.2\nhydraulic_conductivity = 1e-4\ngrain_density = 2650.0",
            ),
            "`material.0.porosity`: must lie in (0, 1)",
        ),
        (
            "conductivity_not_positive",
            replace(
                "density = 2000.0",
                "porosity = 0.4\nhydraulic_conductivity = 0.0\ngrain_density = 2650.0",
            ),
            "`material.0.hydraulic_conductivity`: must be a positive number",
        ),
        (
            "pores_incomplete",
            replace("density = 2000.0", "porosity = 0.4"),
            "`material.0.hydraulic_conductivity`: is missing",
        ),
        (
            "density_with_pores",
            replace(
                "density = 2000.0",
                "density = 2000.0\nporosity = 0.4\nhydraulic_conductivity = 1e-4\n\
                 grain_density = 2650.0",
            ),
            "`material.0.density`: must be left out of a porous material",
        ),
        (
            // saturated soil starts drained: from its buoyant geostatic stress
            "porous_soil_not_geostatic",
            replace(
                "density = 2000.0",
                "porosity = 0.4\nhydraulic_conductivity = 1e-4\ngrain_density = 2650.0",
            )
            .replace(
                "[[wall]]",
                "[[water]]\nshape = \"rectangle\"\nmin = [0.0, 0.0]\nmax = [0.5, 0.6]\n[[wall]]",
            ),
            "`initial_stress.kind`: must be \"geostatic\" for porous soil under water",
        ),
        (
            // a no-slip side wall beside saturated soil that may move is not supported yet
            "no_slip_beside_saturated_soil",
            replace("normal = [0.0, 1.0]", "normal = [1.0, 0.0]")
                .replacen(
                    "density = 2000.0",
                    "porosity = 0.4\nhydraulic_conductivity = 1e-4\ngrain_density = 2650.0",
                    1,
                )
                .replace(
                    "[[wall]]",
                    "[initial_stress]\nkind = \"geostatic\"\n[[water]]\nshape = \"rectangle\"\n\
                 min = [0.0, 0.0]\nmax = [0.5, 0.6]\n[[wall]]",
                ),
            "`wall`: the no-slip wall at",
        ),
        (
            // a phreatic surface must be a polyline y(x)
            "phreatic_not_a_function_of_x",
            phreatic("[[0.3, 0.2], [0.1, 0.3]]"),
            "`water.0.surface`: must be at least two finite points",
        ),
        (
            // ... over the porous soil
            "phreatic_outside_the_soil",
            phreatic("[[2.0, 0.2], [3.0, 0.3]]"),
            "`water.0.surface`: spans x = 2 to 3 m, outside the porous soil",
        ),
        (
            // ... with some of it below
            "phreatic_below_the_soil",
            phreatic("[[0.0, -0.1], [0.5, -0.1]]"),
            "`water.0.surface`: lies below all the porous soil",
        ),
        (
            // ... of porous soil
            "phreatic_without_porous_soil",
            GOOD.replace(
                "[[wall]]",
                "[[water]]\nshape = \"phreatic\"\nsurface = [[0.0, 0.3], [0.5, 0.3]]\n[[wall]]",
            ),
            "`water.0.shape`: a phreatic surface needs porous soil to saturate",
        ),
        (
            "discharge_segment_too_short",
            GOOD.replace(
                "[[wall]]",
                "[[water]]\nshape = \"rectangle\"\nmin = [0.6, 0.0]\nmax = [0.9, 0.3]\n\
                 [[probe]]\nkind = \"discharge\"\nname = \"q\"\nfrom = [0.7, 0.1]\n\
                 to = [0.75, 0.1]\n[[wall]]",
            ),
            "`probe.0.to`: the segment is",
        ),
        (
            "hydrostatic_level_not_finite",
            replace(
                "[[material]]",
                "[physics]\nhydrostatic_level = nan\n[[material]]",
            ),
            "`physics.hydrostatic_level`: must be a finite height",
        ),
        (
            "sieve_without_soil",
            replace("[[soil]]\nmaterial = \"sand\"", "[[water]]")
                .replace("normal = [0.0, 1.0]", "normal = [0.0, 1.0]\nsieve = true"),
            "`wall.0.sieve`: a sieve holds the soil and lets the water through",
        ),
        (
            "sieve_without_water",
            replace("normal = [0.0, 1.0]", "normal = [0.0, 1.0]\nsieve = true"),
            "`wall.0.sieve`: a sieve holds the soil and lets the water through",
        ),
        (
            "syntax_line_column",
            replace("cohesion = 0.0", "cohesion = 0.0 kPa"),
            "syntax_line_column.toml:13:12: not valid TOML",
        ),
    ]
}

#[test]
fn bad_case_files_are_refused_with_exit_code_2_and_nothing_written() {
    let dir = common::temp_dir("bad-input");
    let exe = env!("CARGO_BIN_EXE_geosph");
    // the good case itself runs (so each failure below comes from its one edit)
    let good = common::write_case(&dir, "good", GOOD);
    common::geosph(&["check", good.to_str().unwrap()]);
    let cases = bad_cases();
    assert!(cases.len() >= 10);
    for (name, text, expected) in cases {
        let path = common::write_case(&dir, name, &text);
        let out_dir = dir.join(format!("out_{name}"));
        for command in ["run", "check"] {
            let mut cmd = Command::new(exe);
            cmd.arg(command).arg(&path);
            if command == "run" {
                cmd.arg("--out").arg(&out_dir).arg("--quiet");
            }
            let output = cmd.output().unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert_eq!(
                output.status.code(),
                Some(2),
                "{name} ({command}): {stderr}"
            );
            assert!(
                stderr.contains(&format!("{name}.toml")),
                "{name}: file not named: {stderr}"
            );
            assert!(
                stderr.contains(expected),
                "{name}: `{expected}` not in: {stderr}"
            );
            assert!(!out_dir.exists(), "{name}: output was written");
        }
    }
}

#[test]
fn a_missing_file_is_bad_input() {
    let output = Command::new(env!("CARGO_BIN_EXE_geosph"))
        .args(["check", "/nonexistent/case.toml"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("cannot read"));
}

/// `geosph check <case> --set <override>`: exit code and stderr.
fn check_with(path: &std::path::Path, set: &str) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_geosph"))
        .arg("check")
        .arg(path)
        .args(["--set", set])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    (output.status.code(), stderr)
}

#[test]
fn overrides_keep_the_line_and_column_and_get_full_keys() {
    let dir = common::temp_dir("bad-input-set");
    let broken = common::write_case(&dir, "broken", &GOOD.replacen("[time]", "[time", 1));
    let (code, stderr) = check_with(&broken, "time.end=0.2");
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("broken.toml:2:"), "{stderr}");
    let good = common::write_case(&dir, "good", GOOD);
    for (set, expected) in [
        (
            "material.0.cohesion=strong",
            "`material.0.cohesion`: invalid type",
        ),
        (
            "numerics.fluid.typo=1",
            "`numerics.fluid.typo`: unknown field",
        ),
        (
            "soil.3.material=sand",
            "--set `soil.3.material`: index beyond",
        ),
    ] {
        let (code, stderr) = check_with(&good, set);
        assert_eq!(code, Some(2), "{set}: {stderr}");
        assert!(
            stderr.contains("good.toml") && stderr.contains(expected),
            "{set}: {stderr}"
        );
    }
}
