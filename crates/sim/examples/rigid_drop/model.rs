//! An independent reference for the drop: a rigid rotor on the rig's two
//! backup bearings, written from the textbook equations without the
//! simulator's machine, contact or friction code (only the rig's numbers are
//! read, through [`touchdown_sim::Rig`] and [`touchdown_sim::RigSummary`]).
//!
//! State (4 + 1 DOF rotor, per bearing 2 + 1 DOF):
//! centre of mass `x, y`, axis slopes `s_x = dx/dz`, `s_y = dy/dz`, their
//! rates, spin `w`, angle `phi`; per backup bearing housing `x_h, y_h` and
//! rates, inner-race speed `w_r`.
//!
//! Rotor (rigid, small tilt; Friswell et al., *Dynamics of Rotating
//! Machines*, 2010, ch. 3), forces `F_b` at `l_b = z_b - z_g`:
//! ```text
//! m x''     = sum F_x + m g_x + unbalance,   m y'' = sum F_y + m g_y + ...
//! I_d s_x'' = sum l_b F_x - g J_p w s_y'     I_d s_y'' = sum l_b F_y + g J_p w s_x'
//! J_p w'    = sum T_b - c1 w - c2 w |w|
//! ```
//! (`g` = 1 with gyroscopics, 0 without). At bearing `b` the rotor centre is
//! `p = (x + l s_x, y + l s_y)`; `d = p - h`, `e = |d|`, `n = d/e`, `t = z x n`;
//! penetration `delta = e - c`, rate `n.(p' - h')`; slip of the rotor surface
//! over the race at the contact point
//! `v_s = t.(p' - h') + w R_r - w_r (R_r + c)` (rotor surface speed `w R_r`,
//! race surface speed `w_r R_ir`, the line-of-centres' motion);
//! Hunt-Crossley `N = k delta^n (1 + 3/2 (1 - e_r) delta'/v_i)`, `N >= 0`,
//! `v_i` the approach speed when the contact closed (at least 1 mm/s);
//! friction `F_t = -mu tanh(v_s / v_reg) N` along `t` on the rotor, torque
//! `F_t R_r` on the rotor, `-F_t R_ir` on the race; housing
//! `m_h h'' = -F - k_s h - c_s h'`; race `J_r w_r' = -F_t R_ir - T_drag(w_r, N)`, the drag either
//! `c_v w_r + T_c tanh(w_r / w_s)` or Palmgren's `(M0 + M1) tanh(w_r / w_s)`
//! ([`race_drag`]).
//!
//! Integrated by classical fixed-step RK4; the contact memory `v_i` is
//! updated after each step.

use touchdown_sim::RaceDragSpec;
use touchdown_sim::{Rig, RigSummary};

/// One backup bearing's numbers, from the rig.
#[derive(Debug, Clone)]
pub struct Bearing {
    pub z_m: f64,
    pub clearance_m: f64,
    pub rotor_radius_m: f64,
    pub stiffness: f64,
    pub exponent: f64,
    pub restitution: f64,
    pub mu: f64,
    pub v_reg_m_s: f64,
    pub race_inertia_kg_m2: f64,
    /// The bearing's frictional moment law (the rig's numbers; evaluated
    /// here by [`race_drag`], not by the simulator's code).
    pub race_drag: RaceDragSpec,
    pub housing_mass_kg: f64,
    pub support_stiffness: [f64; 2],
    pub support_damping: [f64; 2],
}

/// The rigid rotor and its bearings.
#[derive(Debug, Clone)]
pub struct RigidDrop {
    pub mass_kg: f64,
    pub cg_z_m: f64,
    pub id_kg_m2: f64,
    pub ip_kg_m2: f64,
    pub gravity: [f64; 2],
    pub drag: [f64; 2],
    /// Unbalance planes `(z, m e, phase)`; empty for a balanced rotor.
    pub unbalance: Vec<(f64, f64, f64)>,
    /// 1: gyroscopic coupling on, 0: off.
    pub gyroscopic: f64,
    /// 1: tilt free, 0: tilt locked (2 DOF translation only).
    pub tilt: f64,
    pub bearings: Vec<Bearing>,
}

/// What went wrong building the reference.
#[derive(Debug)]
pub struct RigidError(pub String);

