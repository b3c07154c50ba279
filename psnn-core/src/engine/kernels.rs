//! One layer timestep on each numeric path, in the CORE CONTRACT's operation order.
//!
//! Blocked neuron-major (event-driven): for a block of B = 8 consecutive neurons, the B accumulators stay
//! in registers while the active inputs j are visited in ascending order, adding the B contiguous
//! weights `μ[j·n_out + i0 .. + B]` of row j (one bounds check per row and block) — per neuron exactly
//! the contract's sequence `I = ((0 + μ_j1) + μ_j2) + …`. Then per neuron σ, membrane, ρ and the spike,
//! in index order (so the random draws keep their order). No accumulator vector in RAM; a step costs
//! `O(n_out·(1 + active))`. A point-estimate layer's σ (σ⁻¹ in fixed point) is computed once per step.
//!
//! Stochastic mode decides most spikes without ρ (`lif::SigmaRange`, `lif::fixed::FarBelow`: exact, the
//! same spike the contract's composition gives), so a VCL neuron's variance sum — needed only when the
//! draw falls near ρ — is computed on demand for that neuron (same additions, same order) instead of
//! for every neuron in the block sums.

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

#[inline(always)]
fn word(c: &[u8]) -> f32 {
    match c {
        [a, b, c, d] => f32::from_le_bytes([*a, *b, *c, *d]),
        _ => 0.0,
    }
}

/// Neurons per block on the f32 path (16 accumulators: 8 currents, 8 variance sums in FPU registers).
const BLOCK_F32: usize = 16;
/// Neurons per block on the fixed path (codes and σ² codes are summed in separate passes).
const BLOCK_FIXED: usize = 8;

/// A layer's f32 array: 4-aligned words (`&[f32]`: a version-2 file in an aligned buffer; one FPU load
/// per element) or little-endian bytes ([`LeBytes`]: version-1 files, unaligned buffers; each element
/// assembled from four bytes). Both give the same values, hence the same sums and spikes.
trait F32Array: Copy {
    /// Element `k` (0.0 beyond the end).
    fn at(self, k: usize) -> f32;
    /// `acc[b] += self[off + b]` for each `b < B`, in order, if the whole block is in range.
    fn add_block<const B: usize>(self, off: usize, acc: &mut [f32; B]);
}

/// An f32 array stored as little-endian bytes at any alignment.
#[derive(Clone, Copy)]
struct LeBytes<'a>(&'a [u8]);

impl F32Array for &[f32] {
    #[inline(always)]
    fn at(self, k: usize) -> f32 {
        self.get(k).copied().unwrap_or(0.0)
    }

    #[inline(always)]
    fn add_block<const B: usize>(self, off: usize, acc: &mut [f32; B]) {
        // `get(off..)` then `get(..B)`: no overflow check on `off + B`.
        if let Some(w) = self.get(off..).and_then(|r| r.get(..B)) {
            add_words(&mut acc[..], w);
        }
    }
}

/// `acc[k] += w[k]` for every k, in registers: written out for blocks of 16, 8 and 4 neurons since
/// `opt-level = "s"` does not unroll.
#[inline(always)]
fn add_words(acc: &mut [f32], w: &[f32]) {
    macro_rules! add {
        ($n:literal: $($k:literal)*) => {
            if let (Ok(a), Ok(w)) = (<&mut [f32; $n]>::try_from(&mut *acc), <&[f32; $n]>::try_from(w)) {
                $(a[$k] += w[$k];)*
                return;
            }
        };
    }
    add!(16: 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15);
    add!(8: 0 1 2 3 4 5 6 7);
    add!(4: 0 1 2 3);
    acc.iter_mut().zip(w).for_each(|(a, w)| *a += *w);
}

impl F32Array for LeBytes<'_> {
    #[inline(always)]
    fn at(self, k: usize) -> f32 {
        self.0.get(4 * k..4 * k + 4).map_or(0.0, word)
    }

    #[inline(always)]
    fn add_block<const B: usize>(self, off: usize, acc: &mut [f32; B]) {
        if let Some(w) = self.0.get(4 * off..).and_then(|r| r.get(..4 * B)) {
            add_f32(acc, w);
        }
    }
}

