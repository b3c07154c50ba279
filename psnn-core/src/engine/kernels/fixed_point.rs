//! The fixed-point path of a layer timestep, in two passes: every neuron's membrane (Eq. 1) from the exact
//! integer sums of the active rows' weight codes (packed four to a word when the codes are 4-aligned in
//! memory, else per byte: the same sums), then every neuron's firing rule in index order (one draw per
//! neuron in stochastic mode), compiled once per rule. The membrane needs no draw, so the two passes
//! give the spikes and the random stream of the one-pass order.
//!
//! Packed sums: a little-endian word holds the codes of four consecutive neurons. XOR with `0x80808080`
//! turns each `i8` code `q` into the byte `q + 128 ∈ 0..=255`; masking with `0x00FF00FF` (the word, and
//! the word shifted right by 8) gives two words of two 16-bit lanes each, and adding those per row sums
//! four neurons' offset codes in four lanes without carries between them for up to 256 rows
//! (`256·255 < 2¹⁶`). A neuron's code sum is then its lane minus `128·rows`: the exact integer sum. Per
//! word of four weights: one load, one XOR, two masks (one with a shift), two adds. The lane sums of a
//! layer step sit in a stack buffer (256 B for up to 128 neurons at a time) that takes the active rows
//! four at a time.

use super::{push_spike, zero_spiked, Mode, Potential};
use crate::lif::fixed as q;
use crate::model::{FixedParams, LayerView, Model, Numeric};
use crate::rng::{Rng, Xoshiro128PlusPlus};
use fixed::types::{I16F16, U8F24};

/// Rows a packed lane sum can take before a 16-bit lane could carry (`256·255 < 2¹⁶`).
const MAX_PACKED_ROWS: usize = 256;

/// The fixed path's neuron constants, computed once when an engine loads a model: the parameters, σ₀²
/// and σ_floor², σ⁻¹ and the range decision for a σ² sum of 0 (point-estimate layers, steps without
/// input), the decay.
#[derive(Debug, Clone, Copy)]
pub struct FixedConsts {
    p: FixedParams,
    sq: q::SigmaSquares,
    const_inv: q::InvSigma,
    range0: q::SigmaRange,
    decay: q::Decay,
    /// ARMv6-M: `range0`'s `at_hi` per `sh_lo` (a division per layer step otherwise); empty elsewhere.
    at_hi: [u32; AT_HI_LEN],
}

/// Entries of [`FixedConsts::at_hi`]: one per `sh_lo ∈ 4..=19` on ARMv6-M (where the 32-bit form of the
/// range decision runs), none where the 64-bit form does.
const AT_HI_LEN: usize = if q::LONG_MUL { 0 } else { 16 };

impl FixedConsts {
    fn new(p: FixedParams) -> Self {
        let sq = q::SigmaSquares::new(p.base_sigma, p.sigma_floor);
        let range0 = q::SigmaRange::new(p.v_th, sq, 0);
        let table = if AT_HI_LEN == 0 {
            [0; 16]
        } else {
            range0.at_hi_table()
        };
        FixedConsts {
            p,
            sq,
            const_inv: q::escape_inv_sigma(sq, U8F24::ZERO),
            range0,
            decay: q::Decay::new(p.tau),
            at_hi: core::array::from_fn(|k| table.get(k).copied().unwrap_or(0)),
        }
    }
}

/// A VCL layer's σ² sum of one neuron over the step's active rows (behind `dyn`, so that the neuron
/// loop is compiled once, not once per input iterator type).
trait VarSums {
    /// Neuron `i`'s σ² sum in Q8.24 bits, saturating, in row order.
    fn sum(&self, i: usize) -> u32;
}

/// A VCL layer's σ² codes and their Q8.24 values, for summing one neuron's on demand.
struct LazyCodes<'v, I> {
    var: &'v [u8],
    n_out: usize,
    e0: u8,
    input: I,
}

