#![allow(clippy::needless_range_loop)] // index loops mirror the contract's formulas
use super::*;
use crate::mc::mc_vote;
use crate::model::{encode, encoded_len, LayerParts, ModelParts, Numeric};
use crate::rng::{Rng, Xoshiro128PlusPlus};
use crate::testutil::{as_slices, random_window, OwnedModel, PARAMS};
use fixed::types::I16F16;
use std::vec::Vec;

type Bench<T> = Engine<'static, T, 2, 128, 36>;

/// 3 → 2 → head 2, exactly representable weights (multiples of 1/64), τ = 0.5, V_th = 1.
fn tiny(numeric: Numeric) -> Vec<u8> {
    let w1 = [0.625, 0.25, 0.5, 1.0, 0.0, -0.5];
    let w2 = [1.0, 0.0, 0.25, 1.5];
    let layers = [LayerParts {
        n_in: 3,
        n_out: 2,
        mu: &w1,
        var: None,
    }];
    let heads = [LayerParts {
        n_in: 2,
        n_out: 2,
        mu: &w2,
        var: None,
    }];
    let parts = ModelParts {
        params: PARAMS,
        layers: &layers,
        heads: &heads,
    };
    let mut buf = std::vec![0u8; encoded_len(&parts, numeric)];
    encode(&parts, numeric, &mut buf).unwrap();
    buf
}

/// Worked by hand:
/// t0 in {0,1}: hidden I = (1.125, 1.25) → both fire; head I = (1.25, 1.5) → both fire.
/// t1 in {0}:   hidden reset → u = (0.625, 0.25), silent; head reset, no input → u = (0, 0).
/// t2 in {0,1,2}: hidden u = 0.5·(0.625, 0.25) + (1.125, 0.75) = (1.4375, 0.875) → h0 fires;
///              head I = (1.0, 0.0) → u = (1.0, 0.0), class 0 fires (u ≥ V_th). Counts (2, 1).
fn check_tiny_trace<T: Potential + Into<f64>>() {
    let bytes = tiny(T::NUMERIC);
    let model = Model::decode(&bytes).unwrap();
    let mut e = Engine::<T, 1, 4, 2>::new(&model, 0, Mode::Deterministic, 0).unwrap();
    let inputs: [&[u16]; 3] = [&[0, 1], &[0], &[0, 1, 2]];
    let want_u: [[f64; 2]; 3] = [[1.125, 1.25], [0.625, 0.25], [1.4375, 0.875]];
    let want_s: [&[u8]; 3] = [&[0, 1], &[], &[0]];
    let want_head: [[f64; 2]; 3] = [[1.25, 1.5], [0.0, 0.0], [1.0, 0.0]];
    for t in 0..3 {
        e.step(inputs[t]).unwrap();
        let l = e.layer(0).unwrap();
        let u: Vec<f64> = l.potentials().iter().map(|&x| x.into()).collect();
        assert_eq!(u, want_u[t], "t={t}");
        assert_eq!(l.spikes(), want_s[t]);
        let h: Vec<f64> = e
            .head_state()
            .potentials()
            .iter()
            .map(|&x| x.into())
            .collect();
        assert_eq!(h, want_head[t]);
    }
    assert_eq!(e.counts(), &[2, 1]);
    assert_eq!(e.prediction(), 0);
    assert_eq!(e.layer(0).unwrap().total_spikes(), 3);
    assert_eq!(e.timestep(), 3);
    assert_eq!(
        e.rng(),
        &Xoshiro128PlusPlus::seed_from_u64(0),
        "deterministic mode draws nothing"
    );
}

#[test]
fn hand_worked_trace_f32() {
    check_tiny_trace::<f32>();
}

#[test]
fn hand_worked_trace_fixed() {
    check_tiny_trace::<I16F16>();
}

