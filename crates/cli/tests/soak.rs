//! `touchdown bench soak`: a short real soak (a monitor and a feed process
//! under the soak as supervisor, real iceoryx2 services, faults injected)
//! and its report's accounting. It measures nothing timing-related and
//! does not ask for zero missed trips: it checks that what was injected is
//! counted and that the counts add up.

mod common;

use common::BIN;
use std::process::Command;

fn u(v: &serde_json::Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

#[test]
fn a_quarter_minute_soak_injects_every_fault_and_its_report_adds_up() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(BIN)
        .args([
            "bench",
            "soak",
            "--minutes",
            "0.25",
            "--json",
            "--seed",
            "1",
        ])
        .args(["--fault-every-s", "2.5", "--glitch-drop-fraction", "1"])
        .arg("--dir")
        .arg(dir.path())
        .output()
        .expect("run touchdown bench soak");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "soak failed: {stderr}");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)));
    let (s, d, t, f) = (&r["samples"], &r["drops"], &r["trips"], &r["faults"]);

    // Everything was injected, and something happened.
    assert!(u(&d["total"]) > 0, "{d}");
    for kind in [
        "glitch_bursts",
        "glitch_bursts_during_drops",
        "publisher_kills",
        "monitor_kills",
        "feed_stalls",
    ] {
        assert!(u(&f[kind]) > 0, "no {kind}: {f}");
    }
    assert!(u(&t["total"]) > 0, "no trip: {r}");

    // Drops: every one has exactly one verdict; each missed one is listed.
    let not_scoreable: u64 = d["not_scoreable"]
        .as_object()
        .unwrap()
        .values()
        .map(u)
        .sum();
    assert_eq!(u(&d["scoreable"]) + not_scoreable, u(&d["total"]), "{d}");
    assert_eq!(
        u(&d["caught"])
            + u(&d["caught_early_refused"])
            + u(&d["protective"])
            + u(&d["tripped_early"])
            + u(&d["missed"]),
        u(&d["scoreable"]),
        "{d}"
    );
    assert!(u(&d["caught_on_the_expected_sample"]) <= u(&d["caught"]));
    assert_eq!(
        d["missed_trips"].as_array().unwrap().len() as u64,
        u(&d["missed"])
    );
    let list = d["list"].as_array().unwrap();
    assert_eq!(list.len() as u64, u(&d["total"]));
    let verdicts = |v: &str| list.iter().filter(|x| x["verdict"] == v).count() as u64;
    assert_eq!(verdicts("caught"), u(&d["caught"]));
    assert_eq!(verdicts("missed"), u(&d["missed"]));
    assert_eq!(verdicts("early"), u(&d["tripped_early"]));
    assert_eq!(
        verdicts("caught early, samples refused in its window"),
        u(&d["caught_early_refused"])
    );
    let protective = list
        .iter()
        .filter(|x| x["verdict"].as_str().unwrap().starts_with("protective: "))
        .count() as u64;
    assert_eq!(protective, u(&d["protective"]));
    for x in list.iter().filter(|x| x["verdict"] == "caught") {
        assert!(x["trip_delay_samples"].as_i64().unwrap().abs() <= 50, "{x}");
    }
    // Trips: each is on time, late, early or spurious; the monitors count
    // no more than the alerts showed (a killed one's last status may lag).
    assert_eq!(
        u(&t["on_time"])
            + u(&t["late"])
            + u(&t["early_refused"])
            + u(&t["protective"])
            + u(&t["early"])
            + u(&t["spurious"]),
        u(&t["total"]),
        "{t}"
    );
    let not_on_time = t["not_on_time"].as_array().unwrap();
    assert_eq!(
        not_on_time.len() as u64 + u(&t["on_time"]),
        u(&t["total"]),
        "{t}"
    );
    // A protective trip names a feed or channel fault as its cause.
    for x in not_on_time.iter().filter(|x| x["class"] == "protective") {
        assert_ne!(x["cause"], "vval", "{x}");
    }
    assert!(u(&t["monitor_status_trips"]) <= u(&t["total"]), "{t}");
    assert_eq!(u(&r["alerts"]["relevitate"]), u(&t["total"]));
    // A caught drop is a trip on time.
    assert!(u(&d["caught"]) <= u(&t["on_time"]));

    // Samples: the feed's own counts, split into what a monitor watched and
    // what none did; within the watched spans, the loss is the difference.
    assert!(u(&s["sent"]) + u(&s["not_sent_publisher_down"]) >= u(&s["slots"]));
    assert_eq!(
        u(&s["sent_while_observed"]) + u(&s["sent_not_observed"]),
        u(&s["sent"])
    );
    assert_eq!(
        s["lost_outside_injected"].as_i64().unwrap(),
        u(&s["sent_while_observed"]) as i64 - u(&s["received_while_observed"]) as i64
    );
    // A monitor cannot receive more than was sent while it watched: each
    // monitor's figure, and their sum, add up and are not negative.
    let by_monitor = s["by_monitor"].as_array().unwrap();
    assert!(by_monitor.len() >= 2, "{s}");
    let (mut sent, mut received) = (0, 0);
    for m in by_monitor {
        assert!(m["lost"].as_i64().unwrap() >= 0, "{m}");
        assert_eq!(
            m["lost"].as_i64().unwrap(),
            u(&m["sent"]) as i64 - u(&m["received"]) as i64
        );
        sent += u(&m["sent"]);
        received += u(&m["received"]);
    }
    assert_eq!(sent, u(&s["sent_while_observed"]));
    assert_eq!(received, u(&s["received_while_observed"]));
    assert!(u(&s["received_by_monitor"]) >= u(&s["received_while_observed"]));
    assert!(u(&s["received_by_monitor"]) <= u(&s["sent"]));
    assert_eq!(u(&s["feed_count_mismatches"]), 0, "{s}");
    // The stalls and kills were seen by the monitor as lost feeds.
    assert!(u(&s["monitor_feed_losses"]) > 0, "{s}");
    assert!(u(&s["feed_lost_alerts_not_injected"]) <= u(&s["feed_lost_alerts"]));

    // Processes: every monitor kill is followed by a restart (unless the
    // run ended within the restart delay).
    let kills = u(&f["monitor_kills"]) + u(&r["monitor_unplanned_exits"]);
    let pending = u64::from(r["monitor_down_at_end"] == true);
    assert_eq!(u(&r["monitor_restarts"]) + pending, kills, "{r}");
    assert_eq!(
        u(&r["feed_restarts_seq_restarting"]),
        u(&f["publisher_restarts_seq_restarting"])
    );
    assert!(u(&r["resets"]["sent"]) > 0);

    // RSS: read, plausible.
    let rss = &r["rss"];
    assert!(u(&rss["samples"]) > 0, "{rss}");
    assert!(u(&rss["max_kb"]) >= u(&rss["first_kb"]) && u(&rss["first_kb"]) > 0);

    // The run's files: the monitor's config with the private prefix.
    let cfg = std::fs::read_to_string(dir.path().join("monitor.toml")).unwrap();
    assert!(cfg.contains("touchdown-soak-"), "{cfg}");
}

#[test]
fn bad_flags_are_refused_with_their_name() {
    let out = Command::new(BIN)
        .args(["bench", "soak", "--minutes", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--minutes"));
    let out = Command::new(BIN)
        .args([
            "bench",
            "soak",
            "--minutes",
            "0.1",
            "--config",
            "/nonexistent.toml",
        ])
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.toml"));
}
