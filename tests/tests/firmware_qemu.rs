//! The firmware under QEMU is bit-identical to host psnn-core: same model bytes, same windows, same
//! seeds → the same spike counts and predictions, for f32 on the Cortex-M4F and fixed point on the
//! M4F and the Cortex-M0. Needs `qemu-system-arm` and the thumb targets (`.ci/run` installs them), so
//! it is `#[ignore]`d in a plain `cargo test` and run by `scripts/test.sh` with `--ignored`.

use psnn_core::model::{encode, encoded_len};
use psnn_core::{LayerParts, ModelParts, NeuronParams, Numeric};
use psnn_train::firmware::{
    density_sweep, encode_vectors, host_replay, write_assets, ReplayWindow,
};
use std::path::{Path, PathBuf};
use std::process::Command;

fn lcg(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 40) as f32) / (1u64 << 24) as f32
}

/// A 156→128→128→{20,36,2} VCL model with random weights strong enough to make every layer spike.
fn random_model(numeric: Numeric) -> Vec<u8> {
    let mut s = 7u64;
    let mut layer = |n_in: usize, n_out: usize, gain: f32| {
        let a = gain / (n_in as f32).sqrt();
        let mu: Vec<f32> = (0..n_in * n_out)
            .map(|_| (2.0 * lcg(&mut s) - 0.8) * a)
            .collect();
        let var: Vec<f32> = (0..n_in * n_out)
            .map(|_| (-4.0 - 8.0 * lcg(&mut s)).exp())
            .collect();
        (n_in, n_out, mu, var)
    };
    let owned = [
        layer(156, 128, 3.0),
        layer(128, 128, 3.0),
        layer(128, 20, 3.0),
        layer(128, 36, 3.0),
        layer(128, 2, 3.0),
    ];
    let parts: Vec<LayerParts<'_>> = owned
        .iter()
        .map(|(n_in, n_out, mu, var)| LayerParts {
            n_in: *n_in,
            n_out: *n_out,
            mu,
            var: Some(var),
        })
        .collect();
    let model = ModelParts {
        params: NeuronParams {
            tau: 0.5,
            v_th: 1.0,
            lambda: 0.2,
            base_sigma: 0.25,
            sigma_floor: 0.01,
        },
        layers: &parts[..2],
        heads: &parts[2..],
    };
    let mut out = vec![0; encoded_len(&model, numeric)];
    let n = encode(&model, numeric, &mut out).expect("encode");
    out.truncate(n);
    out
}

fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware")
}

fn run_firmware(assets: &Path, target: &str, fixed: bool) -> Vec<String> {
    let mut build = Command::new("cargo");
    build
        .current_dir(firmware_dir())
        .args(["build", "--release", "--target", target]);
    if fixed {
        build.args(["--features", "fixed"]);
    }
    // A host RUSTFLAGS would replace the firmware's own flags; the firmware must build without it.
    build.env("PSNN_FW_ASSETS", assets).env_remove("RUSTFLAGS");
    let status = build.status().expect("cargo build of the firmware");
    assert!(status.success(), "firmware build for {target} failed");
    let elf = firmware_dir().join(format!("target/{target}/release/psnn-firmware"));
    let machine = if target.starts_with("thumbv6m") {
        ["microbit", "cortex-m0"]
    } else {
        ["mps2-an386", "cortex-m4"]
    };
    let out = Command::new("timeout")
        .args([
            "300",
            "qemu-system-arm",
            "-machine",
            machine[0],
            "-cpu",
            machine[1],
            "-nographic",
            "-monitor",
            "none",
        ])
        .args(["-semihosting-config", "enable=on,target=native", "-kernel"])
        .arg(&elf)
        .output()
        .expect("qemu-system-arm (install it: .ci/run does)");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "firmware on {target} exited with {:?}:\n{text}",
        out.status
    );
    text.lines().map(str::to_owned).collect()
}

fn windows() -> Vec<u8> {
    // Two density-sweep windows per head plus dense and silent extremes.
    let mut w = density_sweep(&[0.02, 0.1, 0.3], 156, 150, 11);
    for (task, base) in [(1u8, 0usize), (2, 1)] {
        let mut x = w[base].clone();
        x.task = task;
        x.seed = 77 + u32::from(task);
        w.push(x);
    }
    w.push(ReplayWindow {
        task: 0,
        label: 0,
        seed: 5,
        steps: vec![Vec::new(); 20],
    });
    w.push(ReplayWindow {
        task: 1,
        label: 0,
        seed: 6,
        steps: vec![(0u8..156).collect(); 10],
    });
    encode_vectors(&w).expect("vectors")
}

#[test]
#[ignore = "needs qemu-system-arm and the thumb targets; run by scripts/test.sh"]
fn firmware_matches_host_bit_for_bit() {
    // PSNN_FW_KEEP_ASSETS=DIR keeps the generated assets (e.g. for `firmware/footprint.py DIR`).
    let keep = std::env::var_os("PSNN_FW_KEEP_ASSETS").map(PathBuf::from);
    let dir = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("psnn-fw-test-{}", std::process::id()))
    });
    let f32_model = random_model(Numeric::F32);
    let fixed_model = random_model(Numeric::Fixed);
    let vectors = windows();
    write_assets(&dir, &f32_model, &fixed_model, &vectors).expect("assets");

    for (target, fixed, model) in [
        ("thumbv7em-none-eabihf", false, &f32_model),
        ("thumbv7em-none-eabihf", true, &fixed_model),
        ("thumbv6m-none-eabi", true, &fixed_model),
    ] {
        let expected = host_replay(model, &vectors).expect("host replay");
        // Every layer must actually spike, or the comparison proves little.
        assert!(
            expected.iter().any(|l| !l.contains(" h 0 0 ")),
            "model too quiet: {expected:?}"
        );
        let got: Vec<String> = run_firmware(&dir, target, fixed)
            .into_iter()
            .filter(|l| l.starts_with("W "))
            .collect();
        assert_eq!(
            got, expected,
            "{target} (fixed: {fixed}) differs from host psnn-core"
        );
    }
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
