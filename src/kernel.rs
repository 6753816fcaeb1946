//! Smoothing kernels W(r, h) and their gradients, generic over the dimension `D`.
//!
//! Both kernels have compact support of radius 2h.
//! - Cubic spline (Monaghan & Lattanzio 1985), normalisation 2/(3h), 10/(7πh²), 1/(πh³) in 1, 2, 3D.
//! - Wendland C2 (Wendland 1995; Dehnen & Aly 2012 for the scaling to support 2h), normalisation
//!   5/(8h) (1D, the C2 Wendland function of 1D), 7/(4πh²) (2D), 21/(16πh³) (3D).
//!
//! With q = r/h, `w(r)` returns W and `dw_dr(r)` returns ∂W/∂r, so that the gradient with respect
//! to the first particle is ∇_i W_ij = (∂W/∂r) x_ij / r with x_ij = x_i − x_j.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Which kernel a case uses (chosen in the case file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    CubicSpline,
    WendlandC2,
}

impl KernelKind {
    /// Default smoothing length over particle spacing: 1.2 for the cubic spline (as Bui et al. 2008),
    /// 1.5 for Wendland C2 (at h ≤ 1.3 dx its lattice sums miss unity by a few per cent).
    pub fn default_h_over_dx(self) -> f64 {
        match self {
            KernelKind::CubicSpline => 1.2,
            KernelKind::WendlandC2 => 1.5,
        }
    }
}

/// A kernel of a given kind and smoothing length in `D` dimensions.
#[derive(Clone, Copy, Debug)]
pub struct Kernel<const D: usize> {
    pub kind: KernelKind,
    /// Smoothing length h (m).
    pub h: f64,
    norm: f64,
    /// 1/h, so that q = r/h costs no division.
    inv_h: f64,
}

impl<const D: usize> Kernel<D> {
    pub fn new(kind: KernelKind, h: f64) -> Self {
        assert!(
            (1..=3).contains(&D),
            "kernels exist for 1, 2 and 3 dimensions"
        );
        let pi = std::f64::consts::PI;
        let hd = h.powi(D as i32);
        let norm = match (kind, D) {
            (KernelKind::CubicSpline, 1) => 2.0 / (3.0 * h),
            (KernelKind::CubicSpline, 2) => 10.0 / (7.0 * pi * hd),
            (KernelKind::CubicSpline, _) => 1.0 / (pi * hd),
            (KernelKind::WendlandC2, 1) => 5.0 / (8.0 * h),
            (KernelKind::WendlandC2, 2) => 7.0 / (4.0 * pi * hd),
            (KernelKind::WendlandC2, _) => 21.0 / (16.0 * pi * hd),
        };
        Kernel {
            kind,
            h,
            norm,
            inv_h: 1.0 / h,
        }
    }

    /// Support radius 2h: W = 0 beyond it.
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// Σ_j W(|x_j|) over a full square lattice of spacing `dx` around a particle at its centre,
    /// the particle itself included (2D): the kernel sum of a particle with full support.
    pub fn lattice_sum(&self, dx: f64) -> f64 {
        self.lattice_sum_at(dx, 0.0, 0.0)
    }

    /// Σ_j W(|x_j − δ|) over a square lattice x_j of spacing `dx`, δ = (ox, oy) dx.
    fn lattice_sum_at(&self, dx: f64, ox: f64, oy: f64) -> f64 {
        let reach = (self.support() / dx).ceil() as i64 + 1;
        let mut sum = 0.0;
        for i in -reach..=reach {
            for j in -reach..=reach {
                sum += self.w(((i as f64 - ox).powi(2) + (j as f64 - oy).powi(2)).sqrt() * dx);
            }
        }
        sum
    }

    /// The range of the relative deviation 1 − S(δ)/S(0) of the lattice sum
    /// S(δ) = Σ W(|x_ij − δ|) dx² at a point offset by δ from the lattice (sampled over the half
    /// cell, where the lattice's symmetry puts every offset), as (largest deficit, largest
    /// surplus): how far a full support's kernel sum strays between the lattice points (1.26e-3
    /// low half-way along an edge, 4.0e-3 high at the cell's centre for the cubic spline at
    /// h = 1.2 dx).
    pub fn lattice_offset_range(&self, dx: f64) -> (f64, f64) {
        let sum_at = |ox: f64, oy: f64| self.lattice_sum_at(dx, ox, oy);
        let (full, samples) = (sum_at(0.0, 0.0), 10);
        let offset = |k: i32| 0.5 * f64::from(k) / f64::from(samples);
        (0..=samples)
            .flat_map(|a| (0..=samples).map(move |b| (offset(a), offset(b))))
            .map(|(ox, oy)| 1.0 - sum_at(ox, oy) / full)
            .fold((0.0, 0.0), |(low, high), d| {
                (f64::max(low, d), f64::max(high, -d))
            })
    }

