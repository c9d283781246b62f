//! The dropped rotor on its backup bearings, linearised, against closed
//! forms: a rigid rotor on two springs (each the Hertz contact at the
//! rotor's weight in series with the support), with its gyroscopic
//! conical mode and its forward critical speeds; and a slender uniform
//! shaft on stiff backup bearings at its ends, a pinned-pinned
//! Euler-Bernoulli beam; and a rigid rotor resting at the bottom of its
//! clearances, a pendulum across gravity.

mod common;

use common::*;
use std::f64::consts::PI;
use touchdown_sim::{backup_planes, backup_planes_held, BackupSupportError, ContactHold};
use touchdown_sim::{ClosedLoop, DampedOptions, RigSummary, RotorModel};

fn options() -> DampedOptions {
    DampedOptions {
        max_frequency_hz: Some(2000.0),
        ..Default::default()
    }
}

/// The default rig (symmetric: bearings at 0.03 and 0.67 m, centre of
/// gravity at 0.35 m) with a shaft 10^4 times as stiff: a rigid rotor.
fn rigid_default(support_n_m: f64) -> touchdown_sim::Rig {
    let k = format!("{support_n_m}");
    default_rig_with(&[
        ("materials.steel.youngs_modulus_pa", "2.11e15"),
        ("materials.steel.shear_modulus_pa", "8.12e14"),
        ("material_damping.beta_s", "0.0"),
        ("backup_bearings[*].support_stiffness_n_m", &k),
        ("backup_bearings[*].support_damping_n_s_m", "0.0"),
    ])
}

#[test]
fn a_rigid_rotor_on_two_contact_and_support_springs() {
    for support in [1.0e6, 1.0e7, 1.0e8] {
        let rig = rigid_default(support);
        let s = RigSummary::of(&rig).unwrap();
        let (m, ip, id) = (
            s.total_mass_kg,
            s.polar_inertia_kg_m2,
            s.diametral_inertia_cg_kg_m2,
        );
        assert!((s.centre_of_gravity_z_m - 0.35).abs() < 1e-12);
        // Each bearing carries half the weight; a Hertz-type contact
        // N = K d^n at N has d = (N/K)^(1/n) and stiffness n N / d.
        let (kh, n) = hunt_crossley_of(&rig);
        let load = 0.5 * m * 9.81;
        let k_c = n * load / (load / kh).powf(1.0 / n);
        let k = 1.0 / (1.0 / k_c + 1.0 / support);
        let planes = backup_planes(&rig, None).unwrap();
        for p in &planes {
            assert!((p.load_n / load - 1.0).abs() < 1e-12, "{p:?}");
            assert!((p.stiffness_n_m[0] / k - 1.0).abs() < 1e-9, "{p:?}");
            assert_eq!(p.damping_n_s_m, [0.0, 0.0]);
        }
        let model = RotorModel::from_rig(&rig).unwrap();
        let cl = ClosedLoop::on_backup_bearings(&rig, &model, &planes).unwrap();
        // Bounce sqrt(2k/m); tilt about the centre of gravity with the
        // bearings at a = 0.32 m: k_t = 2 k a^2, and spinning at W the
        // conical modes solve Id w^2 -+ Ip W w - k_t = 0.
        let a = 0.32;
        let k_t = 2.0 * k * a * a;
        let bounce = (2.0 * k / m).sqrt();
        for rpm in [0.0, 3000.0, 6000.0] {
            let spin = rpm * PI / 30.0;
            let h = ip * spin / (2.0 * id);
            let forward = h + (h * h + k_t / id).sqrt();
            let backward = -h + (h * h + k_t / id).sqrt();
            let modes = cl.modes(spin, &options()).unwrap();
            let w: Vec<f64> = modes
                .modes
                .iter()
                .map(|md| 2.0 * PI * md.frequency_hz)
                .collect();
            assert!(w.len() >= 4, "{rpm} rpm: {w:?}");
            let what = format!("support {support} N/m, {rpm} rpm: {w:?}");
            let near = |want: f64| w.iter().any(|&x| (x / want - 1.0).abs() < 1e-3);
            assert!(near(bounce), "bounce {bounce}: {what}");
            assert!(near(forward), "forward conical {forward}: {what}");
            assert!(near(backward), "backward conical {backward}: {what}");
            // The two bounce modes and the two conical ones are the four
            // lowest.
            assert!((w[0] / w[1] - 1.0).abs() < 1e-6 && (w[0] / bounce - 1.0).abs() < 1e-3);
        }
        // Forward critical speeds: the bounce mode's own frequency (no
        // gyroscopic effect), and the conical where W = w:
        // w = sqrt(k_t / (Id - Ip)).
        let crit = cl.forward_critical_speeds(2000.0).unwrap();
        let conical = (k_t / (id - ip)).sqrt();
        assert!(crit.len() >= 2, "{crit:?}");
        assert!(
            (crit[0] / bounce - 1.0).abs() < 1e-3,
            "{crit:?} vs {bounce}"
        );
        assert!(
            (crit[1] / conical - 1.0).abs() < 1e-3,
            "{crit:?} vs {conical}"
        );
    }
}

