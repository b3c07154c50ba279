//! The same neuron in fixed point, integer operations only (runs on an FPU-less Cortex-M0+).
//!
//! Q formats (all saturating; see also `FORMAT.md`):
//! - potentials `u`, currents `I`, τ, V_th, λ, σ₀, σ_floor, σ, the logistic argument z: [`I16F16`]
//!   (signed Q16.16, range ±32768, resolution 2⁻¹⁶ ≈ 1.5·10⁻⁵);
//! - weights: `i8` codes `q` with a per-layer power-of-two scale, `w = q·2^−shift`, `shift ∈ 0..=24`;
//!   a current is the exact integer sum of the active codes, converted once with [`current_from_codes`];
//! - weight variances σ² and their sums: [`U8F24`] (unsigned Q8.24, up to 256, resolution 6·10⁻⁸);
//!   per weight a 4-bit code, see [`variance_from_code`];
//! - firing probability ρ: [`U8F24`] in `[0, 1]` (2²⁴ means 1), compared with the top 24 bits of the
//!   PRNG word, exactly the uniform that the f32 path builds.
//!
//! The logistic is a 257-entry table of ρ(k/16), k = 0..256, with linear interpolation and the
//! symmetry ρ(−z) = 1 − ρ(z); beyond |z| ≥ 16 it saturates. No division and no 64-bit arithmetic per
//! neuron: the noise enters as its inverse σ⁻¹ = (σ²)^−½ ([`inv_sigma`]: table + one Newton step,
//! 32-bit), and `z = (u − V_th)·σ⁻¹` is one 32×32→32 multiply of the top 15 bits of `|u − V_th|` by
//! σ⁻¹'s 17-bit mantissa ([`firing_probability`]). A point-estimate layer's σ⁻¹ is computed once per step.
//! Tables are computed at compile time (const evaluation); no floating point runs on the target.

use fixed::types::{I16F16, U8F24};

mod decide;
pub use decide::{FarBelow, SigmaRange};

/// Whether the target has a 32×32→64 multiply: not ARMv6-M (the Cortex-M0/M0+ class, recognised by its
/// lack of 32-bit atomics), where the fixed path keeps to 32-bit products.
pub(crate) const LONG_MUL: bool = !cfg!(all(target_arch = "arm", not(target_has_atomic = "32")));

/// `1.0` in the Q0.24 probability scale.
pub const ONE_Q24: u32 = 1 << 24;

/// Eq. 1 in Q16.16, saturating: `u = (o_prev ? 0 : τ·u_prev) + I`, `τ·u` rounded toward −∞.
///
/// For `0 ≤ τ ≤ 1` (every trained model) the product is two 32-bit multiplies on the 16-bit halves of `u`
/// (exact, cannot overflow since `|τ·u| ≤ |u|`), so no 64-bit multiply runs on a Cortex-M0.
#[inline(always)]
#[must_use]
pub fn membrane(u_prev: I16F16, spiked_prev: bool, tau: I16F16, current: I16F16) -> I16F16 {
    let kept = if spiked_prev {
        0
    } else {
        let (t, u) = (tau.to_bits(), u_prev.to_bits());
        if (0..=1 << 16).contains(&t) {
            decay_unit(t, u)
        } else {
            saturate_i32((i64::from(t) * i64::from(u)) >> 16)
        }
    };
    I16F16::from_bits(kept.saturating_add(current.to_bits()))
}

/// `⌊τ·u⌋` in Q16.16 bits for `0 ≤ τ ≤ 1` (`t = τ` bits in `0..=2¹⁶`), exact. On ARMv6-M (no 64-bit
/// multiply; recognised by its lack of 32-bit atomics) two 32-bit products on the 16-bit halves of `u`,
/// neither of which can overflow; elsewhere one 32×32→64 product. The same bits either way (tested).
/// [`membrane`]'s product for such τ; the engine calls it directly, since a decoded model's τ is always
/// in `[0, 1]` (the numeric contract).
#[inline(always)]
#[must_use]
pub fn decay_unit(t: i32, u: i32) -> i32 {
    if !LONG_MUL {
        let hi = t * (u >> 16);
        let lo = ((t as u32 * (u as u32 & 0xFFFF)) >> 16) as i32;
        hi + lo
    } else {
        ((i64::from(t) * i64::from(u)) >> 16) as i32
    }
}