impl RigidDrop {
    /// From a rig: rigid mass properties from [`RigSummary`], the bearings'
    /// numbers as the rig states them (Hunt-Crossley contact only, massive
    /// housing only).
    pub fn of_rig(rig: &Rig) -> Result<RigidDrop, RigidError> {
        let s = RigSummary::of(rig).map_err(|e| RigidError(format!("rig summary: {e}")))?;
        let mut bearings = Vec::new();
        for b in &rig.backup_bearings {
            let (stiffness, exponent, restitution) = match b.contact.law() {
                touchdown_sim::NormalForceLaw::HuntCrossley {
                    stiffness,
                    exponent,
                    restitution,
                } => (stiffness, exponent, restitution),
                other => {
                    return Err(RigidError(format!(
                        "bearing {}: the reference has Hunt-Crossley only, not {other:?}",
                        b.name
                    )))
                }
            };
            if b.housing_mass_kg <= 0.0 || b.stribeck_static_coefficient.is_some() {
                return Err(RigidError(format!(
                    "bearing {}: the reference needs a massive housing and plain Coulomb",
                    b.name
                )));
            }
            bearings.push(Bearing {
                z_m: b.z_m,
                clearance_m: b.radial_clearance_m,
                rotor_radius_m: b.contact_radius_m,
                stiffness,
                exponent,
                restitution,
                mu: b.friction_coefficient,
                v_reg_m_s: b.friction_stick_velocity_m_s,
                race_inertia_kg_m2: b.race_inertia_kg_m2,
                race_drag: b.race_drag(),
                housing_mass_kg: b.housing_mass_kg,
                support_stiffness: b.support_stiffness(),
                support_damping: b.support_damping(),
            });
        }
        Ok(RigidDrop {
            mass_kg: s.total_mass_kg,
            cg_z_m: s.centre_of_gravity_z_m,
            id_kg_m2: s.diametral_inertia_cg_kg_m2,
            ip_kg_m2: s.polar_inertia_kg_m2,
            gravity: [rig.gravity_m_s2[0], rig.gravity_m_s2[1]],
            drag: [rig.drag.c1_n_m_s, rig.drag.c2_n_m_s2],
            unbalance: rig
                .unbalance
                .iter()
                .map(|u| (u.z_m, u.magnitude_kg_m, u.phase_deg.to_radians()))
                .collect(),
            gyroscopic: 1.0,
            tilt: 1.0,
            bearings,
        })
    }

    /// State length.
    pub fn dim(&self) -> usize {
        10 + 5 * self.bearings.len()
    }

    /// Centred, at rest, spinning at `w0`, housings at rest, races still.
    pub fn initial_state(&self, w0: f64) -> Vec<f64> {
        let mut y = vec![0.0; self.dim()];
        y[8] = w0;
        y
    }

    /// Rotor centre position and velocity at plane `z`.
    pub fn plane(&self, y: &[f64], z: f64) -> ([f64; 2], [f64; 2]) {
        let l = z - self.cg_z_m;
        (
            [y[0] + l * y[2], y[1] + l * y[3]],
            [y[4] + l * y[6], y[5] + l * y[7]],
        )
    }

    /// Contact at bearing `b`: (normal force, penetration, rate, slip,
    /// force on rotor, torque on rotor, torque on race).
    pub fn contact(&self, y: &[f64], b: usize, v_i: f64) -> Contact {
        let br = &self.bearings[b];
        let (p, v) = self.plane(y, br.z_m);
        let o = 10 + 5 * b;
        let d = [p[0] - y[o], p[1] - y[o + 1]];
        let dv = [v[0] - y[o + 2], v[1] - y[o + 3]];
        let e = d[0].hypot(d[1]);
        let mut c = Contact {
            penetration: e - br.clearance_m,
            ..Contact::default()
        };
        if c.penetration <= 0.0 {
            return c;
        }
        let n = [d[0] / e, d[1] / e];
        let t = [-n[1], n[0]];
        c.rate = n[0] * dv[0] + n[1] * dv[1];
        let r_ir = br.rotor_radius_m + br.clearance_m;
        c.slip = t[0] * dv[0] + t[1] * dv[1] + y[8] * br.rotor_radius_m - y[o + 4] * r_ir;
        let damping = 1.0 + 1.5 * (1.0 - br.restitution) * c.rate / v_i.max(1e-3);
        c.normal = (br.stiffness * c.penetration.powf(br.exponent) * damping).max(0.0);
        let ft = -br.mu * (c.slip / br.v_reg_m_s).tanh() * c.normal;
        c.on_rotor = [-c.normal * n[0] + ft * t[0], -c.normal * n[1] + ft * t[1]];
        c.torque_rotor = ft * br.rotor_radius_m;
        c.torque_race = -ft * r_ir;
        c
    }