/// The core contract (crate docs, "Core contract") written out densely, as the trainer does: the engine
/// must match it bit for bit, including the random stream's word order.
#[cfg(not(feature = "fast-math"))]
fn contract_forward(
    m: &OwnedModel,
    head: usize,
    window: &[Vec<u16>],
    seed: u64,
) -> Vec<Vec<Vec<f32>>> {
    use crate::lif;
    let p = m.params;
    let mut rng = Xoshiro128PlusPlus::seed_from_u64(seed);
    let layers: Vec<_> = m
        .layers
        .iter()
        .chain(core::iter::once(&m.heads[head]))
        .collect();
    let mut u: Vec<Vec<f32>> = layers.iter().map(|l| std::vec![0.0; l.n_out]).collect();
    let mut o: Vec<Vec<bool>> = layers.iter().map(|l| std::vec![false; l.n_out]).collect();
    let mut trace = Vec::new();
    for active in window {
        let mut input: Vec<usize> = active.iter().map(|&j| usize::from(j)).collect();
        let mut step_u = Vec::new();
        for (l, layer) in layers.iter().enumerate() {
            let n_out = layer.n_out;
            for i in 0..n_out {
                let mut cur = 0.0f32;
                let mut vs = 0.0f32;
                for &j in &input {
                    cur += layer.mu[j * n_out + i];
                    vs += layer.var.as_ref().map_or(0.0, |v| v[j * n_out + i]);
                }
                let sigma = lif::escape_sigma(p.base_sigma, vs, p.sigma_floor);
                u[l][i] = lif::membrane(u[l][i], o[l][i], p.tau, cur);
                let rho = lif::firing_probability(u[l][i], p.v_th, sigma);
                o[l][i] = lif::bernoulli_spike(rho, rng.next_u32());
            }
            input = (0..n_out).filter(|&i| o[l][i]).collect();
            step_u.push(u[l].clone());
        }
        trace.push(step_u);
    }
    trace
}

#[cfg(not(feature = "fast-math"))]
#[test]
fn f32_engine_is_bit_identical_to_the_contract() {
    for vcl in [false, true] {
        let m = OwnedModel::random(11, &[40, 24, 16], &[5, 3], 3.0, vcl);
        let bytes = m.encode(Numeric::F32);
        let model = Model::decode(&bytes).unwrap();
        let window = random_window(5, 40, 30, 0.2);
        let trace = contract_forward(&m, 1, &window, 99);
        let mut e = Engine::<f32, 2, 32, 8>::new(&model, 1, Mode::Stochastic, 99).unwrap();
        let mut spikes = 0;
        for (t, active) in window.iter().enumerate() {
            e.step(active).unwrap();
            for l in 0..2 {
                let got: Vec<u32> = e
                    .layer(l)
                    .unwrap()
                    .potentials()
                    .iter()
                    .map(|x| x.to_bits())
                    .collect();
                let want: Vec<u32> = trace[t][l].iter().map(|x| x.to_bits()).collect();
                assert_eq!(got, want, "t={t} layer {l}");
                spikes += e.layer(l).unwrap().spikes().len();
            }
            let got: Vec<u32> = e
                .head_state()
                .potentials()
                .iter()
                .map(|x| x.to_bits())
                .collect();
            let want: Vec<u32> = trace[t][2].iter().map(|x| x.to_bits()).collect();
            assert_eq!(got, want, "t={t} head");
        }
        assert!(
            spikes > 50,
            "the test network must actually spike ({spikes})"
        );
    }
}

#[test]
fn stochastic_mode_draws_one_word_per_neuron() {
    let m = OwnedModel::random(2, &[10, 7, 6], &[4], 2.0, false);
    for (numeric, draws) in [(Numeric::F32, 7 + 6 + 4), (Numeric::Fixed, 7 + 6 + 4)] {
        let bytes = m.encode(numeric);
        let model = Model::decode(&bytes).unwrap();
        let mut reference = Xoshiro128PlusPlus::seed_from_u64(5);
        for _ in 0..2 * draws {
            reference.next_u32();
        }
        match numeric {
            Numeric::F32 => {
                let mut e = Engine::<f32, 2, 8, 4>::new(&model, 0, Mode::Stochastic, 5).unwrap();
                e.step(&[1, 3]).unwrap();
                e.step(&[]).unwrap();
                assert_eq!(e.rng(), &reference);
            }
            Numeric::Fixed => {
                let mut e = Engine::<I16F16, 2, 8, 4>::new(&model, 0, Mode::Stochastic, 5).unwrap();
                e.step(&[1, 3]).unwrap();
                e.step(&[]).unwrap();
                assert_eq!(e.rng(), &reference);
            }
        }
    }
}

