//! Tests of the fixed-point neuron: tables, error bounds, exactness of the integer shortcuts.

use super::*;

/// A xorshift64 stream for the randomised tests.
pub(crate) fn xorshift(mut x: u64) -> impl FnMut() -> u64 {
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    }
}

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

/// The 32-bit split product equals the exact floor(τ·u / 2¹⁶) for τ ∈ [0, 1], any u.
#[test]
fn membrane_split_product_is_exact() {
    let mut x = 0x1234_5678u32;
    for k in 0..200_000u32 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        let t = if k % 7 == 0 {
            1 << 16
        } else {
            (x >> 7) & 0x1FFFF
        }
        .min(1 << 16) as i32;
        let u = x.rotate_left(11) as i32;
        let want = ((i64::from(t) * i64::from(u)) >> 16) as i32;
        let got = membrane(
            I16F16::from_bits(u),
            false,
            I16F16::from_bits(t),
            I16F16::ZERO,
        );
        assert_eq!(got.to_bits(), want, "t={t} u={u}");
    }
    // τ > 1 takes the saturating 64-bit path.
    assert_eq!(
        membrane(I16F16::MAX, false, q(2.0), I16F16::ZERO),
        I16F16::MAX
    );
    assert_eq!(
        membrane(I16F16::MIN, false, q(2.0), I16F16::ZERO),
        I16F16::MIN
    );
    assert_eq!(membrane(q(3.0), false, q(1.5), q(-0.5)), q(4.0));
}

/// [`Decay`] equals [`decay_unit`] for every τ on a grid through ½ and 1 and random potentials.
#[test]
fn decay_equals_the_exact_product() {
    let mut next = xorshift(0x000D_ECA7_u64);
    let mut taus: std::vec::Vec<i32> = (0..=64).map(|k| k << 10).collect();
    taus.extend([
        1,
        (1 << 15) - 1,
        1 << 15,
        (1 << 15) + 1,
        (1 << 16) - 1,
        12_345,
        54_321,
    ]);
    for &t in &taus {
        let d = Decay::new(I16F16::from_bits(t));
        for k in 0..20_000u32 {
            let u = match k {
                0 => i32::MIN,
                1 => i32::MAX,
                2 => 0,
                3 => -1,
                _ => (next() as i32) >> (k % 31),
            };
            assert_eq!(d.apply(u), decay_unit(t, u), "t={t} u={u}");
        }
    }
    // τ outside [0, 1] is clamped.
    assert_eq!(Decay::new(q(2.0)), Decay::new(q(1.0)));
    assert_eq!(Decay::new(q(-1.0)), Decay::new(q(0.0)));
}

#[test]
fn current_and_variance_codes() {
    assert_eq!(current_from_codes(3, 2), q(0.75));
    assert_eq!(current_from_codes(-64, 7), q(-0.5));
    assert_eq!(current_from_codes(1 << 20, 18), q(4.0));
    assert_eq!(current_from_codes(i32::MAX, 0), I16F16::MAX);
    assert_eq!(current_from_codes(i32::MIN, 0), I16F16::MIN);
    assert_eq!(current_from_codes(-(1 << 15), 0), I16F16::MIN);
    assert_eq!(current_from_codes(1 << 15, 0), I16F16::MAX);
    assert_eq!(current_from_codes((1 << 15) - 1, 0), q(32767.0));
    assert_eq!(current_from_codes(-3, 24), I16F16::from_bits(-1));
    assert_eq!(variance_from_code(0, 0), U8F24::ONE);
    assert_eq!(variance_from_code(2, 0), U8F24::from_num(0.5));
    assert_eq!(variance_from_code(1, 1), U8F24::from_num(0.5));
    assert!((variance_from_code(0, 1).to_num::<f64>() - 0.5f64.sqrt()).abs() < 1e-7);
    assert_eq!(variance_from_code(0, 15), U8F24::ZERO);
    for e0 in 0..=255u8 {
        for c in 0..15u8 {
            let e = usize::from(e0) + usize::from(c);
            let table = VARIANCE_Q24.get(e).copied().unwrap_or(0);
            assert_eq!(
                table,
                variance_from_code(e0, c).to_bits(),
                "e0 {e0} code {c}"
            );
        }
    }
    assert_eq!(variance_from_code(255, 14), U8F24::ZERO);
}

/// Inverse escape noise vs f64 over σ² from 2⁻²⁴ to 128: relative error < 5·10⁻⁵ (measured 4.3·10⁻⁵).
#[test]
fn inv_sigma_error_bound() {
    let mut worst = 0.0f64;
    let mut s2 = 1u32;
    while s2 < u32::MAX / 2 {
        let inv = inv_sigma(s2);
        let got = f64::from(inv.m) * 2f64.powi(i32::from(inv.shift));
        let want = 1.0 / (f64::from(s2) / 16_777_216.0).sqrt();
        worst = worst.max((got / want - 1.0).abs());
        s2 += 1 + s2 / 1000;
    }
    assert!(worst < 5e-5, "worst {worst}");
    assert_eq!(inv_sigma(0).m, 0);
    for (k, &v) in RSQRT_Q15.iter().enumerate() {
        let exact = 32_768.0 / ((k as f64 + 64.5) / 256.0).sqrt();
        assert!((f64::from(v) - exact).abs() <= 0.5 + 1e-9, "k={k}");
    }
}

