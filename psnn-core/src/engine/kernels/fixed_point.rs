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
//! word of four weights: one load, one XOR, two masks (one with a shift), two adds.

use super::{push_spike, zero_spiked, Mode, Neurons, Potential};
use crate::lif::fixed as q;
use crate::model::{FixedParams, LayerView, Model, Numeric};
use crate::rng::{Rng, Xoshiro128PlusPlus};
use fixed::types::{I16F16, U8F24};

/// Neurons per packed block: 8, four accumulator words.
const BLOCK: usize = 8;

/// Whether the packed path also takes blocks of 16 neurons: on ARMv6-M (the Cortex-M0/M0+ class,
/// recognised by its lack of 32-bit atomics), measured faster there; on a Cortex-M4 two blocks of 8
/// cost fewer instructions per row than one of 16, whose accumulators spill.
const WIDE: bool = cfg!(all(target_arch = "arm", not(target_has_atomic = "32")));

/// Rows a packed block sum can take before a 16-bit lane could carry (`256·255 < 2¹⁶`).
const MAX_PACKED_ROWS: usize = 256;

/// Per-step constants of a fixed-point layer.
#[derive(Clone, Copy)]
struct FixedStep {
    tau: I16F16,
    v_th: I16F16,
    shift: u8,
    sq: q::SigmaSquares,
    /// σ⁻¹ of a point-estimate layer (every neuron's).
    const_inv: q::InvSigma,
    range: q::SigmaRange,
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

/// The exact rule for a draw no shortcut settled (≈ 2 % of the draws): the neuron's σ² sum (VCL layers),
/// σ⁻¹, ρ, the comparison.
#[inline(never)]
fn exact_spike(c: &FixedStep, u: I16F16, r: u32, i: usize, lazy: Option<&dyn VarSums>) -> bool {
    let inv = match lazy {
        Some(l) => q::escape_inv_sigma(c.sq, U8F24::from_bits(l.sum(i))),
        None => c.const_inv,
    };
    q::bernoulli_spike(q::firing_probability(u, c.v_th, inv), r)
}

/// The firing rule of every neuron of the layer, in index order, on the potentials of this step
/// (`STOCH`: stochastic, one draw per neuron; else deterministic). Compiled once per rule.
#[inline(never)]
fn fire_layer<const STOCH: bool>(
    nn: &mut Neurons<'_, FixedStep>,
    u: &[I16F16],
    lazy: Option<&dyn VarSums>,
) {
    // Locals, not fields behind `&mut`: the random state and the spike count stay in registers.
    let c = nn.p;
    let mut rng = nn.rng.clone();
    let (out, mut n) = (&mut *nn.out, nn.n);
    for (i, &u) in u.iter().enumerate() {
        let o = if STOCH {
            let r = rng.next_u32();
            match c.range.decide(u, r) {
                Some(o) => o,
                None => exact_spike(&c, u, r, i, lazy),
            }
        } else {
            q::deterministic_spike(u, c.v_th)
        };
        if o {
            push_spike(out, &mut n, i);
        }
    }
    nn.rng = rng;
    nn.n = n;
}

/// Eq. 1 for one neuron: `u ← τ·u + I` (Q16.16, saturating; τ ∈ [0, 1] in every decoded model, so the
/// product needs no range test). The potential was zeroed if the neuron spiked at the previous step.
#[inline(always)]
fn integrate(u: &mut I16F16, tau: i32, current: i32) {
    *u = I16F16::from_bits(q::decay_unit(tau, u.to_bits()).saturating_add(current));
}

/// `even[k] += (w[k] ^ 0x80808080) & 0x00FF00FF`, `odd[k] += ((w[k] ^ 0x80808080) >> 8) & 0x00FF00FF`
/// (module docs), written out for 4, 2 and 1 words since `opt-level = "s"` does not unroll.
#[inline(always)]
fn add_packed<const WORDS: usize>(even: &mut [u32; WORDS], odd: &mut [u32; WORDS], w: &[u32]) {
    const FLIP: u32 = 0x8080_8080;
    const LANES: u32 = 0x00FF_00FF;
    macro_rules! add {
        ($n:literal: $($k:literal)*) => {
            if let (Ok(e), Ok(o), Ok(w)) = (
                <&mut [u32; $n]>::try_from(&mut even[..]),
                <&mut [u32; $n]>::try_from(&mut odd[..]),
                <&[u32; $n]>::try_from(w),
            ) {
                $(
                    let x = w[$k] ^ FLIP;
                    e[$k] = e[$k].wrapping_add(x & LANES);
                    o[$k] = o[$k].wrapping_add((x >> 8) & LANES);
                )*
                return;
            }
        };
    }
    add!(4: 0 1 2 3);
    add!(2: 0 1);
    add!(1: 0);
}

/// Packed lane sums of `4·WORDS` neurons over the active rows: `rows_from` holds the layer's words from
/// the block's first, rows are `row_words` words apart. Not inlined, like the f32 block sums: the
/// accumulators need the registers (a call per block costs less than the spills of an inlined loop).
#[inline(never)]
fn block_sums<const WORDS: usize, I: Iterator<Item = usize>>(
    rows_from: &[u32],
    row_words: usize,
    input: I,
) -> ([u32; WORDS], [u32; WORDS]) {
    let (mut even, mut odd) = ([0u32; WORDS], [0u32; WORDS]);
    for j in input {
        if let Some(w) = rows_from.get(j * row_words..).and_then(|r| r.get(..WORDS)) {
            add_packed(&mut even, &mut odd, w);
        }
    }
    (even, odd)
}

/// [`block_sums`] of `4·WORDS` neurons when rows are a multiple of `WORDS` words: the rows as chunks of
/// `WORDS` words, so that a row costs one bounds check against the chunk count (no subtraction).
#[inline(never)]
fn block_sums_chunks<const WORDS: usize, I: Iterator<Item = usize>>(
    chunks_from: &[[u32; WORDS]],
    row_chunks: usize,
    input: I,
) -> ([u32; WORDS], [u32; WORDS]) {
    let (mut even, mut odd) = ([0u32; WORDS], [0u32; WORDS]);
    for j in input {
        if let Some(w) = chunks_from.get(j * row_chunks) {
            add_packed(&mut even, &mut odd, w);
        }
    }
    (even, odd)
}

/// Membranes of the 4·WORDS neurons `u` from their lane sums (see [`integrate_packed`] for `k`).
#[inline(always)]
fn integrate_lanes(
    even: &[u32],
    odd: &[u32],
    (scale, bias, tau): (i32, i32, i32),
    u: &mut [I16F16],
) {
    let cur = |lane: u32| (lane as i32).wrapping_mul(scale).wrapping_add(bias);
    for (u4, (&e, &o)) in u.chunks_exact_mut(4).zip(even.iter().zip(odd)) {
        if let [u0, u1, u2, u3] = u4 {
            integrate(u0, tau, cur(e & 0xFFFF));
            integrate(u1, tau, cur(o & 0xFFFF));
            integrate(u2, tau, cur(e >> 16));
            integrate(u3, tau, cur(o >> 16));
        }
    }
}

/// Membranes of a whole layer (`u.len()` a multiple of 4, codes `mu` as words, `rows ≤ 256` active
/// rows, all in range, weight shift ≤ 16): blocks of [`BLOCK`] neurons, then one of 4.
///
/// A code sum lies in `[−2¹⁵, 2¹⁵)` (`rows ≤ 256`, `|code| ≤ 128`), and the current is that sum times
/// `2^(16 − shift)`, exactly [`q::current_from_codes`] (which cannot saturate there): computed as
/// `lane·scale + bias` with `bias = −128·rows·scale` in wrapping arithmetic, exact because the true
/// value lies in `[−2³¹, 2³¹)`.
#[inline(never)]
fn integrate_packed<I: Iterator<Item = usize> + Clone>(
    mu: &[u32],
    rows: usize,
    c: &FixedStep,
    input: I,
    u: &mut [I16F16],
) {
    let row_words = u.len() / 4;
    let scale = 1i32 << (16 - c.shift.min(16));
    let k = (
        scale,
        (-128 * rows as i32).wrapping_mul(scale),
        c.tau.to_bits(),
    );
    let mut i0 = 0;
    let mut rest = u;
    // Blocks of 16 on ARMv6-M where rows are whole chunks of 4 words (its per-row overhead outweighs the
    // spills of eight accumulators); else of 8 (pairs of words, or single words).
    if WIDE && row_words.is_multiple_of(4) {
        let (quads, _) = mu.as_chunks::<4>();
        let mut blocks = rest.chunks_exact_mut(16);
        for (b, block) in blocks.by_ref().enumerate() {
            let from = quads.get(b..).unwrap_or(&[]);
            let (even, odd) = block_sums_chunks(from, row_words / 4, input.clone());
            integrate_lanes(&even, &odd, k, block);
            i0 += 16;
        }
        rest = blocks.into_remainder();
    }
    let (pairs, _) = mu.as_chunks::<2>();
    let mut blocks = rest.chunks_exact_mut(BLOCK);
    for block in blocks.by_ref() {
        let (even, odd) = if row_words.is_multiple_of(2) {
            let from = pairs.get(i0 / 8..).unwrap_or(&[]);
            block_sums_chunks(from, row_words / 2, input.clone())
        } else {
            block_sums::<2, _>(mu.get(i0 / 4..).unwrap_or(&[]), row_words, input.clone())
        };
        integrate_lanes(&even, &odd, k, block);
        i0 += BLOCK;
    }
    let rest = blocks.into_remainder();
    if !rest.is_empty() {
        let from = mu.get(row_words - rest.len() / 4..).unwrap_or(&[]);
        let (even, odd) = block_sums::<1, _>(from, row_words, input);
        integrate_lanes(&even, &odd, k, rest);
    }
}

/// Membranes of the `B` neurons `u` from `i0`, summing one code byte per weight (any alignment, any
/// `n_out`, any number of rows).
#[inline(never)]
fn integrate_bytes<const B: usize, I: Iterator<Item = usize>>(
    mu: &[u8],
    n_out: usize,
    i0: usize,
    c: &FixedStep,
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
        integrate(
            u,
            c.tau.to_bits(),
            q::current_from_codes(s, c.shift).to_bits(),
        );
    }
}

