//! Gradient check of the straight-through BPTT against finite differences.
//!
//! With the random draws fixed, the sampled forward is piecewise constant in the weights, so finite
//! differences of it are useless. Instead we differentiate the *surrogate forward* whose value equals
//! the sampled forward at θ₀ and whose exact derivative is the straight-through estimator:
//! every spike is `s = o_fixed + ρ(θ) − ρ(θ₀)` (the value is the drawn spike at θ₀, the derivative
//! that of ρ), the reset uses `o_fixed` (detached), and `Σσ²·s` is linear in `s`. Central differences
//! of this f64 function must match the analytic f32 gradients of every μ and σ² of every layer.

use super::backward::{sample_gradient, Backward, SampleGrad};
use super::config::PsnnConfig;
use super::forward::{self, ActiveSource, Forward};
use super::network::Network;
use psnn_data::SpikeTrain;

struct Params {
    mu: Vec<Vec<f64>>,
    var: Vec<Option<Vec<f64>>>,
    dims: Vec<(usize, usize)>,
}

fn params_of(net: &Network, head: usize) -> Params {
    let layers: Vec<_> = net
        .trunk
        .iter()
        .chain(std::iter::once(&net.heads[head]))
        .collect();
    Params {
        mu: layers
            .iter()
            .map(|l| l.mu.iter().map(|&x| x as f64).collect())
            .collect(),
        var: layers
            .iter()
            .map(|l| {
                l.var
                    .as_ref()
                    .map(|v| v.iter().map(|&x| x as f64).collect())
            })
            .collect(),
        dims: layers.iter().map(|l| (l.n_in, l.n_out)).collect(),
    }
}

/// Surrogate loss. `ofix[k][t*n+i]` are the drawn spikes; `rho0` is filled on the first call.
fn surrogate_loss(
    p: &Params,
    cfg: &PsnnConfig,
    input: &SpikeTrain,
    label: usize,
    ofix: &[Vec<u8>],
    rho0: &mut Vec<Vec<f64>>,
) -> f64 {
    let steps = input.n_steps();
    let record = rho0.is_empty();
    if record {
        *rho0 = p.dims.iter().map(|&(_, n)| vec![0.0; steps * n]).collect();
    }
    let mut lower: Vec<f64> = vec![0.0; steps * p.dims[0].0];
    for t in 0..steps {
        for &j in input.active(t) {
            lower[t * p.dims[0].0 + j as usize] = 1.0;
        }
    }
    for (k, &(n_in, n)) in p.dims.iter().enumerate() {
        let mut out = vec![0.0; steps * n];
        let mut u_prev = vec![0.0f64; n];
        for t in 0..steps {
            for i in 0..n {
                let mut cur = 0.0;
                let mut vs = 0.0;
                for j in 0..n_in {
                    let x = lower[t * n_in + j];
                    cur += p.mu[k][j * n + i] * x;
                    if let Some(v) = &p.var[k] {
                        vs += v[j * n + i] * x;
                    }
                }
                let sig = (cfg.base_sigma as f64 * cfg.base_sigma as f64 + vs)
                    .sqrt()
                    .max(cfg.sigma_floor as f64);
                let kept = if t > 0 && ofix[k][(t - 1) * n + i] != 0 {
                    0.0
                } else {
                    cfg.tau as f64 * u_prev[i]
                };
                let u = kept + cur;
                let rho = 1.0 / (1.0 + (-(u - cfg.v_th as f64) / sig).exp());
                if record {
                    rho0[k][t * n + i] = rho;
                }
                out[t * n + i] = ofix[k][t * n + i] as f64 + rho - rho0[k][t * n + i];
                u_prev[i] = u;
            }
        }
        lower = out;
    }
    let n = p.dims.last().unwrap().1;
    let logits: Vec<f64> = (0..n)
        .map(|c| cfg.lambda as f64 * (0..steps).map(|t| lower[t * n + c]).sum::<f64>())
        .collect();
    let m = logits.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let lse = logits.iter().map(|z| (z - m).exp()).sum::<f64>().ln() + m;
    lse - logits[label]
}

