//! A run of the machine: [`Scenario`] (what happens when), [`Simulation`]
//! (the driver that integrates it and streams [`Sample`]s at exactly `fs`),
//! the AMB switch-off at a given angle and the re-levitation.

use std::collections::VecDeque;

use crate::angle_switch::AngleSwitch;
use crate::contact::ContactState;
use crate::ode::{DenseStepper, IntegratorError, Sampler, Tolerances};
use crate::ode::{Method, Stepper};
use crate::sensor::{Adc, SensorNoise};

use super::{Machine, PointKind, SimError, SimTolerances};

mod relevitation;
use relevitation::Relevitation;

/// One output sample of a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Sample index `k` (`t = k / fs`).
    pub index: u64,
    /// Time, s.
    pub t_s: f64,
    /// Spin speed, rad/s.
    pub speed_rad_s: f64,
    /// Rotor angle, rad (not wrapped).
    pub angle_rad: f64,
    /// True while the AMBs are on.
    pub amb_on: bool,
    /// Rotor-centre displacement `(x, y)` at each backup-bearing plane, m
    /// (the model's true value).
    pub backup_bearings: Vec<[f64; 2]>,
    /// The measured rotor centre at each backup-bearing plane, m: the true
    /// centre plus sensor noise, through the ADC ([`crate::SensorModel`]); what a
    /// drop log's `<bearing>_x`, `<bearing>_y` hold. Equal to
    /// `backup_bearings` without noise and ADC.
    pub measured_backup_bearings: Vec<[f64; 2]>,
    /// Rotor-centre displacement at each sensor plane, m (true value).
    pub sensors: Vec<[f64; 2]>,
    /// What each sensor reports, m: the displacement plus the sensing
    /// surface's runout plus noise, through the ADC ([`crate::SensorModel`]);
    /// while the AMBs are on, what their controllers read at this instant.
    pub sensor_signals: Vec<[f64; 2]>,
    /// Active brake torque on the rotor, N*m (<= 0 for positive spin).
    pub brake_torque_n_m: f64,
    /// Displacement at each AMB actuator plane, m.
    pub ambs: Vec<[f64; 2]>,
    /// Control current of each AMB plane `(i_x, i_y)`, A.
    pub amb_currents: Vec<[f64; 2]>,
    /// Actuator force of each AMB plane on the rotor `(F_x, F_y)`, N.
    pub amb_forces: Vec<[f64; 2]>,
    /// Housing (stator) displacement `(x, y)` of each backup bearing, m.
    pub housings: Vec<[f64; 2]>,
    /// Penetration at each backup bearing, m (< 0: the remaining gap).
    pub penetration_m: Vec<f64>,
    /// Normal contact force at each backup bearing, N.
    pub normal_force_n: Vec<f64>,
    /// Inner-race speed of each backup bearing, rad/s.
    pub race_speed_rad_s: Vec<f64>,
    /// Mechanical energy ([`Machine::mechanical_energy`]), J.
    pub energy_j: f64,
}

/// How a run starts.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Start {
    /// At the static equilibrium under gravity ([`Machine::equilibrium`]).
    #[default]
    Equilibrium,
    /// Rotor centred and at rest, controllers at zero, spin at the set speed.
    Centred,
    /// A given state vector ([`crate::Layout`]).
    State(Vec<f64>),
}

