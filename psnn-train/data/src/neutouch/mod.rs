//! Reading (and writing) NeuTouch data in the published VT-SNN layout.
//!
//! A benchmark folder holds one dataset folder per task (default `containers/`, `objects/`,
//! `slip/`, each overridable). A dataset folder holds `tact.pt` (float32 `[N, 78, 2, T]`, torch's
//! zip or legacy format) and/or per-sample `{idx}_tact.npy` (uint8 `[78, 2, T]`), plus the split files
//! `train_80_20_{k}.txt` / `test_80_20_{k}.txt` (`idx<TAB>label`). Samples are cropped to the first
//! `crop` steps and flattened to 156 channels `taxel * 2 + polarity`. When both `tact.pt` and `.npy`
//! files exist, `tact.pt` is read.

mod error;
pub mod pickle;
pub mod torch;
mod write;

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};

pub use error::{LoadError, LoadErrorKind};
pub use write::write_benchmark;

use super::{Benchmark, DataSource, Sample, SpikeTrain, TaskData, N_CHANNELS, N_TAXELS, T_DEFAULT};

/// One task's dataset folder.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskFolder {
    /// Task name (`containers`, `objects`, `slip`).
    pub name: String,
    /// Folder name inside the benchmark folder.
    pub folder: String,
    /// Number of classes (20 / 36 / 2).
    pub n_classes: usize,
}

/// Where and how to load a benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct NeuTouchConfig {
    /// The benchmark folder.
    pub root: PathBuf,
    /// Tasks in order.
    pub tasks: Vec<TaskFolder>,
    /// Timesteps kept (the first `crop`).
    pub crop: usize,
    /// Split fold k (files `*_80_20_{k}.txt`).
    pub split: u32,
}

impl NeuTouchConfig {
    /// The paper's setting: Container, Object, Slip from `containers/`, `objects/`, `slip/`,
    /// first 150 steps, fold 1.
    pub fn new(root: impl Into<PathBuf>) -> Self {
        let tasks = [("containers", 20), ("objects", 36), ("slip", 2)]
            .iter()
            .map(|&(n, k)| TaskFolder {
                name: n.into(),
                folder: n.into(),
                n_classes: k,
            })
            .collect();
        Self {
            root: root.into(),
            tasks,
            crop: T_DEFAULT,
            split: 1,
        }
    }

    /// Read task `name` from another folder name.
    pub fn with_folder(mut self, name: &str, folder: &str) -> Self {
        if let Some(t) = self.tasks.iter_mut().find(|t| t.name == name) {
            t.folder = folder.into();
        }
        self
    }
}

/// Load every configured task.
pub fn load_benchmark(cfg: &NeuTouchConfig) -> Result<Benchmark, LoadError> {
    let tasks = cfg
        .tasks
        .iter()
        .map(|t| {
            load_task(
                &cfg.root.join(&t.folder),
                &t.name,
                t.n_classes,
                cfg.crop,
                cfg.split,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Benchmark {
        source: DataSource::NeuTouch {
            path: cfg.root.clone(),
            split: cfg.split,
        },
        tasks,
    })
}

/// One parsed split file: (line number, index, label) in file order.
type Split = Vec<(usize, usize, usize)>;

fn read_split(path: &Path) -> Result<Split, LoadError> {
    let text = fs::read_to_string(path).map_err(|e| io_error(path, e))?;
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        let bad = || {
            LoadError::new(
                path,
                LoadErrorKind::SplitLine {
                    line: i + 1,
                    text: raw.to_string(),
                },
            )
        };
        let mut parts = line.split_whitespace();
        let (Some(a), Some(b), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad());
        };
        let index: usize = a.parse().map_err(|_| bad())?;
        // Labels are sometimes written as floats ("3.0") by numpy.savetxt.
        let label: usize = match b.parse::<usize>() {
            Ok(l) => l,
            Err(_) => match b.parse::<f64>() {
                Ok(f) if f >= 0.0 && f.fract() == 0.0 => f as usize,
                _ => return Err(bad()),
            },
        };
        if !seen.insert(index) {
            return Err(LoadError::new(
                path,
                LoadErrorKind::DuplicateIndex { line: i + 1, index },
            ));
        }
        out.push((i + 1, index, label));
    }
    Ok(out)
}

