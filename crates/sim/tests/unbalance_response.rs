//! Steady-state unbalance response against the Jeffcott rotor's closed form,
//! and pure forward whirl on isotropic supports.

mod common;

use common::*;
use nalgebra::Complex;
use std::f64::consts::PI;
use touchdown_sim::{unbalance_response, Dof, Rig, RotorModel, UnbalanceLoad};

#[test]
fn jeffcott_rotor_matches_closed_form() {
    // A (nearly) massless pinned-pinned shaft with a point-mass disk at
    // mid-span and a dashpot on the disk: m x'' + c x' + k x = u Omega^2 e^(i Omega t).
    let (length, d, disk_mass, u): (f64, f64, f64, f64) = (0.5, 0.02, 10.0, 1.0e-4);
    let (e_mod, g_mod) = (STEEL_E, STEEL_G);
    let area = PI * d * d / 4.0;
    let i_area = PI * d.powi(4) / 64.0;
    let nu = e_mod / (2.0 * g_mod) - 1.0;
    let kappa = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu);
    // Mid-span stiffness of a simply supported Timoshenko beam: bending plus shear.
    let k =
        1.0 / (length.powi(3) / (48.0 * e_mod * i_area) + length / (4.0 * kappa * g_mod * area));
    let wn = (k / disk_mass).sqrt();
    let zeta = 0.02;
    let c = 2.0 * zeta * (k * disk_mass).sqrt();
    let rig = Rig::from_toml_str(&format!(
        r#"
fs_hz = 10000.0
[mesh]
max_element_length_m = 0.025
[materials.light_steel]
density_kg_m3 = 1.0e-3
youngs_modulus_pa = {e_mod}
shear_modulus_pa = {g_mod}
[[shaft]]
z_start_m = 0.0
z_end_m = {length}
outer_diameter_m = {d}
material = "light_steel"
[[disks]]
name = "disk"
z_m = 0.25
mass_kg = {disk_mass}
ip_kg_m2 = 0.0
id_kg_m2 = 0.0
[[bearings]]
name = "dashpot"
z_m = 0.25
kxx_n_m = 0.0
kyy_n_m = 0.0
cxx_n_s_m = {c}
cyy_n_s_m = {c}
[[unbalance]]
z_m = 0.25
magnitude_kg_m = {u}
phase_deg = 30.0
"#
    ))
    .unwrap();
    let model = RotorModel::from_rig(&rig).unwrap();
    let last = model.mesh.node_count() - 1;
    let system = model
        .on_rig_bearings(&rig)
        .unwrap()
        .constrained(&[(0, Dof::X), (0, Dof::Y), (last, Dof::X), (last, Dof::Y)])
        .unwrap();
    let loads = UnbalanceLoad::of_rig_planes(&model, &rig.unbalance).unwrap();
    let disk = model.node_at(0.25).unwrap();
    for ratio in [0.3, 0.9, 1.0, 1.1, 3.0] {
        let spin = ratio * wn;
        let response = unbalance_response(&system, &loads, spin).unwrap();
        let orbit = response.orbit_at(disk);
        let exact = Complex::from_polar(u * spin * spin, 30f64.to_radians())
            / Complex::new(k - disk_mass * spin * spin, c * spin);
        let amp_err = rel(orbit.amplitude_x_m(), exact.norm());
        let phase_err = orbit.phase_x_deg() - exact.arg().to_degrees();
        println!(
            "Omega/wn {ratio}: |X| {:.5e} m ({:+.2e} rel), phase {:.3} deg ({:+.2e} deg), backward/forward {:.1e}",
            orbit.amplitude_x_m(),
            amp_err,
            orbit.phase_x_deg(),
            phase_err,
            orbit.backward_radius_m() / orbit.forward_radius_m()
        );
        assert!(amp_err.abs() < 0.005);
        assert!(phase_err.abs() < 0.1);
        // Circular forward orbit: Y = -i X.
        assert!(orbit.backward_radius_m() < 1e-9 * orbit.forward_radius_m());
        assert!(rel(orbit.amplitude_y_m(), orbit.amplitude_x_m()).abs() < 1e-9);
    }
}

#[test]
fn isotropic_default_rotor_whirls_purely_forward_under_unbalance() {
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
    let rig = Rig::from_toml_str(&text).unwrap();
    let model = RotorModel::from_rig(&rig).unwrap();
    let system = model.on_rig_bearings(&rig).unwrap();
    let loads = UnbalanceLoad::of_rig_planes(&model, &rig.unbalance).unwrap();
    for rpm in [1000.0, 3000.0, 6000.0] {
        let response = unbalance_response(&system, &loads, rpm * PI / 30.0).unwrap();
        for bb in &rig.backup_bearings {
            let orbit = response.orbit_at(model.node_at(bb.z_m).unwrap());
            println!(
                "{rpm} rpm, {}: {:.3} um, phase x {:.1} deg",
                bb.name,
                1e6 * orbit.semi_major_m(),
                orbit.phase_x_deg()
            );
            assert!(orbit.backward_radius_m() < 1e-9 * orbit.forward_radius_m());
            // Well inside the backup-bearing clearance when levitated.
            assert!(orbit.semi_major_m() < bb.radial_clearance_m);
        }
    }
}
