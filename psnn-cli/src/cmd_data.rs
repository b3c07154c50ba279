//! `gen-data` and `data-stats`: write the synthetic benchmark in the published NeuTouch layout, and
//! print activity statistics (and, optionally, the calibration probes) of any benchmark.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use psnn_data::neutouch::{load_benchmark, write_benchmark, NeuTouchConfig};
use psnn_data::stats::{task_stats, ONSET_THRESHOLD};
use psnn_data::synthetic::{generate, SyntheticConfig};
use psnn_data::Benchmark;
use psnn_train::metrics::AccuracyMatrix;
use psnn_train::probe::mlp::{MlpProbe, MlpProbeConfig};
use psnn_train::probe::{calibrate, features, ProbeConfig, ProbeFeatures};
use psnn_train::protocol::run_sequence;

/// Options of the built-in synthetic benchmark.
#[derive(Args, Debug)]
pub struct SyntheticArgs {
    /// Generator seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Jitter/noise scale (1.0 = calibrated default).
    #[arg(long, default_value_t = 1.0)]
    pub difficulty: f32,
    /// Timesteps per sample.
    #[arg(long, default_value_t = 150)]
    pub steps: usize,
    /// Samples per class for every task (default: Table I, 40 / 25 / 50).
    #[arg(long)]
    pub per_class: Option<usize>,
}

impl SyntheticArgs {
    fn config(&self) -> SyntheticConfig {
        SyntheticConfig {
            seed: self.seed,
            difficulty: self.difficulty,
            n_steps: self.steps,
            per_class: self.per_class,
        }
    }
}

/// `psnn-cli gen-data`.
#[derive(Args, Debug)]
pub struct GenDataArgs {
    /// Output benchmark folder (one dataset folder per task is created inside).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub synthetic: SyntheticArgs,
}

