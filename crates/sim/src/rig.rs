//! Rig files: the physical system as a TOML document.
//!
//! A rig describes the rotor (shaft sections and their materials, rigid
//! disks), the planes where things act on it (radial AMBs, position sensors,
//! backup bearings, plain linear bearings, unbalance), gravity, material
//! damping, the mesh refinement and the output sampling rate.
//!
//! Conventions (see also the crate documentation):
//! - SI units throughout; every key names its unit (`z_m`, `mass_kg`,
//!   `ip_kg_m2`, `phase_deg`, ...).
//! - `z` is the axial coordinate along the shaft axis; `x`, `y` are the
//!   lateral axes, right-handed (`x` cross `y` = `z`). Positive spin is
//!   about `+z`.
//! - Unknown keys are refused (`deny_unknown_fields`), so a misspelt key is
//!   an error, not a silently ignored value.
//!
//! [`Rig::from_toml_str`] parses and validates; [`Rig::validate`] refuses
//! impossible values with a [`RigError::Invalid`] whose message starts with
//! the key path, e.g. `disks[1].mass_kg: must be > 0, got -1`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::limits::{count_text, drop_log_row_bytes, human_bytes, MAX_FS_HZ};
use touchdown_severity::{clip, quote};

/// Why a rig file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The file could not be read.
    #[error("cannot read rig file {path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (in the message, not repeated as a cause).
        error: std::io::Error,
    },
    /// The text is not TOML: where and the parser's message
    /// ([`toml_error_text`]).
    #[error("rig file is not valid TOML: {0}")]
    Toml(String),
    /// The TOML does not have the shape of a rig: a missing key, an unknown
    /// key, a wrong type. `key` is the path where it went wrong.
    #[error("{key}: {reason}")]
    Shape {
        /// Key path, e.g. `disks[1]` or `disks[1].mass_kg`.
        key: String,
        /// What is wrong (from the TOML deserialiser, names the key).
        reason: String,
    },
    /// A value is impossible. `key` is the path of the offending key, e.g.
    /// `disks[1].mass_kg`.
    #[error("{key}: {reason}")]
    Invalid {
        /// Key path, e.g. `shaft[0].inner_diameter_m`.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// A TOML parser's error as `line L, column C: message`, bounded: the
/// parser's own rendering repeats the whole offending line (and pads a
/// caret under it), which for a line of 50 MB is a message of 100 MB.
pub fn toml_error_text(text: &str, e: &toml::de::Error) -> String {
    let message = clip(e.message().trim());
    match e.span() {
        Some(span) => {
            let (line, column) = touchdown_severity::line_column(text, span.start);
            format!("line {line}, column {column}: {message}")
        }
        None => message,
    }
}

impl RigError {
    fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        RigError::Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// A whole rig. Construct with [`Rig::from_toml_str`] or [`Rig::from_file`]
/// (which validate), or build it in code and call [`Rig::validate`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rig {
    /// Short name of the rig.
    #[serde(default)]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Output sampling rate of simulated signals, Hz.
    pub fs_hz: f64,
    /// Gravitational acceleration vector `[x, y, z]`, m/s^2. Default: a
    /// horizontal machine with `y` up, `[0, -9.81, 0]`.
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: [f64; 3],
    /// Mesh refinement.
    pub mesh: MeshSpec,
    /// Proportional (Rayleigh) material damping of the rotor.
    #[serde(default)]
    pub material_damping: MaterialDamping,
    /// Materials by name, referenced by the shaft sections.
    pub materials: BTreeMap<String, Material>,
    /// Shaft sections, contiguous, in increasing `z`.
    pub shaft: Vec<ShaftSection>,
    /// Rigid disks (impellers, AMB rotor laminations, sleeves...).
    #[serde(default)]
    pub disks: Vec<Disk>,
    /// Radial active magnetic bearing planes.
    #[serde(default)]
    pub ambs: Vec<AmbPlane>,
    /// Position sensor planes.
    #[serde(default)]
    pub sensors: Vec<SensorPlane>,
    /// Backup (touchdown) bearing planes.
    #[serde(default)]
    pub backup_bearings: Vec<BackupBearing>,
    /// Plain linear bearings (spring-dashpot supports to ground).
    #[serde(default)]
    pub bearings: Vec<LinearBearing>,
    /// Unbalance planes.
    #[serde(default)]
    pub unbalance: Vec<UnbalancePlane>,
    /// The drive that holds the set speed before the drop.
    #[serde(default)]
    pub drive: Drive,
    /// Aerodynamic (windage) drag torque on the spin, always acting.
    #[serde(default)]
    pub drag: Drag,
    /// An active brake on the spin (none unless `torque_n_m > 0`).
    #[serde(default)]
    pub brake: BrakeSpec,
}

/// An active brake torque on the rotor ([`crate::Brake`]): from `start_s`
/// (time from the start of the run) it rises linearly over `ramp_s` (0: at
/// once) to `torque_n_m`, always against the spin, regularised to vanish
/// at zero speed as `tanh(w / speed_scale_rad_s)`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrakeSpec {
    /// Full brake torque, N*m (0: no brake).
    #[serde(default)]
    pub torque_n_m: f64,
    /// When the brake comes on, s from the start of the run.
    #[serde(default)]
    pub start_s: f64,
    /// Time of the linear rise to the full torque, s (0: a step).
    #[serde(default)]
    pub ramp_s: f64,
    /// Speed scale of the regularisation at zero speed, rad/s. Default 1
    /// rad/s: below about 1 rad/s (10 rpm) the torque fades out.
    #[serde(default = "default_brake_speed_scale")]
    pub speed_scale_rad_s: f64,
}

fn default_brake_speed_scale() -> f64 {
    1.0
}

impl Default for BrakeSpec {
    fn default() -> Self {
        BrakeSpec {
            torque_n_m: 0.0,
            start_s: 0.0,
            ramp_s: 0.0,
            speed_scale_rad_s: default_brake_speed_scale(),
        }
    }
}

impl BrakeSpec {
    /// The brake of [`crate::Brake`].
    pub fn brake(&self) -> crate::brake::Brake {
        crate::brake::Brake {
            torque: self.torque_n_m,
            start: self.start_s,
            ramp: self.ramp_s,
            speed_scale: self.speed_scale_rad_s,
        }
    }
}

/// One harmonic of a non-circular surface's radius ([`crate::Surface`]):
/// `dr(psi) = amplitude_m cos(order psi + phase_deg)`, `psi` the angle in
/// the rotor's frame from its reference mark (counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HarmonicSpec {
    /// Order `k` >= 1 (1: an eccentric surface, 2: oval, 3: three lobes).
    pub order: u32,
    /// Amplitude, m (>= 0; a negative radius change is a phase of 180 deg).
    pub amplitude_m: f64,
    /// Phase, deg.
    #[serde(default)]
    pub phase_deg: f64,
}

/// The surface of a list of harmonics (empty: round).
pub fn surface_of(harmonics: &[HarmonicSpec]) -> crate::surface::Surface {
    crate::surface::Surface {
        harmonics: harmonics
            .iter()
            .map(|h| crate::surface::Harmonic {
                order: h.order,
                amplitude: h.amplitude_m,
                phase: h.phase_deg.to_radians(),
            })
            .collect(),
    }
}

