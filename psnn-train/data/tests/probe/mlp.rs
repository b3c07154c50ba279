//! A small shared-trunk, multi-head MLP on probe features, as a [`ContinualLearner`]: a cheap
//! stand-in for the spiking nets to check that the benchmark makes naive sequential training
//! forget (the trunk drifts to later tasks) while joint training does not.

use rand::rngs::Xoshiro256PlusPlus;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};

use super::{features, ProbeFeatures};
use psnn_cl::learner::{ContinualLearner, Progress};
use psnn_cl::optim::{Adam, AdamConfig};
use psnn_data::{Sample, TaskData};

/// Hyper-parameters of the MLP probe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MlpProbeConfig {
    pub features: ProbeFeatures,
    pub hidden: usize,
    pub epochs: usize,
    pub batch: usize,
    pub lr: f32,
    pub seed: u64,
    /// Train on all tasks at once (the multi-task upper bound) instead of one after the other.
    pub joint: bool,
}

impl Default for MlpProbeConfig {
    fn default() -> Self {
        Self {
            features: ProbeFeatures::OnsetAligned {
                bands: 20,
                width: 3,
            },
            hidden: 64,
            epochs: 30,
            batch: 20,
            lr: 1e-3,
            seed: 0,
            joint: false,
        }
    }
}

/// Features standardised with statistics of the task's training split.
struct Norm {
    mean: Vec<f32>,
    sd: Vec<f32>,
}

/// The MLP probe: trunk `dim → hidden` (ReLU), one linear head per task.
pub struct MlpProbe {
    cfg: MlpProbeConfig,
    dim: usize,
    trunk: Vec<f32>, // [dim + 1, hidden] (last row = bias)
    trunk_opt: Adam,
    heads: Vec<(usize, Vec<f32>)>, // (classes, [hidden + 1, classes])
    norms: Vec<Norm>,
    rng: Xoshiro256PlusPlus,
}

