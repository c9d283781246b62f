//! The dropped rotor carried by its backup bearings, linearised: its
//! critical speeds after a drop.
//!
//! With the AMBs off and the rotor in contact at every backup bearing
//! (resting on the races, or whirling round the clearance with the contact
//! force turning with it), each bearing holds the rotor through the contact
//! in series with the housing's support. Linearised at the contact load `N`
//! of each bearing, the contact is a spring of its law's tangent stiffness
//! `k_c` ([`NormalForceLaw::tangent_stiffness_at_load`]: a Hertz contact
//! `1.5 k^(2/3) N^(1/3)`), and the bearing a spring
//! ```text
//! k = k_c k_s / (k_c + k_s)
//! ```
//! per axis (`k_s` the support stiffness), with the housing's mass left out
//! (it adds a mode of the housing between the two springs, at
//! `sqrt((k_c + k_s) / m_h)`, far above the rotor's). The support's dashpot
//! `c_s` in series with the contact spring acts, to first order in `c_s
//! omega / k_c`, as `c_s (k_c / (k_c + k_s))^2` on the rotor.
//!
//! The rotor's modes on these springs ([`crate::ClosedLoop`] with no AMB
//! loops) are those of the dropped machine. An unbalance can hold the rotor
//! in a synchronous forward whirl round the clearance only below the first
//! forward critical speed on the backup bearings (above it, the steady
//! whirl would need the mass eccentricity to exceed the clearance); a drop
//! above it whirls, if at all, at the mode's own frequency.
//!
//! The default contact load is each bearing's share of the rotor's weight
//! (the rotor at rest on its races, by the lever rule on two bearings); a
//! whirl loads the contact more (the unbalance force and the centripetal
//! force of the whirl), which stiffens a Hertz contact as `N^(1/3)`, so
//! [`backup_planes`] takes a load for each bearing as an option.
//!
//! Held all round ([`ContactHold::AllRound`]), the contact acts in every
//! direction, as it does on a rotor that whirls round the clearance with
//! the contact force turning with it. A rotor resting at the bottom of its
//! clearance ([`ContactHold::Resting`]) is held that way only along
//! gravity; across it, its centre moves on the clearance circle of radius
//! `c`, and the contact force `N` leans by the angle `u / c` of a sideways
//! displacement `u`, a restoring force `N u / c`: the pendulum spring
//! ```text
//! k_g = N / c
//! ```
//! (frictionless; a rigid rotor on it swings at `sqrt(g / c)`), again in
//! series with the support across gravity. Whether a mode of the resting
//! rotor grows (rotating internal damping feeding a forward whirl, say)
//! is a question for this linearisation, not for the one held all round,
//! whose lateral stiffness a resting rotor does not have.

use crate::assembly::{LinearSystem, ModelError, RotorModel};
use crate::closed_loop::ClosedLoop;
use crate::modal::{DampedOptions, ModalError, Whirl};
use crate::rig::Rig;
use crate::summary::RigSummary;

/// Why the rotor cannot be put on its backup bearings.
#[derive(Debug, thiserror::Error)]
pub enum BackupSupportError {
    /// The rig or its model is bad.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The rig has no backup bearings.
    #[error("the rig has no backup bearings to carry the rotor")]
    NoBackupBearings,
    /// A given contact load is not a positive number.
    #[error("contact load {0} N: must be a finite number > 0")]
    BadLoad(f64),
    /// The static load cannot be found: give one.
    #[error("{0}; give the contact load")]
    NoStaticLoad(String),
    /// Resting needs lateral gravity along the x or the y axis.
    #[error("a rotor resting in its backup bearings needs lateral gravity along x or y, got gravity_m_s2 = {0:?}")]
    NoRestingAxis([f64; 3]),
}

/// How the linearised contact holds the rotor (see the module's page).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ContactHold {
    /// In every direction: a rotor whirling round the clearance.
    #[default]
    AllRound,
    /// Along gravity only, with the pendulum spring `N / c` across it: a
    /// rotor resting at the bottom of its clearance.
    Resting,
}