#[test]
fn bad_inputs_are_errors_and_leave_state_alone() {
    let bytes = tiny(Numeric::F32);
    let model = Model::decode(&bytes).unwrap();
    let mut e = Engine::<f32, 1, 4, 2>::new(&model, 0, Mode::Stochastic, 1).unwrap();
    assert_eq!(e.step(&[3]), Err(StepError::InputOutOfRange { index: 3 }));
    assert_eq!(e.step(&[1, 0]), Err(StepError::NotAscending));
    assert_eq!(e.step(&[1, 1]), Err(StepError::NotAscending));
    assert_eq!(
        e.step_bitset(&[0b1000]),
        Err(StepError::InputOutOfRange { index: 3 })
    );
    assert_eq!(e.timestep(), 0);
    assert_eq!(e.rng(), &Xoshiro128PlusPlus::seed_from_u64(1));
    assert!(!std::format!("{}", StepError::NotAscending).is_empty());
}

#[test]
fn capacity_and_numeric_errors() {
    let f = tiny(Numeric::F32);
    let model = Model::decode(&f).unwrap();
    assert_eq!(
        Engine::<I16F16, 1, 4, 2>::new(&model, 0, Mode::Stochastic, 0).unwrap_err(),
        EngineError::WrongNumeric
    );
    assert_eq!(
        Engine::<f32, 1, 4, 2>::new(&model, 1, Mode::Stochastic, 0).unwrap_err(),
        EngineError::NoSuchHead
    );
    assert_eq!(
        Engine::<f32, 1, 1, 1>::new(&model, 0, Mode::Stochastic, 0).unwrap_err(),
        EngineError::TooWide
    );
    assert_eq!(
        Engine::<f32, 1, 4, 1>::new(&model, 0, Mode::Stochastic, 0).unwrap_err(),
        EngineError::TooWide
    );
    assert_eq!(
        Engine::<f32, 0, 4, 2>::new(&model, 0, Mode::Stochastic, 0).unwrap_err(),
        EngineError::TooManyLayers
    );
    assert_eq!(
        Engine::<f32, 1, 300, 2>::new(&model, 0, Mode::Stochastic, 0).unwrap_err(),
        EngineError::TooWide
    );
}

#[test]
fn bitset_step_equals_index_step() {
    let m = OwnedModel::random(4, &[70, 20, 10], &[6], 3.0, true);
    let bytes = m.encode(Numeric::F32);
    let model = Model::decode(&bytes).unwrap();
    let window = random_window(8, 70, 20, 0.3);
    let mut a = Engine::<f32, 2, 32, 8>::new(&model, 0, Mode::Stochastic, 3).unwrap();
    let mut b = a.clone();
    for active in &window {
        let mut words = [0u32; 3];
        for &j in active {
            words[usize::from(j) / 32] |= 1 << (j % 32);
        }
        a.step(active).unwrap();
        b.step_bitset(&words).unwrap();
        assert_eq!(
            a.layer(1).unwrap().potentials(),
            b.layer(1).unwrap().potentials()
        );
    }
    assert_eq!(a.counts(), b.counts());
}

