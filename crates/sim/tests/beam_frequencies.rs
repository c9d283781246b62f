//! Bending natural frequencies of uniform beams against closed forms:
//! Euler-Bernoulli for slender beams (free-free and pinned-pinned) and the
//! exact Timoshenko solution for thick simply supported beams.

mod common;

use common::*;
use std::f64::consts::PI;
use touchdown_sim::{undamped_modes, Dof, RotorModel};

/// `sqrt(E I / (rho A L^4))`, rad/s: multiply by `(beta_n L)^2`.
fn eb_scale(length_m: f64, d_o: f64, d_i: f64) -> f64 {
    let a = PI * (d_o * d_o - d_i * d_i) / 4.0;
    let i = PI * (d_o.powi(4) - d_i.powi(4)) / 64.0;
    (STEEL_E * i / (STEEL_RHO * a * length_m.powi(4))).sqrt()
}

/// Exact Timoshenko simply supported frequency of mode `n`, rad/s: the lower
/// root in `omega^2` of the determinant of
/// `[kGA k^2 - rho A w^2, -kGA k; -kGA k, EI k^2 + kGA - rho I w^2]`, `k = n pi / L`
/// (from `rho A w'' = kGA (w'' - phi')`, `rho I phi'' = EI phi'' + kGA (w' - phi)`
/// with `w = W sin kz`, `phi = Phi cos kz`; Han, Benaroya & Wei,
/// J. Sound Vib. 225 (1999) 935-988, sec. 7).
fn timoshenko_simply_supported(n: usize, length_m: f64, d_o: f64, d_i: f64) -> f64 {
    let a = PI * (d_o * d_o - d_i * d_i) / 4.0;
    let i = PI * (d_o.powi(4) - d_i.powi(4)) / 64.0;
    let nu = STEEL_E / (2.0 * STEEL_G) - 1.0;
    let m = d_i / d_o;
    let m2 = m * m;
    let kappa = 6.0 * (1.0 + nu) * (1.0 + m2).powi(2)
        / ((7.0 + 6.0 * nu) * (1.0 + m2).powi(2) + (20.0 + 12.0 * nu) * m2);
    let k = n as f64 * PI / length_m;
    let kga = kappa * STEEL_G * a;
    let ei = STEEL_E * i;
    // (kga k^2 - rA x)(ei k^2 + kga - rI x) - (kga k)^2 = 0, x = w^2
    let ra = STEEL_RHO * a;
    let ri = STEEL_RHO * i;
    let qa = ra * ri;
    let qb = -(ra * (ei * k * k + kga) + ri * kga * k * k);
    let qc = kga * k * k * (ei * k * k + kga) - (kga * k).powi(2);
    let x = (-qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    x.sqrt()
}

/// Bending frequencies (rad/s) of a free-free beam: skips the 4 rigid-body
/// modes and takes one of each x/y pair.
fn free_free_bending(length_m: f64, d_o: f64, elements: usize) -> Vec<f64> {
    let rig = uniform_beam(length_m, d_o, 0.0, elements);
    let model = RotorModel::from_rig(&rig).unwrap();
    let modes = undamped_modes(&model.free()).unwrap();
    assert_eq!(modes.rigid_body_count(1e-11), 4);
    let w = modes.natural_frequencies_rad_s();
    // Pairs (x, y) are equal.
    for p in 0..6 {
        assert!(rel(w[4 + 2 * p], w[5 + 2 * p]).abs() < 1e-7);
    }
    (0..6).map(|p| w[4 + 2 * p]).collect()
}

fn pinned_pinned(length_m: f64, d_o: f64, d_i: f64, elements: usize) -> Vec<f64> {
    let rig = uniform_beam(length_m, d_o, d_i, elements);
    let model = RotorModel::from_rig(&rig).unwrap();
    let last = model.mesh.node_count() - 1;
    let system = model
        .free()
        .constrained(&[(0, Dof::X), (0, Dof::Y), (last, Dof::X), (last, Dof::Y)])
        .unwrap();
    let modes = undamped_modes(&system).unwrap();
    assert_eq!(modes.rigid_body_count(1e-11), 0);
    let w = modes.natural_frequencies_rad_s();
    for p in 0..6 {
        assert!(rel(w[2 * p], w[2 * p + 1]).abs() < 1e-7);
    }
    (0..6).map(|p| w[2 * p]).collect()
}

#[test]
fn slender_free_free_beam_matches_euler_bernoulli() {
    // L/D = 100: shear and rotary inertia shift mode 4 by about 0.25 %.
    let (l, d, elements) = (1.0, 0.01, 40);
    let beta_l = [4.730_040_745, 7.853_204_624, 10.995_607_84, 14.137_165_49];
    let w = free_free_bending(l, d, elements);
    for (n, bl) in beta_l.iter().enumerate() {
        let exact = bl * bl * eb_scale(l, d, 0.0);
        let e = rel(w[n], exact);
        println!(
            "free-free mode {}: {:.4} % from Euler-Bernoulli ({elements} elements)",
            n + 1,
            100.0 * e
        );
        assert!(e.abs() < 0.005, "mode {}: {e}", n + 1);
    }
}

#[test]
fn slender_pinned_pinned_beam_matches_euler_bernoulli() {
    let (l, d, elements) = (1.0, 0.01, 40);
    let w = pinned_pinned(l, d, 0.0, elements);
    for n in 1..=4 {
        let exact = (n as f64 * PI).powi(2) * eb_scale(l, d, 0.0);
        let e = rel(w[n - 1], exact);
        println!(
            "pinned-pinned mode {n}: {:.4} % from Euler-Bernoulli ({elements} elements)",
            100.0 * e
        );
        assert!(e.abs() < 0.005, "mode {n}: {e}");
    }
}

#[test]
fn thick_simply_supported_beam_matches_exact_timoshenko() {
    // L/D = 5 solid and hollow: Euler-Bernoulli is far off here.
    for (d_o, d_i) in [(0.1, 0.0), (0.1, 0.06)] {
        let (l, elements) = (0.5, 40);
        let w = pinned_pinned(l, d_o, d_i, elements);
        for n in 1..=4 {
            let exact = timoshenko_simply_supported(n, l, d_o, d_i);
            let e = rel(w[n - 1], exact);
            let eb = (n as f64 * PI).powi(2) * eb_scale(l, d_o, d_i);
            println!(
                "thick d_i/d_o = {:.1}, mode {n}: {:.4} % from exact Timoshenko, EB would be {:+.2} % off ({elements} elements)",
                d_i / d_o,
                100.0 * e,
                100.0 * rel(eb, exact)
            );
            assert!(e.abs() < 0.005, "mode {n}: {e}");
            if n >= 2 {
                // The test discriminates: Euler-Bernoulli misses by far more.
                assert!(rel(eb, exact) > 0.02);
            }
        }
    }
}

#[test]
fn mesh_refinement_converges_from_above() {
    // Consistent-mass FE frequencies converge to the exact value from above.
    let exact = timoshenko_simply_supported(2, 0.5, 0.1, 0.0);
    let errors: Vec<f64> = [4, 8, 16, 32]
        .iter()
        .map(|&n| rel(pinned_pinned(0.5, 0.1, 0.0, n)[1], exact))
        .collect();
    println!("mode 2 error with 4, 8, 16, 32 elements: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1].abs() < w[0].abs());
    }
    assert!(errors.iter().all(|&e| e > -1e-9));
}
