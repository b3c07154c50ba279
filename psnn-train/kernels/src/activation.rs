//! `exp`, the logistic sigmoid and `tanh` for f32, vectorised, with the same bits on every
//! instruction set.
//!
//! Each function is written once, generically over `pulp::Simd`, from operations that IEEE 754 rounds
//! exactly (add, subtract, multiply, divide, fused multiply-add, compare, select and integer bit
//! operations). The slice functions dispatch at run time (AVX-512, AVX2 + FMA or scalar, through
//! `pulp`, as [`crate::packed`] does); the scalar functions ([`exp`], [`sigmoid`], [`tanh`]) run the
//! same code on `pulp::Scalar`, whose fused multiply-add is `f32::mul_add` (one rounding, in hardware
//! or in `fmaf` where the CPU has no FMA). So every path gives the same bits, whatever the thread
//! count, and none depends on the system libm's `expf`. `activation_paths_give_the_same_bits` checks
//! this on every instruction set the CPU has.
//!
//! **Error bounds**, against an f64 reference, in units in the last place of the correctly rounded
//! f32 result (the ulp of a subnormal is 2⁻¹⁴⁹):
//!
//! | function | bound | largest error found | tested by |
//! | --- | --- | --- | --- |
//! | [`exp`] | 1.02 ulp ([`EXP_MAX_ULP`]) | 1.0103 ulp at x = −5.878 (all 2³² inputs) | `exp_is_within_its_error_bound` |
//! | [`sigmoid`] | 2.5 ulp ([`SIGMOID_MAX_ULP`]) | 2.40 ulp at x = −4.157 (all 2³² inputs) | `sigmoid_is_within_its_error_bound` |
//! | [`tanh`] | 2 ulp ([`TANH_MAX_ULP`]) | 1.51 ulp at x = −1.549 (dense sweep) | `tanh_is_within_its_error_bound` |
//!
//! The unit tests check the bounds on a dense sweep: every 127th f32 bit pattern (about 3.4·10⁷
//! inputs: all magnitudes, both signs, subnormals, the overflow and underflow edges) plus the special
//! values below. `activations_are_within_their_bounds_on_every_f32` (ignored by default: long even
//! in release) checks all 2³² inputs; the largest errors over all inputs lie slightly above the
//! sweep's (exp 1.0103 against 0.99 ulp, sigmoid 2.40 against 2.25 ulp), and the bound of [`tanh`]
//! keeps the same kind of margin over its sweep maximum.
//!
//! Special values: `exp(±0) = 1`, `exp(−∞) = 0`, `exp(+∞) = +∞`, `exp(x) = +∞` above
//! `ln(f32::MAX)`, subnormal results are rounded once (not flushed); `sigmoid(±0) = 0.5`,
//! `sigmoid(+∞) = 1`, `sigmoid(−∞) = 0`, `sigmoid(x) = 1` from x ≈ 17 (saturated, never above 1);
//! `tanh(±0) = ±0`, `tanh(±∞) = ±1`, `tanh(x) = ±1` from |x| ≈ 9 (never beyond ±1); a NaN input
//! gives a NaN.

use pulp::{Simd, WithSimd};

/// Maximum error of [`exp`] in ulp (see the module docs).
pub const EXP_MAX_ULP: f64 = 1.02;
/// Maximum error of [`sigmoid`] in ulp.
pub const SIGMOID_MAX_ULP: f64 = 2.5;
/// Maximum error of [`tanh`] in ulp.
pub const TANH_MAX_ULP: f64 = 2.0;

