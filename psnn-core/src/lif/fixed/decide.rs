//! Deciding most fixed-point stochastic spikes without the neuron's σ² sum and without ρ.
//!
//! The fixed rule is `bernoulli_spike(firing_probability(u, V_th, escape_inv_sigma(sq, Σσ²)), r)`. The draw
//! `r` is known first, and for nearly every neuron it lies far from ρ for every σ² the step allows
//! (`[max(σ₀², σ_floor²), max(σ₀² + bound, σ_floor²)]`, the bound being the active-input count times the
//! layer's largest code σ²). Two exact shortcuts, tried in this order by the engine:
//! - [`FarBelow`]: `u ≤ u_far` (|z| ≥ 2 for every σ of the step) and a draw above ρ's bound there:
//!   silent, by two comparisons;
//! - [`SigmaRange`]: bounds on `|z|` over the whole σ range from two 32-bit products, then bounds on the
//!   table logistic from its own entries: the draw is settled unless it falls between them (≈ 2 % of
//!   the draws for the committed model), when the engine sums the neuron's σ² and computes ρ.
//!
//! Both rest on the monotonicity of the rule: [`super::firing_probability`] is monotone in `|u − V_th|`
//! and in σ⁻¹'s value `m·2^shift` ([`super::z_bits`] and the interpolated table are), and σ⁻¹ — not
//! monotone in σ² (table + Newton step) — never rises by `2⁻¹²` above its value at a smaller σ² (an
//! exhaustive test below), so the σ⁻¹ of the largest σ² cut by `2⁻¹²` and that of the smallest raised
//! by `2⁻¹²` bound every σ⁻¹ of the step.

use super::{firing_probability, inv_sigma, InvSigma, SigmaSquares, LOGISTIC_Q24, ONE_Q24};
use fixed::types::I16F16;

/// The far-below-threshold shortcut of the fixed stochastic rule for one layer step: potentials
/// `u ≤ u_far` with a draw `r >> 8 ≥ r24` are silent for every σ⁻¹ at least `inv_min`'s, exactly as
/// `bernoulli_spike(firing_probability(u, v_th, inv), r)` would say. So a neuron far below threshold
/// needs neither its σ² sum nor its σ⁻¹.
///
/// Sound because [`super::firing_probability`] below threshold does not increase as `|u − V_th|` grows
/// (the 15-bit cut `(a >> r)·2^r` and the products and shifts are monotone, the table logistic too) nor
/// as σ⁻¹'s value `m·2^shift` grows; [`super::inv_sigma`]'s value is not monotone in σ², but never exceeds its
/// value at a smaller σ² by `1 + 2⁻¹²` (checked exhaustively by the tests), so `inv_min` with its
/// mantissa cut by 2⁻¹² bounds every σ⁻¹ of the step from below, and
/// `ρ(u, inv) ≤ ρ(u_far, inv_min·(1 − 2⁻¹²)) = r24·2⁻²⁴`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FarBelow {
    u_far: i32,
    r24: u32,
    /// A second, farther tier for the draws below `r24`: `u ≤ u_far2` and `r >> 8 ≥ r24_2`.
    u_far2: i32,
    r24_2: u32,
}

impl FarBelow {
    /// For threshold `v_th` and the smallest σ⁻¹ of the step, `inv_min` (that of the largest σ²):
    /// `u_far` is where `z ≈ −2` (ρ ≈ 0.12, so ≈ 88 % of the draws there are settled), `u_far2` where
    /// `z ≈ −4` (ρ ≈ 0.02).
    #[must_use]
    pub fn new(v_th: I16F16, inv_min: InvSigma) -> Self {
        if inv_min.m == 0 {
            return FarBelow {
                u_far: i32::MIN,
                r24: u32::MAX,
                u_far2: i32::MIN,
                r24_2: u32::MAX,
            };
        }
        // |Δu| with z = |Δu|·m·2^shift = 2 (Q16.16: 2¹⁷); shift ∈ −19..=−4.
        let sh = u32::from((-i32::from(inv_min.shift)).clamp(0, 40) as u8);
        let a = ((1u64 << 17) << sh) / u64::from(inv_min.m);
        let lower = InvSigma {
            m: inv_min.m - (inv_min.m >> 12) - 1,
            shift: inv_min.shift,
        };
        Self::at_distance(v_th, u32::try_from(a).unwrap_or(u32::MAX), lower)
    }

