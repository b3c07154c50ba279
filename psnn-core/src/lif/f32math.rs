//! Single-precision `exp` and `sqrt` for the f32 neuron, built from IEEE add/sub/mul/div only.
//!
//! Why not libm: on Cortex-M4F, libm's `sqrtf` is an integer routine (~55 instructions) and `expf`
//! calls `scalbnf` (~70); the crate cannot use `VSQRT` without `unsafe` asm or std. These versions are
//! ~25 and ~20 instructions of straight-line FPU code, and — because they use only correctly rounded
//! basic operations (Rust never contracts `a*b + c` into an FMA) — they give the same bits on every
//! IEEE-754 target, which keeps the trainer (host) and the microcontroller bit-identical.

/// `ln 2` split for Cody–Waite range reduction: `LN2_HI` has 9 low zero bits, so `k·LN2_HI` is exact
/// for `|k| < 2⁹`; `LN2_LO` is the remainder (values from FreeBSD `e_expf.c`).
const LN2_HI: f32 = 6.931_457_5e-1; // 0x3f31_7200
const LN2_LO: f32 = 1.428_606_8e-6; // 0x35bf_be8e
const LOG2_E: f32 = core::f32::consts::LOG2_E;
/// Above this `e^x` overflows f32 (`ln f32::MAX`).
const EXP_HI: f32 = 88.722_83;
/// Below this `e^x` is subnormal; it is flushed to 0 (`ln f32::MIN_POSITIVE`).
const EXP_LO: f32 = -87.336_55;

/// `e^x` in f32: `x = k·ln2 + r`, `|r| ≤ ln2/2`, `e^r` by its degree-7 Taylor polynomial (truncation
/// < 1.3·10⁻⁸ relative), scaled by `2^k` through the exponent bits.
///
/// Measured error ≤ 2 ulp over the whole normal range (test below). `x > 88.72` gives `+∞`,
/// `x < −87.34` gives exactly 0 (subnormal results are flushed), NaN gives NaN.
#[inline(always)]
#[must_use]
pub fn exp(x: f32) -> f32 {
    // Fast path: k ∈ [−126, 127], so 2^k is one normal exponent field.
    if x > -87.0 && x < 88.0 {
        exp_in_range(x)
    } else {
        exp_edge(x)
    }
}

/// The fast path of [`exp`], for `−87 ≤ x ≤ 88` (other inputs give a meaningless value, never a
/// panic, once clamped into that range by the caller).
#[inline(always)]
pub(super) fn exp_in_range(x: f32) -> f32 {
    let (er, k) = exp_reduced(x);
    er * f32::from_bits(((k + 127) as u32) << 23)
}

/// `(e^r, k)` with `x = k·ln2 + r` (for `|x| < 89`).
#[inline(always)]
fn exp_reduced(x: f32) -> (f32, i32) {
    // Round x·log₂e to the nearest integer with the 1.5·2²³ trick (|x·log₂e| < 2²²).
    // k is read from the low mantissa bits of the shifted sum (= `kf as i32` here, but branch- and
    // conversion-free, so loops over neurons vectorise).
    let shifted = x * LOG2_E + 12_582_912.0;
    let kf = shifted - 12_582_912.0;
    let k = (shifted.to_bits() as i32).wrapping_sub(0x4B40_0000);
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let p = 1.0 / 5040.0;
    let p = p * r + 1.0 / 720.0;
    let p = p * r + 1.0 / 120.0;
    let p = p * r + 1.0 / 24.0;
    let p = p * r + 1.0 / 6.0;
    let p = p * r + 0.5;
    let p = (p * r) * r + r;
    (1.0 + p, k)
}

/// The rare arguments outside `(−87, 88)`: overflow, underflow, NaN, and the last bits of range.
#[inline(never)]
fn exp_edge(x: f32) -> f32 {
    if x > EXP_HI {
        return f32::INFINITY;
    }
    if x < EXP_LO {
        return 0.0;
    }
    if x.is_nan() {
        return x;
    }
    let (er, k) = exp_reduced(x);
    // k ∈ [−126, 128]: split off one factor 2 (or ½) so 2^(k∓1) is always a normal number.
    let (k, last) = if k > 0 { (k - 1, 2.0) } else { (k + 1, 0.5) };
    er * f32::from_bits(((k + 127) as u32) << 23) * last
}

