//! Backpropagation through time with the straight-through Bernoulli estimator.
//!
//! Forward samples `o ~ Bernoulli(ρ)`; backward treats `o` as `ρ` (straight-through), so
//! `∂o/∂u = ρ(1−ρ)/σ` and `∂o/∂σ = −ρ(1−ρ)(u−V_th)/σ²`; σ depends on the weight variances through
//! `σ = sqrt(σ₀² + Σ σ²_w·o)` (`∂σ/∂S = 1/(2σ)`, zero where the floor is active), which is how σ_w is
//! learnt by backprop. The reset factor `(1 − o(t−1))` of the membrane recurrence is **detached**:
//! `∂u(t)/∂u(t−1) = τ(1 − o(t−1))` with `o` a constant, and no gradient flows into `o(t−1)` through the
//! reset (the usual choice for iterative LIF; the reset derivative is `−τu(t−1)`, large and of
//! arbitrary sign right after threshold crossings, and made training unstable in the literature).
//! `Σσ²o` is differentiated as linear in `o` (`o² = o` for binary spikes).

use super::config::PsnnConfig;
use super::forward::{ActiveSource, Forward, LayerTape};
use super::network::{Layer, Network};
use super::rows::add_rows;
use psnn_data::SpikeTrain;
use psnn_kernels::gemm::{gemm, Op};

/// Gradient of one layer: w.r.t. μ and (Gaussian layers) w.r.t. σ² (not log σ²).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LayerGrad {
    /// ∂L/∂μ, presynaptic-major like the weights.
    pub mu: Vec<f32>,
    /// ∂L/∂σ².
    pub var: Option<Vec<f32>>,
}

impl LayerGrad {
    /// Zeroed gradient shaped like `layer`.
    pub fn zeros_like(layer: &Layer) -> Self {
        Self {
            mu: vec![0.0; layer.mu.len()],
            var: layer.var.as_ref().map(|v| vec![0.0; v.len()]),
        }
    }

    /// Shape like `layer` and set to zero (keeps the allocation).
    pub fn reshape_zero(&mut self, layer: &Layer) {
        self.mu.clear();
        self.mu.resize(layer.mu.len(), 0.0);
        match &layer.var {
            Some(v) => {
                let g = self.var.get_or_insert_with(Vec::new);
                g.clear();
                g.resize(v.len(), 0.0);
            }
            None => self.var = None,
        }
    }

    /// `self += other`, elementwise in index order.
    pub fn add(&mut self, other: &LayerGrad) {
        for (a, b) in self.mu.iter_mut().zip(&other.mu) {
            *a += b;
        }
        if let (Some(a), Some(b)) = (&mut self.var, &other.var) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }
}

/// Gradient of one sample's loss: trunk layers and the sample's head.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleGrad {
    /// Trunk layers, input first.
    pub trunk: Vec<LayerGrad>,
    /// The head the sample went through.
    pub head: LayerGrad,
    /// Its index.
    pub head_idx: usize,
    /// The sample's cross-entropy.
    pub loss: f32,
}

/// Scratch buffers of the backward pass.
#[derive(Clone, Debug, Default)]
pub struct Backward {
    g_out: Vec<f32>,
    g_in: Vec<f32>,
    gu: Vec<f32>,
    gs: Vec<f32>,
    carry: Vec<f32>,
    live: Vec<usize>,
    /// Live (step, input) events sorted by input: input j's steps are `times[first[j]..first[j+1]]`.
    first: Vec<u32>,
    times: Vec<u32>,
    fill: Vec<u32>,
}

/// Cross-entropy of `softmax(λ·counts)` against `label`, and ∂loss/∂count.
pub fn cross_entropy(counts: &[u32], label: usize, lambda: f32) -> (f32, Vec<f32>) {
    let logits: Vec<f32> = counts.iter().map(|&c| lambda * c as f32).collect();
    let max = logits.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    let exps: Vec<f32> = logits.iter().map(|&z| (z - max).exp()).collect();
    let sum: f32 = exps.iter().sum();
    let loss = sum.ln() + max - logits[label];
    let grad = exps
        .iter()
        .enumerate()
        .map(|(c, &e)| lambda * (e / sum - if c == label { 1.0 } else { 0.0 }))
        .collect();
    (loss, grad)
}