    /// `u_far = V_th − a_far`, `u_far2 = V_th − 2·a_far` and the exact ρ there for σ⁻¹ `lower` (a lower
    /// bound on every σ⁻¹ of the step): sound for any `a_far`.
    pub(crate) fn at_distance(v_th: I16F16, a_far: u32, lower: InvSigma) -> Self {
        let tier = |a: u64| {
            let u = i64::from(v_th.to_bits()) - a as i64;
            let u = u.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
            (
                u,
                firing_probability(I16F16::from_bits(u), v_th, lower).to_bits(),
            )
        };
        let (u_far, r24) = tier(u64::from(a_far));
        let (u_far2, r24_2) = tier(2 * u64::from(a_far));
        FarBelow {
            u_far,
            r24,
            u_far2,
            r24_2,
        }
    }

    /// True when the stochastic rule certainly gives no spike for `u` and draw `r` (see [`FarBelow`]).
    #[inline(always)]
    #[must_use]
    pub fn silent(&self, u: I16F16, r: u32) -> bool {
        let (u, r) = (u.to_bits(), r >> 8);
        u <= self.u_far && (r >= self.r24 || (u <= self.u_far2 && r >= self.r24_2))
    }
}

/// The range decision of the fixed stochastic rule for one layer step (see the module docs).
///
/// With `a = |u − V_th|` (Q16.16 bits) and σ⁻¹ between `v_lo` and `v_hi` (the bounds above), the rule's
/// `z = z_bits(a, σ⁻¹)` satisfies `min(2²⁰, a·v_lo·(1 − 2⁻¹⁴) − 1) ≤ z ≤ a·v_hi`. So:
/// - `a ≥ a_sat` (where `a·v_lo·(1 − 2⁻¹⁴) − 1 ≥ 2²⁰`): `z ≥ 2²⁰`, the logistic is exactly 1, ρ is 0
///   below threshold and 1 at or above it, whatever the draw;
/// - otherwise `k_min = ⌊(a >> t)·k_lo / 2^sh⌋ ≤ ⌊(a·v_lo·(1 − 2⁻¹⁴) − 1)/2¹²⌋` (`k_lo` is `v_lo` scaled
///   and cut by a further `2⁻¹¹`, which covers the `− 1` whenever `k_min ≥ 1`) and
///   `k_max = ⌊((a >> t) + 1)·k_hi / 2^sh⌋ + 1 > z/2¹²` (`k_hi` is `v_hi` scaled and rounded up), so the
///   logistic `L(z)` lies between the table entries `L[k_min]` and `L[k_max]` (it interpolates a
///   non-decreasing table between its entries at multiples of 2¹²; entries past the table are 1).
///
/// Below threshold ρ = 1 − L, else ρ = L; a draw outside the resulting interval is decided. Scales are
/// chosen so that no product exceeds 32 bits: `t` and `sh` put `(a >> t)·k_lo` below `2^(sh + 8)·1.01 <
/// 2³²` for `a < a_sat`, and `k_max` is taken as past the table without a product once `a >> t ≥ at_hi`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SigmaRange {
    v_th: i32,
    sq: SigmaSquares,
    /// σ⁻¹ of the smallest σ² (that of a zero sum), raised by `2⁻¹²`: `m_hi·2^−sh_hi`; `m_hi = 0` when σ
    /// can be 0.
    m_hi: u32,
    sh_hi: u8,
    /// Which form of [`SigmaRange::decide_near`] the fields below serve.
    wide: bool,
    far: FarBelow,
    a_sat: u32,
    t: u8,
    sh: u8,
    k_lo: u32,
    k_hi: u32,
    at_hi: u32,
    /// The same bounds from one 32×32→64 product each (where the target has one):
    /// `k_min = ⌊a·kl/2³²⌋`, `k_max = ⌊a·kh/2³²⌋ + kh_add`.
    kl: u32,
    kh: u32,
    kh_add: u32,
    usable: bool,
}

