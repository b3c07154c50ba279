//! The fixed-point engine against its rule written out densely: every potential (bits), every spike and
//! the random stream, on both current-sum paths (packed words, bytes) and both firing rules.

use super::*;
use crate::lif::fixed as q;
use crate::model::{LayerView, Numeric};
use crate::rng::{Rng, Xoshiro128PlusPlus};
use crate::testutil::{random_window, OwnedModel};
use fixed::types::{I16F16, U8F24};
use std::vec::Vec;

/// One layer of the fixed rule, per neuron in index order: code sum, σ² sum, membrane, firing rule.
fn dense_layer(
    model: &Model<'_>,
    layer: &LayerView<'_>,
    input: &[usize],
    u: &mut [I16F16],
    o: &mut [bool],
    mode: Mode,
    rng: &mut Xoshiro128PlusPlus,
) {
    let p = model.fixed_params();
    let sq = q::SigmaSquares::new(p.base_sigma, p.sigma_floor);
    let n_out = layer.n_out();
    for i in 0..n_out {
        let mut cs = 0i32;
        let mut vs = 0u32;
        for &j in input {
            cs += i32::from(layer.code_at(j * n_out + i));
            vs = vs.saturating_add(layer.var_q(j * n_out + i).to_bits());
        }
        u[i] = q::membrane(u[i], o[i], p.tau, q::current_from_codes(cs, layer.shift()));
        o[i] = match mode {
            Mode::Deterministic => q::deterministic_spike(u[i], p.v_th),
            Mode::Stochastic => {
                let inv = q::escape_inv_sigma(sq, U8F24::from_bits(vs));
                q::bernoulli_spike(q::firing_probability(u[i], p.v_th, inv), rng.next_u32())
            }
        };
    }
}

/// `bytes` copied to `offset` bytes past a 4-aligned address.
fn place<'s>(bytes: &[u8], offset: usize, store: &'s mut Vec<u32>) -> &'s [u8] {
    *store = std::vec![0u32; (bytes.len() + offset).div_ceil(4)];
    let all: &mut [u8] = bytemuck::cast_slice_mut(store.as_mut_slice());
    all[offset..offset + bytes.len()].copy_from_slice(bytes);
    &all[offset..offset + bytes.len()]
}

fn check(m: &OwnedModel, offset: usize, window: &[Vec<u16>], head: usize) -> usize {
    let bytes = m.encode(Numeric::Fixed);
    let mut store = Vec::new();
    let model = Model::decode(place(&bytes, offset, &mut store)).unwrap();
    let layers: Vec<&LayerView<'_>> = model
        .layers()
        .iter()
        .chain(core::iter::once(&model.heads()[head]))
        .collect();
    let mut spikes = 0;
    for mode in [Mode::Stochastic, Mode::Deterministic] {
        let mut e = Engine::<I16F16, 2, 160, 40>::new(&model, head, mode, 21).unwrap();
        let mut rng = Xoshiro128PlusPlus::seed_from_u64(21);
        let mut u: Vec<Vec<I16F16>> = layers
            .iter()
            .map(|l| std::vec![I16F16::ZERO; l.n_out()])
            .collect();
        let mut o: Vec<Vec<bool>> = layers.iter().map(|l| std::vec![false; l.n_out()]).collect();
        for (t, active) in window.iter().enumerate() {
            e.step(active).unwrap();
            let mut input: Vec<usize> = active.iter().map(|&j| usize::from(j)).collect();
            for (l, layer) in layers.iter().enumerate() {
                dense_layer(&model, layer, &input, &mut u[l], &mut o[l], mode, &mut rng);
                input = (0..layer.n_out()).filter(|&i| o[l][i]).collect();
                let state = if l < 2 {
                    e.layer(l).unwrap().potentials()
                } else {
                    e.head_state().potentials()
                };
                assert_eq!(state, &u[l][..], "{mode:?} t={t} layer {l} offset {offset}");
                spikes += input.len();
            }
        }
        assert_eq!(e.rng(), &rng, "{mode:?}: random stream");
    }
    spikes
}

/// Widths that take the packed path (multiples of 4, up to more than one stack chunk of lane sums:
/// 136 neurons) and the byte path (odd and even non-multiples of 4, weight shifts above 16, more than
/// 256 active rows), VCL and point-estimate layers, the file at every offset mod 4 (packed words only
/// when aligned), and windows from silent to dense (up to every input active; active-row counts with
/// every remainder mod 4).
#[test]
fn fixed_engine_equals_the_dense_rule() {
    let mut spikes = 0;
    for (seed, dims, heads, gain, vcl) in [
        (31u64, &[40usize, 60, 28][..], &[20usize, 7][..], 4.0, true),
        (32, &[33, 64, 36], &[2, 12], 4.0, false),
        (33, &[300, 24, 13], &[5], 3.0, true),
        (34, &[16, 4, 8], &[4], 5.0, true),
        (36, &[200, 136, 24], &[12], 3.0, true),
        // Weight shifts above 16 (tiny weights): the byte path.
        (35, &[40, 12, 8], &[4], 0.002, true),
    ] {
        let m = OwnedModel::random(seed, dims, heads, gain, vcl);
        for (w, density) in [(0u64, 0.05f32), (1, 0.3), (2, 1.0)] {
            let window = random_window(seed * 10 + w, dims[0], 25, density);
            for offset in [0, 1, 2, 3] {
                for head in 0..heads.len() {
                    spikes += check(&m, offset, &window, head);
                }
            }
        }
    }
    assert!(spikes > 10_000, "the networks must spike ({spikes})");
}