#[test]
fn a_slender_shaft_on_stiff_backup_bearings_is_a_pinned_pinned_beam() {
    // L = 1 m, D = 10 mm (L/D = 100), 50 elements, backup bearings at the
    // ends on a linear contact and a support of 1e12 N/m each.
    let (l, d): (f64, f64) = (1.0, 0.01);
    let rig_text = format!(
        r#"
fs_hz = 10000.0
gravity_m_s2 = [0.0, -9.81, 0.0]
[mesh]
max_element_length_m = 0.02
[materials.steel]
density_kg_m3 = {STEEL_RHO}
youngs_modulus_pa = {STEEL_E}
shear_modulus_pa = {STEEL_G}
[[shaft]]
z_start_m = 0.0
z_end_m = {l}
outer_diameter_m = {d}
inner_diameter_m = 0.0
material = "steel"
[[backup_bearings]]
name = "left"
z_m = 0.0
radial_clearance_m = 2.5e-4
support_stiffness_n_m = 1e12
support_damping_n_s_m = 0.0
contact = {{ law = "linear", stiffness_n_m = 1e12 }}
[[backup_bearings]]
name = "right"
z_m = {l}
radial_clearance_m = 2.5e-4
support_stiffness_n_m = 1e12
support_damping_n_s_m = 0.0
contact = {{ law = "linear", stiffness_n_m = 1e12 }}
"#
    );
    let rig = touchdown_sim::Rig::from_toml_str(&rig_text).unwrap();
    let model = RotorModel::from_rig(&rig).unwrap();
    let planes = backup_planes(&rig, None).unwrap();
    assert!((planes[0].stiffness_n_m[0] - 5e11).abs() < 1.0);
    let cl = ClosedLoop::on_backup_bearings(&rig, &model, &planes).unwrap();
    let area = PI * d * d / 4.0;
    let inertia = PI * d.powi(4) / 64.0;
    let scale = (STEEL_E * inertia / (STEEL_RHO * area * l.powi(4))).sqrt();
    let modes = cl.modes(0.0, &options()).unwrap();
    let w: Vec<f64> = modes
        .modes
        .iter()
        .map(|m| 2.0 * PI * m.frequency_hz)
        .collect();
    // (n pi)^2 scale, n = 1, 2, 3: shear and rotary inertia lower the
    // third by about 0.1 % at L/D = 100.
    for (k, nth) in [1.0f64, 2.0, 3.0].into_iter().enumerate() {
        let want = (nth * PI).powi(2) * scale;
        let got = w[2 * k];
        assert!(
            (got / want - 1.0).abs() < 2e-3,
            "mode {nth}: {got} vs {want}: {w:?}"
        );
    }
    // Its forward critical speeds are those frequencies (a slender shaft's
    // gyroscopic effect is tiny), the first within 0.2 %.
    let crit = cl.forward_critical_speeds(200.0).unwrap();
    assert!((crit[0] / (PI * PI * scale) - 1.0).abs() < 2e-3, "{crit:?}");
}

#[test]
fn the_default_rigs_first_forward_critical_speed_on_its_backup_bearings() {
    // The default rig's flexible shaft on its backup bearings: its first
    // forward critical speed lies between the rigid-support limit of the
    // pinned shaft with its disks and the bounce of the rigid rotor on the
    // same springs, and rises with the support stiffness.
    let mut last = 0.0;
    for support in ["1e6", "1e7", "1e8"] {
        let rig = default_rig_with(&[("backup_bearings[*].support_stiffness_n_m", support)]);
        let model = RotorModel::from_rig(&rig).unwrap();
        let planes = backup_planes(&rig, None).unwrap();
        let cl = ClosedLoop::on_backup_bearings(&rig, &model, &planes).unwrap();
        let crit = cl.forward_critical_speeds(500.0).unwrap();
        let first = crit[0];
        let m = RigSummary::of(&rig).unwrap().total_mass_kg;
        let bounce = (2.0 * planes[0].stiffness_n_m[0] / m).sqrt();
        assert!(first < bounce, "{support}: {first} vs rigid {bounce}");
        assert!(first > last, "{support}: {first} after {last}");
        last = first;
    }
}