    /// `dy/dt`.
    pub fn rhs(&self, y: &[f64], v_i: &[f64], dy: &mut [f64]) {
        let (m, w, phi) = (self.mass_kg, y[8], y[9]);
        let mut f = [m * self.gravity[0], m * self.gravity[1]];
        let mut mom = [0.0; 2];
        let mut torque = -self.drag[0] * w - self.drag[1] * w * w.abs();
        for &(z, u, beta) in &self.unbalance {
            let th = phi + beta;
            let fu = [u * w * w * th.cos(), u * w * w * th.sin()];
            let l = z - self.cg_z_m;
            f[0] += fu[0];
            f[1] += fu[1];
            mom[0] += l * fu[0];
            mom[1] += l * fu[1];
        }
        for (b, br) in self.bearings.iter().enumerate() {
            let c = self.contact(y, b, v_i[b]);
            let l = br.z_m - self.cg_z_m;
            f[0] += c.on_rotor[0];
            f[1] += c.on_rotor[1];
            mom[0] += l * c.on_rotor[0];
            mom[1] += l * c.on_rotor[1];
            torque += c.torque_rotor;
            let o = 10 + 5 * b;
            for a in 0..2 {
                dy[o + a] = y[o + 2 + a];
                dy[o + 2 + a] = (-c.on_rotor[a]
                    - br.support_stiffness[a] * y[o + a]
                    - br.support_damping[a] * y[o + 2 + a])
                    / br.housing_mass_kg;
            }
            let wr = y[o + 4];
            let drag = race_drag(&br.race_drag, wr, c.normal);
            dy[o + 4] = (c.torque_race - drag) / br.race_inertia_kg_m2;
        }
        let g = self.gyroscopic * self.ip_kg_m2 * w;
        dy[0..4].copy_from_slice(&y[4..8]);
        dy[4] = f[0] / m;
        dy[5] = f[1] / m;
        dy[6] = self.tilt * (mom[0] - g * y[7]) / self.id_kg_m2;
        dy[7] = self.tilt * (mom[1] + g * y[6]) / self.id_kg_m2;
        dy[8] = torque / self.ip_kg_m2;
        dy[9] = w;
    }

    /// Mechanical energy: rotor translation, tilt and spin, housings
    /// (kinetic and support spring), races, contact (elastic part,
    /// `k delta^(n+1)/(n+1)`), and the gravity potential.
    pub fn energy(&self, y: &[f64]) -> f64 {
        let m = self.mass_kg;
        let mut e = 0.5 * m * (y[4] * y[4] + y[5] * y[5])
            + 0.5 * self.id_kg_m2 * (y[6] * y[6] + y[7] * y[7])
            + 0.5 * self.ip_kg_m2 * y[8] * y[8]
            - m * (self.gravity[0] * y[0] + self.gravity[1] * y[1]);
        for (b, br) in self.bearings.iter().enumerate() {
            let o = 10 + 5 * b;
            for a in 0..2 {
                e += 0.5 * br.housing_mass_kg * y[o + 2 + a] * y[o + 2 + a]
                    + 0.5 * br.support_stiffness[a] * y[o + a] * y[o + a];
            }
            e += 0.5 * br.race_inertia_kg_m2 * y[o + 4] * y[o + 4];
            let d = self.contact(y, b, 1.0).penetration;
            if d > 0.0 {
                e += br.stiffness * d.powf(br.exponent + 1.0) / (br.exponent + 1.0);
            }
        }
        e
    }

    /// Runs `duration_s` at fixed step `dt` from `y`, calling `each` after
    /// every step with `(t, y, contacts, sample)`, `sample` true every
    /// `every` steps.
    pub fn run(
        &self,
        y: &mut [f64],
        dt: f64,
        duration_s: f64,
        every: usize,
        mut each: impl FnMut(f64, &[f64], &[Contact], bool),
    ) {
        let n = self.dim();
        let nb = self.bearings.len();
        let mut v_i = vec![1e-3; nb];
        let mut in_contact = vec![false; nb];
        let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
        );
        let steps = (duration_s / dt).round() as usize;
        let mut c = vec![Contact::default(); nb];
        for step in 0..=steps {
            for (b, cb) in c.iter_mut().enumerate() {
                *cb = self.contact(y, b, v_i[b]);
            }
            each(step as f64 * dt, y, &c, step % every == 0);
            if step == steps {
                break;
            }
            self.rhs(y, &v_i, &mut k1);
            for i in 0..n {
                tmp[i] = y[i] + 0.5 * dt * k1[i];
            }
            self.rhs(&tmp, &v_i, &mut k2);
            for i in 0..n {
                tmp[i] = y[i] + 0.5 * dt * k2[i];
            }
            self.rhs(&tmp, &v_i, &mut k3);
            for i in 0..n {
                tmp[i] = y[i] + dt * k3[i];
            }
            self.rhs(&tmp, &v_i, &mut k4);
            for i in 0..n {
                y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            for b in 0..nb {
                let c = self.contact(y, b, v_i[b]);
                if c.penetration > 0.0 {
                    if !in_contact[b] {
                        in_contact[b] = true;
                        v_i[b] = c.rate.max(1e-3);
                    }
                } else {
                    in_contact[b] = false;
                }
            }
        }
    }
}

