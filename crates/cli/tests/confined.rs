//! The rig's confinement with real users: a monitor started as a rig user
//! through the shipped `deploy/bin/touchdown-rig-exec` (its own mount
//! namespace, the rig's group-only shared-memory directory over /dev/shm,
//! a group-only iceoryx2 root), a member of the rig's group with another
//! uid, and a stranger (another user, not in the group) with an ordinary
//! /dev/shm.
//!
//! Needs root (useradd, unshare, setpriv); skipped with a message
//! otherwise. The users and the group get unique names and are removed at
//! the end. The stranger's "ordinary" /dev/shm is a fresh tmpfs (1777, as
//! the real one) in a mount namespace of its own, so that corrupting it
//! touches no other iceoryx2 process on this machine.

mod common;

use common::{Proc, BIN, SHIPPED_LOG};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const WRAPPER: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../deploy/bin/touchdown-rig-exec"
);
const ICEORYX2_CONFIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../deploy/iceoryx2/iceoryx2.toml"
);
const TMPFILES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../deploy/tmpfiles.d/touchdown.conf"
);

fn run(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("run");
    eprintln!(
        "$ {cmd:?}\n  -> {}\n  stdout: {}\n  stderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout).trim(),
        String::from_utf8_lossy(&out.stderr).trim()
    );
    out
}

fn ok(cmd: &mut Command) -> Output {
    let out = run(cmd);
    assert!(out.status.success(), "{cmd:?} failed");
    out
}

/// Users and groups made for the test, removed when dropped.
struct Accounts {
    users: Vec<String>,
    groups: Vec<String>,
}

impl Drop for Accounts {
    fn drop(&mut self) {
        for u in &self.users {
            let _ = Command::new("userdel").arg(u).output();
        }
        for g in &self.groups {
            let _ = Command::new("groupdel").arg(g).output();
        }
    }
}

fn uid(user: &str) -> u32 {
    let out = ok(Command::new("id").args(["-u", user]));
    String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .expect("uid")
}

struct Site {
    base: PathBuf,
    group: String,
    monitor_user: String,
    member: String,
    stranger: String,
    prefix: String,
}

impl Site {
    fn shm(&self) -> PathBuf {
        self.base.join("shm")
    }
    fn work(&self) -> PathBuf {
        self.base.join("work")
    }
    fn config(&self) -> PathBuf {
        self.work().join("monitor.toml")
    }
    fn socket(&self) -> PathBuf {
        self.base.join("monitor").join("m.sock")
    }

    /// `touchdown ARGS` as `user` inside the rig's confinement (the
    /// shipped wrapper), in the rig's working directory (whose
    /// config/iceoryx2.toml names the rig's iceoryx2 root).
    fn rig(&self, user: &str, args: &[&str]) -> Command {
        let mut c = Command::new(WRAPPER);
        c.args(["--user", user, "--group", &self.group, "--shm"])
            .arg(self.shm())
            .arg("--")
            .arg(BIN)
            .args(args)
            .current_dir(self.work())
            .env("RUST_LOG", "info");
        c
    }

    /// `PROGRAM ARGS` as `user` (primary group `group`) outside the
    /// confinement: an ordinary, world-writable /dev/shm of its own.
    fn outside(
        &self,
        user: &str,
        group: &str,
        cwd: &Path,
        program: &str,
        args: &[&str],
    ) -> Command {
        let mut c = Command::new("unshare");
        c.args(["--mount", "--", "/bin/sh", "-c"])
            .arg(
                "mount -t tmpfs -o mode=1777 tmpfs /dev/shm && u=$1 g=$2 && shift 2 && \
                 exec setpriv --reuid \"$u\" --regid \"$g\" --init-groups -- \"$@\"",
            )
            .args(["sh", user, group, program])
            .args(args)
            .current_dir(cwd)
            .env("RUST_LOG", "info");
        c
    }

    fn start_monitor(&self, log_path: &Path) -> Proc {
        let log = std::fs::File::create(log_path).expect("log file");
        let child = self
            .rig(
                &self.monitor_user,
                &["monitor", "--config", self.config().to_str().unwrap()],
            )
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("start monitor");
        let p = Proc::new("monitor", child);
        let pid = p.pid() as u32;
        let what = format!(
            "the new monitor's status (its log, {}, follows)",
            log_path.display()
        );
        self.wait_status_or(
            |s| s["pid"] == pid,
            &what,
            || std::fs::read_to_string(log_path).unwrap_or_default(),
        );
        p
    }

