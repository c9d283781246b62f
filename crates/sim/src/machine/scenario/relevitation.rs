//! Re-levitation: switching the AMBs back on after a drop, bumplessly, at a
//! scheduled instant (a break point of the integration).

use crate::ode::DenseStepper;

use super::super::SimError;
use super::Simulation;

/// A scheduled re-levitation: the AMBs switch back on at `t_s`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Relevitation {
    t_s: f64,
    /// The controllers' integral states that hold the rotor's weight at
    /// the centre (from [`crate::Machine::equilibrium`]), per AMB plane and axis.
    integrals: Vec<f64>,
    /// The switch has happened.
    done: bool,
}

impl<D: DenseStepper> Simulation<D> {
    /// The re-levitation time, once it has happened, s.
    pub fn relevitated_at_s(&self) -> Option<f64> {
        self.relevitation
            .as_ref()
            .and_then(|r| r.done.then_some(r.t_s))
    }

    /// Switches the AMBs back on at `t_s` (a breakpoint: the integrator
    /// restarts there), so that every sample at `t >= t_s` shows them on.
    /// The drive stays as it is (off after a drop).
    ///
    /// At the switch the controllers restart bumplessly: each axis's
    /// derivative-filter state is set to the current error (`d = e`, so the
    /// filtered derivative `kd wf (e - d)` starts at zero instead of kicking
    /// with the whole fall), and its integral state to the value that holds
    /// the rotor's weight with the sensors at their set-points (the static
    /// equilibrium of [`crate::Machine::equilibrium`] with the rig's own
    /// set-points; zero without integral gain): the loop then only has to
    /// lift the rotor back to the set-points, not wind its integral up
    /// again. The set-points return to the rig's (the centre), also after a
    /// drop from a delevitation offset. The filter starts from the
    /// displacement at the sensor (without runout or noise). The
    /// amplifier current continues from its present (decayed) value, the
    /// bias current is back at once (the model has no bias dynamics).
    ///
    /// Fails (`SimError::Scenario`, key `relevitate_s`) when the scenario
    /// has no AMB switch-off before `t_s`, when the AMBs have already been
    /// switched back on, or when `t_s` lies before the integrator's time or
    /// a sample at or after it has already been produced: to re-levitate
    /// in the past, restart from a clone taken earlier (`Simulation` is
    /// `Clone`). Use [`Simulation::relevitate_now`] for "at the next
    /// sample".
    pub fn relevitate_at(&mut self, t_s: f64) -> Result<(), SimError> {
        let bad = |reason: String| {
            Err(SimError::Scenario {
                key: "relevitate_s",
                reason,
            })
        };
        if !t_s.is_finite() {
            return bad(format!("must be finite, got {t_s}"));
        }
        if self.machine.amb_off >= t_s {
            return bad(format!(
                "the AMBs are on at {t_s} s (switch-off at {} s)",
                self.machine.amb_off
            ));
        }
        if self.relevitation.is_some() {
            return bad("a re-levitation is already scheduled".into());
        }
        let t_int = self.stepper.t();
        let last = self
            .sampler
            .next
            .checked_sub(1)
            .map(|k| self.sampler.time_of(k));
        if t_s < t_int || last.is_some_and(|tl| tl >= t_s) {
            return bad(format!(
                "{t_s} s is in the past: integrated to {t_int} s, samples produced up to {} s",
                last.unwrap_or(f64::NAN)
            ));
        }
        let l = self.machine.layout;
        // The integral states of the equilibrium about the set-points the
        // re-levitation returns to (the rig's own, see `switch_ambs_on`).
        let rig_setpoints: Vec<[f64; 2]> =
            self.machine.ambs.iter().map(|a| a.rig_setpoint).collect();
        let eq = self
            .machine
            .equilibrium_with(self.machine.speed_set, &rig_setpoints)?;
        let eq = &eq;
        let integrals = (0..self.machine.ambs.len())
            .flat_map(|k| (0..2).map(move |axis| eq[l.amb_integral(k, axis)]))
            .collect();
        self.relevitation = Some(Relevitation {
            t_s,
            integrals,
            done: false,
        });
        if t_s == t_int {
            self.apply_switches(t_s);
        } else if t_s < self.duration {
            let at = self.breaks.partition_point(|&b| b < t_s);
            if self.breaks.get(at) != Some(&t_s) {
                self.breaks.insert(at, t_s);
            }
        }
        Ok(())
    }

    /// Re-levitates at the next sample the integrator produces
    /// ([`Simulation::next_sample_index`]; samples already queued keep the
    /// AMBs off). Returns that sample's index.
    pub fn relevitate_now(&mut self) -> Result<u64, SimError> {
        let k = self.sampler.next;
        self.relevitate_at(self.sampler.time_of(k))?;
        Ok(k)
    }

    /// The AMBs on at `t` with bumpless controller states (see
    /// [`Simulation::relevitate_at`]); restarts the integrator there.
    fn switch_ambs_on(&mut self, t: f64, integrals: &[f64]) {
        let m = &mut self.machine;
        m.amb_on = true;
        m.amb_off = f64::INFINITY;
        let l = m.layout;
        let mut y = self.stepper.y().to_vec();
        // The filter starts at what the sensor reports (runout, and the
        // noise held over the current sensor interval, included).
        if m.sensors.held() {
            m.hold_sensors(m.sensors.clock.interval_of(t), &y);
        }
        // Back to the rig's own set-points: the delevitation offset only
        // placed the rotor for the drop.
        for amb in &mut m.ambs {
            amb.setpoint = amb.rig_setpoint;
        }
        let phi = y[l.angle()];
        for (k, amb) in m.ambs.iter().enumerate() {
            let sensor = m.point_displacement(amb.sensor_point, &y);
            let runout = m.sensors.runout_at(amb.sensor, phi);
            for axis in 0..2 {
                let reported = sensor[axis] + runout[axis] + m.held[2 * amb.sensor + axis];
                y[l.amb_integral(k, axis)] = integrals[2 * k + axis];
                y[l.amb_filter(k, axis)] = reported - amb.setpoint[axis];
            }
        }
        // Levitated again: not stiff, the levitated tolerances.
        self.stepper.change_phase(false, &self.levitated_tolerances);
        self.stepper.restart(&mut self.machine, t, &y);
    }

    /// Switches the AMBs on when the scheduled re-levitation's time has come
    /// (called at every switch point of the run).
    pub(super) fn apply_relevitation(&mut self, t: f64) {
        if let Some(rel) = &mut self.relevitation {
            if !rel.done && t >= rel.t_s && !self.machine.amb_on {
                rel.done = true;
                let integrals = rel.integrals.clone();
                self.switch_ambs_on(t, &integrals);
            }
        }
    }
}