/// One contact's state.
#[derive(Debug, Clone, Copy, Default)]
pub struct Contact {
    pub normal: f64,
    pub penetration: f64,
    pub rate: f64,
    pub slip: f64,
    pub on_rotor: [f64; 2],
    pub torque_rotor: f64,
    pub torque_race: f64,
}

/// One bearing's figures from a reference drop.
#[derive(Debug, Clone, Default)]
pub struct BearingReport {
    /// First step with penetration > 0, s after the release.
    pub first_contact_s: Option<f64>,
    pub max_normal_force_n: f64,
    /// The severity crate's regime times (50 ms windows, true centre at fs).
    pub regimes: touchdown_severity::RegimeTimes,
    /// Means over the samples classified as backward whirl but the first
    /// window of each span, where the whirl builds up (`None` if none): whirl rate of the line of centres (rotor minus housing),
    /// rad/s; the rate rolling without slip on the race would give,
    /// `(w_r R_ir - w R_r) / e` (`e` the centre distance, `c` plus the
    /// penetration); friction utilisation `|F_t| / N`; slip, m/s;
    /// normal force, N.
    pub backward_whirl: Option<WhirlMeans>,
    pub final_race_speed_rad_s: f64,
}

/// Means over the backward-whirl samples.
#[derive(Debug, Clone, Copy, Default)]
pub struct WhirlMeans {
    pub whirl_rad_s: f64,
    pub rolling_rad_s: f64,
    pub utilisation: f64,
    pub slip_m_s: f64,
    pub normal_n: f64,
}

/// A reference drop's figures.
#[derive(Debug, Clone, Default)]
pub struct DropReport {
    pub bearings: Vec<BearingReport>,
    pub final_speed_rad_s: f64,
    /// Mechanical energy at the start and at the end, J, and the largest
    /// excess over the start seen at any sample (J). For a balanced rotor
    /// an excess > 0 would be energy created; the unbalance is a force
    /// prescribed by the spin and may do work.
    pub energy_start_j: f64,
    pub energy_end_j: f64,
    pub energy_max_excess_j: f64,
}

