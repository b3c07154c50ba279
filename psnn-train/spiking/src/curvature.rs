//! A curvature (Laplace) correction of the VCL posterior's precision.
//!
//! In this local-reparameterisation form the likelihood's gradient on σ²_ij is
//! `∂L/∂σ_i · o_j/(2σ_i)`: it does not see how much the mean μ_ij matters, so under Adam every
//! log-variance drifts with the (uniform) KL gradient and the posterior never learns which weights
//! matter (TRAINING.md). At a stationary point of the VI objective with a quadratic likelihood the
//! precision would be `1/σ²_prior + N·H_ij`; this module supplies the missing curvature term from the
//! diagonal Fisher of the trunk means, and [`sharpen`] adds `γ·N·F_ij` to the learnt precision after
//! each task — important weights get a tight prior for the next task, unimportant ones keep VI's.
//!
//! The Fisher is the *sampled* one (labels drawn from the model's own `softmax(λ·counts)`, as the
//! ANN-EWC baseline): `F_ij = mean over samples of (∂ log p(y|x)/∂μ_ij)²` with straight-through
//! gradients of one stochastic pass per sample.

use rand::RngExt;

use super::backward::{sample_gradient, Backward, SampleGrad};
use super::config::PsnnConfig;
use super::forward::{self, Forward};
use super::network::Network;
use super::trainer::Item;

/// Samples whose squared gradients one worker sums in order; the chunk sums are then added in chunk
/// order, so the Fisher is the same for any thread count.
const CHUNK: usize = 8;
/// Chunk sums alive at once (each is a copy of the network's weight shapes).
const WINDOW: usize = 16;

/// Draw a class from `softmax(λ·counts)` with one uniform `r ∈ [0, 1)`.
fn sample_label(counts: &[u32], lambda: f32, r: f32) -> usize {
    let max = counts.iter().copied().max().unwrap_or(0) as f32 * lambda;
    let w: Vec<f32> = counts
        .iter()
        .map(|&c| (c as f32 * lambda - max).exp())
        .collect();
    let total: f32 = w.iter().sum();
    let mut acc = 0.0;
    for (c, &x) in w.iter().enumerate() {
        acc += x / total;
        if r < acc {
            return c;
        }
    }
    w.len() - 1
}

/// The stream tag of the Fisher a learner computes on its training data after a task (diagnostics
/// use other tags, so their estimates draw independent spikes).
pub const TRAIN_STREAM: u64 = 0xF15E;

/// Which labels the squared gradients of [`fisher`] are taken at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FisherLabels {
    /// Drawn from the model's own `softmax(λ·counts)` (the Fisher information; ANN-EWC's).
    Sampled,
    /// The samples' true labels (the empirical Fisher).
    True,
}

/// Diagonal Fisher of the means of the trunk and of the items' head.
#[derive(Clone, Debug, PartialEq)]
pub struct Fisher {
    /// One vector per trunk layer, presynaptic-major like the weights.
    pub trunk: Vec<Vec<f32>>,
    /// The head the items go through (all items must share it).
    pub head: Vec<f32>,
    /// Per trunk layer, when directions are given: for direction d and neuron i (index
    /// `d·n_out + i`) the Fisher along `e_d` in neuron i's fan-in,
    /// `mean over samples of (Σ_j e_dj ∂ log p/∂μ_ij)²` (empty without directions).
    pub along: Vec<Vec<f32>>,
}

impl Fisher {
    /// Every vector, trunk layers then head then `along`.
    fn tensors(&self) -> impl Iterator<Item = &Vec<f32>> {
        self.trunk
            .iter()
            .chain(std::iter::once(&self.head))
            .chain(&self.along)
    }

    fn tensors_mut(&mut self) -> impl Iterator<Item = &mut Vec<f32>> {
        self.trunk
            .iter_mut()
            .chain(std::iter::once(&mut self.head))
            .chain(&mut self.along)
    }
}