/// Eq. 1 for every neuron of a fixed layer: packed sums when the codes are 4-aligned words, rows whole
/// words (`n_out` a multiple of 4), the weight shift at most 16 (weights up to ≈ 2⁻⁹ and more) and at most [`MAX_PACKED_ROWS`] rows are active, all in range (blocks
/// of [`BLOCK`] neurons, then 8, then 4); per byte otherwise (blocks of 8, then single neurons). The
/// same currents either way.
fn integrate_layer<I: Iterator<Item = usize> + Clone>(
    c: &FixedStep,
    layer: &LayerView<'_>,
    n_active: usize,
    input: I,
    u: &mut [I16F16],
) {
    let n_out = u.len();
    let words = layer.mu_code_words().filter(|_| {
        n_out == layer.n_out()
            && n_out.is_multiple_of(4)
            && c.shift <= 16
            && n_active <= MAX_PACKED_ROWS
    });
    match words {
        Some(mu) => integrate_packed(mu, n_active, c, input, u),
        None => {
            let mu = layer.raw().0;
            let (mut i0, mut rest) = (0, u);
            while !rest.is_empty() {
                let (block, tail) = rest.split_at_mut(if rest.len() >= 8 { 8 } else { 1 });
                match block.len() {
                    8 => integrate_bytes::<8, _>(mu, n_out, i0, c, input.clone(), block),
                    _ => integrate_bytes::<1, _>(mu, n_out, i0, c, input.clone(), block),
                }
                i0 += block.len();
                rest = tail;
            }
        }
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
        // Every active row is in range: the engine checks the first layer's inputs (`StepError`), and a
        // later layer's inputs are the previous layer's spikes, below its width (the model's shapes
        // chain). The packed sums count on it (`bias`); a row out of range would only be skipped.
        let n_active = input.clone().count();
        let stoch = mode == Mode::Stochastic;
        let var = layer.raw().1.filter(|_| stoch);
        let sq = q::SigmaSquares::new(p.base_sigma, p.sigma_floor);
        // The step's σ² sums lie in [0, active rows · largest code σ²] (saturating, like the sums); code 0
        // is the layer's largest σ².
        let bound = match var {
            Some(_) => u32::try_from(n_active)
                .unwrap_or(u32::MAX)
                .saturating_mul(q::variance_from_code(layer.var_e0(), 0).to_bits()),
            None => 0,
        };
        let lazy = var.map(|var| LazyCodes {
            var,
            n_out: layer.n_out(),
            e0: layer.var_e0(),
            input: input.clone(),
        });
        let mut nn = Neurons {
            p: FixedStep {
                tau: p.tau,
                v_th: p.v_th,
                shift: layer.shift(),
                sq,
                const_inv: q::escape_inv_sigma(sq, U8F24::ZERO),
                // Deterministic mode draws nothing: a range that decides nothing costs nothing.
                range: if stoch {
                    q::SigmaRange::new(p.v_th, sq, bound)
                } else {
                    q::SigmaRange::new(p.v_th, q::SigmaSquares { base: 0, floor: 0 }, 0)
                },
            },
            out: new_spikes,
            n: 0,
            rng: rng.clone(),
        };
        let u = u.get_mut(..n_out).unwrap_or(&mut []);
        zero_spiked(u, prev_spikes);
        integrate_layer(&nn.p, layer, n_active, input, u);
        if stoch {
            fire_layer::<true>(&mut nn, u, lazy.as_ref().map(|l| l as &dyn VarSums));
        } else {
            fire_layer::<false>(&mut nn, u, None);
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
