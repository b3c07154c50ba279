//! Calibration probe: multinomial logistic regression on spike-count features.
//!
//! A linear read-out of per-channel spike counts is the simplest thing that can exploit "which
//! taxels fire and how much". The synthetic benchmark is calibrated so that this probe does NOT
//! solve every task (the temporal structure — onset, decay, slosh, slip sweep — carries the rest),
//! while a probe on counts in time bands (a crude temporal model) does much better.
//!
//! Dev-only code of psnn-data, shared by the calibration tests (`tests/calibration.rs`) and the
//! `calibrate` example; each uses a part of it.
#![allow(dead_code)]

pub mod mlp;

use rayon::prelude::*;

use psnn_cl::optim::{Adam, AdamConfig};
use psnn_data::stats::ONSET_THRESHOLD;
use psnn_data::{Benchmark, Sample, TaskData, N_TAXELS};

/// Which features the probe reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProbeFeatures {
    /// Spike count of each of the 156 channels over the whole window.
    ChannelCounts,
    /// Spike count of each channel in each of `n` equal time bands.
    Bands(usize),
    /// Channel counts plus, per (pad, polarity), the activity in `bands` bands of `width` bins
    /// aligned on the sample's own onset (first bin with ≥ `ONSET_THRESHOLD` active entries).
    /// A linear stand-in for what a temporal network can pick up (durations, decay, slosh).
    OnsetAligned { bands: usize, width: usize },
}

/// Probe hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeConfig {
    pub features: ProbeFeatures,
    /// Full-batch Adam iterations.
    pub iters: usize,
    /// Learning rate.
    pub lr: f32,
    /// L2 penalty on the weights (mean loss + l2/2 · |W|²).
    pub l2: f32,
}

impl Default for ProbeConfig {
    fn default() -> Self {
        Self {
            features: ProbeFeatures::ChannelCounts,
            iters: 300,
            lr: 0.05,
            l2: 1e-3,
        }
    }
}

impl ProbeConfig {
    /// The calibration's second probe: channel counts plus onset-aligned activity in 20 bands of 3
    /// bins.
    pub fn onset_aligned() -> Self {
        Self {
            features: ProbeFeatures::OnsetAligned {
                bands: 20,
                width: 3,
            },
            ..Self::default()
        }
    }
}

/// Feature vector of one sample: `ln(1 + count)`.
pub fn features(s: &Sample, f: ProbeFeatures) -> Vec<f32> {
    let c = s.spikes.n_channels();
    let t_len = s.spikes.n_steps();
    let bands = match f {
        ProbeFeatures::ChannelCounts | ProbeFeatures::OnsetAligned { .. } => 1,
        ProbeFeatures::Bands(n) => n.max(1),
    };
    let mut v = vec![0.0f32; c * bands];
    for t in 0..t_len {
        let b = (t * bands / t_len.max(1)).min(bands - 1);
        for &ch in s.spikes.active(t) {
            v[b * c + ch as usize] += 1.0;
        }
    }
    if let ProbeFeatures::OnsetAligned { bands, width } = f {
        let onset = (0..t_len)
            .find(|&t| s.spikes.active(t).len() >= ONSET_THRESHOLD)
            .unwrap_or(0);
        let mut g = vec![0.0f32; 4 * bands];
        for (b, band) in g.chunks_mut(4).enumerate() {
            for t in onset + b * width..(onset + (b + 1) * width).min(t_len) {
                for &ch in s.spikes.active(t) {
                    let pad = usize::from(ch as usize / 2 >= N_TAXELS / 2);
                    band[pad * 2 + ch as usize % 2] += 1.0;
                }
            }
        }
        v.extend(g);
    }
    v.iter_mut().for_each(|x| *x = x.ln_1p());
    v
}

/// Train the probe on `task.train` and return its accuracy on `task.test` (NaN if either is empty).
pub fn probe_accuracy(task: &TaskData, cfg: &ProbeConfig) -> f64 {
    if task.test.is_empty() {
        return f64::NAN;
    }
    let pred = probe_predict(task, cfg);
    if pred.is_empty() {
        return f64::NAN;
    }
    let correct = pred
        .iter()
        .zip(&task.test)
        .filter(|(p, s)| **p == s.label)
        .count();
    correct as f64 / task.test.len() as f64
}