/// One backup bearing as a linear support of the dropped rotor.
#[derive(Debug, Clone, PartialEq)]
pub struct BackupPlane {
    /// The bearing's name.
    pub name: String,
    /// Axial position, m.
    pub z_m: f64,
    /// Contact load the contact is linearised at, N.
    pub load_n: f64,
    /// Tangent stiffness of the contact at that load, N/m.
    pub contact_stiffness_n_m: f64,
    /// Support stiffness `[x, y]`, N/m.
    pub support_stiffness_n_m: [f64; 2],
    /// Contact and support in series `[x, y]`, N/m.
    pub stiffness_n_m: [f64; 2],
    /// The support's damping as seen through the contact `[x, y]`, N*s/m.
    pub damping_n_s_m: [f64; 2],
    /// How the contact holds the rotor.
    pub hold: ContactHold,
}

/// The rig's backup bearings as linear supports held all round
/// ([`ContactHold::AllRound`]), each linearised at `load_n` (N), or, when
/// `None`, at its share of the rotor's weight on two bearings by the lever
/// rule (all of it on one); more than two bearings, no gravity or a centre
/// of gravity outside the bearings need a load.
pub fn backup_planes(
    rig: &Rig,
    load_n: Option<f64>,
) -> Result<Vec<BackupPlane>, BackupSupportError> {
    backup_planes_held(rig, load_n, ContactHold::AllRound)
}

/// The rig's backup bearings as linear supports held as `hold` says: for
/// [`ContactHold::Resting`], the planes of [`backup_planes`] with the axis
/// across gravity on the pendulum spring `N / c` (the bearing's radial
/// clearance `c`) in series with the support, and the support's damping
/// seen through that spring, `c_s (k_g / (k_g + k_s))^2`.
pub fn backup_planes_held(
    rig: &Rig,
    load_n: Option<f64>,
    hold: ContactHold,
) -> Result<Vec<BackupPlane>, BackupSupportError> {
    let across = match hold {
        ContactHold::AllRound => None,
        ContactHold::Resting => {
            let g = rig.gravity_m_s2;
            match (g[0] != 0.0, g[1] != 0.0) {
                (false, true) => Some(0),
                (true, false) => Some(1),
                _ => return Err(BackupSupportError::NoRestingAxis(g)),
            }
        }
    };
    let bbs = &rig.backup_bearings;
    if bbs.is_empty() {
        return Err(BackupSupportError::NoBackupBearings);
    }
    let loads: Vec<f64> = match load_n {
        Some(n) if n.is_finite() && n > 0.0 => vec![n; bbs.len()],
        Some(n) => return Err(BackupSupportError::BadLoad(n)),
        None => static_loads(rig)?,
    };
    Ok(bbs
        .iter()
        .zip(loads)
        .map(|(b, load_n)| {
            let k_c = b.contact.law().tangent_stiffness_at_load(load_n);
            let k_g = load_n / b.radial_clearance_m;
            let k_s = b.support_stiffness();
            let c_s = b.support_damping();
            // The contact's own spring on each axis: the pendulum across
            // gravity when resting.
            let spring = |axis: usize| if across == Some(axis) { k_g } else { k_c };
            let series = |axis: usize| {
                let k = spring(axis);
                k * k_s[axis] / (k + k_s[axis])
            };
            let through = |axis: usize| {
                let k = spring(axis);
                c_s[axis] * (k / (k + k_s[axis])).powi(2)
            };
            BackupPlane {
                name: b.name.clone(),
                z_m: b.z_m,
                load_n,
                contact_stiffness_n_m: k_c,
                support_stiffness_n_m: k_s,
                stiffness_n_m: [series(0), series(1)],
                damping_n_s_m: [through(0), through(1)],
                hold,
            }
        })
        .collect())
}