/// [`decay_unit`] for one τ ∈ `[0, 1]` and many potentials, set up once per layer step: `⌊τ·u⌋` as the
/// high word of one 32×32→64 product plus `u` or 0 — one `smmla` (and an `and`) on a Cortex-M4 —
/// with `k = τ·2³²` for τ < ½ and `k = (τ − 1)·2³²` (and `+ u`) for τ ≥ ½, both in `i32`:
/// `⌊(τ − 1)·u⌋ + u = ⌊τ·u⌋` since `u` is an integer. On ARMv6-M, [`decay_unit`] itself (no 64-bit
/// product there). The same bits as [`decay_unit`] for every `u` (tested).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decay {
    t: i32,
    k: i32,
    keep: i32,
}

impl Decay {
    /// The decay by `tau`, clamped to `[0, 1]` (a decoded model's τ always lies there).
    #[must_use]
    pub fn new(tau: I16F16) -> Self {
        let t = tau.to_bits().clamp(0, 1 << 16);
        let (k, keep) = if t < 1 << 15 {
            (t << 16, 0)
        } else {
            ((t - (1 << 16)) << 16, -1)
        };
        Decay { t, k, keep }
    }

    /// `⌊τ·u⌋` of Q16.16 bits `u`.
    #[inline(always)]
    #[must_use]
    pub fn apply(self, u: i32) -> i32 {
        if !LONG_MUL {
            decay_unit(self.t, u)
        } else {
            (((i64::from(self.k) * i64::from(u)) >> 32) as i32).wrapping_add(u & self.keep)
        }
    }
}

/// `a·b` saturating at `u32::MAX`; on ARMv6-M by `saturating_mul_narrow` (`u32::saturating_mul` calls
/// a 64-bit multiply there).
#[inline(always)]
#[must_use]
pub fn saturating_mul_u32(a: u32, b: u32) -> u32 {
    if LONG_MUL {
        a.saturating_mul(b)
    } else {
        saturating_mul_narrow(a, b)
    }
}

/// `a·b` saturating at `u32::MAX` from 32-bit products: exact when both factors are below 2¹⁶; else the
/// smaller must be below 2¹⁶ and its product with the larger's high half too, and then the sum of the
/// two partial products decides.
#[inline(always)]
pub(crate) fn saturating_mul_narrow(a: u32, b: u32) -> u32 {
    let (big, small) = if a >= b { (a, b) } else { (b, a) };
    if big >> 16 == 0 {
        return big * small;
    }
    if small >> 16 != 0 {
        return u32::MAX;
    }
    let hi = (big >> 16) * small;
    if hi >> 16 != 0 {
        return u32::MAX;
    }
    (hi << 16).saturating_add((big & 0xFFFF) * small)
}

/// The current `I = Σ_j q_j·2^−shift` from the exact integer sum of the active inputs' weight codes.
#[inline(always)]
#[must_use]
pub fn current_from_codes(code_sum: i32, shift: u8) -> I16F16 {
    let bits = if shift <= 16 {
        let s = u32::from(16 - shift);
        if code_sum.unsigned_abs() < 1 << (31 - s) {
            code_sum << s
        } else if code_sum < 0 {
            i32::MIN
        } else {
            i32::MAX
        }
    } else {
        code_sum >> u32::from(shift - 16).min(31)
    };
    I16F16::from_bits(bits)
}

/// 4-bit variance code → σ² in Q8.24: codes `c ∈ 0..=14` mean `σ² = 2^−(e0 + c)/2` (half-octave steps below
/// the layer's largest variance `2^−e0/2`); code 15 means σ² = 0.
#[inline(always)]
#[must_use]
pub fn variance_from_code(e0: u8, code: u8) -> U8F24 {
    if code >= 15 {
        return U8F24::ZERO;
    }
    let e = u32::from(e0) + u32::from(code);
    let mant: u32 = if e & 1 == 0 { ONE_Q24 } else { 11_863_283 }; // 2²⁴, round(2²⁴/√2)
    let sh = e >> 1;
    U8F24::from_bits(if sh >= 32 { 0 } else { mant >> sh })
}