/// A run of the machine.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Drive set speed, rpm (also the initial speed).
    pub speed_rpm: f64,
    /// Length of the run, s; samples at `t = 0, 1/fs, ...` up to it.
    pub duration_s: f64,
    /// AMB switch-off time, s (none: always on).
    pub amb_off_s: Option<f64>,
    /// Drive switch-off time, s (none: always on).
    pub drive_off_s: Option<f64>,
    /// Initial state.
    pub start: Start,
    /// Integrator tolerances while the AMBs are on.
    pub tolerances: SimTolerances,
    /// Integrator tolerances from the AMB switch-off on (default
    /// [`SimTolerances::DROP`]).
    pub drop_tolerances: SimTolerances,
    /// Output rate, Hz (none: the rig's `fs_hz`).
    pub fs_hz: Option<f64>,
    /// Direction `A` of the delevitation offset, deg: the AMB set-points
    /// hold the rotor centre in this direction at every backup-bearing
    /// plane (0 deg on `+x`, counter-clockwise, the rotor spinning
    /// counter-clockwise).
    pub offset_angle_deg: f64,
    /// Delevitation offset `f`, a fraction of each backup bearing's radial
    /// clearance `c` in `[0, 1)`: the rotor centre sits at
    /// `f c (cos A, sin A)` at each backup-bearing plane
    /// ([`Machine::setpoints_for_backup_targets`]). 0 (the default) keeps
    /// the rig's own AMB set-points.
    pub delevitation_offset: f64,
    /// Switch the AMBs and the drive off at an angle of the levitated
    /// rotor's centre of mass instead of at a time ([`crate::AngleSwitch`];
    /// none: at `amb_off_s` and `drive_off_s`, which must then be none).
    /// The run then lasts `duration_s - from_s` after the switch-off (as
    /// long after it as after a switch-off at `from_s`).
    pub delevitation_at_angle: Option<AngleSwitch>,
    /// Standard deviation of the Gaussian sensor noise per axis, m (0: none;
    /// [`crate::SensorModel`]).
    pub sensor_noise_m: f64,
    /// ADC resolution (LSB size) of the sensor signals, m (none: no
    /// quantisation).
    pub adc_resolution_m: Option<f64>,
    /// Seed of the sensor noise: the same seed gives bitwise the same run.
    pub seed: u64,
    /// Integration method of [`Simulation::new`] (default
    /// [`Method::Auto`]: the explicit Dormand-Prince 5(4) while levitated,
    /// the Rosenbrock-W method ROS34PW2 from the AMB switch-off on).
    pub method: Method,
}

impl Scenario {
    /// Levitated at `speed_rpm` for `duration_s`, from equilibrium.
    pub fn levitated(speed_rpm: f64, duration_s: f64) -> Self {
        Scenario {
            speed_rpm,
            duration_s,
            amb_off_s: None,
            drive_off_s: None,
            start: Start::Equilibrium,
            tolerances: SimTolerances::default(),
            drop_tolerances: SimTolerances::DROP,
            fs_hz: None,
            offset_angle_deg: 0.0,
            delevitation_offset: 0.0,
            delevitation_at_angle: None,
            sensor_noise_m: 0.0,
            adc_resolution_m: None,
            seed: 0,
            method: Method::Auto,
        }
    }

    /// A drop: levitated at `speed_rpm` from equilibrium, AMBs and drive off
    /// at `delevitation_s` (the drive stops at delevitation), then
    /// `drop_duration_s` more (the CLI's defaults: 1 s and 6 s).
    pub fn drop(speed_rpm: f64, delevitation_s: f64, drop_duration_s: f64) -> Self {
        Scenario {
            amb_off_s: Some(delevitation_s),
            drive_off_s: Some(delevitation_s),
            ..Scenario::levitated(speed_rpm, delevitation_s + drop_duration_s)
        }
    }
}

/// A running simulation: an iterator over its samples (produced while it
/// runs, so a consumer can stream them), each `Ok(Sample)` or, once, the
/// error that stopped it.
#[derive(Debug)]
pub struct Simulation<D = Stepper> {
    machine: Machine,
    stepper: D,
    sampler: Sampler,
    breaks: Vec<f64>,
    duration: f64,
    queue: VecDeque<Sample>,
    buf: Vec<f64>,
    done: bool,
    drive_off: f64,
    /// The integrator tolerances from the AMB switch-off on.
    drop_tolerances: Tolerances,
    /// The integrator tolerances while the AMBs are on.
    levitated_tolerances: Tolerances,
    /// An error met while samples before it were still queued.
    error: Option<SimError>,
    /// A scheduled re-levitation ([`Simulation::relevitate_at`]).
    relevitation: Option<Relevitation>,
    /// A pending switch-off at an angle of the centre of mass.
    angle_search: Option<AngleSearch>,
    /// The AMB switch-off, once it has happened.
    switch_off: Option<SwitchOff>,
}

/// The AMB switch-off of a run: when, and the state the integrator
/// continued from (before the switch's own jumps, such as the coil
/// currents of an instant switch-off).
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchOff {
    /// Time of the switch-off, s.
    pub t_s: f64,
    /// The state at that instant ([`crate::Layout`]).
    pub state: Vec<f64>,
}

