//! A backup bearing: inner race (with the balls, one effective inertia),
//! the contact between the rotor's contact surface and the race bore, and
//! the friction there.
//!
//! Geometry at the bearing's plane, in the fixed `x`-`y` frame
//! (counter-clockwise angles, spin positive about `+z`):
//!
//! * `d = p_rotor - p_stator`, eccentricity `|d|`, normal `n = d/|d|` (from
//!   the race centre to the rotor centre), tangent `t = z x n`;
//! * the contact point is on the race bore at `p_stator + R_ir n`; its angle
//!   in the rotor's frame is `psi = atan2(n) - phi_rotor`;
//! * penetration `delta = |d| - c + dr(psi)`, with `c` the radial clearance
//!   and `dr` the contact surface's deviation from round
//!   ([`crate::surface`]); its rate `delta_dot = n.(v_rotor - v_stator) +
//!   dr'(psi) * (theta_dot - omega_rotor)`;
//! * slip of the rotor surface over the race at the contact point:
//!   `v_slip = t.(v_rotor - v_stator) + omega_rotor R_r - omega_race R_ir`,
//!   with `R_ir = R_r + c` the bore radius.
//!
//! Forces (normal `N >= 0` from [`crate::contact`], friction coefficient
//! `mu(v_slip)` from [`crate::friction`]):
//!
//! * on the rotor: `F = -N n - mu N t`, torque `-mu N R_r`;
//! * on the race/stator: `+N n + mu N t`, torque on the race `+mu N R_ir`.
//!
//! Power balance: the forces and torques together do work at the rate
//! `-N delta_dot - mu N v_slip` (for a round surface): elastic storage in the
//! contact law plus friction dissipation, never a gain (`mu(v) v >= 0`).
//! Tested below.
//!
//! The force evaluation is pure (no state changes), as an ODE solver needs;
//! the impact velocity that the hysteretic laws use is held in
//! [`crate::contact::ContactState`], updated after accepted steps.

use crate::contact::NormalForceLaw;
use crate::friction::Friction;
use crate::surface::Surface;

/// Inner race plus balls as one rotating inertia, with bearing drag
/// `T_drag = c_v omega + T_c tanh(omega / omega_reg)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerRace {
    /// Polar moment of inertia of inner race plus (a share of) the balls and
    /// cage, kg*m^2.
    pub inertia: f64,
    /// Viscous drag coefficient, N*m*s.
    pub drag_viscous: f64,
    /// Constant (Coulomb) drag torque, N*m.
    pub drag_constant: f64,
    /// Speed scale of the constant drag's regularisation, rad/s.
    pub drag_speed_scale: f64,
}

impl InnerRace {
    /// Drag torque opposing the race's spin at `omega` (rad/s), N*m.
    #[inline]
    pub fn drag_torque(&self, omega: f64) -> f64 {
        self.drag_viscous * omega + self.drag_constant * (omega / self.drag_speed_scale).tanh()
    }
}

/// The physics of one backup bearing's contact.
#[derive(Debug, Clone, PartialEq)]
pub struct BackupContact {
    /// Radial clearance `c`, m.
    pub clearance: f64,
    /// Rotor contact-surface radius `R_r`, m.
    pub rotor_radius: f64,
    pub contact_surface: Surface,
    pub law: NormalForceLaw,
    pub friction: Friction,
}

/// The motion at the bearing's plane that the contact forces depend on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactKinematics {
    /// Rotor centre position and velocity, m and m/s.
    pub rotor: [f64; 2],
    pub rotor_velocity: [f64; 2],
    /// Bearing (outer race, housing) centre position and velocity.
    pub stator: [f64; 2],
    pub stator_velocity: [f64; 2],
    /// Rotor angle (rad) and spin speed (rad/s).
    pub rotor_angle: f64,
    pub rotor_speed: f64,
    /// Inner-race spin speed, rad/s.
    pub race_speed: f64,
}

