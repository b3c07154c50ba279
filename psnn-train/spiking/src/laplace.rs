//! The online-Laplace posterior of PSNN-VCL ([`super::config::PosteriorRule::Laplace`]).
//!
//! After each task the posterior's precision is set from the data instead of being learnt by Adam
//! on log σ² (where the KL's gradient, the same for every weight, makes all variances drift
//! together): with F the sampled Fisher of the means on the task's training data and N its size,
//! * every weight's diagonal precision becomes `1/var_prior + γ·N·F` (Ritter et al. 2018, diagonal
//!   form; γ = `curvature`, a temperature: the likelihood counted γ times);
//! * every trunk neuron i also gets rank-one terms along a few unit directions e of its layer's
//!   presynaptic activity ([`input_directions`]: the mean activity, then the main directions in
//!   which it varies between samples), each with precision `coherent·γ·N·max(0, F_e,i − Σ_j e_j²
//!   F_ij)`, the Fisher along e beyond what the diagonal already holds. A diagonal Laplace misses it:
//!   small changes of many weights of one neuron that add up to a shift of its input current along
//!   the activity it sees — and that is how a diagonal anchor forgets in this network (the firing
//!   rates of the hidden layers on old data drift while each weight stays within its own bound);
//! * the layers' variances (what the escape noise reads and the model file stores) are set to the
//!   marginal variances of that Gaussian, and the trunk's Gaussians (rank-one terms of earlier tasks
//!   kept) are the next task's prior. The trained head gets the diagonal step against its own prior.

use super::config::PsnnConfig;
use super::curvature::{fisher, FisherLabels, TRAIN_STREAM};
use super::forward::{self, Forward};
use super::network::Network;
use super::posterior::{Gaussian, RankOne};
use super::trainer::Item;

/// Samples one worker handles in order; chunk sums are added in chunk order (thread-count
/// independent).
const CHUNK: usize = 8;
/// Chunk sums alive at once (each holds the input covariances of every layer, ≈ 0.3 MiB).
const WINDOW: usize = 16;

/// Stream tag of the forward passes that measure the presynaptic activity after a task.
const ACTIVITY_STREAM: u64 = TRAIN_STREAM ^ 1;

/// Power-iteration steps per principal direction.
const POWER_STEPS: usize = 200;

/// Presynaptic activity of one trunk layer over a data set.
#[derive(Clone, Debug, PartialEq)]
pub struct InputStats {
    /// Mean firing rate (spikes per step) of every input.
    pub rate: Vec<f64>,
    /// Covariance between samples of the inputs' rates (`n_in × n_in`, row-major), when asked for.
    pub cov: Option<Vec<f64>>,
}

