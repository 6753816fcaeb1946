//! A linear elastic column brought to rest by the gravity ramp, in a box of free-slip walls:
//! σ_yy = −ρ g d (d from the free surface) and σ_xx/σ_yy = ν/(1 − ν).

mod common;

use geosph::integrate::Simulation;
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

#[test]
fn settled_column_carries_its_weight() {
    let dir = common::temp_dir("column");
    let path = common::write_case(&dir, "column", COLUMN);
    let mut sim = Simulation::new(Scene::load(&path, &[]).unwrap()).unwrap();
    sim.settle_under_gravity(|_, _| {}).unwrap();
    let ramp = sim.ramp.unwrap();
    assert!(ramp.kinetic_energy_ratio < 0.05, "settled: {ramp:?}");
    let (rho, g, height, dx, nu) = (2000.0, 9.81, 1.0, 0.05, 0.3);
    let top = sim
        .soil
        .position
        .iter()
        .map(|x| x.y)
        .fold(f64::MIN, f64::max)
        + 0.5 * dx;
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
