//! The drop test as `touchdown simulate`, `touchdown replay --sim` and the
//! parametric studies run it: a [`DropSpec`] (the scenario, in the words of
//! a drop test), [`run_drop`] (the simulation), and the figures of the drop
//! per backup bearing ([`DropSummary`]), computed from the simulated samples
//! by the severity engine exactly as `touchdown analyze` computes them from a
//! logged drop.
//!
//! Vval, Vvala and the regimes are computed from the *measured* positions
//! (what the drop log holds: true centre plus sensor noise, through the
//! ADC); contact figures (first contact, penetration, force) from the
//! model's true state.
//!
//! The event that Vval and Vvala score starts at the delevitation sample
//! (the first sample with the AMBs off, `t = delevitation_s`) and runs to the
//! end of the simulation: docs/design.md section 2 with `n = 1000` by default.

use crate::angle_switch::AngleSwitch;
use crate::machine::{Machine, MachineOptions, Sample, Scenario, SimError, Simulation};
use crate::rig::Rig;
use serde::Deserialize;
use touchdown_severity::EventSeverity;
use touchdown_severity::{RegimeClassifier, RegimeParams, RegimeSummary};

/// Default delevitation time, s: long enough for the AMB transients of the
/// levitated start to settle.
pub const DEFAULT_DELEVITATION_S: f64 = 1.0;
/// Default drop duration after delevitation, s.
pub const DEFAULT_DROP_DURATION_S: f64 = 6.0;
/// Default Vval window, samples (the published indicator's 1000).
pub const DEFAULT_WINDOW: u64 = 1000;

/// A drop test: levitated at `speed_rpm` until `delevitation_s`, when the
/// AMBs and the drive switch off, then `duration_s` of drop. With
/// `angle_deg` the switch-off waits, from `delevitation_s` on, for the
/// instant the rotor's centre of mass is at that angle on its orbit
/// ([`crate::AngleSwitch`]).
///
/// This is the `[scenario]` table of a study file and what the
/// `touchdown simulate` flags set (same names, units in the names).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropSpec {
    /// Rotor speed at delevitation, rpm (the drive holds it until then).
    pub speed_rpm: f64,
    /// Delevitation time, s (default 1).
    #[serde(default = "default_delevitation")]
    pub delevitation_s: f64,
    /// Drop duration after delevitation, s (default 6).
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Seed of the run's random inputs (sensor noise, ensemble
    /// perturbations).
    #[serde(default)]
    pub seed: u64,
    /// Vval window, samples (default 1000).
    #[serde(default = "default_window")]
    pub window: u64,
    /// Relative tolerance of the drop's integration, from the switch-off on
    /// (default: the simulator's, [`crate::machine::SimTolerances::DROP`]);
    /// a convergence check halves it.
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of a displacement in the drop's integration, m,
    /// from the switch-off on (default: the simulator's,
    /// [`crate::machine::SimTolerances::DROP`], 3e-8 m); the other states'
    /// absolute tolerances follow from it. With `rtol`, the drop's stated
    /// accuracy: a looser one takes fewer steps (docs/simulate.md measures
    /// what it costs in the figures).
    #[serde(default)]
    pub displacement_atol_m: Option<f64>,
    /// Standard deviation of a seeded random shift of the delevitation
    /// instant, s (default 0: none). A real switch-off is never timed to
    /// the microsecond against the rotor's angle and orbit, and a drop that
    /// is multistable lands in a different state for a shift this small;
    /// [`DropSpec::replicate`] uses it to perturb the drop's initial state.
    /// With `angle_deg` it shifts the switch-off angle instead, by the
    /// angle the rotor turns in that time (`w z sigma`, [`DropSpec::switch_angle_deg`]):
    /// the drop still starts exactly where its angle says, and the members
    /// of an ensemble start a small, known angle apart.
    #[serde(default)]
    pub delevitation_jitter_s: f64,
    /// The state the run starts from (default: levitated equilibrium).
    #[serde(default)]
    pub start: DropStart,
    /// Delevitation angle, deg (0 deg on `+x`, counter-clockwise, `y` up,
    /// the rotor spinning counter-clockwise): where the levitated rotor's
    /// centre of mass is, seen from the backup-bearing clearance centre, at
    /// the instant the AMBs and the drive switch off. The switch-off is the
    /// first instant at or after `delevitation_s` that puts the centre of
    /// mass there on its orbit ([`crate::AngleSwitch`]); an angle the
    /// orbit never passes is refused. Default: none, the switch-off at
    /// `delevitation_s` whatever the angle.
    #[serde(default)]
    pub angle_deg: Option<f64>,
    /// Delevitation offset: the AMB set-points hold the rotor centre this
    /// far from the bearing centre at the backup-bearing planes, a fraction
    /// of the clearance in `[0, 1)`, in the direction `offset_angle_deg`
    /// (default 0: the rig's own AMB set-points, the rotor held at the
    /// centre).
    #[serde(default)]
    pub offset: f64,
    /// Direction of the delevitation offset, deg (as `angle_deg`; default:
    /// `angle_deg`, or 0 without it, so that `offset` alone moves the rotor
    /// out towards the angle it is to drop at).
    #[serde(default)]
    pub offset_angle_deg: Option<f64>,
    /// Gaussian sensor noise per axis, standard deviation, m (default 0);
    /// it enters what the AMB loop reads and the logged positions.
    #[serde(default)]
    pub sensor_noise_m: f64,
    /// ADC resolution (LSB size) of the sensor signals, m (default: none).
    #[serde(default)]
    pub adc_resolution_m: Option<f64>,
}