/// Contact forces and what they came from.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForces {
    /// Force on the rotor at the plane, N.
    pub on_rotor: [f64; 2],
    /// Torque on the rotor about its axis, N*m.
    pub torque_on_rotor: f64,
    /// Force on the stator (outer race, housing), N.
    pub on_stator: [f64; 2],
    /// Friction torque on the inner race, N*m (drag not included).
    pub torque_on_race: f64,
    /// Normal force, N (>= 0).
    pub normal: f64,
    /// Penetration (m, < 0: the gap) and its rate (m/s).
    pub penetration: f64,
    pub penetration_rate: f64,
    /// Slip velocity of rotor surface over race, m/s.
    pub slip: f64,
}

impl BackupContact {
    /// Bore radius of the inner race, `R_r + c`.
    pub fn race_radius(&self) -> f64 {
        self.rotor_radius + self.clearance
    }

    /// Forces for the motion `k`, with the impact velocity of the current
    /// contact (for hysteretic laws). Pure.
    pub fn forces(&self, k: &ContactKinematics, impact_velocity: f64) -> ContactForces {
        let d = [k.rotor[0] - k.stator[0], k.rotor[1] - k.stator[1]];
        let dv = [
            k.rotor_velocity[0] - k.stator_velocity[0],
            k.rotor_velocity[1] - k.stator_velocity[1],
        ];
        let e = (d[0] * d[0] + d[1] * d[1]).sqrt();
        // Far from contact (and at the exact centre, where n is undefined):
        // only the gap is of interest.
        let max_dr = self.contact_surface.max_deviation();
        if e + max_dr <= self.clearance || e == 0.0 {
            return ContactForces {
                penetration: e + max_dr.min(0.0) - self.clearance,
                ..ContactForces::default()
            };
        }
        let n = [d[0] / e, d[1] / e];
        let t = [-n[1], n[0]];
        // The contact point's angle in the rotor frame matters only for a
        // surface that is not round (and atan2 is costly per evaluation).
        let (dr, dr_slope, theta_dot) = if self.contact_surface.is_round() {
            (0.0, 0.0, 0.0)
        } else {
            let theta = n[1].atan2(n[0]);
            let psi = theta - k.rotor_angle;
            (
                self.contact_surface.deviation(psi),
                self.contact_surface.slope(psi),
                (t[0] * dv[0] + t[1] * dv[1]) / e,
            )
        };
        let delta = e - self.clearance + dr;
        let delta_dot = n[0] * dv[0] + n[1] * dv[1] + dr_slope * (theta_dot - k.rotor_speed);
        let r_rotor = self.rotor_radius + dr;
        let slip = t[0] * dv[0] + t[1] * dv[1] + k.rotor_speed * r_rotor
            - k.race_speed * self.race_radius();
        let normal = self.law.force(delta, delta_dot, impact_velocity);
        let mu = if normal > 0.0 {
            self.friction.coefficient(slip)
        } else {
            0.0
        };
        let ft = mu * normal;
        let on_rotor = [-normal * n[0] - ft * t[0], -normal * n[1] - ft * t[1]];
        ContactForces {
            on_rotor,
            torque_on_rotor: -ft * r_rotor,
            on_stator: [-on_rotor[0], -on_rotor[1]],
            torque_on_race: ft * self.race_radius(),
            normal,
            penetration: delta,
            penetration_rate: delta_dot,
            slip,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::NormalForceLaw;
    use crate::surface::Harmonic;

    fn bearing(mu: f64) -> BackupContact {
        BackupContact {
            clearance: 250e-6,
            rotor_radius: 15e-3,
            contact_surface: Surface::round(),
            law: NormalForceLaw::Hertz { stiffness: 5e9 },
            friction: Friction::coulomb(mu),
        }
    }

    #[test]
    fn no_force_in_the_gap_and_never_pulling() {
        let b = bearing(0.2);
        let mut k = ContactKinematics {
            rotor: [100e-6, 0.0],
            rotor_speed: 500.0,
            ..Default::default()
        };
        let f = b.forces(&k, 0.1);
        assert_eq!(f.normal, 0.0);
        assert!((f.penetration + 150e-6).abs() < 1e-15);
        k.rotor = [0.0, -251e-6];
        k.rotor_velocity = [0.0, 0.05]; // separating fast: damping would pull
        let hc = BackupContact {
            law: NormalForceLaw::HuntCrossley {
                stiffness: 5e9,
                exponent: 1.5,
                restitution: 0.1,
            },
            ..b
        };
        let f = hc.forces(&k, 0.01);
        assert_eq!(f.normal, 0.0);
        assert_eq!(f.on_rotor, [0.0, 0.0]);
    }

    #[test]
    fn contact_at_the_bottom_pushes_up_and_brakes_the_spin() {
        let b = bearing(0.2);
        let k = ContactKinematics {
            rotor: [0.0, -260e-6],
            rotor_speed: 500.0,
            ..Default::default()
        };
        let f = b.forces(&k, 0.1);
        let n = 5e9 * (10e-6f64).powf(1.5);
        assert!((f.normal - n).abs() < 1e-9 * n);
        assert!((f.on_rotor[1] - n).abs() < 1e-9 * n, "pushes up");
        // Rotor surface at the bottom moves towards +x (CCW spin): friction
        // on the rotor points to -x, the race is driven CCW.
        assert!(f.slip > 0.0);
        assert!((f.on_rotor[0] + 0.2 * n).abs() < 1e-6 * n);
        assert!((f.torque_on_rotor + 0.2 * n * 15e-3).abs() < 1e-9);
        assert!((f.torque_on_race - 0.2 * n * (15e-3 + 250e-6)).abs() < 1e-9);
        assert_eq!(f.on_stator, [-f.on_rotor[0], -f.on_rotor[1]]);
    }

    /// The interaction does work at `-N delta_dot - mu N v_slip`, whatever the
    /// motion: momentum and angular momentum are exchanged, energy only
    /// stored in the contact or dissipated by friction.
    #[test]
    fn power_balance() {
        let b = BackupContact {
            law: NormalForceLaw::LankaraniNikravesh {
                stiffness: 5e9,
                exponent: 1.5,
                restitution: 0.7,
            },
            ..bearing(0.25)
        };
        let mut seed = 11u64;
        let mut r = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..1000 {
            let a = r() * 7.0;
            let e = 250e-6 + 20e-6 * (r() + 0.5);
            let k = ContactKinematics {
                rotor: [e * a.cos() + 1e-5 * r(), e * a.sin() + 1e-5 * r()],
                rotor_velocity: [0.1 * r(), 0.1 * r()],
                stator: [1e-5 * r(), 1e-5 * r()],
                stator_velocity: [0.02 * r(), 0.02 * r()],
                rotor_angle: r() * 6.0,
                rotor_speed: 1000.0 * r(),
                race_speed: 1000.0 * r(),
            };
            let f = b.forces(&k, 0.05);
            let power = f.on_rotor[0] * k.rotor_velocity[0]
                + f.on_rotor[1] * k.rotor_velocity[1]
                + f.on_stator[0] * k.stator_velocity[0]
                + f.on_stator[1] * k.stator_velocity[1]
                + f.torque_on_rotor * k.rotor_speed
                + f.torque_on_race * k.race_speed;
            let mu = b.friction.coefficient(f.slip);
            let expected = -f.normal * f.penetration_rate - mu * f.normal * f.slip;
            assert!(
                (power - expected).abs() <= 1e-9 * (1.0 + expected.abs()),
                "{power} vs {expected}"
            );
            assert!(mu * f.slip >= 0.0, "friction never feeds energy in");
        }
    }

    #[test]
    fn an_out_of_round_contact_surface_eats_into_the_clearance() {
        let mut b = bearing(0.0);
        b.contact_surface = Surface {
            harmonics: vec![Harmonic {
                order: 2,
                amplitude: 5e-6,
                phase: 0.0,
            }],
        };
        // At psi = 0 the radius is 5 um larger: contact 5 um earlier.
        let k = ContactKinematics {
            rotor: [248e-6, 0.0],
            ..Default::default()
        };
        let f = b.forces(&k, 0.1);
        assert!((f.penetration - 3e-6).abs() < 1e-15, "{}", f.penetration);
        assert!(f.normal > 0.0);
        // Turn the rotor a quarter: the surface is 5 um smaller there.
        let k = ContactKinematics {
            rotor_angle: std::f64::consts::FRAC_PI_2,
            ..k
        };
        assert!((b.forces(&k, 0.1).penetration + 7e-6).abs() < 1e-15);
    }

    /// Inner-race spin-up under a constant normal load: while it slips the
    /// race accelerates at `mu N R_ir / J`; slip ends when the race surface
    /// runs with the rotor surface (`omega_race R_ir = omega_rotor R_r`).
    #[test]
    fn race_spin_up_follows_mu_n_r_over_j() {
        let b = bearing(0.2);
        let race = InnerRace {
            inertia: 2e-5,
            drag_viscous: 0.0,
            drag_constant: 0.0,
            drag_speed_scale: 1.0,
        };
        let n = 50.0;
        let omega_rotor = 500.0;
        let rate = 0.2 * n * b.race_radius() / race.inertia;
        // dt well inside RK4's limit for the stick zone's stiffness
        // mu N R_ir^2 / (v_reg J) ~ 1.2e5 1/s (the stiffness issue 4 warns of).
        let (mut w, dt) = (0.0f64, 2e-6);
        let mut t = 0.0;
        let slip_of = |w: f64| omega_rotor * b.rotor_radius - w * b.race_radius();
        let mut checked = false;
        while t < 0.1 {
            let torque = |w: f64| {
                b.friction.coefficient(slip_of(w)) * n * b.race_radius() - race.drag_torque(w)
            };
            // RK4 on J w' = T(w).
            let k1 = torque(w) / race.inertia;
            let k2 = torque(w + 0.5 * dt * k1) / race.inertia;
            let k3 = torque(w + 0.5 * dt * k2) / race.inertia;
            let k4 = torque(w + dt * k3) / race.inertia;
            w += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            t += dt;
            if !checked && slip_of(w) < 0.5 * omega_rotor * b.rotor_radius {
                // Half-way: still sliding, speed on the ramp.
                assert!((w / (rate * t) - 1.0).abs() < 0.005, "{w} vs {}", rate * t);
                checked = true;
            }
        }
        assert!(checked);
        let rolling = omega_rotor * b.rotor_radius / b.race_radius();
        assert!(
            (w - rolling).abs() < 1e-2 * rolling / 100.0 + 2e-3 / b.race_radius(),
            "{w} vs {rolling}"
        );
    }

    /// With viscous drag alone the race coasts down as `exp(-c t / J)`.
    #[test]
    fn race_coast_down_is_exponential() {
        let race = InnerRace {
            inertia: 2e-5,
            drag_viscous: 4e-6,
            drag_constant: 0.0,
            drag_speed_scale: 1.0,
        };
        let (mut w, dt) = (600.0f64, 1e-4);
        for _ in 0..20_000 {
            let f = |w: f64| -race.drag_torque(w) / race.inertia;
            let k1 = f(w);
            let k2 = f(w + 0.5 * dt * k1);
            let k3 = f(w + 0.5 * dt * k2);
            let k4 = f(w + dt * k3);
            w += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        let want = 600.0 * (-4e-6 * 2.0 / 2e-5f64).exp();
        assert!((w / want - 1.0).abs() < 1e-9, "{w} vs {want}");
    }
}