/// The search for the switch-off instant of [`Scenario::delevitation_at_angle`]
/// ([`crate::angle_switch`]).
#[derive(Debug, Clone, PartialEq)]
struct AngleSearch {
    /// The target angle, deg (for messages).
    angle_deg: f64,
    /// `(cos A, sin A)`.
    direction: [f64; 2],
    /// +1: the orbit runs counter-clockwise, -1: clockwise.
    sense: f64,
    /// The search starts here, s.
    from_s: f64,
    /// And gives up here, s.
    give_up_s: f64,
    /// The run lasts this long after the switch-off, s.
    drop_length_s: f64,
    /// The state at the start of the step being checked.
    y_start: Vec<f64>,
    /// Unwrapped angle of the centre of mass at the last check and the
    /// least and largest so far, rad (for the message when it fails).
    seen: Option<[f64; 3]>,
}

impl<D: Clone> Clone for Simulation<D> {
    /// A copy that continues from the same point (a pending error is not
    /// copied: the copy of a failed run just ends).
    fn clone(&self) -> Self {
        Simulation {
            machine: self.machine.clone(),
            stepper: self.stepper.clone(),
            sampler: self.sampler,
            breaks: self.breaks.clone(),
            duration: self.duration,
            queue: self.queue.clone(),
            buf: self.buf.clone(),
            done: self.done,
            drive_off: self.drive_off,
            drop_tolerances: self.drop_tolerances.clone(),
            levitated_tolerances: self.levitated_tolerances.clone(),
            error: None,
            relevitation: self.relevitation.clone(),
            angle_search: self.angle_search.clone(),
            switch_off: self.switch_off.clone(),
        }
    }
}

impl Simulation<Stepper> {
    /// Starts a run with the scenario's [`Method`] (steps of at most 1 ms)
    /// and the tolerances of [`Machine::tolerances`].
    pub fn new(machine: Machine, scenario: &Scenario) -> Result<Simulation, SimError> {
        Simulation::with_stepper(machine, scenario, |dim, tol| {
            Stepper::new(scenario.method, dim, tol, 1e-3)
        })
    }
}

