//! One layer timestep on each numeric path, in the CORE CONTRACT's operation order.
//!
//! Blocked neuron-major (event-driven): for a block of B consecutive neurons (f32: 16, then 8, 4, 1 for
//! the rest; fixed: 8, then 1), the B accumulators stay in registers while the active inputs j are
//! visited in ascending order, adding the B contiguous weights `μ[j·n_out + i0 .. + B]` of row j (one
//! bounds check per row and block) — per neuron exactly the contract's sequence `I = ((0 + μ_j1) + μ_j2)
//! + …`. Then per neuron σ, membrane, ρ and the spike, in index order (so the random draws keep their
//! order). No accumulator vector in RAM; a step costs `O(n_out·(1 + active))`. A point-estimate layer's
//! σ (σ⁻¹ in fixed point) is computed once per step. The previous step's spikes reset their neurons by
//! zeroing the stored potential before the step ([`zero_spiked`]), not by a test per neuron.
//!
//! Stochastic mode decides most spikes without ρ (`lif::SigmaRange`, `lif::fixed::FarBelow`: exact, the
//! same spike the contract's composition gives), so a VCL neuron's variance sum — needed only when the
//! draw falls near ρ — is computed on demand for that neuron (same additions, same order) instead of
//! for every neuron in the block sums.

use super::Mode;
use crate::lif::fixed as q;
use crate::model::{FixedParams, LayerView, Model, Numeric};
use crate::rng::{Rng, Xoshiro128PlusPlus};
use fixed::types::{I16F16, U8F24};

/// The f32 path: block sums of aligned words or little-endian bytes, the firing rules, `impl Potential
/// for f32`.
mod float;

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
    /// All-zero parameters (of an engine bound to no model).
    const ZERO_PARAMS: Self::Params;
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

/// Neurons per block on the fixed path (codes and σ² codes are summed in separate passes).
const BLOCK_FIXED: usize = 8;

/// The per-neuron half of a layer step: parameters, the new spike list and a local copy of the random
/// stream (written back after the layer, so its state stays in registers).
/// A plain struct with an always-inlined method rather than a closure: at `opt-level = "s"` LLVM kept
/// the closure out of line (a call, spills and parameter reloads per neuron).
struct Neurons<'s, P> {
    p: P,
    mode: Mode,
    out: &'s mut [u8],
    n: usize,
    rng: Xoshiro128PlusPlus,
}

/// Zero the potential of every neuron that spiked at the previous step, so that the neuron loop needs
/// no list of previous spikes: `membrane(0, false, τ, I) = τ·0 + I` is bit for bit `membrane(u, true,
/// τ, I) = 0 + I` on both paths — f32: τ is finite and ≥ 0, so τ·0 is ±0, and ±0 + I = +0 + I because a
/// current summed from +0 is never −0; Q16.16: τ·0 = 0 exactly. (Test:
/// `engine::tests::zeroed_potential_is_the_reset`.) After the step every potential is the new one.
#[inline(always)]
fn zero_spiked<T: Default>(u: &mut [T], prev_spikes: &[u8]) {
    for &s in prev_spikes {
        if let Some(x) = u.get_mut(usize::from(s)) {
            *x = T::default();
        }
    }
}

impl<P> Neurons<'_, P> {
    #[inline(always)]
    fn push(&mut self, i: usize, o: bool) {
        if o {
            push_spike(self.out, &mut self.n, i);
        }
    }
}