fn io_error(path: &Path, e: std::io::Error) -> LoadError {
    if e.kind() == std::io::ErrorKind::NotFound {
        LoadError::new(path, LoadErrorKind::Missing)
    } else {
        LoadError::new(path, LoadErrorKind::Io(e.to_string()))
    }
}

/// Where the samples of a folder come from.
enum Source {
    /// The whole tensor `[N, 78, 2, T]` from `tact.pt`.
    Tensor {
        path: PathBuf,
        n: usize,
        t: usize,
        data: Vec<f32>,
    },
    /// Per-sample files; `n` = highest index present + 1.
    Npy { dir: PathBuf, n: usize },
}

fn open_source(dir: &Path) -> Result<Source, LoadError> {
    if !dir.is_dir() {
        return Err(LoadError::new(dir, LoadErrorKind::Missing));
    }
    let pt = dir.join("tact.pt");
    if pt.is_file() {
        let bytes = fs::read(&pt).map_err(|e| io_error(&pt, e))?;
        let t = torch::read_tensor(&bytes).map_err(|e| torch_error(&pt, e))?;
        if t.shape.len() != 4 || t.shape[1] != N_TAXELS || t.shape[2] != 2 {
            return Err(LoadError::new(
                &pt,
                LoadErrorKind::Shape {
                    expected: "[N, 78, 2, T]".into(),
                    found: t.shape,
                },
            ));
        }
        return Ok(Source::Tensor {
            path: pt,
            n: t.shape[0],
            t: t.shape[3],
            data: t.data,
        });
    }
    let mut n = 0;
    let mut any = false;
    for entry in fs::read_dir(dir).map_err(|e| io_error(dir, e))? {
        let name = entry.map_err(|e| io_error(dir, e))?.file_name();
        if let Some(idx) = name
            .to_str()
            .and_then(|s| s.strip_suffix("_tact.npy"))
            .and_then(|s| s.parse::<usize>().ok())
        {
            n = n.max(idx + 1);
            any = true;
        }
    }
    if !any {
        return Err(LoadError::new(
            dir,
            LoadErrorKind::Format(
                "no sample data: neither tact.pt nor {idx}_tact.npy files".into(),
            ),
        ));
    }
    Ok(Source::Npy {
        dir: dir.to_path_buf(),
        n,
    })
}

fn torch_error(path: &Path, e: String) -> LoadError {
    if let Some(rest) = e.strip_prefix("dtype: ") {
        let found = rest.rsplit("found ").next().unwrap_or(rest).to_string();
        return LoadError::new(
            path,
            LoadErrorKind::Dtype {
                expected: "float32 (torch.FloatStorage)",
                found,
            },
        );
    }
    LoadError::new(path, LoadErrorKind::Format(e))
}

/// Read sample `idx` as `[78, 2, T]` f32 values and T.
fn read_sample(src: &Source, idx: usize) -> Result<(PathBuf, usize, Vec<f32>), LoadError> {
    match src {
        Source::Tensor { path, t, data, .. } => {
            let len = N_TAXELS * 2 * t;
            Ok((path.clone(), *t, data[idx * len..(idx + 1) * len].to_vec()))
        }
        Source::Npy { dir, .. } => {
            let path = dir.join(format!("{idx}_tact.npy"));
            let (t, v) = read_npy(&path)?;
            Ok((path, t, v))
        }
    }
}

/// Read one `uint8 [78, 2, T]` sample file.
pub fn read_npy(path: &Path) -> Result<(usize, Vec<f32>), LoadError> {
    let bytes = fs::read(path).map_err(|e| io_error(path, e))?;
    let npy = npyz::NpyFile::new(&bytes[..]).map_err(|e| {
        LoadError::new(path, LoadErrorKind::Format(format!("not a .npy file: {e}")))
    })?;
    let shape: Vec<usize> = npy.shape().iter().map(|&d| d as usize).collect();
    if shape.len() != 3 || shape[0] != N_TAXELS || shape[1] != 2 {
        return Err(LoadError::new(
            path,
            LoadErrorKind::Shape {
                expected: "[78, 2, T]".into(),
                found: shape,
            },
        ));
    }
    let dtype = npy.dtype().descr().trim_matches('\'').to_string();
    if !matches!(dtype.as_str(), "|u1" | "<u1" | ">u1" | "|b1") {
        return Err(LoadError::new(
            path,
            LoadErrorKind::Dtype {
                expected: "uint8 (|u1)",
                found: dtype,
            },
        ));
    }
    if npy.order() != npyz::Order::C {
        return Err(LoadError::new(
            path,
            LoadErrorKind::Format("Fortran-order arrays are not supported".into()),
        ));
    }
    let v: Vec<u8> = npy
        .into_vec()
        .map_err(|e| LoadError::new(path, LoadErrorKind::Format(format!("bad .npy data: {e}"))))?;
    Ok((shape[2], v.into_iter().map(f32::from).collect()))
}

