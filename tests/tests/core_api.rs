//! psnn-core's public API used from another crate, as the trainer and firmware use it:
//! export with `encode`, decode, resume the f32 weights, run both numeric paths.
use psnn_core::mc::mc_vote;
use psnn_core::model::{encode, encoded_len, LayerParts, ModelParts, Numeric};
use psnn_core::{Engine, Mode, Model, NeuronParams, I16F16};

fn parts_bytes(numeric: Numeric) -> (Vec<f32>, Vec<u8>) {
    // 4 inputs -> 3 hidden -> head of 2; weights are multiples of 1/16 (presynaptic-major).
    let w1: Vec<f32> = (0..12).map(|k| k as f32 / 16.0 - 0.25).collect();
    let w2: Vec<f32> = (0..6).map(|k| 0.875 - k as f32 / 8.0).collect();
    let var = vec![1e-4f32; 12];
    let layers = [LayerParts {
        n_in: 4,
        n_out: 3,
        mu: &w1,
        var: Some(&var),
    }];
    let heads = [LayerParts {
        n_in: 3,
        n_out: 2,
        mu: &w2,
        var: None,
    }];
    let params = NeuronParams {
        tau: 0.5,
        v_th: 1.0,
        lambda: 0.2,
        base_sigma: 0.25,
        sigma_floor: 0.01,
    };
    let parts = ModelParts {
        params,
        layers: &layers,
        heads: &heads,
    };
    let mut buf = vec![0u8; encoded_len(&parts, numeric)];
    let n = encode(&parts, numeric, &mut buf).unwrap();
    assert_eq!(n, buf.len());
    (w1, buf)
}

#[test]
fn export_decode_resume_and_run() {
    let (w1, f) = parts_bytes(Numeric::F32);
    let model = Model::decode(&f).unwrap();
    let mut resumed = vec![0.0; 12];
    model.layers()[0].copy_mu_f32(&mut resumed);
    assert_eq!(resumed, w1);
    let window: Vec<&[u16]> = vec![&[0, 1, 2, 3], &[3], &[1, 2], &[0, 1, 2, 3]];
    let mut e = Engine::<f32, 1, 4, 2>::new(&model, 0, Mode::Deterministic, 0).unwrap();
    let pf = e.classify(window.as_slice(), 0).unwrap();
    let counts_f = e.counts().to_vec();

    let (_, q) = parts_bytes(Numeric::Fixed);
    let qmodel = Model::decode(&q).unwrap();
    let mut eq = Engine::<I16F16, 1, 4, 2>::new(&qmodel, 0, Mode::Deterministic, 0).unwrap();
    // These weights are multiples of 1/16: 8-bit codes represent them exactly, so the paths agree exactly.
    assert_eq!(eq.classify(window.as_slice(), 0).unwrap(), pf);
    assert_eq!(eq.counts(), counts_f.as_slice());
    let mut probs = [I16F16::ZERO; 2];
    eq.probabilities(&mut probs);
    let total: f64 = probs.iter().map(|p| p.to_num::<f64>()).sum();
    assert!((total - 1.0).abs() < 1e-3);

    e.set_mode(Mode::Stochastic);
    let v = mc_vote(&mut e, window.as_slice(), 10, 5).unwrap();
    assert_eq!(v.votes().iter().sum::<u16>(), 10);
}
