//! Re-encode the committed firmware models (`firmware/assets`) in the current format version from the
//! same weights, keeping the recorded windows: the f32 model is decoded and written again, the fixed one
//! quantised again from it (as `psnn-cli export-firmware` does). Checks that both still hold the same
//! model (shapes, scales, every stored value) and rewrites the expected output, which must not change:
//! `cargo run -p psnn-tests --example reencode_assets && git diff --stat firmware/assets`.
use psnn_core::model::{Model, Numeric};
use psnn_spiking::export::{decode_network, encode_network};
use psnn_train::firmware::write_assets;
use std::path::Path;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware/assets");
    let read = |name: &str| std::fs::read(dir.join(name)).expect(name);
    let (old_f32, old_fixed, samples) = (
        read("model-f32.psnn"),
        read("model-fixed.psnn"),
        read("samples.bin"),
    );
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
