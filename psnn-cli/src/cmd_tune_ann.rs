//! `psnn-cli tune-ann`: a small grid search of the ANN baselines' penalty strengths (EWC λ, SI c,
//! LwF α, VCL initial log-variance) on a validation split carved from the training data — the test
//! split is never touched. Each setting runs the task-incremental protocol (Container → Object →
//! Slip) with reduced epochs and is scored by ACC (mean final accuracy) and BWT (Eq. 9).

use clap::Args;
use psnn_ann::{AnnConfig, AnnLearner};
use psnn_cl::learner::ContinualLearner;
use psnn_cl::method::{Family, MethodId, Strategy};
use psnn_cl::protocol::run_sequence;
use psnn_data::synthetic::{generate, SyntheticConfig};
use psnn_data::Benchmark;
use psnn_train::report::figure::{plot_acc, MethodAcc};
use std::time::Instant;

/// Arguments of `tune-ann`.
#[derive(Args, Debug)]
pub struct TuneAnnArgs {
    /// Methods to tune (comma-separated): ann-naive, ann-ewc, ann-si, ann-lwf, ann-vcl, ann-jt.
    #[arg(long, default_value = "ann-ewc,ann-si,ann-lwf")]
    methods: String,
    /// Values of the method's strength to try (comma-separated; negative values as
    /// `--values=-6,-10`); default: a per-method grid.
    #[arg(long)]
    values: Option<String>,
    /// Epochs per task (reduced from the paper's 50 to keep the search to minutes).
    #[arg(long, default_value_t = 10)]
    epochs: usize,
    /// Seed of the synthetic benchmark.
    #[arg(long, default_value_t = 0)]
    data_seed: u64,
    /// Difficulty of the synthetic generator (1.0 = calibrated).
    #[arg(long, default_value_t = 1.0)]
    difficulty: f32,
    /// Samples per class (default: Table I sizes).
    #[arg(long)]
    per_class: Option<usize>,
    /// Fraction of each task's training split held out for validation.
    #[arg(long, default_value_t = 0.2)]
    val_frac: f64,
    /// Seed of the learners (initialisation, shuffling).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Override settings for every run (`--set lr=3e-3 --set forget_bias=1`).
    #[arg(long = "set")]
    set: Vec<String>,
    /// Only time `N` forward + backward passes of one batch through the paper's trunk (min and
    /// median ms per batch), then exit.
    #[arg(long)]
    bench_batches: Option<usize>,
    /// Print the mean training loss of every epoch.
    #[arg(long)]
    verbose: bool,
    /// Also draw the ACC of every run as a Fig. 3-style PNG to this file.
    #[arg(long)]
    figure: Option<std::path::PathBuf>,
    /// Write the results as JSON to this file (atomically).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

/// The hyper-parameter a method's grid varies, and its default grid.
fn knob(m: Strategy) -> (&'static str, Vec<f32>) {
    match m {
        Strategy::Ewc => ("ewc_lambda", vec![1e2, 1e3, 1e4, 1e5]),
        Strategy::Si => ("si_c", vec![0.1, 1.0, 10.0, 100.0]),
        Strategy::Lwf => ("lwf_alpha", vec![0.3, 1.0, 3.0, 10.0]),
        Strategy::Vcl => ("vcl_logvar_init", vec![-6.0, -8.0, -10.0, -12.0]),
        Strategy::Naive | Strategy::Joint => ("none", vec![0.0]),
    }
}

fn set_knob(cfg: &mut AnnConfig, m: Strategy, v: f32) {
    match m {
        Strategy::Ewc => cfg.ewc_lambda = v,
        Strategy::Si => cfg.si_c = v,
        Strategy::Lwf => cfg.lwf_alpha = v,
        Strategy::Vcl => cfg.vcl_logvar_init = v,
        Strategy::Naive | Strategy::Joint => {}
    }
}

/// Result of one protocol run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// `r[i][j]`: accuracy on task j after learning task i (joint: the final row only).
    pub r: Vec<Vec<f64>>,
    /// Mean final accuracy.
    pub acc: f64,
    /// Backward transfer as the paper's Eq. 9 (divides by T); 0 for joint training.
    pub bwt: f64,
    /// Wall time of training plus evaluation (s).
    pub train_s: f64,
}

/// Run the task-incremental protocol (`protocol::run_sequence`) on `bench` (whose `test` sets
/// are the validation carve-outs here).
pub fn run_protocol(l: &mut dyn ContinualLearner, bench: &Benchmark, verbose: bool) -> RunResult {
    let mut sink = |p: &psnn_cl::learner::Progress| {
        if verbose {
            eprintln!(
                "  task {} epoch {}/{} loss {:.4}",
                p.task, p.epoch, p.epochs, p.loss
            );
        }
    };
    let t0 = Instant::now();
    let m = run_sequence(l, bench, &mut sink);
    let train_s = t0.elapsed().as_secs_f64();
    let r: Vec<Vec<f64>> = m.rows.iter().flatten().cloned().collect();
    RunResult {
        acc: m.acc().unwrap_or(f64::NAN),
        bwt: m.bwt_paper().unwrap_or(0.0),
        r,
        train_s,
    }
}