/// `out[t·n_in + j] = Σ_i rows[j·n + i] · g[t·n + i]` (+ `out` when `accumulate`) for the steps
/// `steps`: the input gradient `G·Wᵀ` as one sgemm (matrixmultiply, runtime AVX-512 / AVX2 + FMA dispatch; its
/// summation order depends only on the shapes, so it is deterministic for any thread count). Rows of
/// steps outside the range are left untouched.
fn input_grad(
    g: &[f32],
    rows: &[f32],
    n: usize,
    n_in: usize,
    steps: std::ops::Range<usize>,
    accumulate: bool,
    out: &mut [f32],
) {
    let m = steps.len();
    gemm(
        m,
        n_in,
        n,
        1.0,
        &g[steps.start * n..steps.end * n],
        Op::N,
        rows,
        Op::T,
        if accumulate { 1.0 } else { 0.0 },
        &mut out[steps.start * n_in..steps.end * n_in],
    );
}

/// BPTT through one layer given `g_out[t * n_out + i] = ∂L/∂o_i(t)`. Accumulates weight gradients
/// into `grad`; when `g_in` is given, writes `∂L/∂o_j(t)` of the layer's inputs.
///
/// Three phases: (1) the membrane recurrence backwards in time gives `∂L/∂I(t)` and `∂L/∂S(t)`
/// (it does not depend on the inputs' gradients); (2) weight gradients, event-driven over the active
/// inputs only; (3) input gradients as one matrix product (sgemm) per weight buffer.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn layer_backward(
    layer: &Layer,
    tape: &LayerTape,
    input: &dyn ActiveSource,
    g_out: &[f32],
    cfg: &PsnnConfig,
    grad: &mut LayerGrad,
    g_in: Option<&mut Vec<f32>>,
    s: &mut Backward,
) {
    let n = layer.n_out;
    let n_in = layer.n_in;
    let steps = tape.steps;
    let (tau, v_th, floor) = (cfg.tau, cfg.v_th, cfg.sigma_floor);
    let flush = cfg.flush_below;
    let gaussian = layer.var.is_some();
    // Every entry of `gu` (and `gs`) is written below: no need to zero them first.
    s.gu.resize(steps * n, 0.0);
    s.gs.resize(if gaussian { steps * n } else { 0 }, 0.0);
    s.carry.clear();
    s.carry.resize(n, 0.0);
    s.live.clear();
    for t in (0..steps).rev() {
        let base = t * n;
        let cur = base..base + n;
        let (rho, sig) = (&tape.rho[cur.clone()], &tape.sigma[cur.clone()]);
        let go = &g_out[cur.clone()];
        // `carry` = ∂L/∂u(t+1) (0 after the last step), so `gu` of step t+1 is not re-read.
        let mut any = false;
        for ((((g, c), &r), &sg), (&o, &go)) in s.gu[cur.clone()]
            .iter_mut()
            .zip(s.carry.iter_mut())
            .zip(rho)
            .zip(sig)
            .zip(tape.o[cur.clone()].iter().zip(go))
        {
            let d = r * (1.0 - r);
            let from_next = if o != 0 { 0.0 } else { tau * *c };
            let mut gu = go * d / sg + from_next;
            if gu.abs() < flush {
                gu = 0.0;
            }
            any |= gu != 0.0;
            *g = gu;
            *c = gu;
        }
        if gaussian {
            for (((g, &r), &sg), (&u, &go)) in s.gs[cur.clone()]
                .iter_mut()
                .zip(rho)
                .zip(sig)
                .zip(tape.u[cur.clone()].iter().zip(go))
            {
                let d = r * (1.0 - r);
                // Computed unconditionally and then selected (0 where the floor is active), so the
                // loop vectorises.
                let gsig = -go * d * (u - v_th) / (sg * sg);
                let gs_raw = gsig / (2.0 * sg);
                let mut gs = if sg > floor { gs_raw } else { 0.0 };
                if gs.abs() < flush {
                    gs = 0.0;
                }
                any |= gs != 0.0;
                *g = gs;
            }
        }
        if any {
            s.live.push(t);
        }
    }
    s.live.reverse();
    // Weight gradients: row j gets the sum of `∂L/∂I(t)` over the live steps at which input j was
    // active. The (step, input) events are sorted by input (a counting sort that keeps ascending t),
    // so each gradient row is read and written once and its steps are added in ascending t: the same
    // additions in the same order as visiting the steps one by one.
    s.first.clear();
    s.first.resize(n_in + 1, 0);
    for &t in &s.live {
        for &j in input.active_at(t) {
            s.first[j as usize + 1] += 1;
        }
    }
    for j in 0..n_in {
        s.first[j + 1] += s.first[j];
    }
    s.times.resize(s.first[n_in] as usize, 0);
    s.fill.clear();
    s.fill.extend_from_slice(&s.first[..n_in]);
    for &t in &s.live {
        for &j in input.active_at(t) {
            let at = &mut s.fill[j as usize];
            s.times[*at as usize] = t as u32;
            *at += 1;
        }
    }
    for j in 0..n_in {
        let times = &s.times[s.first[j] as usize..s.first[j + 1] as usize];
        if times.is_empty() {
            continue;
        }
        let r = j * n..j * n + n;
        add_rows(
            &mut grad.mu[r.clone()],
            &s.gu,
            times.iter().map(|&t| t as usize * n),
        );
        if let Some(gv) = &mut grad.var {
            add_rows(&mut gv[r], &s.gs, times.iter().map(|&t| t as usize * n));
        }
    }
    if let Some(gi) = g_in {
        gi.resize(steps * n_in, 0.0);
        // Steps between the first and last live one (rows of dead steps in between are zero and
        // contribute exactly zero); the product overwrites them, the rows outside are zeroed.
        let range = match (s.live.first(), s.live.last()) {
            (Some(&first), Some(&last)) => first..last + 1,
            _ => 0..0,
        };
        gi[..range.start * n_in].fill(0.0);
        gi[range.end * n_in..].fill(0.0);
        if !range.is_empty() {
            input_grad(&s.gu, &layer.mu, n, n_in, range.clone(), false, gi);
            if let Some(var) = &layer.var {
                input_grad(&s.gs, var, n, n_in, range, true, gi);
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
/// Loss and gradient of one sample whose forward pass is in `fwd` (run through head `head`).
pub fn sample_gradient(
    net: &Network,
    head: usize,
    label: usize,
    spikes: &SpikeTrain,
    fwd: &Forward,
    cfg: &PsnnConfig,
    out: &mut SampleGrad,
    s: &mut Backward,
) -> f32 {
    let n_trunk = net.trunk.len();
    out.trunk.resize_with(n_trunk, LayerGrad::default);
    for (g, l) in out.trunk.iter_mut().zip(&net.trunk) {
        g.reshape_zero(l);
    }
    out.head.reshape_zero(&net.heads[head]);
    out.head_idx = head;
    out.loss = add_sample_gradient(
        net,
        head,
        label,
        spikes,
        fwd,
        cfg,
        &mut out.trunk,
        &mut out.head,
        s,
    );
    out.loss
}

#[allow(clippy::too_many_arguments)]
/// Add the gradient of one sample (forward pass in `fwd`, through head `head`) to `trunk` and
/// `head_grad` (shaped like the trunk layers and the head); returns the sample's cross-entropy.
///
/// Compiled for the widest vector unit the CPU has, bit-identical to the baseline build, as
/// [`super::forward::run`] is.
pub fn add_sample_gradient(
    net: &Network,
    head: usize,
    label: usize,
    spikes: &SpikeTrain,
    fwd: &Forward,
    cfg: &PsnnConfig,
    trunk: &mut [LayerGrad],
    head_grad: &mut LayerGrad,
    s: &mut Backward,
) -> f32 {
    pulp::Arch::new().dispatch(SampleBackward {
        net,
        head,
        label,
        spikes,
        fwd,
        cfg,
        trunk,
        head_grad,
        s,
    })
}

/// The arguments of [`add_sample_gradient`], as the operation `pulp` compiles for each instruction
/// set.
struct SampleBackward<'a> {
    net: &'a Network,
    head: usize,
    label: usize,
    spikes: &'a SpikeTrain,
    fwd: &'a Forward,
    cfg: &'a PsnnConfig,
    trunk: &'a mut [LayerGrad],
    head_grad: &'a mut LayerGrad,
    s: &'a mut Backward,
}

impl pulp::WithSimd for SampleBackward<'_> {
    type Output = f32;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> f32 {
        let SampleBackward {
            net,
            head,
            label,
            spikes,
            fwd,
            cfg,
            trunk,
            head_grad,
            s,
        } = self;
        add_sample_gradient_with(net, head, label, spikes, fwd, cfg, trunk, head_grad, s)
    }
}

/// The backward pass itself, compiled for the instruction set of its caller (the tests call it
/// directly as the baseline build).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn add_sample_gradient_with(
    net: &Network,
    head: usize,
    label: usize,
    spikes: &SpikeTrain,
    fwd: &Forward,
    cfg: &PsnnConfig,
    trunk: &mut [LayerGrad],
    head_grad: &mut LayerGrad,
    s: &mut Backward,
) -> f32 {
    let n_trunk = net.trunk.len();
    let head_layer = &net.heads[head];
    let tape = &fwd.tapes[n_trunk];
    let counts: Vec<u32> = (0..tape.n).map(|i| tape.count(i)).collect();
    let (loss, gc) = cross_entropy(&counts, label, cfg.lambda);
    // Head: ∂L/∂o_c(t) = ∂L/∂count_c at every step.
    s.g_out.clear();
    for _ in 0..tape.steps {
        s.g_out.extend_from_slice(&gc);
    }
    let mut g_out = std::mem::take(&mut s.g_out);
    let mut g_in = std::mem::take(&mut s.g_in);
    let mut k = n_trunk; // layer index in tapes (head = n_trunk)
    loop {
        let layer = if k == n_trunk {
            head_layer
        } else {
            &net.trunk[k]
        };
        let grad = if k == n_trunk {
            &mut *head_grad
        } else {
            &mut trunk[k]
        };
        let input: &dyn ActiveSource = if k == 0 { spikes } else { &fwd.tapes[k - 1] };
        let lower = if k == 0 { None } else { Some(&mut g_in) };
        layer_backward(layer, &fwd.tapes[k], input, &g_out, cfg, grad, lower, s);
        if k == 0 {
            break;
        }
        std::mem::swap(&mut g_out, &mut g_in);
        k -= 1;
    }
    s.g_out = g_out;
    s.g_in = g_in;
    loss
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forward::{run, run_with};
    use crate::{sample_rng, Network, PsnnConfig};
    use psnn_data::synthetic::{generate, SyntheticConfig};

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn same_tapes(a: &Forward, b: &Forward) -> bool {
        a.tapes.len() == b.tapes.len()
            && a.tapes.iter().zip(&b.tapes).all(|(x, y)| {
                let n = x.n * x.steps;
                x.steps == y.steps
                    && x.o[..n] == y.o[..n]
                    && bits(&x.u[..n]) == bits(&y.u[..n])
                    && bits(&x.rho[..n]) == bits(&y.rho[..n])
                    && bits(&x.sigma[..n]) == bits(&y.sigma[..n])
            })
    }

    fn grad_bits(g: &LayerGrad) -> (Vec<u32>, Option<Vec<u32>>) {
        (bits(&g.mu), g.var.as_deref().map(bits))
    }

    /// The dispatched forward pass and backward pass (AVX2 / AVX-512 where the CPU has them) give
    /// exactly the baseline build's tapes, losses and gradients, with and without weight variances,
    /// stochastic and deterministic. On a CPU without those units both sides are the baseline build.
    #[test]
    fn the_vector_builds_equal_the_baseline_build_bit_for_bit() {
        let bench = generate(&SyntheticConfig {
            per_class: Some(2),
            n_steps: 60,
            ..SyntheticConfig::default()
        });
        let cfg = PsnnConfig::default();
        let samples = &bench.tasks[0].train[..8];
        let mut spiked = 0usize;
        let mut nonzero = 0usize;
        for logvar in [None, Some(-4.0)] {
            let mut net = Network::new(cfg.neuron(), 156, &[48, 40], 2.5, logvar, 7);
            net.add_head(20, 2.5, logvar, 7);
            for (k, s) in samples.iter().enumerate() {
                for stochastic in [true, false] {
                    let (mut fa, mut fb) = (Forward::default(), Forward::default());
                    let (mut ra, mut rb) = (sample_rng(k as u64), sample_rng(k as u64));
                    run(&net, 0, &s.spikes, stochastic.then_some(&mut ra), &mut fa);
                    run_with(&net, 0, &s.spikes, stochastic.then_some(&mut rb), &mut fb);
                    assert!(same_tapes(&fa, &fb), "sample {k} {logvar:?} {stochastic}");
                    spiked += fa
                        .tapes
                        .iter()
                        .map(|t| t.o.iter().filter(|&&o| o != 0).count())
                        .sum::<usize>();
                    let grads = |f: &Forward, base: bool| {
                        let mut trunk: Vec<LayerGrad> =
                            net.trunk.iter().map(LayerGrad::zeros_like).collect();
                        let mut head = LayerGrad::zeros_like(&net.heads[0]);
                        let mut scratch = Backward::default();
                        let label = s.label as usize;
                        let backward = if base {
                            add_sample_gradient_with
                        } else {
                            add_sample_gradient
                        };
                        let loss = backward(
                            &net,
                            0,
                            label,
                            &s.spikes,
                            f,
                            &cfg,
                            &mut trunk,
                            &mut head,
                            &mut scratch,
                        );
                        let mut all: Vec<_> = trunk.iter().map(grad_bits).collect();
                        all.push(grad_bits(&head));
                        (loss.to_bits(), all)
                    };
                    let (a, b) = (grads(&fa, false), grads(&fb, true));
                    assert_eq!(a, b, "gradients of sample {k} {logvar:?} {stochastic}");
                    nonzero +=
                        a.1.iter()
                            .map(|(m, _)| m.iter().filter(|&&x| x != 0).count())
                            .sum::<usize>();
                }
            }
        }
        // The comparison is of real activity and real gradients, not of zeros.
        assert!(
            spiked > 1000 && nonzero > 1000,
            "{spiked} spikes, {nonzero} gradients"
        );
    }
}
