//! Writing a benchmark in the published layout (per-sample `.npy` + split files), atomically.

use std::fs;
use std::io::Write;
use std::path::Path;

use super::{LoadError, LoadErrorKind};
use crate::{Benchmark, N_TAXELS};

fn io(path: &Path, e: impl std::fmt::Display) -> LoadError {
    LoadError::new(path, LoadErrorKind::Io(e.to_string()))
}

/// Write `bytes` to `path` via a temporary file and a rename (readers never see a partial file;
/// no fsync per file: a generated benchmark has ~1800 of them and can simply be regenerated).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LoadError> {
    let tmp = path.with_extension("tmp-write");
    let mut f = fs::File::create(&tmp).map_err(|e| io(&tmp, e))?;
    f.write_all(bytes).map_err(|e| io(&tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| io(path, e))
}

/// Write every task of `bench` to `root/{task name}/`: `{idx}_tact.npy` (uint8 `[78, 2, T]`) per
/// sample and `train_80_20_{split}.txt` / `test_80_20_{split}.txt`.
pub fn write_benchmark(bench: &Benchmark, root: &Path, split: u32) -> Result<(), LoadError> {
    for task in &bench.tasks {
        let dir = root.join(&task.name);
        fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        for s in task.train.iter().chain(&task.test) {
            let t = s.spikes.n_steps();
            let mut v = vec![0u8; N_TAXELS * 2 * t];
            for step in 0..t {
                for &c in s.spikes.active(step) {
                    v[c as usize * t + step] = 1; // channel c = taxel*2+pol is row c of [78*2, T]
                }
            }
            let path = dir.join(format!("{}_tact.npy", s.index));
            let mut buf = Vec::new();
            {
                use npyz::WriterBuilder;
                let mut w = npyz::WriteOptions::new()
                    .default_dtype()
                    .shape(&[N_TAXELS as u64, 2, t as u64])
                    .writer(&mut buf)
                    .begin_nd()
                    .map_err(|e| io(&path, e))?;
                w.extend(v).map_err(|e| io(&path, e))?;
                w.finish().map_err(|e| io(&path, e))?;
            }
            write_atomic(&path, &buf)?;
        }
        for (kind, samples) in [("train", &task.train), ("test", &task.test)] {
            let text: String = samples
                .iter()
                .map(|s| format!("{}\t{}\n", s.index, s.label))
                .collect();
            write_atomic(
                &dir.join(format!("{kind}_80_20_{split}.txt")),
                text.as_bytes(),
            )?;
        }
    }
    Ok(())
}
