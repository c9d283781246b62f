//! `touchdown rig ...` as a user runs it: the real binary on real rig files.

mod common;

use common::{default_rig_text, stderr, stdout, touchdown, write, DEFAULT_RIG};
use serde_json::Value;
use std::path::Path;

#[test]
fn check_prints_the_summary_and_refuses_bad_keys() {
    let rig = Path::new(DEFAULT_RIG);
    let o = touchdown(&["rig", "check", rig.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("9.2644 kg"), "{out}");
    assert!(out.contains("z = 0.3500 m"), "{out}");
    assert!(out.contains("1.1400e-2 kg*m^2"), "{out}");
    assert!(out.contains("39 nodes, 38 elements"), "{out}");

    let o = touchdown(&["rig", "check", rig.to_str().unwrap(), "--json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["total_mass_kg"].as_f64().unwrap() - 9.26439).abs() < 1e-4);
    assert_eq!(v["nodes"], 39);

    let dir = tempfile::tempdir().unwrap();
    for (from, to, key) in [
        ("mass_kg = 3.0", "mass_kg = -3.0", "disks[1].mass_kg"),
        ("z_m = 0.35\nmass_kg", "z_m = 0.95\nmass_kg", "disks[1].z_m"),
        (
            "inner_diameter_m = 0.0",
            "inner_diameter_m = 0.04",
            "shaft[0].inner_diameter_m",
        ),
        ("kp_a_m = 1.277e4", "kp_a_mm = 1.277e4", "kp_a_mm"),
    ] {
        let text = default_rig_text().replacen(from, to, 1);
        assert_ne!(text, default_rig_text(), "{from}");
        let p = write(dir.path(), "bad.toml", &text);
        let o = touchdown(&["rig", "check", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", stderr(&o));
        assert!(stderr(&o).contains(key), "{key}: {}", stderr(&o));
    }
    let o = touchdown(&["rig", "check", "/nonexistent/rig.toml"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn modes_json_has_the_documented_shape_and_physics() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("campbell.svg");
    let rig = Path::new(DEFAULT_RIG);
    let o = touchdown(&[
        "rig",
        "modes",
        rig.to_str().unwrap(),
        "--speeds-rpm",
        "0,1000,3000,6000",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    // Keys in the documented order.
    let (s, m) = (
        text.find("\"speeds_rpm\"").unwrap(),
        text.find("\"modes\"").unwrap(),
    );
    assert!(s < m);
    let v: Value = serde_json::from_str(&text).unwrap();
    let obj = v.as_object().unwrap();
    assert_eq!(obj.len(), 3);
    // Levitated, the forward critical speeds up to the top speed: there a
    // forward mode's frequency is the spin's.
    let critical: Vec<f64> = v["forward_critical_speeds_rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect();
    assert!(!critical.is_empty(), "{text}");
    for &c in &critical {
        let o = touchdown(&[
            "rig",
            "modes",
            Path::new(DEFAULT_RIG).to_str().unwrap(),
            "--speeds-rpm",
            &c.to_string(),
            "--json",
        ]);
        let at: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(
            at["modes"][0]
                .as_array()
                .unwrap()
                .iter()
                .any(|m| m["whirl"] == "forward"
                    && (m["freq_hz"].as_f64().unwrap() / (c / 60.0) - 1.0).abs() < 1e-6),
            "{c} rpm: {at}"
        );
    }
    let speeds: Vec<f64> = v["speeds_rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(speeds, vec![0.0, 1000.0, 3000.0, 6000.0]);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 4);
    for (k, list) in modes.iter().enumerate() {
        let list = list.as_array().unwrap();
        assert!(list.len() >= 6);
        let f: Vec<f64> = list
            .iter()
            .map(|m| m["freq_hz"].as_f64().unwrap())
            .collect();
        assert!(f.windows(2).all(|w| w[0] <= w[1]), "sorted by frequency");
        for m in list {
            let keys: Vec<&str> = m.as_object().unwrap().keys().map(|k| k.as_str()).collect();
            assert_eq!(keys.len(), 5, "{keys:?}");
            let zeta = m["damping_ratio"].as_f64().unwrap();
            // The default rig's closed loop is stable: no mode grows.
            assert_eq!(m["growing"], false);
            let log_dec = m["log_dec"].as_f64().unwrap();
            // delta = 2 pi zeta / sqrt(1 - zeta^2)
            let want = 2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt();
            assert!((log_dec - want).abs() < 1e-9 * want.abs().max(1.0));
            let whirl = m["whirl"].as_str().unwrap();
            if k == 0 {
                assert_eq!(whirl, "none");
            } else {
                assert!(whirl == "forward" || whirl == "backward");
            }
        }
        if k > 0 {
            // Gyroscopic splitting of the conical pair: backward below forward.
            assert_eq!(list[2]["whirl"], "backward");
            assert_eq!(list[3]["whirl"], "forward");
        }
    }
    let conical = |k: usize, i: usize| modes[k][i]["freq_hz"].as_f64().unwrap();
    assert!(conical(3, 3) - conical(3, 2) > conical(1, 3) - conical(1, 2));
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));

    // The human table has the Campbell table.
    let o = touchdown(&[
        "rig",
        "modes",
        rig.to_str().unwrap(),
        "--speeds-rpm",
        "0:6000:3",
    ]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("Campbell table"));
    assert!(stdout(&o).contains("3000 rpm"));
}

#[test]
fn modes_of_a_free_rotor_leave_out_the_rigid_body_modes() {
    // A free-free uniform beam, L/D = 50: the first listed mode is the first
    // bending mode, 22.373 sqrt(E I / (rho A L^4)) / (2 pi) (Euler-Bernoulli).
    let (l, d, e, rho) = (1.0f64, 0.02f64, 211e9f64, 7810.0f64);
    let text = format!(
        "fs_hz = 10000.0\n[mesh]\nmax_element_length_m = 0.02\n[materials.steel]\ndensity_kg_m3 = {rho}\nyoungs_modulus_pa = {e}\nshear_modulus_pa = 81.2e9\n[[shaft]]\nz_start_m = 0.0\nz_end_m = {l}\nouter_diameter_m = {d}\nmaterial = \"steel\"\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "beam.toml", &text);
    let o = touchdown(&[
        "rig",
        "modes",
        p.to_str().unwrap(),
        "--speeds-rpm",
        "0",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let f1 = v["modes"][0][0]["freq_hz"].as_f64().unwrap();
    let (a, i) = (
        std::f64::consts::PI * d * d / 4.0,
        std::f64::consts::PI * d.powi(4) / 64.0,
    );
    let eb = 22.373 * (e * i / (rho * a * l.powi(4))).sqrt() / (2.0 * std::f64::consts::PI);
    println!("first listed mode {f1:.3} Hz, Euler-Bernoulli {eb:.3} Hz");
    assert!((f1 / eb - 1.0).abs() < 0.005);
}

#[test]
fn an_unstable_closed_loop_is_reported_loudly() {
    let dir = tempfile::tempdir().unwrap();
    let text = default_rig_text().replace("kd_a_s_m = 16.15", "kd_a_s_m = 2.0");
    let p = write(dir.path(), "unstable.toml", &text);
    let o = touchdown(&[
        "rig",
        "modes",
        p.to_str().unwrap(),
        "--speeds-rpm",
        "0,3000",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("UNSTABLE"), "{}", stderr(&o));
    // The JSON is still printed, with the negative damping.
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let negative = v["modes"][0]
        .as_array()
        .unwrap()
        .iter()
        .any(|m| m["damping_ratio"].as_f64().unwrap() < 0.0);
    assert!(negative);
}

#[test]
fn unbalance_gives_every_named_plane_and_bad_speeds_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("unbalance.png");
    let rig = Path::new(DEFAULT_RIG);
    let o = touchdown(&[
        "rig",
        "unbalance",
        rig.to_str().unwrap(),
        "--speeds-rpm",
        "100:7200:72",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["speeds_rpm"].as_array().unwrap().len(), 72);
    let planes = v["planes"].as_array().unwrap();
    let names: Vec<&str> = planes.iter().map(|p| p["name"].as_str().unwrap()).collect();
    for n in [
        "bb_left",
        "bb_right",
        "sensor_left",
        "sensor_right",
        "amb_left",
        "amb_right",
        "central_disk",
        "unbalance_disk",
    ] {
        assert!(names.contains(&n), "{n}");
    }
    let bb = &planes[0];
    let amp: Vec<f64> = bb["amplitude_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // The response peaks at the first critical speed: the synchronous
    // crossing of the 32.3 Hz translational mode (rig modes), about 1940 rpm.
    let speeds: Vec<f64> = v["speeds_rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let peak = (0..amp.len())
        .max_by(|&a, &b| amp[a].total_cmp(&amp[b]))
        .unwrap();
    println!("peak {:.2} um at {} rpm", 1e6 * amp[peak], speeds[peak]);
    assert!((speeds[peak] / (60.0 * 32.29) - 1.0).abs() < 0.1);
    // Inside the backup-bearing clearance everywhere up to 7200 rpm.
    assert!(amp.iter().all(|a| *a < 0.25e-3));
    // Isotropic rotor: circular forward orbit, y lags x by 90 deg.
    let xp = bb["x_phase_deg"][50].as_f64().unwrap();
    let yp = bb["y_phase_deg"][50].as_f64().unwrap();
    let lag = (xp - yp).rem_euclid(360.0);
    assert!((lag - 90.0).abs() < 1e-6, "{lag}");
    assert!(std::fs::metadata(&plot).unwrap().len() > 1000);

    for bad in ["1:2", "a,b", "100:200:0"] {
        let o = touchdown(&[
            "rig",
            "unbalance",
            rig.to_str().unwrap(),
            "--speeds-rpm",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains("--speeds-rpm"));
    }
    let o = touchdown(&["rig", "modes", rig.to_str().unwrap(), "--plot", "x.gif"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bench_runs_a_short_simulation() {
    let rig = Path::new(DEFAULT_RIG);
    let o = touchdown(&[
        "rig",
        "bench",
        rig.to_str().unwrap(),
        "--duration-s",
        "0.05",
        "--repeat",
        "1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["samples"], 501);
    assert!(v["real_time_factor_best"].as_f64().unwrap() > 0.0);
}

#[test]
fn bench_runs_a_short_drop_and_refuses_a_drop_after_the_end() {
    let rig = Path::new(DEFAULT_RIG);
    let rig = rig.to_str().unwrap();
    let o = touchdown(&[
        "rig",
        "bench",
        rig,
        "--speed-rpm",
        "5000",
        "--duration-s",
        "0.06",
        "--drop-at-s",
        "0.02",
        "--repeat",
        "2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["samples"], 601);
    // --drop-at-s is the old name of --delevitation-s.
    assert_eq!(v["delevitation_s"], 0.02);
    assert_eq!(v["method"], "auto");
    assert!(v["wall_s_median"].as_f64().unwrap() > 0.0);
    let o = touchdown(&[
        "rig",
        "bench",
        rig,
        "--duration-s",
        "0.05",
        "--delevitation-s",
        "0.05",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--delevitation-s"));
    // The drop's tolerance: the simulator's by default, or --rtol; a looser
    // one takes no more steps on the same drop.
    let steps = |rtol: Option<&str>| {
        let mut args = vec![
            "rig",
            "bench",
            rig,
            "--speed-rpm",
            "5000",
            "--duration-s",
            "0.06",
            "--delevitation-s",
            "0.02",
            "--repeat",
            "1",
            "--json",
        ];
        if let Some(r) = rtol {
            args.extend(["--rtol", r]);
        }
        let o = touchdown(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        (
            v["drop_rtol"].as_f64().unwrap(),
            v["steps_accepted"].as_u64().unwrap(),
        )
    };
    let (default_rtol, default_steps) = steps(None);
    assert_eq!(default_rtol, 3e-4);
    let (loose_rtol, loose_steps) = steps(Some("3e-3"));
    assert_eq!(loose_rtol, 3e-3);
    assert!(
        loose_steps <= default_steps,
        "{loose_steps} vs {default_steps}"
    );
    let o = touchdown(&[
        "rig",
        "bench",
        rig,
        "--delevitation-s",
        "0.5",
        "--rtol",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--rtol"), "{}", stderr(&o));
}

/// `--set` on the rig subcommands gives what the edited file gives: the
/// unstable controller of the test above, made on the command line.
#[test]
fn rig_subcommands_take_set_like_the_edited_file() {
    let rig = Path::new(DEFAULT_RIG);
    let rig = rig.to_str().unwrap();
    let set = ["--set", "ambs[*].controller.kd_a_s_m=2.0"];
    let dir = tempfile::tempdir().unwrap();
    let text = default_rig_text().replace("kd_a_s_m = 16.15", "kd_a_s_m = 2.0");
    let edited = write(dir.path(), "edited.toml", &text);
    let edited = edited.to_str().unwrap();
    let modes = |args: &[&str]| {
        let mut all = vec!["rig", "modes"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--speeds-rpm", "0,3000", "--json"]);
        touchdown(&all)
    };
    let a = modes(&[rig, set[0], set[1]]);
    let b = modes(&[edited]);
    assert_eq!(a.status.code(), Some(3), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout);
    let v: Value = serde_json::from_slice(&a.stdout).unwrap();
    assert!(v["modes"][0]
        .as_array()
        .unwrap()
        .iter()
        .any(|m| m["growing"] == true));
    for sub in [&["check"][..], &["unbalance", "--speeds-rpm", "3000"]] {
        let mut x = vec!["rig"];
        x.extend_from_slice(&sub[..1]);
        x.push(rig);
        x.extend_from_slice(&sub[1..]);
        x.extend_from_slice(&set);
        x.push("--json");
        let mut y = vec!["rig"];
        y.extend_from_slice(&sub[..1]);
        y.push(edited);
        y.extend_from_slice(&sub[1..]);
        y.push("--json");
        let (x, y) = (touchdown(&x), touchdown(&y));
        assert!(x.status.success(), "{sub:?}: {}", stderr(&x));
        let (mut vx, mut vy): (Value, Value) = (
            serde_json::from_slice(&x.stdout).unwrap(),
            serde_json::from_slice(&y.stdout).unwrap(),
        );
        vx.as_object_mut().map(|o| o.remove("name"));
        vy.as_object_mut().map(|o| o.remove("name"));
        assert_eq!(vx, vy, "{sub:?}");
    }
    let o = touchdown(&[
        "rig",
        "bench",
        rig,
        "--duration-s",
        "0.01",
        "--repeat",
        "1",
        "--set",
        "nope=1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope"), "{}", stderr(&o));
}

#[test]
fn modes_on_the_backup_bearings_give_the_forward_critical_speeds() {
    let rig = Path::new(DEFAULT_RIG);
    let rig_s = rig.to_str().unwrap();
    let o = touchdown(&[
        "rig",
        "modes",
        rig_s,
        "--on-backup-bearings",
        "--max-freq-hz",
        "400",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let b = &v["on_backup_bearings"];
    let bearings = b["bearings"].as_array().unwrap();
    assert_eq!(bearings.len(), 2);
    for p in bearings {
        // Contact and support in series: below either.
        let k = p["stiffness_n_m"][0].as_f64().unwrap();
        let kc = p["contact_stiffness_n_m"].as_f64().unwrap();
        let ks = p["support_stiffness_n_m"][0].as_f64().unwrap();
        assert!((1.0 / k - 1.0 / kc - 1.0 / ks).abs() * k < 1e-12, "{p}");
    }
    let crit: Vec<f64> = b["forward_critical_speeds_rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(!crit.is_empty(), "{b}");
    // At each critical speed a forward mode runs at the spin frequency.
    let speeds = crit
        .iter()
        .map(|r| format!("{r}"))
        .collect::<Vec<_>>()
        .join(",");
    let o = touchdown(&[
        "rig",
        "modes",
        rig_s,
        "--on-backup-bearings",
        "--max-freq-hz",
        "400",
        "--speeds-rpm",
        &speeds,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    for (rpm, modes) in crit.iter().zip(v["modes"].as_array().unwrap()) {
        assert!(
            modes
                .as_array()
                .unwrap()
                .iter()
                .any(|m| m["whirl"] == "forward"
                    && (m["freq_hz"].as_f64().unwrap() / (rpm / 60.0) - 1.0).abs() < 1e-6),
            "{rpm} rpm: {modes}"
        );
    }
    // Without the flag: the levitated critical speeds, speeds and modes.
    let o = touchdown(&["rig", "modes", rig_s, "--json"]);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v.as_object().unwrap().len(), 3);
    assert!(v["forward_critical_speeds_rpm"].is_array());
    // A load only with the flag; a rig without gravity needs one.
    let o = touchdown(&["rig", "modes", rig_s, "--contact-load-n", "100"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let dir = tempfile::tempdir().unwrap();
    let weightless = write(
        dir.path(),
        "weightless.toml",
        &default_rig_text().replace(
            "gravity_m_s2 = [0.0, -9.81, 0.0]",
            "gravity_m_s2 = [0.0, 0.0, 0.0]",
        ),
    );
    let w = weightless.to_str().unwrap();
    let o = touchdown(&["rig", "modes", w, "--on-backup-bearings"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--contact-load-n"), "{}", stderr(&o));
    assert!(stderr(&o).contains("weightless.toml"), "{}", stderr(&o));
    let o = touchdown(&[
        "rig",
        "modes",
        w,
        "--on-backup-bearings",
        "--contact-load-n",
        "500",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn modes_of_the_rotor_resting_on_its_backup_bearings_swing_across_gravity() {
    let rig_s = DEFAULT_RIG;
    let o = touchdown(&[
        "rig",
        "modes",
        rig_s,
        "--on-backup-bearings",
        "--resting",
        "--speeds-rpm",
        "0",
        "--max-freq-hz",
        "400",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let b = &v["on_backup_bearings"];
    assert_eq!(b["hold"], "resting");
    let rig = touchdown_sim::Rig::from_file(rig_s).unwrap();
    for (p, bb) in b["bearings"]
        .as_array()
        .unwrap()
        .iter()
        .zip(&rig.backup_bearings)
    {
        // Across gravity (x): the pendulum spring N / c in series with the
        // support; along it (y): the contact in series with the support.
        let f = |k: &str, i: usize| p[k][i].as_f64().unwrap();
        let load = p["load_n"].as_f64().unwrap();
        let kg = load / bb.radial_clearance_m;
        let kc = p["contact_stiffness_n_m"].as_f64().unwrap();
        let series = |a: f64, b: f64| 1.0 / (1.0 / a + 1.0 / b);
        let (kx, ky) = (f("stiffness_n_m", 0), f("stiffness_n_m", 1));
        assert!(
            (kx / series(kg, f("support_stiffness_n_m", 0)) - 1.0).abs() < 1e-12,
            "{p}"
        );
        assert!(
            (ky / series(kc, f("support_stiffness_n_m", 1)) - 1.0).abs() < 1e-12,
            "{p}"
        );
    }
    // The lowest mode is the sideways swing, near the pendulum sqrt(g / c)
    // (the shaft bends a little and the supports give a little).
    let c = rig.backup_bearings[0].radial_clearance_m;
    let pendulum_hz = (9.81 / c).sqrt() / (2.0 * std::f64::consts::PI);
    let lowest = v["modes"][0][0]["freq_hz"].as_f64().unwrap();
    assert!(
        lowest < pendulum_hz && lowest > 0.9 * pendulum_hz,
        "{lowest} vs {pendulum_hz}"
    );
    // All round, for comparison: every bearing the contact on both axes.
    let o = touchdown(&["rig", "modes", rig_s, "--on-backup-bearings", "--json"]);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["on_backup_bearings"]["hold"], "all_round");
    // Only with --on-backup-bearings.
    let o = touchdown(&["rig", "modes", rig_s, "--resting"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn sensitivity_gives_every_axis_its_peak_and_zone() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("s.png");
    let rig = Path::new(DEFAULT_RIG);
    let o = touchdown(&[
        "rig",
        "sensitivity",
        rig.to_str().unwrap(),
        "--frequencies-hz",
        "1:3000:300",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::metadata(&plot).unwrap().len() > 10_000);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["stable"], true);
    assert_eq!(v["zone_limits"], serde_json::json!([3.0, 4.0, 5.0]));
    let axes = v["axes"].as_array().unwrap();
    assert_eq!(axes.len(), 4, "two AMBs, x and y");
    let names: Vec<&str> = axes.iter().map(|a| a["axis"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["amb_left x", "amb_left y", "amb_right x", "amb_right y"]
    );
    let mut worst = 0.0f64;
    for a in axes {
        let m: Vec<f64> = a["magnitude"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(m.len(), 300);
        let grid_max = m.iter().cloned().fold(0.0, f64::max);
        let peak = a["peak"].as_f64().unwrap();
        // The refined peak is at least the grid's, and not far above it.
        assert!(
            peak >= grid_max && peak < 1.05 * grid_max,
            "{peak} vs {grid_max}"
        );
        assert!((a["peak_db"].as_f64().unwrap() - 20.0 * peak.log10()).abs() < 1e-9);
        let zone = match peak {
            p if p < 3.0 => "A",
            p if p < 4.0 => "B",
            p if p < 5.0 => "C",
            _ => "D",
        };
        assert_eq!(a["zone"], zone);
        // Far above the loop's bandwidth the loop gain vanishes: |S| -> 1.
        assert!((m[m.len() - 1] - 1.0).abs() < 0.2, "{}", m[m.len() - 1]);
        worst = worst.max(peak);
    }
    let worst_axis = axes
        .iter()
        .find(|a| a["peak"].as_f64().unwrap() == worst)
        .unwrap();
    assert_eq!(v["zone"], worst_axis["zone"]);
    assert_eq!(v["worst_axis"], worst_axis["axis"]);

    // Less derivative gain: less phase margin, a higher peak.
    let softer = touchdown(&[
        "rig",
        "sensitivity",
        rig.to_str().unwrap(),
        "--frequencies-hz",
        "1:3000:300",
        "--set",
        "ambs[*].controller.kd_a_s_m=10.0",
        "--json",
    ]);
    assert!(softer.status.success(), "{}", stderr(&softer));
    let s: Value = serde_json::from_slice(&softer.stdout).unwrap();
    let softer_worst = s["axes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["peak"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(softer_worst > worst, "{softer_worst} vs {worst}");

    // The table.
    let o = touchdown(&["rig", "sensitivity", rig.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("amb_right y") && out.contains("zone "),
        "{out}"
    );

    // An unstable loop: the output, then exit 3 naming why.
    let text = default_rig_text().replace("kd_a_s_m = 16.15", "kd_a_s_m = 2.0");
    let p = write(dir.path(), "unstable.toml", &text);
    let o = touchdown(&["rig", "sensitivity", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("unstable"), "{}", stderr(&o));

    // Bad frequencies: exit 2 naming the flag.
    for bad in ["0:100:10", "100:10:10", "1:100", "1:100:1", "1:x:10"] {
        let o = touchdown(&[
            "rig",
            "sensitivity",
            rig.to_str().unwrap(),
            "--frequencies-hz",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("--frequencies-hz"),
            "{bad}: {}",
            stderr(&o)
        );
    }
}

/// A calibration on a piped stderr shows its progress as plain lines, the
/// last at 100 % of the evaluations it really ran (the optimiser may stop
/// before its budget), with the best objective so far; `--no-progress`
/// prints none.
#[test]
fn calibrate_progress_lines_on_a_piped_stderr() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "rig.toml", &default_rig_text());
    let cal = write(
        dir.path(),
        "cal.toml",
        r#"
rig = "rig.toml"
ensemble = 2
scenario = { delevitation_s = 0.05, duration_s = 0.12, window = 500 }
[optimiser]
max_evaluations = 3
population = 3
profile_points = 3
[[parameters]]
key = "backup_bearings[*].support_damping_n_s_m"
min = 200.0
max = 5000.0
scale = "log"
[[observations]]
speed_rpm = 2000
bearing = "bb_left"
sequence = [{ regime = "bouncing", min_s = 0.05 }, { regime = "rocking" }]
"#,
    );
    let report = dir.path().join("report");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "rig",
            "calibrate",
            cal.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--threads",
            "1",
        ];
        args.extend_from_slice(extra);
        let o = touchdown(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let err = run(&["--progress-interval-s", "0.001"]);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("calibration: "))
        .collect();
    assert!(
        lines
            .first()
            .is_some_and(|l| l.starts_with("calibration: 1/")
                && l.contains(" evaluations done (")
                && l.contains(" s left, best objective ")),
        "{err}"
    );
    let last = lines.last().copied().unwrap_or_default();
    let counts = last
        .strip_prefix("calibration: ")
        .and_then(|l| l.split_once(' '))
        .map(|(c, _)| c)
        .and_then(|c| c.split_once('/'));
    assert!(
        counts.is_some_and(|(done, total)| done == total)
            && last.contains(" evaluations done (100 %), 0 failed, ")
            && last.contains(" s elapsed, best objective "),
        "{err}"
    );
    // The second run finds every evaluation in the cache.
    let err = run(&["--no-progress"]);
    assert!(!err.contains("evaluations done"), "{err}");
}