/// Sum the `B` weight codes (and σ² codes through `lut`) starting at neuron `i0` over the active rows.
/// Not inlined, for the same reason as the f32 block sums (`float::sum_block_f32`).
#[inline(never)]
fn sum_block_fixed<const B: usize, I: Iterator<Item = usize> + Clone>(
    layer: &LayerView<'_>,
    lut: Option<&[u32; 16]>,
    i0: usize,
    input: I,
) -> ([i32; B], [u32; B]) {
    let n_out = layer.n_out();
    let (mu, var) = layer.raw();
    let mut acc = [0i32; B];
    let mut vs = [0u32; B];
    let var_of = |lut: &[u32; 16], c: u8| lut.get(usize::from(c & 15)).copied().unwrap_or(0);
    // Packed σ² bytes line up with the block when rows start on a byte (n_out even) and B is even.
    let packed =
        var.filter(|_| B.is_multiple_of(2) && n_out.is_multiple_of(2) && i0.is_multiple_of(2));
    // Two passes (codes, then σ² codes) keep fewer values live, so the 8 accumulators stay in registers.
    for j in input.clone() {
        let off = j * n_out + i0;
        // Code sums are exact in i32: |code| ≤ 128 and at most 2¹⁶ active inputs per step.
        if let Some(w) = mu.get(off..off + B) {
            let c = |k: usize| i32::from(w.get(k).map_or(0, |&b| b as i8));
            if let Ok(a) = <&mut [i32; 8]>::try_from(&mut acc[..]) {
                a[0] = a[0].wrapping_add(c(0));
                a[1] = a[1].wrapping_add(c(1));
                a[2] = a[2].wrapping_add(c(2));
                a[3] = a[3].wrapping_add(c(3));
                a[4] = a[4].wrapping_add(c(4));
                a[5] = a[5].wrapping_add(c(5));
                a[6] = a[6].wrapping_add(c(6));
                a[7] = a[7].wrapping_add(c(7));
            } else {
                for (k, a) in acc.iter_mut().enumerate() {
                    *a = a.wrapping_add(c(k));
                }
            }
        }
    }
    let Some(lut) = lut else {
        return (acc, vs);
    };
    for j in input {
        let off = j * n_out + i0;
        let bytes = packed.and_then(|v| v.get(off / 2..off / 2 + B / 2));
        match (bytes, <&mut [u32; 8]>::try_from(&mut vs[..])) {
            (Some(&[b0, b1, b2, b3]), Ok(s)) => {
                s[0] = s[0].saturating_add(var_of(lut, b0));
                s[1] = s[1].saturating_add(var_of(lut, b0 >> 4));
                s[2] = s[2].saturating_add(var_of(lut, b1));
                s[3] = s[3].saturating_add(var_of(lut, b1 >> 4));
                s[4] = s[4].saturating_add(var_of(lut, b2));
                s[5] = s[5].saturating_add(var_of(lut, b2 >> 4));
                s[6] = s[6].saturating_add(var_of(lut, b3));
                s[7] = s[7].saturating_add(var_of(lut, b3 >> 4));
            }
            _ => {
                for (k, s) in vs.iter_mut().enumerate() {
                    *s = s.saturating_add(var_of(lut, layer.var_code_at(off + k)));
                }
            }
        }
    }
    (acc, vs)
}

/// Per-step constants of a fixed-point layer.
#[derive(Clone, Copy)]
struct FixedStep {
    p: FixedParams,
    shift: u8,
    sq: q::SigmaSquares,
    const_inv: q::InvSigma,
    far: q::FarBelow,
}

/// A fixed layer's σ² codes and their Q8.24 values, for summing one neuron's on demand.
struct LazyCodes<'v, 'm, I> {
    layer: &'v LayerView<'m>,
    lut: &'v [u32; 16],
    input: I,
}

impl<I: Iterator<Item = usize> + Clone> LazyCodes<'_, '_, I> {
    /// Neuron `i`'s σ² sum: the same saturating additions in the same order as the block sums.
    #[inline(never)]
    fn sum(&self, i: usize) -> u32 {
        let n_out = self.layer.n_out();
        let mut vs = 0u32;
        for j in self.input.clone() {
            let c = self.layer.var_code_at(j * n_out + i);
            vs = vs.saturating_add(self.lut.get(usize::from(c & 15)).copied().unwrap_or(0));
        }
        vs
    }
}