    /// W(r).
    pub fn w(&self, r: f64) -> f64 {
        if r >= self.support() {
            return 0.0;
        }
        let q = r * self.inv_h;
        self.norm
            * match self.kind {
                KernelKind::CubicSpline => {
                    if q < 1.0 {
                        1.0 - 1.5 * q * q + 0.75 * q * q * q
                    } else if q < 2.0 {
                        0.25 * (2.0 - q).powi(3)
                    } else {
                        0.0
                    }
                }
                KernelKind::WendlandC2 => {
                    if q < 2.0 {
                        let t = 1.0 - 0.5 * q;
                        if D == 1 {
                            t.powi(3) * (1.5 * q + 1.0)
                        } else {
                            t.powi(4) * (2.0 * q + 1.0)
                        }
                    } else {
                        0.0
                    }
                }
            }
    }

    /// ∂W/∂r (≤ 0).
    pub fn dw_dr(&self, r: f64) -> f64 {
        r * self.dw_dr_over_r(r)
    }

    /// ∇_i W_ij for x_ij = x_i − x_j at distance r = |x_ij| (zero at r = 0).
    #[inline]
    pub fn grad(&self, x_ij: &SVector<f64, D>, r: f64) -> SVector<f64, D> {
        x_ij * self.dw_dr_over_r(r)
    }

    /// (∂W/∂r)/r with r cancelled, finite at r = 0 (with q = r/h, t = 1 − q/2, times norm/h²):
    /// cubic spline −3 + 9q/4 (q < 1), −(3/4)(2 − q)²/q (1 ≤ q < 2); Wendland C2 −3t² (1D),
    /// −5t³ (2D, 3D); 0 from r = 2h on.
    #[inline]
    fn dw_dr_over_r(&self, r: f64) -> f64 {
        if r >= self.support() {
            return 0.0;
        }
        let q = r * self.inv_h;
        let scale = self.norm * self.inv_h * self.inv_h;
        scale
            * match self.kind {
                KernelKind::CubicSpline => {
                    if q < 1.0 {
                        -3.0 + 2.25 * q
                    } else if q < 2.0 {
                        -0.75 * (2.0 - q).powi(2) / q
                    } else {
                        0.0
                    }
                }
                KernelKind::WendlandC2 => {
                    if q < 2.0 {
                        let t = 1.0 - 0.5 * q;
                        if D == 1 {
                            -3.0 * t * t
                        } else {
                            -5.0 * t.powi(3)
                        }
                    } else {
                        0.0
                    }
                }
            }
    }
}

/// Largest Frobenius norm of K⁻¹ for which [`gradient_correction`] corrects. On the lattice
/// (cubic spline, h = 1.2 dx) |K⁻¹| is 1.43 inside (√2/0.991), 2.39 on a flat free surface and
/// 3.98 in a right-angled corner; sparser supports (a splash, a detached grain, a thin jet)
/// keep the plain gradient rather than amplify it.
pub const MAX_CORRECTION: f64 = 5.0;

/// The kernel-gradient correction K_i⁻¹ of the moment K_i = Σ_j V_j (x_j − x_i) ⊗ ∇_i W_ij
/// (Bonet & Lok 1999, Comput. Methods Appl. Mech. Eng. 180:97; the normalisation of Randles &
/// Libersky 1996, Comput. Methods Appl. Mech. Eng. 139:375): Σ_j V_j (f_j − f_i) ⊗ ∇_i W_ij K_i⁻¹
/// reads a linear field f exactly on a cut support. The identity where K_i is near singular
/// (|K_i⁻¹| ≥ [`MAX_CORRECTION`]).
pub fn gradient_correction<const D: usize>(moment: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    corrected_inverse(moment).unwrap_or_else(SMatrix::identity)
}

/// K⁻¹ of [`gradient_correction`], `None` where K is near singular.
pub fn corrected_inverse<const D: usize>(
    moment: &SMatrix<f64, D, D>,
) -> Option<SMatrix<f64, D, D>> {
    (moment.try_inverse()).filter(|inverse| inverse.norm() < MAX_CORRECTION)
}

/// A Shepard (normalised) kernel average f̄ = Σ_j f_j w_j / Σ_j w_j (Shepard 1968), with w_j
/// the kernel weight of neighbour j (times its volume where the caller wants it), summed in the
/// order the neighbours are added.
#[derive(Clone, Copy, Debug)]
pub struct ShepardSum<T> {
    sum: T,
    weight: f64,
}

