//! The numeric contract (crate docs): a model inside it never produces a non-finite potential, σ or
//! probability in f32, nor an overflow on the fixed path (the tests run with overflow checks on); a model
//! just outside it is refused with a clear error, by the encoder and by the decoder.

use super::*;
use crate::crc::crc32;
use crate::lif;
use crate::model::Numeric;
use crate::params::{MAX_MAGNITUDE, MIN_SIGMA};
use crate::testutil::{OwnedLayer, OwnedModel};
use crate::{DecodeError, EncodeError, NeuronParams};
use fixed::types::I16F16;
use proptest::prelude::*;
use std::vec::Vec;

/// A weight or variance at the contract's edge or inside it, by a selector.
fn edge(sel: u8, x: f32, max: f32) -> f32 {
    match sel % 4 {
        0 => max,
        1 => -max,
        2 => 0.0,
        _ => x * max,
    }
}

/// A layer whose weights and variances (non-negative) are picked by `sel` from the edges and `xs`,
/// starting at `shift`.
fn layer(n_in: usize, n_out: usize, sel: &[u8], xs: &[f32], shift: usize) -> OwnedLayer {
    let n = n_in * n_out;
    let pick = |k: usize| edge(sel[k % sel.len()], xs[k % xs.len()], MAX_MAGNITUDE);
    let mu = (0..n).map(|k| pick(k + shift)).collect();
    let var = (0..n).map(|k| pick(k + shift + 1).abs()).collect();
    OwnedLayer {
        n_in,
        n_out,
        mu,
        var: Some(var),
    }
}

/// σ and ρ of every neuron of the f32 engine after a step, from its inputs of this step: finite, σ > 0,
/// ρ in [0, 1].
fn check_f32_step(model: &Model<'_>, e: &Engine<'_, f32, 2, 16, 8>, active: &[u16]) {
    let p = model.params();
    let views: Vec<_> = model.layers().iter().chain(model.heads().first()).collect();
    let mut input: Vec<usize> = active.iter().map(|&j| usize::from(j)).collect();
    for (l, view) in views.iter().enumerate() {
        let state = if l < 2 {
            e.layer(l).unwrap()
        } else {
            // The head's state has another capacity; its potentials are checked the same way.
            let h = e.head_state();
            for (i, &u) in h.potentials().iter().enumerate() {
                check_neuron(view, &p, &input, i, u);
            }
            break;
        };
        for (i, &u) in state.potentials().iter().enumerate() {
            check_neuron(view, &p, &input, i, u);
        }
        input = state.spikes().iter().map(|&s| usize::from(s)).collect();
    }
}

