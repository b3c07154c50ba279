//! The evaluation runner: methods × seeds on one benchmark → a [`Report`] of accuracy matrices.
//!
//! PSNN methods are evaluated **through psnn-core**: after each task the network is exported to an
//! f32 and a fixed-point model file, decoded, and every test set is classified by the device engine
//! (the quantisation gap is the difference of the two). Methods without a PSNN (ANN baselines) are
//! evaluated with their own `predict`.

use std::time::Instant;

use psnn_cl::learner::Progress;
use psnn_cl::method::MethodId;
use psnn_cl::metrics::AccuracyMatrix;
use psnn_cl::protocol::accuracy_of as accuracy;
use psnn_core::model::{Model, Numeric};
use psnn_data::{Benchmark, TaskData};
use psnn_kernels::ThreadBudget;
use psnn_spiking::eval_seed;
use rayon::prelude::*;

use crate::cache::RunCache;
use crate::parallel::{spare_threads, RunSlot};
use crate::registry::{self, Learner, MethodConfig};
use crate::report::{MethodResult, Report, Run};
use crate::run_key::RunKey;

/// What to run.
#[derive(Clone, Debug)]
pub struct ExperimentConfig {
    /// The methods, in report order.
    pub methods: Vec<MethodId>,
    /// One run per seed (the seed drives initialisation, shuffling, spikes and evaluation).
    pub seeds: Vec<u64>,
    /// Hyper-parameters.
    pub method: MethodConfig,
    /// Evaluate PSNN methods through psnn-core (`true`) or the trainer's forward pass.
    pub device: bool,
    /// Reuse finished runs from (and store new ones in) this cache.
    pub cache: Option<RunCache>,
    /// Run the method × seed jobs in parallel (each run is deterministic whatever the scheduling).
    pub parallel: bool,
}

/// Why an experiment could not run.
#[derive(Debug)]
pub enum ExperimentError {
    /// Export or device evaluation failed.
    Device(String),
}

impl std::fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExperimentError::Device(e) => write!(f, "device evaluation: {e}"),
        }
    }
}

impl std::error::Error for ExperimentError {}

/// Accuracies on every task's test set: trainer-or-f32-device, fixed-point device, and the sizes of
/// the two model files.
type Evaluated = (Vec<f64>, Option<Vec<f64>>, Option<(usize, usize)>);

/// Evaluate `learner` on every task's test set.
fn evaluate(
    learner: &Learner,
    tasks: &[TaskData],
    seed: u64,
    device: bool,
) -> Result<Evaluated, ExperimentError> {
    let psnn = match (device, learner) {
        (true, Learner::Psnn(p)) if !p.network().heads.is_empty() => p,
        (true, Learner::Psnn(_)) => {
            // Nothing learnt yet: no head answers, the untrained baseline predicts class 0.
            let r: Vec<f64> = tasks
                .iter()
                .map(|t| accuracy(&vec![0; t.test.len()], &t.test))
                .collect();
            return Ok((r.clone(), Some(r), None));
        }
        _ => {
            let r = tasks
                .iter()
                .enumerate()
                .map(|(j, t)| accuracy(&learner.predict(j, &t.test), &t.test))
                .collect();
            return Ok((r, None, None));
        }
    };
    let (net, mode) = (psnn.network(), psnn.eval_mode());
    let dev = |e: &dyn std::fmt::Display| ExperimentError::Device(e.to_string());
    let f = psnn_spiking::export::encode_network(net, Numeric::F32).map_err(|e| dev(&e))?;
    let q = psnn_spiking::export::encode_network(net, Numeric::Fixed).map_err(|e| dev(&e))?;
    let mut out = Vec::new();
    for bytes in [&f, &q] {
        let model = Model::decode(bytes).map_err(|e| dev(&e))?;
        let mut row = Vec::new();
        for (j, t) in tasks.iter().enumerate() {
            let pred = if j < model.heads().len() {
                psnn_spiking::device::predict(&model, j, &t.test, mode, eval_seed(seed, j))
                    .map_err(|e| dev(&e))?
            } else {
                vec![0; t.test.len()]
            };
            row.push(accuracy(&pred, &t.test));
        }
        out.push(row);
    }
    let fixed = out.pop();
    Ok((
        out.pop().unwrap_or_default(),
        fixed,
        Some((f.len(), q.len())),
    ))
}