impl<T> ShepardSum<T>
where
    T: Copy + num_traits::Zero + std::ops::Mul<f64, Output = T>,
{
    pub fn new() -> Self {
        ShepardSum {
            sum: T::zero(),
            weight: 0.0,
        }
    }

    /// Adds neighbour value `f` with weight `w`.
    pub fn add(&mut self, f: T, w: f64) {
        self.sum = self.sum + f * w;
        self.weight += w;
    }

    /// Σ w, the weight added.
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// The average, `None` where no weight was added.
    pub fn mean(&self) -> Option<T> {
        (self.weight > 0.0).then(|| self.sum * (1.0 / self.weight))
    }
}

impl<T> Default for ShepardSum<T>
where
    T: Copy + num_traits::Zero + std::ops::Mul<f64, Output = T>,
{
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// Σ_j V_j W_ij and Σ_j V_j (x_j − x_i) ⊗ ∇_i W_ij at the centre of a square lattice.
    fn lattice_sums(kind: KernelKind, h_over_dx: f64) -> (f64, Matrix2<f64>) {
        let dx = 0.01;
        let k = Kernel::<2>::new(kind, h_over_dx * dx);
        let (mut sum, mut m) = (0.0, Matrix2::zeros());
        for i in -6..=6 {
            for j in -6..=6 {
                let xj = Vector2::new(i as f64 * dx, j as f64 * dx);
                let x_ij = -xj;
                let r = x_ij.norm();
                sum += dx * dx * k.w(r);
                m += dx * dx * xj * k.grad(&x_ij, r).transpose();
            }
        }
        (sum, m)
    }

    #[test]
    fn cubic_spline_lattice_consistency() {
        let (sum, m) = lattice_sums(KernelKind::CubicSpline, 1.2);
        assert!((sum - 1.0).abs() < 1e-3, "Σ V W = {sum}");
        assert!(
            (m - Matrix2::identity()).abs().max() < 0.02,
            "Σ V x ⊗ ∇W = {m}"
        );
    }

    #[test]
    fn wendland_lattice_consistency() {
        let (sum, m) = lattice_sums(KernelKind::WendlandC2, 1.5);
        assert!((sum - 1.0).abs() < 0.01, "Σ V W = {sum}");
        assert!(
            (m - Matrix2::identity()).abs().max() < 0.02,
            "Σ V x ⊗ ∇W = {m}"
        );
    }

    #[test]
    fn wendland_at_small_h_misses_consistency() {
        // the reason the Wendland default is 1.5 dx
        let (sum, _) = lattice_sums(KernelKind::WendlandC2, 1.2);
        assert!((sum - 1.0).abs() > 0.01, "Σ V W = {sum}");
    }

    /// ∇W = (∂W/∂r) x/r in `D` dimensions, at r from 0 past the support.
    fn gradient_is_dw_dr_along_the_unit_vector<const D: usize>() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            let k = Kernel::<D>::new(kind, 0.012);
            assert_eq!(k.grad(&SVector::zeros(), 0.0), SVector::<f64, D>::zeros());
            let unit = SVector::<f64, D>::from_fn(|a, _| 1.0 + a as f64).normalize();
            for r in [
                1e-9, 0.001, 0.006, 0.0119, 0.012, 0.0121, 0.02, 0.0239, 0.024, 0.03,
            ] {
                let x = unit * r;
                let (dw, fd) = (k.grad(&x, r).dot(&unit), finite_difference(&k, r));
                let scale = k.norm / k.h;
                assert!((dw - fd).abs() < 1e-5 * scale, "{kind:?} D={D} r={r}");
            }
            assert_eq!((k.w(k.support()), k.dw_dr(k.support())), (0.0, 0.0));
        }
    }

    /// ∂W/∂r by central differences (one-sided at r = 0, where it is 0).
    fn finite_difference<const D: usize>(k: &Kernel<D>, r: f64) -> f64 {
        let e = 1e-8;
        if r < e {
            return 0.0;
        }
        (k.w(r + e) - k.w(r - e)) / (2.0 * e)
    }

    #[test]
    fn gradient_in_one_two_and_three_dimensions() {
        gradient_is_dw_dr_along_the_unit_vector::<1>();
        gradient_is_dw_dr_along_the_unit_vector::<2>();
        gradient_is_dw_dr_along_the_unit_vector::<3>();
    }

    #[test]
    fn unit_integral_in_one_and_three_dimensions() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            let k1 = Kernel::<1>::new(kind, 1.0);
            let k3 = Kernel::<3>::new(kind, 1.0);
            let n = 20000;
            let dr = 2.0 / n as f64;
            let (mut i1, mut i3) = (0.0, 0.0);
            for s in 0..n {
                let r = (s as f64 + 0.5) * dr;
                i1 += 2.0 * k1.w(r) * dr;
                i3 += 4.0 * std::f64::consts::PI * r * r * k3.w(r) * dr;
            }
            assert!((i1 - 1.0).abs() < 1e-6, "{kind:?} 1D {i1}");
            assert!((i3 - 1.0).abs() < 1e-6, "{kind:?} 3D {i3}");
        }
    }
}