/// The state a drop run starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DropStart {
    /// Levitated at the static equilibrium under gravity: the AMBs carry
    /// the weight and the shaft sags between them (its ends rise); released,
    /// the shaft's bending springs back as it falls.
    #[default]
    Equilibrium,
    /// Straight, centred and at rest (spinning at the set speed), the
    /// controllers at zero: with `delevitation_s = 0` the textbook free
    /// fall, first contact at `sqrt(2 c / g)`.
    Centred,
}

/// The delevitation-time spread of an ensemble member, s: a tenth of a
/// sample at 10 kHz, a 0.03 deg shift of the rotor angle at 5000 rpm.
pub const ENSEMBLE_JITTER_S: f64 = 1e-5;

fn default_delevitation() -> f64 {
    DEFAULT_DELEVITATION_S
}
fn default_duration() -> f64 {
    DEFAULT_DROP_DURATION_S
}
fn default_window() -> u64 {
    DEFAULT_WINDOW
}

impl DropSpec {
    /// A drop at `speed_rpm` with every other value at its default.
    pub fn at_speed(speed_rpm: f64) -> DropSpec {
        DropSpec {
            speed_rpm,
            delevitation_s: DEFAULT_DELEVITATION_S,
            duration_s: DEFAULT_DROP_DURATION_S,
            seed: 0,
            window: DEFAULT_WINDOW,
            rtol: None,
            displacement_atol_m: None,
            delevitation_jitter_s: 0.0,
            start: DropStart::Equilibrium,
            angle_deg: None,
            offset: 0.0,
            offset_angle_deg: None,
            sensor_noise_m: 0.0,
            adc_resolution_m: None,
        }
    }

    /// Member `k` of an ensemble of this drop: the same drop with its own
    /// seed (sensor noise, [`DropSpec::delevitation_jitter_s`]) and, unless
    /// the spec sets one, a delevitation jitter of [`ENSEMBLE_JITTER_S`].
    /// Member seeds are a fixed function of `(seed, k)`, so a replicate's
    /// result depends on nothing else (not on threads or shards).
    pub fn replicate(&self, k: u64) -> DropSpec {
        let mut r = self.clone();
        r.seed = splitmix64(self.seed ^ splitmix64(k.wrapping_add(0x5eed)));
        if r.delevitation_jitter_s == 0.0 {
            r.delevitation_jitter_s = ENSEMBLE_JITTER_S;
        }
        r
    }

