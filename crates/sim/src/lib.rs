//! touchdown-sim: the rotor-drop simulator.
//!
//! The levitated machine's linear model:
//!
//! - [`Rig`]: rig files (TOML) and their validation;
//! - [`Mesh`]: nodes at every section boundary and named plane, refined to a
//!   maximum element length;
//! - [`TimoshenkoElement`]: the Timoshenko shaft element (shear, rotary
//!   inertia, gyroscopics) and the DOF sign convention;
//! - [`RigidDisk`]: rigid disks;
//! - [`RotorModel`]: global `M`, `K`, `G`, `C` and supported linear systems
//!   ([`LinearSystem`]);
//! - [`undamped_modes`], [`damped_modes`]: undamped free-free modes and
//!   damped state-space modes with whirl direction;
//! - [`ModalBasis`]: modal reduction on free-free modes up to a cut-off;
//! - [`RigSummary`]: mass properties for `touchdown rig check`;
//! - [`unbalance_response`]: steady-state unbalance response (frequency
//!   domain);
//! - [`AmbAxis`]: AMB actuator force laws (bias-linearised, nonlinear) and
//!   the PID controller of one axis;
//! - [`ClosedLoop`]: the rotor with its AMB loops linearised: closed-loop
//!   eigenvalues and modes, unbalance response;
//! - [`backup_planes`]: the dropped rotor on its backup bearings,
//!   linearised (contact in series with the support): its critical speeds;
//! - [`Dopri5`]: adaptive time integration with dense output
//!   (Dormand-Prince 5(4)) behind the [`DenseStepper`] API;
//! - [`RosenbrockW`]: the Rosenbrock-W method ROS34PW2 for the stiff drop,
//!   with a low-rank Jacobian of the contacts ([`LowRank`]), and the
//!   [`Stepper`] that runs Dormand-Prince while levitated and ROS34PW2 once
//!   the AMBs are off (the default);
//! - [`Machine`]: the levitated machine in the time domain (modal rotor, AMB
//!   loops, gravity, unbalance, spin) and [`Simulation`], a stream of
//!   samples at exactly `fs`;
//! - [`run_drop`]: one drop and its figures ([`DropSummary`]);
//! - [`ClosedLoop::output_sensitivity`]: the AMB loops' output sensitivity
//!   function and its ISO 14839-3 zone ([`IsoZone`]).
//!
//! And the pieces of the drop, each a pure force law tested on its
//! own: [`NormalForceLaw`] (normal force laws, restitution), [`Friction`]
//! (regularised Coulomb, Stribeck), [`Surface`] (non-circular surfaces),
//! [`InnerRace`] and [`BackupContact`] (inner race, contact kinematics,
//! power balance), [`Brake`] (the active brake's torque profile) and
//! [`SensorModel`] (what the sensors report: runout, held Gaussian noise,
//! ADC quantisation).
//!
//! Conventions: SI units; `z` along the shaft axis; `x`, `y` lateral,
//! right-handed; nodal DOF `[x, y, theta_x, theta_y]` with `theta_y = dx/dz`
//! and `theta_x = -dy/dz` for a slender beam (Friswell, Penny, Garvey & Lees,
//! *Dynamics of Rotating Machines*, 2010); positive spin about `+z`.
//!
//! The modules are private and their items are re-exported here, flat.
//!
//! # Example
//!
//! The default rig at 3000 rpm, levitated for 20 ms, then dropped onto its
//! backup bearings for 30 ms (AMBs and drive off at 20 ms):
//!
//! ```
//! use touchdown_sim::{Machine, MachineOptions, Rig, Scenario, Simulation};
//!
//! let rig = Rig::from_file("../../configs/rigs/default.toml")?;
//! let machine = Machine::from_rig(&rig, &MachineOptions::default())?;
//! let scenario = Scenario::drop(3000.0, 0.02, 0.03);
//! let mut deepest = 0.0f64;
//! let mut last = None;
//! for sample in Simulation::new(machine, &scenario)? {
//!     let sample = sample?;
//!     deepest = sample.penetration_m.iter().fold(deepest, |a, &p| a.max(p));
//!     last = Some(sample);
//! }
//! let last = last.expect("samples");
//! assert!(!last.amb_on && last.t_s > 0.049);
//! println!("at {:.3} s: deepest penetration {deepest:.2e} m", last.t_s);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod amb;
mod angle_switch;
mod assembly;
mod backup_support;
mod beam;
mod bearing;
mod brake;
mod closed_loop;
mod contact;
mod disk;
mod drop;
mod drop_json;
mod friction;
mod limits;
mod machine;
mod mesh;
mod modal;
mod ode;
mod overrides;
mod reduction;
mod rig;
mod sensitivity;
mod sensor;
mod summary;
mod surface;
mod unbalance;