/// Sum the `B` weights (and variances) starting at neuron `i0` over the active rows, f32.
/// The per-row adds are written out ([`add_f32`], [`F32Array::add_block`]) so that they unroll even at
/// `opt-level = "s"` and the accumulators stay in registers. Not inlined: inside the neuron loop the 16
/// accumulators competed with the inlined neuron's constants for the FPU registers and spilled on every
/// row; a call per block of 8 neurons is cheaper.
#[inline(never)]
fn sum_block_f32<const B: usize, A: F32Array, I: Iterator<Item = usize>>(
    mu: A,
    var: Option<A>,
    n_out: usize,
    i0: usize,
    input: I,
    vs: &mut [f32; B],
) -> [f32; B] {
    // The variance sums are written only when summed here (the caller's `vs` stays zero otherwise),
    // so the common call returns just the 8 currents in registers.
    let mut cur = [0.0f32; B];
    match var {
        Some(var) => {
            let mut acc = [0.0f32; B];
            for j in input {
                let off = j * n_out + i0;
                mu.add_block(off, &mut cur);
                var.add_block(off, &mut acc);
            }
            *vs = acc;
        }
        None => {
            for j in input {
                mu.add_block(j * n_out + i0, &mut cur);
            }
        }
    }
    cur
}

/// `acc[k] += f32(w[4k..4k + 4])` for k in `0..B` (B = 8 or 1), unrolled by hand.
#[inline(always)]
fn add_f32<const B: usize>(acc: &mut [f32; B], w: &[u8]) {
    let f = |k: usize| w.get(4 * k..4 * k + 4).map_or(0.0, word);
    if let (Ok(a), true) = (<&mut [f32; 8]>::try_from(&mut acc[..]), w.len() >= 32) {
        a[0] += f(0);
        a[1] += f(1);
        a[2] += f(2);
        a[3] += f(3);
        a[4] += f(4);
        a[5] += f(5);
        a[6] += f(6);
        a[7] += f(7);
    } else {
        for (k, a) in acc.iter_mut().enumerate() {
            *a += f(k);
        }
    }
}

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

/// A layer's variances, for summing one neuron's on demand.
#[cfg_attr(feature = "fast-math", allow(dead_code))]
struct LazyVar<A, I> {
    var: A,
    n_out: usize,
    input: I,
}

#[cfg_attr(feature = "fast-math", allow(dead_code))]
impl<A: F32Array, I: Iterator<Item = usize> + Clone> LazyVar<A, I> {
    /// Neuron `i`'s variance sum: the same additions in the same order as the block sums.
    #[inline(never)]
    fn sum(&self, i: usize) -> f32 {
        let mut vs = 0.0f32;
        for j in self.input.clone() {
            vs += self.var.at(j * self.n_out + i);
        }
        vs
    }
}

/// An upper bound on an f32 sum of `n` variances each `≤ var_max`: the rounded sum is at most
/// `n·var_max·(1 + 2⁻²⁴)ⁿ ≤ 1.004·n·var_max` for `n ≤ 2¹⁶`; the bound adds 1/64 (and is +∞ beyond 2¹⁶).
#[cfg_attr(feature = "fast-math", allow(dead_code))]
#[inline(always)]
fn var_sum_bound(var_max: f32, n: usize) -> f32 {
    if n > 1 << 16 {
        return f32::INFINITY;
    }
    (n as f32 * var_max) * (1.0 + 1.0 / 64.0)
}

