//! Whether the monitor's shared state is confined to the rig.
//!
//! iceoryx2 keeps a service's segments in `/dev/shm` and its files under
//! its root directory (config `global.root-path`). touchdown builds
//! iceoryx2 with `dev_permissions`, so that rig processes of different
//! users in one group can share services: those files and segments are
//! then readable and writable by *everyone* who can reach them. The rig is
//! confined when both places are directories that other users cannot
//! enter: in the shipped deployment `/run/touchdown/shm` bound over
//! `/dev/shm` in each rig process's mount namespace and
//! `/run/touchdown/iceoryx2` as root path, both mode 2770 root:rig group
//! (deploy/OPERATIONS.md). Outside that, any local user can publish
//! samples the monitor acts on, remove its services or make its restart
//! fail; [`exposure`] says so, and the monitor refuses to start unless
//! `runtime.unconfined = "warn"`.

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// The directories that hold the shared state: `/dev/shm` and iceoryx2's
/// root path.
pub fn shared_state_dirs() -> [PathBuf; 2] {
    let root = iceoryx2::config::Config::global_config()
        .global
        .root_path()
        .to_string();
    [PathBuf::from("/dev/shm"), PathBuf::from(root)]
}

/// Why `dir` is open to users outside its owner and group (`None`:
/// confined). Confined means: some directory on its path (itself or an
/// ancestor) gives others no access at all, that directory belongs to root
/// or to this process's user, and none of its ancestors can be changed by
/// other users (so it cannot be replaced).
pub fn exposure(dir: &Path) -> Option<String> {
    // SAFETY: geteuid has no preconditions.
    let me = unsafe { libc::geteuid() };
    let path = match dir.canonicalize() {
        Ok(p) => p,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Some(format!(
                "{} does not exist (iceoryx2 would make it, open to every user)",
                dir.display()
            ))
        }
        Err(e) => return Some(format!("{}: {e}", dir.display())),
    };
    let mut chain: Vec<(PathBuf, std::fs::Metadata)> = vec![];
    let mut p = path.clone();
    loop {
        match std::fs::metadata(&p) {
            Ok(m) => chain.push((p.clone(), m)),
            Err(e) => return Some(format!("{}: {e}", p.display())),
        }
        if !p.pop() {
            break;
        }
    }
    let Some(closed) = chain.iter().position(|(_, m)| m.mode() & 0o007 == 0) else {
        let m = &chain[0].1;
        return Some(format!(
            "{} is open to every user (mode {:o}, and no directory above it is closed to others)",
            path.display(),
            m.mode() & 0o7777
        ));
    };
    let (cp, cm) = &chain[closed];
    if cm.uid() != 0 && cm.uid() != me {
        return Some(format!(
            "{} belongs to uid {} (must be root or this monitor's user)",
            cp.display(),
            cm.uid()
        ));
    }
    for (ap, am) in &chain[closed + 1..] {
        let others_write = am.mode() & 0o002 != 0 && am.mode() & 0o1000 == 0;
        if others_write || (am.uid() != 0 && am.uid() != me) {
            return Some(format!(
                "{} is under {}, which other users can change (uid {}, mode {:o})",
                cp.display(),
                ap.display(),
                am.uid(),
                am.mode() & 0o7777
            ));
        }
    }
    None
}

/// What of the shared state is open to other users, one sentence each
/// (empty: confined).
pub fn unconfined() -> Vec<String> {
    shared_state_dirs()
        .iter()
        .filter_map(|d| exposure(d))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn tmp_is_open_and_a_closed_directory_is_not() {
        let e = exposure(Path::new("/tmp")).expect("/tmp is open");
        assert!(e.contains("open to every user"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let inner = dir.path().join("iceoryx2");
        std::fs::create_dir(&inner).unwrap();
        std::fs::set_permissions(&inner, std::fs::Permissions::from_mode(0o777)).unwrap();
        // A directory of ours closed to others: what is inside is closed.
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o700)).unwrap();
        assert_eq!(exposure(&inner), None);
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
        assert!(exposure(&inner).is_some());
        std::fs::set_permissions(&inner, std::fs::Permissions::from_mode(0o2770)).unwrap();
        assert_eq!(exposure(&inner), None);
        assert!(exposure(&dir.path().join("missing")).is_some());
    }

    /// A root directory somebody else made first (a squatter after a
    /// reboot) is not confined, however closed it is.
    #[test]
    fn a_directory_owned_by_another_user_is_not_confined() {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("SKIPPED: needs root to give a directory to another user");
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let squat = dir.path().join("iceoryx2");
        std::fs::create_dir(&squat).unwrap();
        std::fs::set_permissions(&squat, std::fs::Permissions::from_mode(0o700)).unwrap();
        std::os::unix::fs::chown(&squat, Some(65534), Some(65534)).unwrap();
        let e = exposure(&squat).expect("squatted");
        assert!(e.contains("belongs to uid 65534"), "{e}");
    }
}