/// The 32-bit form's shifts `(t, sh)` for a step's `sh_lo ∈ 4..=19`: σ⁻¹ = m·2^−sh_lo, scaled by 2^e with
/// `e = sh_lo − 4` so that `k_lo ≈ m_lo/16` keeps 11+ bits; `a` is shifted right by `t = max(e − 11, 0)`,
/// which keeps `sh = 12 + e − t` in `12..=23`.
#[inline(always)]
fn narrow_shifts(sh_lo: u32) -> (u32, u32) {
    let e = sh_lo - 4;
    let t = e.saturating_sub(11);
    (t, 12 + e - t)
}

/// The 32-bit form's `at_hi`: `(at + 1)·k_hi ≥ 2^(sh + 8)` ⇔ `k_max ≥ 257` (past the table), so
/// `at_hi = ⌈2^(sh + 8)/k_hi⌉ − 1`.
#[inline(always)]
fn narrow_at_hi(sh: u32, k_hi: u32) -> u32 {
    (1u32 << (sh + 8)).div_ceil(k_hi) - 1
}

/// Lower bound of the table logistic at `|z| = k·2⁻⁴` and upper bound below it: the table entry, 1 past it.
#[inline(always)]
fn bound(k: u32) -> u32 {
    LOGISTIC_Q24.get(k as usize).copied().unwrap_or(ONE_Q24)
}

impl SigmaRange {
    /// The range for threshold `v_th`, σ₀² and σ_floor² `sq`, and σ² sums in `[0, var_bound]` (Q8.24
    /// bits; 0 for a point-estimate layer).
    #[must_use]
    pub fn new(v_th: I16F16, sq: SigmaSquares, var_bound: u32) -> Self {
        Self::with_products(v_th, sq, super::LONG_MUL).for_bound(var_bound)
    }

    /// The range of the same threshold, σ₀ and σ_floor for σ² sums in `[0, var_bound]`: only the side of
    /// the largest σ² is computed (one σ⁻¹, a division, two table entries), so a model's range for a
    /// zero sum, made once, gives every step's range cheaply.
    #[must_use]
    pub fn for_bound(&self, var_bound: u32) -> Self {
        self.for_bound_with(var_bound, &[])
    }