/// Presynaptic activity of every trunk layer (its inputs: the input channels, then each hidden
/// layer's neurons) over `items`, one stochastic pass per sample, streams seeded from (`seed`,
/// `task`, `stream`, sample index); `with_cov` adds the between-sample covariance of the rates.
pub fn input_stats(
    net: &Network,
    items: &[Item],
    seed: u64,
    task: usize,
    stream: u64,
    with_cov: bool,
) -> Vec<InputStats> {
    let dims: Vec<usize> = net.trunk.iter().map(|l| l.n_in).collect();
    let zero = || -> Vec<(Vec<f64>, Vec<f64>)> {
        dims.iter()
            .map(|&n| (vec![0.0; n], vec![0.0; if with_cov { n * n } else { 0 }]))
            .collect()
    };
    let mut total = zero();
    super::map_fold_in_order(
        items,
        CHUNK,
        WINDOW,
        |c, chunk| {
            let mut sum = zero();
            let mut fwd = Forward::default();
            let mut rate: Vec<Vec<f64>> = dims.iter().map(|&n| vec![0.0; n]).collect();
            for (k, it) in chunk.iter().enumerate() {
                let idx = (c * CHUNK + k) as u64;
                let mut rng = super::sample_rng(super::mix_seed(&[seed, task as u64, stream, idx]));
                forward::run(net, it.head, &it.sample.spikes, Some(&mut rng), &mut fwd);
                let steps = it.sample.spikes.n_steps().max(1) as f64;
                for r in rate.iter_mut() {
                    r.fill(0.0);
                }
                for t in 0..it.sample.spikes.n_steps() {
                    for &j in it.sample.spikes.active(t) {
                        rate[0][j as usize] += 1.0 / steps;
                    }
                }
                for (l, r) in rate.iter_mut().enumerate().skip(1) {
                    let tape = &fwd.tapes[l - 1];
                    for (i, x) in r.iter_mut().enumerate() {
                        *x = tape.count(i) as f64 / steps;
                    }
                }
                for ((m, m2), r) in sum.iter_mut().zip(&rate) {
                    let n = r.len();
                    for (a, &x) in m.iter_mut().zip(r) {
                        *a += x;
                    }
                    if with_cov {
                        for (a, &x) in r.iter().enumerate() {
                            if x != 0.0 {
                                for (y, &z) in m2[a * n..a * n + n].iter_mut().zip(r) {
                                    *y += x * z;
                                }
                            }
                        }
                    }
                }
            }
            sum
        },
        |p| {
            for ((m, m2), (pm, pm2)) in total.iter_mut().zip(&p) {
                for (a, &x) in m.iter_mut().zip(pm) {
                    *a += x;
                }
                for (a, &x) in m2.iter_mut().zip(pm2) {
                    *a += x;
                }
            }
        },
    );
    let inv = 1.0 / items.len().max(1) as f64;
    total
        .into_iter()
        .map(|(m, m2)| {
            let rate: Vec<f64> = m.iter().map(|&x| x * inv).collect();
            let cov = with_cov.then(|| {
                let n = rate.len();
                (0..n * n)
                    .map(|k| m2[k] * inv - rate[k / n] * rate[k % n])
                    .collect()
            });
            InputStats { rate, cov }
        })
        .collect()
}

/// Mean firing rate of every trunk layer's inputs over `items` ([`input_stats`] without the
/// covariance), as f32.
pub fn input_rates(
    net: &Network,
    items: &[Item],
    seed: u64,
    task: usize,
    stream: u64,
) -> Vec<Vec<f32>> {
    input_stats(net, items, seed, task, stream, false)
        .into_iter()
        .map(|s| s.rate.iter().map(|&x| x as f32).collect())
        .collect()
}

/// `k` orthonormal directions over a layer's inputs: the unit mean-activity direction, then the
/// `k − 1` leading eigenvectors of the between-sample covariance with that direction projected out
/// (power iteration from a fixed start, deflated). Directions with no activity are dropped.
pub fn input_directions(stats: &InputStats, k: usize) -> Vec<Vec<f32>> {
    let n = stats.rate.len();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut dirs: Vec<Vec<f64>> = Vec::new();
    let r = norm(&stats.rate);
    if k == 0 || r == 0.0 {
        return Vec::new();
    }
    dirs.push(stats.rate.iter().map(|x| x / r).collect());
    if let Some(cov) = &stats.cov {
        let project_out = |v: &mut Vec<f64>, dirs: &[Vec<f64>]| {
            for d in dirs {
                let dot: f64 = v.iter().zip(d).map(|(a, b)| a * b).sum();
                for (a, b) in v.iter_mut().zip(d) {
                    *a -= dot * b;
                }
            }
        };
        while dirs.len() < k {
            // Fixed, non-symmetric start so that no eigenvector is orthogonal to it by accident.
            let mut v: Vec<f64> = (0..n)
                .map(|j| 1.0 + (j as f64 * 0.618_034).fract())
                .collect();
            project_out(&mut v, &dirs);
            let mut eig = 0.0;
            for _ in 0..POWER_STEPS {
                let mut w: Vec<f64> = (0..n)
                    .map(|a| (0..n).map(|b| cov[a * n + b] * v[b]).sum())
                    .collect();
                project_out(&mut w, &dirs);
                eig = norm(&w);
                if eig <= 0.0 {
                    break;
                }
                v = w.iter().map(|x| x / eig).collect();
            }
            if eig <= 0.0 {
                break;
            }
            dirs.push(v);
        }
    }
    dirs.into_iter()
        .map(|d| d.into_iter().map(|x| x as f32).collect())
        .collect()
}