/// `1.5·2²³`: adding it rounds a float of magnitude < 2²² to an integer (ties to even), and the
/// integer is then the low bits of the sum's representation.
const ROUND: f32 = 12_582_912.0;
const LOG2E: f32 = std::f32::consts::LOG2_E;
/// ln 2 in two parts (Cody–Waite): `LN2_HI` has 9 significant bits, so `n · LN2_HI` is exact.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// `exp(r)` on `|r| ≤ ln 2 / 2`: `1 + r + r²·P(r)` (Cephes `expf`).
const EXP_P: [f32; 6] = [
    1.987_569_1e-4,
    1.398_199_9e-3,
    8.333_452e-3,
    4.166_579_6e-2,
    0.166_666_65,
    0.5,
];
/// Beyond these the result is 0 (below) or +∞ (above) anyway; clamping keeps the exponent
/// arithmetic in range.
const EXP_LO: f32 = -104.0;
const EXP_HI: f32 = 89.0;
/// `tanh(x)` on `|x| < TANH_SMALL`: `x + x³·Q(x²)` (Cephes `tanhf`).
const TANH_SMALL: f32 = 0.625;
const TANH_Q: [f32; 5] = [
    -5.704_988_7e-3,
    2.063_909e-2,
    -5.373_971_6e-2,
    0.133_314_42,
    -0.333_332_8,
];
const SIGN: u32 = 0x8000_0000;

/// `2^n` for an integer `n ∈ [−126, 127]` given as `t = n + ROUND`.
#[inline(always)]
fn pow2<S: Simd>(s: S, t: S::f32s) -> S::f32s {
    let bits = s.wrapping_dyn_shl_u32s(s.transmute_u32s_f32s(t), s.splat_u32s(23));
    s.transmute_f32s_u32s(s.add_u32s(bits, s.splat_u32s(0x3f80_0000)))
}

/// `exp` on one vector.
#[inline(always)]
pub fn exp_simd<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    // Clamp by compare and select, so that a NaN passes through.
    let lo = s.splat_f32s(EXP_LO);
    let hi = s.splat_f32s(EXP_HI);
    let x = s.select_f32s(s.less_than_f32s(x, lo), lo, x);
    let x = s.select_f32s(s.greater_than_f32s(x, hi), hi, x);
    // x = n·ln 2 + r with n = round(x·log₂e) ∈ [−150, 129].
    let round = s.splat_f32s(ROUND);
    let t = s.mul_add_f32s(x, s.splat_f32s(LOG2E), round);
    let n = s.sub_f32s(t, round);
    let r = s.mul_add_f32s(n, s.splat_f32s(-LN2_HI), x);
    let r = s.mul_add_f32s(n, s.splat_f32s(-LN2_LO), r);
    let mut p = s.splat_f32s(EXP_P[0]);
    for &c in &EXP_P[1..] {
        p = s.mul_add_f32s(p, r, s.splat_f32s(c));
    }
    let p = s.mul_add_f32s(p, s.mul_f32s(r, r), r);
    let p = s.add_f32s(p, s.splat_f32s(1.0));
    // 2ⁿ as 2^n₁ · 2^n₂ with n₁, n₂ ∈ [−75, 65]: both factors are normal, `p · 2^n₁` is exact, and
    // the last product rounds once, into the subnormals or to +∞ where the result lies there.
    let t1 = s.mul_add_f32s(n, s.splat_f32s(0.5), round);
    let n2 = s.sub_f32s(n, s.sub_f32s(t1, round));
    let t2 = s.add_f32s(n2, round);
    s.mul_f32s(s.mul_f32s(p, pow2(s, t1)), pow2(s, t2))
}

/// The logistic sigmoid `1 / (1 + e⁻ˣ)` on one vector.
#[inline(always)]
pub fn sigmoid_simd<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    // z = e^−|x| ∈ [0, 1] never overflows; σ(x) = 1/(1 + z) for x ≥ 0, z/(1 + z) below.
    let z = exp_simd(s, s.neg_f32s(s.abs_f32s(x)));
    let one = s.splat_f32s(1.0);
    let num = s.select_f32s(s.greater_than_or_equal_f32s(x, s.splat_f32s(0.0)), one, z);
    s.div_f32s(num, s.add_f32s(one, z))
}