    /// Reads a drop from a TOML table (a study's `[scenario]`), refusing
    /// unknown keys and impossible values with a message naming the key.
    pub fn from_table(table: &toml::Table) -> Result<DropSpec, String> {
        let spec: DropSpec = serde_path_to_error::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e: serde_path_to_error::Error<toml::de::Error>| {
                let path = e.path().to_string();
                let message = touchdown_severity::clip(e.inner().message());
                // A key's own error names it (a value of the wrong type);
                // an unknown or missing key is in the message already.
                if path == "." {
                    message
                } else {
                    format!("{}: {message}", touchdown_severity::clip(&path))
                }
            })?;
        spec.check()?;
        Ok(spec)
    }

    /// Checks the values, naming the key that is wrong.
    pub fn check(&self) -> Result<(), String> {
        let finite = |key: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("{key} must be finite, got {v}"))
            }
        };
        finite("speed_rpm", self.speed_rpm)?;
        if self.speed_rpm.abs() > crate::limits::MAX_SPEED_RPM {
            return Err(format!(
                "speed_rpm = {:e} rpm: faster than the {:e} rpm of any rotor",
                self.speed_rpm,
                crate::limits::MAX_SPEED_RPM
            ));
        }
        if !(self.delevitation_s >= 0.0 && self.delevitation_s.is_finite()) {
            return Err(format!(
                "delevitation_s must be >= 0 s, got {}",
                self.delevitation_s
            ));
        }
        if !(self.duration_s > 0.0 && self.duration_s.is_finite()) {
            return Err(format!("duration_s must be > 0 s, got {}", self.duration_s));
        }
        if self.window < 1 {
            return Err("window must be >= 1 sample".into());
        }
        if let Some(r) = self.rtol {
            if !(r > 0.0 && r < 1.0) {
                return Err(format!("rtol must be in (0, 1), got {r}"));
            }
        }
        if let Some(a) = self.displacement_atol_m {
            if !(a > 0.0 && a.is_finite()) {
                return Err(format!("displacement_atol_m must be > 0 m, got {a}"));
            }
        }
        if let Some(a) = self.angle_deg {
            finite("angle_deg", a)?;
        }
        if let Some(a) = self.offset_angle_deg {
            finite("offset_angle_deg", a)?;
        }
        if !(self.offset >= 0.0 && self.offset < 1.0) {
            return Err(format!(
                "offset must be a fraction of the clearance in [0, 1), got {}",
                self.offset
            ));
        }
        if !(self.sensor_noise_m >= 0.0 && self.sensor_noise_m.is_finite()) {
            return Err(format!(
                "sensor_noise_m must be >= 0 m, got {}",
                self.sensor_noise_m
            ));
        }
        if let Some(q) = self.adc_resolution_m {
            if !(q > 0.0 && q.is_finite()) {
                return Err(format!("adc_resolution_m must be > 0 m, got {q}"));
            }
        }
        let j = self.delevitation_jitter_s;
        if !(j >= 0.0 && j.is_finite()) {
            return Err(format!("delevitation_jitter_s must be >= 0 s, got {j}"));
        }
        Ok(())
    }

    /// Checks the drop against the rig it runs on: the run's samples
    /// (`check_run_samples`) and a Vval window that fits in
    /// the drop (a longer one leaves no complete window: no Vval, in every
    /// run). The message names the key.
    pub fn check_on(&self, rig: &Rig) -> Result<(), String> {
        self.check()?;
        let fs = rig.fs_hz;
        let run_s = self.delevitation_s + self.duration_s;
        crate::limits::check_run_samples(run_s, fs, rig.backup_bearings.len())
            .map_err(|e| format!("delevitation_s + duration_s = {e}"))?;
        let segments = (self.duration_s * fs).floor();
        if self.window as f64 > segments {
            return Err(format!(
                "window = {} samples is longer than the drop: duration_s = {} s at the rig's fs_hz = {fs} Hz is {segments} segments, so no tumbling window would be complete and no run would have a Vval",
                self.window, self.duration_s
            ));
        }
        Ok(())
    }

    /// The delevitation instant of this run without `angle_deg`, s:
    /// `delevitation_s` shifted by a normal variate of standard deviation
    /// `delevitation_jitter_s` (seeded), kept at or after 0. (With
    /// `angle_deg` the switch-off instant is found in the run, from
    /// `delevitation_s` on.)
    pub fn delevitation_time_s(&self) -> f64 {
        (self.delevitation_s + self.jitter_s()).max(0.0)
    }

    /// The switch-off angle of this run with `angle_deg`, deg: `angle_deg`
    /// shifted by the angle the rotor turns in this run's jitter of the
    /// delevitation instant (the normal variate of
    /// [`DropSpec::delevitation_time_s`] times `delevitation_jitter_s`),
    /// at `speed_rpm`. None without `angle_deg`.
    pub fn switch_angle_deg(&self) -> Option<f64> {
        let w = self.speed_rpm * std::f64::consts::PI / 30.0;
        self.angle_deg
            .map(|a| a + (w * self.jitter_s()).to_degrees())
    }

    /// This run's seeded shift of the delevitation instant, s (0 without
    /// jitter).
    fn jitter_s(&self) -> f64 {
        if self.delevitation_jitter_s == 0.0 {
            return 0.0;
        }
        use rand::SeedableRng;
        use rand_distr::Distribution;
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(splitmix64(self.seed ^ 0xde1e));
        let z: f64 = rand_distr::StandardNormal.sample(&mut rng);
        z * self.delevitation_jitter_s
    }

    /// The simulator's scenario: from equilibrium at the set speed, AMBs and
    /// drive off at `delevitation_s` (with `angle_deg`: at the first instant
    /// from then on with the centre of mass at [`DropSpec::switch_angle_deg`]),
    /// then `duration_s` of drop.
    pub fn scenario(&self) -> Result<Scenario, SimError> {
        self.check().map_err(|reason| SimError::Scenario {
            key: "drop",
            reason,
        })?;
        let mut s = Scenario::levitated(self.speed_rpm, self.delevitation_s + self.duration_s);
        match self.switch_angle_deg() {
            Some(angle_deg) => {
                s.delevitation_at_angle = Some(AngleSwitch {
                    angle_deg,
                    from_s: self.delevitation_s,
                });
            }
            None => {
                let t_off = self.delevitation_time_s();
                s.amb_off_s = Some(t_off);
                s.drive_off_s = Some(t_off);
            }
        }
        if let Some(r) = self.rtol {
            // The drop's integration (from the switch-off on); the levitated
            // second keeps its own tolerances.
            s.drop_tolerances.rtol = r;
        }
        if let Some(a) = self.displacement_atol_m {
            s.drop_tolerances.displacement_atol_m = a;
        }
        s.start = match self.start {
            DropStart::Equilibrium => crate::machine::Start::Equilibrium,
            DropStart::Centred => crate::machine::Start::Centred,
        };
        s.offset_angle_deg = self.offset_angle_deg.or(self.angle_deg).unwrap_or(0.0);
        s.delevitation_offset = self.offset;
        s.sensor_noise_m = self.sensor_noise_m;
        s.adc_resolution_m = self.adc_resolution_m;
        s.seed = self.seed;
        Ok(s)
    }
}