/// [`variance_from_code`] as a table over `e = e0 + code` (`code < 15`): `VARIANCE_Q24[e]` is the σ² of
/// exponent `e` in Q8.24 bits, 0 from `e = 64` on (and beyond the table). No per-step set-up.
pub const VARIANCE_Q24: [u32; 64] = {
    let mut t = [0u32; 64];
    let mut e = 0;
    while e < 64 {
        let mant: u32 = if e & 1 == 0 { ONE_Q24 } else { 11_863_283 };
        t[e] = mant >> (e >> 1);
        e += 1;
    }
    t
};

/// `σ⁻¹` as `m·2^e`-style scale for [`firing_probability`]: `z_bits = |Δu_bits|·m·2^shift` (see
/// [`inv_sigma`]). `m = 0` encodes σ = 0 (the step function).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InvSigma {
    /// Mantissa of `σ⁻¹`, `≈ 2¹⁵·X^−½` for the normalised `X ∈ [¼, 1)`, so `m ∈ (2¹⁵, 2¹⁶]`; 0 for σ = 0.
    pub m: u32,
    /// Binary exponent: `z` in Q16.16 bits is `|Δu|_bits · m · 2^shift` (`shift ∈ −19..=−4`).
    pub shift: i8,
}

/// `σ₀²` and `σ_floor²` in Q8.24 (u32, saturating), computed once per layer step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SigmaSquares {
    /// σ₀² in Q8.24.
    pub base: u32,
    /// σ_floor² in Q8.24.
    pub floor: u32,
}

impl SigmaSquares {
    /// Square the Q16.16 `σ₀` and `σ_floor` (the only 64-bit multiplies; once per layer step).
    #[must_use]
    pub fn new(base_sigma: I16F16, sigma_floor: I16F16) -> Self {
        let sq = |x: I16F16| {
            let b = u64::from(x.to_bits().unsigned_abs());
            u32::try_from((b * b) >> 8).unwrap_or(u32::MAX)
        };
        SigmaSquares {
            base: sq(base_sigma),
            floor: sq(sigma_floor),
        }
    }
}

/// Escape noise as its inverse, `σ⁻¹ = max(σ₀² + Σ σ²·o, σ_floor²)^−½` (the max commutes with the
/// monotone root), from a Q8.24 variance sum. No division, 32-bit multiplies only.
/// σ² saturates at the Q8.24 limit 256 (σ ≤ 16, far above trained escape noise).
#[inline(always)]
#[must_use]
pub fn escape_inv_sigma(sq: SigmaSquares, var_sum: U8F24) -> InvSigma {
    let s2 = sq.base.saturating_add(var_sum.to_bits());
    inv_sigma(if s2 > sq.floor { s2 } else { sq.floor })
}

/// `s2^−½` for `s2` = σ² in Q8.24: normalise by an even shift to `X = s2·2ⁿ/2³² ∈ [¼, 1)`, a 96-entry
/// table of `X^−½` (192 × u16, Q1.15 at interval midpoints, relative error ≤ 2⁻⁹), one Newton step
/// `y ← y·(3 − X·y²)/2` in 32-bit integers. Measured relative error of σ⁻¹ < 5·10⁻⁵ (test below).
#[inline(always)]
#[must_use]
pub fn inv_sigma(s2: u32) -> InvSigma {
    if s2 == 0 {
        return InvSigma { m: 0, shift: 0 };
    }
    let (n, x) = normalise_even(s2); // x ∈ [2³⁰, 2³²)
    let idx = ((x >> 24) as usize).wrapping_sub(64);
    let y0 = u32::from(RSQRT_Q15.get(idx).copied().unwrap_or(1 << 15));
    // Rounded (not truncated) products, so the step has no downward bias.
    let t = (y0 * y0 + (1 << 15)) >> 16; // y0² in Q2.14
    let xh = ((x >> 15) + 1) >> 1; // X in Q0.16
    let xy2 = (xh * t + (1 << 13)) >> 14; // X·y0² in Q0.16, ≈ 2¹⁶
    let err = (1i32 << 16) - xy2 as i32; // 1 − X·y0², |err| < 2⁻⁷ in Q0.16
    let y1 = (y0 as i32 + ((y0 as i32 * err + (1 << 16)) >> 17)) as u32;
    // σ⁻¹ = (y1/2¹⁵)·2^(n/2 − 4) and z_bits = |Δu|_bits·σ⁻¹ ⇒ shift = n/2 − 19.
    InvSigma {
        m: y1,
        shift: (n / 2) as i8 - 19,
    }
}

