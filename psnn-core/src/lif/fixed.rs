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
//! symmetry ρ(−z) = 1 − ρ(z); beyond |z| ≥ 16 it saturates. σ is an integer square root.
//! Tables are computed at compile time (const evaluation); no floating point runs on the target.

use fixed::types::{I16F16, U8F24};

/// `1.0` in the Q0.24 probability scale.
pub const ONE_Q24: u32 = 1 << 24;

/// Eq. 1 in Q16.16, saturating: `u = (o_prev ? 0 : τ·u_prev) + I`.
#[inline(always)]
#[must_use]
pub fn membrane(u_prev: I16F16, spiked_prev: bool, tau: I16F16, current: I16F16) -> I16F16 {
    let kept = if spiked_prev {
        I16F16::ZERO
    } else {
        tau.saturating_mul(u_prev)
    };
    kept.saturating_add(current)
}

/// The current `I = Σ_j q_j·2^−shift` from the exact integer sum of the active inputs' weight codes.
#[inline(always)]
#[must_use]
pub fn current_from_codes(code_sum: i32, shift: u8) -> I16F16 {
    let bits = if shift <= 16 {
        i64::from(code_sum) << (16 - shift)
    } else {
        i64::from(code_sum) >> (shift.min(63) - 16)
    };
    I16F16::from_bits(saturate_i32(bits))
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

/// Escape-noise scale `σ = max(sqrt(σ₀² + Σ σ²·o), σ_floor)` in fixed point (integer square root).
#[inline(always)]
#[must_use]
pub fn escape_sigma(base_sigma: I16F16, var_sum: U8F24, sigma_floor: I16F16) -> I16F16 {
    let b = u64::from(base_sigma.to_bits().unsigned_abs());
    // σ₀² in Q.32 → Q.24, then add the variance sum (Q.24), then back to Q.32 for the root → Q.16.
    let s2_q24 = ((b * b) >> 8).saturating_add(u64::from(var_sum.to_bits()));
    let s = isqrt_u64(s2_q24 << 8);
    let s = I16F16::from_bits(saturate_i32(s as i64));
    if s > sigma_floor {
        s
    } else {
        sigma_floor
    }
}

/// Eq. 4 in fixed point: `ρ = logistic((u − V_th)/σ)` as Q0.24. σ ≤ 0 gives the step function
/// (ρ = 1 above threshold, ½ at it, 0 below).
#[inline(always)]
#[must_use]
pub fn firing_probability(u: I16F16, v_th: I16F16, sigma: I16F16) -> U8F24 {
    let diff = i64::from(u.to_bits()) - i64::from(v_th.to_bits());
    let sig = i64::from(sigma.to_bits());
    let z = if sig <= 0 {
        diff.signum() * i64::from(i32::MAX)
    } else {
        (diff << 16) / sig
    };
    logistic(I16F16::from_bits(saturate_i32(z)))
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
    let a = bits.unsigned_abs();
    let pos = if a >= 16 << 16 {
        ONE_Q24
    } else {
        let idx = (a >> 12) as usize;
        let frac = a & 0xFFF;
        let lo = LOGISTIC_Q24.get(idx).copied().unwrap_or(ONE_Q24);
        let hi = LOGISTIC_Q24.get(idx + 1).copied().unwrap_or(ONE_Q24);
        lo + (((hi - lo) * frac) >> 12)
    };
    U8F24::from_bits(if bits < 0 { ONE_Q24 - pos } else { pos })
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

/// Integer square root `⌊√n⌋` (bitwise, 64-bit integer operations only).
#[must_use]
pub fn isqrt_u64(n: u64) -> u64 {
    let mut x = n;
    let mut r = 0u64;
    let mut bit = 1u64 << 62;
    while bit > n {
        bit >>= 2;
    }
    while bit != 0 {
        if x >= r + bit {
            x -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    r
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
mod tests {
    use super::*;

    fn q(x: f64) -> I16F16 {
        I16F16::from_num(x)
    }

    #[test]
    fn tables_match_libm() {
        for (k, &v) in LOGISTIC_Q24.iter().enumerate() {
            let exact = 16_777_216.0 / (1.0 + (-(k as f64) / 16.0).exp());
            assert!((f64::from(v) - exact).abs() <= 1.0, "k={k}");
        }
        for (k, &v) in EXP2_NEG_Q16.iter().enumerate() {
            let exact = 65_536.0 * 2f64.powf(-(k as f64) / 64.0);
            assert!((f64::from(v) - exact).abs() <= 0.5 + 1e-9, "k={k}");
        }
    }

    /// Measured: the interpolated logistic stays within 5·10⁻⁵ of the exact value over z ∈ [−20, 20].
    #[test]
    fn logistic_error_bound() {
        let mut worst = 0.0f64;
        for i in -20_000..=20_000 {
            let z = f64::from(i) / 1000.0;
            let got = f64::from(logistic(q(z)).to_bits()) / 16_777_216.0;
            let exact = 1.0 / (1.0 + (-q(z).to_num::<f64>()).exp());
            worst = worst.max((got - exact).abs());
        }
        assert!(worst < 5e-5, "worst {worst}");
        assert_eq!(logistic(q(0.0)).to_bits(), ONE_Q24 / 2);
        assert_eq!(logistic(I16F16::MAX).to_bits(), ONE_Q24);
        assert_eq!(logistic(I16F16::MIN).to_bits(), 0);
    }

    #[test]
    fn exp_neg_error_bound() {
        let mut worst = 0.0f64;
        for i in 0..=20_000 {
            let x = f64::from(i) / 1000.0;
            let got = exp_neg(q(x)).to_num::<f64>();
            worst = worst.max((got - (-q(x).to_num::<f64>()).exp()).abs());
        }
        assert!(worst < 4e-5, "worst {worst}");
        assert_eq!(exp_neg(I16F16::ZERO), I16F16::ONE);
        assert_eq!(exp_neg(I16F16::MAX), I16F16::ZERO);
    }

    #[test]
    fn isqrt_exact() {
        for n in [
            0u64,
            1,
            2,
            3,
            4,
            15,
            16,
            17,
            99,
            1 << 40,
            (1 << 40) - 1,
            u64::MAX,
        ] {
            let r = isqrt_u64(n);
            assert!(u128::from(r) * u128::from(r) <= u128::from(n));
            assert!(u128::from(r + 1) * u128::from(r + 1) > u128::from(n));
        }
    }

    /// Hand-worked Q16.16 trace: τ = 0.5, I = 0.75 each step, V_th = 1:
    /// u = 0.75, 1.125 (fires), 0.75 (reset), 1.125 …
    #[test]
    fn membrane_trace() {
        let (tau, i, vth) = (q(0.5), q(0.75), q(1.0));
        let mut u = I16F16::ZERO;
        let mut o = false;
        let mut trace = [0.0f64; 4];
        let mut spikes = [false; 4];
        for t in 0..4 {
            u = membrane(u, o, tau, i);
            o = deterministic_spike(u, vth);
            trace[t] = u.to_num();
            spikes[t] = o;
        }
        assert_eq!(trace, [0.75, 1.125, 0.75, 1.125]);
        assert_eq!(spikes, [false, true, false, true]);
        assert_eq!(
            membrane(I16F16::MAX, false, q(1.0), I16F16::MAX),
            I16F16::MAX
        );
    }

    #[test]
    fn current_and_variance_codes() {
        assert_eq!(current_from_codes(3, 2), q(0.75));
        assert_eq!(current_from_codes(-64, 7), q(-0.5));
        assert_eq!(current_from_codes(1 << 20, 18), q(4.0));
        assert_eq!(current_from_codes(i32::MAX, 0), I16F16::MAX);
        assert_eq!(variance_from_code(0, 0), U8F24::ONE);
        assert_eq!(variance_from_code(2, 0), U8F24::from_num(0.5));
        assert_eq!(variance_from_code(1, 1), U8F24::from_num(0.5));
        assert!((variance_from_code(0, 1).to_num::<f64>() - 0.5f64.sqrt()).abs() < 1e-7);
        assert_eq!(variance_from_code(0, 15), U8F24::ZERO);
        assert_eq!(variance_from_code(255, 14), U8F24::ZERO);
    }

    #[test]
    fn sigma_matches_formula() {
        let s = escape_sigma(q(0.25), U8F24::from_num(0.0), q(0.01));
        assert!((s.to_num::<f64>() - 0.25).abs() < 2e-5);
        let s = escape_sigma(q(0.3), U8F24::from_num(0.16), q(0.01));
        assert!((s.to_num::<f64>() - 0.5).abs() < 2e-5);
        assert_eq!(escape_sigma(I16F16::ZERO, U8F24::ZERO, q(0.125)), q(0.125));
    }

    #[test]
    fn probability_and_bernoulli() {
        let p = firing_probability(q(1.25), q(1.0), q(0.25));
        let exact = 1.0 / (1.0 + (-1.0f64).exp());
        assert!((f64::from(p.to_bits()) / 16_777_216.0 - exact).abs() < 5e-5);
        assert_eq!(
            firing_probability(q(2.0), q(1.0), I16F16::ZERO).to_bits(),
            ONE_Q24
        );
        assert_eq!(
            firing_probability(q(0.0), q(1.0), I16F16::ZERO).to_bits(),
            0
        );
        let half = U8F24::from_bits(ONE_Q24 / 2);
        assert!(bernoulli_spike(half, 0x7FFF_FFFF));
        assert!(!bernoulli_spike(half, 0x8000_0000));
        assert!(!bernoulli_spike(U8F24::ZERO, 0));
        assert!(bernoulli_spike(U8F24::from_bits(ONE_Q24), u32::MAX));
    }
}