/// The spin drive: a PI speed loop with a torque limit,
/// `T = clamp(kp (w_set - w) + ki integral(w_set - w) dt, -T_max, T_max)`
/// (see [`crate::Machine`]). The integral starts at the drag torque of the
/// set speed, so a rotor started at the set speed stays there.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Proportional gain of the speed loop, N*m*s/rad.
    #[serde(default = "default_drive_kp")]
    pub speed_kp_n_m_s: f64,
    /// Integral gain of the speed loop, N*m/rad.
    #[serde(default = "default_drive_ki")]
    pub speed_ki_n_m: f64,
    /// Largest drive torque magnitude, N*m.
    #[serde(default = "default_drive_torque")]
    pub torque_limit_n_m: f64,
}

fn default_drive_kp() -> f64 {
    0.2
}
fn default_drive_ki() -> f64 {
    1.0
}
fn default_drive_torque() -> f64 {
    2.0
}

impl Default for Drive {
    fn default() -> Self {
        Drive {
            speed_kp_n_m_s: default_drive_kp(),
            speed_ki_n_m: default_drive_ki(),
            torque_limit_n_m: default_drive_torque(),
        }
    }
}

/// Aerodynamic drag torque `T = c1 w + c2 w |w|` against the spin.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drag {
    /// Linear coefficient `c1`, N*m*s/rad.
    #[serde(default)]
    pub c1_n_m_s: f64,
    /// Quadratic coefficient `c2`, N*m*s^2/rad^2.
    #[serde(default)]
    pub c2_n_m_s2: f64,
}

fn default_gravity() -> [f64; 3] {
    [0.0, -9.81, 0.0]
}

/// Mesh refinement: the longest finite element allowed.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// Maximum element length, m. Every interval between two nodes required by
    /// the geometry is split into equal elements no longer than this.
    pub max_element_length_m: f64,
}

/// Material damping of the free rotor: Rayleigh damping `C = alpha*M +
/// beta*K` acting in the fixed frame, and the shaft's internal (rotating)
/// damping `C_i = internal_beta*K`, which acts on the deformation rate seen
/// in the rotor's frame ([`crate::RotorModel`]: in the fixed frame the damping
/// `C_i q'` plus the circulatory stiffness `-Omega C_i S q`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDamping {
    /// Mass-proportional coefficient `alpha`, 1/s.
    #[serde(default)]
    pub alpha_per_s: f64,
    /// Stiffness-proportional coefficient `beta`, s.
    #[serde(default)]
    pub beta_s: f64,
    /// Stiffness-proportional coefficient of the rotating internal damping
    /// of the shaft, s (0: none).
    #[serde(default)]
    pub internal_beta_s: f64,
}

/// An isotropic linear-elastic material. Give exactly one of
/// `shear_modulus_pa` and `poissons_ratio`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density, kg/m^3.
    pub density_kg_m3: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// Shear modulus, Pa.
    #[serde(default)]
    pub shear_modulus_pa: Option<f64>,
    /// Poisson's ratio, dimensionless.
    #[serde(default)]
    pub poissons_ratio: Option<f64>,
}

impl Material {
    /// Shear modulus `G`, Pa: given, or `E / (2 (1 + nu))`.
    pub fn shear_modulus(&self) -> f64 {
        match (self.shear_modulus_pa, self.poissons_ratio) {
            (Some(g), _) => g,
            (None, Some(nu)) => self.youngs_modulus_pa / (2.0 * (1.0 + nu)),
            (None, None) => f64::NAN,
        }
    }

    /// Poisson's ratio `nu`: given, or `E / (2 G) - 1`.
    pub fn poissons_ratio(&self) -> f64 {
        match (self.poissons_ratio, self.shear_modulus_pa) {
            (Some(nu), _) => nu,
            (None, Some(g)) => self.youngs_modulus_pa / (2.0 * g) - 1.0,
            (None, None) => f64::NAN,
        }
    }
}

/// A uniform shaft section between `z_start_m` and `z_end_m`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShaftSection {
    /// Axial start, m.
    pub z_start_m: f64,
    /// Axial end, m.
    pub z_end_m: f64,
    /// Outer diameter, m.
    pub outer_diameter_m: f64,
    /// Inner (bore) diameter, m; 0 for a solid section.
    #[serde(default)]
    pub inner_diameter_m: f64,
    /// Name of the material in `[materials]`.
    pub material: String,
}

/// A rigid disk lumped at one node.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disk {
    /// Name of the plane.
    pub name: String,
    /// Axial position, m.
    pub z_m: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Polar moment of inertia (about the spin axis), kg*m^2.
    pub ip_kg_m2: f64,
    /// Diametral (transverse) moment of inertia about the disk's centre, kg*m^2.
    pub id_kg_m2: f64,
}

/// A radial AMB plane (two perpendicular axes `x`, `y`, each a pair of
/// opposed electromagnets driven differentially about a bias current).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmbPlane {
    /// Name of the plane.
    pub name: String,
    /// Axial position of the actuator, m.
    pub z_m: f64,
    /// Name of the sensor plane the controller reads (may be away from the
    /// actuator: non-collocated).
    pub sensor: String,
    /// Nominal air gap `s0`, m; wider than every backup bearing's
    /// `radial_clearance_m`, so the rotor lands there before it touches an
    /// AMB.
    pub air_gap_m: f64,
    /// Bias current `i0`, A.
    pub bias_current_a: f64,
    /// Pole face area `A_a` of one pole, m^2.
    pub pole_area_m2: f64,
    /// Coil turns `N` of one magnet (a whole number).
    pub turns: f64,
    /// Pole half-angle `alpha` (angle between a pole and the magnet's axis), deg.
    pub pole_half_angle_deg: f64,
    /// Measured position stiffness `k_s`, N/m, used instead of the value
    /// derived from the magnet geometry ([`crate::amb::BiasLinearisedGains`]).
    #[serde(default)]
    pub position_stiffness_n_m: Option<f64>,
    /// Measured current gain `k_i`, N/A, used instead of the derived value.
    #[serde(default)]
    pub current_gain_n_a: Option<f64>,
    /// Position set-point `x`, m (relative to the bearing centre).
    #[serde(default)]
    pub setpoint_x_m: f64,
    /// Position set-point `y`, m.
    #[serde(default)]
    pub setpoint_y_m: f64,
    /// Coil current decay time constant after switch-off, s (0 = instant).
    #[serde(default)]
    pub coil_current_decay_s: f64,
    /// Force law of the actuator in time simulations: `"linearised"`
    /// (`F = k_i i + k_s x`, the default) or `"nonlinear"` (the two-magnet
    /// force, see [`crate::amb::AmbAxis::force`]).
    #[serde(default)]
    pub force_model: AmbForceModel,
    /// The controller of this plane (same gains on both axes).
    pub controller: PidController,
}

/// Force law of an AMB axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AmbForceModel {
    /// Bias-current linearised `F = k_i i + k_s x`.
    #[default]
    Linearised,
    /// The full force of the opposed magnet pair.
    Nonlinear,
}

