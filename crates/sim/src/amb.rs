//! Active magnetic bearing: actuator force laws and the PID controller of
//! one radial axis.
//!
//! # Actuator
//!
//! Each axis of a radial plane is a pair of opposed horseshoe magnets driven
//! differentially about a bias current (Schweitzer & Maslen, *Magnetic
//! Bearings* (2009), ch. 2 and 4). [`BiasLinearisedGains`] gives the
//! linearised gains; [`AmbAxis::force`] evaluates either that linearised law
//! or the full two-magnet force (see there).
//!
//! # Controller
//!
//! The controller of an axis acts on the sensor signal `x_s` (the sensor may
//! sit away from the actuator: non-collocated) and its set-point `x_ref`,
//! with the error `e = x_s - x_ref`:
//! ```text
//! u   = -( kp e + ki z + kd wf (e - d) )    current command, A
//! z'  = e                                    integral state, m*s
//! d'  = wf (e - d)                           derivative filter state, m
//! i_c = clamp(u, -i_max, i_max)              current limit
//! i'  = wa (i_c - i)                         amplifier, first order, wa = 2 pi f_amp
//! ```
//! so that `kd wf (e - d)` is the filtered derivative `kd s wf / (s + wf) e`
//! and the transfer function from `x_s` to the coil control current is
//! `i = -H(s) x_s` with
//! `H(s) = (kp + ki / s + kd s wf / (s + wf)) * wa / (s + wa)`
//! ([`AmbAxis::controller_tf`]). Anti-windup: while the command is
//! saturated the integral does not move further into saturation
//! (conditional integration, Astrom & Hagglund, *Advanced PID Control*
//! (2006), sec. 3.5).
//!
//! # Switch-off
//!
//! At the switch-off time the amplifier stops following the command and
//! every coil current decays as `exp(-(t - t_off) / tau)` (`tau` the rig's
//! `coil_current_decay_s`; 0 = instant): the control current `i` by its own
//! state equation `i' = -i / tau`, the bias current as `b(t) i0` with
//! `b = exp(-(t - t_off) / tau)`. The linearised force about the decaying
//! bias is then `b k_i i + b^2 k_s x` (both gains scale with the bias:
//! `k_i ~ i0`, `k_s ~ i0^2`).

use nalgebra::Complex;

use crate::rig::{AmbForceModel, AmbPlane, PidController};

/// Vacuum permeability `mu0`, H/m.
pub const MU0_H_M: f64 = 4.0e-7 * std::f64::consts::PI;

/// Linearised force of one AMB axis about the bias point,
/// `F = k_i * i + k_s * x` (Schweitzer & Maslen, "Magnetic Bearings" (2009),
/// ch. 2, the differential driving mode of an opposed magnet pair): for two opposed horseshoe magnets, each with two
/// poles of area `A_a` at half-angle `alpha` to the axis, `N` turns, bias
/// current `i0` and nominal air gap `s0`, with `k = mu0 N^2 A_a cos(alpha) / 4`
/// the force of one magnet is `k (i/s)^2`, so
///
/// `k_i = 4 k i0 / s0^2` (current gain, N/A) and
/// `k_s = 4 k i0^2 / s0^3` (negative, destabilising, position stiffness, N/m,
/// given here as its magnitude: the force pushes away from the centre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasLinearisedGains {
    /// Position stiffness magnitude `k_s`, N/m (the force is `+k_s*x`).
    pub position_stiffness_n_m: f64,
    /// Current gain `k_i`, N/A.
    pub current_gain_n_a: f64,
}

impl BiasLinearisedGains {
    /// Gains derived from the magnet geometry alone (ignores the rig's
    /// measured overrides).
    pub fn from_geometry(amb: &AmbPlane) -> Self {
        let k = MU0_H_M
            * amb.turns
            * amb.turns
            * amb.pole_area_m2
            * amb.pole_half_angle_deg.to_radians().cos()
            / 4.0;
        let s0 = amb.air_gap_m;
        let i0 = amb.bias_current_a;
        BiasLinearisedGains {
            position_stiffness_n_m: 4.0 * k * i0 * i0 / (s0 * s0 * s0),
            current_gain_n_a: 4.0 * k * i0 / (s0 * s0),
        }
    }

