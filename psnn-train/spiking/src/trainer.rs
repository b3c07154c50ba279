//! The data-parallel mini-batch loop shared by all PSNN learners.
//!
//! A batch is cut into fixed groups of `GROUP` (5) consecutive positions; each group is forwarded and
//! back-propagated on its own worker buffers (rayon), every sample with a random stream derived from
//! (seed, task, epoch, position) only, its gradient added to the group's sum in batch order; the group
//! sums are then added in group order. The grouping does not depend on the thread count, so the
//! result is identical for any number of threads.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rayon::prelude::*;

use super::backward::{add_sample_gradient, Backward, LayerGrad};
use super::config::PsnnConfig;
use super::forward::{self, Forward};
use super::network::Network;
use super::posterior::{self, Gaussian};
use psnn_cl::learner::Progress;
use psnn_cl::optim::{Adam, AdamConfig};
use psnn_data::Sample;

/// One training example routed through a head.
#[derive(Clone, Copy, Debug)]
pub struct Item<'a> {
    /// The recording.
    pub sample: &'a Sample,
    /// The head (task) it belongs to.
    pub head: usize,
}

/// The KL regulariser of Eq. 8: priors of the trunk layers and of the trained heads, divided by the
/// size of the current task's training set.
#[derive(Clone, Debug)]
pub struct KlTerm {
    /// One prior per trunk layer.
    pub trunk: Vec<Gaussian>,
    /// `(head index, prior)` for every head being trained.
    pub heads: Vec<(usize, Gaussian)>,
    /// N_task.
    pub n_data: usize,
}

impl KlTerm {
    /// Total KL of the network against these priors.
    pub fn value(&self, net: &Network) -> f64 {
        let t: f64 = net
            .trunk
            .iter()
            .zip(&self.trunk)
            .map(|(l, p)| posterior::kl(l, p))
            .sum();
        t + self
            .heads
            .iter()
            .map(|(h, p)| posterior::kl(&net.heads[*h], p))
            .sum::<f64>()
    }
}

/// Consecutive batch positions whose gradients one worker sums in batch order. Fixed (not the thread
/// count), so the summation order — and the trained model — is the same on any number of threads;
/// summing per group instead of per sample saves zeroing and re-reading 20 full gradient buffers.
const GROUP: usize = 5;

/// Buffers of one group of a batch: forward/backward scratch, the group's gradient sum (trunk, and
/// one entry per head met, in order of first appearance) and the samples' losses in batch order.
#[derive(Clone, Debug, Default)]
struct Worker {
    fwd: Forward,
    bwd: Backward,
    trunk: Vec<LayerGrad>,
    heads: Vec<(usize, LayerGrad)>,
    losses: Vec<f32>,
}

/// Adam state of the trained buffers (μ and log σ² of every trunk layer and trained head).
struct Optimiser {
    trunk: Vec<(Adam, Option<Adam>)>,
    heads: Vec<(usize, Adam, Option<Adam>)>,
}

impl Optimiser {
    fn new(net: &Network, heads: &[usize], cfg: &PsnnConfig) -> Self {
        let lv_cfg = AdamConfig {
            lr: cfg.adam.lr * cfg.logvar_lr_scale,
            ..cfg.adam
        };
        // Without `learn_var` the log-variances get no optimiser: they stay as they are.
        let pair = |l: &super::network::Layer| {
            (
                Adam::new(l.mu.len(), cfg.adam),
                l.logvar.as_ref().filter(|_| cfg.learn_var).map(|v| {
                    if cfg.logvar_tensorwise {
                        Adam::tensorwise(v.len(), lv_cfg)
                    } else {
                        Adam::new(v.len(), lv_cfg)
                    }
                }),
            )
        };
        Self {
            trunk: net.trunk.iter().map(pair).collect(),
            heads: heads
                .iter()
                .map(|&h| {
                    let (a, b) = pair(&net.heads[h]);
                    (h, a, b)
                })
                .collect(),
        }
    }
}

