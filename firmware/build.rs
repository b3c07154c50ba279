//! Picks the memory map for the target and embeds the model and samples from `PSNN_FW_ASSETS`
//! (default: `assets/`). Linker arguments live here, not in `.cargo/config.toml`, because a
//! `RUSTFLAGS` variable would silently replace config rustflags and produce an empty ELF.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    let target = env::var("TARGET").unwrap();
    let memory = if target.starts_with("thumbv6m") {
        "memory-microbit.x"
    } else {
        "memory-mps2-an386.x"
    };
    fs::copy(memory, out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed={memory}");
    println!("cargo:rustc-link-arg-bins=--nmagic");
    println!("cargo:rustc-link-arg-bins=-Tlink.x");

    // The M0+ has no FPU: it always runs the fixed-point model; the M4F runs f32 unless `fixed` is on.
    println!("cargo::rustc-check-cfg=cfg(psnn_fixed)");
    let fixed = target.starts_with("thumbv6m") || env::var_os("CARGO_FEATURE_FIXED").is_some();
    if fixed {
        println!("cargo:rustc-cfg=psnn_fixed");
    }

    let assets = env::var("PSNN_FW_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("assets"));
    println!("cargo:rerun-if-env-changed=PSNN_FW_ASSETS");
    let model = if fixed {
        "model-fixed.psnn"
    } else {
        "model-f32.psnn"
    };
    for (name, dest) in [(model, "model.psnn"), ("samples.bin", "samples.bin")] {
        let src = assets.join(name);
        println!("cargo:rerun-if-changed={}", src.display());
        let bytes = fs::read(&src).unwrap_or_else(|e| {
            panic!(
                "firmware asset {}: {e} (regenerate with `psnn-cli export-firmware`)",
                src.display()
            )
        });
        fs::write(out.join(dest), bytes).unwrap();
    }
}