pub use amb::{AmbAxis, BiasLinearisedGains, MIN_GAP_FRACTION, MU0_H_M};
pub use angle_switch::{wrap_pi, AngleSwitch, CentreOfMassOrbit, Reach, SEARCH_REVOLUTIONS};
pub use assembly::{dof_index, Dof, LinearSystem, ModelError, RotorModel, DOF_PER_NODE};
pub use backup_support::{
    backup_planes, backup_planes_held, BackupPlane, BackupSupportError, ContactHold,
};
pub use beam::{BeamSection, ElementMatrix, TimoshenkoElement};
pub use bearing::{BackupContact, ContactForces, ContactKinematics, InnerRace, Palmgren, RaceDrag};
pub use brake::Brake;
pub use closed_loop::{AmbLoop, ClosedLoop, ClosedLoopModes, OVERDAMPED_ZETA};
pub use contact::{
    linear_restitution, linear_restitution_unclamped, ContactState, NormalForceLaw,
    MIN_IMPACT_VELOCITY,
};
pub use disk::{NodeMatrix, RigidDisk};
pub use drop::{
    run_drop, splitmix64, BearingFigures, DropAnalyzer, DropError, DropSpec, DropStart,
    DropSummary, Regimes, SwitchOffFigures, DEFAULT_DELEVITATION_S, DEFAULT_DROP_DURATION_S,
    DEFAULT_WINDOW, ENSEMBLE_JITTER_S, SPEED_MATCH_WHIRL_RAD_S, SPEED_MATCH_WINDOW_S,
};
pub use friction::{Friction, Stribeck};
pub use limits::{
    count_text, human_bytes, MAX_ELEMENTS, MAX_ENSEMBLE, MAX_FS_HZ, MAX_RUN_SAMPLES, MAX_SPEED_RPM,
    MAX_STUDY_RUNS,
};
pub use machine::{
    Layout, Machine, MachineOptions, Point, PointKind, Sample, Scenario, SimError, SimTolerances,
    Simulation, Start, SwitchOff, LOCAL_TOLERANCE_FACTOR,
};
pub use mesh::{Mesh, MeshElement, MeshError, NODE_TOLERANCE_M};
pub use modal::{
    damped_modes, undamped_modes, DampedMode, DampedModes, DampedOptions, ModalError,
    UndampedModes, Whirl,
};
pub use ode::{
    DenseStepper, Dopri5, IntegratorError, JacobianKind, LowRank, Method, OdeSystem, RosenbrockW,
    Sampler, StepStats, Stepper, Tolerances, DEFAULT_JACOBIAN_REUSE_STEPS,
};
pub use overrides::{apply, parse_set, parse_value, rig_with_overrides, OverrideError};
pub use reduction::{ModalBasis, ReducedSystem, ReductionError};
pub use rig::{
    toml_error_text, AmbForceModel, AmbPlane, BackupBearing, BrakeSpec, ContactLawSpec, Disk, Drag,
    Drive, HarmonicSpec, LinearBearing, Material, MaterialDamping, MeshSpec, PidController,
    RaceDragSpec, Rig, RigError, SensorPlane, ShaftSection, UnbalancePlane,
};
pub use sensitivity::{
    log_frequencies, IsoZone, SensitivityError, SensitivityPeak, SensitivityResponse,
    ISO_14839_ZONE_LIMITS,
};
pub use sensor::{Adc, SensorClock, SensorModel, SensorNoise};
pub use summary::RigSummary;
pub use surface::{Harmonic, Surface};
pub use unbalance::{unbalance_response, Orbit, ResponseError, SteadyState, UnbalanceLoad};