/// Mean cross-entropy over `items` (no gradient), with fresh stochastic passes seeded by `seed`.
pub fn mean_loss(net: &Network, items: &[Item], cfg: &PsnnConfig, seed: u64) -> f32 {
    let total: f64 = items
        .par_iter()
        .enumerate()
        .map_init(Forward::default, |fwd, (k, it)| {
            let mut rng = super::sample_rng(super::mix_seed(&[seed, k as u64]));
            let c = forward::counts(net, it.head, &it.sample.spikes, Some(&mut rng), fwd);
            super::backward::cross_entropy(&c, it.sample.label as usize, cfg.lambda).0 as f64
        })
        .collect::<Vec<_>>()
        .iter()
        .sum();
    (total / items.len().max(1) as f64) as f32
}

/// Apply one update from the summed per-sample gradients (`batch` samples).
fn apply(
    net: &mut Network,
    opt: &mut Optimiser,
    trunk_g: &[LayerGrad],
    head_g: &[(usize, LayerGrad)],
    batch: usize,
    kl: Option<&KlTerm>,
    cfg: &PsnnConfig,
) {
    let inv_b = 1.0 / batch as f32;
    let kl_scale = kl.map_or(0.0, |k| cfg.kl_scale / k.n_data as f32);
    let update = |layer: &mut super::network::Layer,
                  g: &LayerGrad,
                  prior: Option<&Gaussian>,
                  adam_mu: &mut Adam,
                  adam_lv: &mut Option<Adam>| {
        let mut g_mu: Vec<f32> = g.mu.iter().map(|x| x * inv_b).collect();
        let mut g_lv: Option<Vec<f32>> = match (&g.var, &layer.var, &adam_lv) {
            (Some(gv), Some(var), Some(_)) => {
                Some(gv.iter().zip(var).map(|(x, v)| x * inv_b * v).collect())
            }
            _ => None,
        };
        if let Some(p) = prior {
            posterior::add_kl_grad(layer, p, kl_scale, &mut g_mu, g_lv.as_deref_mut());
        }
        if let (Some(g_lv), Some(a_lv)) = (&g_lv, adam_lv) {
            a_lv.step(layer.logvar.as_mut().expect("gaussian"), g_lv);
            layer.sync_var();
        }
        adam_mu.step(&mut layer.mu, &g_mu);
    };
    // The layers' updates are independent: run them in parallel (each is the same sequential code).
    type Job<'a> = (
        &'a mut super::network::Layer,
        &'a LayerGrad,
        Option<&'a Gaussian>,
        &'a mut Adam,
        &'a mut Option<Adam>,
    );
    let mut jobs: Vec<Job> = Vec::new();
    for (k, (layer, (a, b))) in net.trunk.iter_mut().zip(opt.trunk.iter_mut()).enumerate() {
        jobs.push((layer, &trunk_g[k], kl.map(|t| &t.trunk[k]), a, b));
    }
    let mut head_layers: Vec<Option<&mut super::network::Layer>> =
        net.heads.iter_mut().map(Some).collect();
    for (h, a, b) in opt.heads.iter_mut() {
        let Some((_, g)) = head_g.iter().find(|(i, _)| i == h) else {
            continue;
        };
        let prior = kl.and_then(|t| t.heads.iter().find(|(i, _)| i == h).map(|(_, p)| p));
        let layer = head_layers[*h].take().expect("each head has one optimiser");
        jobs.push((layer, g, prior, a, b));
    }
    jobs.into_par_iter()
        .for_each(|(layer, g, prior, a, b)| update(layer, g, prior, a, b));
}

/// Without `learn_var` no σ² gradient is accumulated (nothing would read it): BPTT still runs the
/// σ path, which the means' input gradients need, but skips the σ² weight gradients.
fn drop_var_grad(g: &mut LayerGrad, cfg: &PsnnConfig) {
    if !cfg.learn_var {
        g.var = None;
    }
}