    /// [`SigmaRange::for_bound`] taking the 32-bit form's `at_hi` from `at_hi[sh_lo − 4]` (the table of
    /// [`SigmaRange::at_hi_table`]: it depends on the step only through `sh_lo ∈ 4..=19`) instead of
    /// a division, where the table has the entry. The same range either way.
    #[must_use]
    pub(crate) fn for_bound_with(&self, var_bound: u32, at_hi: &[u32]) -> Self {
        let mut range = SigmaRange {
            far: FarBelow::new(I16F16::ZERO, InvSigma { m: 0, shift: 0 }),
            a_sat: u32::MAX,
            usable: false,
            ..*self
        };
        let s2 = self.sq.base.saturating_add(var_bound);
        let inv_min = inv_sigma(if s2 > self.sq.floor {
            s2
        } else {
            self.sq.floor
        });
        if inv_min.m == 0 || self.m_hi == 0 {
            return range;
        }
        // σ⁻¹ bounds over the step: the largest σ²'s cut by 2⁻¹², the smallest's raised by 2⁻¹² (m_hi).
        let m_lo = inv_min.m - (inv_min.m >> 12) - 1;
        let sh_lo = (-i32::from(inv_min.shift)).clamp(4, 19) as u32;
        // a_sat ≥ (2²⁰ + 1)·2^sh_lo / (m_lo·(1 − 2⁻¹⁴)): numerator rounded up and denominator down by the
        // same power of two 2^s, so that one 32-bit division does: with s = sh_lo − 11 when positive,
        // the numerator is exactly (2²⁰ + 1)·2^min(sh_lo, 11) < 2³² (no rounding, no 64-bit shift).
        let den = m_lo - m_lo.div_ceil(1 << 14);
        let s = sh_lo.saturating_sub(11);
        let num = ((1u32 << 20) + 1) << sh_lo.min(11);
        let d = den >> s;
        range.a_sat = num.div_ceil(d.max(1)).saturating_add(1);
        // An ARMv6-M build makes only 32-bit forms (`with_products(…, LONG_MUL)`): no 64-bit code there.
        if self.wide && super::LONG_MUL {
            // kl = ⌊v_lo·(1 − 2⁻¹⁴)(1 − 2⁻¹¹)·2²⁰⌋, below 2³² (m_lo < 2¹⁶, sh_lo ≥ 4).
            range.kl =
                ((u64::from(m_lo) * ((1 << 14) - 1) * ((1 << 11) - 1)) >> (5 + sh_lo)) as u32;
        } else {
            let (t, sh) = narrow_shifts(sh_lo);
            // k_lo = ⌊m_lo·(2¹⁴ − 1)(2¹¹ − 1)/2²⁹⌋ in 32 bits: with p = m_lo·(2¹⁴ − 1) < 2³⁰,
            // ⌊p·(2¹¹ − 1)/2¹¹⌋ = p − ⌈p/2¹¹⌉, then ⌊·/2¹⁸⌋ (nested floors of exact divisions).
            let p = m_lo * ((1 << 14) - 1);
            let k_lo = (p - p.div_ceil(1 << 11)) >> 18;
            let Some(k_hi) = self.narrow_k_hi(sh_lo) else {
                return range;
            };
            range.at_hi = match at_hi.get((sh_lo - 4) as usize) {
                Some(&a) => a,
                None => narrow_at_hi(sh, k_hi),
            };
            range.t = t as u8;
            range.sh = sh as u8;
            range.k_lo = k_lo;
            range.k_hi = k_hi;
        }
        range.usable = true;
        // Far below threshold: |Δu| ≥ a_sat/8 is |z| ≳ 2 for every σ of the step, a_sat/4 |z| ≳ 4. Below
        // threshold ρ = 1 − L(z) ≤ 1 − L[k_min(a)], which does not grow with a.
        let tier = |a_far: u32| {
            let u = self.v_th.saturating_sub_unsigned(a_far);
            (u, ONE_Q24 - bound(range.k_min(a_far)))
        };
        let ((u_far, r24), (u_far2, r24_2)) = (tier(range.a_sat >> 3), tier(range.a_sat >> 2));
        range.far = FarBelow {
            u_far,
            r24,
            u_far2,
            r24_2,
        };
        range
    }

    /// The 32-bit form's `k_hi = ⌈m_hi·2^(e − sh_hi)⌉ = ⌈m_hi·2^(sh_lo − sh_hi) / 16⌉` for a step's
    /// `sh_lo` (`e = sh_lo − 4`), i.e. `⌈m_hi·2^(sh_lo + 30 − sh_hi) / 2³⁴⌉`; `None` where the range is not
    /// usable (σ⁻¹ ratios beyond 2²⁶ are not handled). In 32-bit operations: a shift left when the exponent
    /// is not negative (checked against overflow), else a shift right rounded up.
    #[inline(always)]
    fn narrow_k_hi(&self, sh_lo: u32) -> Option<u32> {
        let x = (sh_lo + 30)
            .checked_sub(u32::from(self.sh_hi))
            .filter(|&x| x < 60)?;
        let k_hi = if x >= 34 {
            let l = x - 34;
            (self.m_hi <= u32::MAX >> l).then(|| self.m_hi << l)?
        } else {
            let d = 34 - x;
            if d >= 32 {
                u32::from(self.m_hi != 0)
            } else {
                (self.m_hi >> d) + u32::from(self.m_hi & ((1 << d) - 1) != 0)
            }
        };
        Some(k_hi).filter(|&k| k != 0 && k < 1 << 31)
    }

