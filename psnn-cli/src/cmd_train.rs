//! `psnn-cli train`: train one PSNN method and write the model file psnn-core loads.

use std::path::PathBuf;

use clap::Args;
use psnn_cl::method::MethodId;
use psnn_cl::protocol::accuracy;
use psnn_core::model::Numeric;
use psnn_spiking::export::{decode_network, encode_network, write_atomic};
use psnn_spiking::PsnnLearner;
use psnn_train::registry::{self, Learner};

use crate::cmd_common::{progress_bar, progress_message, DataArgs, TrainArgs};

/// Arguments of `train`.
#[derive(Args, Debug)]
pub struct TrainCmd {
    /// Method (psnn-naive, psnn-vcl, psnn-jt).
    #[arg(long, default_value = "psnn-vcl")]
    pub method: String,
    /// Run seed (initialisation, shuffling, spikes).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output model file (f32 unless --fixed).
    #[arg(long)]
    pub out: PathBuf,
    /// Write `--out` as the fixed-point (quantised) model instead of f32.
    #[arg(long)]
    pub fixed: bool,
    /// Also write the fixed-point model to this file.
    #[arg(long)]
    pub fixed_out: Option<PathBuf>,
    /// Continue a PSNN-VCL model: its posterior is the prior, the next task is the one after its last head.
    #[arg(long)]
    pub resume_from: Option<PathBuf>,
    /// Number of tasks to learn (default: all remaining).
    #[arg(long)]
    pub tasks: Option<usize>,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub train: TrainArgs,
}

/// Run `train`.
pub fn run(a: &TrainCmd) -> Result<(), String> {
    let bench = a.data.load()?;
    let cfg = a.train.method_config();
    let method: MethodId = a.method.parse().map_err(|e| format!("{e}"))?;
    let (mut learner, start) = match &a.resume_from {
        Some(path) => {
            if method != MethodId::PSNN_VCL {
                return Err("--resume-from continues PSNN-VCL models only".into());
            }
            let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let net = decode_network(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            if !net.trunk.iter().all(|l| l.is_gaussian()) {
                return Err(format!(
                    "{} is not a PSNN-VCL model (no variances)",
                    path.display()
                ));
            }
            let mut pc = cfg.psnn_config();
            // The file's neuron constants win: the posterior was learnt with them.
            let n = net.neuron;
            (pc.tau, pc.v_th, pc.lambda, pc.base_sigma, pc.sigma_floor) =
                (n.tau, n.v_th, n.lambda, n.base_sigma, n.sigma_floor);
            let start = net.heads.len();
            (
                Learner::Psnn(Box::new(PsnnLearner::resume(pc, net, a.seed))),
                start,
            )
        }
        None => (registry::build(method, &cfg, a.seed), 0),
    };
    let n = bench.tasks.len();
    if start >= n {
        return Err(format!(
            "the model already has {start} heads; the benchmark has {n} tasks"
        ));
    }
    let end = a.tasks.map_or(n, |k| (start + k).min(n));
    eprintln!("data: {}", bench.source);
    let joint = learner.is_joint();
    let total = if joint {
        cfg.epochs
    } else {
        cfg.epochs * (end - start)
    };
    let pb = progress_bar(total as u64);
    let seed = a.seed;
    let mut report = |p: &psnn_cl::learner::Progress| {
        pb.inc(1);
        pb.set_message(progress_message(method, seed, p));
    };
    if joint {
        learner.learn_joint(&bench.tasks[..end], &mut report);
    } else {
        for k in start..end {
            learner.learn_task(k, &bench.tasks[k], &mut report);
        }
    }
    pb.finish_and_clear();
    for (k, t) in bench.tasks[..end].iter().enumerate() {
        eprintln!(
            "task {k} ({}): test accuracy {:.2} %",
            t.name,
            100.0 * accuracy(&*learner, k, &t.test)
        );
    }
    let Learner::Psnn(psnn) = &learner else {
        return Err(format!("{method} has no PSNN to export"));
    };
    let net = psnn.network();
    let numeric = if a.fixed {
        Numeric::Fixed
    } else {
        Numeric::F32
    };
    let bytes = encode_network(net, numeric).map_err(|e| e.to_string())?;
    write_atomic(&a.out, &bytes).map_err(|e| e.to_string())?;
    eprintln!(
        "wrote {} ({} bytes, {numeric:?}, {} heads)",
        a.out.display(),
        bytes.len(),
        net.heads.len()
    );
    if let Some(q) = &a.fixed_out {
        let bytes = encode_network(net, Numeric::Fixed).map_err(|e| e.to_string())?;
        write_atomic(q, &bytes).map_err(|e| e.to_string())?;
        eprintln!("wrote {} ({} bytes, Fixed)", q.display(), bytes.len());
    }
    Ok(())
}