/// A PID position controller with a filtered derivative, acting on the
/// sensor signal and commanding the control current.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidController {
    /// Proportional gain, A/m.
    pub kp_a_m: f64,
    /// Derivative gain, A*s/m.
    pub kd_a_s_m: f64,
    /// Pole of the derivative's first-order filter, rad/s.
    pub derivative_filter_pole_rad_s: f64,
    /// Integral gain, A/(m*s).
    #[serde(default)]
    pub ki_a_m_s: f64,
    /// Limit on the magnitude of the control current, A.
    pub current_limit_a: f64,
    /// Power amplifier bandwidth (first-order), Hz.
    pub amplifier_bandwidth_hz: f64,
}

/// A position sensor plane.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorPlane {
    /// Name of the plane.
    pub name: String,
    /// Axial position, m.
    pub z_m: f64,
    /// The sensing surface the sensor reads, as harmonics of its radius
    /// (`[[sensors.surface]]`; none: round). Its runout adds to what the
    /// sensor reports ([`crate::SensorModel`]).
    #[serde(default)]
    pub surface: Vec<HarmonicSpec>,
}

/// A backup (touchdown) bearing plane: the rotor's contact surface, the
/// bearing's inner race (with the balls, one effective inertia), the
/// contact law and friction between them, and the housing on its support.
///
/// The defaults describe the default rig's bearings, a 6006-size
/// deep-groove ball bearing (30 mm bore, 55 mm outside diameter, 13 mm wide,
/// 11 balls of 7.14 mm) carrying a 30 mm shaft: see each key for its source
/// or reasoning. Only `name`, `z_m` and `radial_clearance_m` are required.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackupBearing {
    /// Name of the plane (also the column prefix in drop logs).
    pub name: String,
    /// Axial position, m.
    pub z_m: f64,
    /// Radial clearance between rotor and the bearing's inner race, m
    /// (required; the default rig's 0.25 mm is half its AMB air gap, the
    /// usual rule, so the rotor lands here before it can touch the AMBs).
    pub radial_clearance_m: f64,
    /// Radius of the rotor's contact surface, m; the race bore radius is
    /// this plus the clearance. Default 0.01475 m: a 6006's 30 mm bore less
    /// the default rig's 0.25 mm clearance.
    #[serde(default = "default_contact_radius")]
    pub contact_radius_m: f64,
    /// The normal contact force law between contact surface and race.
    #[serde(default)]
    pub contact: ContactLawSpec,
    /// Coulomb (sliding) friction coefficient between rotor and race.
    /// Default 0.2: dry steel on steel with some slip, the value of the
    /// published backup-bearing studies (Kärkkäinen et al., 2007; Sun, 2006:
    /// 0.1-0.3) and of the independent model of this rig.
    #[serde(default = "default_friction")]
    pub friction_coefficient: f64,
    /// Velocity scale of the regularised stick zone, m/s
    /// ([`crate::Friction`]). Default 1e-3 m/s, as the independent model.
    #[serde(default = "default_stick_velocity")]
    pub friction_stick_velocity_m_s: f64,
    /// Optional Stribeck curve: the static coefficient (>= the sliding one).
    /// Absent: plain Coulomb.
    #[serde(default)]
    pub stribeck_static_coefficient: Option<f64>,
    /// Stribeck velocity, m/s (needed with `stribeck_static_coefficient`).
    #[serde(default)]
    pub stribeck_velocity_m_s: Option<f64>,
    /// Polar inertia of inner race plus balls and cage (their share), kg*m^2.
    /// Default 2e-5: the 6006 inner ring (about 30 g between radii 15 and
    /// 19.5 mm, 9e-6 kg*m^2) plus the rolling balls' effective share; the
    /// value of the independent model.
    #[serde(default = "default_race_inertia")]
    pub race_inertia_kg_m2: f64,
    /// The bearing's frictional moment on the inner race
    /// (`[backup_bearings.drag]`, [`RaceDragSpec`]). Default: Palmgren's
    /// model of a grease-lubricated 6006 ([`RaceDragSpec::default`]).
    /// Exclusive with the `race_drag_*` keys.
    #[serde(default)]
    pub drag: Option<RaceDragSpec>,
    /// The older load-independent law, `T = c_v w + T_c tanh(w / w_reg)`:
    /// its viscous coefficient `c_v`, N*m*s. Giving any `race_drag_*` key
    /// selects that law (the keys not given: 1e-6 N*m*s, 1e-3 N*m, 1
    /// rad/s), the same as `drag = {model = "viscous_coulomb", ...}`.
    #[serde(default)]
    pub race_drag_viscous_n_m_s: Option<f64>,
    /// The older law's constant torque `T_c`, N*m.
    #[serde(default)]
    pub race_drag_constant_n_m: Option<f64>,
    /// The older law's regularisation speed scale `w_reg`, rad/s.
    #[serde(default)]
    pub race_drag_speed_scale_rad_s: Option<f64>,
    /// Mass of the bearing's outer race and housing, kg; 0 for a massless
    /// housing (support springs in series with the contact). Default 1.0 kg:
    /// a 6006 (0.12 kg) in a small steel housing.
    #[serde(default = "default_housing_mass")]
    pub housing_mass_kg: f64,
    /// Support stiffness of the housing to ground, on `x` (and on `y` unless
    /// `support_stiffness_y_n_m` is given), N/m. Default 1e7 N/m: the middle
    /// of the 1e6-1e8 N/m range of backup-bearing supports in the
    /// literature (and the range studies sweep).
    #[serde(default = "default_support_stiffness")]
    pub support_stiffness_n_m: f64,
    /// Support stiffness on `y`, N/m, when it differs from `x`.
    #[serde(default)]
    pub support_stiffness_y_n_m: Option<f64>,
    /// Support damping of the housing, on `x` (and on `y` unless
    /// `support_damping_y_n_s_m` is given), N*s/m. Default 1000 N*s/m,
    /// within the 100-5000 N*s/m range of the literature (a damping ratio of
    /// 0.16 for the default housing on its support).
    #[serde(default = "default_support_damping")]
    pub support_damping_n_s_m: f64,
    /// Support damping on `y`, N*s/m, when it differs from `x`.
    #[serde(default)]
    pub support_damping_y_n_s_m: Option<f64>,
    /// The rotor's contact surface at this plane, as harmonics of its radius
    /// (`[[backup_bearings.surface]]`; none: round): its deviation eats
    /// into the clearance at the contact point ([`crate::BackupContact`]).
    /// Default round: a ground sleeve's out-of-roundness (a few um) is far
    /// below the 250 um clearance.
    #[serde(default)]
    pub surface: Vec<HarmonicSpec>,
}