    /// The 32-bit form's `at_hi` for `sh_lo = 4 + k` at index `k` (what [`SigmaRange::for_bound`]
    /// divides out per step; 0 where that `sh_lo` leaves the range unusable, so it is never read).
    #[must_use]
    #[cold]
    #[inline(never)]
    pub(crate) fn at_hi_table(&self) -> [u32; 16] {
        let mut table = [0u32; 16];
        for (sh_lo, a) in (4u32..).zip(table.iter_mut()) {
            if let Some(k_hi) = self.narrow_k_hi(sh_lo) {
                *a = narrow_at_hi(narrow_shifts(sh_lo).1, k_hi);
            }
        }
        table
    }

    /// The range for a zero σ² sum, for the 64-bit (`wide`) or the 32-bit form of
    /// [`SigmaRange::decide_near`].
    fn with_products(v_th: I16F16, sq: SigmaSquares, wide: bool) -> Self {
        let inv_max = inv_sigma(if sq.base > sq.floor {
            sq.base
        } else {
            sq.floor
        });
        let (m_hi, sh_hi) = match inv_max.m {
            0 => (0, 0),
            m => (
                m + (m >> 12) + 1,
                (-i32::from(inv_max.shift)).clamp(4, 19) as u32,
            ),
        };
        // kh = ⌈v_hi·2²⁰⌉ or, past 32 bits, 0 with k_max = 257 (the logistic's upper bound 1).
        let (kh, kh_add) = match u32::try_from((u64::from(m_hi) << 20).div_ceil(1 << sh_hi)) {
            Ok(kh) => (kh, 1),
            Err(_) => (0, 257),
        };
        SigmaRange {
            v_th: v_th.to_bits(),
            sq,
            m_hi,
            sh_hi: sh_hi as u8,
            wide,
            far: FarBelow::new(v_th, InvSigma { m: 0, shift: 0 }),
            a_sat: u32::MAX,
            t: 0,
            sh: 0,
            k_lo: 0,
            k_hi: 0,
            at_hi: 0,
            kl: 0,
            kh,
            kh_add,
            usable: false,
        }
    }

    /// `k_min(a)`: `L[k_min] ≤ L(z)` for `a = |u − V_th| < a_sat` (either form).
    #[inline(always)]
    fn k_min(&self, a: u32) -> u32 {
        if self.wide && super::LONG_MUL {
            ((u64::from(a) * u64::from(self.kl)) >> 32) as u32
        } else {
            ((a >> self.t) * self.k_lo) >> self.sh
        }
    }

    /// The range's far-below shortcut (the first test of [`SigmaRange::decide`]).
    #[inline(always)]
    #[must_use]
    pub fn far(&self) -> FarBelow {
        self.far
    }

    /// `Some(o)` when the fixed stochastic rule gives `o` for potential `u` and draw `r` for every σ² sum
    /// of the range; `None` when the sum matters.
    #[inline(always)]
    #[must_use]
    pub fn decide(&self, u: I16F16, r: u32) -> Option<bool> {
        if self.far.silent(u, r) {
            return Some(false);
        }
        self.decide_near(u, r)
    }

    /// [`SigmaRange::decide`] without its far-below test: the range decision proper.
    ///
    /// With the draw mirrored below threshold, `r' = (!r) >> 8` (`= 2²⁴ − 1 − (r >> 8)`), and `r' = r >> 8`
    /// at or above it, the rule's spike is `below XOR (r' < L(z))` (below: `r >> 8 < 1 − L ⇔ r' ≥ L`), so
    /// `r' < L[k_min] ≤ L(z)` settles it as `!below` (silent below threshold, a spike above) with one product
    /// and one table entry, and `r' ≥ L[k_max] ≥ L(z)` as `below`. The bounds come from 64-bit products
    /// where the target has a 32×32→64 multiply, else from 32-bit ones (ARMv6-M): the same decisions
    /// wherever both settle a draw, since both are exact.
    #[inline(always)]
    #[must_use]
    pub fn decide_near(&self, u: I16F16, r: u32) -> Option<bool> {
        if super::LONG_MUL {
            self.decide_near_wide(u, r)
        } else {
            self.decide_near_narrow(u, r)
        }
    }

