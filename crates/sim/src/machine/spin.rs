//! The spin of the rotor: the torques of the drive, the aerodynamic drag and
//! the brake. With the contacts' torque `T_c` (`rhs.rs`) the spin obeys
//! ```text
//! I_p w' = T_drive - T_drag(w) + T_c + T_brake
//! ```
//! (`I_p` the rotor's polar moment of inertia, `w` its speed).

use super::Machine;

impl Machine {
    /// The aerodynamic drag torque against the spin at `w`,
    /// `T_drag = c1 w + c2 w |w|`, N*m ([`crate::Drag`]).
    pub(super) fn drag_torque(&self, w: f64) -> f64 {
        self.drag.c1_n_m_s * w + self.drag.c2_n_m_s2 * w * w.abs()
    }

    /// The drive's torque at speed `w` with the speed loop's integral state
    /// `x_w`, and that state's derivative: the PI loop
    /// `T = clamp(kp (w_set - w) + x_w, -T_max, T_max)`,
    /// `x_w' = ki (w_set - w)` except while the torque is at its limit in
    /// the direction the error pushes (anti-windup: the integral holds); both
    /// zero once the drive is off ([`crate::Drive`]).
    pub(super) fn drive_torque(&self, w: f64, x_w: f64) -> (f64, f64) {
        if !self.drive_on {
            return (0.0, 0.0);
        }
        let ew = self.speed_set - w;
        let u = self.drive.speed_kp_n_m_s * ew + x_w;
        let tmax = self.drive.torque_limit_n_m;
        let winding = (u > tmax && ew > 0.0) || (u < -tmax && ew < 0.0);
        (
            u.clamp(-tmax, tmax),
            if winding {
                0.0
            } else {
                self.drive.speed_ki_n_m * ew
            },
        )
    }

    /// The brake's torque on the rotor at `t` and speed `w`, N*m (zero
    /// while the brake is not applied; [`crate::Brake`]).
    pub(super) fn brake_torque(&self, t: f64, w: f64) -> f64 {
        if self.brake_on {
            self.brake.torque_on_rotor(t, w)
        } else {
            0.0
        }
    }
}