/// Run the search and print a table (and JSON if asked).
pub fn run(args: &TuneAnnArgs) -> Result<(), String> {
    let methods: Vec<Strategy> = args
        .methods
        .split(',')
        .map(|s| match s.parse::<MethodId>() {
            Ok(m) if m.family() == Family::Ann => Ok(m.strategy()),
            _ => Err(format!("unknown ANN method `{s}`")),
        })
        .collect::<Result<_, _>>()?;
    let values: Option<Vec<f32>> = match &args.values {
        None => None,
        Some(v) => Some(
            v.split(',')
                .map(|x| {
                    x.trim()
                        .parse::<f32>()
                        .map_err(|e| format!("bad value `{x}`: {e}"))
                })
                .collect::<Result<_, _>>()?,
        ),
    };
    if !(0.0..1.0).contains(&args.val_frac) || args.val_frac == 0.0 {
        return Err(format!(
            "--val-frac must be in (0, 1), got {}",
            args.val_frac
        ));
    }
    if let Some(n) = args.bench_batches {
        return bench_batches(n, args.data_seed);
    }
    let full = generate(&SyntheticConfig {
        seed: args.data_seed,
        difficulty: args.difficulty,
        per_class: args.per_class,
        ..SyntheticConfig::default()
    });
    let bench = full.split_validation(args.val_frac, args.seed);
    println!("data: {}", bench.source);
    for t in &bench.tasks {
        println!(
            "  {}: {} train / {} validation",
            t.name,
            t.train.len(),
            t.test.len()
        );
    }
    let mut rows = Vec::new();
    let mut bars = Vec::new();
    println!("method     knob              value     ACC%    BWT   final% per task    just-learnt%     train s  s/epoch");
    for &m in &methods {
        let (name, grid) = knob(m);
        for &v in values.as_ref().unwrap_or(&grid) {
            let mut cfg = AnnConfig {
                epochs: args.epochs,
                ..AnnConfig::default()
            };
            for kv in &args.set {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or_else(|| format!("--set expects key=value, got `{kv}`"))?;
                cfg.set(k.trim(), v.trim())?;
            }
            set_knob(&mut cfg, m, v);
            let mut l = AnnLearner::new(m, &cfg, args.seed);
            let res = run_protocol(&mut l, &bench, args.verbose);
            let epochs_run = if m == Strategy::Joint {
                args.epochs
            } else {
                args.epochs * bench.tasks.len()
            };
            let last = res.r.last().cloned().unwrap_or_default();
            println!(
                "{:<10} {:<16} {:>8}  {:>6.1}  {:>+5.2}   {:<16} {:<16} {:>7.1}  {:>6.2}",
                MethodId::ann(m).name(),
                name,
                v,
                100.0 * res.acc,
                res.bwt,
                last.iter()
                    .map(|a| format!("{:.0}", 100.0 * a))
                    .collect::<Vec<_>>()
                    .join("/"),
                (0..res.r.len())
                    .map(|i| format!("{:.0}", 100.0 * res.r[i][i]))
                    .collect::<Vec<_>>()
                    .join("/"),
                res.train_s,
                res.train_s / epochs_run as f64
            );
            bars.push(MethodAcc {
                method: if name == "none" {
                    MethodId::ann(m).name().to_string()
                } else {
                    format!("{} {v}", MethodId::ann(m).name())
                },
                acc: vec![res.acc],
            });
            rows.push(serde_json::json!({
                "method": MethodId::ann(m).name(), "knob": name, "value": v, "acc": res.acc, "bwt": res.bwt,
                "r": res.r, "train_s": res.train_s, "epochs_per_task": args.epochs,
            }));
        }
    }
    if let Some(path) = &args.figure {
        plot_acc(
            path,
            &format!(
                "ANN baselines, validation ACC ({} epochs/task)",
                args.epochs
            ),
            &bars,
            (160 * bars.len().max(4) as u32, 480),
        )
        .map_err(|e| e.to_string())?;
    }
    if let Some(path) = &args.out {
        let doc = serde_json::json!({
            "data": bench.source.to_string(), "val_frac": args.val_frac, "seed": args.seed,
            "results": rows,
        });
        let tmp = path.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        std::fs::write(&tmp, text).map_err(|e| format!("writing {}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, path).map_err(|e| format!("renaming to {}: {e}", path.display()))?;
    }
    Ok(())
}

/// Time forward + backward of batches of 20 Container samples through the paper's trunk.
fn bench_batches(n: usize, data_seed: u64) -> Result<(), String> {
    use psnn_ann::{TrunkCache, TrunkShape};
    let bench = generate(&SyntheticConfig {
        seed: data_seed,
        ..SyntheticConfig::default()
    });
    let task = &bench.tasks[0];
    let shape = TrunkShape::PAPER;
    let mut rng = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(0);
    let w = shape.init(&mut rng);
    let mut grad = vec![0.0f32; shape.len()];
    let mut cache = TrunkCache::default();
    let d_last = vec![1e-3f32; 20 * shape.n_hid];
    let mut times = Vec::new();
    for k in 0..n.max(1) {
        let xs: Vec<_> = (0..20)
            .map(|i| &task.train[(k * 20 + i) % task.train.len()].spikes)
            .collect();
        let t0 = Instant::now();
        cache.forward(&shape, &w, &xs, 150);
        cache.backward(&shape, &w, &d_last, &mut grad);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let density: f64 =
        task.train.iter().map(|s| s.spikes.density()).sum::<f64>() / task.train.len() as f64;
    println!(
        "trunk forward+backward, batch 20 x 150 steps, input density {:.3}: min {:.1} ms, median {:.1} ms over {} batches",
        density,
        times[0],
        times[times.len() / 2],
        times.len()
    );
    Ok(())
}