    /// `a = |u − V_th|`, the draw mirrored below threshold (`r'`), and the spike `r' < L[k_min]` gives.
    #[inline(always)]
    fn mirrored(&self, u: I16F16, r: u32) -> (u32, u32, bool) {
        let (u, v) = (u.to_bits() as u32, self.v_th as u32);
        if (u as i32) < self.v_th {
            (v.wrapping_sub(u), !r >> 8, false)
        } else {
            (u.wrapping_sub(v), r >> 8, true)
        }
    }

    /// [`SigmaRange::decide_near`] by 64-bit products: `k_min = ⌊a·kl/2³²⌋ ≤ ⌊z/2¹²⌋` (`kl/2³²` is
    /// `v_lo·(1 − 2⁻¹⁴)/2¹²` cut by `2⁻¹¹`, which covers the `− 1` of the lower bound on `z`; past the
    /// table, `z` is saturated and `L = 1`) and `k_max = ⌊a·kh/2³²⌋ + 1 > z/2¹²`; no `a_sat` test needed.
    #[inline(always)]
    fn decide_near_wide(&self, u: I16F16, r: u32) -> Option<bool> {
        if !self.usable {
            return None;
        }
        let (a, r, settled) = self.mirrored(u, r);
        let high = |k: u32| ((u64::from(a) * u64::from(k)) >> 32) as u32;
        if r < bound(high(self.kl)) {
            return Some(settled);
        }
        if r >= bound(high(self.kh) + self.kh_add) {
            Some(!settled)
        } else {
            None
        }
    }

