//! `psnn-cli export-firmware`: the assets `firmware/` embeds — a trained model (f32 and its
//! fixed-point quantisation), recorded test windows of every task plus a density sweep, and the
//! host's expected output that the device must reproduce bit for bit.

use std::path::PathBuf;

use clap::Args;
use psnn_core::model::Numeric;
use psnn_spiking::export::{decode_network, encode_network};
use psnn_train::firmware::{density_sweep, encode_vectors, write_assets, ReplayWindow};

use crate::cmd_common::DataArgs;

/// Arguments of `export-firmware`.
#[derive(Args, Debug)]
pub struct ExportFirmwareCmd {
    /// A trained f32 model (`psnn-cli train --out`).
    #[arg(long)]
    pub model: PathBuf,
    /// Output folder (default: firmware/assets).
    #[arg(long, default_value = "firmware/assets")]
    pub out: PathBuf,
    /// Test samples embedded per task.
    #[arg(long, default_value_t = 2)]
    pub per_task: usize,
    /// Input densities of the synthetic cost-sweep windows (fractions of the 156 channels).
    #[arg(long, default_value = "0.02,0.1,0.3")]
    pub densities: String,
    #[command(flatten)]
    pub data: DataArgs,
}

/// Run `export-firmware`.
pub fn run(a: &ExportFirmwareCmd) -> Result<(), String> {
    let bytes = std::fs::read(&a.model).map_err(|e| format!("{}: {e}", a.model.display()))?;
    let net = decode_network(&bytes).map_err(|e| format!("{}: {e}", a.model.display()))?;
    let f32_model = encode_network(&net, Numeric::F32).map_err(|e| e.to_string())?;
    let fixed_model = encode_network(&net, Numeric::Fixed).map_err(|e| e.to_string())?;
    let bench = a.data.load()?;
    let n_heads = net.heads.len();
    if n_heads > bench.tasks.len() {
        return Err(format!(
            "the model has {n_heads} heads but the benchmark only {} tasks",
            bench.tasks.len()
        ));
    }
    let densities: Vec<f64> = a
        .densities
        .split(',')
        .map(|d| {
            d.trim()
                .parse::<f64>()
                .map_err(|_| format!("bad density `{d}`"))
        })
        .collect::<Result<_, _>>()?;
    if densities.iter().any(|d| !(0.0..=1.0).contains(d)) {
        return Err("densities must lie in [0, 1]".into());
    }
    let mut windows = density_sweep(&densities, 156, bench.tasks[0].test[0].spikes.n_steps(), 1);
    for (task, t) in bench.tasks.iter().take(n_heads).enumerate() {
        for (k, s) in t.test.iter().take(a.per_task).enumerate() {
            windows.push(
                ReplayWindow::from_sample(task as u8, s, 100 * task as u32 + k as u32)
                    .map_err(|e| e.to_string())?,
            );
        }
    }
    let vectors = encode_vectors(&windows).map_err(|e| e.to_string())?;
    write_assets(&a.out, &f32_model, &fixed_model, &vectors).map_err(|e| e.to_string())?;
    eprintln!("data: {}", bench.source);
    println!(
        "wrote {}: model-f32.psnn ({} B), model-fixed.psnn ({} B), samples.bin ({} windows, {} B), expected-*.txt",
        a.out.display(),
        f32_model.len(),
        fixed_model.len(),
        windows.len(),
        vectors.len()
    );
    Ok(())
}