#[allow(clippy::needless_range_loop)]
fn check(gaussian: bool) {
    let cfg = PsnnConfig {
        hidden: vec![5, 4],
        base_sigma: 0.6,
        lambda: 0.5,
        flush_below: 0.0,
        ..PsnnConfig::default()
    };
    let lv = gaussian.then_some(-2.5);
    let mut net = Network::new(cfg.neuron(), 6, &cfg.hidden, 2.5, lv, 11);
    net.add_head(3, 2.5, lv, 11);
    let steps = 12;
    let active: Vec<Vec<u16>> = (0..steps)
        .map(|t| {
            (0..6u16)
                .filter(|&j| (t * 7 + j as usize * 3) % 5 < 2)
                .collect()
        })
        .collect();
    let input = SpikeTrain::from_steps(6, &active);
    let label = 1;
    let mut fwd = Forward::default();
    let mut rng = super::sample_rng(5);
    forward::run(&net, 0, &input, Some(&mut rng), &mut fwd);
    let ofix: Vec<Vec<u8>> = fwd.tapes.iter().map(|t| t.o.clone()).collect();
    assert!(fwd
        .tapes
        .iter()
        .all(|t| (0..t.steps).any(|s| !t.active_at(s).is_empty())));
    let mut g = SampleGrad::default();
    let mut bwd = Backward::default();
    let loss = sample_gradient(&net, 0, label, &input, &fwd, &cfg, &mut g, &mut bwd);

    let mut p = params_of(&net, 0);
    let mut rho0 = Vec::new();
    let l0 = surrogate_loss(&p, &cfg, &input, label, &ofix, &mut rho0);
    assert!(
        (l0 - loss as f64).abs() < 1e-4,
        "surrogate {l0} vs trainer {loss}"
    );
    let analytic: Vec<_> = g.trunk.iter().chain(std::iter::once(&g.head)).collect();
    let h = 1e-5;
    let mut checked = 0;
    let mut worst = 0.0f64;
    for k in 0..p.dims.len() {
        for w in 0..p.mu[k].len() {
            for which in 0..if gaussian { 2 } else { 1 } {
                let x0 = get(&p, k, w, which);
                set(&mut p, k, w, which, x0 + h);
                let a = surrogate_loss(&p, &cfg, &input, label, &ofix, &mut rho0);
                set(&mut p, k, w, which, x0 - h);
                let b = surrogate_loss(&p, &cfg, &input, label, &ofix, &mut rho0);
                set(&mut p, k, w, which, x0);
                let fd = (a - b) / (2.0 * h);
                let an = if which == 0 {
                    analytic[k].mu[w]
                } else {
                    analytic[k].var.as_ref().unwrap()[w]
                } as f64;
                let err = (fd - an).abs() / (1e-3 + fd.abs().max(an.abs()));
                worst = worst.max(err);
                assert!(
                    err < 2e-2,
                    "layer {k} w {w} {}: fd {fd} analytic {an}",
                    ["mu", "var"][which]
                );
                if fd.abs() > 1e-4 {
                    checked += 1;
                }
            }
        }
    }
    // Make sure the check is not vacuous: many gradients are non-trivial.
    assert!(
        checked > 40,
        "only {checked} non-zero gradients (worst rel err {worst})"
    );
}

fn get(p: &Params, k: usize, w: usize, which: usize) -> f64 {
    if which == 0 {
        p.mu[k][w]
    } else {
        p.var[k].as_ref().unwrap()[w]
    }
}

fn set(p: &mut Params, k: usize, w: usize, which: usize, x: f64) {
    if which == 0 {
        p.mu[k][w] = x;
    } else {
        p.var[k].as_mut().unwrap()[w] = x;
    }
}

#[test]
fn point_estimate_bptt_matches_finite_differences_of_the_surrogate_forward() {
    check(false);
}

#[test]
fn gaussian_bptt_matches_finite_differences_of_the_surrogate_forward() {
    check(true);
}