    /// The monitor's status as the group member reads it (inside the
    /// confinement), until `pred`.
    fn wait_status(
        &self,
        pred: impl Fn(&serde_json::Value) -> bool,
        what: &str,
    ) -> serde_json::Value {
        self.wait_status_or(pred, what, String::new)
    }

    /// As [`Site::wait_status`], with `context()` (the monitor's log)
    /// in the failure message.
    fn wait_status_or(
        &self,
        pred: impl Fn(&serde_json::Value) -> bool,
        what: &str,
        context: impl Fn() -> String,
    ) -> serde_json::Value {
        let start = Instant::now();
        loop {
            let out = self
                .rig(
                    &self.member,
                    &["monitor", "status", "--json", "--prefix", &self.prefix],
                )
                .output()
                .expect("status");
            if out.status.success() {
                let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
                if pred(&v) {
                    return v;
                }
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "{what}: not within 30 s; last: {} {}\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr),
                context()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

fn write_iceoryx2_config(dir: &Path, root: &Path) {
    let text = std::fs::read_to_string(ICEORYX2_CONFIG).expect("deploy config");
    let line = text
        .lines()
        .find(|l| l.starts_with("root-path"))
        .expect("root-path in the deployed config")
        .to_string();
    let text = text.replace(&line, &format!("root-path = \"{}/\"", root.display()));
    std::fs::create_dir_all(dir.join("config")).unwrap();
    std::fs::write(dir.join("config/iceoryx2.toml"), text).unwrap();
}

fn mkdir(path: &Path, mode: &str, owner: &str) {
    std::fs::create_dir_all(path).unwrap();
    ok(Command::new("chown").arg(owner).arg(path));
    ok(Command::new("chmod").arg(mode).arg(path));
}

#[test]
fn only_the_rig_feeds_and_commands_the_monitor() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!(
            "SKIPPED: needs root (useradd, unshare, setpriv); run as root to test the confinement"
        );
        return;
    }
    let id = std::process::id() % 1_000_000;
    let group = format!("tdrig{id}");
    let site_users = [
        format!("tdmon{id}"),
        format!("tdmem{id}"),
        format!("tdstr{id}"),
    ];
    let accounts = Accounts {
        users: site_users.to_vec(),
        groups: vec![group.clone(), format!("tdstr{id}")],
    };
    ok(Command::new("groupadd").args(["--system", &group]));
    // The monitor's user: primary group the rig's.
    ok(Command::new("useradd").args([
        "--system",
        "--no-create-home",
        "-g",
        &group,
        &site_users[0],
    ]));
    // A member with another uid: the rig's group as a supplementary group.
    ok(Command::new("useradd").args([
        "--system",
        "--no-create-home",
        "--user-group",
        "-G",
        &group,
        &site_users[1],
    ]));
    // A stranger: a group of his own, not the rig's.
    ok(Command::new("useradd").args([
        "--system",
        "--no-create-home",
        "--user-group",
        &site_users[2],
    ]));

    let tmp = tempfile::tempdir().unwrap();
    // The shipped tmpfiles.d entry makes the rig's directories, in a root
    // of the test's own whose user database maps the shipped names
    // (touchdown, touchdown-rig) to the test's users.
    let root = tmp.path().join("root");
    std::fs::create_dir_all(root.join("etc")).unwrap();
    std::fs::create_dir_all(root.join("run")).unwrap();
    mkdir(tmp.path(), "0755", "root:root");
    mkdir(&root, "0755", "root:root");
    mkdir(&root.join("run"), "0755", "root:root");
    let gid = {
        let out = ok(Command::new("getent").args(["group", &group]));
        String::from_utf8_lossy(&out.stdout)
            .split(':')
            .nth(2)
            .expect("gid")
            .to_string()
    };
    let muid = uid(&site_users[0]);
    std::fs::write(
        root.join("etc/passwd"),
        format!("root:x:0:0::/root:/bin/sh\ntouchdown:x:{muid}:{gid}::/:/usr/sbin/nologin\n"),
    )
    .unwrap();
    std::fs::write(
        root.join("etc/group"),
        format!("root:x:0:\ntouchdown-rig:x:{gid}:\n"),
    )
    .unwrap();
    let base = root.join("run/touchdown");
    if Command::new("systemd-tmpfiles")
        .arg("--version")
        .output()
        .is_ok()
    {
        ok(Command::new("systemd-tmpfiles")
            .arg(format!("--root={}", root.display()))
            .args(["--create", TMPFILES]));
    } else {
        eprintln!("systemd-tmpfiles not installed: making the directories as touchdown.conf says");
        mkdir(&base, "0755", "root:root");
        mkdir(&base.join("shm"), "2770", &format!("root:{group}"));
        mkdir(&base.join("iceoryx2"), "2770", &format!("root:{group}"));
        mkdir(
            &base.join("monitor"),
            "0750",
            &format!("{}:{group}", site_users[0]),
        );
    }
    let site = Site {
        base: base.clone(),
        group: group.clone(),
        monitor_user: site_users[0].clone(),
        member: site_users[1].clone(),
        stranger: site_users[2].clone(),
        prefix: format!("tdconf-{id}"),
    };
    let (mon, member, stranger) = (&site.monitor_user, &site.member, &site.stranger);
    for (dir, mode, owner) in [
        ("shm", 0o2770, 0),
        ("iceoryx2", 0o2770, 0),
        ("monitor", 0o750, muid),
    ] {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(base.join(dir)).expect("made by tmpfiles.d");
        assert_eq!(
            (m.mode() & 0o7777, m.uid(), m.gid().to_string()),
            (mode, owner, gid.clone()),
            "{dir}"
        );
    }
    mkdir(&site.work(), "0755", "root:root");
    write_iceoryx2_config(&site.work(), &base.join("iceoryx2"));
    // The stranger's own iceoryx2 world.
    let sdir = base.join("stranger");
    mkdir(&sdir, "0755", &format!("{stranger}:{stranger}"));
    mkdir(&sdir.join("iox"), "0700", &format!("{stranger}:{stranger}"));
    write_iceoryx2_config(&sdir, &sdir.join("iox"));
    std::fs::write(
        site.config(),
        format!(
            "fs_hz = 10000\nwindow_samples = 1000\nstatus_rate_hz = 20\n\
             [services]\nprefix = \"{}\"\n\
             [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = 250e-6\n\
             [[bearing]]\nname = \"nde\"\nplane = 1\nclearance_m = 250e-6\n\
             [setpoints.vval]\ndanger_per_s = 40\n\
             [capture]\non = \"never\"\n\
             [runtime]\nunconfined = \"refuse\"\n\
             [commands]\nsocket = {:?}\n",
            site.prefix,
            site.socket()
        ),
    )
    .unwrap();
    let cfg = site.config();
    let cfg = cfg.to_str().unwrap();
    let replay = |prefix: &str| {
        vec![
            "replay".to_string(),
            "--log".into(),
            SHIPPED_LOG.into(),
            "--clearance".into(),
            "250e-6".into(),
            "--prefix".into(),
            prefix.into(),
            "--unpaced".into(),
        ]
    };
    let replay_args = replay(&site.prefix);
    let replay_args: Vec<&str> = replay_args.iter().map(|s| s.as_str()).collect();
    // Into a world without a monitor: do not wait for one.
    let mut blind_args = replay_args.clone();
    blind_args.extend(["--wait-for", "0"]);

    // 1. Outside the confinement the monitor refuses to start (as a rig's
    // config has it: runtime.unconfined = "refuse"), naming what is open.
    let out = run(&mut site.outside(
        mon,
        &group,
        &site.work(),
        BIN,
        &["monitor", "--config", cfg],
    ));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not confined") && err.contains("/dev/shm"),
        "{err}"
    );

    // 2. Inside it, it starts.
    let monitor = site.start_monitor(&base.join("monitor-1.log"));

    // 3. The stranger cannot reach the rig's services: with the rig's
    // iceoryx2 config he cannot even enter its root directory...
    let out = run(&mut site.outside(stranger, stranger, &site.work(), BIN, &replay_args));
    assert!(
        !out.status.success(),
        "the stranger must not open the rig's services"
    );
    // ...and what he publishes in his own world on the same service names
    // never reaches the monitor.
    ok(&mut site.outside(stranger, stranger, &sdir, BIN, &blind_args));
    let st = site.wait_status(|_| true, "status");
    assert_eq!(
        st["received"], 0,
        "the stranger's samples reached the monitor: {st}"
    );

    // 4. He can neither write nor pre-create anything in the rig's shared
    // state or the command socket's directory.
    for p in [
        base.join("shm/iox2_squat"),
        base.join("iceoryx2/squat"),
        base.join("monitor/m2.sock"),
    ] {
        let out =
            run(&mut site.outside(stranger, stranger, &sdir, "touch", &[p.to_str().unwrap()]));
        assert!(
            !out.status.success(),
            "the stranger created {}",
            p.display()
        );
        assert!(!p.exists());
    }
    let out = run(&mut site.outside(
        stranger,
        stranger,
        &sdir,
        "ls",
        &[base.join("shm").to_str().unwrap()],
    ));
    assert!(
        !out.status.success(),
        "the stranger can list the rig's segments"
    );

    // 5. The finding: in his /dev/shm, 16 bytes over iceoryx2's global
    // management segment make every new node there fail. The rig's monitor
    // does not care: killed, it restarts cleanly in its own /dev/shm.
    let script = format!(
        "{BIN} replay --log {SHIPPED_LOG} --clearance 250e-6 --prefix x --unpaced --wait-for 0 >/dev/null 2>&1; \
         n=0; for f in /dev/shm/*global_mgmt*; do \
           [ -e \"$f\" ] && printf 0123456789abcdef | dd of=\"$f\" conv=notrunc 2>/dev/null && n=$((n+1)); \
         done; echo corrupted=$n; \
         {BIN} replay --log {SHIPPED_LOG} --clearance 250e-6 --prefix x --unpaced --wait-for 0; echo rc=$?"
    );
    let out = run(&mut site.outside(stranger, stranger, &sdir, "/bin/sh", &["-c", &script]));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("corrupted=1"), "{text}");
    assert!(
        !text.contains("rc=0"),
        "a corrupted global segment breaks new nodes: {text}"
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("UnableToGenerateUniqueNodeId"),
        "the finding reproduced"
    );
    monitor.signal(libc::SIGKILL);
    let _ = monitor.wait(Duration::from_secs(10));
    let monitor = site.start_monitor(&base.join("monitor-2.log"));

