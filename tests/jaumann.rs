//! Tests that see the Jaumann rotation of the soil stress (issue 16 item 5): every other soil test
//! uses a velocity gradient without spin, so a sign error in ωσ − σω would pass them all.
//!
//! A block of soil particles on a square lattice is given a prescribed velocity field (the
//! momentum update is off: positions and velocities stay as prescribed), the SPH velocity
//! gradient is swept as in a run, and the stress of the interior particles (full kernel support)
//! is integrated with the stress update of a run, then compared with the closed form.

use geosph::kernel::{Kernel, KernelKind};
use geosph::neighbours::{CellGrid, NeighbourList};
use geosph::particles::{SoilSet, WallSet};
use geosph::scene::MaterialSpec;
use geosph::soil::{MaterialModel, SoilNeighbours, SoilNumerics, SoilStage};
use nalgebra::{Matrix2, Matrix3, Vector2};

const DX: f64 = 0.1;
const N: usize = 12;
const G: f64 = 5.0e6;

/// An elastic block N × N at spacing DX with stress `sigma0` everywhere, velocities from
/// `velocity`; returns the block after `steps` stress updates of `dt`, the interior particles
/// (at least 2h from the block's edge), the SPH velocity gradient L there (one for all) and
/// every particle's.
fn integrate(
    sigma0: Matrix3<f64>,
    velocity: impl Fn(&Vector2<f64>) -> Vector2<f64>,
    dt: f64,
    steps: usize,
) -> (SoilSet<2>, Vec<usize>, Matrix3<f64>, Vec<Matrix3<f64>>) {
    let kernel = Kernel::<2>::new(KernelKind::CubicSpline, 1.2 * DX);
    let mut soil = SoilSet::<2>::default();
    let mut interior = Vec::new();
    for j in 0..N {
        for i in 0..N {
            let x = Vector2::new((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX);
            let reach = kernel.support() / DX;
            let margin = |k: usize| (k as f64) >= reach && ((N - 1 - k) as f64) >= reach;
            if margin(i) && margin(j) {
                interior.push(soil.position.len());
            }
            soil.position.push(x);
            soil.initial_position.push(x);
            soil.velocity.push(velocity(&x));
            soil.density.push(2000.0);
            soil.mass.push(2000.0 * DX * DX);
            soil.stress.push(sigma0);
            soil.plastic_strain.push(0.0);
            soil.material.push(0);
            soil.id.push(soil.id.len() as u32);
        }
    }
    // E = 2G(1 + ν) with ν = 0.25
    let material = MaterialModel::from_spec(&MaterialSpec::LinearElastic {
        name: "elastic".into(),
        density: Some(2000.0),
        porosity: None,
        hydraulic_conductivity: None,
        grain_density: None,
        youngs_modulus: 2.0 * G * 1.25,
        poisson_ratio: 0.25,
    });
    let numerics = SoilNumerics::new(kernel, DX, (0.0, 0.0), (0.0, 0.0));
    let mut stage = SoilStage::new(vec![material], numerics, soil.len());
    let grid = CellGrid::new(&soil.position, kernel.support());
    let pairs = NeighbourList::build(
        &soil.position,
        &grid,
        &soil.position,
        kernel.support(),
        true,
    );
    let no_walls = NeighbourList {
        start: vec![0; soil.len() + 1],
        targets: Vec::new(),
    };
    let walls = WallSet::<2>::default();
    let nb = SoilNeighbours {
        soil: &pairs,
        walls: &no_walls,
    };
    for _ in 0..steps {
        stage.velocity_gradient_sweep(&soil, &walls, &nb);
        stage.update_stress(&mut soil, dt);
    }
    let l = stage.velocity_gradient[interior[0]];
    assert!(
        interior
            .iter()
            .all(|&i| (stage.velocity_gradient[i] - l).abs().max() < 1e-9 * l.abs().max()),
        "a linear velocity field has one gradient over the interior"
    );
    (soil, interior, l, stage.velocity_gradient)
}

/// The in-plane 2 × 2 block of σ rotated by θ: R σ Rᵀ.
fn rotated(sigma: &Matrix3<f64>, theta: f64) -> Matrix2<f64> {
    let r = Matrix2::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos());
    r * sigma.fixed_view::<2, 2>(0, 0) * r.transpose()
}