impl<D: DenseStepper> Simulation<D> {
    /// Starts a run with another method: `make(dim, tolerances)` builds the
    /// stepper (e.g. a stiff method for the drop's contacts) from the state
    /// dimension and the per-state tolerances of [`Machine::tolerances`].
    pub fn with_stepper(
        mut machine: Machine,
        scenario: &Scenario,
        make: impl FnOnce(usize, Tolerances) -> Result<D, IntegratorError>,
    ) -> Result<Simulation<D>, SimError> {
        let fs = scenario.fs_hz.unwrap_or(machine.fs_hz);
        let bad = |key, reason: String| Err(SimError::Scenario { key, reason });
        if !(fs > 0.0 && fs.is_finite()) {
            return bad("fs_hz", format!("must be > 0, got {fs}"));
        }
        if !scenario.speed_rpm.is_finite() {
            return bad(
                "speed_rpm",
                format!("must be finite, got {}", scenario.speed_rpm),
            );
        }
        if scenario.speed_rpm.abs() > crate::limits::MAX_SPEED_RPM {
            return bad(
                "speed_rpm",
                format!(
                    "{:e} rpm: faster than the {:e} rpm of any rotor",
                    scenario.speed_rpm,
                    crate::limits::MAX_SPEED_RPM
                ),
            );
        }
        if !(scenario.duration_s > 0.0 && scenario.duration_s.is_finite()) {
            return bad(
                "duration_s",
                format!("must be > 0, got {}", scenario.duration_s),
            );
        }
        if fs > crate::limits::MAX_FS_HZ {
            return bad(
                "fs_hz",
                format!(
                    "{fs:e} Hz: the simulator takes at most {:e} Hz",
                    crate::limits::MAX_FS_HZ
                ),
            );
        }
        if let Err(reason) =
            crate::limits::check_run_samples(scenario.duration_s, fs, machine.backups.len())
        {
            return bad("duration_s", reason);
        }
        for (key, v) in [
            ("amb_off_s", scenario.amb_off_s),
            ("drive_off_s", scenario.drive_off_s),
        ] {
            if let Some(v) = v {
                if !(v >= 0.0 && v.is_finite()) {
                    return bad(key, format!("must be >= 0, got {v}"));
                }
            }
        }
        for (key, tol) in [
            ("tolerances", scenario.tolerances),
            ("drop_tolerances", scenario.drop_tolerances),
        ] {
            if !(tol.rtol > 0.0
                && tol.displacement_atol_m > 0.0
                && tol.rtol.is_finite()
                && tol.displacement_atol_m.is_finite())
            {
                return bad(key, format!("must be > 0, got {tol:?}"));
            }
        }
        let (angle, offset) = (scenario.offset_angle_deg, scenario.delevitation_offset);
        if !angle.is_finite() {
            return bad("offset_angle_deg", format!("must be finite, got {angle}"));
        }
        if let Some(sw) = &scenario.delevitation_at_angle {
            if !sw.angle_deg.is_finite() {
                return bad("angle_deg", format!("must be finite, got {}", sw.angle_deg));
            }
            if !(sw.from_s >= 0.0 && sw.from_s < scenario.duration_s) {
                return bad(
                    "delevitation_at_angle",
                    format!(
                        "the search must start at or after 0 s and before the end of the run ({} s), got {} s",
                        scenario.duration_s, sw.from_s
                    ),
                );
            }
            if scenario.amb_off_s.is_some() || scenario.drive_off_s.is_some() {
                return bad(
                    "delevitation_at_angle",
                    "switches the AMBs and the drive off itself: amb_off_s and drive_off_s must be none".into(),
                );
            }
        }
        if !(0.0..1.0).contains(&offset) {
            return bad(
                "delevitation_offset",
                format!("must be in [0, 1) (a fraction of the clearance), got {offset}"),
            );
        }
        let sigma = scenario.sensor_noise_m;
        if !(sigma >= 0.0 && sigma.is_finite()) {
            return bad("sensor_noise_m", format!("must be >= 0, got {sigma}"));
        }
        if let Some(q) = scenario.adc_resolution_m {
            if !(q > 0.0 && q.is_finite()) {
                return bad("adc_resolution_m", format!("must be > 0, got {q}"));
            }
        }
        machine.sensors.noise = (sigma > 0.0).then(|| SensorNoise::new(scenario.seed, sigma));
        machine.sensors.adc = scenario.adc_resolution_m.map(|lsb| Adc { lsb });
        machine.held.iter_mut().for_each(|h| *h = 0.0);
        machine.held_interval = None;
        if offset > 0.0 {
            if machine.backups.is_empty() || machine.ambs.is_empty() {
                return bad(
                    "delevitation_offset",
                    "needs backup bearings and AMBs to place the rotor".into(),
                );
            }
            let (s, c) = angle.to_radians().sin_cos();
            let targets: Vec<[f64; 2]> = machine
                .backups
                .iter()
                .map(|b| {
                    let r = offset * b.contact.clearance;
                    [r * c, r * s]
                })
                .collect();
            let sp = machine.setpoints_for_backup_targets(&targets)?;
            for (amb, sp) in machine.ambs.iter_mut().zip(&sp) {
                if sp[0].hypot(sp[1]) >= amb.axis.air_gap_m {
                    return bad(
                        "delevitation_offset",
                        format!(
                            "puts the set-point of AMB {} at {:.3e} m, beyond its {:.3e} m air gap",
                            amb.name,
                            sp[0].hypot(sp[1]),
                            amb.axis.air_gap_m
                        ),
                    );
                }
                amb.setpoint = *sp;
            }
        }
        let tol = scenario.tolerances;
        let speed = scenario.speed_rpm * std::f64::consts::PI / 30.0;
        machine.speed_set = speed;
        machine.amb_off = scenario.amb_off_s.unwrap_or(f64::INFINITY);
        machine.amb_on = true;
        machine.drive_on = true;
        let l = machine.layout;
        let y0 = match &scenario.start {
            Start::Equilibrium => machine.equilibrium(speed)?,
            Start::Centred => {
                let mut y = vec![0.0; l.dim()];
                y[l.spin()] = speed;
                y[l.drive_integral()] = machine.drag_torque(speed);
                y
            }
            Start::State(y) => {
                if y.len() != l.dim() {
                    return bad(
                        "start",
                        format!("state has {} entries, the machine {}", y.len(), l.dim()),
                    );
                }
                y.clone()
            }
        };
        let angle_search = match &scenario.delevitation_at_angle {
            None => None,
            Some(sw) => {
                let orbit = machine.centre_of_mass_orbit(speed)?;
                if let Err(reason) = orbit.check_reaches(sw.angle_deg) {
                    return bad("angle_deg", reason);
                }
                let revolution_s = std::f64::consts::TAU / speed.abs();
                let give_up_s = sw.from_s + crate::angle_switch::SEARCH_REVOLUTIONS * revolution_s;
                let drop_length_s = scenario.duration_s - sw.from_s;
                if let Err(reason) = crate::limits::check_run_samples(
                    give_up_s + drop_length_s,
                    fs,
                    machine.backups.len(),
                ) {
                    return bad(
                        "duration_s",
                        format!("with the search for the angle: {reason}"),
                    );
                }
                let a = sw.angle_deg.to_radians();
                Some(AngleSearch {
                    angle_deg: sw.angle_deg,
                    direction: [a.cos(), a.sin()],
                    sense: if orbit.sense() < 0.0 { -1.0 } else { 1.0 },
                    from_s: sw.from_s,
                    give_up_s,
                    drop_length_s,
                    y_start: vec![0.0; l.dim()],
                    seen: None,
                })
            }
        };
        let levitated_tolerances = machine.tolerances(&tol, speed);
        let mut stepper = make(l.dim(), levitated_tolerances.clone())?;
        // Switches at t = 0.
        let mut y0 = y0;
        machine.drive_on = scenario.drive_off_s.is_none_or(|t| t > 0.0);
        let mut switch_off = None;
        if machine.amb_off <= 0.0 {
            switch_off = Some(SwitchOff {
                t_s: 0.0,
                state: y0.clone(),
            });
            machine.amb_on = false;
            for (k, amb) in machine.ambs.iter().enumerate() {
                if amb.axis.decay_s == 0.0 {
                    for axis in 0..2 {
                        y0[l.amb_current(k, axis)] = 0.0;
                    }
                }
            }
        }
        machine.brake_on = machine.brake.is_active() && machine.brake.start <= 0.0;
        if machine.amb_on && machine.sensors.held() {
            machine.hold_sensors(0, &y0);
        }
        machine.contact_states = vec![ContactState::default(); machine.backups.len()];
        machine.update_contacts(&y0);
        let drop_tolerances = machine.drop_tolerances(&scenario.drop_tolerances, speed);
        if !machine.amb_on {
            stepper.change_phase(true, &drop_tolerances);
        }
        stepper.restart(&mut machine, 0.0, &y0);
        // With a switch-off at an angle the run ends at the latest a drop's
        // length after the search gives up; the switch-off moves it back.
        let run_end = angle_search
            .as_ref()
            .map_or(scenario.duration_s, |a| a.give_up_s + a.drop_length_s);
        let mut breaks: Vec<f64> = [scenario.amb_off_s, scenario.drive_off_s]
            .into_iter()
            .flatten()
            .chain(machine.brake.break_points())
            .filter(|&b| b > 0.0 && b < run_end)
            .collect();
        breaks.push(run_end);
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        let drive_off = scenario.drive_off_s.unwrap_or(f64::INFINITY);
        let sim = Simulation {
            drive_off,
            drop_tolerances,
            levitated_tolerances,
            buf: vec![0.0; l.dim()],
            machine,
            stepper,
            sampler: Sampler::new(0.0, fs),
            breaks,
            duration: run_end,
            queue: VecDeque::new(),
            done: false,
            error: None,
            relevitation: None,
            angle_search,
            switch_off,
        };
        Ok(sim)
    }

