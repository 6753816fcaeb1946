//! A linear elastic column brought to rest by the gravity ramp, in a box of free-slip walls:
//! σ_yy = −ρ g d (d from the free surface) and σ_xx/σ_yy = ν/(1 − ν); under a surface load p,
//! σ_yy = −(p + ρ g d) over the kernel's gradient moment: free-slip walls carry none of it.

mod common;

use geosph::integrate::Simulation;
use geosph::kernel::{Kernel, KernelKind};
use geosph::scene::Scene;

const COLUMN: &str = r#"
[time]
end = 1e-3
output_interval = 1e-3
[numerics]
spacing = 0.05
[initial_stress]
kind = "gravity_ramp"
[[material]]
name = "elastic"
model = "linear_elastic"
density = 2000.0
youngs_modulus = 1e6
poisson_ratio = 0.3
[[soil]]
material = "elastic"
shape = "rectangle"
min = [0.0, 0.0]
max = [0.5, 1.0]
[[wall]]
shape = "box"
min = [-0.2, -0.2]
max = [0.7, 0.0]
normal = [0.0, 1.0]
slip = "free_slip"
[[wall]]
shape = "box"
min = [-0.2, 0.0]
max = [0.0, 1.2]
normal = [1.0, 0.0]
slip = "free_slip"
[[wall]]
shape = "box"
min = [0.5, 0.0]
max = [0.7, 1.2]
normal = [-1.0, 0.0]
slip = "free_slip"
"#;

/// A surface load over the column's width, 50 kPa.
const LOAD: &str = r#"
[[load]]
kind = "surface"
pressure = 5.0e4
x_min = 0.0
x_max = 0.2
"#;

/// The column made 0.2 m × 1.0 m, stiffer (E = 10 MPa) and finer (2 cm), for the load.
const LOADED: [&str; 7] = [
    "numerics.spacing=0.02",
    "soil.0.max=[0.2,1.0]",
    "wall.2.min=[0.2,0.0]",
    "material.0.youngs_modulus=1e7",
    "material.0.density=1590.0",
    "initial_stress.ramp_time=0.2",
    "initial_stress.settle_time=0.6",
];

/// The column of `text` with `overrides`, settled under the gravity ramp, and the height of its
/// surface.
fn settled(name: &str, text: &str, overrides: &[&str]) -> (Simulation, f64) {
    let dir = common::temp_dir(name);
    let path = common::write_case(&dir, name, text);
    let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
    let mut sim = Simulation::new(Scene::load(&path, &overrides).unwrap()).unwrap();
    sim.settle_under_gravity(|_, _| {}).unwrap();
    let ramp = sim.ramp.unwrap();
    assert!(ramp.kinetic_energy_ratio < 0.05, "settled: {ramp:?}");
    let top = sim
        .soil
        .position
        .iter()
        .map(|x| x.y)
        .fold(f64::MIN, f64::max)
        + 0.5 * sim.spacing();
    (sim, top)
}

#[test]
fn settled_column_carries_its_weight() {
    let (sim, top) = settled("column", COLUMN, &[]);
    let (rho, g, height, dx, nu) = (2000.0, 9.81, 1.0, 0.05, 0.3);
    let mut worst: f64 = 0.0;
    let (mut ratio_sum, mut count) = (0.0, 0);
    for (x, s) in sim.soil.position.iter().zip(&sim.soil.stress) {
        let depth = top - x.y;
        if depth < 2.0 * dx {
            continue; // the top two layers
        }
        let err = (s[(1, 1)] + rho * g * depth).abs() / (rho * g * height);
        worst = worst.max(err);
        ratio_sum += s[(0, 0)] / s[(1, 1)];
        count += 1;
    }
    assert!(worst <= 0.03, "max |σyy + ρgd| / ρgH = {worst:.4}");
    let ratio = ratio_sum / count as f64;
    let k0 = nu / (1.0 - nu);
    assert!(
        (ratio - k0).abs() <= 0.05 * k0,
        "σxx/σyy = {ratio:.4}, expected {k0:.4}"
    );
}

/// The stress that passes a force across a lattice row is the force over the kernel's gradient
/// moment M = Σ_j V_j (y_j²/r_j)(−W'(r_j)) (0.991 for the cubic spline at h = 1.2 dx, 1 in the
/// continuum): the symmetric stress divergence reads σ_yy M = −(p + ρ g d). The wall particles
/// beside the surface load stand for the mirror of empty space; counted as soil (before they
/// were weighted by their stress share) they pushed the top rows down, and σ_yy M/(p + ρ g d)
/// read 1.022 (this test measured it; 1.004 weighted).
#[test]
fn free_slip_walls_take_none_of_a_surface_load() {
    let (sim, top) = settled("loaded-column", &format!("{COLUMN}{LOAD}"), &LOADED);
    let (rho, g, p, dx) = (1590.0, 9.81, 5.0e4, 0.02);
    let kernel = Kernel::<2>::new(KernelKind::CubicSpline, 1.2 * dx);
    let moment: f64 = (-4..=4)
        .flat_map(|a| (-4..=4).map(move |b| (a as f64 * dx, b as f64 * dx)))
        .map(|(x, y): (f64, f64)| (x.hypot(y), y))
        .filter(|&(r, _)| r > 0.0)
        .map(|(r, y)| dx * dx * y * y / r * -kernel.dw_dr(r))
        .sum();
    let ratios: Vec<f64> = (sim.soil.position.iter().zip(&sim.soil.stress))
        .filter(|(x, _)| top - x.y > 3.0 * dx)
        .map(|(x, s)| -s[(1, 1)] * moment / (p + rho * g * (top - x.y)))
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!(
        (mean - 1.0).abs() <= 0.01,
        "σ_yy M/(p + ρgd) = {mean:.4} below the top three layers (M = {moment:.4})"
    );
}