/// Diagonal Fisher `mean over samples of (∂ log p(y|x)/∂μ)²` of every trunk layer and of the items'
/// head over `items`, `cfg.fisher_passes` stochastic passes per sample, and (when `directions` holds a set of unit
/// vectors over the inputs of every trunk layer) the Fisher along those directions. The streams are seeded from (`seed`, `task`,
/// `stream`, sample index): a different `stream` gives an estimate on independent spikes.
#[allow(clippy::too_many_arguments)]
pub fn fisher(
    net: &Network,
    items: &[Item],
    cfg: &PsnnConfig,
    labels: FisherLabels,
    seed: u64,
    task: usize,
    stream: u64,
    directions: Option<&[Vec<Vec<f32>>]>,
) -> Fisher {
    let head = items.first().map_or(0, |it| it.head);
    assert!(
        items.iter().all(|it| it.head == head),
        "one head per Fisher"
    );
    let zero = Fisher {
        trunk: net.trunk.iter().map(|l| vec![0.0; l.mu.len()]).collect(),
        head: net
            .heads
            .get(head)
            .map_or(Vec::new(), |l| vec![0.0; l.mu.len()]),
        along: match directions {
            Some(d) => net
                .trunk
                .iter()
                .zip(d)
                .map(|(l, dl)| vec![0.0; l.n_out * dl.len()])
                .collect(),
            None => Vec::new(),
        },
    };
    let add_squares = |sum: &mut [f32], g: &[f32]| {
        for (a, &x) in sum.iter_mut().zip(g) {
            *a += x * x;
        }
    };
    let mut total = zero.clone();
    super::map_fold_in_order(
        items,
        CHUNK,
        WINDOW,
        |c, chunk| {
            let mut sum = zero.clone();
            let (mut fwd, mut bwd, mut g) = (
                Forward::default(),
                Backward::default(),
                SampleGrad::default(),
            );
            let passes = (0..cfg.fisher_passes.max(1) as u64)
                .flat_map(|p| chunk.iter().enumerate().map(move |(k, it)| (p, k, it)));
            for (p, k, it) in passes {
                let idx = (c * CHUNK + k) as u64;
                let words = [seed, task as u64, stream, idx, p];
                // Pass 0 keeps the single-pass streams.
                let mut rng =
                    super::sample_rng(super::mix_seed(&words[..if p == 0 { 4 } else { 5 }]));
                forward::run(net, it.head, &it.sample.spikes, Some(&mut rng), &mut fwd);
                let label = match labels {
                    FisherLabels::Sampled => {
                        let r: f32 = rng.random();
                        sample_label(&fwd.head_counts(), cfg.lambda, r)
                    }
                    FisherLabels::True => it.sample.label as usize,
                };
                sample_gradient(
                    net,
                    it.head,
                    label,
                    &it.sample.spikes,
                    &fwd,
                    cfg,
                    &mut g,
                    &mut bwd,
                );
                for (s, lg) in sum.trunk.iter_mut().zip(&g.trunk) {
                    add_squares(s, &lg.mu);
                }
                add_squares(&mut sum.head, &g.head.mu);
                if let Some(dirs) = directions {
                    for ((a, lg), (dl, l)) in sum
                        .along
                        .iter_mut()
                        .zip(&g.trunk)
                        .zip(dirs.iter().zip(&net.trunk))
                    {
                        let n = l.n_out;
                        for (d, e) in dl.iter().enumerate() {
                            let mut h = vec![0.0f32; n];
                            for (j, &ej) in e.iter().enumerate() {
                                for (x, &gw) in h.iter_mut().zip(&lg.mu[j * n..j * n + n]) {
                                    *x += ej * gw;
                                }
                            }
                            add_squares(&mut a[d * n..d * n + n], &h);
                        }
                    }
                }
            }
            sum
        },
        |p| {
            for (f, part) in total.tensors_mut().zip(p.tensors()) {
                for (a, &x) in f.iter_mut().zip(part) {
                    *a += x;
                }
            }
        },
    );
    let inv = 1.0 / (items.len().max(1) * cfg.fisher_passes.max(1)) as f32;
    for f in total.tensors_mut() {
        for a in f.iter_mut() {
            *a *= inv;
        }
    }
    total
}