/// The Laplace step after a task (module documentation): sets the variances of the trunk and of
/// the items' head in `net`, returns the trunk's next prior.
pub fn laplace_step(
    net: &mut Network,
    items: &[Item],
    cfg: &PsnnConfig,
    trunk_prior: &[Gaussian],
    head_prior: &Gaussian,
    seed: u64,
    task: usize,
) -> Vec<Gaussian> {
    let head = items.first().map_or(0, |it| it.head);
    let dirs: Option<Vec<Vec<Vec<f32>>>> = (cfg.coherent > 0.0 && cfg.directions > 0).then(|| {
        let with_cov = cfg.directions > 1;
        input_stats(net, items, seed, task, ACTIVITY_STREAM, with_cov)
            .iter()
            .map(|s| input_directions(s, cfg.directions))
            .collect()
    });
    let f = fisher(
        net,
        items,
        cfg,
        FisherLabels::Sampled,
        seed,
        task,
        TRAIN_STREAM,
        dirs.as_deref(),
    );
    let scale = cfg.curvature * items.len() as f32;
    let diagonal = |prior_var: &[f32], fisher: &[f32]| -> Vec<f32> {
        prior_var
            .iter()
            .zip(fisher)
            .map(|(&pv, &fi)| 1.0 / (1.0 / pv + scale * fi))
            .collect()
    };
    let mut priors = Vec::with_capacity(net.trunk.len());
    for (k, (layer, p)) in net.trunk.iter_mut().zip(trunk_prior).enumerate() {
        let mut g = Gaussian {
            mu: layer.mu.clone(),
            var: diagonal(&p.var, &f.trunk[k]),
            rank_one: p.rank_one.clone(),
        };
        if let Some(dirs) = &dirs {
            let n = layer.n_out;
            for (d, e) in dirs[k].iter().enumerate() {
                let coef = (0..n)
                    .map(|i| {
                        let on_diag: f32 = e
                            .iter()
                            .enumerate()
                            .map(|(j, &ej)| ej * ej * f.trunk[k][j * n + i])
                            .sum();
                        cfg.coherent * scale * (f.along[k][d * n + i] - on_diag).max(0.0)
                    })
                    .collect();
                g.rank_one.push(RankOne {
                    dir: e.clone(),
                    coef,
                });
            }
        }
        layer.set_var(&g.marginal_var(layer.n_in, layer.n_out));
        priors.push(g);
    }
    net.heads[head].set_var(&diagonal(&head_prior.var, &f.head));
    priors
}

#[cfg(test)]
mod tests {
    use super::*;
    use psnn_data::synthetic::{generate, SyntheticConfig};