impl<I: Iterator<Item = usize> + Clone> VarSums for LazyCodes<'_, I> {
    fn sum(&self, i: usize) -> u32 {
        let n_out = self.n_out;
        // [`q::variance_from_code`] by its table: code 15 is σ² = 0.
        let e0 = usize::from(self.e0);
        let var_of = |c: u8| match c {
            15.. => 0,
            c => q::VARIANCE_Q24
                .get(e0 + usize::from(c))
                .copied()
                .unwrap_or(0),
        };
        let mut vs = 0u32;
        if n_out.is_multiple_of(2) {
            // Rows start on a byte: neuron i is nibble (i & 1) of byte i/2 of every row.
            let (half, b0, sh) = (n_out / 2, i / 2, 4 * (i & 1));
            for j in self.input.clone() {
                let c = self.var.get(j * half + b0).map_or(15, |&b| (b >> sh) & 15);
                vs = vs.saturating_add(var_of(c));
            }
        } else {
            for j in self.input.clone() {
                let k = j * n_out + i;
                let c = self.var.get(k / 2).map_or(15, |&b| {
                    if k.is_multiple_of(2) {
                        b & 15
                    } else {
                        b >> 4
                    }
                });
                vs = vs.saturating_add(var_of(c));
            }
        }
        vs
    }
}

/// What the firing rule of a layer step reads: the constants, the step's range decision and, for a VCL
/// layer, its σ² sums.
struct FireCtx<'c> {
    k: &'c FixedConsts,
    range: &'c q::SigmaRange,
    lazy: Option<&'c dyn VarSums>,
}

/// The spike of a neuron the far-below test did not settle (≈ 20 % of the draws): the range decision,
/// else [`exact_spike`]. Out of line and cold (for the register allocation), so that the firing loop
/// keeps its few constants in registers.
#[cold]
#[inline(never)]
fn near_spike(ctx: &FireCtx<'_>, u: I16F16, r: u32, i: usize) -> bool {
    near_spike_inline(ctx, u, r, i)
}

/// [`near_spike`] for neuron `i`, pushing a spike to `out` (`n` spikes so far) itself: on ARMv6-M the
/// firing loop then keeps neither the spike count nor the output in registers.
#[cold]
#[inline(never)]
fn near_spike_push(ctx: &FireCtx<'_>, u: I16F16, r: u32, i: usize, out: &mut [u8], n: &mut usize) {
    if near_spike_inline(ctx, u, r, i) {
        push_spike(out, n, i);
    }
}

/// The body of [`near_spike`] and [`near_spike_push`].
#[inline(always)]
fn near_spike_inline(ctx: &FireCtx<'_>, u: I16F16, r: u32, i: usize) -> bool {
    match ctx.range.decide_near(u, r) {
        Some(o) => o,
        None => exact_spike(ctx, u, r, i),
    }
}

/// The exact rule for a draw no shortcut settled (≈ 2 % of the draws): the neuron's σ² sum (VCL
/// layers), σ⁻¹, ρ, the comparison.
#[cold]
#[inline(never)]
fn exact_spike(ctx: &FireCtx<'_>, u: I16F16, r: u32, i: usize) -> bool {
    let k = ctx.k;
    let inv = match ctx.lazy {
        Some(l) => q::escape_inv_sigma(k.sq, U8F24::from_bits(l.sum(i))),
        None => k.const_inv,
    };
    q::bernoulli_spike(q::firing_probability(u, k.p.v_th, inv), r)
}

/// The stochastic rule for every neuron of the layer, in index order, on the potentials of this step
/// (one draw per neuron); the spikes go to `out`, their count is returned.
#[inline(never)]
fn fire_stochastic(
    ctx: &FireCtx<'_>,
    u: &[I16F16],
    out: &mut [u8],
    rng: &mut Xoshiro128PlusPlus,
) -> usize {
    let far = ctx.range.far();
    // Locals, not fields behind `&mut`: the random state and the spike count stay in registers.
    let mut g = rng.clone();
    let mut n = 0;
    if q::LONG_MUL {
        for (i, &x) in u.iter().enumerate() {
            let r = g.next_u32();
            if !far.silent(x, r) && near_spike(ctx, x, r, i) {
                push_spike(out, &mut n, i);
            }
        }
    } else {
        // ARMv6-M: no neuron index in the loop (one register fewer); the rare unsettled neuron's is
        // found from the iterator.
        let mut it = u.iter();
        while let Some(&x) = it.next() {
            let r = g.next_u32();
            if !far.silent(x, r) {
                let i = u.len() - it.len() - 1;
                near_spike_push(ctx, x, r, i, out, &mut n);
            }
        }
    }
    *rng = g;
    n
}

