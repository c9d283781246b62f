//! Step-size control shared by the methods: the starting step and the
//! landing of a step on the requested end time.

use super::{IntegratorError, OdeSystem, StepStats, Tolerances};

/// What [`InitialStep::step`] needs: the state `y` at `t`, its derivative `f0`,
/// the tolerances, the method's order and the step limit.
pub(crate) struct InitialStep<'a> {
    pub tol: &'a Tolerances,
    pub t: f64,
    pub y: &'a [f64],
    pub f0: &'a [f64],
    pub order: u32,
    pub h_max: f64,
}

impl InitialStep<'_> {
    /// The starting step size of an embedded method of order `order`
    /// (Hairer, Norsett & Wanner 1993, sec. II.4, the `HINIT` algorithm):
    /// one explicit Euler trial step (into `stage`, its derivative into
    /// `f1`, counted in `stats`) estimates the second derivative.
    pub fn step<S: OdeSystem>(
        &self,
        system: &mut S,
        stage: &mut [f64],
        f1: &mut [f64],
        stats: &mut StepStats,
    ) -> f64 {
        let (y, f0) = (self.y, self.f0);
        let n = y.len();
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..n {
            let sk = self.tol.weight(i, y[i], y[i]);
            d0 += (y[i] / sk).powi(2);
            d1 += (f0[i] / sk).powi(2);
        }
        let (d0, d1) = ((d0 / n as f64).sqrt(), (d1 / n as f64).sqrt());
        let h0 = if d0 < 1e-10 || d1 < 1e-10 {
            1e-6
        } else {
            0.01 * d0 / d1
        }
        .min(self.h_max);
        for i in 0..n {
            stage[i] = y[i] + h0 * f0[i];
        }
        system.rhs(self.t + h0, stage, f1);
        stats.evaluations += 1;
        let mut d2 = 0.0;
        for i in 0..n {
            let sk = self.tol.weight(i, y[i], y[i]);
            d2 += ((f1[i] - f0[i]) / sk).powi(2);
        }
        let d2 = (d2 / n as f64).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / (self.order + 1) as f64)
        };
        (100.0 * h0).min(h1).min(self.h_max)
    }
}

/// The size of the next attempt from the controller's proposal `h` at `t`:
/// at most `h_max`, and exactly `t_max - t` when `h` reaches to within 1 %
/// of `t_max` (the step lands on `t_max` and leaves no sliver of a last
/// step).
pub(crate) struct Landing {
    /// Step size of the attempt, s.
    pub h: f64,
    /// The attempt ends at `t_max`.
    pub last: bool,
}

impl Landing {
    /// The attempt from `t` towards `t_max` with the proposal `h` and the
    /// step limit `h_max`; `None` when `t` has reached `t_max`, an error
    /// when the step is below the resolution of `t` (`8 eps |t|`).
    pub fn of(t: f64, t_max: f64, h: f64, h_max: f64) -> Result<Option<Landing>, IntegratorError> {
        let remaining = t_max - t;
        if remaining <= 0.0 {
            return Ok(None);
        }
        let mut h = h.min(h_max);
        let last = h >= remaining || h * 1.01 >= remaining;
        if last {
            h = remaining;
        }
        if h <= 8.0 * f64::EPSILON * t.abs().max(1e-300) {
            return Err(IntegratorError::StepTooSmall { t, h });
        }
        Ok(Some(Landing { h, last }))
    }
}

/// The bookkeeping of one call to a method's `step`: the attempts made
/// (at most `max_steps`), whether the last attempt was rejected (after a
/// rejection the next step may not grow: Hairer, Norsett & Wanner 1993,
/// sec. II.4), and the rejected-step count. The error controllers
/// themselves differ by method (each method's file gives its own).
pub(crate) struct Attempts {
    made: u64,
    max: u64,
    rejected_last: bool,
}

impl Attempts {
    /// No attempt made yet, at most `max` of them.
    pub fn new(max: u64) -> Self {
        Attempts {
            made: 0,
            max,
            rejected_last: false,
        }
    }

    /// Counts one more attempt; an error past the limit.
    pub fn next(&mut self) -> Result<(), IntegratorError> {
        self.made += 1;
        if self.made > self.max {
            return Err(IntegratorError::TooManySteps(self.max));
        }
        Ok(())
    }

    /// Records a rejected attempt.
    pub fn reject(&mut self, stats: &mut StepStats) {
        stats.rejected += 1;
        self.rejected_last = true;
    }

    /// The retry after an attempt of size `h` from `t` that gave a state or
    /// error that is not finite: a rejection and a tenth of the step; an
    /// error when that step is below the resolution of `t` (the state is
    /// infinite at every step size).
    pub fn retry_not_finite(
        &mut self,
        stats: &mut StepStats,
        t: f64,
        h: f64,
    ) -> Result<f64, IntegratorError> {
        self.reject(stats);
        let h = h * 0.1;
        if h <= 8.0 * f64::EPSILON * t.abs().max(1e-300) {
            return Err(IntegratorError::NotFinite { t });
        }
        Ok(h)
    }

    /// The controller's proposal `h_next` after an accepted step of size
    /// `h`: not larger than `h` when the attempt before was rejected.
    pub fn limit_growth(&self, h_next: f64, h: f64) -> f64 {
        if self.rejected_last {
            h_next.min(h)
        } else {
            h_next
        }
    }
}

/// The step size kept after an accepted step: the controller's `h_next`,
/// except that a step shortened to land on `t_max` (`last`) keeps the
/// larger of it and the step size before (`h_before`), so that landing on
/// an output time does not shrink the steps after it; at most `h_max`.
pub(crate) fn step_after_accept(last: bool, h_next: f64, h_before: f64, h_max: f64) -> f64 {
    let h = if last { h_next.max(h_before) } else { h_next };
    h.min(h_max)
}