/// `tanh` on one vector.
#[inline(always)]
pub fn tanh_simd<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    let a = s.abs_f32s(x);
    // Small |x|: the odd polynomial (no cancellation near 0).
    let a2 = s.mul_f32s(a, a);
    let mut q = s.splat_f32s(TANH_Q[0]);
    for &c in &TANH_Q[1..] {
        q = s.mul_add_f32s(q, a2, s.splat_f32s(c));
    }
    let small = s.mul_add_f32s(s.mul_f32s(a, a2), q, a);
    // Otherwise (1 − z)/(1 + z) with z = e^−2|x| ∈ [0, 0.29]: no overflow, saturates to 1.
    let z = exp_simd(s, s.mul_f32s(a, s.splat_f32s(-2.0)));
    let one = s.splat_f32s(1.0);
    let large = s.div_f32s(s.sub_f32s(one, z), s.add_f32s(one, z));
    let t = s.select_f32s(s.less_than_f32s(a, s.splat_f32s(TANH_SMALL)), small, large);
    // tanh is odd: put x's sign back.
    let sign = s.and_u32s(s.transmute_u32s_f32s(x), s.splat_u32s(SIGN));
    s.transmute_f32s_u32s(s.or_u32s(s.transmute_u32s_f32s(t), sign))
}

/// `eˣ` (the vector code on one lane; see the module docs for the error bound).
#[inline]
pub fn exp(x: f32) -> f32 {
    exp_simd(pulp::Scalar, x)
}

/// The logistic sigmoid `1 / (1 + e⁻ˣ)`.
#[inline]
pub fn sigmoid(x: f32) -> f32 {
    sigmoid_simd(pulp::Scalar, x)
}

/// `tanh(x)`.
#[inline]
pub fn tanh(x: f32) -> f32 {
    tanh_simd(pulp::Scalar, x)
}

/// The three functions, for [`Map`].
#[derive(Clone, Copy, Debug)]
enum Function {
    Exp,
    Sigmoid,
    Tanh,
}

/// `f` applied to every element of `x`, in place.
struct Map<'a> {
    f: Function,
    x: &'a mut [f32],
}

/// `$x[i] = $f($s, $x[i])` over the vectors of `$x`, the tail through the same vector code (so it
/// gets the same bits). A macro, not a closure: a closure is compiled as a function of its own,
/// without the target features of the dispatching function, and the intrinsics in its body then
/// become out-of-line calls (which made the gates 2–3× slower than libm's `expf`).
macro_rules! map_vectors {
    ($s:ident, $x:expr, $f:ident) => {{
        let (head, tail) = S::as_mut_simd_f32s($x);
        for v in head {
            *v = $f($s, *v);
        }
        if !tail.is_empty() {
            let v = $f($s, $s.partial_load_f32s(tail));
            $s.partial_store_f32s(tail, v);
        }
    }};
}

impl WithSimd for Map<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        match self.f {
            Function::Exp => map_vectors!(s, self.x, exp_simd),
            Function::Sigmoid => map_vectors!(s, self.x, sigmoid_simd),
            Function::Tanh => map_vectors!(s, self.x, tanh_simd),
        }
    }
}

fn map(f: Function, x: &mut [f32]) {
    pulp::Arch::new().dispatch(Map { f, x });
}

/// [`exp`] of every element, in place, on the widest instruction set the CPU has.
pub fn exp_in_place(x: &mut [f32]) {
    map(Function::Exp, x);
}

/// [`sigmoid`] of every element, in place.
pub fn sigmoid_in_place(x: &mut [f32]) {
    map(Function::Sigmoid, x);
}