fn check_neuron(
    view: &crate::model::LayerView<'_>,
    p: &NeuronParams,
    input: &[usize],
    i: usize,
    u: f32,
) {
    assert!(u.is_finite(), "potential {u}");
    let mut vs = 0.0f32;
    for &j in input {
        vs += view.var_f32(j * view.n_out() + i);
    }
    let sigma = lif::escape_sigma(p.base_sigma, vs, p.sigma_floor);
    assert!(sigma.is_finite() && sigma > 0.0, "σ {sigma} (Σσ² {vs})");
    let rho = lif::firing_probability(u, p.v_th, sigma);
    assert!((0.0..=1.0).contains(&rho), "ρ {rho} (u {u}, σ {sigma})");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Random models at and inside the bounds (weights and variances at ±2¹⁶, 0 or anywhere between;
    /// τ at 0, 1 or between; V_th, λ at ±2¹⁶; the larger σ at 2⁻²⁰ or 2¹⁶), long windows with every
    /// input active or alternating: finite potentials, σ, ρ, logits and probabilities in f32, both
    /// firing rules; the fixed model of the same parts runs without an overflow.
    #[test]
    fn models_at_the_bounds_stay_finite(
        sel in proptest::collection::vec(any::<u8>(), 1..24),
        xs in proptest::collection::vec(-1.0f32..1.0, 1..24),
        tau_sel in 0u8..3,
        tau_x in 0.0f32..1.0,
        v_th_sign in prop_oneof![Just(1.0f32), Just(-1.0f32), Just(0.0)],
        lambda_sign in prop_oneof![Just(1.0f32), Just(-1.0f32)],
        sigma_sel in 0u8..4,
        alternate in any::<bool>(),
    ) {
        let tau = [0.0, 1.0, tau_x][usize::from(tau_sel)];
        let (base_sigma, sigma_floor) = match sigma_sel {
            0 => (MIN_SIGMA, 0.0),
            1 => (0.0, MIN_SIGMA),
            2 => (MAX_MAGNITUDE, MAX_MAGNITUDE),
            _ => (0.25, 1e-3),
        };
        let params = NeuronParams {
            tau,
            v_th: v_th_sign * MAX_MAGNITUDE,
            lambda: lambda_sign * MAX_MAGNITUDE,
            base_sigma,
            sigma_floor,
        };
        prop_assert!(params.is_valid());
        let m = OwnedModel {
            params,
            layers: std::vec![layer(12, 16, &sel, &xs, 0), layer(16, 16, &sel, &xs, 5)],
            heads: std::vec![layer(16, 8, &sel, &xs, 11)],
        };
        let all: Vec<u16> = (0..12).collect();
        let window: Vec<Vec<u16>> = (0..600)
            .map(|t| if alternate && t % 2 == 1 { Vec::new() } else { all.clone() })
            .collect();
        let f32_bytes = m.encode(Numeric::F32);
        let model = Model::decode(&f32_bytes).unwrap();
        for mode in [Mode::Stochastic, Mode::Deterministic] {
            let mut e = Engine::<f32, 2, 16, 8>::new(&model, 0, mode, 7).unwrap();
            for (t, active) in window.iter().enumerate() {
                e.step(active).unwrap();
                if t % 50 == 0 || t + 1 == window.len() {
                    check_f32_step(&model, &e, active);
                }
            }
            let mut out = [0.0f32; 8];
            e.logits(&mut out);
            prop_assert!(out.iter().all(|x| x.is_finite()), "logits {out:?}");
            e.probabilities(&mut out);
            prop_assert!(out.iter().all(|p| (0.0..=1.0).contains(p)), "probabilities {out:?}");
            prop_assert!((out.iter().sum::<f32>() - 1.0).abs() < 1e-3);
        }
        let fixed_bytes = m.encode(Numeric::Fixed);
        let model = Model::decode(&fixed_bytes).unwrap();
        for mode in [Mode::Stochastic, Mode::Deterministic] {
            let mut e = Engine::<I16F16, 2, 16, 8>::new(&model, 0, mode, 7).unwrap();
            for active in &window {
                e.step(active).unwrap();
            }
            let mut out = [I16F16::ZERO; 8];
            e.logits(&mut out);
            e.probabilities(&mut out);
        }
    }
}

/// `bytes` with the first occurrence of `from` replaced by `to` (same length) and the CRC recomputed.
fn patched_bytes(bytes: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let k = b
        .windows(from.len())
        .position(|w| w == from)
        .expect("value in the file");
    b[k..k + to.len()].copy_from_slice(to);
    let n = b.len() - 4;
    let c = crc32(&b[..n]).to_le_bytes();
    b[n..].copy_from_slice(&c);
    b
}

/// An array value `from` replaced by `to` (little-endian f32 in the arrays).
fn patched(bytes: &[u8], from: f32, to: f32) -> Vec<u8> {
    patched_bytes(bytes, &from.to_le_bytes(), &to.to_le_bytes())
}

/// postcard's varint of `v` (the parameters are stored so).
fn varint(mut v: u32) -> Vec<u8> {
    let mut out = Vec::new();
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
    out
}

/// A model just outside the contract is an error: from the encoder (`EncodeError`) and, written by
/// hand behind a valid CRC, from the decoder (`DecodeError`) — the huge-weights model among them.
#[test]
fn models_just_outside_are_refused() {
    let base = || {
        let mut m = OwnedModel::random(1, &[4, 3], &[2], 1.0, true);
        m.layers[0].mu[0] = 0.5;
        m.layers[0].var.as_mut().unwrap()[0] = 0.125;
        m
    };
    let bytes = base().encode(Numeric::F32);
    let just_above = f32::from_bits(MAX_MAGNITUDE.to_bits() + 1);
    for (from, to, want) in [
        (0.5, just_above, DecodeError::InvalidValue),
        (0.5, -just_above, DecodeError::InvalidValue),
        (0.5, 1e30, DecodeError::InvalidValue),
        (0.5, f32::INFINITY, DecodeError::InvalidValue),
        (0.5, f32::NAN, DecodeError::InvalidValue),
        (0.125, just_above, DecodeError::InvalidValue),
        (0.125, -1e-30, DecodeError::InvalidValue),
    ] {
        let b = patched(&bytes, from, to);
        assert_eq!(Model::decode(&b).unwrap_err(), want, "{from} -> {to}");
    }
    // τ = 0.5, the first parameter (a varint of its bits; the replacements have the same length).
    let tau = varint(crate::testutil::PARAMS.tau.to_bits());
    for to in [1.0001f32, -0.1, f32::NAN] {
        let b = patched_bytes(&bytes, &tau, &varint(to.to_bits()));
        assert_eq!(
            Model::decode(&b).unwrap_err(),
            DecodeError::InvalidParams,
            "τ = {to}"
        );
    }
    let encode_err = |m: &OwnedModel| {
        m.with_parts(|p| {
            let mut out = std::vec![0u8; 4096];
            crate::model::encode(p, Numeric::F32, &mut out).unwrap_err()
        })
    };
    let mut m = base();
    m.layers[0].mu[1] = just_above;
    assert_eq!(encode_err(&m), EncodeError::InvalidValue);
    let mut m = base();
    m.heads[0].var.as_mut().unwrap()[1] = just_above;
    assert_eq!(encode_err(&m), EncodeError::InvalidValue);
    for params in [
        NeuronParams {
            tau: 1.0001,
            ..crate::testutil::PARAMS
        },
        NeuronParams {
            base_sigma: 0.0,
            sigma_floor: 0.0,
            ..crate::testutil::PARAMS
        },
        NeuronParams {
            base_sigma: 0.0,
            sigma_floor: MIN_SIGMA * 0.99,
            ..crate::testutil::PARAMS
        },
        NeuronParams {
            lambda: just_above,
            ..crate::testutil::PARAMS
        },
        NeuronParams {
            v_th: -just_above,
            ..crate::testutil::PARAMS
        },
        NeuronParams {
            base_sigma: just_above,
            ..crate::testutil::PARAMS
        },
    ] {
        let mut m = base();
        m.params = params;
        assert_eq!(encode_err(&m), EncodeError::InvalidParams, "{params:?}");
    }
}
