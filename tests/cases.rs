//! Every shipped case parses, builds its particles and runs a few steps without NaN; the thesis
//! slopes have the thesis's soil particle counts.

mod common;

use geosph::integrate::Simulation;
use geosph::scene::Scene;
use std::path::PathBuf;

fn case_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_case_runs_a_few_steps() {
    let files = case_files();
    assert!(files.len() >= 5, "{files:?}");
    for path in files {
        let scene = Scene::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(scene).unwrap_or_else(|e| panic!("{e}"));
        assert!(!sim.soil.is_empty() || !sim.walls.is_empty());
        for _ in 0..10 {
            sim.step(f64::INFINITY)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
        assert!(sim
            .soil
            .stress
            .iter()
            .all(|s| s.iter().all(|v| v.is_finite())));
        assert!(sim.time > 0.0);
    }
}

#[test]
fn thesis_slopes_have_the_thesis_particle_counts() {
    for (name, soil) in [
        ("thesis_slope1_granular", 3200),
        ("thesis_slope2_cohesive", 3725),
        ("thesis_slope3_foundation", 7100),
        ("thesis_slope3_foundation_2to1", 7120),
    ] {
        let sim = Simulation::new(common::shipped(name, &[])).unwrap();
        assert_eq!(sim.soil.len(), soil, "{name}");
        // every wall is at least as deep as the kernel support (2h = 2.4 dx): 4 layers
        assert!(
            sim.walls.len() > 1000,
            "{name}: {} wall particles",
            sim.walls.len()
        );
    }
}

#[test]
fn stress_free_granular_slope_survives_its_first_steps() {
    // c = 0 soil starting stress-free sits at the cone apex: the 0/0 there must not give NaN
    let mut sim = Simulation::new(common::shipped("thesis_slope1_granular", &[])).unwrap();
    for _ in 0..200 {
        sim.step(f64::INFINITY).unwrap();
    }
    assert!(
        sim.soil.stress.iter().all(|s| s.trace() <= 1e-6),
        "no tensile mean stress"
    );
}
