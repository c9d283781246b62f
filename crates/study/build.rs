//! Records the git commit the study code was built from, for the manifest of
//! every study output folder.

fn main() {
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .is_some_and(|o| !o.stdout.is_empty());
    println!(
        "cargo:rustc-env=TOUCHDOWN_GIT_COMMIT={commit}{}",
        if dirty { "-dirty" } else { "" }
    );
    // The git directory of this checkout (in a `git worktree` it is not
    // ../../.git, and a path that does not exist reruns this script on
    // every build).
    let git_dir = std::process::Command::new("git")
        .args(["rev-parse", "--absolute-git-dir"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    match git_dir {
        Some(dir) => {
            println!("cargo:rerun-if-changed={dir}/HEAD");
            println!("cargo:rerun-if-changed={dir}/index");
        }
        // Not a git checkout (a source tarball): nothing to watch.
        None => println!("cargo:rerun-if-changed=build.rs"),
    }
}
