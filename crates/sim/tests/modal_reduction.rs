//! Modal reduction on free-free modes: the reduced model's unbalance response
//! at the bearing planes stays within 1 % of the full model up to 1.2x the
//! top speed of interest (6000 rpm) on the default rig.

mod common;

use common::*;
use std::f64::consts::PI;
use touchdown_sim::{unbalance_response, ModalBasis, Rig, RotorModel, UnbalanceLoad};

fn supported_default_rig() -> Rig {
    let text = default_rig_text()
        + r#"
[[bearings]]
name = "amb_left_equivalent"
z_m = 0.10
kxx_n_m = 2.0e5
kyy_n_m = 2.0e5
cxx_n_s_m = 300.0
cyy_n_s_m = 300.0
[[bearings]]
name = "amb_right_equivalent"
z_m = 0.60
kxx_n_m = 2.0e5
kyy_n_m = 2.0e5
cxx_n_s_m = 300.0
cyy_n_s_m = 300.0
"#;
    Rig::from_toml_str(&text).unwrap()
}

/// Largest relative error of the reduced response at the bearing, sensor
/// and AMB planes over 60..7200 rpm.
fn worst_error(rig: &Rig, cutoff_hz: f64) -> (usize, f64) {
    let model = RotorModel::from_rig(rig).unwrap();
    let system = model.on_rig_bearings(rig).unwrap();
    let basis = ModalBasis::free_free(&model, cutoff_hz).unwrap();
    let reduced = basis.reduce(&system).unwrap();
    let loads = UnbalanceLoad::of_rig_planes(&model, &rig.unbalance).unwrap();
    let planes: Vec<usize> = rig
        .backup_bearings
        .iter()
        .map(|b| b.z_m)
        .chain(rig.ambs.iter().map(|a| a.z_m))
        .chain(rig.sensors.iter().map(|s| s.z_m))
        .map(|z| model.node_at(z).unwrap())
        .collect();
    let mut worst = 0.0f64;
    for step in 1..=120 {
        let rpm = 60.0 * step as f64;
        let spin = rpm * PI / 30.0;
        let full = unbalance_response(&system, &loads, spin).unwrap();
        let red = reduced.unbalance_response(&loads, spin).unwrap();
        for &node in &planes {
            let (a, b) = (full.orbit_at(node), red.orbit_at(node));
            let err = ((a.x - b.x).norm_sqr() + (a.y - b.y).norm_sqr()).sqrt()
                / (a.x.norm_sqr() + a.y.norm_sqr()).sqrt();
            worst = worst.max(err);
        }
    }
    (basis.mode_count(), worst)
}

#[test]
fn reduced_unbalance_response_is_within_one_percent_up_to_1_2x_top_speed() {
    let rig = supported_default_rig();
    for cutoff_hz in [500.0, 1000.0, 2000.0, 5000.0] {
        let (modes, worst) = worst_error(&rig, cutoff_hz);
        println!(
            "cut-off {cutoff_hz} Hz: {modes} modes, worst response error {:.4} % (60-7200 rpm, bearing/sensor/AMB planes)",
            100.0 * worst
        );
        if cutoff_hz >= 1000.0 {
            assert!(worst < 0.01, "cut-off {cutoff_hz} Hz: {worst}");
        }
    }
}

#[test]
fn reduced_mass_is_identity_and_rigid_body_modes_are_kept() {
    let rig = supported_default_rig();
    let model = RotorModel::from_rig(&rig).unwrap();
    let basis = ModalBasis::free_free(&model, 1000.0).unwrap();
    assert_eq!(&basis.frequencies_rad_s[..4], &[0.0; 4]);
    assert!(basis.frequencies_rad_s[4] > 0.0);
    let reduced = basis.reduce(&model.free()).unwrap();
    let r = basis.mode_count();
    let identity = nalgebra::DMatrix::<f64>::identity(r, r);
    assert!((&reduced.mass - identity).norm() < 1e-10);
    assert!(
        (&reduced.gyroscopic + reduced.gyroscopic.transpose()).norm()
            < 1e-12 * reduced.gyroscopic.norm()
    );
}