impl BackupBearing {
    /// Support stiffness `[x, y]`, N/m.
    pub fn support_stiffness(&self) -> [f64; 2] {
        [
            self.support_stiffness_n_m,
            self.support_stiffness_y_n_m
                .unwrap_or(self.support_stiffness_n_m),
        ]
    }
    /// Support damping `[x, y]`, N*s/m.
    pub fn support_damping(&self) -> [f64; 2] {
        [
            self.support_damping_n_s_m,
            self.support_damping_y_n_s_m
                .unwrap_or(self.support_damping_n_s_m),
        ]
    }
    /// Whether the housing is massless.
    pub fn massless_housing(&self) -> bool {
        self.housing_mass_kg == 0.0
    }
    /// The contact physics of [`crate::BackupContact`].
    pub fn contact_model(&self) -> crate::bearing::BackupContact {
        crate::bearing::BackupContact {
            clearance: self.radial_clearance_m,
            rotor_radius: self.contact_radius_m,
            contact_surface: surface_of(&self.surface),
            law: self.contact.law(),
            friction: self.friction(),
        }
    }
    /// The friction law.
    pub fn friction(&self) -> crate::friction::Friction {
        crate::friction::Friction {
            mu_kinetic: self.friction_coefficient,
            stick_velocity: self.friction_stick_velocity_m_s,
            stribeck: match (self.stribeck_static_coefficient, self.stribeck_velocity_m_s) {
                (Some(mu_static), Some(velocity)) => Some(crate::friction::Stribeck {
                    mu_static,
                    velocity,
                }),
                _ => None,
            },
        }
    }
    /// The frictional moment law in use: the `drag` table, or the older
    /// law when a `race_drag_*` key is given, or the default.
    pub fn race_drag(&self) -> RaceDragSpec {
        let legacy = [
            self.race_drag_viscous_n_m_s,
            self.race_drag_constant_n_m,
            self.race_drag_speed_scale_rad_s,
        ];
        match self.drag {
            Some(d) => d,
            None if legacy.iter().any(Option::is_some) => RaceDragSpec::ViscousCoulomb {
                viscous_n_m_s: self.race_drag_viscous_n_m_s.unwrap_or(1e-6),
                constant_n_m: self.race_drag_constant_n_m.unwrap_or(1e-3),
                speed_scale_rad_s: self.race_drag_speed_scale_rad_s.unwrap_or(1.0),
            },
            None => RaceDragSpec::default(),
        }
    }
    /// The inner race.
    pub fn inner_race(&self) -> crate::bearing::InnerRace {
        crate::bearing::InnerRace {
            inertia: self.race_inertia_kg_m2,
            drag: self.race_drag().drag(),
        }
    }
}

/// A backup bearing's frictional moment on its inner race
/// ([`crate::bearing::RaceDrag`]), chosen by `model`:
///
/// * `model = "palmgren"` (the default): Palmgren's `M = M0 + M1`
///   ([`crate::bearing::Palmgren`]) with `pitch_diameter_m`,
///   `static_load_rating_n`, `lubricant_viscosity_mm2_s` (mm^2/s, the
///   catalogue's unit), `lubrication_factor` (`f0`), `load_factor` (`z`),
///   `load_exponent` (`y`) and `speed_scale_rad_s`;
/// * `model = "viscous_coulomb"`: `T = viscous_n_m_s w + constant_n_m
///   tanh(w / speed_scale_rad_s)`, load-independent.
///
/// Default: a grease-lubricated 6006 deep-groove ball bearing (d = 30 mm,
/// D = 55 mm, C0 = 8.3 kN in the SKF catalogue): `d_m = 42.5 mm`, a
/// mineral-oil grease's base oil of 110 mm^2/s (ISO VG 100-class, the
/// value grease data sheets give at 40 C), `f0 = 1` (grease 0.7-2 for
/// deep-groove ball bearings, the lower values for the light series the
/// 6006 belongs to), `z = 0.0007`, `y = 0.5`. At 5000 rpm that is 52 mN*m
/// of `M0` per race, plus 0.1 mN*m of `M1` under the rotor's weight share
/// (47 N) and 4 mN*m under 500 N.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum RaceDragSpec {
    /// Palmgren's model.
    Palmgren {
        /// Pitch diameter `(d + D) / 2`, m.
        #[serde(default = "default_pitch_diameter")]
        pitch_diameter_m: f64,
        /// Static load rating `C0`, N.
        #[serde(default = "default_static_load_rating")]
        static_load_rating_n: f64,
        /// Kinematic viscosity of the lubricant (a grease's base oil) at
        /// the operating temperature, mm^2/s.
        #[serde(default = "default_lubricant_viscosity")]
        lubricant_viscosity_mm2_s: f64,
        /// Lubrication factor `f0`.
        #[serde(default = "default_lubrication_factor")]
        lubrication_factor: f64,
        /// `z` of `f1 = z (P0/C0)^y`.
        #[serde(default = "default_load_factor")]
        load_factor: f64,
        /// `y` of `f1 = z (P0/C0)^y`.
        #[serde(default = "default_load_exponent")]
        load_exponent: f64,
        /// Speed scale of the sign's regularisation, rad/s (default 1:
        /// below about 10 rpm the moment fades out).
        #[serde(default = "default_race_drag_speed_scale")]
        speed_scale_rad_s: f64,
    },
    /// The load-independent viscous-plus-constant law.
    ViscousCoulomb {
        /// N*m*s.
        #[serde(default)]
        viscous_n_m_s: f64,
        /// N*m.
        #[serde(default)]
        constant_n_m: f64,
        /// rad/s.
        #[serde(default = "default_race_drag_speed_scale")]
        speed_scale_rad_s: f64,
    },
}

impl Default for RaceDragSpec {
    fn default() -> Self {
        RaceDragSpec::Palmgren {
            pitch_diameter_m: default_pitch_diameter(),
            static_load_rating_n: default_static_load_rating(),
            lubricant_viscosity_mm2_s: default_lubricant_viscosity(),
            lubrication_factor: default_lubrication_factor(),
            load_factor: default_load_factor(),
            load_exponent: default_load_exponent(),
            speed_scale_rad_s: default_race_drag_speed_scale(),
        }
    }
}

impl RaceDragSpec {
    /// The law of [`crate::BackupContact`].
    pub fn drag(&self) -> crate::bearing::RaceDrag {
        use crate::bearing::{Palmgren, RaceDrag};
        match *self {
            RaceDragSpec::Palmgren {
                pitch_diameter_m,
                static_load_rating_n,
                lubricant_viscosity_mm2_s,
                lubrication_factor,
                load_factor,
                load_exponent,
                speed_scale_rad_s,
            } => RaceDrag::Palmgren(Palmgren {
                pitch_diameter: pitch_diameter_m,
                static_load_rating: static_load_rating_n,
                viscosity_mm2_s: lubricant_viscosity_mm2_s,
                lubrication_factor,
                load_factor,
                load_exponent,
                speed_scale: speed_scale_rad_s,
            }),
            RaceDragSpec::ViscousCoulomb {
                viscous_n_m_s,
                constant_n_m,
                speed_scale_rad_s,
            } => RaceDrag::ViscousCoulomb {
                viscous: viscous_n_m_s,
                constant: constant_n_m,
                speed_scale: speed_scale_rad_s,
            },
        }
    }

    /// Refuses impossible values; `key` is the table's path.
    fn check(&self, key: &str) -> Result<(), RigError> {
        match *self {
            RaceDragSpec::Palmgren {
                pitch_diameter_m,
                static_load_rating_n,
                lubricant_viscosity_mm2_s,
                lubrication_factor,
                load_factor,
                load_exponent,
                speed_scale_rad_s,
            } => {
                positive(&format!("{key}.pitch_diameter_m"), pitch_diameter_m)?;
                positive(&format!("{key}.static_load_rating_n"), static_load_rating_n)?;
                non_negative(
                    &format!("{key}.lubricant_viscosity_mm2_s"),
                    lubricant_viscosity_mm2_s,
                )?;
                non_negative(&format!("{key}.lubrication_factor"), lubrication_factor)?;
                non_negative(&format!("{key}.load_factor"), load_factor)?;
                non_negative(&format!("{key}.load_exponent"), load_exponent)?;
                positive(&format!("{key}.speed_scale_rad_s"), speed_scale_rad_s)
            }
            RaceDragSpec::ViscousCoulomb {
                viscous_n_m_s,
                constant_n_m,
                speed_scale_rad_s,
            } => {
                non_negative(&format!("{key}.viscous_n_m_s"), viscous_n_m_s)?;
                non_negative(&format!("{key}.constant_n_m"), constant_n_m)?;
                positive(&format!("{key}.speed_scale_rad_s"), speed_scale_rad_s)
            }
        }
    }
}