#[test]
fn classify_probabilities_and_anytime_prediction() {
    let m = OwnedModel::random(6, &[50, 30, 30], &[7, 3], 3.0, false);
    let bytes = m.encode(Numeric::F32);
    let model = Model::decode(&bytes).unwrap();
    let window = random_window(9, 50, 40, 0.2);
    let slices = as_slices(&window);
    let mut e = Engine::<f32, 2, 32, 8>::new(&model, 0, Mode::Stochastic, 1).unwrap();
    let c = e.classify(slices.as_slice(), 17).unwrap();
    let counts: Vec<u16> = e.counts().to_vec();
    assert!(counts.iter().sum::<u16>() > 0);
    assert_eq!(c, argmax(&counts));
    let mut p = [0.0f32; 8];
    assert_eq!(e.probabilities(&mut p), 7);
    assert!((p[..7].iter().sum::<f32>() - 1.0).abs() < 1e-5);
    assert_eq!(argmax_f(&p[..7]), c);
    // Softmax of λ·counts by hand for one pair.
    let ratio = p[0] / p[1];
    let want = (0.2 * (f32::from(counts[0]) - f32::from(counts[1]))).exp();
    assert!((ratio / want - 1.0).abs() < 1e-4);
    // Same seed, same result; streaming step by step gives the same counts.
    e.reset(17);
    for s in &slices {
        e.step(s).unwrap();
    }
    assert_eq!(e.counts(), counts.as_slice());
    // Another head.
    e.select_head(1, 17).unwrap();
    assert_eq!(e.n_classes(), 3);
    assert!(e.classify(slices.as_slice(), 17).unwrap() < 3);
    assert_eq!(argmax(&[1, 3, 3, 0]), 1);
    assert_eq!(argmax(&[]), 0);
}

fn argmax_f(p: &[f32]) -> usize {
    let mut b = 0;
    for (i, &x) in p.iter().enumerate() {
        if x > p[b] {
            b = i;
        }
    }
    b
}

#[test]
fn csr_window_matches_slices() {
    let offsets = [0u32, 2, 2, 5];
    let indices = [1u16, 4, 0, 2, 3];
    let w = CsrWindow {
        offsets: &offsets,
        indices: &indices,
    };
    assert_eq!(w.steps(), 3);
    assert_eq!(w.active(0), &[1, 4]);
    assert_eq!(w.active(1), &[] as &[u16]);
    assert_eq!(w.active(2), &[0, 2, 3]);
    assert_eq!(w.active(9), &[] as &[u16]);
    let bits: Vec<usize> = BitIter::new(&[0b101, 0, 1 << 31]).collect();
    assert_eq!(bits, [0, 2, 95]);
}

#[test]
fn mc_voting_gives_distribution_and_entropy() {
    let m = OwnedModel::random(12, &[40, 24, 24], &[5], 3.0, true);
    let window = random_window(13, 40, 30, 0.2);
    let slices = as_slices(&window);
    for numeric in [Numeric::F32, Numeric::Fixed] {
        let bytes = m.encode(numeric);
        let model = Model::decode(&bytes).unwrap();
        let votes = if numeric == Numeric::F32 {
            let mut e = Engine::<f32, 2, 32, 8>::new(&model, 0, Mode::Stochastic, 0).unwrap();
            let v = mc_vote(&mut e, slices.as_slice(), 32, 1000).unwrap();
            // Pass p is classify with seed + p.
            assert_eq!(
                e.classify(slices.as_slice(), 1000 + 31).unwrap(),
                e.prediction()
            );
            e.set_mode(Mode::Deterministic);
            let d = mc_vote(&mut e, slices.as_slice(), 8, 0).unwrap();
            assert_eq!(d.entropy_bits(), 0.0);
            assert_eq!(d.votes().iter().max(), Some(&8));
            v
        } else {
            let mut e = Engine::<I16F16, 2, 32, 8>::new(&model, 0, Mode::Stochastic, 0).unwrap();
            mc_vote(&mut e, slices.as_slice(), 32, 1000).unwrap()
        };
        assert_eq!(votes.votes().iter().map(|&v| u32::from(v)).sum::<u32>(), 32);
        let mut p = [0.0f32; 5];
        votes.probabilities_f32(&mut p);
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        let h = votes.entropy_bits();
        assert!((0.0..=5f32.log2()).contains(&h));
        assert!((f64::from(votes.entropy_bits_q16()) / 65536.0 - f64::from(h)).abs() < 1e-3);
    }
}