    /// Gains the simulation uses: measured values from the rig where given,
    /// otherwise derived from the geometry.
    pub fn of(amb: &AmbPlane) -> Self {
        let derived = Self::from_geometry(amb);
        BiasLinearisedGains {
            position_stiffness_n_m: amb
                .position_stiffness_n_m
                .unwrap_or(derived.position_stiffness_n_m),
            current_gain_n_a: amb.current_gain_n_a.unwrap_or(derived.current_gain_n_a),
        }
    }
}

/// One axis of a radial AMB: actuator and controller parameters, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmbAxis {
    /// Linearised gains used by the linearised force law and the linear analysis.
    pub gains: BiasLinearisedGains,
    /// Magnet constant `k = mu0 N^2 A_a cos(alpha) / 4`, N*m^2/A^2: one
    /// magnet pulls with `k (i / s)^2`.
    pub magnet_constant: f64,
    /// Nominal air gap `s0`, m.
    pub air_gap_m: f64,
    /// Bias current `i0`, A.
    pub bias_current_a: f64,
    /// Force law.
    pub force_model: AmbForceModel,
    /// Controller gains.
    pub pid: PidController,
    /// Amplifier pole `wa = 2 pi f_amp`, rad/s.
    pub amplifier_pole_rad_s: f64,
    /// Coil current decay time constant after switch-off, s (0 = instant).
    pub decay_s: f64,
}

/// The smallest magnetic gap the nonlinear law uses, as a fraction of the
/// nominal gap (the rotor touches the backup bearings long before).
pub const MIN_GAP_FRACTION: f64 = 0.01;

impl AmbAxis {
    /// The axis of a rig's AMB plane (both axes of a plane are alike).
    pub fn of(amb: &AmbPlane) -> Self {
        AmbAxis {
            gains: BiasLinearisedGains::of(amb),
            magnet_constant: MU0_H_M
                * amb.turns
                * amb.turns
                * amb.pole_area_m2
                * amb.pole_half_angle_deg.to_radians().cos()
                / 4.0,
            air_gap_m: amb.air_gap_m,
            bias_current_a: amb.bias_current_a,
            force_model: amb.force_model,
            pid: amb.controller,
            amplifier_pole_rad_s: 2.0
                * std::f64::consts::PI
                * amb.controller.amplifier_bandwidth_hz,
            decay_s: amb.coil_current_decay_s,
        }
    }

    /// Actuator force on the rotor along the axis, N, at displacement `x`
    /// (m, at the actuator, towards the first magnet), control current `i`
    /// (A) and bias factor `b` (1 while on, decaying after switch-off).
    ///
    /// - Linearised: `F = b k_i i + b^2 k_s x`.
    /// - Nonlinear: `F = k [ (b i0 + i)^2 / (s0 - x)^2 - (b i0 - i)^2 / (s0 + x)^2 ]`
    ///   (Schweitzer & Maslen 2009, ch. 2: the magnet at `+x` pulls with the
    ///   coil current `b i0 + i` over the gap `s0 - x`, the one at `-x` with
    ///   `b i0 - i` over `s0 + x`), coil currents not below zero (unipolar
    ///   amplifiers) and gaps not below [`MIN_GAP_FRACTION`] `s0`. Its
    ///   derivatives at `x = 0, i = 0, b = 1` are `k_s` and `k_i` of
    ///   [`BiasLinearisedGains::from_geometry`]; measured gain overrides in
    ///   the rig apply to the linearised law only.
    #[inline]
    pub fn force(&self, x: f64, i: f64, b: f64) -> f64 {
        match self.force_model {
            AmbForceModel::Linearised => {
                b * self.gains.current_gain_n_a * i + b * b * self.gains.position_stiffness_n_m * x
            }
            AmbForceModel::Nonlinear => {
                let s0 = self.air_gap_m;
                let min_gap = MIN_GAP_FRACTION * s0;
                let ib = b * self.bias_current_a;
                let ip = (ib + i).max(0.0);
                let im = (ib - i).max(0.0);
                let gp = (s0 - x).max(min_gap);
                let gm = (s0 + x).max(min_gap);
                self.magnet_constant * (ip * ip / (gp * gp) - im * im / (gm * gm))
            }
        }
    }

