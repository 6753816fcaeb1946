//! The interior density error of the water over a run: |ρ_i/ρ0 − 1| of every interior
//! particle at every step, kept as its maximum and a histogram (for the 99.9th percentile).
//!
//! Interior means that no particle within the kernel's support (2h) of particle i, i included,
//! is on the free surface by the position-divergence test alone (∇·r below the threshold,
//! [`super::free_surface`]). The density criterion and the scan region do not shrink the
//! interior: a particle that expands below the density ratio stays in the metric, so the metric
//! sees expansion as well as compression.

/// Histogram bins per decade of |ρ/ρ0 − 1|, from [`SMALLEST`] to 1.
const BINS_PER_DECADE: usize = 100;
const DECADES: usize = 7;
/// Errors below this fall into the first bin.
const SMALLEST: f64 = 1e-7;

/// Interior density error and free-surface shares over a run.
#[derive(Clone, Debug)]
pub struct DensityErrorStats {
    /// Largest interior |ρ/ρ0 − 1| over the run.
    pub max: f64,
    /// Interior samples (particle × step) per logarithmic bin; the last bin holds errors ≥ 1.
    histogram: Vec<u64>,
    /// Particle-steps on the free surface by the density criterion alone (neither the
    /// position divergence nor the scan region put them there), and all particle-steps.
    pub density_criterion_only: u64,
    pub particle_steps: u64,
}

impl Default for DensityErrorStats {
    fn default() -> Self {
        DensityErrorStats {
            max: 0.0,
            histogram: vec![0; BINS_PER_DECADE * DECADES + 1],
            density_criterion_only: 0,
            particle_steps: 0,
        }
    }
}

fn bin_of(error: f64) -> usize {
    if error < SMALLEST {
        return 0;
    }
    let b = ((error / SMALLEST).log10() * BINS_PER_DECADE as f64) as usize;
    b.min(BINS_PER_DECADE * DECADES)
}

/// Upper edge of bin `b`.
fn bin_top(b: usize) -> f64 {
    SMALLEST * 10f64.powf((b + 1) as f64 / BINS_PER_DECADE as f64)
}

impl DensityErrorStats {
    /// The histogram's counts (for a checkpoint).
    pub fn histogram(&self) -> &[u64] {
        &self.histogram
    }

    /// Restores the counts [`Self::histogram`] gave; false if their number does not fit.
    pub fn set_histogram(&mut self, counts: Vec<u64>) -> bool {
        let fits = counts.len() == self.histogram.len();
        if fits {
            self.histogram = counts;
        }
        fits
    }

    /// Records one step: `errors` are the interior particles' |ρ/ρ0 − 1|; `density_only` the
    /// number put on the surface by the density criterion alone, out of `particles`.
    pub fn record(
        &mut self,
        errors: impl IntoIterator<Item = f64>,
        density_only: usize,
        particles: usize,
    ) {
        for e in errors {
            // a non-finite error (a blown-up particle) counts as the largest there is
            let e = if e.is_finite() { e } else { f64::INFINITY };
            self.max = self.max.max(e);
            self.histogram[bin_of(e)] += 1;
        }
        self.density_criterion_only += density_only as u64;
        self.particle_steps += particles as u64;
    }

    /// Interior samples recorded.
    pub fn samples(&self) -> u64 {
        self.histogram.iter().sum()
    }

    /// The q-quantile (0 < q < 1) of the interior error, as the upper edge of its bin (2.3%
    /// wide), never above the maximum; 0 without samples.
    pub fn quantile(&self, q: f64) -> f64 {
        let n = self.samples();
        if n == 0 {
            return 0.0;
        }
        let rank = (q * n as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (b, &count) in self.histogram.iter().enumerate() {
            seen += count;
            if seen >= rank {
                // the last bin holds everything from 1 up: its top is the maximum
                let last = b + 1 == self.histogram.len();
                return if last {
                    self.max
                } else {
                    bin_top(b).min(self.max)
                };
            }
        }
        self.max
    }

    /// Share of particle-steps on the free surface by the density criterion alone.
    pub fn density_criterion_share(&self) -> f64 {
        if self.particle_steps == 0 {
            0.0
        } else {
            self.density_criterion_only as f64 / self.particle_steps as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_reads_the_histogram() {
        let mut s = DensityErrorStats::default();
        // 999 samples at 1e-4 and one at 0.05: the 99.9th percentile is the small ones', the
        // maximum the large one
        s.record(std::iter::repeat_n(1e-4, 999).chain([0.05]), 3, 2000);
        assert_eq!(s.samples(), 1000);
        assert_eq!(s.max, 0.05);
        let p = s.quantile(0.999);
        assert!((1e-4..1.03e-4).contains(&p), "{p}");
        assert!((s.quantile(1.0) - 0.05).abs() < 1e-12);
        assert!((s.density_criterion_share() - 1.5e-3).abs() < 1e-12);
    }

    #[test]
    fn errors_beyond_one_and_non_finite_ones_are_not_understated() {
        let mut s = DensityErrorStats::default();
        s.record([3.0, 5.0], 0, 2);
        assert_eq!(s.quantile(0.5), 5.0);
        s.record([f64::NAN], 0, 1);
        assert_eq!(s.max, f64::INFINITY);
        assert_eq!(s.quantile(0.999), f64::INFINITY);
    }
}