/// `(n, s2 << n)` for the even `n = leading_zeros(s2) & !1` (`s2 ≠ 0`), so the result lies in
/// `[2³⁰, 2³²)`. On ARMv6-M, which has no count-leading-zeros instruction (the library's costs ≈ 60
/// instructions), by [`normalise_even_narrow`], out of line.
#[cfg_attr(
    not(all(target_arch = "arm", not(target_has_atomic = "32"))),
    inline(always)
)]
#[cfg_attr(all(target_arch = "arm", not(target_has_atomic = "32")), inline(never))]
fn normalise_even(s2: u32) -> (u32, u32) {
    if LONG_MUL {
        let n = s2.leading_zeros() & !1;
        (n, s2 << n)
    } else {
        normalise_even_narrow(s2)
    }
}

/// [`normalise_even`] by four halving steps (16, 8, 4, 2 bits): the same `n` for every `s2 ≠ 0`.
#[inline(always)]
pub(crate) fn normalise_even_narrow(s2: u32) -> (u32, u32) {
    let (mut n, mut x) = (0, s2);
    if x >> 16 == 0 {
        n += 16;
        x <<= 16;
    }
    if x >> 24 == 0 {
        n += 8;
        x <<= 8;
    }
    if x >> 28 == 0 {
        n += 4;
        x <<= 4;
    }
    if x >> 30 == 0 {
        n += 2;
        x <<= 2;
    }
    (n, x)
}

/// Eq. 4 in fixed point: `ρ = logistic((u − V_th)·σ⁻¹)` as Q0.24, with σ⁻¹ from [`escape_inv_sigma`].
/// `|Δu|` is cut to its top 15 significant bits, multiplied by the 17-bit mantissa in 32 bits and
/// shifted; `|z| ≥ 16` saturates. σ = 0 gives the step function (1 above threshold, ½ at it,
/// 0 below).
#[inline(always)]
#[must_use]
pub fn firing_probability(u: I16F16, v_th: I16F16, inv: InvSigma) -> U8F24 {
    let (u, v) = (u.to_bits(), v_th.to_bits());
    let neg = u < v;
    let a = abs_diff(u, v);
    let pos = if inv.m == 0 {
        if a == 0 {
            ONE_Q24 / 2
        } else {
            ONE_Q24
        }
    } else {
        logistic_abs(z_bits(a, inv))
    };
    U8F24::from_bits(if neg { ONE_Q24 - pos } else { pos })
}

/// `|u − v|` of two Q16.16 bit patterns, exact (it is below 2³²).
#[inline(always)]
pub(crate) fn abs_diff(u: i32, v: i32) -> u32 {
    if u < v {
        (v as u32).wrapping_sub(u as u32)
    } else {
        (u as u32).wrapping_sub(v as u32)
    }
}

/// `|z| = |Δu|·σ⁻¹` in Q16.16 bits for `|Δu|` bits `a` and `inv.m ≠ 0`: `a` cut to its top 15
/// significant bits `(a >> r)`, times the 17-bit mantissa (below 2³²), shifted by `r + inv.shift` and
/// saturated at `2²⁰` (|z| = 16, where the logistic is 1) when shifted left.
///
/// Monotone in `a` and in σ⁻¹'s value `m·2^shift`, and `min(2²⁰, a·(1 − 2⁻¹⁴)·σ⁻¹ − 1) ≤ z ≤ a·σ⁻¹`
/// (the cut loses less than `2^r ≤ a·2⁻¹⁴` when `r > 0`, the shift right less than one unit): the
/// premises of [`SigmaRange`].
#[inline(always)]
pub(crate) fn z_bits(a: u32, inv: InvSigma) -> u32 {
    let r = 17u32.saturating_sub(a.leading_zeros());
    let p = (a >> r) * inv.m;
    let s = r as i32 + i32::from(inv.shift);
    if s >= 0 {
        if p >= (1 << 20) >> s {
            1 << 20
        } else {
            p << s
        }
    } else {
        p >> (-s).min(31)
    }
}

/// Eq. 5 with the f32 path's uniform: spike iff `(r >> 8) < ρ·2²⁴`.
#[inline(always)]
#[must_use]
pub fn bernoulli_spike(rho: U8F24, r: u32) -> bool {
    (r >> 8) < rho.to_bits()
}