/// The whirl regimes after delevitation: seconds in each, the changes.
pub type Regimes = RegimeSummary;

/// The figures of one backup bearing over a drop.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingFigures {
    /// The bearing's name in the rig.
    pub name: String,
    /// Radial clearance, m.
    pub clearance_m: f64,
    /// Vval(n): the largest tumbling window's Vval, 1/s (`None`: the drop
    /// is shorter than one window).
    pub vval: Option<f64>,
    /// Vvala over the drop, 1/s.
    pub vvala: Option<f64>,
    /// Largest sliding-window Vval, 1/s.
    pub vval_sliding_max: f64,
    /// First contact, s after delevitation (`None`: never touched): where
    /// the sampled penetration, interpolated linearly between the last
    /// sample with a gap and the first with contact, crosses zero; in
    /// contact at delevitation: 0.
    pub first_contact_s: Option<f64>,
    /// Largest penetration of contact surface into race, m (0 when never
    /// touched).
    pub max_penetration_m: f64,
    /// Largest normal contact force, N.
    pub max_normal_force_n: f64,
    /// Whirl classification ([`touchdown_severity::RegimeClassifier`], its default
    /// settings: 50 ms windows, a whirl from one full turn); change times
    /// from delevitation.
    pub regimes: Regimes,
    /// Time after delevitation from which the inner race runs with the
    /// rotor to the end of the run, s (`None`: not even at its end): from
    /// then on the whirl that the two
    /// surface speeds imply averages at most [`SPEED_MATCH_WHIRL_RAD_S`]
    /// over every window of [`SPEED_MATCH_WINDOW_S`] (the definition is
    /// there).
    pub speed_match_s: Option<f64>,
    /// Inner-race speed at the end, rpm.
    pub final_race_speed_rpm: f64,
}

/// The whirl rate below which the inner race counts as running with the
/// rotor, rad/s: one turn a second.
///
/// The slip of the rotor surface over the race at the contact point is
/// `v_s = e theta' + w R_r - w_r R_ir` ([`crate::BackupContact`]; `e theta'` the
/// rotor centre's tangential velocity, `e` about the clearance `c` in
/// contact). Rolling without slip (`v_s = 0`) the centre therefore whirls
/// at `theta' = (w_r R_ir - w R_r) / c`: the surface-speed mismatch over the
/// clearance is the whirl the two speeds imply, and its integral from the
/// first contact, `Theta(t)`, the angle it would carry the centre round.
/// The race runs with the rotor from the earliest sample `t` (after the
/// first contact) from which every window of [`SPEED_MATCH_WINDOW_S`] to
/// the end of the run advances `Theta` by at most
/// `SPEED_MATCH_WHIRL_RAD_S * SPEED_MATCH_WINDOW_S` (one turn): rocking,
/// which rolls the centre back and forth through a limited arc while the
/// light race follows, keeps the match, and so does the creep of the
/// regularised friction under the bearing's drag (a few rad/s); a whirl
/// faster than one turn a second breaks it, and so do flights in which the
/// race coasts down. Within the run's last window (and in a run shorter
/// than one) the rest of the run stands for the window: its mean implied
/// whirl at most `SPEED_MATCH_WHIRL_RAD_S`.
///
/// A relative band on the surface speeds is no such measure: 2 % of a 30 mm
/// rotor's surface speed at 5000 rpm, over a 0.25 mm clearance, is a whirl
/// of 600 rad/s.
pub const SPEED_MATCH_WHIRL_RAD_S: f64 = 2.0 * std::f64::consts::PI;

/// The window of [`SPEED_MATCH_WHIRL_RAD_S`]'s mean, s.
pub const SPEED_MATCH_WINDOW_S: f64 = 1.0;

