//! The on-disk cache of finished runs: an interrupted `psnn-cli eval` resumes where it stopped.
//!
//! A run is stored under a key made of everything that determines its result — method, seed, the
//! full configuration, the data source and the code version (crate version + a content hash of the
//! sources the method depends on, baked in at build time). A cached run is reused only when the whole key matches exactly (the file holds the key,
//! the file name only a hash of it); anything else is recomputed. Files are written atomically, so
//! a crash never leaves a half-written entry that could be mistaken for a result.

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The code version baked in at build time (`CARGO_PKG_VERSION` + `git describe`-like commit id).
pub fn code_version() -> String {
    format!("{}+{}", env!("CARGO_PKG_VERSION"), env!("PSNN_GIT_COMMIT"))
}

/// The version of the code a run of `method` depends on, for its cache key: the crate version and a
/// content hash of the sources (psnn-train's and psnn-core's `.rs` files and `Cargo.lock`; for the
/// ANN baselines without psnn-core, the PSNN trainer and its device/export paths, which they never
/// call). Unlike the git
/// commit, it survives commits that change only documentation or the other family of methods.
pub fn run_code_version(method: psnn_cl::method::MethodId) -> String {
    let src = if method.family() == psnn_cl::method::Family::Ann {
        env!("PSNN_SRC_HASH_ANN")
    } else {
        env!("PSNN_SRC_HASH")
    };
    format!(
        "{}+src:{src}+kernels:{:016x}+cl:{:016x}",
        env!("CARGO_PKG_VERSION"),
        psnn_kernels::CODE_HASH,
        psnn_cl::CODE_HASH
    )
}

/// Everything that determines a run's result.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunKey {
    /// Method name.
    pub method: String,
    /// Run seed.
    pub seed: u64,
    /// The method and protocol configuration, serialised (e.g. its `Debug` or JSON form).
    pub config: String,
    /// Where the data came from (`DataSource` display) plus its task order.
    pub data: String,
    /// [`run_code_version`] of the build that computed the run.
    pub code: String,
}

impl RunKey {
    /// FNV-1a 64 of the key's JSON: a stable file name (collisions are caught by the key check).
    pub fn hash(&self) -> u64 {
        let text = serde_json::to_string(self).unwrap_or_default();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    }
}

#[derive(Serialize, Deserialize)]
struct Entry<T> {
    key: RunKey,
    run: T,
}

/// A folder of cached runs.
#[derive(Clone, Debug)]
pub struct RunCache {
    dir: PathBuf,
}

impl RunCache {
    /// A cache in `dir` (created on first write).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &RunKey) -> PathBuf {
        let method: String = key
            .method
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        self.dir.join(format!(
            "{method}-seed{}-{:016x}.json",
            key.seed,
            key.hash()
        ))
    }

    /// The cached run for `key`, if one with exactly this key exists and parses.
    pub fn get<T: DeserializeOwned>(&self, key: &RunKey) -> Option<T> {
        let text = std::fs::read_to_string(self.path(key)).ok()?;
        let entry: Entry<T> = serde_json::from_str(&text).ok()?;
        (entry.key == *key).then_some(entry.run)
    }

    /// Store `run` under `key` (atomically: temp file + rename).
    pub fn put<T: Serialize>(&self, key: &RunKey, run: &T) -> std::io::Result<()> {
        std::fs::create_dir_all(&self.dir)?;
        let path = self.path(key);
        let tmp = path.with_extension(format!("json.tmp{}", std::process::id()));
        let text = serde_json::to_string_pretty(&Entry {
            key: key.clone(),
            run,
        })
        .map_err(std::io::Error::other)?;
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, &path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(seed: u64) -> RunKey {
        RunKey {
            method: "psnn-vcl".into(),
            seed,
            config: "epochs=50".into(),
            data: "synthetic seed 0".into(),
            code: code_version(),
        }
    }

    #[test]
    fn stores_and_returns_only_exact_key_matches() {
        let dir = std::env::temp_dir().join(format!("psnn-cache-test-{}", std::process::id()));
        let c = RunCache::new(&dir);
        assert_eq!(c.get::<Vec<f64>>(&key(1)), None);
        c.put(&key(1), &vec![0.5, 0.25]).unwrap();
        assert_eq!(c.get::<Vec<f64>>(&key(1)), Some(vec![0.5, 0.25]));
        assert_eq!(c.get::<Vec<f64>>(&key(2)), None);
        let mut other = key(1);
        other.config = "epochs=49".into();
        assert_eq!(c.get::<Vec<f64>>(&other), None);
        // A corrupted entry is a miss, not an error.
        std::fs::write(c.path(&key(1)), "{ not json").unwrap();
        assert_eq!(c.get::<Vec<f64>>(&key(1)), None);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_colliding_file_with_another_key_is_not_reused() {
        let dir = std::env::temp_dir().join(format!("psnn-cache-test2-{}", std::process::id()));
        let c = RunCache::new(&dir);
        c.put(&key(3), &1u32).unwrap();
        // Pretend key(4)'s file holds key(3)'s entry.
        std::fs::copy(c.path(&key(3)), c.path(&key(4))).unwrap();
        assert_eq!(c.get::<u32>(&key(4)), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