/// [`tanh`] of every element, in place.
pub fn tanh_in_place(x: &mut [f32]) {
    map(Function::Tanh, x);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance of `got` from the exact `want` in ulp of the f32 nearest `want`
    /// (0 when both are the same infinity or both NaN; ∞ when only one is NaN).
    fn ulp_error(got: f32, want: f64) -> f64 {
        if got.is_nan() || want.is_nan() {
            return if got.is_nan() && want.is_nan() {
                0.0
            } else {
                f64::INFINITY
            };
        }
        let rounded = want as f32;
        if rounded.is_infinite() || got.is_infinite() {
            return if got == rounded { 0.0 } else { f64::INFINITY };
        }
        // ulp = 2^(e − 150) for the biased exponent e of the rounded value (1 for subnormals).
        let e = ((rounded.to_bits() >> 23) & 0xff).max(1) as u64;
        let ulp = f64::from_bits((e + 1023 - 150) << 52);
        (got as f64 - want).abs() / ulp
    }

    fn exp_ref(x: f32) -> f64 {
        (x as f64).exp()
    }
    fn sigmoid_ref(x: f32) -> f64 {
        1.0 / (1.0 + (-(x as f64)).exp())
    }
    fn tanh_ref(x: f32) -> f64 {
        (x as f64).tanh()
    }

    /// The largest ulp error of `f` over the inputs `xs`, and an input where it occurs.
    fn worst(f: fn(f32) -> f32, r: fn(f32) -> f64, xs: impl Iterator<Item = f32>) -> (f64, f32) {
        xs.map(|x| (ulp_error(f(x), r(x)), x))
            .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
    }

    /// Every `stride`-th f32 bit pattern (both signs, ±∞ and NaN included).
    fn sweep(stride: usize) -> impl Iterator<Item = f32> {
        (0..=u32::MAX).step_by(stride).map(f32::from_bits)
    }

    /// Edge cases every test adds to its sweep.
    const SPECIAL: [f32; 16] = [
        0.0,
        -0.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        f32::MIN_POSITIVE,
        -f32::MIN_POSITIVE,
        1.0e-45_f32,
        -1.0e-45_f32,
        88.722_83,
        88.722_84,
        -87.336_55,
        -103.972_08,
        -103.972_09,
        f32::MAX,
        f32::MIN,
    ];

    fn check(name: &str, f: fn(f32) -> f32, r: fn(f32) -> f64, bound: f64) {
        let (err, at) = worst(f, r, sweep(127).chain(SPECIAL));
        eprintln!("{name}: max {err} ulp at {at:e}");
        assert!(err <= bound, "{name}: {err} ulp at {at:e} (bound {bound})");
    }

    #[test]
    fn exp_is_within_its_error_bound() {
        check("exp", exp, exp_ref, EXP_MAX_ULP);
    }

    #[test]
    fn sigmoid_is_within_its_error_bound() {
        check("sigmoid", sigmoid, sigmoid_ref, SIGMOID_MAX_ULP);
    }

    #[test]
    fn tanh_is_within_its_error_bound() {
        check("tanh", tanh, tanh_ref, TANH_MAX_ULP);
    }

    #[test]
    #[ignore = "all 2^32 inputs: long even in release (cargo test --release -- --ignored)"]
    fn activations_are_within_their_bounds_on_every_f32() {
        use rayon::prelude::*;
        for (name, f, r, bound) in [
            (
                "exp",
                exp as fn(f32) -> f32,
                exp_ref as fn(f32) -> f64,
                EXP_MAX_ULP,
            ),
            ("sigmoid", sigmoid, sigmoid_ref, SIGMOID_MAX_ULP),
            ("tanh", tanh, tanh_ref, TANH_MAX_ULP),
        ] {
            let (err, at) = (0..=u32::MAX >> 20)
                .into_par_iter()
                .map(|hi| worst(f, r, (hi << 20..=hi << 20 | 0xf_ffff).map(f32::from_bits)))
                .reduce(|| (0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
            eprintln!("{name}: max {err} ulp at {at:e} over all f32");
            assert!(err <= bound, "{name}: {err} ulp at {at:e} (bound {bound})");
        }
    }

    #[test]
    fn special_values() {
        let bits = |x: f32| x.to_bits();
        assert_eq!(bits(exp(0.0)), bits(1.0));
        assert_eq!(bits(exp(-0.0)), bits(1.0));
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp(-200.0), 0.0);
        assert_eq!(exp(f32::INFINITY), f32::INFINITY);
        assert_eq!(exp(88.8), f32::INFINITY);
        assert!(exp(88.72).is_finite());
        // Subnormal results are rounded, not flushed: e^−100 ≈ 3.72e−44 = 26.6 · 2^−149.
        assert_eq!(exp(-100.0).to_bits(), 27);
        assert_eq!(bits(sigmoid(0.0)), bits(0.5));
        assert_eq!(bits(sigmoid(-0.0)), bits(0.5));
        assert_eq!(sigmoid(f32::INFINITY), 1.0);
        assert_eq!(sigmoid(30.0), 1.0);
        assert_eq!(bits(sigmoid(f32::NEG_INFINITY)), bits(0.0));
        assert!(sigmoid(-100.0) > 0.0 && sigmoid(-100.0) < 1e-43);
        assert_eq!(bits(tanh(0.0)), bits(0.0));
        assert_eq!(bits(tanh(-0.0)), bits(-0.0));
        assert_eq!(tanh(f32::INFINITY), 1.0);
        assert_eq!(tanh(f32::NEG_INFINITY), -1.0);
        assert_eq!(tanh(10.0), 1.0);
        assert_eq!(tanh(-10.0), -1.0);
        assert_eq!(tanh(-1e-30), -1e-30);
        for f in [exp, sigmoid, tanh] {
            assert!(f(f32::NAN).is_nan());
            assert!(f(-f32::NAN).is_nan());
        }
    }

    #[test]
    fn outputs_stay_in_range_and_saturate() {
        for x in sweep(1021).chain(SPECIAL).filter(|x| !x.is_nan()) {
            let (e, s, t) = (exp(x), sigmoid(x), tanh(x));
            assert!(e >= 0.0, "exp({x:e}) = {e:e}");
            assert!((0.0..=1.0).contains(&s), "sigmoid({x:e}) = {s:e}");
            assert!((-1.0..=1.0).contains(&t), "tanh({x:e}) = {t:e}");
        }
        assert_eq!(sigmoid(17.0), 1.0);
        assert!(sigmoid(16.0) < 1.0);
        assert_eq!(tanh(9.0), 1.0);
        assert_eq!(tanh(-9.0), -1.0);
        assert!(tanh(8.0) < 1.0);
    }

    #[test]
    fn activation_paths_give_the_same_bits() {
        // Every input of the sweep, in a slice whose length leaves a partial vector at the end, on
        // every instruction set the CPU has, against the scalar functions.
        let mut xs: Vec<f32> = SPECIAL.into_iter().chain(sweep(4099)).collect();
        xs.truncate(xs.len() / 16 * 16 + 7);
        for (name, f, slice) in [
            ("exp", exp as fn(f32) -> f32, exp_in_place as fn(&mut [f32])),
            ("sigmoid", sigmoid, sigmoid_in_place),
            ("tanh", tanh, tanh_in_place),
        ] {
            let want: Vec<u32> = xs.iter().map(|&x| f(x).to_bits()).collect();
            let mut got = xs.clone();
            slice(&mut got);
            let got: Vec<u32> = got.iter().map(|x| x.to_bits()).collect();
            assert_eq!(got, want, "{name}, dispatched");
            let each_isa = |apply: &dyn Fn(&mut [f32])| {
                let mut got = xs.clone();
                apply(&mut got);
                let got: Vec<u32> = got.iter().map(|x| x.to_bits()).collect();
                assert_eq!(got, want, "{name}");
            };
            let func = match name {
                "exp" => Function::Exp,
                "sigmoid" => Function::Sigmoid,
                _ => Function::Tanh,
            };
            each_isa(&|x| Simd::vectorize(pulp::Scalar, Map { f: func, x }));
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            {
                if let Some(v3) = pulp::x86::V3::try_new() {
                    each_isa(&|x| Simd::vectorize(v3, Map { f: func, x }));
                }
                if let Some(v4) = pulp::x86::V4::try_new() {
                    each_isa(&|x| Simd::vectorize(v4, Map { f: func, x }));
                }
            }
        }
    }
}
