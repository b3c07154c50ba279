//! The ANN baselines as [`ContinualLearner`]s: one network (FC → LSTM → per-task heads) trained with
//! Adam on mini-batches, plus the method's strategy (EWC, SI, LwF, VCL penalties or joint training).

use super::config::AnnConfig;
use super::ewc::{ewc_penalty, EwcAnchor};
use super::head::{cross_entropy, distillation, head_backward, head_forward, init_head, softmax};
use super::si::SynapticIntelligence;
use super::trunk::{TrunkCache, TrunkShape};
use super::vcl::Gaussian;
use psnn_cl::learner::{ContinualLearner, Progress};
use psnn_cl::method::{MethodId, Strategy};
use psnn_cl::optim::{Adam, AdamConfig};
use psnn_data::{Sample, SpikeTrain, TaskData};
use psnn_kernels::ThreadBudget;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

/// Samples per forward pass at prediction.
const PREDICT_CHUNK: usize = 50;

/// One training example of a batch: input, head (task) index, label, and (LwF) the old heads'
/// recorded logits on this input, concatenated in head order.
#[derive(Clone, Copy)]
struct Item<'a> {
    x: &'a SpikeTrain,
    head: usize,
    label: usize,
    old: &'a [f32],
}

/// Mean cross-entropy over the batch (+ LwF distillation of heads `0..n_old` if `lwf` is set).
/// Adds gradients into `g_trunk` and `g_heads[head]`.
#[allow(clippy::too_many_arguments)]
fn batch_loss(
    shape: &TrunkShape,
    cache: &mut TrunkCache,
    t_steps: usize,
    trunk: &[f32],
    heads: &[Vec<f32>],
    items: &[Item],
    lwf: Option<(f32, f32, usize)>,
    relu: bool,
    g_trunk: &mut [f32],
    g_heads: &mut [Vec<f32>],
) -> f32 {
    let xs: Vec<&SpikeTrain> = items.iter().map(|it| it.x).collect();
    let hd = shape.n_hid;
    let last = cache
        .forward_with(shape, trunk, &xs, t_steps, relu)
        .to_vec();
    let mut d_last = vec![0.0f32; last.len()];
    let scale = 1.0 / items.len() as f32;
    let mut loss = 0.0f32;
    let mut z = Vec::new();
    let mut dz = Vec::new();
    for (b, it) in items.iter().enumerate() {
        let h = &last[b * hd..(b + 1) * hd];
        let dh = &mut d_last[b * hd..(b + 1) * hd];
        let c = heads[it.head].len() / (hd + 1);
        z.resize(c, 0.0);
        dz.resize(c, 0.0);
        head_forward(&heads[it.head], hd, h, &mut z);
        loss += cross_entropy(&z, it.label, scale, &mut dz);
        head_backward(&heads[it.head], hd, h, &dz, &mut g_heads[it.head], dh);
        if let Some((alpha, temp, n_old)) = lwf {
            let mut off = 0;
            for k in 0..n_old {
                let ck = heads[k].len() / (hd + 1);
                z.resize(ck, 0.0);
                dz.clear();
                dz.resize(ck, 0.0);
                head_forward(&heads[k], hd, h, &mut z);
                loss += distillation(&z, &it.old[off..off + ck], temp, alpha * scale, &mut dz);
                head_backward(&heads[k], hd, h, &dz, &mut g_heads[k], dh);
                off += ck;
            }
        }
    }
    cache.backward(shape, trunk, &d_last, g_trunk);
    loss
}

/// VCL posterior state: the trunk's and every head's Gaussian and the trunk's prior.
#[derive(Clone, Debug)]
struct VclState {
    trunk: Gaussian,
    heads: Vec<Gaussian>,
    prior: Gaussian,
}