/// `psnn-cli data-stats`.
#[derive(Args, Debug)]
pub struct DataStatsArgs {
    /// Benchmark folder in the published layout (default: the built-in synthetic benchmark).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Dataset folder of a task, e.g. `--folder slip=slip_v2` (repeatable).
    #[arg(long, value_name = "TASK=DIR")]
    pub folder: Vec<String>,
    /// Split fold k of the split files.
    #[arg(long, default_value_t = 1)]
    pub split: u32,
    /// Timesteps kept from each recording.
    #[arg(long, default_value_t = 150)]
    pub crop: usize,
    #[command(flatten)]
    pub synthetic: SyntheticArgs,
    /// Also run the linear calibration probes (on a validation split of each training set).
    #[arg(long)]
    pub probe: bool,
    /// Also train a shared-trunk MLP probe sequentially and jointly (validation splits) and print
    /// the accuracy matrix and forgetting: a cheap check that the task sequence causes forgetting.
    #[arg(long)]
    pub mlp: bool,
    /// Print the statistics as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Run `gen-data`.
pub fn gen_data(args: &GenDataArgs) -> Result<(), String> {
    let t0 = Instant::now();
    let bench = generate(&args.synthetic.config());
    let gen_time = t0.elapsed();
    write_benchmark(&bench, &args.out, 1).map_err(|e| e.to_string())?;
    println!("{}", bench.source);
    for t in &bench.tasks {
        println!(
            "  {}/: {} classes, {} train + {} test samples ({{idx}}_tact.npy uint8 [78, 2, {}], split files fold 1)",
            t.name,
            t.n_classes,
            t.train.len(),
            t.test.len(),
            args.synthetic.steps
        );
    }
    println!(
        "generated in {:.0} ms, written to {} in {:.0} ms",
        gen_time.as_secs_f64() * 1e3,
        args.out.display(),
        (t0.elapsed() - gen_time).as_secs_f64() * 1e3
    );
    Ok(())
}

fn load(args: &DataStatsArgs) -> Result<(Benchmark, Option<f64>), String> {
    match &args.data {
        None => {
            let t0 = Instant::now();
            let b = generate(&args.synthetic.config());
            Ok((b, Some(t0.elapsed().as_secs_f64())))
        }
        Some(dir) => {
            let mut cfg = NeuTouchConfig::new(dir);
            cfg.split = args.split;
            cfg.crop = args.crop;
            for f in &args.folder {
                let (task, folder) = f
                    .split_once('=')
                    .ok_or_else(|| format!("--folder expects TASK=DIR, got {f:?}"))?;
                if !cfg.tasks.iter().any(|t| t.name == task) {
                    return Err(format!(
                        "--folder: unknown task {task:?} (containers, objects, slip)"
                    ));
                }
                cfg = cfg.with_folder(task, folder);
            }
            Ok((load_benchmark(&cfg).map_err(|e| e.to_string())?, None))
        }
    }
}

/// Run `data-stats`.
pub fn data_stats(args: &DataStatsArgs) -> Result<(), String> {
    let (bench, gen_secs) = load(args)?;
    let stats: Vec<_> = bench.tasks.iter().map(task_stats).collect();
    let probes = if args.probe {
        let counts = calibrate(&bench, 0.2, 1, &ProbeConfig::default());
        let aligned = calibrate(
            &bench,
            0.2,
            1,
            &ProbeConfig {
                features: ProbeFeatures::OnsetAligned {
                    bands: 20,
                    width: 3,
                },
                ..ProbeConfig::default()
            },
        );
        Some((counts, aligned))
    } else {
        None
    };
    let mlp = if args.mlp {
        Some(mlp_runs(&bench))
    } else {
        None
    };
    if args.json {
        let v = serde_json::json!({
            "source": bench.source.to_string(),
            "generation_seconds": gen_secs,
            "tasks": stats,
            "probe_channel_counts": probes.as_ref().map(|p| &p.0),
            "probe_onset_aligned": probes.as_ref().map(|p| &p.1),
            "mlp_probe": mlp.as_ref().map(|(seq, joint)| serde_json::json!({
                "sequential": seq, "sequential_scores": seq.scores(),
                "joint": joint, "joint_scores": joint.scores(),
            })),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    println!("data: {}", bench.source);
    if let Some(s) = gen_secs {
        println!("generated in {:.0} ms", s * 1e3);
    }
    for s in &stats {
        println!();
        println!(
            "{} — {} samples × {} steps × 156 channels",
            s.name, s.n_samples, s.n_steps
        );
        println!("  density                 {:.2} %", 100.0 * s.density);
        let bands: Vec<String> = (0..s.n_steps)
            .step_by(30)
            .map(|a| {
                format!(
                    "{}–{}: {:.1}",
                    a,
                    (a + 30).min(s.n_steps),
                    s.band_mean(a, a + 30)
                )
            })
            .collect();
        println!("  active entries per bin  {}", bands.join(" | "));
        println!(
            "  onset (≥ {ONSET_THRESHOLD} active)     mean {:.1}, range {}–{}, {} samples never reach it",
            s.onset_mean, s.onset_min, s.onset_max, s.n_silent
        );
        println!(
            "  burst                   peak {:.1} active/bin (onset-aligned mean), {:.1} bins ≥ 30 in the 40 after onset, {:.1} active/bin 30–45 bins after onset",
            s.burst_peak, s.burst_len, s.post_burst
        );
        println!("  polarity 1 : 0          {:.2}", s.polarity_ratio);
        println!("  taxel spikes p95 / p5   {:.1}×", s.taxel_spread_p95_p5);
        let per_class: Vec<String> = s
            .class_spikes
            .iter()
            .zip(&s.class_onset)
            .enumerate()
            .map(|(c, (n, o))| {
                if o.is_nan() {
                    format!("{c}:{n:.0}@never")
                } else {
                    format!("{c}:{n:.0}@{o:.0}")
                }
            })
            .collect();
        println!("  per class (spikes/sample @ mean onset bin)");
        for chunk in per_class.chunks(10) {
            println!("    {}", chunk.join("  "));
        }
    }
    if let Some((counts, aligned)) = probes {
        println!();
        println!("linear probes (multinomial logistic regression; trained on 80 % of each training split, accuracy on the other 20 %):");
        for ((name, a), (_, b)) in counts.iter().zip(&aligned) {
            println!(
                "  {name:<11} channel counts {:5.1} %   counts + onset-aligned activity {:5.1} %",
                100.0 * a,
                100.0 * b
            );
        }
    }
    if let Some((seq, joint)) = &mlp {
        println!();
        println!("MLP probe (trunk 64 ReLU, one head per task; onset-aligned features; 30 epochs/task, batch 20, Adam 1e-3; validation splits):");
        print_matrix("sequential (naive fine-tuning)", seq);
        print_matrix("joint (multi-task)", joint);
    }
    Ok(())
}

/// Sequential and joint runs of the MLP probe on a validation carve-out of the training splits.
fn mlp_runs(bench: &Benchmark) -> (AccuracyMatrix, AccuracyMatrix) {
    let val = bench.split_validation(0.2, 1);
    let cfg = MlpProbeConfig::default();
    let dim = features(&val.tasks[0].train[0], cfg.features).len();
    let mut seq = MlpProbe::new(cfg, dim);
    let m_seq = run_sequence(&mut seq, &val, &mut |_| {});
    let mut joint = MlpProbe::new(MlpProbeConfig { joint: true, ..cfg }, dim);
    let m_joint = run_sequence(&mut joint, &val, &mut |_| {});
    (m_seq, m_joint)
}

fn print_matrix(title: &str, m: &AccuracyMatrix) {
    println!("  {title}");
    println!(
        "    {:<22}{}",
        "",
        m.tasks
            .iter()
            .map(|t| format!("{t:>12}"))
            .collect::<String>()
    );
    let row = |name: &str, r: &[f64]| {
        println!(
            "    {name:<22}{}",
            r.iter()
                .map(|a| format!("{:>11.1}%", 100.0 * a))
                .collect::<String>()
        )
    };
    row("untrained", &m.untrained);
    for (i, r) in m.rows.iter().enumerate() {
        if let Some(r) = r {
            let name = if m.is_sequential() {
                format!("after {}", m.tasks[i])
            } else {
                "after joint training".into()
            };
            row(&name, r);
        }
    }
    let s = m.scores();
    let pct = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{:.1}", 100.0 * x));
    println!(
        "    ACC {} | BWT (paper, /T) {} | BWT (GEM, /(T-1)) {} | forgetting (Avalanche) {} | forgetting (Chaudhry) {}",
        pct(s.acc),
        pct(s.bwt_paper_div_t),
        pct(s.bwt_gem_div_t_minus_1),
        pct(s.forgetting_avalanche),
        pct(s.forgetting_chaudhry)
    );
}