    /// Controller transfer function `H(s)` from sensor displacement to
    /// control current (`i = -H(s) x_s`), A/m, including the amplifier.
    pub fn controller_tf(&self, s: Complex<f64>) -> Complex<f64> {
        let p = &self.pid;
        let wf = p.derivative_filter_pole_rad_s;
        let wa = self.amplifier_pole_rad_s;
        let integral = if p.ki_a_m_s == 0.0 {
            Complex::new(0.0, 0.0)
        } else {
            p.ki_a_m_s / s
        };
        (p.kp_a_m + integral + p.kd_a_s_m * s * wf / (s + wf)) * wa / (s + wa)
    }

    /// Unsaturated current command `u = -(kp e + ki z + kd wf (e - d))`, A.
    #[inline]
    pub fn command(&self, e: f64, z: f64, d: f64) -> f64 {
        let p = &self.pid;
        -(p.kp_a_m * e + p.ki_a_m_s * z + p.kd_a_s_m * p.derivative_filter_pole_rad_s * (e - d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Rig;

    fn default_axis(model: AmbForceModel) -> AmbAxis {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/rigs/default.toml"
        ))
        .unwrap();
        let rig = Rig::from_toml_str(&text).unwrap();
        AmbAxis {
            force_model: model,
            ..AmbAxis::of(&rig.ambs[0])
        }
    }

    #[test]
    fn nonlinear_force_linearises_to_the_bias_gains() {
        let nl = default_axis(AmbForceModel::Nonlinear);
        let g = BiasLinearisedGains::from_geometry(
            &crate::rig::Rig::from_toml_str(
                &std::fs::read_to_string(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/../../configs/rigs/default.toml"
                ))
                .unwrap(),
            )
            .unwrap()
            .ambs[0],
        );
        let (hx, hi) = (1e-9, 1e-6);
        let ks = (nl.force(hx, 0.0, 1.0) - nl.force(-hx, 0.0, 1.0)) / (2.0 * hx);
        let ki = (nl.force(0.0, hi, 1.0) - nl.force(0.0, -hi, 1.0)) / (2.0 * hi);
        assert!((ks / g.position_stiffness_n_m - 1.0).abs() < 1e-6, "{ks}");
        assert!((ki / g.current_gain_n_a - 1.0).abs() < 1e-6, "{ki}");
        assert_eq!(nl.force(0.0, 0.0, 1.0), 0.0);
        // One magnet alone at full current: k (2 i0 / s0)^2.
        let full = nl.force(0.0, nl.bias_current_a, 1.0);
        let k = nl.magnet_constant;
        assert!((full / (k * (2.0 / nl.air_gap_m).powi(2)) - 1.0).abs() < 1e-12);
        // Coil currents never go negative: beyond i0 the lower magnet is off.
        assert!(nl.force(0.0, 3.0, 1.0) > nl.force(0.0, 2.0, 1.0));
        // Linearised law after switch-off scales with b and b^2.
        let lin = default_axis(AmbForceModel::Linearised);
        let f = lin.force(1e-5, 0.1, 0.5);
        let want =
            0.5 * lin.gains.current_gain_n_a * 0.1 + 0.25 * lin.gains.position_stiffness_n_m * 1e-5;
        assert!((f - want).abs() < 1e-12);
    }

    #[test]
    fn controller_transfer_function_is_pid_with_filter_and_amplifier() {
        let a = default_axis(AmbForceModel::Linearised);
        let p = a.pid;
        // At low frequency the integral dominates; at the derivative
        // filter's corner the derivative has gain kd wf / sqrt(2).
        let w = 1e-3;
        let h = a.controller_tf(Complex::new(0.0, w));
        assert!((h.im * w / -p.ki_a_m_s - 1.0).abs() < 1e-3);
        let h0 = a.controller_tf(Complex::new(0.0, 0.0) + Complex::new(1e-12, 0.0));
        assert!(h0.re > 0.0);
    }
}