/// `out = Σ parts` in part order for every element (starting from 0 when `from_zero`, else from the
/// first part), over fixed element chunks run in parallel: each element sees the same sequence of
/// additions as a sequential loop, so the result does not depend on the thread count.
fn sum_grads(out: &mut LayerGrad, parts: &[&LayerGrad], from_zero: bool) {
    fn sum(out: &mut Vec<f32>, parts: &[&[f32]], from_zero: bool) {
        const CHUNK: usize = 4096;
        let n = parts[0].len();
        out.resize(n, 0.0);
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, o)| {
            let r = c * CHUNK..c * CHUNK + o.len();
            let rest = if from_zero {
                o.fill(0.0);
                parts
            } else {
                o.copy_from_slice(&parts[0][r.clone()]);
                &parts[1..]
            };
            for p in rest {
                for (a, &b) in o.iter_mut().zip(&p[r.clone()]) {
                    *a += b;
                }
            }
        });
    }
    let mu: Vec<&[f32]> = parts.iter().map(|p| p.mu.as_slice()).collect();
    sum(&mut out.mu, &mu, from_zero);
    let var: Option<Vec<&[f32]>> = parts.iter().map(|p| p.var.as_deref()).collect();
    match var {
        Some(v) => sum(out.var.get_or_insert_with(Vec::new), &v, from_zero),
        None => out.var = None,
    }
}

/// Train `net` on `items` for `cfg.epochs` epochs (fresh Adam state), updating the trunk and the heads
/// in `heads`. `kl` adds the VCL regulariser. `task` tags the random streams and the progress reports.
#[allow(clippy::too_many_arguments)]
pub fn fit(
    net: &mut Network,
    items: &[Item],
    heads: &[usize],
    cfg: &PsnnConfig,
    kl: Option<&KlTerm>,
    seed: u64,
    task: usize,
    progress: &mut dyn FnMut(&Progress),
) {
    let mut opt = Optimiser::new(net, heads, cfg);
    let b = cfg.batch_size.max(1);
    let mut workers: Vec<Worker> = vec![Worker::default(); b.div_ceil(GROUP)];
    let mut order: Vec<usize> = (0..items.len()).collect();
    let mut trunk_g: Vec<LayerGrad> = net.trunk.iter().map(LayerGrad::zeros_like).collect();
    let mut head_g: Vec<(usize, LayerGrad)> = Vec::new();
    for epoch in 0..cfg.epochs {
        let mut shuffle_rng = rand::rngs::StdRng::seed_from_u64(super::mix_seed(&[
            seed,
            task as u64,
            epoch as u64,
            0x5EED,
        ]));
        order.shuffle(&mut shuffle_rng);
        let mut loss_sum = 0.0f64;
        for (bi, chunk) in order.chunks(b).enumerate() {
            let net_ref = &*net;
            let n_groups = chunk.len().div_ceil(GROUP);
            workers[..n_groups]
                .par_iter_mut()
                .zip(chunk.par_chunks(GROUP).enumerate())
                .for_each(|(w, (g, group))| {
                    w.trunk.resize_with(net_ref.trunk.len(), LayerGrad::default);
                    for (t, l) in w.trunk.iter_mut().zip(&net_ref.trunk) {
                        t.reshape_zero(l);
                        drop_var_grad(t, cfg);
                    }
                    w.heads.clear();
                    w.losses.clear();
                    for (k, &idx) in group.iter().enumerate() {
                        let it = items[idx];
                        let pos = (bi * b + g * GROUP + k) as u64;
                        let mut rng = super::sample_rng(super::mix_seed(&[
                            seed,
                            task as u64,
                            epoch as u64,
                            pos,
                        ]));
                        forward::run(
                            net_ref,
                            it.head,
                            &it.sample.spikes,
                            Some(&mut rng),
                            &mut w.fwd,
                        );
                        let slot = match w.heads.iter().position(|(h, _)| *h == it.head) {
                            Some(s) => s,
                            None => {
                                let mut zero = LayerGrad::zeros_like(&net_ref.heads[it.head]);
                                drop_var_grad(&mut zero, cfg);
                                w.heads.push((it.head, zero));
                                w.heads.len() - 1
                            }
                        };
                        let loss = add_sample_gradient(
                            net_ref,
                            it.head,
                            it.sample.label as usize,
                            &it.sample.spikes,
                            &w.fwd,
                            cfg,
                            &mut w.trunk,
                            &mut w.heads[slot].1,
                            &mut w.bwd,
                        );
                        w.losses.push(loss);
                    }
                });
            // Fixed-order reduction over the groups (group order per element), parallel over
            // element chunks.
            let groups = &workers[..n_groups];
            for w in groups {
                for &l in &w.losses {
                    loss_sum += l as f64;
                }
            }
            for (k, t) in trunk_g.iter_mut().enumerate() {
                let parts: Vec<&LayerGrad> = groups.iter().map(|w| &w.trunk[k]).collect();
                sum_grads(t, &parts, false);
            }
            head_g.clear();
            for w in groups {
                for (h, _) in &w.heads {
                    if head_g.iter().any(|(i, _)| i == h) {
                        continue;
                    }
                    let parts: Vec<&LayerGrad> = groups
                        .iter()
                        .filter_map(|e| e.heads.iter().find(|(i, _)| i == h).map(|(_, g)| g))
                        .collect();
                    let mut sum = LayerGrad::default();
                    sum_grads(&mut sum, &parts, false);
                    head_g.push((*h, sum));
                }
            }
            apply(net, &mut opt, &trunk_g, &head_g, chunk.len(), kl, cfg);
        }
        let mut loss = (loss_sum / items.len().max(1) as f64) as f32;
        if let Some(k) = kl {
            loss += (cfg.kl_scale as f64 * k.value(net) / k.n_data as f64) as f32;
        }
        progress(&Progress {
            task,
            epoch: epoch + 1,
            epochs: cfg.epochs,
            loss,
        });
    }
}