/// Turn `[78, 2, T]` values into a cropped `[crop, 156]` spike train, checking they are 0/1.
fn to_spikes(
    path: &Path,
    sample: usize,
    t: usize,
    v: &[f32],
    crop: usize,
) -> Result<SpikeTrain, LoadError> {
    if t < crop {
        return Err(LoadError::new(
            path,
            LoadErrorKind::TooShort { steps: t, crop },
        ));
    }
    let mut dense = vec![0u8; crop * N_CHANNELS];
    for taxel in 0..N_TAXELS {
        for pol in 0..2 {
            let row = &v[(taxel * 2 + pol) * t..(taxel * 2 + pol + 1) * t];
            for (step, &x) in row.iter().enumerate() {
                if x != 0.0 && x != 1.0 {
                    return Err(LoadError::new(
                        path,
                        LoadErrorKind::NotBinary {
                            value: x,
                            sample,
                            taxel,
                            polarity: pol,
                            step,
                        },
                    ));
                }
                if step < crop && x == 1.0 {
                    dense[step * N_CHANNELS + taxel * 2 + pol] = 1;
                }
            }
        }
    }
    Ok(SpikeTrain::from_dense(crop, N_CHANNELS, &dense))
}

/// Load one task from its dataset folder.
pub fn load_task(
    dir: &Path,
    name: &str,
    n_classes: usize,
    crop: usize,
    split: u32,
) -> Result<TaskData, LoadError> {
    let src = open_source(dir)?;
    let train_path = dir.join(format!("train_80_20_{split}.txt"));
    let test_path = dir.join(format!("test_80_20_{split}.txt"));
    let train = read_split(&train_path)?;
    let test = read_split(&test_path)?;
    let n = match &src {
        Source::Tensor { n, .. } | Source::Npy { n, .. } => *n,
    };
    if n_classes == 0 || n % n_classes != 0 {
        let p = match &src {
            Source::Tensor { path, .. } => path.clone(),
            Source::Npy { dir, .. } => dir.clone(),
        };
        return Err(LoadError::new(
            p,
            LoadErrorKind::UnevenClasses {
                n_samples: n,
                n_classes,
            },
        ));
    }
    let per_class = n / n_classes;
    for (path, split) in [(&train_path, &train), (&test_path, &test)] {
        for &(line, index, label) in split.iter() {
            if index >= n {
                return Err(LoadError::new(
                    path,
                    LoadErrorKind::IndexOutOfRange {
                        line,
                        index,
                        n_samples: n,
                    },
                ));
            }
            if label >= n_classes {
                return Err(LoadError::new(
                    path,
                    LoadErrorKind::LabelOutOfRange {
                        line,
                        label,
                        n_classes,
                    },
                ));
            }
            if label != index / per_class {
                return Err(LoadError::new(
                    path,
                    LoadErrorKind::LabelMismatch {
                        line,
                        index,
                        label,
                        expected: index / per_class,
                    },
                ));
            }
        }
    }
    let test_set: HashSet<usize> = test.iter().map(|s| s.1).collect();
    if let Some(&(_, index, _)) = train.iter().find(|s| test_set.contains(&s.1)) {
        return Err(LoadError::new(
            &train_path,
            LoadErrorKind::InBothSplits {
                index,
                test_file: test_path,
            },
        ));
    }
    let load = |split: &Split| -> Result<Vec<Sample>, LoadError> {
        split
            .iter()
            .map(|&(_, index, label)| {
                let (path, t, v) = read_sample(&src, index)?;
                Ok(Sample {
                    spikes: to_spikes(&path, index, t, &v, crop)?,
                    label: label as u16,
                    index: index as u32,
                })
            })
            .collect()
    };
    Ok(TaskData {
        name: name.to_string(),
        n_classes,
        train: load(&train)?,
        test: load(&test)?,
    })
}

#[cfg(test)]
mod tests;