    /// The machine.
    pub fn machine(&self) -> &Machine {
        &self.machine
    }

    /// Integrator counters so far.
    pub fn stats(&self) -> crate::ode::StepStats {
        self.stepper.stats()
    }

    /// The stepper (its counters, its last step).
    pub fn stepper(&self) -> &D {
        &self.stepper
    }

    /// Switches at time `t` (the AMBs, the drive) and the state jumps they
    /// cause: an instant AMB switch-off zeroes the coil currents.
    fn apply_switches(&mut self, t: f64) {
        if t >= self.drive_off {
            self.machine.drive_on = false;
        }
        let brake = self.machine.brake;
        if brake.is_active() && t >= brake.start {
            self.machine.brake_on = true;
        }
        if t >= self.machine.amb_off && self.machine.amb_on {
            self.machine.amb_on = false;
            let l = self.machine.layout;
            let mut y = self.stepper.y().to_vec();
            self.switch_off = Some(SwitchOff {
                t_s: t,
                state: y.clone(),
            });
            let mut changed = false;
            for (k, amb) in self.machine.ambs.iter().enumerate() {
                if amb.axis.decay_s == 0.0 {
                    for axis in 0..2 {
                        y[l.amb_current(k, axis)] = 0.0;
                        changed = true;
                    }
                }
            }
            if changed {
                self.stepper.restart(&mut self.machine, t, &y);
            }
        }
        self.apply_relevitation(t);
    }

