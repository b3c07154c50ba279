//! Deciding most stochastic spikes without the logistic: rigorous bounds on the f32 ρ per bin of z².
//!
//! [`super::stochastic_spike`] must give exactly `bernoulli_spike(firing_probability(u, V_th, σ), r)`.
//! The draw `U = (r >> 8)·2⁻²⁴` is known before ρ; ρ only has to be computed when `U` falls near it. So
//! `w = (u − V_th)²/σ²` (one multiply and one division, no root, no exponential) is binned by its float
//! bits — 8 bins per octave for `w ∈ [2⁻⁸, 2⁹)`, one bin below, one above — and each bin stores integer
//! bounds `A_lo ≤ 2²⁴·a ≤ A_hi` on `a = 1/(1 + e^|z|)` (the smaller of ρ and 1 − ρ), valid for every ρ
//! that the exact f32 kernels can produce for a `w` in the bin:
//! - the bin edges are widened by a relative 10⁻⁵ (the f32 `w` and the exact path's `z²` differ by
//!   ≤ 8·2⁻²⁴ relative: `d·d`, `/σ²`, the ≤ 1-ulp root, `d/σ`; the floor's `max` taken before or after the root);
//! - `a` is widened by a relative 10⁻⁵ and an absolute 4·2⁻²⁴ (the exact path's `exp` is ≤ 2 ulp, then
//!   two rounded operations: ≤ 3·10⁻⁷ relative for ρ ≤ ½ and ≤ 2⁻²³ absolute for ρ > ½).
//!
//! With `u24 = r >> 8`: below threshold (ρ = a) the neuron is silent if `u24 ≥ A_hi` and spikes if
//! `u24 < A_lo`; at or above (ρ = 1 − a) it spikes if `u24 < 2²⁴ − A_hi` and is silent if
//! `u24 ≥ 2²⁴ − A_lo`. Otherwise — a fraction of about the bin's spread of ρ, ≈ 1 % of the draws — the
//! caller computes ρ exactly. NaN `w`, σ² < 2⁻⁴⁰ (where the bounds' error analysis stops holding) and
//! the exact path's special values all take the exact route. The bounds are computed at compile time
//! in f64; the tests check them against the exact kernels bin by bin.

/// Bins per octave of `w` (the top 3 mantissa bits).
const MANT_BITS: u32 = 3;
/// `w` below `2^LOW_EXP` share bin 0.
const LOW_EXP: i32 = -8;
/// Octaves covered by the fine bins, `[2⁻⁸, 2⁹)`.
const OCTAVES: usize = 17;
/// Fine bins.
const FINE: usize = OCTAVES << MANT_BITS;
/// Bin 0 (`w < 2⁻⁸`), the fine bins, the last bin (`w ≥ 2⁹`, including +∞).
pub(crate) const SLOTS: usize = FINE + 2;
/// Relative widening of the bin edges and of `a`.
const REL: f64 = 1e-5;
/// Absolute widening of `a`, in units of 2⁻²⁴.
const ABS_Q24: f64 = 4.0;
/// Smallest σ² for which the error analysis holds (σ ≥ 2⁻²⁰, a normal float).
pub(crate) const MIN_S2: f32 = 9.094_947e-13; // 2⁻⁴⁰
const Q24: f64 = 16_777_216.0;

/// `e^x` for `0 ≤ x ≤ 32` at compile time: Taylor series of `e^(x/64)`, squared six times.
const fn exp_pos(x: f64) -> f64 {
    let y = x / 64.0;
    let mut sum = 1.0;
    let mut term = 1.0;
    let mut n = 1;
    while n < 25 {
        term = term * y / (n as f64);
        sum += term;
        n += 1;
    }
    let mut k = 0;
    while k < 6 {
        sum *= sum;
        k += 1;
    }
    sum
}

/// `√x` for `x > 0` at compile time (Newton from a power-of-two start).
const fn sqrt_pos(x: f64) -> f64 {
    let mut r = 1.0;
    while r * r > 4.0 * x {
        r *= 0.5;
    }
    while r * r < 0.25 * x {
        r *= 2.0;
    }
    let mut i = 0;
    while i < 60 {
        r = 0.5 * (r + x / r);
        i += 1;
    }
    r
}

/// `a(w) = 1/(1 + e^√w)`, decreasing in `w`.
const fn a_of_w(w: f64) -> f64 {
    1.0 / (1.0 + exp_pos(sqrt_pos(w)))
}

/// `2^e` for small integer `e`, exactly.
const fn pow2(e: i32) -> f64 {
    let mut r = 1.0;
    let mut k = 0;
    while k < e.unsigned_abs() {
        r = if e > 0 { r * 2.0 } else { r * 0.5 };
        k += 1;
    }
    r
}