/// Fixed vs f32 on random benchmark-shaped models and inputs.
///
/// Documented tolerance: while a neuron of the first layer has the same spike history on both paths, its
/// potentials differ by at most `b_t = τ·b_{t−1} + n_active(t)·2^−(shift+1) + 2·2^−16` (weight rounding
/// plus Q16.16 rounding of τ·u and of the current). Prediction agreement is asserted below; on these random,
/// untrained (chaotic) networks one flipped spike can change a near-tie, so agreement is also reported for
/// windows where the f32 head's top-2 margin is at least 3 spikes.
#[test]
fn fixed_tracks_f32() {
    let (mut runs, mut agree, mut confident, mut agree_conf) =
        ([0u32; 2], [0u32; 2], [0u32; 2], [0u32; 2]);
    let mut spike_match = 0u64;
    let mut spike_total = 0u64;
    for s in 0..4u64 {
        let m = OwnedModel::random(100 + s, &[156, 128, 128], &[20], 4.5, s % 2 == 0);
        let fb = m.encode(Numeric::F32);
        let qb = m.encode(Numeric::Fixed);
        let fm = Model::decode(&fb).unwrap();
        let qm = Model::decode(&qb).unwrap();
        let shift = qm.layers()[0].shift();
        for w in 0..10u64 {
            let window = random_window(200 + 10 * s + w, 156, 60, 0.1);
            for (mi, mode) in [Mode::Deterministic, Mode::Stochastic]
                .into_iter()
                .enumerate()
            {
                let mut ef = Engine::<f32, 2, 128, 36>::new(&fm, 0, mode, w).unwrap();
                let mut eq = Engine::<I16F16, 2, 128, 36>::new(&qm, 0, mode, w).unwrap();
                let mut bound = 0.0f64;
                let mut same = [true; 128];
                for active in &window {
                    ef.step(active).unwrap();
                    eq.step(active).unwrap();
                    bound = 0.5 * bound
                        + active.len() as f64 * libm::ldexp(1.0, -i32::from(shift) - 1)
                        + 2.0 / 65536.0;
                    let (lf, lq) = (ef.layer(0).unwrap(), eq.layer(0).unwrap());
                    for i in 0..128 {
                        if same[i] {
                            let d = (f64::from(lf.potentials()[i])
                                - lq.potentials()[i].to_num::<f64>())
                            .abs();
                            assert!(d <= bound + 1e-6, "neuron {i}: {d} > {bound}");
                        }
                        same[i] &= lf.spiked(i) == lq.spiked(i);
                    }
                    for l in 0..2 {
                        for i in 0..128 {
                            spike_total += 1;
                            let eq_spk =
                                ef.layer(l).unwrap().spiked(i) == eq.layer(l).unwrap().spiked(i);
                            spike_match += u64::from(eq_spk);
                        }
                    }
                }
                let mut sorted = ef.counts().to_vec();
                sorted.sort_unstable();
                let margin = sorted[19] - sorted[18];
                let same_pred = ef.prediction() == eq.prediction();
                runs[mi] += 1;
                agree[mi] += u32::from(same_pred);
                if margin >= 3 {
                    confident[mi] += 1;
                    agree_conf[mi] += u32::from(same_pred);
                }
            }
        }
    }
    let rate = spike_match as f64 / spike_total as f64;
    std::println!(
        "fixed vs f32 (det, sto): agreement {agree:?}/{runs:?}; with f32 margin >= 3 spikes {agree_conf:?}/{confident:?}; \
         hidden spike agreement {rate:.4}"
    );
    for mi in 0..2 {
        // Measured (gain 4.5, 40 windows): 34/40 and 36/40 overall; 29/29 and 24/25 with margin ≥ 3.
        assert!(
            agree[mi] * 10 >= runs[mi] * 8,
            "agreement {agree:?}/{runs:?}"
        );
        assert!(
            confident[mi] >= 10 && agree_conf[mi] * 10 >= confident[mi] * 9,
            "{agree_conf:?}/{confident:?}"
        );
    }
    assert!(rate > 0.99, "hidden spike agreement {rate}");
}

/// State RAM of the benchmark engine (156→128→128→≤36), weights excluded (they stay in flash).
#[test]
fn state_ram_budget() {
    let f = core::mem::size_of::<Bench<f32>>();
    let q = core::mem::size_of::<Bench<I16F16>>();
    std::println!(
        "Engine<_, 2, 128, 36> size: f32 {f} B, fixed {q} B; Model {} B",
        core::mem::size_of::<Model<'_>>()
    );
    assert!(f <= 2048 && q <= 2048, "{f} {q}");
}