/// Train and evaluate one method with one seed.
pub fn run_one(
    method: MethodId,
    seed: u64,
    bench: &Benchmark,
    cfg: &ExperimentConfig,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Run, ExperimentError> {
    let mut learner = registry::build(method, &cfg.method, seed);
    if let Learner::Ann(a) = &mut learner {
        // The trunk splits its recurrence only while the pool has a thread no run in flight uses.
        a.set_threads(ThreadBudget::Shared(spare_threads));
    }
    let tasks = &bench.tasks;
    let n = tasks.len();
    let (b, _, _) = evaluate(&learner, tasks, seed, cfg.device)?;
    let mut rows = vec![None; n];
    let mut rows_fixed = vec![None; n];
    let mut train_secs = Vec::new();
    let mut model_bytes = None;
    let mut record = |i: usize, learner: &Learner| -> Result<(), ExperimentError> {
        let (r, rq, mb) = evaluate(learner, tasks, seed, cfg.device)?;
        rows[i] = Some(r);
        rows_fixed[i] = rq;
        model_bytes = mb;
        Ok(())
    };
    if learner.is_joint() {
        let t = Instant::now();
        learner.learn_joint(tasks, progress);
        train_secs.push(t.elapsed().as_secs_f64());
        record(n - 1, &learner)?;
    } else {
        for (i, task) in tasks.iter().enumerate() {
            let t = Instant::now();
            learner.learn_task(i, task, progress);
            train_secs.push(t.elapsed().as_secs_f64());
            record(i, &learner)?;
        }
    }
    let matrix = |rows: Vec<Option<Vec<f64>>>| AccuracyMatrix {
        tasks: tasks.iter().map(|t| t.name.clone()).collect(),
        n_test: tasks.iter().map(|t| t.test.len()).collect(),
        untrained: b.clone(),
        rows,
    };
    let has_fixed = rows_fixed.iter().any(Option::is_some);
    let run = Run {
        seed,
        r: matrix(rows),
        r_fixed: has_fixed.then(|| matrix(rows_fixed)),
        train_secs,
        model_bytes,
        params: (learner.trunk_params(), learner.head_params()),
        cached: false,
    };
    Ok(run)
}

/// Run every method × seed: cached runs are reused, the others computed (in parallel when
/// `cfg.parallel`) and stored in the cache as soon as each finishes, so an interrupted experiment
/// loses only the runs in flight. `progress(method, seed, p)` reports training progress.
pub fn run(
    bench: &Benchmark,
    cfg: &ExperimentConfig,
    progress: &(dyn Fn(MethodId, u64, &Progress) + Sync),
) -> Result<Report, ExperimentError> {
    let jobs: Vec<(usize, MethodId, u64)> = cfg
        .methods
        .iter()
        .enumerate()
        .flat_map(|(i, &m)| cfg.seeds.iter().map(move |&s| (i, m, s)))
        .collect();
    let one = |&(_, method, seed): &(usize, MethodId, u64)| -> Result<Run, ExperimentError> {
        let key = RunKey::of(cfg, method, seed, bench);
        if let Some(mut r) = cfg.cache.as_ref().and_then(|c| c.get::<Run>(&key)) {
            r.cached = true;
            return Ok(r);
        }
        let slot = RunSlot::enter();
        let r = run_one(method, seed, bench, cfg, &mut |p| progress(method, seed, p))?;
        drop(slot);
        if let Some(c) = &cfg.cache {
            c.put(&key, &r).map_err(|e| {
                ExperimentError::Device(format!("cache {}: {e}", c.dir().display()))
            })?;
        }
        Ok(r)
    };
    let results: Vec<Result<Run, ExperimentError>> = if cfg.parallel {
        jobs.par_iter().map(one).collect()
    } else {
        jobs.iter().map(one).collect()
    };
    let mut methods_out: Vec<MethodResult> = cfg
        .methods
        .iter()
        .map(|&method| MethodResult {
            method,
            params: 0,
            head_params: 0,
            runs: Vec::new(),
        })
        .collect();
    for ((i, _, _), r) in jobs.iter().zip(results) {
        let r = r?;
        let m = &mut methods_out[*i];
        (m.params, m.head_params) = r.params;
        m.runs.push(r);
    }
    Ok(Report {
        data: bench.source.to_string(),
        methods: methods_out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use psnn_data::synthetic::{generate, SyntheticConfig};

    #[test]
    fn report_json_has_the_documented_shape_and_device_matches_trainer() {
        let bench = generate(&SyntheticConfig {
            seed: 1,
            per_class: Some(3),
            n_steps: 30,
            ..SyntheticConfig::default()
        });
        let mut cfg = ExperimentConfig {
            methods: vec![MethodId::PSNN_NAIVE, MethodId::PSNN_JT],
            seeds: vec![4, 5],
            method: MethodConfig {
                epochs: 1,
                ..MethodConfig::default()
            },
            device: true,
            cache: None,
            parallel: true,
        };
        let reports = std::sync::atomic::AtomicUsize::new(0);
        let rep = run(&bench, &cfg, &|_, _, _| {
            reports.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
        assert_eq!(
            reports.into_inner(),
            2 * 3 + 2,
            "one report per epoch: 3 tasks sequential, 1 joint, × 2 seeds"
        );
        let j = rep.to_json();
        assert!(j["data"].as_str().unwrap().contains("synthetic"));
        let naive = &j["methods"]["psnn-naive"];
        assert_eq!(naive["params"], 36_352);
        assert!(naive["acc"]["mean"].is_number() && naive["acc"]["sem"].is_number());
        assert!(naive["bwt"]["mean"].is_number());
        let run0 = &naive["runs"][0];
        assert_eq!(run0["seed"], 4);
        assert_eq!(run0["R"].as_array().unwrap().len(), 3);
        assert!(run0["R_fixed"][2].is_array());
        let jt = &j["methods"]["psnn-jt"];
        assert!(
            jt["bwt"].is_null()
                && jt["runs"][0]["R"][0].is_null()
                && jt["runs"][0]["R"][2].is_array()
        );
        // The f32 device engine reproduces the trainer's own predictions exactly.
        cfg.device = false;
        cfg.parallel = false;
        let rep2 = run(&bench, &cfg, &|_, _, _| {}).unwrap();
        for (a, b) in rep.methods.iter().zip(&rep2.methods) {
            for (ra, rb) in a.runs.iter().zip(&b.runs) {
                assert_eq!(ra.r.rows, rb.r.rows, "{}", a.method);
            }
        }
        assert!(rep.table().contains("psnn-naive"));
        let t2 = rep.table_ii();
        assert!(t2.contains("Lower Bounds") && t2.contains("Upper Bounds") && t2.contains("N/A"));
    }

    #[test]
    fn finished_runs_are_reused_from_the_cache_only_for_the_same_configuration() {
        let bench = generate(&SyntheticConfig {
            seed: 2,
            per_class: Some(2),
            n_steps: 20,
            ..SyntheticConfig::default()
        });
        let dir = std::env::temp_dir().join(format!("psnn-exp-cache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut cfg = ExperimentConfig {
            methods: vec![MethodId::PSNN_NAIVE],
            seeds: vec![3],
            method: MethodConfig {
                epochs: 1,
                ..MethodConfig::default()
            },
            device: true,
            cache: Some(RunCache::new(&dir)),
            parallel: false,
        };
        let first = run(&bench, &cfg, &|_, _, _| {}).unwrap();
        assert!(!first.methods[0].runs[0].cached);
        let trained = std::sync::atomic::AtomicUsize::new(0);
        let count = |_: MethodId, _: u64, _: &Progress| {
            trained.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let again = run(&bench, &cfg, &count).unwrap();
        let (a, b) = (&first.methods[0].runs[0], &again.methods[0].runs[0]);
        assert!(b.cached && a.r == b.r && a.params == b.params);
        assert_eq!(
            trained.load(std::sync::atomic::Ordering::Relaxed),
            0,
            "nothing retrained"
        );
        cfg.method.epochs = 2;
        let other = run(&bench, &cfg, &count).unwrap();
        assert!(
            !other.methods[0].runs[0].cached,
            "a changed configuration is recomputed"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
