//! `psnn-cli tune`: grid search of PSNN hyper-parameters on a validation carve-out of the training data
//! (the test split is never touched).

use std::path::PathBuf;

use clap::Args;
use psnn_train::registry::MethodConfig;
use psnn_train::runner::{self, ExperimentConfig};
use serde_json::json;

use crate::cmd_common::{methods, parse_seeds, DataArgs, TrainArgs};

/// Arguments of `tune`.
#[derive(Args, Debug)]
pub struct TuneCmd {
    /// Comma-separated methods to tune.
    #[arg(long, default_value = "psnn-vcl")]
    pub methods: String,
    /// Grid: `key=v1,v2;key2=v3,...` over tau, v_th, lambda, base_sigma, init_logvar, prior_var,
    /// kl_scale, curvature, logvar_lr_scale, lr, init_gain, eval_passes, epochs.
    #[arg(long, default_value = "")]
    pub grid: String,
    /// Seeds per configuration.
    #[arg(long, default_value = "1")]
    pub seeds: String,
    /// Fraction of each class's training samples held out for validation.
    #[arg(long, default_value_t = 0.2)]
    pub val_frac: f64,
    /// Write all results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub train: TrainArgs,
}

fn set(c: &mut MethodConfig, key: &str, v: f32) -> Result<(), String> {
    match key {
        "lr" => c.lr = v,
        "epochs" => c.epochs = v as usize,
        _ => c
            .psnn
            .set(key, v)
            .map_err(|_| format!("unknown grid key `{key}`"))?,
    }
    Ok(())
}

fn parse_grid(s: &str) -> Result<Vec<(String, Vec<f32>)>, String> {
    s.split(';')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let (k, vs) = p
                .split_once('=')
                .ok_or(format!("grid entry `{p}` needs key=values"))?;
            let vals = vs
                .split(',')
                .map(|v| {
                    v.trim()
                        .parse::<f32>()
                        .map_err(|_| format!("bad value `{v}` for {k}"))
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok((k.trim().to_string(), vals))
        })
        .collect()
}

/// Run `tune`.
pub fn run(a: &TuneCmd) -> Result<(), String> {
    let bench = a.data.load()?.split_validation(a.val_frac, 1);
    let grid = parse_grid(&a.grid)?;
    let mut points: Vec<Vec<(String, f32)>> = vec![vec![]];
    for (k, vals) in &grid {
        points = points
            .into_iter()
            .flat_map(|p| {
                vals.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push((k.clone(), v));
                    q
                })
            })
            .collect();
    }
    eprintln!("data: {}", bench.source);
    eprintln!(
        "{} configurations × methods {} × seeds {}",
        points.len(),
        a.methods,
        a.seeds
    );
    let mut results = Vec::new();
    for point in &points {
        let mut mc = a.train.method_config();
        for (k, v) in point {
            set(&mut mc, k, *v)?;
        }
        let cfg = ExperimentConfig {
            methods: methods(&a.methods)?,
            seeds: parse_seeds(&a.seeds)?,
            method: mc,
            device: false,
            cache: None,
            parallel: true,
        };
        let t = std::time::Instant::now();
        let report = runner::run(&bench, &cfg, &|_, _, _| {}).map_err(|e| e.to_string())?;
        let label: Vec<String> = point.iter().map(|(k, v)| format!("{k}={v}")).collect();
        for m in &report.methods {
            let acc = m.acc().map(|s| s.mean);
            let bwt = m.bwt().map(|s| s.mean);
            let diag: Vec<String> = m.runs[0]
                .r
                .rows
                .iter()
                .filter_map(|r| r.as_ref())
                .map(|r| format!("{:.2}", r.iter().sum::<f64>() / r.len() as f64))
                .collect();
            let last = m.runs[0]
                .r
                .final_row()
                .map(|r| r.to_vec())
                .unwrap_or_default();
            println!(
                "{:<10} {:<50} val ACC {:6.2} %  BWT {:+.3}  final row {:?}  ({:.0}s)",
                m.method.name(),
                label.join(" "),
                100.0 * acc.unwrap_or(f64::NAN),
                bwt.unwrap_or(f64::NAN),
                last.iter()
                    .map(|x| (x * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>(),
                t.elapsed().as_secs_f64()
            );
            let _ = diag;
            results.push(
                json!({"method": m.method.name(), "config": label, "acc": acc, "bwt": bwt,
                "runs": report.to_json()["methods"][m.method.name()]["runs"].clone()}),
            );
        }
    }
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(
            &json!({"data": bench.source.to_string(), "results": results}),
        )
        .map_err(|e| e.to_string())?;
        psnn_spiking::export::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())?;
    }
    Ok(())
}
