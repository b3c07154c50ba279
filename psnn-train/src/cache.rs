//! The on-disk cache of finished runs: an interrupted `psnn-cli eval` resumes where it stopped.
//!
//! A run is stored under its [`RunKey`]: everything that determines its result. A cached run is
//! reused only when the whole key matches exactly (the file holds the key, the file name only a
//! hash of it); anything else is recomputed. Files are written atomically, so a crash never leaves a
//! half-written entry that could be mistaken for a result.

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::run_key::RunKey;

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
    use crate::run_key::code_version;

    fn key(seed: u64) -> RunKey {
        RunKey {
            method: "psnn-vcl".into(),
            seed,
            config: serde_json::json!({"epochs": 50}),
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
        other.config = serde_json::json!({"epochs": 49});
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