/// The figures of a drop.
#[derive(Debug, Clone, PartialEq)]
pub struct DropSummary {
    /// Per backup bearing, in the rig's order.
    pub bearings: Vec<BearingFigures>,
    /// Rotor speed at delevitation, rpm.
    pub delevitation_speed_rpm: f64,
    /// Rotor speed at the end, rpm.
    pub final_speed_rpm: f64,
    /// Delevitation time (the event's first sample), s.
    pub delevitation_s: f64,
    /// Samples in the scored event (from delevitation).
    pub event_samples: u64,
    /// Sampling rate, Hz.
    pub fs_hz: f64,
    /// The AMB switch-off and where the centre of mass was then (`None`
    /// from a [`DropAnalyzer`] fed samples only: the samples do not hold
    /// it).
    pub switch_off: Option<SwitchOffFigures>,
}

/// The AMB switch-off of a drop: the instant and where the rotor's centre
/// of mass was, seen from the backup-bearing clearance centre
/// ([`crate::AngleSwitch`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchOffFigures {
    /// The switch-off instant, s (the samples from it on show the AMBs
    /// off; [`DropSummary::delevitation_s`] is the first of them).
    pub t_s: f64,
    /// The angle the switch-off waited for, deg (`angle_deg` with the
    /// jitter, [`DropSpec::switch_angle_deg`]; none: switched off at a
    /// time).
    pub target_angle_deg: Option<f64>,
    /// The angle of the centre of mass at the switch-off, deg in `[0, 360)`
    /// (none when it was exactly at the clearance centre).
    pub centre_of_mass_angle_deg: Option<f64>,
    /// Its distance from the clearance centre then, m.
    pub centre_of_mass_radius_m: f64,
}

impl DropSummary {
    /// Flat metric names and values, as a study's results table has them:
    /// `<bearing>.<figure>` and `final_speed_rpm`. A figure that does not
    /// exist (no contact, no complete window) is NaN.
    pub fn metrics(&self) -> Vec<(String, f64)> {
        let mut m = Vec::new();
        let nan = f64::NAN;
        for b in &self.bearings {
            let n = &b.name;
            let r = &b.regimes.times;
            for (k, v) in [
                ("vval", b.vval.unwrap_or(nan)),
                ("vvala", b.vvala.unwrap_or(nan)),
                ("vval_sliding_max", b.vval_sliding_max),
                ("first_contact_s", b.first_contact_s.unwrap_or(nan)),
                ("max_penetration_m", b.max_penetration_m),
                ("max_normal_force_n", b.max_normal_force_n),
                ("rocking_s", r.rocking_s),
                ("bouncing_s", r.bouncing_s),
                ("forward_whirl_s", r.forward_whirl_s),
                ("backward_whirl_s", r.backward_whirl_s),
                ("free_s", r.free_s),
                ("speed_match_s", b.speed_match_s.unwrap_or(nan)),
                ("final_race_speed_rpm", b.final_race_speed_rpm),
            ] {
                m.push((format!("{n}.{k}"), v));
            }
        }
        m.push(("final_speed_rpm".into(), self.final_speed_rpm));
        m
    }

    /// The metric names of [`DropSummary::metrics`] for a rig's bearings.
    pub fn metric_names(rig: &Rig) -> Vec<String> {
        let figures = DropSummary {
            bearings: rig
                .backup_bearings
                .iter()
                .map(|b| BearingFigures {
                    name: b.name.clone(),
                    clearance_m: b.radial_clearance_m,
                    vval: None,
                    vvala: None,
                    vval_sliding_max: 0.0,
                    first_contact_s: None,
                    max_penetration_m: 0.0,
                    max_normal_force_n: 0.0,
                    regimes: Regimes::default(),
                    speed_match_s: None,
                    final_race_speed_rpm: 0.0,
                })
                .collect(),
            delevitation_speed_rpm: 0.0,
            final_speed_rpm: 0.0,
            delevitation_s: 0.0,
            event_samples: 0,
            fs_hz: 0.0,
            switch_off: None,
        };
        figures.metrics().into_iter().map(|(n, _)| n).collect()
    }
}

/// What can stop a drop run.
#[derive(Debug, thiserror::Error)]
pub enum DropError {
    /// The machine could not be built or the simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The drop scenario is unusable (the reason).
    #[error("drop scenario: {0}")]
    Spec(String),
    /// The rig has no backup bearings.
    #[error("the rig has no backup bearings: there is nothing to drop onto")]
    NoBackupBearings,
    /// The severity of a bearing's run could not be computed.
    #[error("bearing {bearing}: {reason}")]
    Severity {
        /// Name of the backup bearing.
        bearing: String,
        /// Why.
        reason: String,
    },
}