impl Neurons<'_, NeuronParams> {
    /// Membrane, then the firing rule (`STOCH`: stochastic, else deterministic; a constant, so the
    /// loop holds no mode test), for neuron `i` with its current and variance sum (`vs` under
    /// `fast-math`, else on demand from `lazy`). The potential was zeroed if the neuron spiked.
    #[inline(always)]
    fn fire_f32<const STOCH: bool, A: F32Array, I: Iterator<Item = usize> + Clone, R>(
        &mut self,
        i: usize,
        u: &mut f32,
        current: f32,
        vs: f32,
        range: &R,
        lazy: Option<&LazyVar<A, I>>,
    ) where
        R: DecideRange,
    {
        let p = self.p;
        *u = lif::membrane(*u, false, p.tau, current);
        let o = if !STOCH {
            lif::deterministic_spike(*u, p.v_th)
        } else {
            #[cfg(not(feature = "fast-math"))]
            {
                let _ = vs;
                let r = self.rng.next_u32();
                range.decide(*u, r).unwrap_or_else(|| {
                    // A point-estimate layer has no variance sum (0.0).
                    let vs = lazy.map_or(0.0, |l| l.sum(i));
                    lif::stochastic_spike(*u, p.v_th, p.base_sigma, vs, p.sigma_floor, r)
                })
            }
            #[cfg(feature = "fast-math")]
            {
                let _ = (lazy, range);
                let sigma = lif::fast::escape_sigma(p.base_sigma, vs, p.sigma_floor);
                let rho = lif::fast::firing_probability(*u, p.v_th, sigma);
                lif::bernoulli_spike(rho, self.rng.next_u32())
            }
        };
        self.push(i, o);
    }
}

/// [`lif::SigmaRange`] where it is used; `()` under `fast-math` (which keeps micromath's ρ everywhere).
trait DecideRange {
    #[allow(dead_code)]
    fn decide(&self, u: f32, r: u32) -> Option<bool>;
}

impl DecideRange for lif::SigmaRange {
    #[inline(always)]
    fn decide(&self, u: f32, r: u32) -> Option<bool> {
        lif::SigmaRange::decide(self, u, r)
    }
}

impl DecideRange for () {
    #[inline(always)]
    fn decide(&self, _: f32, _: u32) -> Option<bool> {
        None
    }
}

/// One f32 layer step over the layer's arrays `mu`, `var` (words or bytes: same results).
#[allow(clippy::too_many_arguments)]
fn step_f32<A: F32Array, I: Iterator<Item = usize> + Clone>(
    p: &NeuronParams,
    layer: &LayerView<'_>,
    mu: A,
    var: Option<A>,
    input: I,
    u: &mut [f32],
    prev_spikes: &[u8],
    new_spikes: &mut [u8],
    mode: Mode,
    rng: &mut Xoshiro128PlusPlus,
) -> usize {
    let n_out = layer.n_out().min(u.len());
    // σ only matters for the stochastic rule: deterministic mode skips the variance sum.
    let need_var = layer.has_variance() && mode == Mode::Stochastic;
    let var = var.filter(|_| need_var);
    // A stochastic VCL layer sums a neuron's variances only when the draw is not decided for every
    // variance sum up to the layer's bound (`lif::SigmaRange`): most never are.
    #[cfg(not(feature = "fast-math"))]
    let lazy = var.map(|var| LazyVar {
        var,
        n_out,
        input: input.clone(),
    });
    #[cfg(not(feature = "fast-math"))]
    let range = lif::SigmaRange::new(
        p.v_th,
        p.base_sigma,
        var.map_or(0.0, |_| {
            var_sum_bound(layer.var_max_f32(), input.clone().count())
        }),
        p.sigma_floor,
    );
    #[cfg(feature = "fast-math")]
    let (lazy, range): (Option<LazyVar<A, I>>, ()) = (None, ());
    let var = var.filter(|_| lazy.is_none());
    let u = u.get_mut(..n_out).unwrap_or(&mut []);
    zero_spiked(u, prev_spikes);
    let mut nn = Neurons {
        p: *p,
        mode,
        out: new_spikes,
        n: 0,
        rng: rng.clone(),
    };
    match mode {
        Mode::Stochastic => {
            neurons_f32::<true, _, _, _>(&mut nn, mu, var, input, u, &range, lazy.as_ref())
        }
        Mode::Deterministic => {
            neurons_f32::<false, _, _, _>(&mut nn, mu, None, input, u, &range, None)
        }
    }
    *rng = nn.rng;
    nn.n
}

/// The neuron loop of an f32 layer: block sums of [`BLOCK_F32`] neurons (then blocks of 8 and 4 and
/// single neurons for the rest), then each neuron's membrane and spike in index order.
#[inline(always)]
fn neurons_f32<
    const STOCH: bool,
    A: F32Array,
    I: Iterator<Item = usize> + Clone,
    R: DecideRange,