/// The in-place path (`unloaded` + `load`, `step_iter` over bytes) is the same engine as `new` + `step`;
/// a failed `load` leaves the engine as it was; an unloaded engine rejects every input.
#[test]
fn in_place_load_and_iterator_steps_equal_new_and_step() {
    let m = OwnedModel::random(5, &[70, 20, 10], &[6, 3], 3.0, true);
    let bytes = m.encode(Numeric::F32);
    let model = Model::decode(&bytes).unwrap();
    let window = random_window(9, 70, 25, 0.3);
    let mut a = Engine::<f32, 2, 32, 8>::new(&model, 1, Mode::Stochastic, 4).unwrap();
    let mut b: Engine<'_, f32, 2, 32, 8> = Engine::unloaded();
    assert_eq!(b.step(&[0]), Err(StepError::InputOutOfRange { index: 0 }));
    assert!(b.step(&[]).is_ok() && b.counts().is_empty());
    b.load(&model, 1, Mode::Stochastic, 4).unwrap();
    assert_eq!(
        b.load(&model, 2, Mode::Deterministic, 9),
        Err(EngineError::NoSuchHead)
    );
    assert_eq!(
        (b.head(), b.mode(), b.n_classes()),
        (1, Mode::Stochastic, 3)
    );
    for active in &window {
        let bytes: Vec<u8> = active.iter().map(|&j| j as u8).collect();
        a.step(active).unwrap();
        b.step_iter(bytes.iter().map(|&c| usize::from(c))).unwrap();
        assert_eq!(a.layer(0).unwrap().spikes(), b.layer(0).unwrap().spikes());
    }
    assert_eq!(a.counts(), b.counts());
    assert_eq!(a.rng(), b.rng());
    assert_eq!(
        b.step_iter([3usize, 2].into_iter()),
        Err(StepError::NotAscending)
    );
    assert_eq!(b.timestep(), 25);
}

/// `bytes` copied to `offset` bytes past a 4-aligned address (a `u32` buffer viewed as bytes).
fn place<'s>(bytes: &[u8], offset: usize, store: &'s mut Vec<u32>) -> &'s [u8] {
    *store = std::vec![0u32; (bytes.len() + offset).div_ceil(4)];
    let all: &mut [u8] = bytemuck::cast_slice_mut(store.as_mut_slice());
    all[offset..offset + bytes.len()].copy_from_slice(bytes);
    &all[offset..offset + bytes.len()]
}

/// Every potential (bits), spike list and the random stream over a window, both modes.
fn full_trace(model: &Model<'_>, window: &[Vec<u16>]) -> Vec<Vec<u32>> {
    let mut out = Vec::new();
    for mode in [Mode::Stochastic, Mode::Deterministic] {
        let mut e = Engine::<f32, 2, 32, 8>::new(model, 1, mode, 99).unwrap();
        for active in window {
            e.step(active).unwrap();
            let mut row: Vec<u32> = Vec::new();
            for l in 0..2 {
                let s = e.layer(l).unwrap();
                row.extend(s.potentials().iter().map(|x| x.to_bits()));
                row.extend(s.spikes().iter().map(|&x| u32::from(x)));
            }
            row.extend(e.head_state().potentials().iter().map(|x| x.to_bits()));
            row.extend(e.counts().iter().map(|&c| u32::from(c)));
            out.push(row);
        }
        out.push(std::vec![e.rng().clone().next_u32()]);
    }
    out
}