    /// The time the integrator has reached, s (samples up to it may be
    /// queued, not yet yielded).
    pub fn integrated_to_s(&self) -> f64 {
        self.stepper.t()
    }

    /// Index of the next sample the integrator will produce (every sample
    /// before it has been produced: yielded or queued).
    pub fn next_sample_index(&self) -> u64 {
        self.sampler.next
    }

    /// Time of sample `k`, s.
    pub fn sample_time_s(&self, k: u64) -> f64 {
        self.sampler.time_of(k)
    }

    /// The AMB switch-off (its time and state), once it has happened.
    pub fn switch_off(&self) -> Option<&SwitchOff> {
        self.switch_off.as_ref()
    }

    /// Runs to the end, calling `on_sample` for each sample as it comes.
    pub fn run(mut self, mut on_sample: impl FnMut(&Sample)) -> Result<Simulation<D>, SimError> {
        for s in self.by_ref() {
            on_sample(&s?);
        }
        Ok(self)
    }

    /// Looks for the switch-off instant of [`Scenario::delevitation_at_angle`]
    /// within the step just taken from `t_start` ([`crate::angle_switch`]).
    /// Found: the stepper goes back to `t_start`, the instant becomes the
    /// AMB and drive switch-off (a break point) and the end of the run
    /// moves with it; returns true. Fails when the search runs out of
    /// revolutions.
    fn locate_angle_switch(&mut self, t_start: f64) -> Result<bool, SimError> {
        let Some(search) = &mut self.angle_search else {
            return Ok(false);
        };
        let t_end = self.stepper.t();
        if t_end <= search.from_s {
            return Ok(false);
        }
        let t0 = t_start.max(search.from_s);
        let machine = &self.machine;
        let stepper = &self.stepper;
        let l = machine.layout;
        let mut buf = vec![0.0; l.dim()];
        let mut position = |t: f64| -> [f64; 2] {
            if t == t_end {
                machine.centre_of_mass_in_clearance(stepper.y())
            } else {
                stepper.interpolate(t, &mut buf);
                machine.centre_of_mass_in_clearance(&buf)
            }
        };
        let [c, s] = search.direction;
        let sense = search.sense;
        let checks = crate::angle_switch::checks_for_step(t_end - t0, stepper.y()[l.spin()]);
        // Follow the angle at the checks (for the message if it is never
        // reached).
        for k in 0..=checks {
            let t = t0 + (t_end - t0) * k as f64 / checks as f64;
            let p = position(t);
            if p[0] == 0.0 && p[1] == 0.0 {
                // Exactly at the centre (a centred start): no angle.
                continue;
            }
            let a = p[1].atan2(p[0]);
            search.seen = Some(match search.seen {
                None => [a, a, a],
                Some([last, lo, hi]) => {
                    let u = last + crate::angle_switch::wrap_pi(a - last);
                    [u, lo.min(u), hi.max(u)]
                }
            });
        }
        // g: the centre of mass across the ray at A in the orbit's sense;
        // h: on the ray's side of the clearance centre.
        let found = crate::angle_switch::locate_upward_crossing(
            |t| {
                let p = position(t);
                [sense * (-s * p[0] + c * p[1]), c * p[0] + s * p[1]]
            },
            t0,
            t_end,
            checks,
        );
        let Some(t_e) = found else {
            if t_end >= search.give_up_s {
                let passed = match search.seen {
                    Some([_, lo, hi]) if hi - lo >= std::f64::consts::TAU => {
                        "every angle, but this one only against its orbit's sense".to_string()
                    }
                    Some([_, lo, hi]) => format!(
                        "only {:.1} to {:.1} deg, counter-clockwise",
                        lo.to_degrees().rem_euclid(360.0),
                        hi.to_degrees().rem_euclid(360.0)
                    ),
                    None => "no angle: it stayed at the centre".into(),
                };
                let reason = format!(
                    "the levitated rotor's centre of mass did not pass {} deg within {} revolutions after {} s (it passed {passed}): it is not on its steady orbit yet; levitate it longer (delevitation_s)",
                    search.angle_deg,
                    crate::angle_switch::SEARCH_REVOLUTIONS,
                    search.from_s,
                );
                return Err(SimError::Scenario {
                    key: "angle_deg",
                    reason,
                });
            }
            return Ok(false);
        };
        let y_start = std::mem::take(&mut search.y_start);
        let end = t_e + search.drop_length_s;
        self.angle_search = None;
        self.stepper.restart(&mut self.machine, t_start, &y_start);
        self.machine.update_contacts(&y_start);
        self.machine.amb_off = t_e;
        self.drive_off = t_e;
        // The switch-off becomes a break point and the run's end moves.
        self.breaks.retain(|&b| b < end && b != self.duration);
        self.breaks.push(t_e);
        self.breaks.push(end);
        self.breaks.sort_by(f64::total_cmp);
        self.breaks.dedup();
        self.duration = end;
        Ok(true)
    }

