//! The built-in synthetic NeuTouch-like benchmark (the default data source when no recordings are
//! given): same shapes and counts as the paper's Table I, generated from a physical caricature of
//! the grasps (see [`scenes`]) on a simulated pair of 39-taxel pads (see [`sensor`]).
//!
//! | task | classes | per class | train/test | T (bin) |
//! |---|---|---|---|---|
//! | `containers` | 20 = 4 containers × 5 fill levels | 40 | 640/160 | 150 (20 ms) |
//! | `objects` | 36 | 25 | 720/180 | 150 (20 ms) |
//! | `slip` | 2 (stable, rotate) | 50 | 80/20 | 150 (1 ms) |
//!
//! Samples are numbered class by class (`label == index / per_class`), as in the published files,
//! and split 80/20 stratified. Everything is a pure function of [`SyntheticConfig`]: each sample
//! draws from its own generator seeded by (seed, task, index), so generation runs in parallel and
//! is bit-for-bit reproducible.
//!
//! Calibration (difficulty 1, seed 0; `psnn-cli data-stats --probe`): see the crate README section
//! "Synthetic benchmark" for the measured activity profile and the linear-probe accuracies.

pub mod render;
pub mod scenes;
pub mod sensor;

use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;
use rayon::prelude::*;

use super::{Benchmark, DataSource, Sample, TaskData, T_DEFAULT};
use scenes::{container_class, grasp_trial, object_class, slip_trial};
use sensor::Sensor;

/// Knobs of the synthetic benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntheticConfig {
    /// Seed of everything (sensor gains, object shapes, trials, splits).
    pub seed: u64,
    /// Scales trial-to-trial jitter (timing, position, gain) and background noise; 1.0 = calibrated.
    pub difficulty: f32,
    /// Timesteps per sample (bins of 20 ms for Container/Object, 1 ms for Slip).
    pub n_steps: usize,
    /// Samples per class for every task; `None` = Table I (40 / 25 / 50). Small values make fast
    /// test benchmarks (still split 80/20 per class, at least one test sample per class).
    pub per_class: Option<usize>,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            difficulty: 1.0,
            n_steps: T_DEFAULT,
            per_class: None,
        }
    }
}

/// The three tasks: name, classes, samples per class (Table I).
pub const TASKS: [(&str, usize, usize); 3] =
    [("containers", 20, 40), ("objects", 36, 25), ("slip", 2, 50)];

/// Background (spontaneous) event probability per entry at difficulty 1.
const BACKGROUND: f32 = 0.0015;

/// SplitMix64-style mixing of a list of words into one seed.
pub(crate) fn mix(words: &[u64]) -> u64 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for &w in words {
        h ^= w;
        h = h.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = h;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h = z ^ (z >> 31);
    }
    h
}

/// Generate the three-task benchmark (Container → Object → Slip).
pub fn generate(cfg: &SyntheticConfig) -> Benchmark {
    let tasks = TASKS
        .iter()
        .enumerate()
        .map(|(k, &(name, n_classes, per_class))| {
            let per_class = cfg.per_class.unwrap_or(per_class);
            let samples = generate_samples(cfg, k, n_classes, per_class);
            let (train, test) = stratified_split(
                samples,
                n_classes,
                0.2,
                mix(&[cfg.seed, 0x5b11_7, k as u64]),
            );
            TaskData {
                name: name.to_string(),
                n_classes,
                train,
                test,
            }
        })
        .collect();
    Benchmark {
        source: DataSource::Synthetic {
            seed: cfg.seed,
            difficulty: cfg.difficulty,
        },
        tasks,
    }
}

/// All samples of task `k` in index order (class by class).
fn generate_samples(
    cfg: &SyntheticConfig,
    k: usize,
    n_classes: usize,
    per_class: usize,
) -> Vec<Sample> {
    let sensor = Sensor::new(cfg.seed);
    let d = cfg.difficulty.max(0.0);
    let classes: Vec<_> = (0..n_classes)
        .map(|c| match k {
            0 => Some(container_class(c)),
            1 => Some(object_class(cfg.seed, c)),
            _ => None,
        })
        .collect();
    (0..n_classes * per_class)
        .into_par_iter()
        .map(|idx| {
            let label = idx / per_class;
            let mut rng =
                Xoshiro256PlusPlus::seed_from_u64(mix(&[cfg.seed, 0x7a5c, k as u64, idx as u64]));
            let comps = match &classes[label] {
                Some(cls) => grasp_trial(&sensor, cls, cfg.n_steps, d, &mut rng),
                None => slip_trial(&sensor, label == 1, cfg.n_steps, d, &mut rng),
            };
            let spikes =
                render::render(&mut rng, cfg.n_steps, &sensor.gain, &comps, BACKGROUND * d);
            Sample {
                spikes,
                label: label as u16,
                index: idx as u32,
            }
        })
        .collect()
}

/// Stratified split: per class, a seeded shuffle, the first `round(frac · n)` (at least 1 when the
/// class has ≥ 2 samples) go to the second set. Both outputs are sorted by sample index.
pub(crate) fn stratified_split(
    samples: Vec<Sample>,
    n_classes: usize,
    frac: f64,
    seed: u64,
) -> (Vec<Sample>, Vec<Sample>) {
    use rand::seq::SliceRandom;
    let mut by_class: Vec<Vec<Sample>> = vec![Vec::new(); n_classes.max(1)];
    for s in samples {
        let c = (s.label as usize).min(n_classes.max(1) - 1);
        by_class[c].push(s);
    }
    let (mut keep, mut held) = (Vec::new(), Vec::new());
    for (c, mut group) in by_class.into_iter().enumerate() {
        group.sort_by_key(|s| s.index);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(mix(&[seed, c as u64]));
        group.shuffle(&mut rng);
        let n = group.len();
        let mut n_held = (frac * n as f64).round() as usize;
        if n >= 2 && frac > 0.0 {
            n_held = n_held.clamp(1, n - 1);
        }
        for (i, s) in group.into_iter().enumerate() {
            if i < n_held {
                held.push(s);
            } else {
                keep.push(s);
            }
        }
    }
    keep.sort_by_key(|s| s.index);
    held.sort_by_key(|s| s.index);
    (keep, held)
}

#[cfg(test)]
mod tests;