>(
    nn: &mut Neurons<'_, NeuronParams>,
    mu: A,
    var: Option<A>,
    input: I,
    u: &mut [f32],
    range: &R,
    lazy: Option<&LazyVar<A, I>>,
) {
    let n_out = u.len();
    let mut blocks = u.chunks_exact_mut(BLOCK_F32);
    for (b, ub) in blocks.by_ref().enumerate() {
        if let Ok(ub) = <&mut [f32; BLOCK_F32]>::try_from(ub) {
            let i0 = b * BLOCK_F32;
            fire_block::<STOCH, BLOCK_F32, _, _, _>(
                nn,
                mu,
                var,
                n_out,
                i0,
                input.clone(),
                ub,
                range,
                lazy,
            );
        }
    }
    // The rest (< 16: a head's 20 = 16 + 4, 36 = 2·16 + 4 classes): a block of 8, of 4, then singles.
    let rest = blocks.into_remainder();
    let mut i0 = n_out - rest.len();
    let (b8, rest) = rest.split_at_mut(rest.len() & 8);
    if let Ok(ub) = <&mut [f32; 8]>::try_from(b8) {
        fire_block::<STOCH, 8, _, _, _>(nn, mu, var, n_out, i0, input.clone(), ub, range, lazy);
        i0 += 8;
    }
    let (b4, rest) = rest.split_at_mut(rest.len() & 4);
    if let Ok(ub) = <&mut [f32; 4]>::try_from(b4) {
        fire_block::<STOCH, 4, _, _, _>(nn, mu, var, n_out, i0, input.clone(), ub, range, lazy);
        i0 += 4;
    }
    for (k, u) in rest.iter_mut().enumerate() {
        let ub: &mut [f32; 1] = core::array::from_mut(u);
        fire_block::<STOCH, 1, _, _, _>(nn, mu, var, n_out, i0 + k, input.clone(), ub, range, lazy);
    }
}

/// The sums of `B` neurons from `i0`, then their membranes and spikes.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn fire_block<
    const STOCH: bool,
    const B: usize,
    A: F32Array,
    I: Iterator<Item = usize> + Clone,
    R: DecideRange,
>(
    nn: &mut Neurons<'_, NeuronParams>,
    mu: A,
    var: Option<A>,
    n_out: usize,
    i0: usize,
    input: I,
    u: &mut [f32; B],
    range: &R,
    lazy: Option<&LazyVar<A, I>>,
) {
    let mut vs = [0.0f32; B];
    let cur = sum_block_f32(mu, var, n_out, i0, input, &mut vs);
    for (k, u) in u.iter_mut().enumerate() {
        nn.fire_f32::<STOCH, _, _, _>(i0 + k, u, cur[k], vs[k], range, lazy);
    }
}

impl Potential for f32 {
    const NUMERIC: Numeric = Numeric::F32;
    type Params = NeuronParams;
    const ZERO_PARAMS: NeuronParams = NeuronParams {
        tau: 0.0,
        v_th: 0.0,
        lambda: 0.0,
        base_sigma: 0.0,
        sigma_floor: 0.0,
    };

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
        // Aligned words when the file sits 4-aligned in memory (version 2), else the same values byte-wise.
        match (layer.mu_words(), layer.var_words()) {
            (Some(mu), Some(var)) => step_f32(
                p,
                layer,
                mu,
                var,
                input,
                u,
                prev_spikes,
                new_spikes,
                mode,
                rng,
            ),
            _ => {
                let (mu, var) = layer.raw();
                let (mu, var) = (LeBytes(mu), var.map(LeBytes));
                step_f32(
                    p,
                    layer,
                    mu,
                    var,
                    input,
                    u,
                    prev_spikes,
                    new_spikes,
                    mode,
                    rng,
                )
            }
        }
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
            *o = lif::f32math::exp(Self::logit(p, c) - m);
            sum += *o;
        }
        for o in out.iter_mut().take(counts.len()) {
            *o /= sum;
        }
    }
}

/// Sum the `B` weight codes (and σ² codes through `lut`) starting at neuron `i0` over the active rows.
/// Not inlined, for the same reason as [`sum_block_f32`].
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