/// Deterministic rule: fire iff `u ≥ V_th`.
#[inline(always)]
#[must_use]
pub fn deterministic_spike(u: I16F16, v_th: I16F16) -> bool {
    u >= v_th
}

/// The logistic function `1/(1 + e^−z)` in Q0.24 (table + linear interpolation).
#[must_use]
pub fn logistic(z: I16F16) -> U8F24 {
    let bits = z.to_bits();
    let pos = logistic_abs(bits.unsigned_abs());
    U8F24::from_bits(if bits < 0 { ONE_Q24 - pos } else { pos })
}

/// `logistic(|z|)` in Q0.24 for `|z|` in Q16.16 bits; saturates to 1 at `|z| ≥ 16`.
#[inline(always)]
pub(crate) fn logistic_abs(a: u32) -> u32 {
    if a >= 16 << 16 {
        ONE_Q24
    } else {
        let idx = (a >> 12) as usize;
        let frac = a & 0xFFF;
        let lo = LOGISTIC_Q24.get(idx).copied().unwrap_or(ONE_Q24);
        let hi = LOGISTIC_Q24.get(idx + 1).copied().unwrap_or(ONE_Q24);
        lo + (((hi - lo) * frac) >> 12)
    }
}

/// `e^−x` for `x ≥ 0` (negative x is treated as 0) in Q16.16, via `2^−x·log₂e` (table + interpolation);
/// used by the fixed softmax.
#[must_use]
pub fn exp_neg(x: I16F16) -> I16F16 {
    let x = u64::from(x.to_bits().max(0) as u32);
    let y = (x * 94_548) >> 16; // log₂e in Q16.16
    let n = y >> 16;
    if n >= 17 {
        return I16F16::ZERO;
    }
    let f = (y & 0xFFFF) as u32;
    let idx = (f >> 10) as usize;
    let frac = f & 0x3FF;
    let lo = EXP2_NEG_Q16.get(idx).copied().unwrap_or(0);
    let hi = EXP2_NEG_Q16.get(idx + 1).copied().unwrap_or(0);
    let m = lo - (((lo - hi) * frac) >> 10);
    I16F16::from_bits((m >> n) as i32)
}

#[inline(always)]
fn saturate_i32(x: i64) -> i32 {
    x.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// `e^x` by its Taylor series; const-evaluated only (table generation), accurate to f64 rounding for |x| ≤ 1.
const fn exp_series(x: f64) -> f64 {
    let mut sum = 1.0;
    let mut term = 1.0;
    let mut n = 1;
    while n < 30 {
        term = term * x / (n as f64);
        sum += term;
        n += 1;
    }
    sum
}

/// ρ(k/16) in Q0.24 for k = 0..=256.
pub const LOGISTIC_Q24: [u32; 257] = {
    let q = exp_series(-1.0 / 16.0);
    let mut t = [0u32; 257];
    let mut e = 1.0f64; // e^(−k/16)
    let mut k = 0;
    while k < 257 {
        t[k] = (16_777_216.0 / (1.0 + e) + 0.5) as u32;
        e *= q;
        k += 1;
    }
    t
};

/// `X^−½` in Q1.15 at the midpoints of the 192 intervals `X ∈ [k/256, (k+1)/256)`, k = 64..256
/// (Newton's square root of `1/X_mid`, const-evaluated).
pub const RSQRT_Q15: [u16; 192] = {
    let mut t = [0u16; 192];
    let mut k = 0;
    while k < 192 {
        let x = (k as f64 + 64.5) / 256.0;
        // √(1/x) by Newton from 1.5 (1/x ∈ (1, 4]).
        let v = 1.0 / x;
        let mut r = 1.5f64;
        let mut it = 0;
        while it < 8 {
            r = 0.5 * (r + v / r);
            it += 1;
        }
        t[k] = (r * 32_768.0 + 0.5) as u16;
        k += 1;
    }
    t
};

/// 2^(−k/64) in Q0.16 for k = 0..=64.
pub const EXP2_NEG_Q16: [u32; 65] = {
    let q = exp_series(-core::f64::consts::LN_2 / 64.0);
    let mut t = [0u32; 65];
    let mut e = 1.0f64;
    let mut k = 0;
    while k < 65 {
        t[k] = (65_536.0 * e + 0.5) as u32;
        e *= q;
        k += 1;
    }
    t
};

#[cfg(test)]
pub(crate) mod tests;