fn default_pitch_diameter() -> f64 {
    0.0425
}
fn default_static_load_rating() -> f64 {
    8300.0
}
fn default_lubricant_viscosity() -> f64 {
    110.0
}
fn default_lubrication_factor() -> f64 {
    1.0
}
fn default_load_factor() -> f64 {
    0.0007
}
fn default_load_exponent() -> f64 {
    0.5
}

fn default_contact_radius() -> f64 {
    0.01475
}
fn default_friction() -> f64 {
    0.2
}
fn default_stick_velocity() -> f64 {
    1e-3
}
fn default_race_inertia() -> f64 {
    2e-5
}
fn default_race_drag_speed_scale() -> f64 {
    1.0
}
fn default_housing_mass() -> f64 {
    1.0
}
fn default_support_stiffness() -> f64 {
    1e7
}
fn default_support_damping() -> f64 {
    1000.0
}
fn default_contact_stiffness() -> f64 {
    1.3e10
}
fn default_exponent() -> f64 {
    1.5
}
fn default_restitution() -> f64 {
    0.5
}

/// The normal force law of a backup-bearing contact ([`crate::NormalForceLaw`]),
/// chosen by `law`:
///
/// * `law = "linear"`: `stiffness_n_m` (N/m), `damping_n_s_m` (N*s/m);
/// * `law = "hertz"`: `stiffness_n_m1_5` (N/m^1.5);
/// * `law = "hunt_crossley"` or `"lankarani_nikravesh"`: `stiffness_n_m_n`
///   (N/m^n, `n` the exponent), `exponent` (default 1.5), `restitution`
///   (default 0.5).
///
/// Default: Hunt-Crossley, `k = 1.3e10 N/m^1.5`, `n = 1.5`, `e = 0.5`. The
/// stiffness is the radial load-deflection constant of a 6006 through its
/// balls, `K = Z K_n / 4.37` with `Z = 11` balls and a ball's inner-plus-
/// outer point-contact constant `K_n` of about 5e9 N/m^1.5 (Harris &
/// Kotzalas, *Rolling Bearing Analysis*, 2007, ch. 7): a 6 kN impact
/// penetrates about 60 um, well inside the 250 um clearance. The restitution
/// 0.5 is a middle value for steel-on-steel impacts at 0.01-1 m/s.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum ContactLawSpec {
    /// Linear spring-damper.
    Linear {
        /// N/m.
        stiffness_n_m: f64,
        /// N*s/m.
        #[serde(default)]
        damping_n_s_m: f64,
    },
    /// Hertz, `k d^1.5`.
    Hertz {
        /// N/m^1.5.
        stiffness_n_m1_5: f64,
    },
    /// Hunt-Crossley.
    HuntCrossley {
        /// N/m^n.
        #[serde(default = "default_contact_stiffness")]
        stiffness_n_m_n: f64,
        /// `n`.
        #[serde(default = "default_exponent")]
        exponent: f64,
        /// Coefficient of restitution.
        #[serde(default = "default_restitution")]
        restitution: f64,
    },
    /// Lankarani-Nikravesh.
    LankaraniNikravesh {
        /// N/m^n.
        #[serde(default = "default_contact_stiffness")]
        stiffness_n_m_n: f64,
        /// `n`.
        #[serde(default = "default_exponent")]
        exponent: f64,
        /// Coefficient of restitution.
        #[serde(default = "default_restitution")]
        restitution: f64,
    },
}

impl Default for ContactLawSpec {
    fn default() -> Self {
        ContactLawSpec::HuntCrossley {
            stiffness_n_m_n: default_contact_stiffness(),
            exponent: default_exponent(),
            restitution: default_restitution(),
        }
    }
}

impl ContactLawSpec {
    /// The law of [`crate::NormalForceLaw`].
    pub fn law(&self) -> crate::contact::NormalForceLaw {
        use crate::contact::NormalForceLaw as L;
        match *self {
            ContactLawSpec::Linear {
                stiffness_n_m,
                damping_n_s_m,
            } => L::Linear {
                stiffness: stiffness_n_m,
                damping: damping_n_s_m,
            },
            ContactLawSpec::Hertz { stiffness_n_m1_5 } => L::Hertz {
                stiffness: stiffness_n_m1_5,
            },
            ContactLawSpec::HuntCrossley {
                stiffness_n_m_n,
                exponent,
                restitution,
            } => L::HuntCrossley {
                stiffness: stiffness_n_m_n,
                exponent,
                restitution,
            },
            ContactLawSpec::LankaraniNikravesh {
                stiffness_n_m_n,
                exponent,
                restitution,
            } => L::LankaraniNikravesh {
                stiffness: stiffness_n_m_n,
                exponent,
                restitution,
            },
        }
    }
}

/// A plain linear bearing: springs and dashpots to ground on `x` and `y`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearBearing {
    /// Name of the plane.
    pub name: String,
    /// Axial position, m.
    pub z_m: f64,
    /// Stiffness on `x`, N/m.
    pub kxx_n_m: f64,
    /// Stiffness on `y`, N/m.
    pub kyy_n_m: f64,
    /// Damping on `x`, N*s/m.
    #[serde(default)]
    pub cxx_n_s_m: f64,
    /// Damping on `y`, N*s/m.
    #[serde(default)]
    pub cyy_n_s_m: f64,
}

/// An unbalance: a mass eccentricity `m*e` at an angle, rotating with the shaft.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnbalancePlane {
    /// Name of the plane (optional).
    #[serde(default)]
    pub name: Option<String>,
    /// Axial position, m.
    pub z_m: f64,
    /// Magnitude `m*e`, kg*m.
    pub magnitude_kg_m: f64,
    /// Angle of the unbalance from the rotor's `x` axis at zero rotation angle, deg.
    pub phase_deg: f64,
}

impl Rig {
    /// Parses a rig from TOML text and validates it.
    pub fn from_toml_str(text: &str) -> Result<Rig, RigError> {
        let de = toml::Deserializer::parse(text)
            .map_err(|e| RigError::Toml(toml_error_text(text, &e)))?;
        let rig: Rig = serde_path_to_error::deserialize(de).map_err(|e| RigError::Shape {
            key: clip(&e.path().to_string()),
            reason: clip(e.inner().message()),
        })?;
        rig.validate()?;
        Ok(rig)
    }

