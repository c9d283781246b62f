//! The Dormand-Prince 5(4) method.
//!
//! [`Dopri5`] is the explicit embedded Runge-Kutta pair of Dormand & Prince
//! (1980) with local extrapolation (the 5th-order solution is propagated),
//! the FSAL property (7 stages, 6 evaluations per step), the PI step-size
//! controller and the 4th-order continuous extension of Hairer, Norsett &
//! Wanner, *Solving Ordinary Differential Equations I* (2nd ed., 1993),
//! sec. II.4 (step control), II.5 (the method, table 5.2), II.6 (dense
//! output, the `DOPRI5` code's `CONTD5`). The error of a step is measured in
//! the weighted RMS norm
//! ```text
//! err = sqrt( (1/n) sum_i ( e_i / (atol_i + rtol max(|y_i|, |y_new,i|)) )^2 )
//! ```
//! and a step is accepted when `err <= 1`; the next step is
//! `h_new = h * clamp(0.9 err^-(0.2 - 0.75 beta) err_old^beta, 0.2, 10)` with
//! `beta = 0.04` (after a rejection the step may not grow).
//!
//! Stability: the method's stability region reaches about `-3.3` on the
//! negative real axis, so a step is limited to about `3.3 / |lambda_max|`.
//! For the levitated machine the fastest roots are the AMB
//! derivative filter (1e4 rad/s), the amplifier (about 9.4e3 rad/s) and the
//! highest kept rotor mode; the step limit (about 0.3 ms) is longer than the
//! 0.1 ms sampling interval, so an explicit method is the efficient choice
//! here. The drop adds the inner-race friction eigenvalue near
//! 1e5 1/s (and up to about 3e5 1/s with the housings and the contact
//! damping), which pins this method at about 13 us steps; there the
//! Rosenbrock-W method [`crate::RosenbrockW`] takes over, with the
//! contacts' Jacobian from [`OdeSystem::stiff_jacobian`].

use super::{
    check_step_limit, check_tolerances, step_after_accept, Attempts, DenseStepper, InitialStep,
    IntegratorError, Landing, OdeSystem, StepStats, Tolerances,
};

// Dormand-Prince 5(4) coefficients (Hairer, Norsett & Wanner 1993, table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (DOPRI5's CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// The Dormand-Prince 5(4) method with dense output (see the module docs).
#[derive(Debug, Clone)]
pub struct Dopri5 {
    tol: Tolerances,
    /// Largest step allowed, s.
    pub h_max: f64,
    /// Maximum number of steps (accepted plus rejected) per `step` call
    /// sequence; guards against a runaway integration.
    pub max_steps: u64,
    t: f64,
    t_old: f64,
    h: f64,
    err_old: f64,
    y: Vec<f64>,
    y_new: Vec<f64>,
    y_stage: Vec<f64>,
    k: [Vec<f64>; 7],
    cont: [Vec<f64>; 5],
    stats: StepStats,
    started: bool,
}

impl Dopri5 {
    /// A stepper for a system of `dim` states with tolerances `tol` and the
    /// step limit `h_max` (s). Call [`DenseStepper::restart`] before the
    /// first step.
    pub fn new(dim: usize, tol: Tolerances, h_max: f64) -> Result<Self, IntegratorError> {
        check_tolerances(&tol, dim)?;
        check_step_limit(h_max)?;
        let v = || vec![0.0; dim];
        Ok(Dopri5 {
            tol,
            h_max,
            max_steps: u64::MAX,
            t: 0.0,
            t_old: 0.0,
            h: 0.0,
            err_old: 1e-4,
            y: v(),
            y_new: v(),
            y_stage: v(),
            k: [v(), v(), v(), v(), v(), v(), v()],
            cont: [v(), v(), v(), v(), v()],
            stats: StepStats::default(),
            started: false,
        })
    }

    /// The tolerances.
    pub fn tolerances(&self) -> &Tolerances {
        &self.tol
    }

    /// Other tolerances (checked as in [`Dopri5::new`]), from the next step on.
    pub fn set_tolerances(&mut self, tol: Tolerances) -> Result<(), IntegratorError> {
        check_tolerances(&tol, self.y.len())?;
        self.tol = tol;
        Ok(())
    }

