//! The git commit of the source tree, fixed at build time (`VPM_GIT_HASH`): an installed
//! binary or a wheel reports the commit it was built from, not whatever the folder holds
//! when it runs. "unknown" when the source is not a git checkout (a source archive).

use std::path::Path;
use std::process::Command;

fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let hash = Command::new("git")
        .args(["-C", &dir, "rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=VPM_GIT_HASH={hash}");
    // Rebuild when HEAD moves: HEAD itself, the branch it names, and the packed refs.
    let git = Command::new("git")
        .args(["-C", &dir, "rev-parse", "--git-dir"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| Path::new(&dir).join(String::from_utf8_lossy(&o.stdout).trim()));
    if let Some(git) = git {
        let head = git.join("HEAD");
        let branch = std::fs::read_to_string(&head)
            .ok()
            .and_then(|h| h.strip_prefix("ref: ").map(|r| git.join(r.trim())));
        // Only files that exist: cargo reruns a build script on every build while a file it
        // was told to watch is missing.
        for f in [Some(head), branch, Some(git.join("packed-refs"))].into_iter().flatten() {
            if f.exists() {
                println!("cargo:rerun-if-changed={}", f.display());
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
