//! `touchdown view` as a process: its errors, and its JSON interface against
//! a real monitor (the page itself is tested in a browser:
//! tests/python/test_view_browser.py).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{Proc, BIN};

/// One HTTP/1.1 request; returns (status, body).
fn http(
    addr: &str,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> (u16, String) {
    let mut s = TcpStream::connect(addr).expect("connect to the view");
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut req = format!(
        "{method} {path} HTTP/1.1\r\nconnection: close\r\ncontent-length: {}\r\n",
        body.len()
    );
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        req += &format!("host: {addr}\r\n");
    }
    for (k, v) in headers {
        req += &format!("{k}: {v}\r\n");
    }
    req += "\r\n";
    req += body;
    s.write_all(req.as_bytes()).unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let status = text[9..12].parse().expect("status code");
    let body = text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_string();
    (status, body)
}

#[test]
fn a_taken_port_and_a_bad_config_are_refused_with_their_names() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(BIN)
        .args([
            "view",
            "--prefix",
            "tdtest-view-taken",
            "--listen",
            &addr,
            "--token-file",
        ])
        .arg(dir.path().join("t"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("cannot listen on {addr}")), "{err}");
    assert!(
        !dir.path().join("t").exists(),
        "a view that did not start left its token"
    );

    let out = Command::new(BIN)
        .args(["view", "--config", "/nonexistent/monitor.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/monitor.toml"), "{err}");

    let out = Command::new(BIN)
        .args(["view", "--allow-host", "http://rig:8080"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--allow-host \"http://rig:8080\""), "{err}");
}

#[test]
fn the_state_is_the_monitors_and_commands_need_the_token() {
    touchdown_feed::quiet_iceoryx2_logs();
    let dir = tempfile::tempdir().unwrap();
    let prefix = format!("tdtest-view-{}", std::process::id());
    let cfg = dir.path().join("monitor.toml");
    std::fs::write(
        &cfg,
        format!(
            "fs_hz = 10000.0\nwindow_samples = 1000\nstatus_rate_hz = 20\n\
             [services]\nprefix = \"{prefix}\"\n\
             [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = 250e-6\n\
             [setpoints.vval]\nalert_per_s = 80.0\ndanger_per_s = 120.0\n\
             [capture]\non = \"never\"\n[runtime]\nunconfined = \"warn\"\n\
             [commands]\nsocket = {:?}\n",
            dir.path().join("monitor.sock")
        ),
    )
    .unwrap();
    let _monitor = Proc::new(
        "monitor",
        Command::new(BIN)
            .args(["monitor", "--config"])
            .arg(&cfg)
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let token_file = dir.path().join("view.token");
    let mut view = Proc::new(
        "view",
        Command::new(BIN)
            .args(["view", "--listen", "127.0.0.1:0", "--config"])
            .arg(&cfg)
            .arg("--token-file")
            .arg(&token_file)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut url = String::new();
    BufReader::new(view.child().stdout.take().unwrap())
        .read_line(&mut url)
        .unwrap();
    let addr = url
        .trim()
        .strip_prefix("http://")
        .and_then(|u| u.strip_suffix('/'))
        .expect("the URL on standard output")
        .to_string();
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&token_file).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o600);
    let token = std::fs::read_to_string(&token_file)
        .unwrap()
        .trim()
        .to_string();

    // The monitor's status, as the view serves it.
    let start = Instant::now();
    let state = loop {
        let (code, body) = http(&addr, "GET", "/api/state", &[], "");
        assert_eq!(code, 200, "{body}");
        let v: serde_json::Value = serde_json::from_str(&body).unwrap();
        if v["monitors"][0]["monitor_running"] == true {
            break v;
        }
        assert!(
            start.elapsed() < Duration::from_secs(15),
            "no monitor in {body}"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let m = &state["monitors"][0];
    assert_eq!(m["label"], prefix.as_str());
    assert_eq!(m["tripped"], false);
    assert_eq!(m["armed"], true);
    assert_eq!(m["bearings"][0]["name"], "de");
    assert_eq!(m["bearings"][0]["channel_ok"], true);

    let cmd = r#"{"monitor":0,"command":"reset"}"#;
    let json = ("content-type", "application/json");
    let (code, body) = http(&addr, "POST", "/api/command", &[json], cmd);
    assert_eq!(code, 401, "{body}");
    let wrong = "0".repeat(32);
    let (code, body) = http(
        &addr,
        "POST",
        "/api/command",
        &[json, ("x-touchdown-token", &wrong)],
        cmd,
    );
    assert_eq!(code, 403, "{body}");
    let bad = r#"{"monitor":0,"command":"explode"}"#;
    let (code, body) = http(
        &addr,
        "POST",
        "/api/command",
        &[json, ("x-touchdown-token", &token)],
        bad,
    );
    assert_eq!(code, 400, "{body}");
    assert!(body.contains("explode"), "{body}");
    let (code, body) = http(
        &addr,
        "POST",
        "/api/command",
        &[json, ("x-touchdown-token", &token)],
        cmd,
    );
    assert_eq!(code, 200, "{body}");
    assert!(body.contains("accepted reset pid"), "{body}");
    // DNS rebinding: a name the view does not know is refused, on every
    // route; localhost and the address itself pass.
    let port = addr.rsplit_once(':').unwrap().1;
    for path in ["/api/state", "/", "/api/events"] {
        let (code, body) = http(&addr, "GET", path, &[("host", "evil.example")], "");
        assert_eq!(code, 421, "{path}: {body}");
        assert!(body.contains("--allow-host"), "{body}");
    }
    let evil = format!("evil.example:{port}");
    let (code, _) = http(
        &addr,
        "POST",
        "/api/command",
        &[json, ("x-touchdown-token", &token), ("host", &evil)],
        cmd,
    );
    assert_eq!(code, 421);
    let local = format!("localhost:{port}");
    let (code, body) = http(&addr, "GET", "/api/state", &[("host", &local)], "");
    assert_eq!(code, 200, "{body}");
    // A capture of no trip is not served.
    let (code, _) = http(&addr, "GET", "/captures/0/..%2Fmonitor.toml", &[], "");
    assert_eq!(code, 404);
}