/// Per-bearing accumulator of [`DropAnalyzer`].
#[derive(Debug, Clone)]
struct BearingState {
    name: String,
    clearance_m: f64,
    rotor_radius_m: f64,
    race_radius_m: f64,
    severity: EventSeverity,
    regimes: RegimeClassifier,
    first_contact_s: Option<f64>,
    max_penetration_m: f64,
    max_normal_force_n: f64,
    /// The implied whirl angle `Theta` at each event sample from the first
    /// contact on (trapezoidal), rad ([`SPEED_MATCH_WHIRL_RAD_S`]).
    implied_angle: Vec<f64>,
    /// Event sample index of `implied_angle[0]`, and the last implied
    /// whirl rate, rad/s.
    implied_from: u64,
    implied_rate: f64,
    race_speed: f64,
    /// Penetration at the previous sample of the event, m.
    last_penetration_m: Option<f64>,
}

/// Scores a drop from its samples as they come ([`DropAnalyzer::push`]):
/// samples while the AMBs are on are skipped; the event starts with the
/// first sample with the AMBs off and runs to the last sample pushed.
#[derive(Debug, Clone)]
pub struct DropAnalyzer {
    bearings: Vec<BearingState>,
    delevitation_s: f64,
    fs_hz: f64,
    event_samples: u64,
    first_index: Option<u64>,
    speed_at_delevitation: f64,
    last_speed: f64,
}

impl DropAnalyzer {
    /// For the backup bearings of `rig`, sampled at `fs_hz`, Vval window
    /// `window` samples. The event starts at the first sample with the AMBs
    /// off.
    pub fn new(rig: &Rig, fs_hz: f64, window: u64) -> Result<DropAnalyzer, DropError> {
        if rig.backup_bearings.is_empty() {
            return Err(DropError::NoBackupBearings);
        }
        let bearings = rig
            .backup_bearings
            .iter()
            .map(|b| {
                let severity = EventSeverity::new(b.radial_clearance_m, window).map_err(|e| {
                    DropError::Severity {
                        bearing: b.name.clone(),
                        reason: e.to_string(),
                    }
                })?;
                Ok(BearingState {
                    name: b.name.clone(),
                    clearance_m: b.radial_clearance_m,
                    rotor_radius_m: b.contact_radius_m,
                    race_radius_m: b.contact_radius_m + b.radial_clearance_m,
                    severity,
                    regimes: RegimeClassifier::new(
                        b.radial_clearance_m,
                        fs_hz,
                        RegimeParams::at_rate(fs_hz),
                    ),
                    first_contact_s: None,
                    max_penetration_m: 0.0,
                    max_normal_force_n: 0.0,
                    implied_angle: Vec::new(),
                    implied_from: 0,
                    implied_rate: 0.0,
                    race_speed: 0.0,
                    last_penetration_m: None,
                })
            })
            .collect::<Result<Vec<_>, DropError>>()?;
        Ok(DropAnalyzer {
            bearings,
            delevitation_s: f64::NAN,
            fs_hz,
            event_samples: 0,
            first_index: None,
            speed_at_delevitation: f64::NAN,
            last_speed: f64::NAN,
        })
    }

    /// Adds one simulated sample.
    pub fn push(&mut self, s: &Sample) -> Result<(), DropError> {
        // The event starts with the first sample that shows the AMBs off
        // (a sample at the switch instant shows the state after it), as
        // `analyze --start delevitation` reads a log.
        if self.first_index.is_none() && s.amb_on {
            return Ok(());
        }
        let first = *self.first_index.get_or_insert(s.index);
        if self.event_samples == 0 {
            self.delevitation_s = s.t_s;
        }
        if self.event_samples == 0 {
            self.speed_at_delevitation = s.speed_rad_s;
        }
        self.event_samples += 1;
        self.last_speed = s.speed_rad_s;
        let t_event = (s.index - first) as f64 / self.fs_hz;
        for (b, st) in self.bearings.iter_mut().enumerate() {
            // Scored on what a drop log holds: the measured positions (the
            // true centre plus sensor noise, through the ADC).
            let [x, y] = s.measured_backup_bearings[b];
            st.severity
                .push(s.index - first, x, y)
                .map_err(|e| DropError::Severity {
                    bearing: st.name.clone(),
                    reason: format!("sample at t = {} s: {e}", s.t_s),
                })?;
            st.regimes.set_spin(Some(s.speed_rad_s));
            st.regimes.push(x, y);
            let pen = s.penetration_m[b];
            if pen > 0.0 && st.first_contact_s.is_none() {
                // Between samples: where the penetration, linear between
                // the last gap and the first overlap, crosses zero (the
                // sampled instant alone would be up to 1/fs late).
                let before = match st.last_penetration_m {
                    Some(p0) if p0 <= 0.0 => p0 / (p0 - pen) / self.fs_hz,
                    _ => 1.0 / self.fs_hz,
                };
                st.first_contact_s = Some((t_event - 1.0 / self.fs_hz + before).max(0.0));
            }
            st.last_penetration_m = Some(pen);
            st.max_penetration_m = st.max_penetration_m.max(pen);
            st.max_normal_force_n = st.max_normal_force_n.max(s.normal_force_n[b]);
            let race = s.race_speed_rad_s[b];
            st.race_speed = race;
            // The whirl the surface speeds imply (SPEED_MATCH_WHIRL_RAD_S).
            let rate =
                (race * st.race_radius_m - s.speed_rad_s * st.rotor_radius_m) / st.clearance_m;
            if st.first_contact_s.is_some() {
                let theta = match st.implied_angle.last() {
                    Some(&last) => last + 0.5 * (rate + st.implied_rate) / self.fs_hz,
                    None => {
                        st.implied_from = self.event_samples - 1;
                        0.0
                    }
                };
                st.implied_angle.push(theta);
            }
            st.implied_rate = rate;
        }
        Ok(())
    }

