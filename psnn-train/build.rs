//! Bakes the code version into the build, so cached benchmark runs are reused only by the same code:
//! the git commit (for provenance in outputs) and content hashes of the sources a run depends on
//! (for the cache keys — a commit that only touches the PSNN trainer or the docs must not throw away
//! finished ANN runs, and vice versa).
use std::path::{Path, PathBuf};
use std::process::Command;

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// `Cargo.lock` without the `psnn-core` package entry: the ANN baselines never call psnn-core, so a
/// dependency added to it must not throw away finished ANN runs.
fn lock_without_core(lock: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(lock);
    text.split("\n[[package]]\n")
        .filter(|block| !block.starts_with("name = \"psnn-core\"\n"))
        .collect::<Vec<_>>()
        .join("\n[[package]]\n")
        .into_bytes()
}

/// FNV-1a 64 over (relative path, contents) of every file, in sorted path order; `Cargo.lock` is
/// read through `filter_lock`.
fn hash(root: &Path, paths: &[PathBuf], filter_lock: fn(&[u8]) -> Vec<u8>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for p in paths {
        let rel = p.strip_prefix(root).unwrap_or(p);
        eat(rel.to_string_lossy().replace('\\', "/").as_bytes());
        eat(&[0]);
        let bytes = std::fs::read(p).unwrap_or_default();
        if p.file_name().is_some_and(|n| n == "Cargo.lock") {
            eat(&filter_lock(&bytes));
        } else {
            eat(&bytes);
        }
        eat(&[0]);
    }
    h
}

fn main() {
    let commit = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let dirty = Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .filter(|o| o.status.success() && !o.stdout.is_empty())
        .map_or("", |_| "-dirty");
    println!("cargo:rustc-env=PSNN_GIT_COMMIT={commit}{dirty}");
    println!("cargo:rerun-if-changed=../.git/HEAD");
    println!("cargo:rerun-if-changed=../.git/index");

    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let root = manifest.parent().unwrap_or(&manifest).to_path_buf();
    let mut train = Vec::new();
    files(&manifest.join("src"), &mut train);
    // The ANN settings (their defaults, parsing and fingerprint) reach a run only through the
    // configuration text in its cache key, so changing a default must not invalidate the runs of
    // other settings or of the PSNN methods.
    let ann_config = manifest.join("src/ann/config.rs");
    train.retain(|p| *p != ann_config);
    let mut core = Vec::new();
    files(&root.join("psnn-core/src"), &mut core);
    let lock = root.join("Cargo.lock");
    let mut all: Vec<PathBuf> = train.iter().chain(&core).cloned().collect();
    all.push(lock.clone());
    all.sort();
    // The ANN baselines never touch psnn-core, the PSNN trainer, its export/device/firmware paths
    // or the figure drawing.
    let not_ann: Vec<PathBuf> = ["psnn", "device.rs", "export.rs", "firmware.rs", "report"]
        .iter()
        .map(|p| manifest.join("src").join(p))
        .collect();
    let mut ann: Vec<PathBuf> = train
        .iter()
        .filter(|p| !not_ann.iter().any(|x| p.starts_with(x)))
        .cloned()
        .collect();
    ann.push(lock.clone());
    ann.sort();
    println!(
        "cargo:rustc-env=PSNN_SRC_HASH={:016x}",
        hash(&root, &all, |b| b.to_vec())
    );
    println!(
        "cargo:rustc-env=PSNN_SRC_HASH_ANN={:016x}",
        hash(&root, &ann, lock_without_core)
    );
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=../psnn-core/src");
    println!("cargo:rerun-if-changed=../Cargo.lock");
}