fn largest_error(soil: &SoilSet<2>, interior: &[usize], expected: &Matrix2<f64>) -> f64 {
    interior
        .iter()
        .map(|&i| {
            (soil.stress[i].fixed_view::<2, 2>(0, 0) - expected)
                .abs()
                .max()
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_rigid_rotation_rotates_the_stress() {
    // v = ω × x about the block's centre: no strain rate, spin ω
    let omega = 2.0;
    let centre = Vector2::new(0.5 * N as f64 * DX, 0.5 * N as f64 * DX);
    let mut sigma0 = Matrix3::from_diagonal(&nalgebra::Vector3::new(-100e3, -40e3, -70e3));
    sigma0[(0, 1)] = 25e3;
    sigma0[(1, 0)] = 25e3;
    let theta = std::f64::consts::FRAC_PI_4;
    let steps = 2000;
    let (soil, interior, l, _) = integrate(
        sigma0,
        |x| {
            let r = x - centre;
            Vector2::new(-omega * r.y, omega * r.x)
        },
        theta / omega / steps as f64,
        steps,
    );
    // the normalised SPH gradient reads the linear field exactly (see the test below)
    let seen = l[(1, 0)];
    assert!((seen / omega - 1.0).abs() < 1e-9 && (l[(0, 1)] + seen).abs() < 1e-9 * omega);
    let theta_seen = seen * theta / omega;
    let scale = 100e3;
    let expected = rotated(&sigma0, theta_seen);
    let error = largest_error(&soil, &interior, &expected);
    assert!(!interior.is_empty());
    assert!(error < 0.01 * scale, "stress off R σ0 Rᵀ by {error} Pa");
    // the check can see a spin of the wrong sign: that would give R(−θ) σ0 R(−θ)ᵀ
    let wrong = rotated(&sigma0, -theta_seen);
    assert!((wrong - expected).abs().max() > 0.3 * scale);
    // the out-of-plane stress does not rotate
    assert!(interior
        .iter()
        .all(|&i| (soil.stress[i][(2, 2)] - sigma0[(2, 2)]).abs() < 1e-6 * scale));
}

#[test]
fn simple_shear_follows_the_jaumann_closed_form() {
    // v_x = γ̇ y: with the Jaumann rate a hypoelastic solid answers σ_xy = G sin γ,
    // σ_xx = −σ_yy = G (1 − cos γ) (Dienes 1979, Acta Mech. 32:217), from zero stress
    let rate = 1.0;
    let gamma = std::f64::consts::FRAC_PI_2;
    let steps = 4000;
    let (soil, interior, l, _) = integrate(
        Matrix3::zeros(),
        |x| Vector2::new(rate * x.y, 0.0),
        gamma / rate / steps as f64,
        steps,
    );
    // the closed form at the shear rate the particles see (exactly the prescribed one)
    let seen = l[(0, 1)];
    assert!((seen / rate - 1.0).abs() < 1e-9 && l[(1, 0)].abs() < 1e-9 * rate);
    let gamma = seen * gamma / rate;
    let expected = Matrix2::new(
        G * (1.0 - gamma.cos()),
        G * gamma.sin(),
        G * gamma.sin(),
        -G * (1.0 - gamma.cos()),
    );
    let error = largest_error(&soil, &interior, &expected);
    assert!(
        error < 0.01 * G,
        "simple shear off Dienes' closed form by {error} Pa"
    );
    // without the spin (a small-strain rate) σ_xy would be G γ and σ_xx 0: the check sees it
    let small_strain = Matrix2::new(0.0, G * gamma, G * gamma, 0.0);
    assert!((small_strain - expected).abs().max() > 0.3 * G);
}

/// The velocity gradient is normalised (Randles & Libersky 1996): a linear field is read exactly
/// on every particle, also on the block's edges and corners where the kernel is cut (without the
/// normalisation an edge particle reads about half the normal rate across its edge, and the
/// loaded top row of a soil column is that much softer).
#[test]
fn a_linear_velocity_field_is_read_exactly_on_the_edges_too() {
    let a = Matrix2::new(0.3, -1.2, 0.7, -0.5);
    let (soil, interior, _, gradients) = integrate(Matrix3::zeros(), |x| a * x, 0.0, 1);
    assert!(
        interior.len() < soil.len() / 2,
        "most particles are near an edge"
    );
    for (i, l) in gradients.iter().enumerate() {
        let error = (l.fixed_view::<2, 2>(0, 0) - a).abs().max();
        assert!(
            error < 1e-9,
            "particle {i} at {:?}: L off by {error}",
            soil.position[i]
        );
    }
}
