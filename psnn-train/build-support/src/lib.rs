//! The code version of the psnn training crates, so that cached benchmark runs are reused only by the
//! same code.
//!
//! Each crate's build script is the one line `psnn_build::bake(&[])`: it hashes the crate's own
//! sources (`src/` and `Cargo.toml`, plus any extra files or folders named) and hands the hash to
//! the compiler. The crate then states its code version with [`code_version!`], naming its psnn
//! dependencies:
//!
//! ```text
//! psnn_build::code_version!(psnn_data, psnn_cl);
//! ```
//!
//! which defines `SOURCE_HASH` (this crate's hash) and `CODE_HASH` (that hash combined with the
//! dependencies' `CODE_HASH`), so a crate's code version covers its whole dependency closure by way
//! of the Rust dependency graph. A change to a crate the family does not depend on leaves the
//! family's version, and its cached runs, alone.

use std::path::{Path, PathBuf};

/// The environment variable a build script sets and [`code_version!`] reads.
pub const SOURCE_HASH_VAR: &str = "PSNN_SOURCE_HASH";

fn files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_file() {
        out.push(path.to_path_buf());
        return;
    }
    let Ok(rd) = std::fs::read_dir(path) else {
        return;
    };
    for e in rd.flatten() {
        files(&e.path(), out);
    }
}

/// FNV-1a 64 over (path relative to `root`, contents) of every file, in sorted path order.
fn hash(root: &Path, paths: &[PathBuf]) -> u64 {
    let mut h = FNV_OFFSET;
    for p in paths {
        let rel = p.strip_prefix(root).unwrap_or(p);
        h = fnv(h, rel.to_string_lossy().replace('\\', "/").as_bytes());
        h = fnv(h, &[0]);
        h = fnv(h, &std::fs::read(p).unwrap_or_default());
        h = fnv(h, &[0]);
    }
    h
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

const fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

/// Called from a build script: hash the crate's `src/` and `Cargo.toml` and the `extra` files or
/// folders (paths relative to the crate's manifest folder), and pass the hash to the compiler as
/// [`SOURCE_HASH_VAR`]; the build script reruns when any of them changes.
pub fn bake(extra: &[&str]) {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo"));
    let inputs: Vec<PathBuf> = ["src", "Cargo.toml"]
        .iter()
        .chain(extra)
        .map(|p| manifest.join(p))
        .collect();
    let mut all = Vec::new();
    for p in &inputs {
        files(p, &mut all);
        println!("cargo:rerun-if-changed={}", p.display());
    }
    all.sort();
    println!(
        "cargo:rustc-env={SOURCE_HASH_VAR}={:016x}",
        hash(&manifest, &all)
    );
}

/// Parse the 16 hex digits [`bake`] writes (at compile time).
pub const fn parse_hex(s: &str) -> u64 {
    let b = s.as_bytes();
    assert!(b.len() == 16, "a source hash has 16 hex digits");
    let mut v = 0u64;
    let mut i = 0;
    while i < b.len() {
        let d = match b[i] {
            c @ b'0'..=b'9' => c - b'0',
            c @ b'a'..=b'f' => c - b'a' + 10,
            _ => panic!("a source hash is lower-case hex"),
        };
        v = v << 4 | d as u64;
        i += 1;
    }
    v
}

/// One hash of several (order matters): FNV-1a 64 over their little-endian bytes.
pub const fn combine(hashes: &[u64]) -> u64 {
    let mut h = FNV_OFFSET;
    let mut i = 0;
    while i < hashes.len() {
        h = fnv(h, &hashes[i].to_le_bytes());
        i += 1;
    }
    h
}

/// Define `SOURCE_HASH` (this crate's sources, from its build script's [`bake`]) and `CODE_HASH`
/// (combined with the `CODE_HASH` of each psnn crate named, i.e. its direct psnn dependencies).
#[macro_export]
macro_rules! code_version {
    ($($dep:ident),* $(,)?) => {
        /// Content hash of this crate's own sources, baked in by its build script.
        pub const SOURCE_HASH: u64 = $crate::parse_hex(env!("PSNN_SOURCE_HASH"));
        /// This crate's code version: [`SOURCE_HASH`] combined with the `CODE_HASH` of each psnn
        /// crate it depends on (and so, through theirs, its whole dependency closure).
        pub const CODE_HASH: u64 = $crate::combine(&[SOURCE_HASH, $($dep::CODE_HASH),*]);
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_hex_reads_what_bake_writes() {
        for v in [0u64, 1, 0xdead_beef_0123_4567, u64::MAX] {
            assert_eq!(parse_hex(&format!("{v:016x}")), v);
        }
    }

    #[test]
    fn combine_depends_on_every_hash_and_their_order() {
        let (a, b) = (combine(&[1, 2]), combine(&[2, 1]));
        assert_ne!(a, b);
        assert_ne!(a, combine(&[1, 3]));
        assert_ne!(combine(&[1]), combine(&[1, 0]));
        assert_eq!(a, combine(&[1, 2]));
    }

    #[test]
    fn the_hash_covers_paths_and_contents() {
        let dir = std::env::temp_dir().join(format!("psnn-build-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("src")).unwrap();
        let f = dir.join("src/lib.rs");
        std::fs::write(&f, "fn a() {}").unwrap();
        let mut all = Vec::new();
        files(&dir, &mut all);
        let h1 = hash(&dir, &all);
        std::fs::write(&f, "fn b() {}").unwrap();
        let h2 = hash(&dir, &all);
        let g = dir.join("src/main.rs");
        std::fs::rename(&f, &g).unwrap();
        let h3 = hash(&dir, &[g]);
        assert!(h1 != h2 && h2 != h3 && h1 != h3);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