/// Train the probe on `task.train` and predict the labels of `task.test` (empty if no training data).
pub fn probe_predict(task: &TaskData, cfg: &ProbeConfig) -> Vec<u16> {
    let xs: Vec<Vec<f32>> = task
        .train
        .par_iter()
        .map(|s| features(s, cfg.features))
        .collect();
    let xt: Vec<Vec<f32>> = task
        .test
        .par_iter()
        .map(|s| features(s, cfg.features))
        .collect();
    if xs.is_empty() {
        return Vec::new();
    }
    let dim = xs[0].len();
    // Standardise with training statistics only.
    let mut mean = vec![0.0f32; dim];
    let mut sd = vec![0.0f32; dim];
    for x in &xs {
        for (m, v) in mean.iter_mut().zip(x) {
            *m += v / xs.len() as f32;
        }
    }
    for x in &xs {
        for ((s, v), m) in sd.iter_mut().zip(x).zip(&mean) {
            *s += (v - m).powi(2) / xs.len() as f32;
        }
    }
    sd.iter_mut().for_each(|s| *s = s.sqrt().max(1e-3));
    let norm = |x: &[f32]| -> Vec<f32> {
        x.iter()
            .zip(&mean)
            .zip(&sd)
            .map(|((v, m), s)| (v - m) / s)
            .collect()
    };
    let xs: Vec<Vec<f32>> = xs.iter().map(|x| norm(x)).collect();
    let xt: Vec<Vec<f32>> = xt.iter().map(|x| norm(x)).collect();
    let ys: Vec<usize> = task.train.iter().map(|s| s.label as usize).collect();
    let k = task.n_classes;
    let stride = dim + 1;
    let mut w = vec![0.0f32; k * stride];
    let mut opt = Adam::new(
        w.len(),
        AdamConfig {
            lr: cfg.lr,
            ..AdamConfig::default()
        },
    );
    let n = xs.len() as f32;
    for _ in 0..cfg.iters {
        let grad = xs
            .par_iter()
            .zip(&ys)
            .fold(
                || vec![0.0f32; k * stride],
                |mut g, (x, &y)| {
                    let p = softmax(&logits(&w, x, k, stride));
                    for c in 0..k {
                        let e = (p[c] - if c == y { 1.0 } else { 0.0 }) / n;
                        let row = &mut g[c * stride..(c + 1) * stride];
                        for (gj, xj) in row.iter_mut().zip(x) {
                            *gj += e * xj;
                        }
                        row[dim] += e;
                    }
                    g
                },
            )
            .reduce(
                || vec![0.0f32; k * stride],
                |mut a, b| {
                    a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                    a
                },
            );
        let mut grad = grad;
        for c in 0..k {
            for j in 0..dim {
                grad[c * stride + j] += cfg.l2 * w[c * stride + j];
            }
        }
        opt.step(&mut w, &grad);
    }
    xt.iter()
        .map(|x| argmax(&logits(&w, x, k, stride)) as u16)
        .collect()
}

/// Probe accuracy of every task on a stratified validation carve-out of its training split
/// (`frac` held out), never touching the test split.
pub fn calibrate(bench: &Benchmark, frac: f64, seed: u64, cfg: &ProbeConfig) -> Vec<(String, f64)> {
    bench
        .tasks
        .iter()
        .map(|t| {
            (
                t.name.clone(),
                probe_accuracy(&t.split_validation(frac, seed).0, cfg),
            )
        })
        .collect()
}

fn logits(w: &[f32], x: &[f32], k: usize, stride: usize) -> Vec<f32> {
    (0..k)
        .map(|c| {
            let row = &w[c * stride..(c + 1) * stride];
            row[..x.len()]
                .iter()
                .zip(x)
                .map(|(a, b)| a * b)
                .sum::<f32>()
                + row[x.len()]
        })
        .collect()
}

fn softmax(z: &[f32]) -> Vec<f32> {
    let m = z.iter().cloned().fold(f32::MIN, f32::max);
    let e: Vec<f32> = z.iter().map(|v| (v - m).exp()).collect();
    let s: f32 = e.iter().sum();
    e.iter().map(|v| v / s).collect()
}

fn argmax(z: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in z.iter().enumerate() {
        if v > z[best] {
            best = i;
        }
    }
    best
}
