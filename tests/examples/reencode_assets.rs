//! Re-encode the committed firmware models (`firmware/assets`) in the current format version from the
//! same weights, keeping the recorded windows: the f32 model is decoded and written again, the fixed one
//! quantised again from it (as `psnn-cli export-firmware` does). Checks that both still hold the same
//! model (shapes, scales, every stored value) and rewrites the expected output, which must not change:
//! `cargo run -p psnn-tests --example reencode_assets && git diff --stat firmware/assets`.
//!
//! `-- --spread-log-var CENTER --out DIR` instead writes a variant into DIR (for
//! `python3 firmware/footprint.py DIR`): the same weights, with every variance replaced by `e^x`, `x`
//! uniform in `[CENTER − 2, CENTER + 2]` (seeded, reproducible) — a posterior whose variances are spread
//! per weight over 4 nats, as a PSNN-VCL model's are.
use psnn_core::model::{encode, encoded_len, Model, Numeric};
use psnn_core::rng::{Rng, SeedableRng, Xoshiro128PlusPlus};
use psnn_core::{LayerParts, ModelParts};
use psnn_spiking::export::{decode_network, encode_network};
use psnn_train::firmware::write_assets;
use std::path::{Path, PathBuf};

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware/assets");
    let read = |name: &str| std::fs::read(dir.join(name)).expect(name);
    let (old_f32, old_fixed, samples) = (
        read("model-f32.psnn"),
        read("model-fixed.psnn"),
        read("samples.bin"),
    );
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    if let Some(center) = arg("--spread-log-var") {
        let center: f32 = center.parse().expect("--spread-log-var CENTER (a number)");
        let out = PathBuf::from(arg("--out").expect("--out DIR"));
        let (f32_model, fixed_model) = spread(&old_f32, center);
        write_assets(&out, &f32_model, &fixed_model, &samples).expect("write assets");
        println!(
            "variant with log σ² in [{}, {}] in {}",
            center - 2.0,
            center + 2.0,
            out.display()
        );
        return;
    }
    let net = decode_network(&old_f32).expect("f32 model");
    let f32_model = encode_network(&net, Numeric::F32).expect("encode f32");
    let fixed_model = encode_network(&net, Numeric::Fixed).expect("encode fixed");
    for (old, new) in [(&old_f32, &f32_model), (&old_fixed, &fixed_model)] {
        let (a, b) = (Model::decode(old).unwrap(), Model::decode(new).unwrap());
        assert_eq!(a.layers(), b.layers(), "layers differ");
        assert_eq!(a.heads(), b.heads(), "heads differ");
        assert_eq!(a.fixed_params(), b.fixed_params(), "parameters differ");
        println!(
            "{} B (version {}) -> {} B (version {})",
            old.len(),
            u16::from_le_bytes([old[4], old[5]]),
            new.len(),
            u16::from_le_bytes([new[4], new[5]])
        );
    }
    write_assets(&dir, &f32_model, &fixed_model, &samples).expect("write assets");
}

/// The f32 model's weights with spread variances, encoded as f32 and as fixed point.
fn spread(f32_bytes: &[u8], center: f32) -> (Vec<u8>, Vec<u8>) {
    let model = Model::decode(f32_bytes).expect("f32 model");
    let mut rng = Xoshiro128PlusPlus::seed_from_u64(0x5EED);
    let owned: Vec<(usize, usize, Vec<f32>, Vec<f32>)> = model
        .layers()
        .iter()
        .chain(model.heads())
        .map(|l| {
            let n = l.n_in() * l.n_out();
            let mut mu = vec![0.0; n];
            l.copy_mu_f32(&mut mu);
            let var = (0..n)
                .map(|_| {
                    let u = (rng.next_u32() >> 8) as f32 / 16_777_216.0;
                    (center - 2.0 + 4.0 * u).exp()
                })
                .collect();
            (l.n_in(), l.n_out(), mu, var)
        })
        .collect();
    let parts: Vec<LayerParts<'_>> = owned
        .iter()
        .map(|(n_in, n_out, mu, var)| LayerParts {
            n_in: *n_in,
            n_out: *n_out,
            mu,
            var: Some(var),
        })
        .collect();
    let (layers, heads) = parts.split_at(model.layers().len());
    let whole = ModelParts {
        params: model.params(),
        layers,
        heads,
    };
    let enc = |numeric| {
        let mut out = vec![0; encoded_len(&whole, numeric)];
        encode(&whole, numeric, &mut out).expect("encode");
        out
    };
    (enc(Numeric::F32), enc(Numeric::Fixed))
}
