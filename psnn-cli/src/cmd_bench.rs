//! `psnn-cli bench`: training speed of one method on the full protocol (s/epoch per task, total time,
//! peak memory), or of the ANN trunk's forward + backward pass alone (`--trunk-batches`).

use std::time::Instant;

use clap::Args;
use psnn_ann::{TrunkCache, TrunkShape};
use psnn_cl::method::MethodId;
use psnn_data::Benchmark;
use psnn_train::registry;

use crate::cmd_common::{DataArgs, SeedArg, TrainArgs};
use crate::values::{count, method};

/// Arguments of `bench`.
#[derive(Args, Debug)]
pub struct BenchCmd {
    /// Method to time (any of `eval`'s).
    #[arg(long, default_value = "psnn-vcl", value_name = "METHOD", value_parser = method)]
    pub method: MethodId,
    #[command(flatten)]
    pub seed: SeedArg,
    /// Only time `N` forward + backward passes of one batch of 20 Container samples through the
    /// ANN's paper trunk (min and median ms per batch), then exit.
    #[arg(long, value_name = "N", value_parser = count(1, 1_000_000))]
    pub trunk_batches: Option<usize>,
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
    if let Some(n) = a.trunk_batches {
        return trunk_batches(n, &bench);
    }
    let cfg = a.train.method_config();
    let mut l = registry::build(a.method, &cfg, a.seed.seed);
    // The pool the training runs on (`--threads`, else `RAYON_NUM_THREADS`, else one per core).
    let threads = rayon::current_num_threads();
    println!("data: {}", bench.source);
    println!(
        "method {} seed {} epochs {} batch {} threads {threads}",
        a.method, a.seed.seed, cfg.epochs, cfg.batch_size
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

/// Time forward + backward of batches of 20 samples of the first task through the paper's trunk.
fn trunk_batches(n: usize, bench: &Benchmark) -> Result<(), String> {
    let task = &bench.tasks[0];
    if task.train.is_empty() {
        return Err(format!("task {} has no training samples", task.name));
    }
    let shape = TrunkShape::PAPER;
    let mut rng = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(0);
    let w = shape.init(&mut rng);
    let mut grad = vec![0.0f32; shape.len()];
    let mut cache = TrunkCache::default();
    let d_last = vec![1e-3f32; 20 * shape.n_hid];
    let mut times = Vec::new();
    for k in 0..n {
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