/// An ANN continual learner (see the module docs).
pub struct AnnLearner {
    strategy: Strategy,
    cfg: AnnConfig,
    shape: TrunkShape,
    seed: u64,
    rng: Xoshiro256PlusPlus,
    /// Point-estimate trunk (unused by VCL).
    trunk: Vec<f32>,
    /// Point-estimate heads (unused by VCL).
    heads: Vec<Vec<f32>>,
    cache: TrunkCache,
    threads: ThreadBudget,
    ewc: Vec<EwcAnchor>,
    si: Option<SynapticIntelligence>,
    vcl: Option<VclState>,
}

impl AnnLearner {
    /// A fresh learner with the paper's trunk.
    pub fn new(strategy: Strategy, cfg: &AnnConfig, seed: u64) -> Self {
        Self::with_shape(strategy, cfg, TrunkShape::PAPER, seed)
    }

    /// A fresh learner with a given trunk shape (tests use small ones).
    pub fn with_shape(strategy: Strategy, cfg: &AnnConfig, shape: TrunkShape, seed: u64) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let trunk = shape.init_with(&mut rng, cfg.forget_bias);
        let vcl = (strategy == Strategy::Vcl).then(|| {
            let n = shape.len();
            VclState {
                trunk: Gaussian::with_logvar(trunk.clone(), cfg.vcl_logvar_init),
                heads: Vec::new(),
                prior: Gaussian::with_logvar(vec![0.0; n], cfg.vcl_prior_var.ln()),
            }
        });
        Self {
            strategy,
            cfg: cfg.clone(),
            shape,
            seed,
            rng,
            trunk: if strategy == Strategy::Vcl {
                Vec::new()
            } else {
                trunk
            },
            heads: Vec::new(),
            cache: TrunkCache::default(),
            threads: ThreadBudget::default(),
            ewc: Vec::new(),
            si: (strategy == Strategy::Si).then(|| SynapticIntelligence::new(shape.len())),
            vcl,
        }
    }

    /// Let the trunk's kernels split their work across threads as `threads` says (speed only: the
    /// results are the same bits either way).
    pub fn set_threads(&mut self, threads: ThreadBudget) {
        self.threads = threads;
        self.cache = TrunkCache::with_threads(threads);
    }

    /// The continual-learning strategy.
    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    /// Trunk weights (VCL: the posterior means), flat as in [`TrunkShape`].
    pub fn trunk_weights(&self) -> &[f32] {
        self.vcl
            .as_ref()
            .map_or(&self.trunk[..], |v| &v.trunk.mu[..])
    }

    /// VCL: the trunk posterior's log-variances (`None` for point-estimate methods).
    pub fn trunk_logvar(&self) -> Option<&[f32]> {
        self.vcl.as_ref().map(|v| &v.trunk.logvar[..])
    }

    /// EWC: the stored Fisher diagonals, one per finished task.
    pub fn ewc_fishers(&self) -> Vec<&[f32]> {
        self.ewc.iter().map(|a| &a.fisher[..]).collect()
    }

    /// SI: the accumulated importances Ω (`None` for other methods).
    pub fn si_importance(&self) -> Option<&[f32]> {
        self.si.as_ref().map(|s| &s.omega[..])
    }

    fn add_head(&mut self, n_classes: usize) {
        let h = init_head(self.shape.n_hid, n_classes, &mut self.rng);
        match &mut self.vcl {
            Some(v) => v
                .heads
                .push(Gaussian::with_logvar(h, self.cfg.vcl_logvar_init)),
            None => self.heads.push(h),
        }
    }

    fn n_heads(&self) -> usize {
        self.vcl
            .as_ref()
            .map_or(self.heads.len(), |v| v.heads.len())
    }

    fn shuffled(&mut self, n: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = self.rng.random_range(0..=i);
            p.swap(i, j);
        }
        p
    }

    /// Logits of heads `0..n` on `xs` with the point weights, concatenated per sample.
    fn record_logits(&mut self, xs: &[&SpikeTrain], n: usize) -> Vec<Vec<f32>> {
        let hd = self.shape.n_hid;
        let mut out = Vec::with_capacity(xs.len());
        for chunk in xs.chunks(PREDICT_CHUNK) {
            let last = self.cache.forward_with(
                &self.shape,
                &self.trunk,
                chunk,
                self.cfg.t_steps,
                self.cfg.fc_relu,
            );
            for b in 0..chunk.len() {
                let mut row = Vec::new();
                for head in &self.heads[..n] {
                    let mut z = vec![0.0; head.len() / (hd + 1)];
                    head_forward(head, hd, &last[b * hd..(b + 1) * hd], &mut z);
                    row.extend_from_slice(&z);
                }
                out.push(row);
            }
        }
        out
    }

    /// Mini-batch training of the point-estimate network on `items` for `cfg.epochs` epochs;
    /// `train_heads` are the heads the optimiser updates.
    fn train_point(
        &mut self,
        items: &[Item],
        train_heads: &[usize],
        lwf: Option<(f32, f32, usize)>,
        task: usize,
        progress: &mut dyn FnMut(&Progress),
    ) {
        let acfg = AdamConfig {
            lr: self.cfg.lr,
            ..AdamConfig::default()
        };
        let mut opt_trunk = Adam::new(self.trunk.len(), acfg);
        let mut opt_heads: Vec<Adam> = train_heads
            .iter()
            .map(|&h| Adam::new(self.heads[h].len(), acfg))
            .collect();
        let mut g_trunk = vec![0.0f32; self.trunk.len()];
        let mut g_heads: Vec<Vec<f32>> = self.heads.iter().map(|h| vec![0.0; h.len()]).collect();
        let mut before = Vec::new();
        let mut ce_grad = Vec::new();
        for epoch in 0..self.cfg.epochs {
            let order = self.shuffled(items.len());
            let mut total = 0.0f64;
            let mut n_batches = 0usize;
            for chunk in order.chunks(self.cfg.batch.max(1)) {
                let batch: Vec<Item> = chunk.iter().map(|&i| items[i]).collect();
                g_trunk.fill(0.0);
                for &h in train_heads {
                    g_heads[h].fill(0.0);
                }
                let mut loss = batch_loss(
                    &self.shape,
                    &mut self.cache,
                    self.cfg.t_steps,
                    &self.trunk,
                    &self.heads,
                    &batch,
                    lwf,
                    self.cfg.fc_relu,
                    &mut g_trunk,
                    &mut g_heads,
                );
                if !self.ewc.is_empty() {
                    loss += ewc_penalty(&self.ewc, self.cfg.ewc_lambda, &self.trunk, &mut g_trunk);
                }
                if let Some(si) = &self.si {
                    if !self.cfg.si_path_total {
                        ce_grad.clone_from(&g_trunk);
                    }
                    before.clone_from(&self.trunk);
                    loss += si.penalty(self.cfg.si_c, &self.trunk, &mut g_trunk);
                }
                opt_trunk.step(&mut self.trunk, &g_trunk);
                for (opt, &h) in opt_heads.iter_mut().zip(train_heads) {
                    opt.step(&mut self.heads[h], &g_heads[h]);
                }
                if let Some(si) = &mut self.si {
                    let g = if self.cfg.si_path_total {
                        &g_trunk
                    } else {
                        &ce_grad
                    };
                    si.accumulate(g, &before, &self.trunk);
                }
                total += loss as f64;
                n_batches += 1;
            }
            progress(&Progress {
                task,
                epoch: epoch + 1,
                epochs: self.cfg.epochs,
                loss: (total / n_batches.max(1) as f64) as f32,
            });
        }
    }

    /// Sampled diagonal Fisher of the trunk on (a subset of) `samples` through head `head`.
    fn sampled_fisher(&mut self, samples: &[Sample], head: usize) -> Vec<f32> {
        let n = match self.cfg.ewc_fisher_samples {
            0 => samples.len(),
            k => k.min(samples.len()),
        };
        let hd = self.shape.n_hid;
        let mut fisher = vec![0.0f32; self.trunk.len()];
        let c = self.heads[head].len() / (hd + 1);
        let (mut z, mut p) = (vec![0.0; c], vec![0.0; c]);
        let mut gh = vec![0.0; self.heads[head].len()];
        // Batches of the training batch size: one recurrence per batch, then every sample's own
        // gradient (the same bits as one sample at a time; the chunk size only changes speed).
        for chunk in samples[..n].chunks(self.cfg.batch.max(1)) {
            let refs: Vec<&SpikeTrain> = chunk.iter().map(|s| &s.spikes).collect();
            let last = self
                .cache
                .forward_with(
                    &self.shape,
                    &self.trunk,
                    &refs,
                    self.cfg.t_steps,
                    self.cfg.fc_relu,
                )
                .to_vec();
            let mut dh = vec![0.0; chunk.len() * hd];
            for (li, dhi) in last.chunks_exact(hd).zip(dh.chunks_exact_mut(hd)) {
                head_forward(&self.heads[head], hd, li, &mut z);
                softmax(&z, 1.0, &mut p);
                let u: f32 = self.rng.random();
                let mut acc = 0.0;
                let mut y = c - 1;
                for (k, &pk) in p.iter().enumerate() {
                    acc += pk;
                    if u < acc {
                        y = k;
                        break;
                    }
                }
                let mut dz = vec![0.0; c];
                cross_entropy(&z, y, 1.0, &mut dz);
                head_backward(&self.heads[head], hd, li, &dz, &mut gh, dhi);
            }
            self.cache
                .backward_per_sample(&self.shape, &self.trunk, &dh, |_, g| {
                    for (f, &x) in fisher.iter_mut().zip(g) {
                        *f += x * x;
                    }
                });
        }
        for f in &mut fisher {
            *f /= n.max(1) as f32;
        }
        fisher
    }

    /// VCL training of the current task's head `head` and the trunk.
    fn train_vcl(
        &mut self,
        items: &[Item],
        head: usize,
        task: usize,
        progress: &mut dyn FnMut(&Progress),
    ) {
        let acfg = AdamConfig {
            lr: self.cfg.lr,
            ..AdamConfig::default()
        };
        let mut v = self.vcl.take().expect("VCL state");
        let nt = v.trunk.mu.len();
        let nh = v.heads[head].mu.len();
        let head_prior = Gaussian::with_logvar(vec![0.0; nh], self.cfg.vcl_prior_var.ln());
        let mut opt = [
            Adam::new(nt, acfg),
            Adam::new(nt, acfg),
            Adam::new(nh, acfg),
            Adam::new(nh, acfg),
        ];
        let (mut gmu_t, mut glv_t) = (vec![0.0f32; nt], vec![0.0f32; nt]);
        let (mut gmu_h, mut glv_h) = (vec![0.0f32; nh], vec![0.0f32; nh]);
        let (mut eps_t, mut w_t, mut eps_h) = (Vec::new(), Vec::new(), Vec::new());
        let mut heads_s: Vec<Vec<f32>> = vec![Vec::new(); head + 1];
        let mut g_t = vec![0.0f32; nt];
        let mut g_h: Vec<Vec<f32>> = vec![Vec::new(); head + 1];
        let kl_scale = 1.0 / items.len() as f32;
        let s_count = self.cfg.vcl_train_samples.max(1);
        for epoch in 0..self.cfg.epochs {
            let order = self.shuffled(items.len());
            let (mut total, mut n_batches) = (0.0f64, 0usize);
            for chunk in order.chunks(self.cfg.batch.max(1)) {
                let batch: Vec<Item> = chunk.iter().map(|&i| items[i]).collect();
                for g in [&mut gmu_t, &mut glv_t, &mut gmu_h, &mut glv_h] {
                    g.fill(0.0);
                }
                let mut loss = 0.0f32;
                for _ in 0..s_count {
                    v.trunk.sample(&mut self.rng, &mut eps_t, &mut w_t);
                    let mut wh = std::mem::take(&mut heads_s[head]);
                    v.heads[head].sample(&mut self.rng, &mut eps_h, &mut wh);
                    heads_s[head] = wh;
                    g_t.fill(0.0);
                    g_h[head].clear();
                    g_h[head].resize(nh, 0.0);
                    loss += batch_loss(
                        &self.shape,
                        &mut self.cache,
                        self.cfg.t_steps,
                        &w_t,
                        &heads_s,
                        &batch,
                        None,
                        self.cfg.fc_relu,
                        &mut g_t,
                        &mut g_h,
                    ) / s_count as f32;
                    let sc = 1.0 / s_count as f32;
                    v.trunk
                        .backprop_sample(&g_t, &eps_t, sc, &mut gmu_t, &mut glv_t);
                    v.heads[head].backprop_sample(&g_h[head], &eps_h, sc, &mut gmu_h, &mut glv_h);
                }
                loss += v.trunk.kl(&v.prior, kl_scale, &mut gmu_t, &mut glv_t);
                loss += v.heads[head].kl(&head_prior, kl_scale, &mut gmu_h, &mut glv_h);
                let [o0, o1, o2, o3] = &mut opt;
                o0.step(&mut v.trunk.mu, &gmu_t);
                o1.step(&mut v.trunk.logvar, &glv_t);
                o2.step(&mut v.heads[head].mu, &gmu_h);
                o3.step(&mut v.heads[head].logvar, &glv_h);
                total += loss as f64;
                n_batches += 1;
            }
            progress(&Progress {
                task,
                epoch: epoch + 1,
                epochs: self.cfg.epochs,
                loss: (total / n_batches.max(1) as f64) as f32,
            });
        }
        v.prior = v.trunk.clone();
        self.vcl = Some(v);
    }

    fn proba_with(&self, trunk: &[f32], head: &[f32], xs: &[&SpikeTrain]) -> Vec<Vec<f32>> {
        let hd = self.shape.n_hid;
        let c = head.len() / (hd + 1);
        xs.par_chunks(PREDICT_CHUNK)
            .flat_map_iter(|chunk| {
                let mut cache = TrunkCache::with_threads(self.threads);
                let last = cache
                    .forward_with(
                        &self.shape,
                        trunk,
                        chunk,
                        self.cfg.t_steps,
                        self.cfg.fc_relu,
                    )
                    .to_vec();
                (0..chunk.len())
                    .map(|b| {
                        let mut z = vec![0.0; c];
                        head_forward(head, hd, &last[b * hd..(b + 1) * hd], &mut z);
                        let mut p = vec![0.0; c];
                        softmax(&z, 1.0, &mut p);
                        p
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    }
}

impl ContinualLearner for AnnLearner {
    fn name(&self) -> &'static str {
        MethodId::ann(self.strategy).name()
    }

    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress)) {
        assert_eq!(
            task_id,
            self.n_heads(),
            "{}: tasks must be learnt in order (got task {task_id} after {} tasks)",
            self.name(),
            self.n_heads()
        );
        self.add_head(task.n_classes);
        let lwf_on = self.strategy == Strategy::Lwf && task_id > 0;
        let old: Vec<Vec<f32>> = if lwf_on {
            let xs: Vec<&SpikeTrain> = task.train.iter().map(|s| &s.spikes).collect();
            self.record_logits(&xs, task_id)
        } else {
            Vec::new()
        };
        let items: Vec<Item> = task
            .train
            .iter()
            .enumerate()
            .map(|(i, s)| Item {
                x: &s.spikes,
                head: task_id,
                label: s.label as usize,
                old: old.get(i).map_or(&[][..], |v| &v[..]),
            })
            .collect();
        match self.strategy {
            Strategy::Vcl => self.train_vcl(&items, task_id, task_id, progress),
            _ => {
                if let Some(si) = &mut self.si {
                    si.begin_task(&self.trunk);
                }
                let (heads, lwf): (Vec<usize>, _) = if lwf_on {
                    (
                        (0..=task_id).collect(),
                        Some((self.cfg.lwf_alpha, self.cfg.lwf_temperature, task_id)),
                    )
                } else {
                    (vec![task_id], None)
                };
                self.train_point(&items, &heads, lwf, task_id, progress);
                if let Some(si) = &mut self.si {
                    si.end_task(&self.trunk, self.cfg.si_xi);
                }
                if self.strategy == Strategy::Ewc {
                    let fisher = self.sampled_fisher(&task.train, task_id);
                    self.ewc.push(EwcAnchor {
                        fisher,
                        theta: self.trunk.clone(),
                    });
                }
            }
        }
    }

    fn is_joint(&self) -> bool {
        self.strategy == Strategy::Joint
    }

    fn learn_joint(&mut self, tasks: &[TaskData], progress: &mut dyn FnMut(&Progress)) {
        for t in tasks {
            self.add_head(t.n_classes);
        }
        let items: Vec<Item> = tasks
            .iter()
            .enumerate()
            .flat_map(|(k, t)| {
                t.train.iter().map(move |s| Item {
                    x: &s.spikes,
                    head: k,
                    label: s.label as usize,
                    old: &[],
                })
            })
            .collect();
        let heads: Vec<usize> = (0..tasks.len()).collect();
        self.train_point(&items, &heads, None, 0, progress);
    }

    /// Softmax of head `task_id` (VCL: averaged over MC weight samples); `predict` is its argmax. A
    /// task whose head does not exist yet (the protocol's untrained row) answers class 0, as the
    /// other learners' untrained heads do.
    fn predict_proba(&self, task_id: usize, samples: &[Sample]) -> Vec<Vec<f32>> {
        if task_id >= self.n_heads() {
            return vec![vec![1.0]; samples.len()];
        }
        let xs: Vec<&SpikeTrain> = samples.iter().map(|s| &s.spikes).collect();
        match &self.vcl {
            None => self.proba_with(&self.trunk, &self.heads[task_id], &xs),
            Some(v) => {
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                    self.seed ^ 0x005e_ed0f_9e37_79b9 ^ (task_id as u64) << 40,
                );
                let s_count = self.cfg.vcl_test_samples.max(1);
                let (mut eps, mut wt, mut wh) = (Vec::new(), Vec::new(), Vec::new());
                let mut mean: Vec<Vec<f32>> = Vec::new();
                for _ in 0..s_count {
                    v.trunk.sample(&mut rng, &mut eps, &mut wt);
                    v.heads[task_id].sample(&mut rng, &mut eps, &mut wh);
                    let p = self.proba_with(&wt, &wh, &xs);
                    if mean.is_empty() {
                        mean = vec![vec![0.0; p.first().map_or(0, |r| r.len())]; p.len()];
                    }
                    for (m, r) in mean.iter_mut().zip(&p) {
                        for (a, &b) in m.iter_mut().zip(r) {
                            *a += b / s_count as f32;
                        }
                    }
                }
                mean
            }
        }
    }

    fn trunk_params(&self) -> usize {
        let n = self.shape.len();
        if self.strategy == Strategy::Vcl {
            2 * n
        } else {
            n
        }
    }

    fn head_params(&self) -> usize {
        let n: usize = match &self.vcl {
            Some(v) => v.heads.iter().map(|h| h.mu.len()).sum(),
            None => self.heads.iter().map(Vec::len).sum(),
        };
        if self.strategy == Strategy::Vcl {
            2 * n
        } else {
            n
        }
    }
}

#[cfg(test)]
#[path = "learner_tests.rs"]
mod tests;
