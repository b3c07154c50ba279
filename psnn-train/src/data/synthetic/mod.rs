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
//! # What it simulates
//! Two 39-taxel pads on a staggered 2-D grid, per-taxel gains spatially clustered with an 80× max/min
//! spread before saturation ([`sensor`]). A grasp: silence, contact at bin ≈ 80–106 (class mean,
//! ±5 bins jitter), a squeeze burst whose length grows with softness, decay (longer for heavier
//! content), hold events, and a second-finger contact that lags the first by 1 + 10 × fill (bins).
//! Containers: the container gives the contact map (bottle band, short tuna can, flat carton
//! face, wide coffee can) and the loudness (the soft carton ≈ 2–4× the events of the rigid ones);
//! the fill level acts weakly on counts (hold rate, and on soft walls a stiffer region below the
//! liquid line) and mostly in time (second-contact lag, decay, phase-locked slosh pushes whose
//! period shortens with depth). Objects: a 4 (patch kind) × 3 × 3 (position) design with random
//! size, angle, stiffness, loudness (some almost silent) and mass. Slip (1 ms bins): a held brick,
//! then either a short symmetric stick-slip shear burst on the rim (stable) or a growing,
//! torque-induced shear strongest on one finger, sweeping inward from the far rim (rotate).
//! Trial-to-trial jitter of timing, placement, size, gain and session drift, background noise
//! ([`SyntheticConfig::difficulty`] scales all of it), polarity-1 : polarity-0 ≈ 1.8–1.9.
//!
//! # Measured (seed 0, difficulty 1; `psnn-cli data-stats --probe`)
//! | | Container | Object | Slip | real data (reference) |
//! |---|---|---|---|---|
//! | density | 4.7 % | 2.9 % | 1.9 % | ≈ 7.5 % (v0 containers, first 150 bins); 2–13 % overall |
//! | active/bin before contact (bins 0–60) | 0.2 | 0.2 | — | silent |
//! | onset bin (≥ 10 active), mean (range) | 89 (67–109) | 95 (71–126) | 49 ms (17–78) | ≈ 75–110 |
//! | burst peak, active/bin (onset-aligned) | 42 | 31 | 11 | ≈ 30–48 |
//! | bins ≥ 30 active in the 40 after onset | 11.5 | 9.2 | 0 | ≈ 10–25 |
//! | active/bin 30–45 bins after onset | 8.0 | 4.2 | 3.5 | ≈ 0–8 |
//! | polarity 1 : 0 | 1.88 | 1.83 | 1.78 | ≈ 2 |
//! | per-taxel spikes p95/p5 | 9.9× | 8.0× | 46× | ≈ 15× |
//!
//! Matching the per-bin profile (silent until ≈ bin 90, a 10–25-bin burst, 0–8/bin after) caps the
//! density of the first 150 bins at ≈ 5 %: the reference's 7.5 % comes from single-finger v0
//! recordings and cannot hold together with that profile. 194 of the 900 Object samples (mostly
//! the quietest objects) never reach 10 active entries in a bin.
//!
//! Calibration probes (multinomial logistic regression, [`crate::probe`]; trained on 80 % of each
//! training split, accuracy on the other 20 %, test splits untouched):
//!
//! | features | Container | Object | Slip |
//! |---|---|---|---|
//! | per-channel spike counts, seeds 0 / 1 / 2 | 60.0 / 60.8 / 56.7 % | 73.6 / 77.1 / 74.3 % | 75.0 / 75.0 / 87.5 % |
//! | counts + onset-aligned activity per (pad, polarity), seeds 0 / 1 / 2 | 85.8 / 78.3 / 77.5 % | 84.7 / 82.6 / 80.6 % | 93.8 / 81.2 / 87.5 % |
//! | counts, difficulty 0.5 / 2 (seed 0) | 75.0 / 40.0 % | 97.2 / 25.0 % | 93.8 / 50.0 % |
//!
//! Container identity is ≈ 100 % for the count probe; its errors are fill levels of the rigid cans
//! (≈ chance) and, less, of the soft containers. The temporal cues lift the onset-aligned probe,
//! which is a lower bound of what a temporal network can use. Slip validation sets have 16 samples
//! (±10 %).
//!
//! Forgetting check with a non-spiking stand-in ([`crate::probe::mlp`]: shared 64-unit ReLU trunk
//! on the onset-aligned features, one head per task, 30 epochs per task, batch 20, Adam 1e-3;
//! validation splits; `psnn-cli data-stats --mlp`), seeds 0 / 1 / 2:
//!
//! | | Container | Object | Slip |
//! |---|---|---|---|
//! | right after learning the task | 90.8 / 82.5 / 80.8 % | 85.4 / 79.2 / 82.6 % | 81.2 / 62.5 / 87.5 % |
//! | after the whole sequence (naive) | 57.5 / 56.7 / 52.5 % | 84.0 / 76.4 / 82.6 % | — |
//! | joint training | 89.2 / 84.2 / 78.3 % | 84.7 / 77.8 / 82.6 % | 100 / 75.0 / 87.5 % |
//!
//! Naive sequential training loses 25–33 points of Container (Avalanche forgetting 14–17 points
//! averaged over the first two tasks; BWT −9.4 to −11.6 in the paper's /T form). Not measured here:
//! the spiking networks themselves (target 90–97 % per task when trained jointly) — that needs the
//! trainers; the MLP stand-in's joint accuracy (78–92 %) is a rough lower reference.
//!
//! Generation of all three datasets (1800 samples): ≈ 0.2–0.4 s on 2 shared cores (rayon over
//! samples).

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
                mix(&[cfg.seed, 0x0005_b117, k as u64]),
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
