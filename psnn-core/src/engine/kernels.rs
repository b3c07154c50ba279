//! One layer timestep on each numeric path, in the CORE CONTRACT's operation order.
//!
//! Row-wise (event-driven): for each active input j, ascending, weight row j is added into an accumulator
//! vector (`acc[i] += μ[j·n_out + i]`, and `σ²` likewise) — per neuron the identical sequence of additions
//! `I = ((0 + μ_j1) + μ_j2) + …` as the contract's neuron-major loop — then per neuron σ, membrane, ρ and
//! the spike. Rows are contiguous, so the inner loop is bounds-check free; a step costs
//! `O(n_out·(1 + active))`. A point-estimate layer's σ (σ⁻¹ in fixed point) is computed once per step.

use super::Mode;
use crate::lif::{self, fixed as q};
use crate::model::{FixedParams, LayerView, Model, Numeric};
use crate::params::NeuronParams;
use crate::rng::{Rng, Xoshiro128PlusPlus};
use fixed::types::{I16F16, U8F24};

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for fixed::types::I16F16 {}
}

/// A numeric path: `f32` (libm, or micromath with `fast-math`) or [`I16F16`] (integer only).
/// Membrane potentials, logits and probabilities are reported in this type.
pub trait Potential:
    sealed::Sealed + Copy + Default + PartialEq + PartialOrd + core::fmt::Debug
{
    /// The model numeric this path runs.
    const NUMERIC: Numeric;
    /// Neuron parameters in this path's representation.
    type Params: Copy + core::fmt::Debug;
    /// Per-neuron accumulator of one step: (current, variance sum).
    type Acc: Copy + Default + core::fmt::Debug;
    /// Read the parameters from a model of matching numeric.
    fn params(model: &Model<'_>) -> Self::Params;
    /// Advance one layer by one timestep; writes the new spike indices into `new_spikes` and returns
    /// their count. `prev_spikes` are the layer's own spikes of the previous step (ascending).
    #[allow(clippy::too_many_arguments)]
    fn layer_step<I: Iterator<Item = usize> + Clone>(
        p: &Self::Params,
        layer: &LayerView<'_>,
        input: I,
        u: &mut [Self],
        acc: &mut [Self::Acc],
        prev_spikes: &[u8],
        new_spikes: &mut [u8],
        mode: Mode,
        rng: &mut Xoshiro128PlusPlus,
    ) -> usize;
    /// `λ·count`.
    fn logit(p: &Self::Params, count: u16) -> Self;
    /// Softmax of `λ·counts` into `out` (as many entries as both have).
    fn softmax(p: &Self::Params, counts: &[u16], out: &mut [Self]);
}

#[inline(always)]
fn push_spike(new_spikes: &mut [u8], n: &mut usize, i: usize) {
    if let Some(s) = new_spikes.get_mut(*n) {
        *s = i as u8;
        *n += 1;
    }
}

#[inline(always)]
fn word(c: &[u8]) -> f32 {
    match c {
        [a, b, c, d] => f32::from_le_bytes([*a, *b, *c, *d]),
        _ => 0.0,
    }
}

impl Potential for f32 {
    const NUMERIC: Numeric = Numeric::F32;
    type Params = NeuronParams;
    type Acc = (f32, f32);

    fn params(model: &Model<'_>) -> NeuronParams {
        model.params()
    }

    fn layer_step<I: Iterator<Item = usize> + Clone>(
        p: &NeuronParams,
        layer: &LayerView<'_>,
        input: I,
        u: &mut [f32],
        acc: &mut [(f32, f32)],
        prev_spikes: &[u8],
        new_spikes: &mut [u8],
        mode: Mode,
        rng: &mut Xoshiro128PlusPlus,
    ) -> usize {
        let n_out = layer.n_out().min(acc.len()).min(u.len());
        let (acc, u) = (&mut acc[..n_out], &mut u[..n_out]);
        // σ only matters for the stochastic rule: deterministic mode skips the variance sum.
        let need_var = layer.has_variance() && mode == Mode::Stochastic;
        acc.fill((0.0, 0.0));
        for j in input {
            let row = layer.mu_row(j).chunks_exact(4);
            if need_var {
                let vrow = layer.var_row_f32(j).chunks_exact(4);
                for ((a, w), v) in acc.iter_mut().zip(row).zip(vrow) {
                    a.0 += word(w);
                    a.1 += word(v);
                }
            } else {
                for (a, w) in acc.iter_mut().zip(row) {
                    a.0 += word(w);
                }
            }
        }
        #[cfg(feature = "fast-math")]
        use lif::fast::{escape_sigma, firing_probability};
        #[cfg(not(feature = "fast-math"))]
        use lif::{escape_sigma, firing_probability};
        // Without variances vs = 0 for every neuron, so σ is one value per step (same bits as per neuron).
        let const_sigma = escape_sigma(p.base_sigma, 0.0, p.sigma_floor);
        let mut prev = prev_spikes.iter().peekable();
        let mut n = 0;
        for (i, (u, &(current, vs))) in u.iter_mut().zip(acc.iter()).enumerate() {
            let spiked_prev = prev.next_if(|&&s| usize::from(s) == i).is_some();
            *u = lif::membrane(*u, spiked_prev, p.tau, current);
            let o = match mode {
                Mode::Deterministic => lif::deterministic_spike(*u, p.v_th),
                Mode::Stochastic => {
                    let sigma = if need_var {
                        escape_sigma(p.base_sigma, vs, p.sigma_floor)
                    } else {
                        const_sigma
                    };
                    let rho = firing_probability(*u, p.v_th, sigma);
                    lif::bernoulli_spike(rho, rng.next_u32())
                }
            };
            if o {
                push_spike(new_spikes, &mut n, i);
            }
        }
        n
    }

    fn logit(p: &NeuronParams, count: u16) -> f32 {
        p.lambda * f32::from(count)
    }

    fn softmax(p: &NeuronParams, counts: &[u16], out: &mut [f32]) {
        let m = counts
            .iter()
            .map(|&c| Self::logit(p, c))
            .fold(f32::NEG_INFINITY, f32::max);
        let mut sum = 0.0f32;
        for (o, &c) in out.iter_mut().zip(counts) {
            *o = libm::expf(Self::logit(p, c) - m);
            sum += *o;
        }
        for o in out.iter_mut().take(counts.len()) {
            *o /= sum;
        }
    }
}

impl Potential for I16F16 {
    const NUMERIC: Numeric = Numeric::Fixed;
    type Params = FixedParams;
    type Acc = (i32, u32);

    fn params(model: &Model<'_>) -> FixedParams {
        model.fixed_params()
    }

    fn layer_step<I: Iterator<Item = usize> + Clone>(
        p: &FixedParams,
        layer: &LayerView<'_>,
        input: I,
        u: &mut [I16F16],
        acc: &mut [(i32, u32)],
        prev_spikes: &[u8],
        new_spikes: &mut [u8],
        mode: Mode,
        rng: &mut Xoshiro128PlusPlus,
    ) -> usize {
        let n_out = layer.n_out().min(acc.len()).min(u.len());
        let (acc, u) = (&mut acc[..n_out], &mut u[..n_out]);
        let need_var = layer.has_variance() && mode == Mode::Stochastic;
        let shift = layer.shift();
        acc.fill((0, 0));
        if need_var {
            // σ² of each 4-bit code for this layer (Q8.24 bits), so the inner loop is one load and one add.
            let lut: [u32; 16] =
                core::array::from_fn(|c| q::variance_from_code(layer.var_e0(), c as u8).to_bits());
            let var = |c: u8| lut.get(usize::from(c & 15)).copied().unwrap_or(0);
            for j in input {
                let row = layer.mu_row(j);
                // Code sums are exact in i32: |code| ≤ 128 and at most 2¹⁶ active inputs per step.
                for (a, &w) in acc.iter_mut().zip(row) {
                    a.0 = a.0.wrapping_add(i32::from(w as i8));
                }
                if let Some(vrow) = layer.var_row_packed(j) {
                    for (a, &b) in acc.chunks_exact_mut(2).zip(vrow) {
                        if let [lo, hi] = a {
                            lo.1 = lo.1.saturating_add(var(b));
                            hi.1 = hi.1.saturating_add(var(b >> 4));
                        }
                    }
                } else {
                    for (i, a) in acc.iter_mut().enumerate() {
                        a.1 = a.1.saturating_add(var(layer.var_code_at(j * n_out + i)));
                    }
                }
            }
        } else {
            for j in input {
                for (a, &w) in acc.iter_mut().zip(layer.mu_row(j)) {
                    a.0 = a.0.wrapping_add(i32::from(w as i8));
                }
            }
        }
        let sq = q::SigmaSquares::new(p.base_sigma, p.sigma_floor);
        // A point-estimate layer's σ⁻¹ is the same for every neuron: one inverse root per step.
        let const_inv = q::escape_inv_sigma(sq, U8F24::ZERO);
        let mut prev = prev_spikes.iter().peekable();
        let mut n = 0;
        for (i, (u, &(code_sum, vs))) in u.iter_mut().zip(acc.iter()).enumerate() {
            let spiked_prev = prev.next_if(|&&s| usize::from(s) == i).is_some();
            *u = q::membrane(
                *u,
                spiked_prev,
                p.tau,
                q::current_from_codes(code_sum, shift),
            );
            let o = match mode {
                Mode::Deterministic => q::deterministic_spike(*u, p.v_th),
                Mode::Stochastic => {
                    let inv = if need_var {
                        q::escape_inv_sigma(sq, U8F24::from_bits(vs))
                    } else {
                        const_inv
                    };
                    let rho = q::firing_probability(*u, p.v_th, inv);
                    q::bernoulli_spike(rho, rng.next_u32())
                }
            };
            if o {
                push_spike(new_spikes, &mut n, i);
            }
        }
        n
    }

    fn logit(p: &FixedParams, count: u16) -> I16F16 {
        p.lambda.saturating_mul_int(i32::from(count))
    }

    fn softmax(p: &FixedParams, counts: &[u16], out: &mut [I16F16]) {
        let m = counts
            .iter()
            .map(|&c| Self::logit(p, c))
            .max()
            .unwrap_or(I16F16::ZERO);
        let mut sum = 0u64;
        for (o, &c) in out.iter_mut().zip(counts) {
            *o = q::exp_neg(m.saturating_sub(Self::logit(p, c)));
            sum += u64::from(o.to_bits() as u32);
        }
        let sum = sum.max(1);
        for o in out.iter_mut().take(counts.len()) {
            let e = u64::from(o.to_bits() as u32);
            *o = I16F16::from_bits(((e << 16) / sum) as i32);
        }
    }
}
