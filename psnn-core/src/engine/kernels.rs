//! One layer timestep on each numeric path, in the operation order of the core contract (crate docs,
//! "Core contract").
//!
//! Event-driven: a step visits only the weight rows `μ[j·n_out ..]` of the active inputs j, in
//! ascending order, so it costs `O(n_out·(1 + active))`.
//! - f32: for a block of B consecutive neurons (16, then 8, 4, 1 for the rest) the B accumulators stay
//!   in registers while the rows are visited, adding the B contiguous weights of row j (one bounds check
//!   per row and block) — per neuron exactly the contract's sequence `I = ((0 + μ_j1) + μ_j2) + …`.
//! - fixed point: the exact integer code sums, whose order is free: packed lanes of four codes per word,
//!   rows outer and four at a time into a stack buffer of lane sums (up to 128 neurons at a time); per
//!   byte (blocks of 8, then 1) where the codes are not aligned words.
//!
//! Then per neuron σ, membrane, ρ and the spike, in index order (so the random draws keep their order).
//! A point-estimate layer's σ (σ⁻¹ in fixed point) is computed once per step. The previous step's
//! spikes reset their neurons by zeroing the stored potential before the step ([`zero_spiked`]), not by
//! a test per neuron.
//!
//! Stochastic mode decides most spikes without ρ (`lif::SigmaRange`, `lif::fixed::SigmaRange`: exact,
//! the same spike the contract's composition gives), so a VCL neuron's variance sum — needed only when
//! the draw falls near ρ — is computed on demand for that neuron (same additions, same order) instead of
//! for every neuron in the current sums.

use super::Mode;
use crate::model::{LayerView, Model, Numeric};
use crate::rng::Xoshiro128PlusPlus;

/// The fixed-point path: packed code sums of aligned words or per-byte sums, the firing rules, `impl Potential
/// for I16F16`.
mod fixed_point;
/// The f32 path: block sums of aligned words or little-endian bytes, the firing rules, `impl Potential
/// for f32`.
mod float;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for fixed::types::I16F16 {}
}

/// A numeric path: `f32` (libm, or micromath with `fast-math`) or [`I16F16`](fixed::types::I16F16) (integer only).
/// Membrane potentials, logits and probabilities are reported in this type.
pub trait Potential:
    sealed::Sealed + Copy + Default + PartialEq + PartialOrd + core::fmt::Debug
{
    /// The model numeric this path runs.
    const NUMERIC: Numeric;
    /// Neuron parameters in this path's representation.
    type Params: Copy + core::fmt::Debug;
    /// All-zero parameters (of an engine bound to no model).
    fn zero_params() -> Self::Params;
    /// Read the parameters from a model of matching numeric.
    fn params(model: &Model<'_>) -> Self::Params;
    /// Advance one layer by one timestep. `spikes[..n_prev]` holds the layer's own spikes of the previous
    /// step (ascending); the new spike indices are written over them (those are read first), and their
    /// count is returned.
    #[allow(clippy::too_many_arguments)]
    fn layer_step<I: Iterator<Item = usize> + Clone>(
        p: &Self::Params,
        layer: &LayerView<'_>,
        input: I,
        u: &mut [Self],
        spikes: &mut [u8],
        n_prev: usize,
        mode: Mode,
        rng: &mut Xoshiro128PlusPlus,
    ) -> usize;
    /// `λ·count`.
    fn logit(p: &Self::Params, count: u16) -> Self;
    /// Softmax of `λ·counts` into `out` (as many entries as both have).
    fn softmax(p: &Self::Params, counts: &[u16], out: &mut [Self]);
}

#[inline(always)]
fn push_spike(spikes: &mut [u8], n: &mut usize, i: usize) {
    if let Some(s) = spikes.get_mut(*n) {
        *s = i as u8;
        *n += 1;
    }
}

/// The per-neuron half of a layer step: parameters, the new spike list and a local copy of the random
/// stream (written back after the layer, so its state stays in registers).
/// A plain struct with an always-inlined method rather than a closure: at `opt-level = "s"` LLVM kept
/// the closure out of line (a call, spills and parameter reloads per neuron).
struct Neurons<'s, P> {
    p: P,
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
fn zero_spiked<T: Default>(u: &mut [T], spikes: &[u8], n_prev: usize) {
    for &s in spikes.get(..n_prev).unwrap_or(&[]) {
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