    /// The figures.
    pub fn finish(self) -> Result<DropSummary, DropError> {
        let to_rpm = 30.0 / std::f64::consts::PI;
        let fs = self.fs_hz;
        let bearings = self
            .bearings
            .into_iter()
            .map(|st| {
                let report = st.severity.finish(fs).map_err(|e| DropError::Severity {
                    bearing: st.name.clone(),
                    reason: e.to_string(),
                })?;
                let regimes = st.regimes.finish();
                Ok(BearingFigures {
                    name: st.name,
                    clearance_m: st.clearance_m,
                    vval: report.vval_per_s,
                    vvala: report.vvala_per_s,
                    vval_sliding_max: report.vval_sliding_max_per_s,
                    first_contact_s: st.first_contact_s,
                    max_penetration_m: st.max_penetration_m,
                    max_normal_force_n: st.max_normal_force_n,
                    regimes,
                    speed_match_s: speed_match(&st.implied_angle, fs)
                        .map(|k| (st.implied_from + k as u64) as f64 / fs),
                    final_race_speed_rpm: st.race_speed * to_rpm,
                })
            })
            .collect::<Result<Vec<_>, DropError>>()?;
        Ok(DropSummary {
            bearings,
            delevitation_speed_rpm: self.speed_at_delevitation * to_rpm,
            final_speed_rpm: self.last_speed * to_rpm,
            delevitation_s: self.delevitation_s,
            event_samples: self.event_samples,
            fs_hz: fs,
            switch_off: None,
        })
    }
}

/// The first index `k` of the implied whirl angles `theta` (sampled at
/// `fs`) from which every window of [`SPEED_MATCH_WINDOW_S`] to the end
/// advances them by at most one turn; where no whole window is left, from
/// which the rest advances them at a mean of at most
/// [`SPEED_MATCH_WHIRL_RAD_S`] ([`BearingFigures::speed_match_s`]).
fn speed_match(theta: &[f64], fs: f64) -> Option<usize> {
    let n = theta.len();
    let last = *theta.last()?;
    let window = (SPEED_MATCH_WINDOW_S * fs).round().max(1.0) as usize;
    let turn = SPEED_MATCH_WHIRL_RAD_S * window as f64 / fs;
    let mut tail_from = 0;
    if let Some(last_start) = n.checked_sub(window + 1) {
        // The last window that advances more than a turn; the match starts
        // after its start.
        match (0..=last_start)
            .rev()
            .find(|&k| (theta[k + window] - theta[k]).abs() > turn)
        {
            None => return Some(0),
            Some(k) if k < last_start => return Some(k + 1),
            Some(_) => tail_from = last_start + 1,
        }
    }
    // A span of at least one step (the last sample alone proves nothing).
    (tail_from..n - 1)
        .find(|&k| (last - theta[k]).abs() <= SPEED_MATCH_WHIRL_RAD_S * (n - 1 - k) as f64 / fs)
}

