//! Active magnetic bearing: the bias-current linearised actuator gains.
//!
//! Only what the rig needs in this slice (deriving `k_s` and `k_i` from the
//! magnet geometry); the AMB force model and its controller come with the
//! time simulation.

use crate::rig::AmbPlane;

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