impl Neurons<'_, FixedStep> {
    /// Membrane, then the firing rule, for neuron `i` with its code sum; its σ² sum (VCL layers) is
    /// computed only when the far-below shortcut does not settle the draw.
    #[inline(always)]
    fn fire_fixed<I: Iterator<Item = usize> + Clone>(
        &mut self,
        i: usize,
        u: &mut I16F16,
        code_sum: i32,
        lazy: Option<&LazyCodes<'_, '_, I>>,
    ) {
        let c = self.p;
        let current = q::current_from_codes(code_sum, c.shift);
        *u = q::membrane(*u, false, c.p.tau, current);
        let o = match self.mode {
            Mode::Deterministic => q::deterministic_spike(*u, c.p.v_th),
            Mode::Stochastic => {
                let r = self.rng.next_u32();
                if c.far.silent(*u, r) {
                    false
                } else {
                    let inv = match lazy {
                        Some(l) => q::escape_inv_sigma(c.sq, U8F24::from_bits(l.sum(i))),
                        None => c.const_inv,
                    };
                    q::bernoulli_spike(q::firing_probability(*u, c.p.v_th, inv), r)
                }
            }
        };
        self.push(i, o);
    }
}

impl Potential for I16F16 {
    const NUMERIC: Numeric = Numeric::Fixed;
    type Params = FixedParams;
    const ZERO_PARAMS: FixedParams = FixedParams {
        tau: I16F16::ZERO,
        v_th: I16F16::ZERO,
        lambda: I16F16::ZERO,
        base_sigma: I16F16::ZERO,
        sigma_floor: I16F16::ZERO,
    };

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
        let n_out = layer.n_out().min(u.len());
        let need_var = layer.has_variance() && mode == Mode::Stochastic;
        let shift = layer.shift();
        // σ² of each 4-bit code for this layer (Q8.24 bits), so the inner loop is one load and one add.
        let lut: [u32; 16] = if need_var {
            core::array::from_fn(|c| q::variance_from_code(layer.var_e0(), c as u8).to_bits())
        } else {
            [0; 16]
        };
        let sq = q::SigmaSquares::new(p.base_sigma, p.sigma_floor);
        // A point-estimate layer's σ⁻¹ is the same for every neuron: one inverse root per step.
        let const_inv = q::escape_inv_sigma(sq, U8F24::ZERO);
        // σ² sums are computed per neuron on demand (`q::FarBelow` settles most neurons without one):
        // bounded by the count of active inputs times the largest code's σ² (saturating, like the sums).
        let far = if mode == Mode::Stochastic {
            let bound = if need_var {
                let n = u32::try_from(input.clone().count()).unwrap_or(u32::MAX);
                n.saturating_mul(lut.iter().copied().max().unwrap_or(0))
            } else {
                0
            };
            q::FarBelow::new(p.v_th, q::escape_inv_sigma(sq, U8F24::from_bits(bound)))
        } else {
            q::FarBelow::new(p.v_th, q::InvSigma { m: 0, shift: 0 })
        };
        let lazy = Some(LazyCodes {
            layer,
            lut: &lut,
            input: input.clone(),
        })
        .filter(|_| need_var);
        let mut nn = Neurons {
            p: FixedStep {
                p: *p,
                shift,
                sq,
                const_inv,
                far,
            },
            mode,
            out: new_spikes,
            n: 0,
            rng: rng.clone(),
        };
        let u = u.get_mut(..n_out).unwrap_or(&mut []);
        zero_spiked(u, prev_spikes);
        let (blocks, tail) = u.split_at_mut(n_out - n_out % BLOCK_FIXED);
        for (b, ub) in blocks.chunks_exact_mut(BLOCK_FIXED).enumerate() {
            let i0 = b * BLOCK_FIXED;
            let (acc, _) = sum_block_fixed::<BLOCK_FIXED, _>(layer, None, i0, input.clone());
            for (k, u) in ub.iter_mut().enumerate() {
                nn.fire_fixed(i0 + k, u, acc[k], lazy.as_ref());
            }
        }
        let i0 = blocks.len();
        for (k, u) in tail.iter_mut().enumerate() {
            let (acc, _) = sum_block_fixed::<1, _>(layer, None, i0 + k, input.clone());
            nn.fire_fixed(i0 + k, u, acc[0], lazy.as_ref());
        }
        *rng = nn.rng;
        nn.n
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