/// Seed of evaluation sample `k` (pass `p` uses `sample_seed + p`, as psnn-core's MC voting).
pub fn sample_seed(seed: u64, k: usize) -> u64 {
    super::mix_seed(&[seed, k as u64])
}

/// Votes of one sample through head `head` under `mode`: one per pass for the class with the most
/// head spikes (ties to the lowest class); pass `p` uses the stream seeded with `base + p` — exactly
/// what psnn-core's `mc_vote` does, so device and trainer agree. Deterministic firing is one pass.
fn votes(
    net: &Network,
    head: usize,
    sample: &Sample,
    mode: super::EvalMode,
    base: u64,
    fwd: &mut Forward,
) -> Vec<u32> {
    let mut votes = vec![0u32; net.heads[head].n_out];
    match mode {
        super::EvalMode::Deterministic => {
            let c = forward::counts(net, head, &sample.spikes, None, fwd);
            votes[forward::argmax(&c) as usize] += 1;
        }
        super::EvalMode::Stochastic { passes } => {
            for p in 0..passes.max(1) {
                let mut rng = super::sample_rng(base.wrapping_add(p as u64));
                let c = forward::counts(net, head, &sample.spikes, Some(&mut rng), fwd);
                votes[forward::argmax(&c) as usize] += 1;
            }
        }
    }
    votes
}

/// Predicted labels through head `head` under `mode`: the class with the most votes (ties to the
/// lowest), sample `k` voting with base seed `sample_seed(seed, k)`.
pub fn predict(
    net: &Network,
    head: usize,
    samples: &[Sample],
    mode: super::EvalMode,
    seed: u64,
) -> Vec<u16> {
    samples
        .par_iter()
        .enumerate()
        .map_init(Forward::default, |fwd, (k, s)| {
            forward::argmax(&votes(net, head, s, mode, sample_seed(seed, k), fwd))
        })
        .collect()
}

/// The vote distribution behind [`predict`]: per sample, the fraction of the Monte-Carlo passes
/// that chose each class (deterministic firing: all on its one answer).
pub fn predict_proba(
    net: &Network,
    head: usize,
    samples: &[Sample],
    mode: super::EvalMode,
    seed: u64,
) -> Vec<Vec<f32>> {
    samples
        .par_iter()
        .enumerate()
        .map_init(Forward::default, |fwd, (k, s)| {
            let v = votes(net, head, s, mode, sample_seed(seed, k), fwd);
            let n = v.iter().sum::<u32>() as f32;
            v.iter().map(|&x| x as f32 / n).collect()
        })
        .collect()
}