    /// Initial step size ([`InitialStep::step`]), using `k[0] = f(t, y)`.
    fn initial_step<S: OdeSystem>(&mut self, system: &mut S) -> f64 {
        let (f0, rest) = self.k.split_at_mut(1);
        let start = InitialStep {
            tol: &self.tol,
            t: self.t,
            y: &self.y,
            f0: &f0[0],
            order: 4,
            h_max: self.h_max,
        };
        start.step(system, &mut self.y_stage, &mut rest[0], &mut self.stats)
    }
}

impl DenseStepper for Dopri5 {
    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn t_prev(&self) -> f64 {
        self.t_old
    }

    fn restart<S: OdeSystem>(&mut self, system: &mut S, t: f64, y: &[f64]) {
        self.t = t;
        self.t_old = t;
        self.y.copy_from_slice(y);
        system.rhs(t, &self.y, &mut self.k[0]);
        self.stats.evaluations += 1;
        self.h = self.initial_step(system);
        self.err_old = 1e-4;
        // Dense output of a zero-length step: the constant state.
        self.cont[0].copy_from_slice(y);
        for c in &mut self.cont[1..] {
            c.iter_mut().for_each(|v| *v = 0.0);
        }
        self.started = true;
    }

    /// Re-evaluates the first stage at the current point (FSAL no longer
    /// holds across the jump) and keeps the step size and the controller's
    /// memory; the dense output becomes the constant state.
    fn resume<S: OdeSystem>(&mut self, system: &mut S) {
        if !self.started {
            let y = self.y.clone();
            self.restart(system, self.t, &y);
            return;
        }
        system.rhs(self.t, &self.y, &mut self.k[0]);
        self.stats.evaluations += 1;
        self.t_old = self.t;
        self.cont[0].copy_from_slice(&self.y);
        for c in &mut self.cont[1..] {
            c.iter_mut().for_each(|v| *v = 0.0);
        }
    }