#[test]
fn a_load_is_needed_where_the_weight_gives_none() {
    let rig = default_rig_with(&[("gravity_m_s2", "[0.0, 0.0, 0.0]")]);
    let e = backup_planes(&rig, None).unwrap_err();
    assert!(matches!(e, BackupSupportError::NoStaticLoad(_)), "{e}");
    assert!(e.to_string().contains("give the contact load"), "{e}");
    let planes = backup_planes(&rig, Some(500.0)).unwrap();
    assert_eq!(planes[0].load_n, 500.0);
    for bad in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            backup_planes(&rig, Some(bad)),
            Err(BackupSupportError::BadLoad(_))
        ));
    }
    // The stiffer contact at a whirl's load: N^(1/3).
    let at = |n: f64| backup_planes(&rig, Some(n)).unwrap()[0].contact_stiffness_n_m;
    assert!((at(800.0) / at(100.0) - 2.0).abs() < 1e-9);
}

#[test]
fn a_rigid_rotor_resting_in_its_clearances_swings_as_a_pendulum_across_gravity() {
    for support in [1.0e7, 1.0e12] {
        let rig = rigid_default(support);
        let s = RigSummary::of(&rig).unwrap();
        let (m, id) = (s.total_mass_kg, s.diametral_inertia_cg_kg_m2);
        let c = rig.backup_bearings[0].radial_clearance_m;
        let held = backup_planes(&rig, None).unwrap();
        let planes = backup_planes_held(&rig, None, ContactHold::Resting).unwrap();
        // Along gravity (y) the contact as held all round; across it (x)
        // the pendulum spring N / c in series with the support.
        let load = 0.5 * m * 9.81;
        let k_g = load / c;
        let k_x = 1.0 / (1.0 / k_g + 1.0 / support);
        for (p, h) in planes.iter().zip(&held) {
            assert_eq!(p.hold, ContactHold::Resting);
            assert_eq!(p.stiffness_n_m[1], h.stiffness_n_m[1]);
            assert!((p.stiffness_n_m[0] / k_x - 1.0).abs() < 1e-12, "{p:?}");
        }
        let model = RotorModel::from_rig(&rig).unwrap();
        let cl = ClosedLoop::on_backup_bearings(&rig, &model, &planes).unwrap();
        let k_y = planes[0].stiffness_n_m[1];
        let a = 0.32;
        // Standing: sideways translation sqrt(2 k_x / m) and tilt
        // sqrt(2 k_x a^2 / Id), the bounce and tilt along gravity on k_y.
        let want = [
            (2.0 * k_x / m).sqrt(),
            (2.0 * k_x * a * a / id).sqrt(),
            (2.0 * k_y / m).sqrt(),
            (2.0 * k_y * a * a / id).sqrt(),
        ];
        let modes = cl.modes(0.0, &options()).unwrap();
        let w: Vec<f64> = modes
            .modes
            .iter()
            .map(|md| 2.0 * PI * md.frequency_hz)
            .collect();
        let mut lowest = w[..4].to_vec();
        lowest.sort_by(f64::total_cmp);
        let mut sorted = want.to_vec();
        sorted.sort_by(f64::total_cmp);
        for (got, want) in lowest.iter().zip(&sorted) {
            assert!(
                (got / want - 1.0).abs() < 1e-3,
                "support {support}: {w:?} vs {sorted:?}"
            );
        }
        if support > 1e11 {
            // On a rigid support the sideways swing is the pendulum of
            // length c: sqrt(g / c), 31.5 Hz at 0.25 mm.
            let pendulum = (9.81 / c).sqrt();
            assert!(
                (lowest[0] / pendulum - 1.0).abs() < 1e-3,
                "{lowest:?} vs {pendulum}"
            );
        }
    }
    // Resting needs gravity along an axis.
    let rig = default_rig_with(&[("gravity_m_s2", "[6.0, -6.0, 0.0]")]);
    let e = backup_planes_held(&rig, None, ContactHold::Resting).unwrap_err();
    assert!(matches!(e, BackupSupportError::NoRestingAxis(_)), "{e}");
}
