//! `psnn-cli eval`: methods × seeds on the benchmark, evaluated through psnn-core; table and JSON.

use std::path::PathBuf;

use clap::Args;
use psnn_train::experiment::{self, ExperimentConfig};
use psnn_train::methods;

use crate::cmd_common::{parse_seeds, progress_bar, progress_message, DataArgs, TrainArgs};

/// Arguments of `eval`.
#[derive(Args, Debug)]
pub struct EvalCmd {
    /// Comma-separated methods.
    #[arg(long, default_value = "psnn-naive,psnn-vcl,psnn-jt")]
    pub methods: String,
    /// Seeds: `1,2,3` or `0..10`.
    #[arg(long, default_value = "1")]
    pub seeds: String,
    /// Write the results as JSON here (atomically).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Evaluate with the trainer's forward pass instead of psnn-core (no fixed-point figures).
    #[arg(long)]
    pub trainer_eval: bool,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub train: TrainArgs,
}

/// Run `eval`.
pub fn run(a: &EvalCmd) -> Result<(), String> {
    let bench = a.data.load()?;
    let cfg = ExperimentConfig {
        methods: a.methods.split(',').map(|s| s.trim().to_string()).collect(),
        seeds: parse_seeds(&a.seeds)?,
        method: a.train.method_config(),
        device: !a.trainer_eval,
    };
    let mc = &cfg.method;
    let mut total = 0u64;
    for m in &cfg.methods {
        let l = methods::build(m, mc, 0).map_err(|e| e.to_string())?;
        let per = if l.is_joint() { 1 } else { bench.tasks.len() };
        total += (per * mc.epochs * cfg.seeds.len()) as u64;
    }
    eprintln!("data: {}", bench.source);
    let pb = progress_bar(total);
    let report = experiment::run(&bench, &cfg, &mut |m, s, p| {
        pb.inc(1);
        pb.set_message(progress_message(m, s, p));
    })
    .map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    print!("{}", report.table());
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(&report.to_json()).map_err(|e| e.to_string())?;
        psnn_train::export::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