/// The deterministic rule (`u ≥ V_th`, no draw) for every neuron of the layer.
#[inline(never)]
fn fire_deterministic(v_th: I16F16, u: &[I16F16], out: &mut [u8]) -> usize {
    let mut n = 0;
    for (i, &u) in u.iter().enumerate() {
        if q::deterministic_spike(u, v_th) {
            push_spike(out, &mut n, i);
        }
    }
    n
}

/// The membrane constants of a layer step: the decay, the weight shift and the packed sums' offset.
#[derive(Clone, Copy)]
struct MembraneStep {
    decay: q::Decay,
    shift: u8,
    /// `−128·rows`: a lane holds the code sum plus `128·rows`.
    bias: i32,
}

impl MembraneStep {
    /// Eq. 1 for one neuron: `u ← ⌊τ·u⌋ + I` (Q16.16, saturating). The potential was zeroed if the
    /// neuron spiked at the previous step.
    #[inline(always)]
    fn integrate(&self, u: &mut I16F16, current: i32) {
        *u = I16F16::from_bits(self.decay.apply(u.to_bits()).saturating_add(current));
    }

    /// Eq. 1 from a packed lane (`shift ≤ 16`): the current is `(lane − 128·rows)·2^(16 − shift)`, the
    /// exact [`q::current_from_codes`] of the code sum (which lies in `[−2¹⁵, 2¹⁵)` for `rows ≤ 256`, so the
    /// product is below 2³¹ in magnitude and nothing saturates).
    #[inline(always)]
    fn integrate_lane(&self, u: &mut I16F16, lane: u32) {
        let sum = (lane as i32).wrapping_add(self.bias);
        self.integrate(u, sum << (16 - u32::from(self.shift)));
    }

    /// The four neurons of one word of codes from their lanes: `even` holds neurons 0 (low half) and 2,
    /// `odd` neurons 1 and 3.
    #[inline(always)]
    fn integrate_lanes(&self, u: &mut [I16F16; 4], even: u32, odd: u32) {
        let [u0, u1, u2, u3] = u;
        self.integrate_lane(u0, even & 0xFFFF);
        self.integrate_lane(u1, odd & 0xFFFF);
        self.integrate_lane(u2, even >> 16);
        self.integrate_lane(u3, odd >> 16);
    }
}

/// Words of lane sums [`integrate_rows`] keeps on the stack at a time: 32 words, 128 neurons (256 B).
const ROW_CHUNK: usize = 32;

/// A row of words that add nothing to the lane sums (`FLIP ^ FLIP = 0`): stands in for a row beyond the
/// array, which the engine never passes (it checks its inputs).
const NO_ROW: [u32; ROW_CHUNK] = [0x8080_8080; ROW_CHUNK];

/// `e += (w ^ FLIP) & LANES`, `o += ((w ^ FLIP) >> 8) & LANES` (module docs).
#[inline(always)]
fn add_word(e: &mut u32, o: &mut u32, w: u32) {
    let x = w ^ 0x8080_8080;
    *e = e.wrapping_add(x & 0x00FF_00FF);
    *o = o.wrapping_add((x >> 8) & 0x00FF_00FF);
}

/// Four rows into the lane sums `acc`, word by word (zipped, so no bounds check per word; written out
/// since `opt-level = "s"` does not unroll).
#[inline(always)]
fn add_four_rows(acc: &mut [[u32; 2]], r: [&[u32]; 4]) {
    let [r0, r1, r2, r3] = r;
    for ((((a, &w0), &w1), &w2), &w3) in acc.iter_mut().zip(r0).zip(r1).zip(r2).zip(r3) {
        let [mut e, mut o] = *a;
        add_word(&mut e, &mut o, w0);
        add_word(&mut e, &mut o, w1);
        add_word(&mut e, &mut o, w2);
        add_word(&mut e, &mut o, w3);
        *a = [e, o];
    }
}

/// One row into the lane sums `acc`.
#[inline(always)]
fn add_one_row(acc: &mut [[u32; 2]], r: &[u32]) {
    for (a, &w) in acc.iter_mut().zip(r) {
        let [mut e, mut o] = *a;
        add_word(&mut e, &mut o, w);
        *a = [e, o];
    }
}