    #[test]
    fn laplace_step_replaces_the_variances_with_prior_plus_fisher() {
        let bench = generate(&SyntheticConfig {
            per_class: Some(3),
            ..Default::default()
        });
        let task = &bench.tasks[2];
        let mut cfg = PsnnConfig {
            hidden: vec![16, 8],
            ..PsnnConfig::default()
        };
        cfg.set_posterior(crate::config::PosteriorRule::Laplace);
        cfg.curvature = 1e3;
        cfg.coherent = 1.0;
        cfg.directions = 2;
        let mut net = Network::new(cfg.neuron(), 156, &cfg.hidden, 1.0, Some(-7.0), 3);
        net.add_head(task.n_classes, 1.0, Some(-7.0), 3);
        let items: Vec<Item> = task
            .train
            .iter()
            .map(|s| Item { sample: s, head: 0 })
            .collect();
        let prior: Vec<Gaussian> = net
            .trunk
            .iter()
            .map(|l| Gaussian::isotropic(l.mu.len(), cfg.fresh_prior_var(l.n_in)))
            .collect();
        let head_prior = Gaussian::isotropic(net.heads[0].mu.len(), 0.01);
        // Without a data term the variances become the prior's: the drifted e^-7 is replaced.
        let mut flat = net.clone();
        let no_data = PsnnConfig {
            curvature: 0.0,
            ..cfg.clone()
        };
        laplace_step(&mut flat, &items, &no_data, &prior, &head_prior, 5, 2);
        for (l, p) in flat.trunk.iter().zip(&prior) {
            assert_eq!(l.var.as_ref().unwrap(), &p.var);
        }
        // With data: the diagonal precision is prior + γ·N·F (F computed independently here), the
        // rank-one terms are non-negative along unit directions, every marginal variance lies
        // below the prior's, and the step is deterministic.
        let before = net.clone();
        let next = laplace_step(&mut net, &items, &cfg, &prior, &head_prior, 5, 2);
        let mut again = before.clone();
        assert_eq!(
            laplace_step(&mut again, &items, &cfg, &prior, &head_prior, 5, 2),
            next
        );
        assert_eq!(again, net);
        let f = fisher(
            &before,
            &items,
            &cfg,
            FisherLabels::Sampled,
            5,
            2,
            TRAIN_STREAM,
            None,
        );
        let scale = cfg.curvature * items.len() as f32;
        for (k, (g, p)) in next.iter().zip(&prior).enumerate() {
            for (w, (&v, &pv)) in g.var.iter().zip(&p.var).enumerate() {
                let want = 1.0 / (1.0 / pv + scale * f.trunk[k][w]);
                assert!((v - want).abs() <= 1e-6 * want, "layer {k} weight {w}");
            }
            assert_eq!(g.rank_one.len(), 2, "layer {k}");
            for r in &g.rank_one {
                let norm: f32 = r.dir.iter().map(|x| x * x).sum();
                assert!((norm - 1.0).abs() < 1e-4);
                assert!(r.coef.iter().all(|&c| c >= 0.0 && c.is_finite()));
            }
            assert!(g.rank_one[0].coef.iter().any(|&c| c > 0.0), "layer {k}");
            let var = net.trunk[k].var.as_ref().unwrap();
            assert_eq!(var, &g.marginal_var(net.trunk[k].n_in, net.trunk[k].n_out));
            assert!(var.iter().zip(&g.var).all(|(&m, &d)| m <= d && m > 0.0));
        }
        let hv = net.heads[0].var.as_ref().unwrap();
        assert!(hv.iter().all(|&v| v > 0.0 && v <= 0.01));
        assert!(
            hv.iter().any(|&v| v < 0.01),
            "the head's variances carry its Fisher"
        );
    }

    #[test]
    fn directions_are_the_mean_then_the_main_covariance_axes() {
        // Rates (1, 1, 0); covariance with its main axis along (1, −1, 0)/√2 (orthogonal to the
        // mean) and a smaller one along the third input.
        let stats = InputStats {
            rate: vec![1.0, 1.0, 0.0],
            cov: Some(vec![2.0, -2.0, 0.0, -2.0, 2.0, 0.0, 0.0, 0.0, 0.5]),
        };
        let d = input_directions(&stats, 3);
        assert_eq!(d.len(), 3);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let close = |a: &[f32], b: &[f32]| {
            let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
            (dot.abs() - 1.0).abs() < 1e-5
        };
        assert!(close(&d[0], &[h, h, 0.0]), "{:?}", d[0]);
        assert!(close(&d[1], &[h, -h, 0.0]), "{:?}", d[1]);
        assert!(close(&d[2], &[0.0, 0.0, 1.0]), "{:?}", d[2]);
        // Only the mean without a covariance; nothing without activity.
        let mean_only = InputStats {
            cov: None,
            ..stats.clone()
        };
        assert_eq!(input_directions(&mean_only, 3).len(), 1);
        let silent = InputStats {
            rate: vec![0.0; 3],
            cov: None,
        };
        assert!(input_directions(&silent, 2).is_empty());
    }
}