/// Add `gamma · n_data · F` to the precision of every trunk weight: `σ²_new = 1/(1/σ² + γ·N·F)`
/// (log σ² and the σ² cache updated, then canonicalised as after training).
pub fn sharpen(net: &mut Network, fisher: &[Vec<f32>], gamma: f32, n_data: usize) {
    let scale = gamma * n_data as f32;
    for (layer, f) in net.trunk.iter_mut().zip(fisher) {
        let Some(var) = layer.var.as_mut() else {
            continue;
        };
        for (v, &fi) in var.iter_mut().zip(f) {
            *v = 1.0 / (1.0 / *v + scale * fi);
        }
        layer.canonicalise();
        layer.sync_var();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::Layer;
    use psnn_data::synthetic::{generate, SyntheticConfig};

    #[test]
    fn sampled_labels_follow_the_softmax() {
        // counts (0, 5) at λ = 0.2: p = (1, e) / (1 + e) = (0.269, 0.731).
        let p0 = 1.0 / (1.0 + 1f32.exp());
        assert_eq!(sample_label(&[0, 5], 0.2, p0 - 1e-4), 0);
        assert_eq!(sample_label(&[0, 5], 0.2, p0 + 1e-4), 1);
        assert_eq!(sample_label(&[3, 3, 3], 1.0, 0.999_999), 2);
    }

    #[test]
    fn sharpen_adds_precision_per_weight() {
        let mut net = Network::new(PsnnConfig::default().neuron(), 2, &[2], 1.0, Some(-4.0), 1);
        net.trunk[0] = Layer::from_parts(2, 2, vec![0.1; 4], Some(vec![0.01, 0.01, 0.02, 0.5]));
        let f = vec![vec![0.0, 1.0, 0.5, 2.0]];
        sharpen(&mut net, &f, 2.0, 50);
        let got = net.trunk[0].var.clone().unwrap();
        let want = [
            0.01,
            1.0 / (100.0 + 100.0),
            1.0 / (50.0 + 50.0),
            1.0 / (2.0 + 200.0),
        ];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 1e-6 * w, "{g} vs {w}");
        }
        // log σ² follows the cache.
        let lv = net.trunk[0].logvar.clone().unwrap();
        assert!((lv[1] - (1.0f32 / 200.0).ln()).abs() < 1e-6);
    }

    #[test]
    fn fisher_is_deterministic_nonnegative_and_larger_where_inputs_fire() {
        let bench = generate(&SyntheticConfig {
            per_class: Some(2),
            ..Default::default()
        });
        let task = &bench.tasks[2];
        let cfg = PsnnConfig {
            hidden: vec![16, 8],
            ..PsnnConfig::default()
        };
        let mut net = Network::new(cfg.neuron(), 156, &cfg.hidden, 1.0, Some(-11.0), 3);
        net.add_head(task.n_classes, 1.0, Some(-11.0), 3);
        let items: Vec<Item> = task
            .train
            .iter()
            .map(|s| Item { sample: s, head: 0 })
            .collect();
        let run = || {
            fisher(
                &net,
                &items,
                &cfg,
                FisherLabels::Sampled,
                5,
                2,
                0xF15E,
                None,
            )
        };
        let (fa, b) = (run(), run());
        assert_eq!(fa, b);
        assert!(
            fa.head.iter().any(|&x| x > 0.0),
            "the head's weights matter"
        );
        let a = fa.trunk;
        assert!(a.iter().flatten().all(|&x| x >= 0.0 && x.is_finite()));
        assert!(
            a[0].iter().any(|&x| x > 0.0),
            "some first-layer weight matters"
        );
        // A channel that never fires in these samples carries no gradient to its row (∂I/∂μ_ij = o_j).
        let n_out = net.trunk[0].n_out;
        for j in 0..156 {
            let fires = items.iter().any(|it| {
                (0..it.sample.spikes.n_steps())
                    .any(|t| it.sample.spikes.active(t).contains(&(j as u16)))
            });
            if !fires {
                assert!(a[0][j * n_out..(j + 1) * n_out].iter().all(|&x| x == 0.0));
            }
        }
    }
}