    fn advance(&mut self) -> Result<(), SimError> {
        let mut target = self.breaks[0];
        // Held sensor noise and quantisation (crate::sensor): while the AMB
        // loop reads it, every sensor instant is a break point, with the
        // held values of the interval that starts there.
        let mut at_sensor_instant = false;
        if self.machine.amb_on && self.machine.sensors.held() {
            let clock = self.machine.sensors.clock;
            let t0 = self.stepper.t();
            let j = clock.interval_of(t0);
            if self.machine.held_interval != Some(j) {
                let y = self.stepper.y().to_vec();
                self.machine.hold_sensors(j, &y);
                self.stepper.resume(&mut self.machine);
            }
            let next = clock.time_of(j + 1);
            if next < target {
                target = next;
                at_sensor_instant = true;
            }
        }
        let t_start = self.stepper.t();
        if let Some(search) = &mut self.angle_search {
            search.y_start.copy_from_slice(self.stepper.y());
        }
        self.stepper.step(&mut self.machine, target)?;
        if self.angle_search.is_some() && self.locate_angle_switch(t_start)? {
            // The step overshot the switch-off: it is taken again, to the
            // switch-off instant, before any sample of it is produced.
            return Ok(());
        }
        let machine = &self.machine;
        let queue = &mut self.queue;
        let duration = self.duration;
        // Samples at a switch time (or a sensor instant) show the state
        // after the switch: they are left for the restarted stepper.
        let last_break = self.breaks.len() == 1 && !at_sensor_instant;
        self.sampler.drain_until(
            &self.stepper,
            &mut self.buf,
            target,
            last_break,
            |k, t, y| {
                if t <= duration {
                    queue.push_back(machine.sample_of(k, t, y));
                }
            },
        );
        self.machine.update_contacts(self.stepper.y());
        let machine = &self.machine;
        let t = self.stepper.t();
        if machine.amb_on {
            if let Some((plane, displacement_m, air_gap_m)) =
                machine.outside_air_gap(self.stepper.y())
            {
                return Err(SimError::Unstable {
                    t_s: t,
                    plane,
                    displacement_m,
                    air_gap_m,
                });
            }
        }
        if t >= target && !at_sensor_instant {
            self.breaks.remove(0);
            if self.breaks.is_empty() {
                self.done = true;
            } else {
                let amb_was_on = self.machine.amb_on;
                self.apply_switches(t);
                if amb_was_on && !self.machine.amb_on {
                    // The contacts make the system stiff once the AMBs are
                    // off; the drop's tolerances apply.
                    self.stepper.change_phase(true, &self.drop_tolerances);
                }
                let y = self.stepper.y().to_vec();
                self.stepper.restart(&mut self.machine, t, &y);
            }
        }
        Ok(())
    }
}