/// `√x` in f32: reciprocal-root bit estimate, two Newton steps, then one residual correction.
///
/// Measured error ≤ 1 ulp (test below), exact on perfect squares of short mantissas (0.25, 4, 9 …).
/// `√0 = 0`, `√∞ = ∞`, negative or NaN gives NaN. Subnormal inputs are rescaled first.
#[inline(always)]
#[must_use]
pub fn sqrt(x: f32) -> f32 {
    if (f32::MIN_POSITIVE..f32::INFINITY).contains(&x) {
        sqrt_normal(x)
    } else {
        sqrt_edge(x)
    }
}

/// The root for normal positive `x` (other inputs give a meaningless value, never a panic).
#[inline(always)]
pub(super) fn sqrt_normal(x: f32) -> f32 {
    let half = 0.5 * x;
    let mut r = f32::from_bits(0x5f37_5a86u32.wrapping_sub(x.to_bits() >> 1));
    r = r * (1.5 - half * r * r);
    r = r * (1.5 - half * r * r);
    let y = x * r;
    y + 0.5 * r * (x - y * y)
}

#[inline(never)]
fn sqrt_edge(x: f32) -> f32 {
    if x.is_nan() || x < 0.0 {
        return f32::NAN;
    }
    if x == 0.0 || x == f32::INFINITY {
        return x;
    }
    // Subnormal: scale by 2²⁴, root, scale back by 2⁻¹².
    sqrt_normal(x * 16_777_216.0) * (1.0 / 4096.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f32, b: f64) -> f64 {
        let ulp = f64::from(f32::from_bits((b.abs() as f32).to_bits() + 1) - b.abs() as f32);
        (f64::from(a) - b).abs() / ulp
    }

    #[test]
    fn exp_error_bound_dense_sweep() {
        let mut worst = 0.0f64;
        let mut worst_at = 0.0f32;
        let mut x = EXP_LO;
        let step = 1.0 / 4096.0;
        while x <= EXP_HI {
            let got = exp(x);
            let want = f64::from(x).exp();
            if want >= 2.0 * f64::from(f32::MIN_POSITIVE) && want <= f64::from(f32::MAX) {
                let e = ulps(got, want);
                if e > worst {
                    worst = e;
                    worst_at = x;
                }
                assert!(((f64::from(got) - want) / want).abs() < 3e-7, "x={x}");
            }
            x += step;
        }
        // Finer sweep where ρ actually varies.
        for i in -2_000_000..=2_000_000 {
            let x = i as f32 * 1e-5;
            let e = ulps(exp(x), f64::from(x).exp());
            if e > worst {
                worst = e;
                worst_at = x;
            }
        }
        assert!(worst <= 2.0, "worst {worst} ulp at {worst_at}");
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
    }

    #[test]
    fn exp_extremes_are_exact() {
        assert_eq!(exp(89.0), f32::INFINITY);
        assert_eq!(exp(f32::INFINITY), f32::INFINITY);
        assert_eq!(exp(-88.0), 0.0);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert!(exp(f32::NAN).is_nan());
        assert!(exp(EXP_HI).is_finite());
        assert!(exp(EXP_LO) > 0.0);
    }

    #[test]
    fn sqrt_error_bound() {
        let mut worst = 0.0f64;
        let mut bits = 1u32; // every 997th bit pattern over all positive finite floats
        while bits < 0x7f80_0000 {
            let x = f32::from_bits(bits);
            let e = ulps(sqrt(x), f64::from(x).sqrt());
            worst = worst.max(e);
            bits += 997;
        }
        for i in 0..200_000 {
            let x = i as f32 * 1e-4;
            worst = worst.max(ulps(sqrt(x), f64::from(x).sqrt()));
        }
        assert!(worst <= 1.0, "worst {worst} ulp");
        for (x, r) in [
            (0.25f32, 0.5f32),
            (4.0, 2.0),
            (9.0, 3.0),
            (0.0625, 0.25),
            (1.0, 1.0),
        ] {
            assert_eq!(sqrt(x), r);
        }
        assert_eq!(sqrt(0.0), 0.0);
        assert_eq!(sqrt(f32::INFINITY), f32::INFINITY);
        assert!(sqrt(-1.0).is_nan() && sqrt(f32::NAN).is_nan());
    }
}