    fn step<S: OdeSystem>(&mut self, system: &mut S, t_max: f64) -> Result<f64, IntegratorError> {
        const BETA: f64 = 0.04;
        const EXPO1: f64 = 0.2 - BETA * 0.75;
        let n = self.y.len();
        if !self.started {
            let y = self.y.clone();
            self.restart(system, self.t, &y);
        }
        let mut attempts = Attempts::new(self.max_steps);
        loop {
            attempts.next()?;
            let Some(Landing { h, last }) = Landing::of(self.t, t_max, self.h, self.h_max)? else {
                return Ok(self.t);
            };
            let t = self.t;
            // Re-sliced to length n so that the stage loops carry no bounds
            // checks (and vectorise).
            let y = &self.y[..n];
            let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
            let (k1, k2, k3, k4, k5, k6, k7) = (
                &mut k1[..n],
                &mut k2[..n],
                &mut k3[..n],
                &mut k4[..n],
                &mut k5[..n],
                &mut k6[..n],
                &mut k7[..n],
            );
            let ys = &mut self.y_stage[..n];
            for i in 0..n {
                ys[i] = y[i] + h * A21 * k1[i];
            }
            system.rhs(t + C2 * h, ys, k2);
            for i in 0..n {
                ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            system.rhs(t + C3 * h, ys, k3);
            for i in 0..n {
                ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
            system.rhs(t + C4 * h, ys, k4);
            for i in 0..n {
                ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
            system.rhs(t + C5 * h, ys, k5);
            for i in 0..n {
                ys[i] = y[i]
                    + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
            let t_new = if last { t_max } else { t + h };
            system.rhs(t_new, ys, k6);
            let yn = &mut self.y_new[..n];
            for i in 0..n {
                yn[i] = y[i]
                    + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
            system.rhs(t_new, yn, k7);
            self.stats.evaluations += 6;

            let mut err = 0.0;
            let mut finite = true;
            for i in 0..n {
                let e = h
                    * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
                let sk = self.tol.weight(i, y[i], yn[i]);
                err += (e / sk) * (e / sk);
                finite &= yn[i].is_finite();
            }
            let err = (err / n as f64).sqrt();
            if !finite || !err.is_finite() {
                // Retry with a much smaller step; a state that is infinite
                // at every step size is reported.
                self.h = attempts.retry_not_finite(&mut self.stats, self.t, h)?;
                continue;
            }
            let fac11 = err.powf(EXPO1);
            if err <= 1.0 {
                // Accept: the PI controller picks the next step.
                let fac = (fac11 / self.err_old.powf(BETA) / 0.9).clamp(0.1, 5.0);
                let h_next = attempts.limit_growth(h / fac, h);
                self.err_old = err.max(1e-4);
                // Dense output coefficients for [t, t_new].
                for i in 0..n {
                    let ydiff = yn[i] - y[i];
                    let bspl = h * k1[i] - ydiff;
                    self.cont[0][i] = y[i];
                    self.cont[1][i] = ydiff;
                    self.cont[2][i] = bspl;
                    self.cont[3][i] = ydiff - h * k7[i] - bspl;
                    self.cont[4][i] = h
                        * (D1 * k1[i]
                            + D3 * k3[i]
                            + D4 * k4[i]
                            + D5 * k5[i]
                            + D6 * k6[i]
                            + D7 * k7[i]);
                }
                self.k.swap(0, 6);
                std::mem::swap(&mut self.y, &mut self.y_new);
                self.t_old = t;
                self.t = t_new;
                self.h = step_after_accept(last, h_next, self.h, self.h_max);
                self.stats.accepted += 1;
                return Ok(self.t);
            }
            attempts.reject(&mut self.stats);
            self.h = h / (fac11 / 0.9).min(5.0);
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.t - self.t_old;
        let theta = if h > 0.0 { (t - self.t_old) / h } else { 0.0 };
        let theta1 = 1.0 - theta;
        let [c0, c1, c2, c3, c4] = &self.cont;
        for i in 0..out.len() {
            out[i] = c0[i] + theta * (c1[i] + theta1 * (c2[i] + theta * (c3[i] + theta1 * c4[i])));
        }
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    /// Takes the new tolerances (checked when the system was built; a
    /// mismatch keeps the old ones).
    fn change_phase(&mut self, _stiff: bool, tol: &Tolerances) {
        let _ = self.set_tolerances(tol.clone());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::Sampler;

    /// Harmonic oscillator `x'' = -w^2 x`.
    struct Oscillator(f64);
    impl OdeSystem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -self.0 * self.0 * y[0];
        }
    }

    fn run(tol: f64) -> (Vec<f64>, StepStats) {
        let w = 2.0 * std::f64::consts::PI * 50.0;
        let mut sys = Oscillator(w);
        let mut st = Dopri5::new(2, Tolerances::uniform(tol, tol), 1.0).unwrap();
        st.restart(&mut sys, 0.0, &[1.0, 0.0]);
        let mut sampler = Sampler::new(0.0, 10_000.0);
        let mut buf = [0.0; 2];
        let mut err = Vec::new();
        while st.t() < 0.2 {
            st.step(&mut sys, 0.2).unwrap();
            sampler.drain(&st, &mut buf, |_, t, y| err.push(y[0] - (w * t).cos()));
        }
        (err, st.stats())
    }

    #[test]
    fn dense_output_tracks_the_exact_solution_and_converges() {
        let (e1, s1) = run(1e-6);
        let (e2, s2) = run(1e-9);
        assert_eq!(e1.len(), 2001);
        let m1 = e1.iter().fold(0.0f64, |a, e| a.max(e.abs()));
        let m2 = e2.iter().fold(0.0f64, |a, e| a.max(e.abs()));
        println!("max error {m1:.2e} ({s1:?}), {m2:.2e} ({s2:?})");
        assert!(m1 < 1e-4 && m2 < 1e-7 && m2 < m1 / 100.0);
        assert!(s2.accepted > s1.accepted);
    }

    #[test]
    fn default_jacobian_is_the_matrix() {
        let mut sys = Oscillator(3.0);
        let mut jac = [0.0; 4];
        sys.jacobian(0.0, &[0.5, 0.1], &mut jac);
        assert!((jac[0]).abs() < 1e-6 && (jac[1] + 9.0).abs() < 1e-6);
        assert!((jac[2] - 1.0).abs() < 1e-6 && jac[3].abs() < 1e-6);
    }
}