    /// Reads, parses and validates a rig file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Rig, RigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|error| RigError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Rig::from_toml_str(&text)
    }

    /// Axial extent of the shaft `(z_min, z_max)`, m. Meaningful after validation.
    pub fn shaft_extent_m(&self) -> (f64, f64) {
        let start = self.shaft.first().map_or(0.0, |s| s.z_start_m);
        let end = self.shaft.last().map_or(0.0, |s| s.z_end_m);
        (start, end)
    }

    /// The material of a section (after validation it exists).
    pub fn material_of(&self, section: &ShaftSection) -> Option<&Material> {
        self.materials.get(&section.material)
    }

    /// Axial positions of every named plane (disks, AMBs, sensors, backup
    /// bearings, linear bearings, unbalance), m: each gets a mesh node.
    pub fn plane_positions_m(&self) -> Vec<f64> {
        let mut z = Vec::new();
        z.extend(self.disks.iter().map(|d| d.z_m));
        z.extend(self.ambs.iter().map(|a| a.z_m));
        z.extend(self.sensors.iter().map(|s| s.z_m));
        z.extend(self.backup_bearings.iter().map(|b| b.z_m));
        z.extend(self.bearings.iter().map(|b| b.z_m));
        z.extend(self.unbalance.iter().map(|u| u.z_m));
        z
    }

    /// Refuses impossible values. The error names the key path.
    pub fn validate(&self) -> Result<(), RigError> {
        positive("fs_hz", self.fs_hz)?;
        if self.fs_hz > MAX_FS_HZ {
            let run_s = crate::drop::DEFAULT_DELEVITATION_S + crate::drop::DEFAULT_DROP_DURATION_S;
            let samples = run_s * self.fs_hz;
            return Err(RigError::invalid(
                "fs_hz",
                format!(
                    "{:e} Hz: a default drop ({run_s} s) would be {} samples ({} of drop log); the simulator takes at most {MAX_FS_HZ:e} Hz",
                    self.fs_hz,
                    count_text(samples),
                    human_bytes(samples * drop_log_row_bytes(self.backup_bearings.len())),
                ),
            ));
        }
        for (i, g) in self.gravity_m_s2.iter().enumerate() {
            finite(&format!("gravity_m_s2[{i}]"), *g)?;
        }
        self.mesh.validate("mesh")?;
        self.material_damping.validate("material_damping")?;
        for (name, m) in &self.materials {
            m.validate(&format!("materials.{}", clip(name)))?;
        }

        if self.shaft.is_empty() {
            return Err(RigError::invalid("shaft", "at least one section is needed"));
        }
        for (i, s) in self.shaft.iter().enumerate() {
            let previous = i.checked_sub(1).map(|j| (j, self.shaft[j].z_end_m));
            s.validate(&format!("shaft[{i}]"), &self.materials, previous)?;
        }

        let extent = self.shaft_extent_m();
        let mut names = BTreeSet::new();
        let mut name_check = |key: String, name: &str| -> Result<(), RigError> {
            if name.is_empty() {
                return Err(RigError::invalid(key, "must not be empty"));
            }
            if !names.insert(name.to_string()) {
                return Err(RigError::invalid(
                    key,
                    format!("plane name {} is used twice", quote(name)),
                ));
            }
            Ok(())
        };

        for (i, d) in self.disks.iter().enumerate() {
            let key = format!("disks[{i}]");
            name_check(format!("{key}.name"), &d.name)?;
            d.validate(&key, extent)?;
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let key = format!("sensors[{i}]");
            name_check(format!("{key}.name"), &s.name)?;
            s.validate(&key, extent)?;
        }
        for (i, a) in self.ambs.iter().enumerate() {
            let key = format!("ambs[{i}]");
            name_check(format!("{key}.name"), &a.name)?;
            a.validate(&key, extent, &self.sensors)?;
        }
        for (i, b) in self.backup_bearings.iter().enumerate() {
            let key = format!("backup_bearings[{i}]");
            name_check(format!("{key}.name"), &b.name)?;
            b.validate(&key, extent)?;
        }
        // The backup bearings must catch the rotor before it touches an AMB:
        // every air gap wider than every backup-bearing clearance (the usual
        // rule makes the clearance half the air gap).
        for (i, a) in self.ambs.iter().enumerate() {
            for (j, b) in self.backup_bearings.iter().enumerate() {
                if a.air_gap_m <= b.radial_clearance_m {
                    return Err(RigError::invalid(
                        format!("ambs[{i}].air_gap_m"),
                        format!(
                            "{} m is not wider than backup_bearings[{j}].radial_clearance_m = {} m ({}): the rotor would touch the AMB before it lands in the backup bearing",
                            a.air_gap_m, b.radial_clearance_m, b.name
                        ),
                    ));
                }
            }
        }
        for (i, b) in self.bearings.iter().enumerate() {
            let key = format!("bearings[{i}]");
            name_check(format!("{key}.name"), &b.name)?;
            b.validate(&key, extent)?;
        }
        self.drive.validate("drive")?;
        self.drag.validate("drag")?;
        self.brake.validate("brake")?;
        for (i, u) in self.unbalance.iter().enumerate() {
            let key = format!("unbalance[{i}]");
            if let Some(name) = &u.name {
                name_check(format!("{key}.name"), name)?;
            }
            u.validate(&key, extent)?;
        }
        // The mesh's size, counted before a node is made.
        crate::mesh::Mesh::of_rig(self).map_err(|e| match e {
            e @ crate::mesh::MeshError::TooManyElements { .. } => {
                RigError::invalid("mesh.max_element_length_m", e.to_string())
            }
            e => RigError::invalid("shaft", e.to_string()),
        })?;
        Ok(())
    }
}

impl MeshSpec {
    /// Checks the mesh table `key`.
    fn validate(&self, key: &str) -> Result<(), RigError> {
        positive(
            &format!("{key}.max_element_length_m"),
            self.max_element_length_m,
        )?;
        Ok(())
    }
}

impl MaterialDamping {
    /// Checks the material-damping table `key`.
    fn validate(&self, key: &str) -> Result<(), RigError> {
        non_negative(&format!("{key}.alpha_per_s"), self.alpha_per_s)?;
        non_negative(&format!("{key}.beta_s"), self.beta_s)?;
        non_negative(&format!("{key}.internal_beta_s"), self.internal_beta_s)?;
        Ok(())
    }
}

impl Material {
    /// Checks the material `key` (`materials.NAME`).
    fn validate(&self, key: &str) -> Result<(), RigError> {
        positive(&format!("{key}.density_kg_m3"), self.density_kg_m3)?;
        positive(&format!("{key}.youngs_modulus_pa"), self.youngs_modulus_pa)?;
        match (self.shear_modulus_pa, self.poissons_ratio) {
            (Some(g), None) => positive(&format!("{key}.shear_modulus_pa"), g)?,
            (None, Some(nu)) => {
                let k = format!("{key}.poissons_ratio");
                finite(&k, nu)?;
                if !(nu > -1.0 && nu < 0.5) {
                    return Err(RigError::invalid(
                        k,
                        format!("must be in (-1, 0.5), got {nu}"),
                    ));
                }
            }
            (Some(_), Some(_)) => {
                return Err(RigError::invalid(
                    key,
                    "give shear_modulus_pa or poissons_ratio, not both",
                ))
            }
            (None, None) => {
                return Err(RigError::invalid(
                    key,
                    "give shear_modulus_pa or poissons_ratio",
                ))
            }
        }
        // A shear modulus implies nu = E/(2G) - 1, which must be physical.
        let nu = self.poissons_ratio();
        if !(nu > -1.0 && nu < 0.5) {
            return Err(RigError::invalid(
                format!("{key}.shear_modulus_pa"),
                format!("implies Poisson's ratio E/(2G)-1 = {nu}, outside (-1, 0.5)"),
            ));
        }
        Ok(())
    }
}