impl<D: DenseStepper> Iterator for Simulation<D> {
    type Item = Result<Sample, SimError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(s) = self.queue.pop_front() {
                return Some(Ok(s));
            }
            if let Some(e) = self.error.take() {
                return Some(Err(e));
            }
            if self.done {
                return None;
            }
            if let Err(e) = self.advance() {
                // The samples before the failure come first, then the error.
                self.done = true;
                self.error = Some(e);
            }
        }
    }
}

impl Machine {
    fn sample_of(&self, index: u64, t: f64, y: &[f64]) -> Sample {
        let l = self.layout;
        let of = |kind| -> Vec<[f64; 2]> {
            self.points
                .iter()
                .enumerate()
                .filter(|(_, p)| p.kind == kind)
                .map(|(i, _)| self.point_displacement(i, y))
                .collect()
        };
        let mut amb_currents = Vec::with_capacity(self.ambs.len());
        let mut amb_forces = Vec::with_capacity(self.ambs.len());
        for (k, amb) in self.ambs.iter().enumerate() {
            let b = self.bias_factor(t, &amb.axis);
            let xa = self.point_displacement(amb.amb_point, y);
            let i = [y[l.amb_current(k, 0)], y[l.amb_current(k, 1)]];
            amb_currents.push(i);
            amb_forces.push([
                amb.axis.force(xa[0], i[0], b),
                amb.axis.force(xa[1], i[1], b),
            ]);
        }
        let nb = self.backups.len();
        let (mut housings, mut penetration_m, mut normal_force_n, mut race_speed_rad_s) = (
            Vec::with_capacity(nb),
            Vec::with_capacity(nb),
            Vec::with_capacity(nb),
            Vec::with_capacity(nb),
        );
        for b in 0..nb {
            let f = self.backup_forces(b, y);
            housings.push([y[l.housing(b)], y[l.housing(b) + 1]]);
            penetration_m.push(f.penetration);
            normal_force_n.push(f.normal);
            race_speed_rad_s.push(y[l.race_speed(b)]);
        }
        let energy_j = self.mechanical_energy_with(y, |b| penetration_m[b]);
        // What the sensors report (see crate::sensor): the displacement,
        // the runout, the noise of this sensor interval, through the ADC.
        let sensors = of(PointKind::Sensor);
        let backup_bearings = of(PointKind::BackupBearing);
        let phi = y[l.angle()];
        let noise = self
            .sensors
            .noise
            .is_some()
            .then(|| self.sensors.noise_of(self.sensors.clock.interval_of(t)));
        let noise = |ch: usize| noise.as_ref().map_or(0.0, |n| n[ch]);
        let ns = sensors.len();
        let sensor_signals = sensors
            .iter()
            .enumerate()
            .map(|(s, x)| {
                let r = self.sensors.runout_at(s, phi);
                [0, 1].map(|a| self.sensors.report(x[a] + r[a] + noise(2 * s + a)))
            })
            .collect();
        let measured_backup_bearings = backup_bearings
            .iter()
            .enumerate()
            .map(|(b, x)| [0, 1].map(|a| self.sensors.report(x[a] + noise(2 * (ns + b) + a))))
            .collect();
        Sample {
            sensor_signals,
            measured_backup_bearings,
            brake_torque_n_m: if self.brake_on {
                self.brake.torque_on_rotor(t, y[l.spin()])
            } else {
                0.0
            },
            housings,
            penetration_m,
            normal_force_n,
            race_speed_rad_s,
            energy_j,
            index,
            t_s: t,
            speed_rad_s: y[l.spin()],
            angle_rad: y[l.angle()],
            amb_on: self.amb_on,
            backup_bearings,
            sensors,
            ambs: of(PointKind::Amb),
            amb_currents,
            amb_forces,
        }
    }
}
