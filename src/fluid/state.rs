//! The fluid stage's part of a checkpoint ([`crate::checkpoint`]): the last step's acceleration
//! (it bounds the next step) and the run's statistics, which `summary.json` reports.

use super::FluidStage;
use crate::checkpoint::{CheckpointError, Reader, Writer};

impl FluidStage {
    pub(crate) fn write_state(&self, w: &mut Writer) {
        let s = &self.stats;
        w.f64("fluid.max_acceleration", self.max_acceleration);
        let counts = [
            s.solves,
            s.iterations_total,
            s.iterations_max,
            s.last_iterations,
            s.last_unknowns as u64,
            s.not_converged,
        ];
        w.u64s("fluid.solve_counts", &counts);
        w.f64s("fluid.solve_residuals", &[s.last_residual, s.residual_max]);
        let d = &self.density_error;
        w.f64("fluid.density_error_max", d.max);
        w.u64s("fluid.density_error_histogram", d.histogram());
        let c = &self.correction;
        let counts = [
            d.density_criterion_only,
            d.particle_steps,
            self.wall_guard_hits,
            c.gauss_newton_steps,
            c.cg_iterations,
        ];
        w.u64s("fluid.counts", &counts);
        w.f64("fluid.correction_error_before", c.max_error_before);
        w.f64s("fluid.wall_pressure", &self.wall_pressure);
    }

    pub(crate) fn read_state(&mut self, r: &mut Reader) -> Result<(), CheckpointError> {
        self.max_acceleration = r.f64("fluid.max_acceleration")?;
        let counts = r.u64s("fluid.solve_counts")?;
        let residuals = r.f64s("fluid.solve_residuals")?;
        let [solves, total, max, last, unknowns, not_converged] = counts[..] else {
            return Err(CheckpointError::mismatch("pressure solve statistics"));
        };
        let [last_residual, residual_max] = residuals[..] else {
            return Err(CheckpointError::mismatch("pressure solve residuals"));
        };
        let s = &mut self.stats;
        (s.solves, s.iterations_total, s.iterations_max) = (solves, total, max);
        (s.last_iterations, s.last_unknowns, s.not_converged) =
            (last, unknowns as usize, not_converged);
        (s.last_residual, s.residual_max) = (last_residual, residual_max);
        self.density_error.max = r.f64("fluid.density_error_max")?;
        if !(self.density_error).set_histogram(r.u64s("fluid.density_error_histogram")?) {
            return Err(CheckpointError::mismatch("density error histogram"));
        }
        let counts = r.u64s("fluid.counts")?;
        let [density_only, particle_steps, guard_hits, gauss_newton, cg] = counts[..] else {
            return Err(CheckpointError::mismatch("fluid counters"));
        };
        let d = &mut self.density_error;
        (d.density_criterion_only, d.particle_steps) = (density_only, particle_steps);
        self.wall_guard_hits = guard_hits;
        let c = &mut self.correction;
        (c.gauss_newton_steps, c.cg_iterations) = (gauss_newton, cg);
        c.max_error_before = r.f64("fluid.correction_error_before")?;
        let wall_pressure = r.f64s("fluid.wall_pressure")?;
        if wall_pressure.len() != self.wall_pressure.len() {
            return Err(CheckpointError::mismatch("wall pressures"));
        }
        self.wall_pressure = wall_pressure;
        Ok(())
    }
}
