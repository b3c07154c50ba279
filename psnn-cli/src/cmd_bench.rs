//! `psnn-cli bench`: training speed of one method on the full protocol (s/epoch per task, total time,
//! peak memory).

use clap::Args;
use psnn_cl::method::MethodId;
use psnn_train::registry;

use crate::cmd_common::{DataArgs, TrainArgs};

/// Arguments of `bench`.
#[derive(Args, Debug)]
pub struct BenchCmd {
    /// Method to time.
    #[arg(long, default_value = "psnn-vcl")]
    pub method: String,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub train: TrainArgs,
}

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Run `bench`.
pub fn run(a: &BenchCmd) -> Result<(), String> {
    let bench = a.data.load()?;
    let cfg = a.train.method_config();
    let method: MethodId = a.method.parse().map_err(|e| format!("{e}"))?;
    let mut l = registry::build(method, &cfg, a.seed);
    let threads = std::env::var("RAYON_NUM_THREADS").ok().unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .to_string()
    });
    println!("data: {}", bench.source);
    println!(
        "method {} seed {} epochs {} batch {} threads {threads}",
        a.method, a.seed, cfg.epochs, cfg.batch_size
    );
    let t0 = std::time::Instant::now();
    if l.is_joint() {
        l.learn_joint(&bench.tasks, &mut |_| {});
        let dt = t0.elapsed().as_secs_f64();
        println!("joint: {dt:.2} s ({:.3} s/epoch)", dt / cfg.epochs as f64);
    } else {
        for (k, t) in bench.tasks.iter().enumerate() {
            let s = std::time::Instant::now();
            l.learn_task(k, t, &mut |_| {});
            let dt = s.elapsed().as_secs_f64();
            println!(
                "task {k} {:<11} {:>4} samples: {dt:7.2} s  ({:.3} s/epoch)",
                t.name,
                t.train.len(),
                dt / cfg.epochs as f64
            );
        }
    }
    println!("total training time {:.2} s", t0.elapsed().as_secs_f64());
    if let Some(k) = peak_rss_kib() {
        println!("peak memory (VmHWM) {:.1} MiB", k as f64 / 1024.0);
    }
    Ok(())
}
