//! Activity statistics of a dataset, in the terms the real-data reference uses (density, active
//! entries per bin, onset, polarity balance, taxel heterogeneity), so synthetic and real data can
//! be set side by side.

use serde::Serialize;

use super::{Sample, TaskData, N_TAXELS};

/// An onset is the first bin with at least this many active entries.
pub const ONSET_THRESHOLD: usize = 10;

/// Statistics of one task (train and test samples together).
#[derive(Clone, Debug, Serialize)]
pub struct TaskStats {
    pub name: String,
    pub n_samples: usize,
    pub n_steps: usize,
    /// Fraction of (t, channel) entries that are 1.
    pub density: f64,
    /// Mean active entries per bin, averaged over samples, for every bin.
    pub active_per_bin: Vec<f64>,
    /// Peak of `active_per_bin` averaged over samples after aligning on each sample's onset
    /// (the burst height), and the mean active entries in bins 30–45 after onset (the decayed level).
    pub burst_peak: f64,
    pub post_burst: f64,
    /// Mean number of bins with ≥ 30 active entries among the 40 bins from the onset (burst length).
    pub burst_len: f64,
    /// Onset bin (first bin with ≥ [`ONSET_THRESHOLD`] active): mean, min, max over samples that have one.
    pub onset_mean: f64,
    pub onset_min: usize,
    pub onset_max: usize,
    /// Samples that never reach the onset threshold.
    pub n_silent: usize,
    /// Spikes on channel polarity 1 / polarity 0.
    pub polarity_ratio: f64,
    /// Per-taxel spike totals: 95th / 5th percentile over taxels with any spikes.
    pub taxel_spread_p95_p5: f64,
    /// Per class: mean spikes per sample and mean onset bin.
    pub class_spikes: Vec<f64>,
    pub class_onset: Vec<f64>,
}

fn onset(s: &Sample) -> Option<usize> {
    (0..s.spikes.n_steps()).find(|&t| s.spikes.active(t).len() >= ONSET_THRESHOLD)
}

/// Compute the statistics of a task.
#[allow(clippy::needless_range_loop)] // bins and taxels are physical indices
pub fn task_stats(task: &TaskData) -> TaskStats {
    let samples: Vec<&Sample> = task.train.iter().chain(&task.test).collect();
    let n = samples.len().max(1);
    let n_steps = samples
        .iter()
        .map(|s| s.spikes.n_steps())
        .max()
        .unwrap_or(0);
    let mut per_bin = vec![0.0f64; n_steps];
    let mut aligned = vec![0.0f64; n_steps];
    let mut aligned_n = vec![0usize; n_steps];
    let (mut spikes, mut entries) = (0usize, 0usize);
    let mut pol = [0usize; 2];
    let mut taxel = vec![0usize; N_TAXELS];
    let (mut onsets, mut n_silent, mut burst_len, mut n_burst) = (Vec::new(), 0, 0.0, 0);
    let mut class_spikes = vec![0.0f64; task.n_classes];
    let mut class_on = vec![(0.0f64, 0usize); task.n_classes];
    let mut class_n = vec![0usize; task.n_classes];
    for s in &samples {
        let tr = &s.spikes;
        spikes += tr.n_spikes();
        entries += tr.n_steps() * tr.n_channels();
        let c = (s.label as usize).min(task.n_classes.saturating_sub(1));
        class_spikes[c] += tr.n_spikes() as f64;
        class_n[c] += 1;
        for t in 0..tr.n_steps() {
            per_bin[t] += tr.active(t).len() as f64 / n as f64;
            for &ch in tr.active(t) {
                pol[ch as usize % 2] += 1;
                if (ch as usize) / 2 < N_TAXELS {
                    taxel[ch as usize / 2] += 1;
                }
            }
        }
        match onset(s) {
            Some(o) => {
                onsets.push(o);
                class_on[c].0 += o as f64;
                class_on[c].1 += 1;
                for t in o..tr.n_steps() {
                    aligned[t - o] += tr.active(t).len() as f64;
                    aligned_n[t - o] += 1;
                }
                let len = (o..tr.n_steps().min(o + 40))
                    .filter(|&t| tr.active(t).len() >= 30)
                    .count();
                burst_len += len as f64;
                n_burst += 1;
            }
            None => n_silent += 1,
        }
    }
    let aligned: Vec<f64> = aligned
        .iter()
        .zip(&aligned_n)
        .map(|(a, &k)| if k > 0 { a / k as f64 } else { 0.0 })
        .collect();
    let burst_peak = aligned.iter().take(30).cloned().fold(0.0, f64::max);
    let post: Vec<f64> = aligned.iter().skip(30).take(15).cloned().collect();
    let post_burst = post.iter().sum::<f64>() / post.len().max(1) as f64;
    let mut tx: Vec<usize> = taxel.into_iter().filter(|&v| v > 0).collect();
    tx.sort_unstable();
    let pct = |p: f64| {
        tx.get(((tx.len().saturating_sub(1)) as f64 * p).round() as usize)
            .copied()
            .unwrap_or(0) as f64
    };
    TaskStats {
        name: task.name.clone(),
        n_samples: samples.len(),
        n_steps,
        density: spikes as f64 / entries.max(1) as f64,
        active_per_bin: per_bin,
        burst_peak,
        post_burst,
        burst_len: burst_len / n_burst.max(1) as f64,
        onset_mean: onsets.iter().sum::<usize>() as f64 / onsets.len().max(1) as f64,
        onset_min: onsets.iter().copied().min().unwrap_or(0),
        onset_max: onsets.iter().copied().max().unwrap_or(0),
        n_silent,
        polarity_ratio: pol[1] as f64 / pol[0].max(1) as f64,
        taxel_spread_p95_p5: pct(0.95) / pct(0.05).max(1.0),
        class_spikes: class_spikes
            .iter()
            .zip(&class_n)
            .map(|(s, &k)| s / k.max(1) as f64)
            .collect(),
        class_onset: class_on
            .iter()
            .map(|&(s, k)| if k > 0 { s / k as f64 } else { f64::NAN })
            .collect(),
    }
}

impl TaskStats {
    /// Mean active entries per bin over `[from, to)`.
    pub fn band_mean(&self, from: usize, to: usize) -> f64 {
        let to = to.min(self.active_per_bin.len());
        if from >= to {
            return 0.0;
        }
        self.active_per_bin[from..to].iter().sum::<f64>() / (to - from) as f64
    }
}