    // 6. Commands: the stranger cannot reach the socket at all...
    let out = run(&mut site.outside(
        stranger,
        stranger,
        &site.work(),
        BIN,
        &["monitor", "inhibit", "--config", cfg],
    ));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("Permission denied"));
    // ...and where the directory lets him connect, the monitor checks who
    // he is, refuses, and logs it.
    ok(Command::new("chmod").arg("0755").arg(base.join("monitor")));
    ok(Command::new("chmod").arg("0666").arg(site.socket()));
    let out = run(&mut site.outside(
        stranger,
        stranger,
        &site.work(),
        BIN,
        &["monitor", "inhibit", "--config", cfg],
    ));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    let suid = uid(stranger);
    assert!(
        err.contains("refused") && err.contains(&format!("uid {suid}")),
        "{err}"
    );
    ok(Command::new("chmod").arg("0750").arg(base.join("monitor")));
    ok(Command::new("chmod").arg("0660").arg(site.socket()));
    let st = site.wait_status(|_| true, "status");
    assert_eq!(st["inhibited"], false);

    // 7. The group member (another uid) feeds the monitor, which trips, and
    // resets it.
    ok(&mut site.rig(member, &replay_args));
    let st = site.wait_status(|s| s["received"] == 30_001, "the member's samples");
    assert!(st["trips"].as_u64() >= Some(1), "{st}");
    assert_eq!(st["tripped"], true);
    let out = ok(&mut site.rig(member, &["monitor", "reset", "--config", cfg]));
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("accepted reset pid "));
    site.wait_status(|s| s["resets"] == 1, "the member's reset");

    monitor.signal(libc::SIGTERM);
    assert!(monitor.wait(Duration::from_secs(10)).status.success());
    let log = std::fs::read_to_string(base.join("monitor-2.log")).unwrap();
    let muid = uid(member);
    assert!(
        log.lines()
            .any(|l| l.contains("command refused") && l.contains(&format!("uid={suid}"))),
        "{log}"
    );
    assert!(
        log.lines().any(|l| l.contains("command applied")
            && l.contains("command=\"reset\"")
            && l.contains(&format!("uid={muid}"))),
        "{log}"
    );
    drop(accounts);
}
