//! Short versions of the stability stress tests (issue 16 item 4): a body at rest must stay at
//! rest, with every particle kept, over many more steps than the other tests take.

mod common;

use geosph::integrate::Simulation;
use geosph::scene::Scene;
use std::process::Command;

#[test]
fn still_water_stays_still_for_five_seconds() {
    // the hydrostatic tank (0.5 m deep, 1250 particles) for 5 s, about 1000 steps
    let mut sim = Simulation::new(common::shipped("hydrostatic_tank", &["time.end=5.0"])).unwrap();
    let (n0, depth, g): (usize, f64, f64) = (sim.water.len(), 0.5, 9.81);
    let mut fastest: f64 = 0.0;
    while sim.time < 5.0 - 1e-9 {
        sim.step(5.0).unwrap();
        fastest = fastest.max(common::max_speed(&sim.water.velocity));
    }
    println!(
        "still water: {} steps, fastest {:.2e} √(gH)",
        sim.steps,
        fastest / (g * depth).sqrt()
    );
    assert_eq!(sim.water.len(), n0);
    assert!(
        fastest < 0.01 * (g * depth).sqrt(),
        "fastest water {fastest} m/s over the run"
    );
}

/// A cohesionless layer (φ = 30°) 1 m wide and 0.5 m deep in a box of no-slip walls, started
/// from its geostatic stress.
const LAYER: &str = r#"
[time]
end = 2.0
output_interval = 1.0
[numerics]
spacing = 0.025
[initial_stress]
kind = "geostatic"
[[material]]
name = "sand"
model = "drucker_prager"
density = 1800.0
youngs_modulus = 5e6
poisson_ratio = 0.3
cohesion = 0.0
friction_angle = 30.0
[[soil]]
material = "sand"
shape = "rectangle"
min = [0.0, 0.0]
max = [1.0, 0.5]
[[wall]]
shape = "box"
min = [-0.1, -0.1]
max = [1.1, 0.0]
normal = [0.0, 1.0]
[[wall]]
shape = "box"
min = [-0.1, 0.0]
max = [0.0, 0.7]
normal = [1.0, 0.0]
[[wall]]
shape = "box"
min = [1.0, 0.0]
max = [1.1, 0.7]
normal = [-1.0, 0.0]
"#;

#[test]
fn a_dry_granular_layer_at_rest_creeps_less_than_a_spacing() {
    let dir = common::temp_dir("granular-layer");
    let path = common::write_case(&dir, "layer", LAYER);
    let mut sim = Simulation::new(Scene::load(&path, &[]).unwrap()).unwrap();
    let n0 = sim.soil.len();
    while sim.time < 2.0 - 1e-9 {
        sim.step(2.0).unwrap();
    }
    let dx = sim.spacing();
    let creep = sim.max_displacement();
    println!(
        "granular layer: {} steps, largest displacement {:.3} dx",
        sim.steps,
        creep / dx
    );
    assert_eq!(sim.soil.len(), n0);
    assert!(creep < dx, "the layer crept {creep} m in 2 s (dx = {dx} m)");
}

#[test]
fn a_dam_break_in_a_tank_keeps_every_particle_through_the_impact() {
    // the Buchner tank at 0.02 m to the case's end (t* = 6.9: the impact on the downstream wall,
    // the run-up and the plunging jet falling back)
    let mut sim = Simulation::new(common::shipped(
        "dam_break_tank",
        &["numerics.spacing=0.02"],
    ))
    .unwrap();
    let n0 = sim.water.len();
    let end = sim.scene.case.time.end;
    while sim.time < end * (1.0 - 1e-12) {
        sim.step(end).unwrap();
    }
    let guard = sim.fluid_stage.as_ref().map_or(0, |f| f.wall_guard_hits);
    println!(
        "dam break in a tank: {} steps, {} of {n0} particles left, {} escaped, {guard} backstop hits",
        sim.steps,
        sim.water.len(),
        sim.water_escaped
    );
    assert_eq!(sim.water.len(), n0, "water lost or thrown out");
}