impl ShaftSection {
    /// Checks the shaft section `key` against the rig's `materials` and
    /// the end `(index, z_end_m)` of the section before it.
    fn validate(
        &self,
        key: &str,
        materials: &BTreeMap<String, Material>,
        previous: Option<(usize, f64)>,
    ) -> Result<(), RigError> {
        finite(&format!("{key}.z_start_m"), self.z_start_m)?;
        finite(&format!("{key}.z_end_m"), self.z_end_m)?;
        if self.z_end_m <= self.z_start_m {
            return Err(RigError::invalid(
                format!("{key}.z_end_m"),
                format!(
                    "must be > z_start_m ({}), got {} (zero-length or reversed section)",
                    self.z_start_m, self.z_end_m
                ),
            ));
        }
        positive(&format!("{key}.outer_diameter_m"), self.outer_diameter_m)?;
        non_negative(&format!("{key}.inner_diameter_m"), self.inner_diameter_m)?;
        if self.inner_diameter_m >= self.outer_diameter_m {
            return Err(RigError::invalid(
                format!("{key}.inner_diameter_m"),
                format!(
                    "must be < outer_diameter_m ({}), got {}",
                    self.outer_diameter_m, self.inner_diameter_m
                ),
            ));
        }
        if !materials.contains_key(&self.material) {
            return Err(RigError::invalid(
                format!("{key}.material"),
                format!("unknown material {}", quote(&self.material)),
            ));
        }
        if let Some((j, prev_end)) = previous {
            if (self.z_start_m - prev_end).abs() > crate::mesh::NODE_TOLERANCE_M {
                return Err(RigError::invalid(
                    format!("{key}.z_start_m"),
                    format!(
                        "must equal shaft[{}].z_end_m ({prev_end}): sections are contiguous, got {}",
                        j,
                        self.z_start_m
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Disk {
    /// Checks the disk `key` on a shaft spanning `extent`, m.
    fn validate(&self, key: &str, extent: (f64, f64)) -> Result<(), RigError> {
        on_shaft(&format!("{key}.z_m"), self.z_m, extent)?;
        positive(&format!("{key}.mass_kg"), self.mass_kg)?;
        non_negative(&format!("{key}.ip_kg_m2"), self.ip_kg_m2)?;
        non_negative(&format!("{key}.id_kg_m2"), self.id_kg_m2)?;
        Ok(())
    }
}

impl SensorPlane {
    /// Checks the sensor plane `key` on a shaft spanning `extent`, m.
    fn validate(&self, key: &str, extent: (f64, f64)) -> Result<(), RigError> {
        on_shaft(&format!("{key}.z_m"), self.z_m, extent)?;
        harmonics(&format!("{key}.surface"), &self.surface)?;
        Ok(())
    }
}

impl AmbPlane {
    /// Checks the AMB plane `key` on a shaft spanning `extent` (m), reading
    /// one of the rig's `sensors`.
    fn validate(
        &self,
        key: &str,
        extent: (f64, f64),
        sensors: &[SensorPlane],
    ) -> Result<(), RigError> {
        on_shaft(&format!("{key}.z_m"), self.z_m, extent)?;
        if !sensors.iter().any(|s| s.name == self.sensor) {
            return Err(RigError::invalid(
                format!("{key}.sensor"),
                format!("no sensor plane named {}", quote(&self.sensor)),
            ));
        }
        positive(&format!("{key}.air_gap_m"), self.air_gap_m)?;
        positive(&format!("{key}.bias_current_a"), self.bias_current_a)?;
        positive(&format!("{key}.pole_area_m2"), self.pole_area_m2)?;
        positive(&format!("{key}.turns"), self.turns)?;
        if self.turns.fract() != 0.0 {
            return Err(RigError::invalid(
                format!("{key}.turns"),
                format!("must be a whole number of coil turns, got {}", self.turns),
            ));
        }
        let k = format!("{key}.pole_half_angle_deg");
        finite(&k, self.pole_half_angle_deg)?;
        if !(self.pole_half_angle_deg >= 0.0 && self.pole_half_angle_deg < 90.0) {
            return Err(RigError::invalid(
                k,
                format!("must be in [0, 90), got {}", self.pole_half_angle_deg),
            ));
        }
        if let Some(ks) = self.position_stiffness_n_m {
            non_negative(&format!("{key}.position_stiffness_n_m"), ks)?;
        }
        if let Some(ki) = self.current_gain_n_a {
            positive(&format!("{key}.current_gain_n_a"), ki)?;
        }
        for (name, v) in [
            ("setpoint_x_m", self.setpoint_x_m),
            ("setpoint_y_m", self.setpoint_y_m),
        ] {
            let k = format!("{key}.{name}");
            finite(&k, v)?;
            if v.abs() >= self.air_gap_m {
                return Err(RigError::invalid(
                    k,
                    format!("must be inside the air gap ({} m), got {v}", self.air_gap_m),
                ));
            }
        }
        non_negative(
            &format!("{key}.coil_current_decay_s"),
            self.coil_current_decay_s,
        )?;
        self.controller.validate(&format!("{key}.controller"))?;
        Ok(())
    }
}

impl PidController {
    /// Checks the controller table `key`.
    fn validate(&self, key: &str) -> Result<(), RigError> {
        non_negative(&format!("{key}.kp_a_m"), self.kp_a_m)?;
        non_negative(&format!("{key}.kd_a_s_m"), self.kd_a_s_m)?;
        positive(
            &format!("{key}.derivative_filter_pole_rad_s"),
            self.derivative_filter_pole_rad_s,
        )?;
        non_negative(&format!("{key}.ki_a_m_s"), self.ki_a_m_s)?;
        positive(&format!("{key}.current_limit_a"), self.current_limit_a)?;
        positive(
            &format!("{key}.amplifier_bandwidth_hz"),
            self.amplifier_bandwidth_hz,
        )?;
        Ok(())
    }
}

impl BackupBearing {
    /// Checks the backup bearing `key` on a shaft spanning `extent`, m.
    fn validate(&self, key: &str, extent: (f64, f64)) -> Result<(), RigError> {
        on_shaft(&format!("{key}.z_m"), self.z_m, extent)?;
        positive(
            &format!("{key}.radial_clearance_m"),
            self.radial_clearance_m,
        )?;
        positive(&format!("{key}.contact_radius_m"), self.contact_radius_m)?;
        self.contact
            .law()
            .check()
            .map_err(|r| RigError::invalid(format!("{key}.contact"), r))?;
        non_negative(
            &format!("{key}.friction_coefficient"),
            self.friction_coefficient,
        )?;
        positive(
            &format!("{key}.friction_stick_velocity_m_s"),
            self.friction_stick_velocity_m_s,
        )?;
        match (self.stribeck_static_coefficient, self.stribeck_velocity_m_s) {
            (None, None) => {}
            (Some(mu_s), Some(v)) => {
                let k = format!("{key}.stribeck_static_coefficient");
                finite(&k, mu_s)?;
                if mu_s < self.friction_coefficient {
                    return Err(RigError::invalid(
                        k,
                        format!(
                            "must be >= friction_coefficient ({}), got {mu_s}",
                            self.friction_coefficient
                        ),
                    ));
                }
                positive(&format!("{key}.stribeck_velocity_m_s"), v)?;
            }
            (Some(_), None) => {
                return Err(RigError::invalid(
                    format!("{key}.stribeck_velocity_m_s"),
                    "needed with stribeck_static_coefficient",
                ))
            }
            (None, Some(_)) => {
                return Err(RigError::invalid(
                    format!("{key}.stribeck_static_coefficient"),
                    "needed with stribeck_velocity_m_s",
                ))
            }
        }
        positive(
            &format!("{key}.race_inertia_kg_m2"),
            self.race_inertia_kg_m2,
        )?;
        let legacy = [
            ("race_drag_viscous_n_m_s", self.race_drag_viscous_n_m_s),
            ("race_drag_constant_n_m", self.race_drag_constant_n_m),
            (
                "race_drag_speed_scale_rad_s",
                self.race_drag_speed_scale_rad_s,
            ),
        ];
        if let Some((name, _)) = legacy.iter().find(|(_, v)| v.is_some()) {
            if self.drag.is_some() {
                return Err(RigError::invalid(
                    format!("{key}.{name}"),
                    "give the race drag either as the drag table or as the race_drag_* keys, not both",
                ));
            }
        }
        for (name, v) in legacy {
            if let Some(v) = v {
                // The legacy keys' own names in the message.
                let k = format!("{key}.{name}");
                if name == "race_drag_speed_scale_rad_s" {
                    positive(&k, v)?;
                } else {
                    non_negative(&k, v)?;
                }
            }
        }
        self.race_drag().check(&format!("{key}.drag"))?;
        non_negative(&format!("{key}.housing_mass_kg"), self.housing_mass_kg)?;
        positive(
            &format!("{key}.support_stiffness_n_m"),
            self.support_stiffness_n_m,
        )?;
        if let Some(v) = self.support_stiffness_y_n_m {
            positive(&format!("{key}.support_stiffness_y_n_m"), v)?;
        }
        non_negative(
            &format!("{key}.support_damping_n_s_m"),
            self.support_damping_n_s_m,
        )?;
        if let Some(v) = self.support_damping_y_n_s_m {
            non_negative(&format!("{key}.support_damping_y_n_s_m"), v)?;
        }
        harmonics(&format!("{key}.surface"), &self.surface)?;
        let dev: f64 = self.surface.iter().map(|h| h.amplitude_m).sum();
        if dev >= self.radial_clearance_m {
            return Err(RigError::invalid(
                format!("{key}.surface"),
                format!(
                    "the largest deviation (sum of amplitudes) {dev} m must be < radial_clearance_m ({} m): the surface would touch the race everywhere",
                    self.radial_clearance_m
                ),
            ));
        }
        if self.massless_housing() {
            // The massless housing moves by c x' = F - k x: it needs
            // damping on both axes to be a well-posed first-order state.
            for (axis, c) in ["support_damping_n_s_m", "support_damping_y_n_s_m"]
                .iter()
                .zip(self.support_damping())
            {
                if c <= 0.0 {
                    return Err(RigError::invalid(
                        format!("{key}.{axis}"),
                        "a massless housing (housing_mass_kg = 0) needs support damping > 0",
                    ));
                }
            }
        }
        Ok(())
    }
}

impl LinearBearing {
    /// Checks the linear bearing `key` on a shaft spanning `extent`, m.
    fn validate(&self, key: &str, extent: (f64, f64)) -> Result<(), RigError> {
        on_shaft(&format!("{key}.z_m"), self.z_m, extent)?;
        non_negative(&format!("{key}.kxx_n_m"), self.kxx_n_m)?;
        non_negative(&format!("{key}.kyy_n_m"), self.kyy_n_m)?;
        non_negative(&format!("{key}.cxx_n_s_m"), self.cxx_n_s_m)?;
        non_negative(&format!("{key}.cyy_n_s_m"), self.cyy_n_s_m)?;
        Ok(())
    }
}

impl Drive {
    /// Checks the drive table `key`.
    fn validate(&self, key: &str) -> Result<(), RigError> {
        non_negative(&format!("{key}.speed_kp_n_m_s"), self.speed_kp_n_m_s)?;
        non_negative(&format!("{key}.speed_ki_n_m"), self.speed_ki_n_m)?;
        non_negative(&format!("{key}.torque_limit_n_m"), self.torque_limit_n_m)?;
        Ok(())
    }
}

impl Drag {
    /// Checks the drag table `key`.
    fn validate(&self, key: &str) -> Result<(), RigError> {
        non_negative(&format!("{key}.c1_n_m_s"), self.c1_n_m_s)?;
        non_negative(&format!("{key}.c2_n_m_s2"), self.c2_n_m_s2)?;
        Ok(())
    }
}

impl BrakeSpec {
    /// Checks the brake table `key`.
    fn validate(&self, key: &str) -> Result<(), RigError> {
        non_negative(&format!("{key}.torque_n_m"), self.torque_n_m)?;
        non_negative(&format!("{key}.start_s"), self.start_s)?;
        non_negative(&format!("{key}.ramp_s"), self.ramp_s)?;
        positive(&format!("{key}.speed_scale_rad_s"), self.speed_scale_rad_s)?;
        Ok(())
    }
}

impl UnbalancePlane {
    /// Checks the unbalance plane `key` on a shaft spanning `extent`, m.
    fn validate(&self, key: &str, extent: (f64, f64)) -> Result<(), RigError> {
        on_shaft(&format!("{key}.z_m"), self.z_m, extent)?;
        non_negative(&format!("{key}.magnitude_kg_m"), self.magnitude_kg_m)?;
        finite(&format!("{key}.phase_deg"), self.phase_deg)?;
        Ok(())
    }
}

/// A surface's harmonics: order >= 1, amplitude >= 0, finite phase, each
/// order once.
fn harmonics(key: &str, hs: &[HarmonicSpec]) -> Result<(), RigError> {
    for (j, h) in hs.iter().enumerate() {
        let k = format!("{key}[{j}]");
        if h.order == 0 {
            return Err(RigError::invalid(
                format!("{k}.order"),
                "must be >= 1 (order 0 would be a change of the whole radius)",
            ));
        }
        if hs[..j].iter().any(|o| o.order == h.order) {
            return Err(RigError::invalid(
                format!("{k}.order"),
                format!("order {} is given twice", h.order),
            ));
        }
        non_negative(&format!("{k}.amplitude_m"), h.amplitude_m)?;
        finite(&format!("{k}.phase_deg"), h.phase_deg)?;
    }
    Ok(())
}

fn finite(key: &str, v: f64) -> Result<(), RigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(RigError::invalid(key, format!("must be finite, got {v}")))
    }
}

fn positive(key: &str, v: f64) -> Result<(), RigError> {
    finite(key, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(RigError::invalid(key, format!("must be > 0, got {v}")))
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), RigError> {
    finite(key, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(RigError::invalid(key, format!("must be >= 0, got {v}")))
    }
}

fn on_shaft(key: &str, z: f64, (start, end): (f64, f64)) -> Result<(), RigError> {
    finite(key, z)?;
    let tol = crate::mesh::NODE_TOLERANCE_M;
    if z < start - tol || z > end + tol {
        Err(RigError::invalid(
            key,
            format!("plane is off the shaft [{start}, {end}] m, got {z}"),
        ))
    } else {
        Ok(())
    }
}