impl RigidDrop {
    /// Drops from the centred state at spin `w0` for `duration_s` with step
    /// `dt`, sampling at `fs_hz` for the regime classifier and the means.
    pub fn drop(&self, w0: f64, dt: f64, duration_s: f64, fs_hz: f64) -> DropReport {
        use touchdown_severity::{Regime, RegimeClassifier, RegimeParams};
        let nb = self.bearings.len();
        let mut y = self.initial_state(w0);
        let every = ((1.0 / fs_hz) / dt).round().max(1.0) as usize;
        let mut classifiers: Vec<RegimeClassifier> = self
            .bearings
            .iter()
            .map(|b| RegimeClassifier::new(b.clearance_m, fs_hz, RegimeParams::at_rate(fs_hz)))
            .collect();
        let mut report = DropReport {
            bearings: vec![BearingReport::default(); nb],
            energy_start_j: self.energy(&y),
            ..DropReport::default()
        };
        // Per sample: t, whirl, |F_t|/N, slip, N, rolling whirl.
        let mut rows: Vec<Vec<[f64; 6]>> = vec![Vec::new(); nb];
        let mut first = vec![None; nb];
        let mut e_max = report.energy_start_j;
        // First contact to the step, not to the sample.
        let mut each = |t: f64, y: &[f64], c: &[Contact], sample: bool| {
            for b in 0..nb {
                if c[b].penetration > 0.0 && first[b].is_none() {
                    first[b] = Some(t);
                }
                if !sample {
                    continue;
                }
                let br = &self.bearings[b];
                let (p, v) = self.plane(y, br.z_m);
                classifiers[b].push(p[0], p[1]);
                let o = 10 + 5 * b;
                let d = [p[0] - y[o], p[1] - y[o + 1]];
                let dv = [v[0] - y[o + 2], v[1] - y[o + 3]];
                let e2 = d[0] * d[0] + d[1] * d[1];
                let whirl = (d[0] * dv[1] - d[1] * dv[0]) / e2;
                let ft = (c[b].on_rotor[1] * d[0] - c[b].on_rotor[0] * d[1]) / e2.sqrt();
                let util = if c[b].normal > 0.0 {
                    ft.abs() / c[b].normal
                } else {
                    0.0
                };
                let r_ir = br.rotor_radius_m + br.clearance_m;
                let rolling = (y[o + 4] * r_ir - y[8] * br.rotor_radius_m) / e2.sqrt();
                rows[b].push([t, whirl, util, c[b].slip, c[b].normal, rolling]);
                let rb = &mut report.bearings[b];
                rb.max_normal_force_n = rb.max_normal_force_n.max(c[b].normal);
            }
            if sample {
                e_max = e_max.max(self.energy(y));
            }
        };
        self.run(&mut y, dt, duration_s, every, &mut each);
        for (b, c) in classifiers.into_iter().enumerate() {
            let summary = c.finish();
            let mut spans = Vec::new();
            for (i, &(t0, regime)) in summary.changes.iter().enumerate() {
                if regime == Regime::BackwardWhirl {
                    let t1 = summary.changes.get(i + 1).map_or(f64::INFINITY, |c| c.0);
                    // The whirl established: its first window, where the
                    // whirl builds up from sliding, left out (a whirl is
                    // classified from the start of its travel).
                    spans.push((t0 + summary.window_s, t1));
                }
            }
            let mut sum = [0.0f64; 6];
            for row in &rows[b] {
                if spans.iter().any(|&(t0, t1)| row[0] >= t0 && row[0] < t1) {
                    sum[0] += 1.0;
                    for k in 1..6 {
                        sum[k] += row[k];
                    }
                }
            }
            let rb = &mut report.bearings[b];
            rb.regimes = summary.times;
            rb.first_contact_s = first[b];
            rb.final_race_speed_rad_s = y[10 + 5 * b + 4];
            if sum[0] > 0.0 {
                let n = sum[0];
                rb.backward_whirl = Some(WhirlMeans {
                    whirl_rad_s: sum[1] / n,
                    utilisation: sum[2] / n,
                    slip_m_s: sum[3] / n,
                    normal_n: sum[4] / n,
                    rolling_rad_s: sum[5] / n,
                });
            }
        }
        report.final_speed_rad_s = y[8];
        report.energy_end_j = self.energy(&y);
        report.energy_max_excess_j = e_max - report.energy_start_j;
        report
    }
}

/// The race's drag torque at `wr` (rad/s) under the normal force `load`
/// (N), N*m: the viscous-plus-constant law, or Palmgren's moment in the
/// catalogue's units, `M0 = 1e-7 f0 max((nu n)^(2/3), 160) d_m^3` and
/// `M1 = z (P/C0)^y P d_m` (N*mm, `n` in rpm, `d_m` in mm).
pub fn race_drag(spec: &RaceDragSpec, wr: f64, load: f64) -> f64 {
    match *spec {
        RaceDragSpec::ViscousCoulomb {
            viscous_n_m_s,
            constant_n_m,
            speed_scale_rad_s,
        } => viscous_n_m_s * wr + constant_n_m * (wr / speed_scale_rad_s).tanh(),
        RaceDragSpec::Palmgren {
            pitch_diameter_m,
            static_load_rating_n,
            lubricant_viscosity_mm2_s,
            lubrication_factor,
            load_factor,
            load_exponent,
            speed_scale_rad_s,
        } => {
            let rpm = wr.abs() * 60.0 / (2.0 * std::f64::consts::PI);
            let dm_mm = 1000.0 * pitch_diameter_m;
            let m0_n_mm = 1e-7
                * lubrication_factor
                * (lubricant_viscosity_mm2_s * rpm).powf(2.0 / 3.0).max(160.0)
                * dm_mm.powi(3);
            let p = load.max(0.0);
            let m1_n_mm = load_factor * (p / static_load_rating_n).powf(load_exponent) * p * dm_mm;
            1e-3 * (m0_n_mm + m1_n_mm) * (wr / speed_scale_rad_s).tanh()
        }
    }
}
