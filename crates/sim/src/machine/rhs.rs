//! The right-hand side `y' = f(t, y)` of the machine (see the module docs of
//! [`crate::Machine`]): the modal rotor, AMB loops, spin, drive and drag, and
//! the backup-bearing contacts (the spin's torques: `spin.rs`).

use crate::amb::AmbAxis;
use crate::bearing::{ContactForces, ContactKinematics};
use crate::ode::LowRank;
use crate::ode::OdeSystem;

use super::{dot, Machine};

impl Machine {
    /// Bias factor `b(t)` of the AMB coils (1 while on).
    pub(super) fn bias_factor(&self, t: f64, axis: &AmbAxis) -> f64 {
        if self.amb_on {
            1.0
        } else if axis.decay_s > 0.0 {
            (-(t - self.amb_off) / axis.decay_s).exp()
        } else {
            0.0
        }
    }

    /// Entry `(i, j)` of the reduced circulatory matrix `N_r`.
    pub(super) fn circulatory_entry(&self, i: usize, j: usize) -> f64 {
        self.circulatory
            .as_ref()
            .map_or(0.0, |n| n[i * self.layout.modes + j])
    }
}

impl OdeSystem for Machine {
    fn dim(&self) -> usize {
        self.layout.dim()
    }

    /// The backup-bearing contacts' Jacobian (`stiff`).
    fn stiff_jacobian(&mut self, _t: f64, y: &[f64], out: &mut LowRank) -> bool {
        self.contact_jacobian(y, out);
        true
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let l = self.layout;
        let r = l.modes;
        let (eta, eta_dot) = (&y[..r], &y[r..2 * r]);
        // Switched off with the coils de-energised (no bias, no current:
        // the drop), the AMBs exert no force and read no sensor.
        let coils_live = self.amb_on
            || self.ambs.iter().enumerate().any(|(k, amb)| {
                amb.axis.decay_s > 0.0
                    || y[l.amb_current(k, 0)] != 0.0
                    || y[l.amb_current(k, 1)] != 0.0
            });
        // Only the points the forces need (the backup planes first, then
        // sensors and actuators).
        let points = if coils_live {
            self.rhs_points.clone()
        } else {
            0..self.backups.len()
        };
        for k in 2 * points.start..2 * points.end {
            self.disp[k] = dot(&self.rows[k * r..(k + 1) * r], eta);
        }
        // Backup-bearing contacts: forces on the rotor (projected like the
        // AMB forces), the housings on their supports, the inner races.
        self.force.copy_from_slice(&self.gravity);
        let mut contact_torque = 0.0;
        for b in 0..self.backups.len() {
            let p = self.backups[b].point;
            let rotor = [self.disp[2 * p], self.disp[2 * p + 1]];
            // Far from contact (the usual, levitated case) only the housing
            // and the race move: no kinematics, no contact law.
            let (h0, hv0) = (l.housing(b), l.housing_velocity(b));
            let bb = &self.backups[b];
            let (k, f) = if self.clear_of_bearing(b, y, rotor) {
                let mut k = ContactKinematics {
                    rotor,
                    stator: [y[h0], y[h0 + 1]],
                    stator_velocity: [y[hv0], y[hv0 + 1]],
                    ..ContactKinematics::default()
                };
                if bb.housing_mass == 0.0 {
                    let (ks, cs) = (bb.support_stiffness, bb.support_damping);
                    k.stator_velocity = [-ks[0] * y[h0] / cs[0], -ks[1] * y[h0 + 1] / cs[1]];
                }
                (k, ContactForces::default())
            } else {
                let k = self.backup_kinematics(b, y, rotor);
                let f = self.backup_forces_of(b, &k);
                (k, f)
            };
            let bb = &self.backups[b];
            let (h, hv, ir) = (l.housing(b), l.housing_velocity(b), l.race_speed(b));
            for axis in 0..2 {
                if bb.housing_mass > 0.0 {
                    dy[h + axis] = y[hv + axis];
                    dy[hv + axis] = (f.on_stator[axis]
                        - bb.support_stiffness[axis] * y[h + axis]
                        - bb.support_damping[axis] * y[hv + axis])
                        / bb.housing_mass;
                } else {
                    // Massless: the velocity that balances the support
                    // (the vx, vy states stay at zero, unused).
                    dy[h + axis] = k.stator_velocity[axis];
                    dy[hv + axis] = 0.0;
                }
            }
            dy[ir] = (f.torque_on_race - bb.race.drag_torque(y[ir], f.normal)) / bb.race.inertia;
            contact_torque += f.torque_on_rotor;
            if f.normal > 0.0 {
                let (rx, ry) = (
                    &self.rows[2 * p * r..(2 * p + 1) * r],
                    &self.rows[(2 * p + 1) * r..(2 * p + 2) * r],
                );
                for j in 0..r {
                    self.force[j] += f.on_rotor[0] * rx[j] + f.on_rotor[1] * ry[j];
                }
            }
        }
        // Spin.
        let w = y[l.spin()];
        let phi = y[l.angle()];
        let (torque, dxw) = self.drive_torque(w, y[l.drive_integral()]);
        let brake = self.brake_torque(t, w);
        let dw = (torque - self.drag_torque(w) + contact_torque + brake) / self.polar_inertia;
        dy[l.spin()] = dw;
        dy[l.angle()] = w;
        dy[l.drive_integral()] = dxw;

        // Forces in modal coordinates (gravity and contacts are in).
        let amb_on = self.amb_on;
        // What the sensors add to the displacement: the held noise and
        // quantisation error, and the sensing surfaces' runout.
        let offsets = amb_on && (self.sensors.runout || self.sensors.held());
        if offsets {
            for s in 0..self.held.len() / 2 {
                let r = self.sensors.runout_at(s, phi);
                for (axis, r) in r.iter().enumerate() {
                    self.sensor_offset[2 * s + axis] = self.held[2 * s + axis] + r;
                }
            }
        }
        for k in 0..self.ambs.len() {
            let amb = &self.ambs[k];
            let axis_p = amb.axis;
            let b = self.bias_factor(t, &axis_p);
            for axis in 0..2 {
                let (iz, id, ii) = (
                    l.amb_integral(k, axis),
                    l.amb_filter(k, axis),
                    l.amb_current(k, axis),
                );
                let current = y[ii];
                if amb_on {
                    let mut e = self.disp[2 * amb.sensor_point + axis] - amb.setpoint[axis];
                    if offsets {
                        e += self.sensor_offset[2 * amb.sensor + axis];
                    }
                    let u = axis_p.command(e, y[iz], y[id]);
                    let lim = axis_p.pid.current_limit_a;
                    let winding = (u > lim && e < 0.0) || (u < -lim && e > 0.0);
                    dy[iz] = if winding { 0.0 } else { e };
                    dy[id] = axis_p.pid.derivative_filter_pole_rad_s * (e - y[id]);
                    dy[ii] = axis_p.amplifier_pole_rad_s * (u.clamp(-lim, lim) - current);
                } else {
                    dy[iz] = 0.0;
                    dy[id] = 0.0;
                    dy[ii] = if axis_p.decay_s > 0.0 {
                        -current / axis_p.decay_s
                    } else {
                        0.0
                    };
                }
                if !coils_live {
                    continue;
                }
                let f = axis_p.force(self.disp[2 * amb.amb_point + axis], current, b);
                let row =
                    &self.rows[(2 * amb.amb_point + axis) * r..(2 * amb.amb_point + axis + 1) * r];
                for (fo, ph) in self.force.iter_mut().zip(row) {
                    *fo += f * ph;
                }
            }
        }
        let (sin_phi, cos_phi) = if self.unbalance.is_empty() {
            (0.0, 1.0)
        } else {
            phi.sin_cos()
        };
        for (&(p, u, _), &(sb, cb)) in self.unbalance.iter().zip(&self.unbalance_trig) {
            // sin/cos of phi + beta from those of phi (one sin_cos per call).
            let (s, c) = (sin_phi * cb + cos_phi * sb, cos_phi * cb - sin_phi * sb);
            let fx = u * (w * w * c + dw * s);
            let fy = u * (w * w * s - dw * c);
            let (rx, ry) = (
                &self.rows[2 * p * r..(2 * p + 1) * r],
                &self.rows[(2 * p + 1) * r..(2 * p + 2) * r],
            );
            for j in 0..r {
                self.force[j] += fx * rx[j] + fy * ry[j];
            }
        }
        // eta'' = f - K eta - C eta' - w G eta'.
        dy[..r].copy_from_slice(eta_dot);
        let acc = &mut dy[r..2 * r];
        acc.copy_from_slice(&self.force);
        self.k.sub_mul(eta, acc);
        self.c.sub_mul(eta_dot, acc);
        for (i, a) in acc.iter_mut().enumerate() {
            *a -= w * dot(&self.g[i * r..(i + 1) * r], eta_dot);
        }
        // Internal damping's circulatory force, -w N_r eta.
        if let Some(n) = &self.circulatory {
            for (i, a) in acc.iter_mut().enumerate() {
                *a -= w * dot(&n[i * r..(i + 1) * r], eta);
            }
        }
    }
}
