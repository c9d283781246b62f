//! The levitated machine in the time domain: the modal-reduced flexible
//! rotor, its AMB control loops, gravity, unbalance and the spin, as one
//! first-order system for [`crate::ode`]; and [`Simulation`], which
//! runs a [`Scenario`] and streams [`Sample`]s at exactly the rig's `fs`.
//!
//! # Model
//!
//! Rotor: the free-free modes `Phi` (n x r, mass-normalised, rigid-body
//! modes included) up to [`MachineOptions::modal_cutoff_hz`]
//! ([`crate::reduction`]); physical DOF `q = Phi eta`. The rig's linear
//! bearings are projected into the reduced matrices; AMB, unbalance and
//! gravity forces are physical forces at their nodes, projected with the
//! rows of `Phi` (the backup-bearing contacts enter the same way):
//! ```text
//! eta'' = Phi^T (f_g + f_amb + f_u) - (K_r + w N_r) eta - (C_r + w G_r) eta'
//! ```
//! with `K_r = diag(omega_k^2) + Phi^T K_b Phi`, `C_r = Phi^T (C + C_b) Phi`,
//! `G_r = Phi^T G Phi` and the internal damping's circulatory `N_r = Phi^T
//! N Phi` ([`crate::assembly`]; `C` holds its damping part) scaled by the
//! *current* spin speed `w` (a state).
//!
//! Gravity: `f_g = M u_g`, `u_g` the rigid translation field with `g_x` on
//! every `x` DOF and `g_y` on every `y` DOF (exact for the consistent mass
//! matrix); the axial component is not modelled (lateral model).
//!
//! Unbalance `u = m e` at rotor angle `beta` on a rotor at angle `phi`
//! (`phi' = w`, `theta = phi + beta`) loads its node with
//! `F_x = u (w^2 cos theta + w' sin theta)`,
//! `F_y = u (w^2 sin theta - w' cos theta)` (the frequency-domain convention
//! of [`crate::unbalance`] at constant speed).
//!
//! AMBs: per plane and axis the controller and actuator of [`crate::amb`],
//! reading the sensor signal at the sensor node, acting at the actuator
//! node. The sensor signal is the displacement plus the sensing surface's
//! runout plus the noise and quantisation error held over each sensor
//! interval ([`crate::sensor`]; the simulation breaks its steps at the
//! sensor instants while the loop reads a held part).
//!
//! Delevitation offset ([`Scenario::delevitation_offset`],
//! [`Scenario::offset_angle_deg`]): the AMB set-points are replaced by
//! those that hold the rotor centre at `f c (cos A, sin A)` at every
//! backup-bearing plane in the static equilibrium
//! ([`Machine::setpoints_for_backup_targets`]), so the run starts there
//! and the levitated phase stays there until the drop.
//!
//! Delevitation angle ([`Scenario::delevitation_at_angle`]): the AMBs and
//! the drive switch off at the instant the levitated rotor's centre of
//! mass is at a given angle on its orbit, located on the integrator's dense
//! output ([`crate::angle_switch`]).
//!
//! Spin: `J_p w' = T_drive - T_drag + T_brake` with the polar inertia `J_p` of the
//! whole rotor ([`crate::RigSummary`]), the drag `T_drag = c1 w + c2 w |w|`
//! always acting, the active brake `T_brake` of [`crate::brake`] from its
//! start time, and the drive a PI speed loop with a torque limit,
//! `T_drive = clamp(kp (w_set - w) + x_w, -T_max, T_max)`,
//! `x_w' = ki (w_set - w)` (conditional integration while saturated), which
//! stops at [`Scenario::drive_off_s`]. The loop starts with `x_w` at the
//! drag torque of the set speed, so a rotor started at the set speed holds
//! it exactly. The lateral motion's reaction on the spin (gyroscopic work,
//! unbalance torque) is neglected: it is of second order in the
//! displacements. The rotor angle `phi` is a state (the unbalance phase and the
//! non-circular surfaces need it).
//!
//! # State layout ([`Layout`])
//!
//! `[eta (r), eta' (r), per AMB plane and axis (x, y): z, d, i, w, phi, x_w,
//! per backup bearing: x_h, y_h, vx_h, vy_h, w_race]`.
//!
//! # Backup bearings
//!
//! Each backup bearing's contact ([`crate::bearing`]) acts between the
//! rotor centre at its plane and its housing: the force on the rotor is a
//! physical force at the plane's node, projected with the rows of `Phi`
//! like the AMB forces; the friction torque enters the spin,
//! `J_p w' = T_drive - T_drag + sum T_contact`; the housing is a mass `m_h`
//! on its support, `m_h x_h'' = F_stator - k_s x_h - c_s x_h'` per axis (its
//! own weight is carried at its rest position, which the clearance is
//! measured from); a massless housing (`housing_mass_kg = 0`) instead moves
//! so that its support carries the contact force at every instant,
//! `c_s x_h' + k_s x_h = F_stator` (springs in series with the contact; its
//! velocity states stay zero); the inner race spins by `J_r w_race' = T_race -
//! T_drag,race(w_race, N)`, the bearing's frictional moment
//! ([`crate::bearing::RaceDrag`]) under the contact's normal force `N`. The
//! hysteretic laws' impact velocity is contact memory ([`ContactState`])
//! updated after each accepted step, so the right-hand side stays a pure
//! function of `(t, y)` within a step.

