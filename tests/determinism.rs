//! The same case gives the same numbers with 1 and 2 threads, run to run.

mod common;

use geosph::integrate::Simulation;

fn run(threads: usize) -> Vec<f64> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            let scene = common::shipped(
                "thesis_slope2_cohesive",
                &[
                    "initial_stress.kind=\"gravity_ramp\"",
                    "initial_stress.ramp_time=0.05",
                    "initial_stress.settle_time=0.05",
                ],
            );
            let mut sim = Simulation::new(scene).unwrap();
            sim.settle_under_gravity(|_, _| {}).unwrap();
            for _ in 0..100 {
                sim.step(f64::INFINITY).unwrap();
            }
            let mut out: Vec<f64> = sim.soil.position.iter().flat_map(|x| [x.x, x.y]).collect();
            out.extend(
                sim.soil
                    .stress
                    .iter()
                    .flat_map(|s| s.iter().copied().collect::<Vec<_>>()),
            );
            out.extend(sim.walls.stress.iter().map(|s| s[(1, 1)]));
            out
        })
}

#[test]
fn one_and_two_threads_agree_bit_for_bit() {
    let a = run(1);
    let b = run(2);
    let c = run(2);
    assert_eq!(a.len(), b.len());
    assert!(
        a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
        "1 vs 2 threads differ"
    );
    assert!(
        b.iter().zip(&c).all(|(x, y)| x.to_bits() == y.to_bits()),
        "run to run differs"
    );
}

fn run_water(threads: usize) -> Vec<f64> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            let scene = common::shipped("dam_break_martin_moyce", &["numerics.spacing=0.005715"]);
            let mut sim = Simulation::new(scene).unwrap();
            for _ in 0..60 {
                sim.step(f64::INFINITY).unwrap();
            }
            let w = &sim.water;
            let mut out: Vec<f64> = w.position.iter().flat_map(|x| [x.x, x.y]).collect();
            out.extend(w.pressure.iter().copied());
            out
        })
}

#[test]
fn water_one_and_two_threads_agree_bit_for_bit() {
    let a = run_water(1);
    let b = run_water(2);
    assert_eq!(a.len(), b.len());
    assert!(
        a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
        "1 vs 2 threads differ"
    );
    assert!(a.iter().any(|p| *p != 0.0));
}