/// σ⁻¹ from (σ₀, Σσ², σ_floor): the floor applies to σ², the base term adds in.
#[test]
fn inv_sigma_matches_formula() {
    let val = |inv: InvSigma| f64::from(inv.m) * 2f64.powi(i32::from(inv.shift));
    let sq = SigmaSquares::new(q(0.25), q(0.01));
    assert!((val(escape_inv_sigma(sq, U8F24::ZERO)) - 4.0).abs() < 2e-4);
    let sq = SigmaSquares::new(q(0.3), q(0.01));
    assert!((val(escape_inv_sigma(sq, U8F24::from_num(0.16))) - 2.0).abs() < 1e-4);
    let sq = SigmaSquares::new(I16F16::ZERO, q(0.125));
    assert!((val(escape_inv_sigma(sq, U8F24::ZERO)) - 8.0).abs() < 4e-4);
    let sq = SigmaSquares::new(I16F16::ZERO, I16F16::ZERO);
    assert_eq!(escape_inv_sigma(sq, U8F24::ZERO).m, 0);
}

/// ρ over u ∈ [−4, 6], σ ∈ {0.01 … 15}: within 7·10⁻⁵ of the exact logistic (measured 6.1·10⁻⁵:
/// the table logistic's 5·10⁻⁵ plus σ⁻¹ and 15-bit |Δu|), monotone in u.
#[test]
fn probability_error_bound_and_monotone() {
    for sigma in [0.01f64, 0.05, 0.25, 0.7, 1.0, 3.3, 15.0] {
        let sq = SigmaSquares::new(q(sigma), I16F16::ZERO);
        let inv = escape_inv_sigma(sq, U8F24::ZERO);
        let mut worst = 0.0f64;
        let mut prev = 0u32;
        for i in -40_000..=60_000 {
            let u = q(f64::from(i) / 10_000.0);
            let rho = firing_probability(u, q(1.0), inv).to_bits();
            assert!(rho >= prev, "not monotone at σ={sigma} u={u}");
            prev = rho;
            let s = q(sigma).to_num::<f64>();
            let z = (u.to_num::<f64>() - 1.0) / s;
            let exact = 1.0 / (1.0 + (-z).exp());
            worst = worst.max((f64::from(rho) / 16_777_216.0 - exact).abs());
        }
        assert!(worst < 7e-5, "σ={sigma}: worst {worst}");
    }
    // Extremes of the Q16.16 range saturate instead of overflowing.
    let inv = inv_sigma(1);
    assert_eq!(
        firing_probability(I16F16::MAX, I16F16::MIN, inv).to_bits(),
        ONE_Q24
    );
    assert_eq!(
        firing_probability(I16F16::MIN, I16F16::MAX, inv).to_bits(),
        0
    );
}

#[test]
fn probability_and_bernoulli() {
    let inv = escape_inv_sigma(SigmaSquares::new(q(0.25), q(0.01)), U8F24::ZERO);
    let p = firing_probability(q(1.25), q(1.0), inv);
    let exact = 1.0 / (1.0 + (-1.0f64).exp());
    assert!((f64::from(p.to_bits()) / 16_777_216.0 - exact).abs() < 5e-5);
    assert_eq!(
        firing_probability(q(1.0), q(1.0), inv).to_bits(),
        ONE_Q24 / 2
    );
    let step = InvSigma { m: 0, shift: 0 };
    assert_eq!(firing_probability(q(2.0), q(1.0), step).to_bits(), ONE_Q24);
    assert_eq!(firing_probability(q(0.0), q(1.0), step).to_bits(), 0);
    assert_eq!(
        firing_probability(q(1.0), q(1.0), step).to_bits(),
        ONE_Q24 / 2
    );
    let half = U8F24::from_bits(ONE_Q24 / 2);
    assert!(bernoulli_spike(half, 0x7FFF_FFFF));
    assert!(!bernoulli_spike(half, 0x8000_0000));
    assert!(!bernoulli_spike(U8F24::ZERO, 0));
    assert!(bernoulli_spike(U8F24::from_bits(ONE_Q24), u32::MAX));
}

/// The ARMv6-M forms of two 32-bit helpers (the host runs the others) give the same bits: the
/// halving normalisation the `leading_zeros` one for every bit length and many values of each, the
/// split saturating product `u32::saturating_mul` around every overflow edge.
#[test]
fn narrow_helpers_equal_the_wide_ones() {
    let mut next = xorshift(0x0DDB_A11C_AFE5_EED5);
    let wide = |s2: u32| {
        let n = s2.leading_zeros() & !1;
        (n, s2 << n)
    };
    for bits in 0..32 {
        for _ in 0..2000 {
            let s2 = (1u32 << bits) | ((next() as u32) & ((1u32 << bits) - 1));
            assert_eq!(super::normalise_even_narrow(s2), wide(s2), "s2 = {s2:#x}");
        }
    }
    for s2 in [
        1,
        2,
        3,
        0xFFFF,
        0x1_0000,
        0x3FFF_FFFF,
        0x4000_0000,
        u32::MAX,
    ] {
        assert_eq!(super::normalise_even_narrow(s2), wide(s2));
    }
    let edges = [
        0u32,
        1,
        2,
        255,
        256,
        0xFFFF,
        0x1_0000,
        0x1_0001,
        0xFF_FFFF,
        0x100_0000,
        u32::MAX,
    ];
    for _ in 0..200_000 {
        let (x, y) = (next(), next());
        let a = (x as u32) >> ((x >> 32) % 32);
        let b = match y % 4 {
            0 => edges[(y >> 8) as usize % edges.len()],
            1 => (u32::MAX / a.max(1))
                .wrapping_add(((y >> 8) % 3) as u32)
                .wrapping_sub(1),
            _ => (y as u32) >> ((y >> 32) % 32),
        };
        assert_eq!(
            super::saturating_mul_narrow(a, b),
            a.saturating_mul(b),
            "{a} * {b}"
        );
        assert_eq!(
            super::saturating_mul_narrow(b, a),
            a.saturating_mul(b),
            "{b} * {a}"
        );
    }
}