mod backup;
mod equilibrium;
mod harmonic;
mod layout;
mod rhs;
mod scenario;
mod spin;
mod stiff;
mod tolerances;

pub use layout::{Layout, Point, PointKind};
pub use scenario::{Sample, Scenario, Simulation, Start, SwitchOff};
pub use tolerances::{SimTolerances, LOCAL_TOLERANCE_FACTOR};

use std::cell::Cell;

use nalgebra::{Complex, DMatrix, DVector};

use crate::amb::AmbAxis;
use crate::assembly::{dof_index, Dof, ModelError, RotorModel};
use crate::bearing::{BackupContact, InnerRace};
use crate::brake::Brake;
use crate::contact::ContactState;
use crate::ode::IntegratorError;
use crate::reduction::{ModalBasis, ReductionError};
use crate::rig::{Drag, Drive, Rig, RigError};
use crate::sensor::SensorModel;
use crate::summary::RigSummary;

type C64 = Complex<f64>;

/// Why a machine could not be built or a simulation failed.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The rig or its model is unusable.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The modal reduction failed.
    #[error(transparent)]
    Reduction(#[from] ReductionError),
    /// The integrator gave up (the cause is in the message, not repeated
    /// as a source).
    #[error("integration failed: {0}")]
    Integrator(IntegratorError),
    /// A scenario value is impossible; `key` names it.
    #[error("{key}: {reason}")]
    Scenario {
        /// The scenario field, e.g. `duration_s`.
        key: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The static equilibrium under gravity could not be solved (no AMB
    /// and no bearing holds the rotor).
    #[error("no static equilibrium: the rotor is not held (no AMBs or bearings carry it)")]
    NoEquilibrium,
    /// The levitated rotor left its AMB air gap: the closed loop is unstable
    /// (or the AMBs cannot carry the load).
    #[error("closed loop unstable: at t = {t_s:.6} s the rotor at AMB {plane} is {displacement_m:.3e} m off centre, beyond the {air_gap_m:.3e} m air gap")]
    Unstable {
        /// Time, s.
        t_s: f64,
        /// The AMB plane.
        plane: String,
        /// Radial displacement at the plane, m.
        displacement_m: f64,
        /// The air gap, m.
        air_gap_m: f64,
    },
}

impl From<IntegratorError> for SimError {
    fn from(e: IntegratorError) -> Self {
        SimError::Integrator(e)
    }
}

/// Options of the model (not of a particular run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachineOptions {
    /// Free-free modes up to this frequency are kept, Hz (rigid-body modes
    /// always). The default 2000 Hz keeps the unbalance response at the
    /// bearing planes of the default rig within 0.1 % of the full model up
    /// to 7200 rpm (see the modal-reduction tests).
    pub modal_cutoff_hz: f64,
}

impl Default for MachineOptions {
    fn default() -> Self {
        MachineOptions {
            modal_cutoff_hz: 2000.0,
        }
    }
}

#[derive(Debug, Clone)]
struct AmbRt {
    name: String,
    axis: AmbAxis,
    amb_point: usize,
    sensor_point: usize,
    /// Index of its sensor plane among the sensors.
    sensor: usize,
    setpoint: [f64; 2],
    /// The rig's own set-point (the delevitation offset replaces
    /// `setpoint` before the drop; re-levitation restores this one).
    rig_setpoint: [f64; 2],
}

/// A backup bearing at run time.
#[derive(Debug, Clone)]
struct BackupRt {
    /// Its point (backup bearings are the first points).
    point: usize,
    contact: BackupContact,
    race: InnerRace,
    /// Housing mass, kg.
    housing_mass: f64,
    support_stiffness: [f64; 2],
    support_damping: [f64; 2],
    /// A massless housing's velocity from its last solve in contact, the
    /// next solve's first iterate (see [`Machine::massless_housing_velocity`]).
    housing_velocity_guess: Cell<Option<[f64; 2]>>,
}

/// The levitated machine as an [`crate::OdeSystem`] (see the module docs).
#[derive(Debug, Clone)]
pub struct Machine {
    layout: Layout,
    /// Reduced stiffness (row-major r x r) or its diagonal.
    k: Matrix,
    c: Matrix,
    g: Vec<f64>,
    /// Reduced circulatory matrix of the internal damping (row-major r x
    /// r; `None` without internal damping).
    circulatory: Option<Vec<f64>>,
    gravity: Vec<f64>,
    points: Vec<Point>,
    /// Rows of `Phi` at the points: `rows[(2 p + axis) * r + j]`.
    rows: Vec<f64>,
    ambs: Vec<AmbRt>,
    backups: Vec<BackupRt>,
    /// Contact memory of each backup bearing (impact velocity), updated
    /// after accepted steps, read (never written) by the right-hand side.
    contact_states: Vec<ContactState>,
    unbalance: Vec<(usize, f64, f64)>,
    /// `(sin beta, cos beta)` of each unbalance.
    unbalance_trig: Vec<(f64, f64)>,
    polar_inertia: f64,
    total_mass: f64,
    drive: Drive,
    drag: Drag,
    brake: Brake,
    /// The brake is on (a flag set at its start time, like the switches).
    brake_on: bool,
    /// Sensing surfaces, noise and ADC ([`crate::sensor`]).
    sensors: SensorModel,
    /// The held part of each sensor axis's signal over the current sensor
    /// interval (noise plus quantisation error), m: `held[2 s + axis]`.
    held: Vec<f64>,
    /// The sensor interval `held` belongs to.
    held_interval: Option<u64>,
    /// Scratch: what each sensor axis adds to the displacement (held part
    /// plus runout), m.
    sensor_offset: Vec<f64>,
    fs_hz: f64,
    basis: ModalBasis,
    /// `Phi^T M` (r x n): modal coordinates of a physical displacement.
    projector: DMatrix<f64>,
    /// Rows of the centre of mass: `x_cm = rows[..r] . eta`, `y_cm =
    /// rows[r..] . eta` ([`Machine::centre_of_mass`]).
    centre_of_mass_rows: Vec<f64>,
    /// Axial position of the centre of mass, m.
    centre_of_mass_z_m: f64,
    mode_frequencies_rad_s: Vec<f64>,
    // Run-time settings (from the scenario).
    speed_set: f64,
    /// Switch-off time of the AMBs (for the coil decay), s.
    amb_off: f64,
    /// The AMBs are on. Switches are flags set at the step boundaries, not
    /// comparisons with `t`, so that the stages of the step that ends at a
    /// switch time see the state before it (a hybrid system integrated
    /// piecewise).
    amb_on: bool,
    /// The drive is on.
    drive_on: bool,
    /// Points whose displacement the right-hand side needs.
    rhs_points: std::ops::Range<usize>,
    // Scratch.
    disp: Vec<f64>,
    force: Vec<f64>,
}

#[derive(Debug, Clone)]
enum Matrix {
    Diagonal(Vec<f64>),
    Dense(Vec<f64>),
}

impl Matrix {
    fn from(m: &DMatrix<f64>) -> Matrix {
        let r = m.nrows();
        let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let off = (0..r)
            .flat_map(|i| (0..r).filter(move |&j| j != i).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max(m[(i, j)].abs()));
        if off <= 1e-13 * scale {
            Matrix::Diagonal((0..r).map(|i| m[(i, i)]).collect())
        } else {
            Matrix::Dense((0..r * r).map(|k| m[(k / r, k % r)]).collect())
        }
    }

    /// `out -= self * x`.
    #[inline]
    fn sub_mul(&self, x: &[f64], out: &mut [f64]) {
        match self {
            Matrix::Diagonal(d) => {
                for ((o, d), x) in out.iter_mut().zip(d).zip(x) {
                    *o -= d * x;
                }
            }
            Matrix::Dense(m) => {
                let r = x.len();
                for (i, o) in out.iter_mut().enumerate() {
                    *o -= dot(&m[i * r..(i + 1) * r], x);
                }
            }
        }
    }

    /// `x^T self x`.
    fn quadratic_form(&self, x: &[f64]) -> f64 {
        match self {
            Matrix::Diagonal(d) => d.iter().zip(x).map(|(d, x)| d * x * x).sum(),
            Matrix::Dense(m) => {
                let r = x.len();
                (0..r).map(|i| x[i] * dot(&m[i * r..(i + 1) * r], x)).sum()
            }
        }
    }

    fn entry(&self, i: usize, j: usize, r: usize) -> f64 {
        match self {
            Matrix::Diagonal(d) => {
                if i == j {
                    d[i]
                } else {
                    0.0
                }
            }
            Matrix::Dense(m) => m[i * r + j],
        }
    }
}

#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Four partial sums: faster, and still a fixed order (deterministic).
    // Exact chunks of equal-length slices, so that the loop carries no
    // bounds checks and vectorises.
    let b = &b[..a.len()];
    let mut s = [0.0f64; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ta, tb) = (a4.remainder(), b4.remainder());
    for (x, y) in a4.zip(b4) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut tail = 0.0;
    for (x, y) in ta.iter().zip(tb) {
        tail += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

impl Machine {
    /// Builds the machine of a rig (validated first).
    pub fn from_rig(rig: &Rig, options: &MachineOptions) -> Result<Machine, SimError> {
        if !(options.modal_cutoff_hz > 0.0 && options.modal_cutoff_hz.is_finite()) {
            return Err(SimError::Scenario {
                key: "modal_cutoff_hz",
                reason: format!("must be > 0, got {}", options.modal_cutoff_hz),
            });
        }
        let model = RotorModel::from_rig(rig)?;
        let system = model.on_rig_bearings(rig)?;
        let basis = ModalBasis::free_free(&model, options.modal_cutoff_hz)?;
        let reduced = basis.reduce(&system)?;
        let r = basis.mode_count();
        let layout = Layout {
            modes: r,
            amb_planes: rig.ambs.len(),
            backup_bearings: rig.backup_bearings.len(),
        };
        let mut backups = Vec::new();
        for (i, b) in rig.backup_bearings.iter().enumerate() {
            backups.push(BackupRt {
                point: i,
                contact: b.contact_model(),
                race: b.inner_race(),
                housing_mass: b.housing_mass_kg,
                support_stiffness: b.support_stiffness(),
                support_damping: b.support_damping(),
                housing_velocity_guess: Cell::new(None),
            });
        }

        let mut points = Vec::new();
        let mut add = |name: String, kind, z_m: f64| -> Result<usize, SimError> {
            let node = model.node_at(z_m)?;
            points.push(Point {
                name,
                kind,
                node,
                z_m,
            });
            Ok(points.len() - 1)
        };
        for b in &rig.backup_bearings {
            add(b.name.clone(), PointKind::BackupBearing, b.z_m)?;
        }
        let mut sensor_points = Vec::new();
        for s in &rig.sensors {
            sensor_points.push((
                s.name.clone(),
                add(s.name.clone(), PointKind::Sensor, s.z_m)?,
            ));
        }
        let mut ambs = Vec::new();
        for (i, a) in rig.ambs.iter().enumerate() {
            let amb_point = add(a.name.clone(), PointKind::Amb, a.z_m)?;
            let (sensor, sensor_point) = sensor_points
                .iter()
                .enumerate()
                .find(|(_, (n, _))| *n == a.sensor)
                .map(|(s, (_, p))| (s, *p))
                .ok_or_else(|| {
                    ModelError::Rig(RigError::Invalid {
                        key: format!("ambs[{i}].sensor"),
                        reason: format!("no sensor plane named {:?}", a.sensor),
                    })
                })?;
            ambs.push(AmbRt {
                name: a.name.clone(),
                axis: AmbAxis::of(a),
                amb_point,
                sensor_point,
                sensor,
                setpoint: [a.setpoint_x_m, a.setpoint_y_m],
                rig_setpoint: [a.setpoint_x_m, a.setpoint_y_m],
            });
        }
        let mut unbalance = Vec::new();
        for (i, u) in rig.unbalance.iter().enumerate() {
            let name = u.name.clone().unwrap_or_else(|| format!("unbalance[{i}]"));
            let p = add(name, PointKind::Unbalance, u.z_m)?;
            unbalance.push((p, u.magnitude_kg_m, u.phase_deg.to_radians()));
        }
        let mut rows = vec![0.0; 2 * points.len() * r];
        for (p, point) in points.iter().enumerate() {
            for (axis, dof) in [Dof::X, Dof::Y].into_iter().enumerate() {
                let row = dof_index(point.node, dof);
                for j in 0..r {
                    rows[(2 * p + axis) * r + j] = basis.shapes[(row, j)];
                }
            }
        }
        // Gravity: f_g = M u_g, projected.
        let n = model.dof_count();
        let mut ug = DVector::<f64>::zeros(n);
        for node in 0..model.mesh.node_count() {
            ug[dof_index(node, Dof::X)] = rig.gravity_m_s2[0];
            ug[dof_index(node, Dof::Y)] = rig.gravity_m_s2[1];
        }
        let fg = &model.mass * ug;
        let gravity: Vec<f64> = (basis.shapes.transpose() * fg).iter().copied().collect();
        let projector = basis.shapes.transpose() * &model.mass;
        // The centre of mass: u^T M q / u^T M u for the rigid translation u
        // of each axis, in modal coordinates (u^T M Phi) / (u^T M u).
        let mut centre_of_mass_rows = vec![0.0; 2 * r];
        for (axis, dof) in [Dof::X, Dof::Y].into_iter().enumerate() {
            let mut u = DVector::<f64>::zeros(n);
            for node in 0..model.mesh.node_count() {
                u[dof_index(node, dof)] = 1.0;
            }
            let mass = (u.transpose() * &model.mass * &u)[(0, 0)];
            let row = &projector * &u;
            for j in 0..r {
                centre_of_mass_rows[axis * r + j] = row[j] / mass;
            }
        }
        let summary = RigSummary::of(rig)?;
        let g = (0..r * r)
            .map(|k| reduced.gyroscopic[(k / r, k % r)])
            .collect();
        let np = points.len();
        Ok(Machine {
            layout,
            // Without linear bearings the reduced stiffness and Rayleigh
            // damping are diagonal by construction (mass-normalised
            // free-free modes): use the exact diagonals, not the projection
            // with its round-off.
            k: if rig.bearings.is_empty() {
                Matrix::Diagonal(basis.frequencies_rad_s.iter().map(|w| w * w).collect())
            } else {
                Matrix::from(&reduced.stiffness)
            },
            c: if rig.bearings.is_empty() {
                let d = rig.material_damping;
                Matrix::Diagonal(
                    basis
                        .frequencies_rad_s
                        .iter()
                        .map(|w| d.alpha_per_s + (d.beta_s + d.internal_beta_s) * w * w)
                        .collect(),
                )
            } else {
                Matrix::from(&reduced.damping)
            },
            g,
            circulatory: (rig.material_damping.internal_beta_s > 0.0).then(|| {
                (0..r * r)
                    .map(|k| reduced.circulatory[(k / r, k % r)])
                    .collect()
            }),
            gravity,
            points,
            rows,
            ambs,
            contact_states: vec![ContactState::default(); backups.len()],
            backups,
            unbalance_trig: unbalance.iter().map(|u| u.2.sin_cos()).collect(),
            unbalance,
            polar_inertia: summary.polar_inertia_kg_m2,
            total_mass: summary.total_mass_kg,
            drive: rig.drive,
            drag: rig.drag,
            brake: rig.brake.brake(),
            brake_on: false,
            sensors: SensorModel::new(
                rig.sensors
                    .iter()
                    .map(|s| crate::rig::surface_of(&s.surface))
                    .collect(),
                rig.backup_bearings.len(),
                rig.fs_hz,
            ),
            held: vec![0.0; 2 * rig.sensors.len()],
            held_interval: None,
            sensor_offset: vec![0.0; 2 * rig.sensors.len()],
            fs_hz: rig.fs_hz,
            mode_frequencies_rad_s: basis.frequencies_rad_s.clone(),
            basis,
            projector,
            centre_of_mass_rows,
            centre_of_mass_z_m: summary.centre_of_gravity_z_m,
            speed_set: 0.0,
            amb_off: f64::INFINITY,
            amb_on: true,
            drive_on: true,
            rhs_points: 0..rig.backup_bearings.len() + rig.sensors.len() + rig.ambs.len(),
            disp: vec![0.0; 2 * np],
            force: vec![0.0; r],
        })
    }

    /// The modal basis.
    pub fn basis(&self) -> &ModalBasis {
        &self.basis
    }

    /// Natural frequencies of the kept free-free modes, rad/s.
    pub fn mode_frequencies_rad_s(&self) -> &[f64] {
        &self.mode_frequencies_rad_s
    }

    /// Polar moment of inertia of the rotor, kg*m^2.
    pub fn polar_inertia_kg_m2(&self) -> f64 {
        self.polar_inertia
    }

    /// The rig's output sampling rate, Hz.
    pub fn fs_hz(&self) -> f64 {
        self.fs_hz
    }

    /// Modal coordinates `eta = Phi^T M q` of a physical displacement `q`
    /// (the least-squares fit in the mass metric).
    pub fn modal_coordinates(&self, q: &DVector<f64>) -> Vec<f64> {
        (&self.projector * q).iter().copied().collect()
    }

    /// Samples and holds the sensors' noise and quantisation error for
    /// sensor interval `j` from the state `y` at its instant `t_j`
    /// ([`crate::sensor`]): `h = n_j + Q(v) - v`, `v = x + r + n_j`.
    fn hold_sensors(&mut self, j: u64, y: &[f64]) {
        let noise = self.sensors.noise_of(j);
        let phi = y[self.layout.angle()];
        let nb = self.backups.len();
        for s in 0..self.held.len() / 2 {
            // Sensor planes follow the backup bearings among the points.
            let x = self.point_displacement(nb + s, y);
            let r = self.sensors.runout_at(s, phi);
            for a in 0..2 {
                let v = x[a] + r[a] + noise[2 * s + a];
                self.held[2 * s + a] = noise[2 * s + a] + (self.sensors.report(v) - v);
            }
        }
        self.held_interval = Some(j);
    }

    /// The sensor model (surfaces, noise, ADC).
    pub fn sensor_model(&self) -> &SensorModel {
        &self.sensors
    }

    /// The AMB set-points in use, `[x, y]` per AMB plane, m.
    pub fn amb_setpoints(&self) -> Vec<[f64; 2]> {
        self.ambs.iter().map(|a| a.setpoint).collect()
    }

    /// Mechanical energy of the state `y`, J: the rotor's lateral kinetic
    /// and strain energy (`eta'^T eta' / 2 + eta^T K_r eta / 2`, mass-
    /// normalised modes), its spin energy `J_p w^2 / 2`, and per backup
    /// bearing the housing's kinetic and support-spring energy, the race's
    /// spin energy and the energy in the contact law's elastic part. The
    /// AMBs' magnetic energy is not included.
    pub fn mechanical_energy(&self, y: &[f64]) -> f64 {
        self.mechanical_energy_with(y, |b| self.backup_forces(b, y).penetration)
    }

    /// [`Machine::mechanical_energy`] with each backup bearing's
    /// penetration at `y` given (a sample has them already).
    fn mechanical_energy_with(&self, y: &[f64], penetration: impl Fn(usize) -> f64) -> f64 {
        let l = self.layout;
        let r = l.modes;
        let mut e = 0.5 * dot(&y[r..2 * r], &y[r..2 * r]) + 0.5 * self.k.quadratic_form(&y[..r]);
        e += 0.5 * self.polar_inertia * y[l.spin()] * y[l.spin()];
        for (b, bb) in self.backups.iter().enumerate() {
            let (h, hv) = (l.housing(b), l.housing_velocity(b));
            for axis in 0..2 {
                e += 0.5 * bb.housing_mass * y[hv + axis] * y[hv + axis];
                e += 0.5 * bb.support_stiffness[axis] * y[h + axis] * y[h + axis];
            }
            let wr = y[l.race_speed(b)];
            e += 0.5 * bb.race.inertia * wr * wr;
            e += bb.contact.law.elastic_energy(penetration(b));
        }
        e
    }

    /// The AMB planes' name, air gap and whether the rotor at `y` is beyond it.
    fn outside_air_gap(&self, y: &[f64]) -> Option<(String, f64, f64)> {
        self.ambs.iter().find_map(|amb| {
            let [x, yy] = self.point_displacement(amb.amb_point, y);
            let rad = (x * x + yy * yy).sqrt();
            (rad >= amb.axis.air_gap_m || !rad.is_finite())
                .then(|| (amb.name.clone(), rad, amb.axis.air_gap_m))
        })
    }
}