/// Format versions 1 and 2 and the two f32 array paths (aligned words, bytes at any alignment) run the
/// same network: bit-identical potentials, spikes and random streams, equal to the contract.
#[test]
fn word_and_byte_paths_and_format_versions_agree() {
    use crate::model::encode::{encode_version, encoded_len_version};
    for vcl in [false, true] {
        let m = OwnedModel::random(11, &[40, 24, 16], &[5, 3], 3.0, vcl);
        let window = random_window(5, 40, 30, 0.2);
        #[cfg(not(feature = "fast-math"))]
        let contract = contract_forward(&m, 1, &window, 99);
        let mut want: Option<Vec<Vec<u32>>> = None;
        for (version, offset) in [
            (2u16, 0usize),
            (2, 1),
            (2, 2),
            (2, 3),
            (2, 4),
            (1, 0),
            (1, 1),
        ] {
            let bytes = m.with_parts(|p| {
                let mut b = std::vec![0u8; encoded_len_version(p, Numeric::F32, version)];
                encode_version(p, Numeric::F32, version, &mut b).unwrap();
                b
            });
            let mut store = Vec::new();
            let placed = place(&bytes, offset, &mut store);
            let model = Model::decode(placed).unwrap();
            if version == 2 {
                for l in model.layers().iter().chain(model.heads()) {
                    // Words only where they are the file's little-endian values.
                    let aligned = offset.is_multiple_of(4) && cfg!(target_endian = "little");
                    assert_eq!(l.mu_words().is_some(), aligned, "v2 at +{offset}");
                    // Without variances there is nothing to align (`Some(None)`).
                    assert_eq!(l.var_words().is_some(), aligned || !vcl, "v2 at +{offset}");
                    assert_eq!(l.var_words().is_some_and(|v| v.is_some()), aligned && vcl);
                }
            }
            let trace = full_trace(&model, &window);
            // The stochastic potentials are the contract's.
            #[cfg(not(feature = "fast-math"))]
            for (t, step) in contract.iter().enumerate() {
                let u: Vec<u32> = step[0].iter().map(|x| x.to_bits()).collect();
                assert_eq!(trace[t][..u.len()], u[..], "v{version} +{offset} t={t}");
            }
            match &want {
                None => want = Some(trace),
                Some(w) => assert_eq!(&trace, w, "v{version} at +{offset}"),
            }
        }
    }
}

/// The engine zeroes a spiking neuron's potential instead of passing the spike to the membrane
/// (`kernels::zero_spiked`): `membrane(0, false, τ, I)` must be `membrane(u, true, τ, I)` bit for bit for
/// every valid τ (finite, ≥ 0, including −0) and every current a sum from +0 can give (never −0).
#[test]
fn zeroed_potential_is_the_reset() {
    use crate::lif;
    let mut rng = Xoshiro128PlusPlus::seed_from_u64(3);
    let mut taus = std::vec![
        0.0f32,
        -0.0,
        0.5,
        1.0,
        3.0,
        f32::MAX,
        f32::MIN_POSITIVE,
        1e-45
    ];
    let mut currents = std::vec![
        0.0f32,
        1e-45,
        -1e-45,
        1.0,
        -2.5,
        f32::MAX,
        f32::MIN,
        f32::INFINITY
    ];
    currents.extend([f32::NEG_INFINITY, f32::NAN]);
    for _ in 0..2000 {
        taus.push(f32::from_bits(rng.next_u32() & 0x7FFF_FFFF).min(f32::MAX));
        currents.push(f32::from_bits(rng.next_u32()));
    }
    for &tau in taus.iter().filter(|t| t.is_finite()) {
        for &i in currents.iter().filter(|c| c.to_bits() != 0x8000_0000) {
            let want = lif::membrane(123.0, true, tau, i);
            let got = lif::membrane(0.0, false, tau, i);
            assert_eq!(got.to_bits(), want.to_bits(), "tau {tau:e} I {i:e}");
        }
    }
    // Q16.16 for every τ of either product route.
    for t in [0i32, 1, 1 << 15, 1 << 16, (1 << 16) + 1, i32::MAX] {
        for c in [0i32, 1, -1, 12_345, i32::MAX, i32::MIN] {
            let (tau, cur) = (I16F16::from_bits(t), I16F16::from_bits(c));
            let want = lif::fixed::membrane(I16F16::from_bits(777_777), true, tau, cur);
            assert_eq!(lif::fixed::membrane(I16F16::ZERO, false, tau, cur), want);
        }
    }
}