    /// [`SigmaRange::decide_near`] by 32-bit products (see [`SigmaRange`]).
    #[inline(always)]
    fn decide_near_narrow(&self, u: I16F16, r: u32) -> Option<bool> {
        if !self.usable {
            return None;
        }
        // [`SigmaRange::mirrored`] by a mask instead of branches: all ones below threshold.
        let below = u.to_bits() < self.v_th;
        let mask = 0u32.wrapping_sub(u32::from(below));
        let a = ((u.to_bits() as u32).wrapping_sub(self.v_th as u32) ^ mask).wrapping_sub(mask);
        let r = (r ^ mask) >> 8;
        // The spike is `below XOR (r' < L(z))`: `r' < L[k_min]` settles the comparison as true,
        // `r' ≥ L[k_max]` as false.
        let lower = if a >= self.a_sat {
            true
        } else {
            let at = a >> self.t;
            if r < bound((at * self.k_lo) >> self.sh) {
                true
            } else if at < self.at_hi && r >= bound((((at + 1) * self.k_hi) >> self.sh) + 1) {
                false
            } else {
                return None;
            }
        };
        Some(below ^ lower)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{bernoulli_spike, escape_inv_sigma, tests::xorshift};
    use super::*;
    use fixed::types::U8F24;

    fn q(x: f64) -> I16F16 {
        I16F16::from_num(x)
    }

    /// The premise of [`FarBelow`]: σ⁻¹'s value `m·2^shift` is not monotone in σ² (the table + Newton
    /// step wiggles), but it never exceeds its value at any smaller σ² by a factor `1 + 2⁻¹²` or more.
    /// Checked exhaustively: σ⁻¹ depends on σ² only through the even normalising shift `n` and the top 17
    /// bits `x >> 15` of the normalised value, and the loop visits every such pair in increasing σ².
    #[test]
    fn inv_sigma_value_never_rises_by_2_pow_minus_12() {
        let value = |s2: u32| {
            let inv = inv_sigma(s2);
            u64::from(inv.m) << (i32::from(inv.shift) + 19)
        };
        let mut running_min = u64::MAX;
        let mut worst = 0.0f64;
        let mut s2 = 1u32;
        loop {
            let v = value(s2);
            if running_min != u64::MAX {
                worst = worst.max(v as f64 / running_min as f64 - 1.0);
            }
            running_min = running_min.min(v);
            // Next σ² with a different (n, x >> 15): x = s2 << n keeps s2's bits above 15 − n.
            let n = s2.leading_zeros() & !1;
            let step = if n >= 15 { 1 } else { 1u32 << (15 - n) };
            s2 = match (s2 & !(step - 1)).checked_add(step) {
                Some(x) => x,
                None => break,
            };
        }
        assert!(worst < 1.0 / 4096.0, "σ⁻¹ rises by {worst}");
        assert!(
            worst > 0.0,
            "monotone after all: FarBelow's margin could go"
        );
    }

    /// Whatever the potential below `u_far` and whatever σ² above the step's smallest, a draw the
    /// shortcut calls silent is silent by the exact rule.
    #[test]
    fn far_below_agrees_with_the_exact_rule() {
        let mut next = xorshift(0x1234_5678_9ABC_DEF0);
        let mut settled = 0u32;
        for _ in 0..200_000 {
            let a = next();
            let sq = SigmaSquares::new(q([0.25, 0.05, 1.0][(a % 3) as usize]), q(0.001));
            let v_th = q([1.0, 0.0, 3.0][((a >> 2) % 3) as usize]);
            let bound = (a >> 8) as u32 % (1 << 20);
            let far = FarBelow::new(v_th, escape_inv_sigma(sq, U8F24::from_bits(bound)));
            let u = I16F16::from_bits((a >> 32) as i32 >> ((a >> 4) % 14));
            let r = next() as u32;
            if far.silent(u, r) {
                settled += 1;
                for vs in [0, bound / 3, bound] {
                    let inv = escape_inv_sigma(sq, U8F24::from_bits(vs));
                    assert!(!bernoulli_spike(firing_probability(u, v_th, inv), r));
                }
            }
        }
        assert!(settled > 20_000, "settled {settled}");
    }

    /// The range decision equals the exact rule for every σ² sum of the range (both ends and inside),
    /// over potentials near and far from threshold, several σ₀/σ_floor and bounds (up to the Q8.24
    /// saturation), and draws at the decision's edges; and it decides most draws.
    #[test]
    fn range_decision_equals_the_exact_rule() {
        let mut next = xorshift(0x5DEE_CE66_D1CE_4E5B);
        let (mut decided, mut n) = (0u64, 0u64);
        let (mut decided_wide, mut decided_narrow) = (0u64, 0u64);
        for _ in 0..60_000 {
            let a = next();
            let base = [0.25, 0.0, 0.05, 1.0, 3.0, 1.0 / 256.0][(a % 6) as usize];
            let floor = [0.001, 0.0, 0.3, 1.0 / 65536.0][((a >> 3) % 4) as usize];
            let sq = SigmaSquares::new(q(base), q(floor));
            let bound = match (a >> 5) % 5 {
                0 => 0,
                1 => (a >> 8) as u32 % (1 << 14),
                2 => (a >> 8) as u32 % (1 << 22),
                3 => (a >> 8) as u32,
                _ => u32::MAX,
            };
            let v_th = q([1.0, 0.0, -3.0, 100.0][((a >> 40) % 4) as usize]);
            let range = SigmaRange::new(v_th, sq, bound);
            let scale = [4, 10, 14, 18, 22, 31][((a >> 44) % 6) as usize];
            let du = ((next() as u32) >> (31 - scale)) as i32 * if a >> 63 == 0 { 1 } else { -1 };
            let u = I16F16::from_bits(v_th.to_bits().saturating_add(du));
            let r0 = next() as u32;
            for r in [
                r0,
                r0 & 0x00FF_FFFF,
                r0 | 0xFF00_0000,
                r0 & 0x03FF_FFFF,
                r0 | 0xFC00_0000,
            ] {
                n += 1;
                let far = range.far().silent(u, r).then_some(false);
                let narrow_range = SigmaRange::with_products(v_th, sq, false).for_bound(bound);
                let far_narrow = narrow_range.far().silent(u, r).then_some(false);
                let wide = SigmaRange::with_products(v_th, sq, true)
                    .for_bound(bound)
                    .decide_near_wide(u, r);
                let narrow = narrow_range.decide_near_narrow(u, r);
                for (form, got) in [
                    ("far", far),
                    ("far, narrow", far_narrow),
                    ("wide", wide),
                    ("narrow", narrow),
                ] {
                    let Some(o) = got else { continue };
                    for vs in [0, bound / 7, bound / 2, bound - bound / 5, bound] {
                        let inv = escape_inv_sigma(sq, U8F24::from_bits(vs));
                        let want = bernoulli_spike(firing_probability(u, v_th, inv), r);
                        assert_eq!(
                            o, want,
                            "{form}: u={u} v_th={v_th} sq={sq:?} vs={vs} bound={bound} r={r:#x}"
                        );
                    }
                }
                if range.decide(u, r).is_some() {
                    decided += 1;
                }
                if far.is_none() {
                    decided_wide += u64::from(wide.is_some());
                    decided_narrow += u64::from(narrow.is_some());
                }
            }
        }
        assert!(decided * 10 > n * 8, "decided {decided} of {n}");
        // The two forms of the range decision settle nearly the same draws.
        let diff = decided_wide.abs_diff(decided_narrow);
        assert!(
            diff * 100 < decided_narrow,
            "wide {decided_wide}, narrow {decided_narrow}"
        );
    }

    /// The 32-bit forms of `for_bound`'s constants equal the 64-bit formulas they replace (for every
    /// mantissa a σ⁻¹ can have and every exponent), and the step range taken with the `at_hi` table is
    /// the one computed with its division.
    #[test]
    fn narrow_constants_equal_the_64_bit_formulas() {
        for sh_lo in 4u32..=19 {
            let s = sh_lo.saturating_sub(11);
            let num64 = (((1u64 << 20) + 1) << sh_lo).div_ceil(1 << s);
            assert_eq!(u64::from(((1u32 << 20) + 1) << sh_lo.min(11)), num64);
        }
        for m_lo in 0u32..1 << 17 {
            let p = m_lo * ((1 << 14) - 1);
            let k_lo64 = (u64::from(m_lo) * ((1 << 14) - 1) * ((1 << 11) - 1)) >> 29;
            assert_eq!(
                u64::from((p - p.div_ceil(1 << 11)) >> 18),
                k_lo64,
                "m_lo = {m_lo}"
            );
        }
        let base = SigmaRange::with_products(q(1.0), SigmaSquares::new(q(0.25), q(0.001)), false);
        for sh_hi in 4u8..=19 {
            for m_hi in (1u32..1 << 17)
                .step_by(7)
                .chain([1 << 15, (1 << 16) + 17, (1 << 17) - 1])
            {
                let r = SigmaRange {
                    m_hi,
                    sh_hi,
                    ..base
                };
                for sh_lo in 4u32..=19 {
                    let old = (sh_lo + 30)
                        .checked_sub(u32::from(sh_hi))
                        .filter(|&x| x < 60)
                        .map(|x| (u64::from(m_hi) << x).div_ceil(1 << 34))
                        .and_then(|k| u32::try_from(k).ok())
                        .filter(|&k| k != 0 && k < 1 << 31);
                    assert_eq!(
                        r.narrow_k_hi(sh_lo),
                        old,
                        "m_hi {m_hi} sh_hi {sh_hi} sh_lo {sh_lo}"
                    );
                }
            }
        }
        let mut next = xorshift(0xA7_4171_7AB1_E5ED);
        for _ in 0..20_000 {
            let a = next();
            let sq = SigmaSquares::new(
                q([0.25, 0.0, 0.05, 1.0, 3.0, 1.0 / 256.0][(a % 6) as usize]),
                q([0.001, 0.0, 0.3, 1.0 / 65536.0][((a >> 3) % 4) as usize]),
            );
            let v_th = q([1.0, 0.0, -3.0, 100.0][((a >> 6) % 4) as usize]);
            let range0 = SigmaRange::with_products(v_th, sq, false);
            let table = range0.at_hi_table();
            let bound = (a >> 8) as u32 >> ((a >> 40) % 32);
            assert_eq!(
                range0.for_bound_with(bound, &table),
                range0.for_bound(bound)
            );
        }
    }
}