/// Membranes of a whole layer from packed sums (`u.len()` a multiple of 4, codes `mu` as words, at most
/// [`MAX_PACKED_ROWS`] active rows, weight shift ≤ 16), rows outer: the lane sums of up to
/// [`ROW_CHUNK`] words wait on the stack while the active rows are added four at a time, so each word
/// of lane sums is loaded and stored once per four rows and a row's set-up is paid once per chunk.
/// Neuron blocks with their sums in registers cost more per row on both Cortex-M classes: the set-up
/// of each row (index load, offset, bounds check) recurs for every block, and on ARMv6-M the
/// accumulators spill.
#[inline(never)]
fn integrate_rows<I: Iterator<Item = usize> + Clone>(
    mu: &[u32],
    m: &MembraneStep,
    input: &I,
    u: &mut [I16F16],
) {
    let row_words = u.len() / 4;
    let (quads, _) = u.as_chunks_mut::<4>();
    let row = |j: usize, c0: usize, len: usize| -> &[u32] {
        mu.get(j * row_words + c0..)
            .and_then(|r| r.get(..len))
            .unwrap_or(&NO_ROW[..len])
    };
    for (c, quads) in quads.chunks_mut(ROW_CHUNK).enumerate() {
        let (c0, len) = (c * ROW_CHUNK, quads.len());
        let mut acc = [[0u32; 2]; ROW_CHUNK];
        let acc = &mut acc[..len];
        // Fused, so that the groups of four never skip a row after the end.
        let mut rows = input.clone().fuse();
        loop {
            match (rows.next(), rows.next(), rows.next(), rows.next()) {
                (Some(a), Some(b), Some(c), Some(d)) => add_four_rows(
                    acc,
                    [
                        row(a, c0, len),
                        row(b, c0, len),
                        row(c, c0, len),
                        row(d, c0, len),
                    ],
                ),
                (a, b, c, _) => {
                    for j in [a, b, c].into_iter().flatten() {
                        add_one_row(acc, row(j, c0, len));
                    }
                    break;
                }
            }
        }
        for (q, &[e, o]) in quads.iter_mut().zip(acc.iter()) {
            m.integrate_lanes(q, e, o);
        }
    }
}

/// Membranes of the `B` neurons `u` from `i0`, summing one code byte per weight (any alignment, any
/// `n_out`, any number of rows).
#[inline(never)]
fn integrate_bytes<const B: usize, I: Iterator<Item = usize>>(
    mu: &[u8],
    n_out: usize,
    i0: usize,
    m: &MembraneStep,
    input: I,
    u: &mut [I16F16],
) {
    let mut acc = [0i32; B];
    for j in input {
        if let Some(w) = mu.get(j * n_out + i0..).and_then(|r| r.get(..B)) {
            // Exact in i32: |code| ≤ 128 and fewer than 2¹⁶ rows (the model's widths are below 2¹⁶).
            for (a, &b) in acc.iter_mut().zip(w) {
                *a = a.wrapping_add(i32::from(b as i8));
            }
        }
    }
    for (u, &s) in u.iter_mut().zip(&acc) {
        m.integrate(u, q::current_from_codes(s, m.shift).to_bits());
    }
}

/// Eq. 1 for every neuron of a fixed layer: packed sums when the codes are 4-aligned words, rows whole
/// words (`n_out` a multiple of 4), the weight shift at most 16 (weights up to ≈ 2⁻⁹ and more) and at
/// most [`MAX_PACKED_ROWS`] rows are active, all in range; per byte otherwise (blocks of 8, then single
/// neurons). The same currents either way.
fn integrate_layer<I: Iterator<Item = usize> + Clone>(
    m: &MembraneStep,
    layer: &LayerView<'_>,
    n_active: usize,
    input: I,
    u: &mut [I16F16],
) {
    let n_out = u.len();
    let words = layer.mu_code_words().filter(|_| {
        n_out == layer.n_out()
            && n_out.is_multiple_of(4)
            && m.shift <= 16
            && n_active <= MAX_PACKED_ROWS
    });
    match words {
        Some(mu) => integrate_rows(mu, m, &input, u),
        None => {
            let mu = layer.raw().0;
            let mut blocks = u.chunks_exact_mut(8);
            for (b, block) in blocks.by_ref().enumerate() {
                integrate_bytes::<8, _>(mu, n_out, 8 * b, m, input.clone(), block);
            }
            let rest = blocks.into_remainder();
            let i0 = n_out - rest.len();
            for (k, x) in rest.iter_mut().enumerate() {
                let one = core::slice::from_mut(x);
                integrate_bytes::<1, _>(mu, n_out, i0 + k, m, input.clone(), one);
            }
        }
    }
}

