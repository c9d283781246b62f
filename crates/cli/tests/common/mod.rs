//! Helpers shared by the CLI tests: run the real binary, read its output,
//! write small input files, start child processes (killed when dropped) and
//! a monitor on a service prefix of its own, wait for its status.
#![allow(dead_code)] // each test file uses a different subset

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use touchdown_feed::{Ipc, ServiceNames, Status};

/// The touchdown binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_touchdown");

/// Runs `touchdown` with `args`.
pub fn touchdown(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("run touchdown")
}

/// A run's standard error, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A run's standard output, as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Writes `text` to `dir/name`; the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The default rig's text.
pub fn default_rig_text() -> String {
    std::fs::read_to_string(DEFAULT_RIG).unwrap()
}

/// The JSON a successful run printed.
pub fn json_of(o: &Output) -> Value {
    assert!(o.status.success(), "touchdown failed: {}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("valid JSON")
}

/// Runs `touchdown` and returns the JSON it printed.
pub fn json_ok(args: &[&str]) -> Value {
    json_of(&touchdown(args))
}

/// Runs `touchdown`, expects exit status 2 and every needle in stderr.
pub fn fails(args: &[&str], needles: &[&str]) {
    let o = touchdown(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
    }
}

/// The drop log shipped in `configs/logs`.
pub const SHIPPED_LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../configs/logs/synthetic-drop.csv"
);
/// The default rig.
pub const DEFAULT_RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../configs/rigs/default.toml"
);

/// A child process, killed (SIGKILL) and reaped when dropped; its standard
/// error is shown when the test is failing.
pub struct Proc {
    child: Option<Child>,
    /// What it is, for the messages.
    pub name: &'static str,
}

impl Proc {
    /// Wraps a started child.
    pub fn new(name: &'static str, child: Child) -> Proc {
        Proc {
            child: Some(child),
            name,
        }
    }

    /// Starts `cmd` with its standard output and error piped.
    pub fn start(name: &'static str, cmd: &mut Command) -> Proc {
        let child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        Proc::new(name, child)
    }

    /// The child.
    pub fn child(&mut self) -> &mut Child {
        self.child.as_mut().expect("running")
    }

    /// Its pid.
    pub fn pid(&self) -> i32 {
        self.child.as_ref().map_or(0, |c| c.id() as i32)
    }

    /// Sends it signal `sig`.
    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe {
            libc::kill(self.pid(), sig);
        }
    }

    /// Whether it is still running.
    pub fn alive(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| c.try_wait().expect("try_wait").is_none())
    }

    /// Waits for its exit (SIGKILL after `timeout`); its output.
    pub fn wait(mut self, timeout: Duration) -> Output {
        let mut child = self.child.take().expect("running");
        let start = Instant::now();
        while child.try_wait().expect("wait").is_none() {
            if start.elapsed() > timeout {
                let _ = child.kill();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        child.wait_with_output().expect("output")
    }

    /// SIGTERM; it must stop within 10 s. Its exit status (success),
    /// standard output and error.
    pub fn stop(mut self) -> (bool, String, String) {
        self.signal(libc::SIGTERM);
        let start = Instant::now();
        while self.alive() {
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "{} did not stop",
                self.name
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        self.finish()
    }

    /// Waits for its exit; its exit status (success), standard output and
    /// error.
    pub fn finish(mut self) -> (bool, String, String) {
        let o = self
            .child
            .take()
            .expect("running")
            .wait_with_output()
            .expect("output");
        (o.status.success(), stdout(&o), stderr(&o))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let out = c.wait_with_output();
            if std::thread::panicking() {
                if let Ok(o) = out {
                    eprintln!("--- {} stderr ---\n{}", self.name, stderr(&o));
                }
            }
        }
    }
}

/// A live rig of a test: a temporary folder, a service prefix of its own
/// (so tests run in parallel) and this process's iceoryx2 node.
pub struct LiveRig {
    /// Configs, sockets, captures.
    pub dir: tempfile::TempDir,
    /// `<name>-<pid>`.
    pub prefix: String,
    /// The services on `prefix`.
    pub names: ServiceNames,
    /// This process's node.
    pub node: iceoryx2::node::Node<Ipc>,
}

impl LiveRig {
    /// A rig on prefix `<name>-<this pid>`.
    pub fn new(name: &str) -> LiveRig {
        touchdown_feed::quiet_iceoryx2_logs();
        let prefix = format!("{name}-{}", std::process::id());
        LiveRig {
            dir: tempfile::tempdir().expect("tempdir"),
            names: ServiceNames::with_prefix(&prefix),
            node: touchdown_feed::node(name, false).expect("node"),
            prefix,
        }
    }

    /// `name` in the rig's folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Starts `touchdown monitor --config <config>` (standard output to
    /// null, standard error piped; `rust_log`: its RUST_LOG) and waits for
    /// its own first status (not a dead predecessor's left in the history).
    pub fn start_monitor(&self, config: &Path, rust_log: Option<&str>) -> Proc {
        let mut cmd = Command::new(BIN);
        cmd.args(["monitor", "--config"])
            .arg(config)
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if let Some(level) = rust_log {
            cmd.env("RUST_LOG", level);
        }
        let p = Proc::new("monitor", cmd.spawn().expect("start monitor"));
        let pid = p.pid() as u32;
        self.wait_status(|s| s.pid == pid, Duration::from_secs(10));
        p
    }

    /// `touchdown replay --log LOG --clearance R --prefix <the rig's>
    /// --unpaced` run to its end (it must succeed); its output.
    pub fn replay_unpaced(&self, log: &str, clearance_m: f64) -> Output {
        let out = Command::new(BIN)
            .args([
                "replay",
                "--log",
                log,
                "--clearance",
                &clearance_m.to_string(),
            ])
            .args(["--unpaced", "--prefix", &self.prefix])
            .output()
            .expect("run replay");
        assert!(out.status.success(), "{}", stderr(&out));
        out
    }

    /// The first status for which `pred` holds (panics after `timeout`,
    /// showing the last one seen).
    pub fn wait_status(&self, pred: impl Fn(&Status) -> bool, timeout: Duration) -> Status {
        let svc = touchdown_feed::open_status(&self.node, &self.names.status).expect("status");
        let sub = svc
            .subscriber_builder()
            .create()
            .expect("status subscriber");
        let start = Instant::now();
        let mut last = None;
        while start.elapsed() < timeout {
            while let Some(s) = sub.receive().expect("receive status") {
                if pred(&s) {
                    return *s;
                }
                last = Some(*s);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("no matching status within {timeout:?}; last: {last:#?}");
    }
}