impl MlpProbe {
    /// A probe for inputs of `dim` features (see [`super::features`]).
    pub fn new(cfg: MlpProbeConfig, dim: usize) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed);
        let scale = (2.0 / dim as f32).sqrt();
        let trunk: Vec<f32> = (0..(dim + 1) * cfg.hidden)
            .map(|i| {
                if i < dim * cfg.hidden {
                    scale * (rng.random::<f32>() * 2.0 - 1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let trunk_opt = Adam::new(
            trunk.len(),
            AdamConfig {
                lr: cfg.lr,
                ..AdamConfig::default()
            },
        );
        Self {
            cfg,
            dim,
            trunk,
            trunk_opt,
            heads: Vec::new(),
            norms: Vec::new(),
            rng,
        }
    }

    fn ensure_task(&mut self, task_id: usize, task: &TaskData) {
        while self.heads.len() <= task_id {
            self.heads.push((0, Vec::new()));
            self.norms.push(Norm {
                mean: Vec::new(),
                sd: Vec::new(),
            });
        }
        if self.heads[task_id].0 == 0 {
            let h = self.cfg.hidden;
            let k = task.n_classes;
            let scale = (1.0 / h as f32).sqrt();
            let w = (0..(h + 1) * k)
                .map(|i| {
                    if i < h * k {
                        scale * (self.rng.random::<f32>() * 2.0 - 1.0)
                    } else {
                        0.0
                    }
                })
                .collect();
            self.heads[task_id] = (k, w);
            let xs: Vec<Vec<f32>> = task
                .train
                .iter()
                .map(|s| features(s, self.cfg.features))
                .collect();
            let n = xs.len().max(1) as f32;
            let mut mean = vec![0.0f32; self.dim];
            let mut sd = vec![0.0f32; self.dim];
            for x in &xs {
                mean.iter_mut().zip(x).for_each(|(m, v)| *m += v / n);
            }
            for x in &xs {
                sd.iter_mut()
                    .zip(x)
                    .zip(&mean)
                    .for_each(|((s, v), m)| *s += (v - m).powi(2) / n);
            }
            sd.iter_mut().for_each(|s| *s = s.sqrt().max(1e-3));
            self.norms[task_id] = Norm { mean, sd };
        }
    }

    fn input(&self, task_id: usize, s: &Sample) -> Vec<f32> {
        let n = &self.norms[task_id];
        features(s, self.cfg.features)
            .iter()
            .zip(&n.mean)
            .zip(&n.sd)
            .map(|((v, m), d)| (v - m) / d)
            .collect()
    }

    fn hidden(&self, x: &[f32]) -> Vec<f32> {
        let h = self.cfg.hidden;
        let mut out = self.trunk[self.dim * h..].to_vec();
        for (j, &xj) in x.iter().enumerate() {
            if xj != 0.0 {
                let row = &self.trunk[j * h..(j + 1) * h];
                out.iter_mut().zip(row).for_each(|(o, w)| *o += xj * w);
            }
        }
        out.iter_mut().for_each(|v| *v = v.max(0.0));
        out
    }

    fn logits(&self, task_id: usize, hid: &[f32]) -> Vec<f32> {
        let (k, w) = &self.heads[task_id];
        let h = self.cfg.hidden;
        let mut z = w[h * k..].to_vec();
        for (i, &hi) in hid.iter().enumerate() {
            if hi != 0.0 {
                z.iter_mut()
                    .zip(&w[i * k..(i + 1) * k])
                    .for_each(|(zc, wc)| *zc += hi * wc);
            }
        }
        z
    }

    /// One Adam step on a mini-batch of `(task, sample)` pairs (cross-entropy).
    fn step(&mut self, batch: &[(usize, &Sample)], head_opts: &mut [Adam]) {
        let h = self.cfg.hidden;
        let mut g_trunk = vec![0.0f32; self.trunk.len()];
        let mut g_heads: Vec<Vec<f32>> =
            self.heads.iter().map(|(_, w)| vec![0.0; w.len()]).collect();
        let inv = 1.0 / batch.len() as f32;
        for &(t, s) in batch {
            let x = self.input(t, s);
            let hid = self.hidden(&x);
            let z = self.logits(t, &hid);
            let m = z.iter().cloned().fold(f32::MIN, f32::max);
            let e: Vec<f32> = z.iter().map(|v| (v - m).exp()).collect();
            let sum: f32 = e.iter().sum();
            let (k, w) = &self.heads[t];
            let dz: Vec<f32> = e
                .iter()
                .enumerate()
                .map(|(c, v)| (v / sum - if c == s.label as usize { 1.0 } else { 0.0 }) * inv)
                .collect();
            let gh = &mut g_heads[t];
            let mut dh = vec![0.0f32; h];
            for i in 0..h {
                for c in 0..*k {
                    gh[i * k + c] += hid[i] * dz[c];
                    dh[i] += w[i * k + c] * dz[c];
                }
                if hid[i] <= 0.0 {
                    dh[i] = 0.0;
                }
            }
            for c in 0..*k {
                gh[h * k + c] += dz[c];
            }
            for (j, &xj) in x.iter().enumerate() {
                if xj != 0.0 {
                    g_trunk[j * h..(j + 1) * h]
                        .iter_mut()
                        .zip(&dh)
                        .for_each(|(g, d)| *g += xj * d);
                }
            }
            g_trunk[self.dim * h..]
                .iter_mut()
                .zip(&dh)
                .for_each(|(g, d)| *g += d);
        }
        self.trunk_opt.step(&mut self.trunk, &g_trunk);
        let tasks: Vec<usize> = batch.iter().map(|b| b.0).collect();
        for (t, (opt, g)) in head_opts.iter_mut().zip(&g_heads).enumerate() {
            if tasks.contains(&t) {
                opt.step(&mut self.heads[t].1, g);
            }
        }
    }

    fn train_on(&mut self, tasks: &[(usize, &TaskData)], progress: &mut dyn FnMut(&Progress)) {
        let lr = self.cfg.lr;
        let mut opts: Vec<Adam> = self
            .heads
            .iter()
            .map(|(_, w)| {
                Adam::new(
                    w.len(),
                    AdamConfig {
                        lr,
                        ..AdamConfig::default()
                    },
                )
            })
            .collect();
        for epoch in 1..=self.cfg.epochs {
            // Mini-batches never mix tasks (as multi-task training with one head per task does).
            let mut batches: Vec<Vec<(usize, &Sample)>> = Vec::new();
            for &(t, task) in tasks {
                let mut order: Vec<&Sample> = task.train.iter().collect();
                order.shuffle(&mut self.rng);
                batches.extend(
                    order
                        .chunks(self.cfg.batch.max(1))
                        .map(|c| c.iter().map(|s| (t, *s)).collect()),
                );
            }
            batches.shuffle(&mut self.rng);
            for b in &batches {
                self.step(b, &mut opts);
            }
            progress(&Progress {
                task: tasks[0].0,
                epoch,
                epochs: self.cfg.epochs,
                loss: f32::NAN,
            });
        }
    }
}

impl ContinualLearner for MlpProbe {
    fn name(&self) -> &'static str {
        if self.cfg.joint {
            "mlp-probe-joint"
        } else {
            "mlp-probe"
        }
    }

    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress)) {
        self.ensure_task(task_id, task);
        self.train_on(&[(task_id, task)], progress);
    }

    fn is_joint(&self) -> bool {
        self.cfg.joint
    }

    fn learn_joint(&mut self, tasks: &[TaskData], progress: &mut dyn FnMut(&Progress)) {
        for (i, t) in tasks.iter().enumerate() {
            self.ensure_task(i, t);
        }
        let all: Vec<(usize, &TaskData)> = tasks.iter().enumerate().collect();
        self.train_on(&all, progress);
    }

    fn predict_proba(&self, task_id: usize, samples: &[Sample]) -> Vec<Vec<f32>> {
        if task_id >= self.heads.len() || self.heads[task_id].0 == 0 {
            return vec![vec![1.0]; samples.len()]; // untrained head
        }
        samples
            .iter()
            .map(|s| {
                let z = self.logits(task_id, &self.hidden(&self.input(task_id, s)));
                let m = z.iter().cloned().fold(f32::MIN, f32::max);
                let e: Vec<f32> = z.iter().map(|v| (v - m).exp()).collect();
                let sum: f32 = e.iter().sum();
                e.iter().map(|v| v / sum).collect()
            })
            .collect()
    }

    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16> {
        if task_id >= self.heads.len() || self.heads[task_id].0 == 0 {
            return vec![0; samples.len()]; // untrained head
        }
        samples
            .iter()
            .map(|s| {
                let z = self.logits(task_id, &self.hidden(&self.input(task_id, s)));
                let mut best = 0;
                for (c, &v) in z.iter().enumerate() {
                    if v > z[best] {
                        best = c;
                    }
                }
                best as u16
            })
            .collect()
    }

    fn trunk_params(&self) -> usize {
        self.trunk.len()
    }

    fn head_params(&self) -> usize {
        self.heads.iter().map(|(_, w)| w.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use psnn_cl::protocol::run_sequence;
    use psnn_data::synthetic::{generate, SyntheticConfig};

    /// The benchmark property the probe exists to check: a shared trunk trained on Container
    /// learns it, then loses a clear part of it after Object and Slip; joint training keeps it.
    #[test]
    fn naive_sequential_training_forgets_and_joint_training_does_not() {
        let bench = generate(&SyntheticConfig::default()).split_validation(0.2, 1);
        let cfg = MlpProbeConfig::default();
        let dim = features(&bench.tasks[0].train[0], cfg.features).len();
        let seq = run_sequence(&mut MlpProbe::new(cfg, dim), &bench, &mut |_| {});
        let joint = run_sequence(
            &mut MlpProbe::new(MlpProbeConfig { joint: true, ..cfg }, dim),
            &bench,
            &mut |_| {},
        );
        assert!(
            (seq.untrained[0] - 0.05).abs() < 1e-9,
            "untrained head predicts class 0: chance 1/20"
        );
        assert!(seq.r(0, 0).unwrap() > 0.7, "{seq:?}");
        let forgot = seq.forgetting_per_task_avalanche().unwrap();
        assert!(forgot[0] > 0.15, "container forgetting {forgot:?}");
        let jf = joint.final_row().unwrap();
        assert!(
            jf[0] > seq.final_row().unwrap()[0] + 0.15,
            "{jf:?} vs {seq:?}"
        );
        assert!(joint.bwt_paper().is_none());
    }
}
