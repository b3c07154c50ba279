//! Bakes the code version into the build: this crate's content hash (with `Cargo.lock` and the
//! workspace manifest, which pin every dependency and its features) for the run cache's keys, and
//! the git commit for provenance in outputs.
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    psnn_build::bake(&["../Cargo.lock", "../Cargo.toml"]);
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
        .filter(|s| !s.is_empty())
        .map_or("", |_| "-dirty");
    println!("cargo:rustc-env=PSNN_GIT_COMMIT={commit}{dirty}");
    // Rerun when HEAD moves, the branch it names moves, or the index changes; git says where they
    // live (in a worktree `.git` is a file).
    let branch = git(&["symbolic-ref", "-q", "HEAD"]);
    for f in ["HEAD", "index"].into_iter().chain(branch.as_deref()) {
        if let Some(p) = git(&["rev-parse", "--path-format=absolute", "--git-path", f]) {
            println!("cargo:rerun-if-changed={p}");
        }
    }
}