/// A block of soil with nothing under it falls out of the domain: the run stops itself (exit 3),
/// its message and `summary.json` name the step, the time and the first particle out (set, id,
/// position, "outside the domain"), and the frames written before stay readable.
#[test]
fn a_run_that_breaks_down_names_the_step_and_the_particle() {
    let dir = common::temp_dir("breakdown");
    let case = common::write_case(
        &dir,
        "falling_block",
        r#"
[time]
end = 1.0
output_interval = 0.05
[numerics]
spacing = 0.05
[[material]]
name = "clay"
model = "linear_elastic"
density = 2000.0
youngs_modulus = 1e6
poisson_ratio = 0.3
[[soil]]
material = "clay"
shape = "rectangle"
min = [0.0, 0.0]
max = [0.2, 0.2]
"#,
    );
    let out = dir.join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_geosph"))
        .args([
            "run",
            case.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(3));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("left the domain") && stderr.contains("soil particle"),
        "{stderr}"
    );
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(summary["exit_reason"], "particles_lost");
    let b = &summary["breakdown"];
    let (step, time) = (b["step"].as_u64().unwrap(), b["time_s"].as_f64().unwrap());
    assert_eq!(b["particle"]["set"], "soil");
    assert_eq!(b["particle"]["field"], "outside the domain");
    // without walls the domain reaches one block size (0.15 m between the outer particles'
    // centres) below them: a free fall of 0.15 m takes 0.175 s
    let y = b["particle"]["position"][1].as_f64().unwrap();
    let fall = (0.3f64 / 9.81).sqrt();
    assert!(
        y < 0.025 - 0.15 && (time - fall).abs() < 0.01,
        "y {y}, t {time}"
    );
    assert_eq!(summary["steps"].as_u64(), Some(step));
    let frame = geosph::output::read_back::frame_near(&out, "soil", "density", None);
    let last = frame.unwrap_or_else(|e| panic!("{e}"));
    assert!(
        last.time < time && last.position.len() == 16,
        "{}",
        last.time
    );
}

/// A non-finite stress is named at the particle it appeared in, not at the neighbours it
/// spreads to within the step.
#[test]
fn a_non_finite_stress_is_named_where_it_appeared() {
    let mut sim = Simulation::new(common::shipped(
        "griffiths_lane_1999_ex1",
        &["numerics.spacing=0.5"],
    ))
    .unwrap();
    let k = sim.soil.len() / 2;
    sim.soil.stress[k][(0, 1)] = f64::NAN;
    let broke = sim.step(1.0).unwrap_err();
    let culprit = broke.culprit().expect("one particle").clone();
    println!("{broke}");
    assert_eq!(broke.exit_reason(), "nan");
    assert_eq!(
        (culprit.set, culprit.id, culprit.field),
        ("soil", sim.soil.id[k], "stress")
    );
    let x0 = sim.soil.initial_position[k];
    assert_eq!(culprit.initial_position, Some([x0.x, x0.y]));
    assert_eq!(broke.at(), (sim.steps, sim.time));
}

/// A soil particle far faster than sound stops the run, named; `cfl` past 0.4 is taken only
/// with `time.allow_unstable_cfl`, and a run forced to cfl = 8 (20 times the bound) is stopped
/// (exit 3). (Measured on the Griffiths & Lane slope at 0.5 m over 2 s: at rest, 0.5 mm, up to
/// cfl = 1.5; at cfl = 2 and 4 it blows up, 4.4 and 18.8 m of displacement, yet ends with exit
/// 0: the breakdown checks miss an instability that throws particles about inside the domain
/// slower than their speed bound; cfl 3, 4.5, 6 and 8 are caught as `particles_lost`.)
#[test]
fn a_particle_faster_than_sound_is_named() {
    let scene = common::shipped("griffiths_lane_1999_ex1", &["numerics.spacing=0.5"]);
    let mut sim = Simulation::new(scene).unwrap();
    let k = 3;
    sim.soil.velocity[k].x = 1e4;
    let broke = sim.step(1.0).unwrap_err();
    assert_eq!(broke.exit_reason(), "too_fast", "{broke}");
    let culprit = broke.culprit().unwrap();
    assert_eq!((culprit.id, culprit.field), (sim.soil.id[k], "speed"));
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases/griffiths_lane_1999_ex1.toml");
    let cfl = |extra: &[&str]| {
        let mut o: Vec<String> = vec!["time.cfl=0.6".into()];
        o.extend(extra.iter().map(|s| s.to_string()));
        Scene::load(&path, &o)
    };
    assert!(cfl(&[]).unwrap_err().to_string().contains("time.cfl"));
    assert!(cfl(&["time.allow_unstable_cfl=true"]).is_ok());
    let dir = common::temp_dir("cfl8");
    let run = Command::new(env!("CARGO_BIN_EXE_geosph"))
        .args([
            "run",
            path.to_str().unwrap(),
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ])
        .args(["--set", "numerics.spacing=0.5", "--set", "time.end=2"])
        .args([
            "--set",
            "time.cfl=8",
            "--set",
            "time.allow_unstable_cfl=true",
        ])
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}