/// Each backup bearing's share of the rotor's weight (see [`backup_planes`]).
fn static_loads(rig: &Rig) -> Result<Vec<f64>, BackupSupportError> {
    let s = RigSummary::of(rig)?;
    let g = rig.gravity_m_s2;
    let weight = s.total_mass_kg * (g[0] * g[0] + g[1] * g[1]).sqrt();
    if weight.is_nan() || weight <= 0.0 {
        return Err(BackupSupportError::NoStaticLoad(
            "no lateral gravity: the rotor puts no static load on its backup bearings".into(),
        ));
    }
    match rig.backup_bearings.as_slice() {
        [_] => Ok(vec![weight]),
        [a, b] => {
            let span = b.z_m - a.z_m;
            let share_a = (b.z_m - s.centre_of_gravity_z_m) / span;
            if !(share_a > 0.0 && share_a < 1.0) {
                return Err(BackupSupportError::NoStaticLoad(format!(
                    "the centre of gravity (z = {} m) is not between the backup bearings {} and {}",
                    s.centre_of_gravity_z_m, a.name, b.name
                )));
            }
            Ok(vec![weight * share_a, weight * (1.0 - share_a)])
        }
        more => Err(BackupSupportError::NoStaticLoad(format!(
            "{} backup bearings carry the rotor statically indeterminately",
            more.len()
        ))),
    }
}

impl RotorModel {
    /// The rotor on its backup bearings as linear supports (`planes` from
    /// [`backup_planes`]), with the rig's own linear bearings.
    pub fn on_backup_bearings(
        &self,
        rig: &Rig,
        planes: &[BackupPlane],
    ) -> Result<LinearSystem, ModelError> {
        let mut system = self.on_rig_bearings(rig)?;
        for p in planes {
            let node = self.node_at(p.z_m)?;
            system.add_support(
                node,
                p.stiffness_n_m[0],
                p.stiffness_n_m[1],
                p.damping_n_s_m[0],
                p.damping_n_s_m[1],
            )?;
        }
        Ok(system)
    }
}

impl ClosedLoop {
    /// The rotor on its backup bearings: a [`ClosedLoop`] without AMB loops,
    /// for [`ClosedLoop::modes`].
    pub fn on_backup_bearings(
        rig: &Rig,
        model: &RotorModel,
        planes: &[BackupPlane],
    ) -> Result<ClosedLoop, ModelError> {
        Ok(ClosedLoop {
            system: model.on_backup_bearings(rig, planes)?,
            loops: Vec::new(),
        })
    }

    /// The forward critical speeds up to `max_frequency_hz`, rad/s,
    /// ascending: the spins `Omega` at which a forward mode's frequency is
    /// the spin's, `2 pi f_j(Omega) = Omega` for the `j`-th forward mode,
    /// found by the fixed point `Omega <- 2 pi f_j(Omega)` from
    /// `f_j` at a slow spin (it converges while the mode's frequency rises slower than
    /// the spin, `2 pi df/dOmega < 1`, as for every mode of a rotor whose
    /// polar inertia is below its diametral one; a mode for which it does not
    /// converge in 100 steps has no critical speed listed).
    pub fn forward_critical_speeds(&self, max_frequency_hz: f64) -> Result<Vec<f64>, ModalError> {
        let options = DampedOptions {
            max_frequency_hz: Some(max_frequency_hz),
            ..Default::default()
        };
        let forward = |spin: f64| -> Result<Vec<f64>, ModalError> {
            Ok(self
                .modes(spin, &options)?
                .modes
                .iter()
                .filter(|m| m.whirl == Whirl::Forward)
                .map(|m| m.frequency_hz)
                .collect())
        };
        // Spinning (10 rad/s), the forward and backward modes of each pair
        // separate and tell their whirl apart.
        let start = forward(10.0)?;
        let mut speeds = Vec::new();
        for (j, &f0) in start.iter().enumerate() {
            let mut spin = std::f64::consts::TAU * f0;
            for _ in 0..100 {
                let Some(&f) = forward(spin)?.get(j) else {
                    break;
                };
                let next = std::f64::consts::TAU * f;
                let converged = (next - spin).abs() <= 1e-9 * next;
                spin = next;
                if converged {
                    if spin <= std::f64::consts::TAU * max_frequency_hz {
                        speeds.push(spin);
                    }
                    break;
                }
            }
        }
        speeds.sort_by(f64::total_cmp);
        Ok(speeds)
    }
}
