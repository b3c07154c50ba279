//! One layer timestep on each numeric path, in the CORE CONTRACT's operation order.
//!
//! Neuron-major: for neuron i, `I = Σ_{j active, ascending} μ[j·n_out + i]` (and `vs = Σ σ²[j·n_out + i]`),
//! then σ, membrane, ρ and the spike. The inner loop visits only active inputs, so a step costs
//! `O(n_out·(1 + active))`; no accumulator vectors are needed, which keeps the state RAM small.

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

impl Potential for f32 {
    const NUMERIC: Numeric = Numeric::F32;
    type Params = NeuronParams;

    fn params(model: &Model<'_>) -> NeuronParams {
        model.params()
    }

    fn layer_step<I: Iterator<Item = usize> + Clone>(
        p: &NeuronParams,
        layer: &LayerView<'_>,
        input: I,
        u: &mut [f32],
        prev_spikes: &[u8],
        new_spikes: &mut [u8],
        mode: Mode,
        rng: &mut Xoshiro128PlusPlus,
    ) -> usize {
        let n_out = layer.n_out();
        // σ only matters for the stochastic rule: deterministic mode skips the variance sum.
        let need_var = layer.has_variance() && mode == Mode::Stochastic;
        let mut prev = prev_spikes.iter().peekable();
        let mut n = 0;
        for (i, u) in u.iter_mut().take(n_out).enumerate() {
            let spiked_prev = prev.next_if(|&&s| usize::from(s) == i).is_some();
            let mut current = 0.0f32;
            let mut vs = 0.0f32;
            if need_var {
                for j in input.clone() {
                    let k = j * n_out + i;
                    current += layer.mu_at(k);
                    vs += layer.var_at(k);
                }
            } else {
                for j in input.clone() {
                    current += layer.mu_at(j * n_out + i);
                }
            }
            *u = lif::membrane(*u, spiked_prev, p.tau, current);
            let o = match mode {
                Mode::Deterministic => lif::deterministic_spike(*u, p.v_th),
                Mode::Stochastic => {
                    #[cfg(not(feature = "fast-math"))]
                    let rho = {
                        let sigma = lif::escape_sigma(p.base_sigma, vs, p.sigma_floor);
                        lif::firing_probability(*u, p.v_th, sigma)
                    };
                    #[cfg(feature = "fast-math")]
                    let rho = {
                        let sigma = lif::fast::escape_sigma(p.base_sigma, vs, p.sigma_floor);
                        lif::fast::firing_probability(*u, p.v_th, sigma)
                    };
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

    fn params(model: &Model<'_>) -> FixedParams {
        model.fixed_params()
    }

    fn layer_step<I: Iterator<Item = usize> + Clone>(
        p: &FixedParams,
        layer: &LayerView<'_>,
        input: I,
        u: &mut [I16F16],
        prev_spikes: &[u8],
        new_spikes: &mut [u8],
        mode: Mode,
        rng: &mut Xoshiro128PlusPlus,
    ) -> usize {
        let n_out = layer.n_out();
        let has_var = layer.has_variance();
        let need_var = has_var && mode == Mode::Stochastic;
        let shift = layer.shift();
        // σ² of each 4-bit code for this layer (Q8.24 bits), so the inner loop is one load and one add.
        let lut: [u32; 16] =
            core::array::from_fn(|c| q::variance_from_code(layer.var_e0(), c as u8).to_bits());
        // A point-estimate layer's σ is the same for every neuron and step: one square root per step.
        let const_sigma = q::escape_sigma(p.base_sigma, U8F24::ZERO, p.sigma_floor);
        let mut prev = prev_spikes.iter().peekable();
        let mut n = 0;
        for (i, u) in u.iter_mut().take(n_out).enumerate() {
            let spiked_prev = prev.next_if(|&&s| usize::from(s) == i).is_some();
            let mut acc = 0i32;
            let mut vs = 0u32;
            if need_var {
                for j in input.clone() {
                    let k = j * n_out + i;
                    acc = acc.saturating_add(i32::from(layer.code_at(k)));
                    let c = usize::from(layer.var_code_at(k));
                    vs = vs.saturating_add(lut.get(c).copied().unwrap_or(0));
                }
            } else {
                for j in input.clone() {
                    acc = acc.saturating_add(i32::from(layer.code_at(j * n_out + i)));
                }
            }
            let vs = U8F24::from_bits(vs);
            *u = q::membrane(*u, spiked_prev, p.tau, q::current_from_codes(acc, shift));
            let o = match mode {
                Mode::Deterministic => q::deterministic_spike(*u, p.v_th),
                Mode::Stochastic => {
                    let sigma = if has_var {
                        q::escape_sigma(p.base_sigma, vs, p.sigma_floor)
                    } else {
                        const_sigma
                    };
                    let rho = q::firing_probability(*u, p.v_th, sigma);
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