/// `[A_lo, A_hi]` per slot (see the module docs).
pub(crate) const BOUNDS: [[u32; 2]; SLOTS] = {
    let mut t = [[0u32; 2]; SLOTS];
    let mut s = 0;
    while s < SLOTS {
        // Bin edges [w_a, w_b) (w_a = 0 for bin 0, w_b = ∞ for the last).
        let (w_a, w_b) = if s == 0 {
            (0.0, pow2(LOW_EXP))
        } else if s == SLOTS - 1 {
            (pow2(LOW_EXP + OCTAVES as i32), f64::INFINITY)
        } else {
            let k = s - 1;
            let e = pow2(LOW_EXP + (k >> MANT_BITS) as i32);
            let m = (k & ((1 << MANT_BITS) - 1)) as f64;
            let step = 1.0 / (1 << MANT_BITS) as f64;
            (e * (1.0 + m * step), e * (1.0 + (m + 1.0) * step))
        };
        let a_hi = if w_a == 0.0 {
            0.5
        } else {
            a_of_w(w_a * (1.0 - REL))
        };
        let a_lo = if w_b == f64::INFINITY {
            0.0
        } else {
            a_of_w(w_b * (1.0 + REL))
        };
        let hi = a_hi * (1.0 + REL) * Q24 + ABS_Q24 + 1.0;
        let lo = a_lo * (1.0 - REL) * Q24 - ABS_Q24;
        t[s] = [if lo > 0.0 { lo as u32 } else { 0 }, hi as u32];
        s += 1;
    }
    t
};

/// Slot of `w` by its bits; `None` for NaN (and negative `w`, which the caller never produces).
#[inline(always)]
pub(crate) fn slot(w: f32) -> Option<usize> {
    let b = w.to_bits();
    if b > 0x7F80_0000 {
        return None;
    }
    // Fine bin k + 1 for exponent-and-top-mantissa bits 8·(127 + LOW_EXP) + k; below → 0, above → last.
    let first = (((127 + LOW_EXP) as u32) << MANT_BITS) - 1;
    Some(((b >> (23 - MANT_BITS)).saturating_sub(first) as usize).min(SLOTS - 1))
}

/// `Some(spike)` when the draw `u24 = r >> 8` decides the spike for every ρ the bin allows, else `None`.
#[inline(always)]
pub(crate) fn decide(w: f32, below: bool, u24: u32) -> Option<bool> {
    let [lo, hi] = *BOUNDS.get(slot(w)?)?;
    settle(lo, hi, below, u24)
}

/// `w` from which on [`super::SigmaRange`] settles "silent" by one comparison of `u` (|z| ≥ 2).
pub(crate) const FAR_W: f32 = 4.0;

/// `A_hi` of the bin that starts at [`FAR_W`]: the largest `A_hi` of any `w ≥ FAR_W`.
#[inline]
pub(crate) fn far_hi() -> u32 {
    slot(FAR_W).and_then(|k| BOUNDS.get(k)).map_or(0, |b| b[1])
}

/// Like [`decide`] for every `w ∈ [w_min, w_max]` at once: `Some(spike)` only when the table gives that
/// decision for the whole range. Sound because a larger `w` never has a larger slot-bound: `A_hi` and
/// `A_lo` do not increase with the slot, and the slot does not decrease with `w`.
#[inline(always)]
pub(crate) fn decide_range(w_min: f32, w_max: f32, below: bool, u24: u32) -> Option<bool> {
    let [_, hi] = *BOUNDS.get(slot(w_min)?)?;
    let [lo, _] = *BOUNDS.get(slot(w_max)?)?;
    settle(lo, hi, below, u24)
}

/// The decision from the bounds `[lo, hi]` on the draw: below threshold the spike happens for
/// `u24 < lo` and not for `u24 ≥ hi`; above threshold mirrored around 2²⁴.
#[inline(always)]
fn settle(lo: u32, hi: u32, below: bool, u24: u32) -> Option<bool> {
    if below {
        if u24 >= hi {
            return Some(false);
        }
        if u24 < lo {
            return Some(true);
        }
    } else {
        if u24 < (1 << 24) - hi.min(1 << 24) {
            return Some(true);
        }
        if u24 >= (1 << 24) - lo {
            return Some(false);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The premise of [`decide_range`]: both bounds never increase with the slot; and each bin's
    /// bounds bracket the exact logistic at the bin's centre.
    #[test]
    fn bounds_are_monotone_and_bracket_the_logistic() {
        for k in 1..SLOTS {
            assert!(BOUNDS[k][0] <= BOUNDS[k - 1][0], "A_lo rises at slot {k}");
            assert!(BOUNDS[k][1] <= BOUNDS[k - 1][1], "A_hi rises at slot {k}");
            assert!(BOUNDS[k][0] < BOUNDS[k][1]);
        }
        for (k, &[lo, hi]) in BOUNDS.iter().enumerate().take(SLOTS - 1).skip(1) {
            // Bin k covers 2^E·[1 + m/8, 1 + (m + 1)/8) with E = −8 + (k − 1)/8, m = (k − 1) mod 8.
            let (e, m) = ((k - 1) / 8, (k - 1) % 8);
            let w = 2f64.powi(-8 + e as i32) * (1.0 + (m as f64 + 0.5) / 8.0);
            let a = Q24 / (1.0 + w.sqrt().exp());
            assert!(f64::from(lo) <= a && a <= f64::from(hi), "slot {k}");
        }
        assert_eq!(slot(0.0), Some(0));
        assert_eq!(slot(f32::INFINITY), Some(SLOTS - 1));
        assert_eq!(slot(f32::NAN), None);
    }
}