impl Potential for I16F16 {
    const NUMERIC: Numeric = Numeric::Fixed;
    type Params = FixedConsts;

    fn zero_params() -> FixedConsts {
        FixedConsts::new(FixedParams {
            tau: I16F16::ZERO,
            v_th: I16F16::ZERO,
            lambda: I16F16::ZERO,
            base_sigma: I16F16::ZERO,
            sigma_floor: I16F16::ZERO,
        })
    }

    fn params(model: &Model<'_>) -> FixedConsts {
        FixedConsts::new(model.fixed_params())
    }

    fn layer_step<I: Iterator<Item = usize> + Clone>(
        k: &FixedConsts,
        layer: &LayerView<'_>,
        input: I,
        u: &mut [I16F16],
        spikes: &mut [u8],
        n_prev: usize,
        mode: Mode,
        rng: &mut Xoshiro128PlusPlus,
    ) -> usize {
        let n_out = layer.n_out().min(u.len());
        // Every active row is in range: the engine checks the first layer's inputs (`StepError`), and a
        // later layer's inputs are the previous layer's spikes, below its width (the model's shapes
        // chain). The packed sums count on it (`bias`); a row out of range would only be skipped.
        let n_active = input.clone().count();
        let u = u.get_mut(..n_out).unwrap_or(&mut []);
        zero_spiked(u, spikes, n_prev);
        let m = MembraneStep {
            decay: k.decay,
            shift: layer.shift(),
            bias: -128 * n_active.min(MAX_PACKED_ROWS) as i32,
        };
        integrate_layer(&m, layer, n_active, input.clone(), u);
        if mode == Mode::Deterministic {
            return fire_deterministic(k.p.v_th, u, spikes);
        }
        // A VCL layer's σ² sums lie in [0, active rows · largest code σ²] (saturating, like the sums);
        // code 0 is the layer's largest σ². Without input (or variances) the sum is 0.
        let var = layer.raw().1.filter(|_| n_active > 0);
        let step_range;
        let range = match var {
            Some(_) => {
                let bound = q::saturating_mul_u32(
                    u32::try_from(n_active).unwrap_or(u32::MAX),
                    q::variance_from_code(layer.var_e0(), 0).to_bits(),
                );
                step_range = k.range0.for_bound_with(bound, &k.at_hi);
                &step_range
            }
            None => &k.range0,
        };
        let lazy = var.map(|var| LazyCodes {
            var,
            n_out: layer.n_out(),
            e0: layer.var_e0(),
            input,
        });
        let ctx = FireCtx {
            k,
            range,
            lazy: lazy.as_ref().map(|l| l as &dyn VarSums),
        };
        fire_stochastic(&ctx, u, spikes, rng)
    }

    fn logit(k: &FixedConsts, count: u16) -> I16F16 {
        k.p.lambda.saturating_mul_int(i32::from(count))
    }

    fn softmax(k: &FixedConsts, counts: &[u16], out: &mut [I16F16]) {
        let m = counts
            .iter()
            .map(|&c| Self::logit(k, c))
            .max()
            .unwrap_or(I16F16::ZERO);
        let mut sum = 0u64;
        for (o, &c) in out.iter_mut().zip(counts) {
            *o = q::exp_neg(m.saturating_sub(Self::logit(k, c)));
            sum += u64::from(o.to_bits() as u32);
        }
        let sum = sum.max(1);
        for o in out.iter_mut().take(counts.len()) {
            let e = u64::from(o.to_bits() as u32);
            *o = I16F16::from_bits(((e << 16) / sum) as i32);
        }
    }
}