/// Simulates the drop `spec` on `rig`, calling `on_sample` with every
/// sample (levitated phase included, for a drop log), and scores it.
pub fn run_drop(
    rig: &Rig,
    spec: &DropSpec,
    mut on_sample: impl FnMut(&Sample),
) -> Result<DropSummary, DropError> {
    spec.check().map_err(DropError::Spec)?;
    let scenario = spec.scenario()?;
    let machine = Machine::from_rig(rig, &MachineOptions::default())?;
    let fs = scenario.fs_hz.unwrap_or(machine.fs_hz());
    let mut analyzer = DropAnalyzer::new(rig, fs, spec.window)?;
    let mut sim = Simulation::new(machine, &scenario)?;
    for s in sim.by_ref() {
        let s = s?;
        analyzer.push(&s)?;
        on_sample(&s);
    }
    let mut summary = analyzer.finish()?;
    summary.switch_off = sim.switch_off().map(|off| {
        let p = sim.machine().centre_of_mass_in_clearance(&off.state);
        let r = p[0].hypot(p[1]);
        SwitchOffFigures {
            t_s: off.t_s,
            target_angle_deg: scenario.delevitation_at_angle.map(|a| a.angle_deg),
            centre_of_mass_angle_deg: (r > 0.0)
                .then(|| p[1].atan2(p[0]).to_degrees().rem_euclid(360.0)),
            centre_of_mass_radius_m: r,
        }
    });
    Ok(summary)
}

/// SplitMix64 (Steele, Lea & Flood, 2014): a bijective mix of 64 bits, to
/// derive independent seeds from `(seed, k)`.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_from_table_defaults_and_refusals() {
        let t: toml::Table = toml::from_str("speed_rpm = 3000.0").unwrap();
        let s = DropSpec::from_table(&t).unwrap();
        assert_eq!(s, DropSpec::at_speed(3000.0));
        let bad: toml::Table = toml::from_str("speed_rpm = 3000.0\nspeed = 1.0").unwrap();
        let e = DropSpec::from_table(&bad).unwrap_err();
        assert!(e.contains("speed"), "{e}");
        let bad: toml::Table = toml::from_str("speed_rpm = 3000.0\nduration_s = -1.0").unwrap();
        let e = DropSpec::from_table(&bad).unwrap_err();
        assert!(e.contains("duration_s"), "{e}");
        let missing: toml::Table = toml::from_str("duration_s = 1.0").unwrap();
        let e = DropSpec::from_table(&missing).unwrap_err();
        assert!(e.contains("speed_rpm"), "{e}");
        // The drop's stated accuracy, from the table into the scenario.
        let t: toml::Table =
            toml::from_str("speed_rpm = 3000.0\nrtol = 2.4e-3\ndisplacement_atol_m = 2.4e-7")
                .unwrap();
        let s = DropSpec::from_table(&t).unwrap();
        let tol = s.scenario().unwrap().drop_tolerances;
        assert_eq!((tol.rtol, tol.displacement_atol_m), (2.4e-3, 2.4e-7));
        let tol = DropSpec::at_speed(3000.0)
            .scenario()
            .unwrap()
            .drop_tolerances;
        assert_eq!(tol, crate::machine::SimTolerances::DROP);
        let bad: toml::Table =
            toml::from_str("speed_rpm = 3000.0\ndisplacement_atol_m = 0.0").unwrap();
        let e = DropSpec::from_table(&bad).unwrap_err();
        assert!(e.contains("displacement_atol_m"), "{e}");
    }

    #[test]
    fn angle_keys_choose_the_switch_off_and_the_offset_direction() {
        let t: toml::Table =
            toml::from_str("speed_rpm = 3000.0\nangle_deg = 90.0\noffset = 0.2").unwrap();
        let d = DropSpec::from_table(&t).unwrap();
        assert_eq!((d.angle_deg, d.offset_angle_deg), (Some(90.0), None));
        let s = d.scenario().unwrap();
        assert_eq!((s.amb_off_s, s.drive_off_s), (None, None));
        assert_eq!(
            s.delevitation_at_angle,
            Some(AngleSwitch {
                angle_deg: 90.0,
                from_s: 1.0
            })
        );
        assert_eq!(s.offset_angle_deg, 90.0);
        let t: toml::Table =
            toml::from_str("speed_rpm = 3000.0\noffset_angle_deg = 30.0\noffset = 0.2").unwrap();
        let s = DropSpec::from_table(&t).unwrap().scenario().unwrap();
        assert_eq!((s.delevitation_at_angle, s.offset_angle_deg), (None, 30.0));
        assert_eq!(s.amb_off_s, Some(1.0));
        for bad in [
            "angle_deg = nan",
            "offset_angle_deg = inf",
            "angle_deg = \"up\"",
        ] {
            let t: toml::Table = toml::from_str(&format!("speed_rpm = 1.0\n{bad}")).unwrap();
            let e = DropSpec::from_table(&t).unwrap_err();
            assert!(e.contains("angle_deg"), "{bad}: {e}");
        }
    }

    #[test]
    fn scenario_switches_at_delevitation() {
        let mut d = DropSpec::at_speed(2000.0);
        d.delevitation_s = 0.5;
        d.duration_s = 2.0;
        let s = d.scenario().unwrap();
        assert_eq!(s.amb_off_s, Some(0.5));
        assert_eq!(s.drive_off_s, Some(0.5));
        assert_eq!(s.duration_s, 2.5);
    }
}
