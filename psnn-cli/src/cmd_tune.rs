//! `psnn-cli tune`: grid search of any method's hyper-parameters on a validation carve-out of the
//! training data (the test split is never touched). Each grid key reaches the methods whose family
//! reads it (the protocol's keys reach every method), so one grid can tune PSNN and ANN methods side
//! by side; each configuration runs the task-incremental protocol over the seeds and is scored by
//! ACC (mean final accuracy) and BWT (Eq. 9).

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use psnn_cl::method::{Family, MethodId, Strategy};
use psnn_train::registry::MethodConfig;
use psnn_train::report::figure::{plot_acc, MethodAcc};
use psnn_train::report::MethodResult;
use psnn_train::runner::{self, ExperimentConfig};
use serde_json::json;

use crate::cmd_common::{
    check_samples, check_setting, progress_message, DataArgs, JsonArg, TrainArgs,
};
use crate::values::{methods, real, seeds, End, Methods, Seeds};

/// Arguments of `tune`.
#[derive(Args, Debug)]
pub struct TuneCmd {
    /// Comma-separated methods to tune (any of `eval`'s).
    #[arg(long, default_value = "psnn-vcl", value_name = "M,M,...", value_parser = methods)]
    pub methods: Methods,
    /// Grid `key=v1,v2;key2=v3,...` (every combination runs). Protocol keys reach every method:
    /// epochs, batch_size, lr. PSNN keys reach the psnn-* methods: tau, v_th, lambda, base_sigma,
    /// init_logvar, prior_var, kl_scale, curvature, logvar_lr_scale, logvar_tensorwise, init_gain,
    /// head_rate, eval_passes, prior_fan_in, posterior, learn_var, kl_n, coherent, directions,
    /// fisher_passes. ANN keys reach the ann-* methods: t_steps, forget_bias, fc_relu, ewc_lambda,
    /// ewc_fisher_samples, si_c, si_xi, si_path_total, lwf_alpha, lwf_temperature,
    /// vcl_train_samples, vcl_test_samples, vcl_logvar_init, vcl_prior_var. Default: each ANN
    /// CL method's strength (ewc_lambda, si_c, lwf_alpha, vcl_logvar_init) over four values, the
    /// defaults alone for the other methods.
    #[arg(long, allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// A setting for every run, `KEY=VALUE`, reaching the methods that read it as in --grid
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Run seeds per configuration: `1,2,3`, `0..4` (end excluded) or a mix; each at most once.
    #[arg(long, default_value = "1", value_name = "SEEDS", value_parser = seeds)]
    pub seeds: Seeds,
    /// Fraction of each class's training samples held out for validation, in (0, 1).
    #[arg(long, default_value_t = 0.2, value_name = "X",
          value_parser = real::<f64>(End::Open(0.0), End::Open(1.0)))]
    pub val_frac: f64,
    /// Seed of the validation carve-out.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub val_seed: u64,
    /// Print the mean training loss of every epoch.
    #[arg(long)]
    pub verbose: bool,
    /// Also draw the validation ACC of every configuration (per-seed spread) as a Fig. 3-style PNG.
    #[arg(long)]
    pub figure: Option<PathBuf>,
    #[command(flatten)]
    pub json: JsonArg,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub train: TrainArgs,
}

/// One axis of the grid: a setting and its values (as written).
type Axis = (String, Vec<String>);
/// One point of the grid: a value per setting.
type Point = Vec<(String, String)>;

fn parse_grid(s: &str) -> Result<Vec<Axis>, String> {
    s.split(';')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let (k, vs) = p
                .split_once('=')
                .ok_or(format!("grid entry `{p}` needs key=values"))?;
            let vals: Vec<String> = vs.split(',').map(|v| v.trim().to_string()).collect();
            if vals.iter().any(String::is_empty) {
                return Err(format!("grid entry `{p}` has an empty value"));
            }
            Ok((k.trim().to_string(), vals))
        })
        .collect()
}

/// The grid a method gets without `--grid`: an ANN CL method's strength, else nothing to vary.
fn default_grid(m: MethodId) -> &'static str {
    match (m.family(), m.strategy()) {
        (Family::Ann, Strategy::Ewc) => "ewc_lambda=1e2,1e3,1e4,1e5",
        (Family::Ann, Strategy::Si) => "si_c=0.1,1,10,100",
        (Family::Ann, Strategy::Lwf) => "lwf_alpha=0.3,1,3,10",
        (Family::Ann, Strategy::Vcl) => "vcl_logvar_init=-6,-8,-10,-12",
        _ => "",
    }
}

/// Every combination of the axes' values.
fn points(axes: &[Axis]) -> Vec<Point> {
    let mut points: Vec<Point> = vec![vec![]];
    for (k, vals) in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                vals.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push((k.clone(), v.clone()));
                    q
                })
            })
            .collect();
    }
    points
}

/// The methods that share one grid point (one runner call).
struct Group {
    point: Point,
    methods: Vec<MethodId>,
}

/// Each method's grid (the `--grid` axes its family reads, or its default grid), grouped by point.
fn groups(methods: &[MethodId], grid: Option<&str>) -> Result<Vec<Group>, String> {
    let explicit = grid.map(parse_grid).transpose()?;
    if let Some(axes) = &explicit {
        for (k, _) in axes {
            if !methods.iter().any(|&m| MethodConfig::reads(m, k)) {
                return Err(format!("no method in --methods reads the grid key `{k}`"));
            }
        }
    }
    let mut groups: Vec<Group> = Vec::new();
    for &m in methods {
        let axes: Vec<Axis> = match &explicit {
            Some(axes) => axes
                .iter()
                .filter(|(k, _)| MethodConfig::reads(m, k))
                .cloned()
                .collect(),
            None => parse_grid(default_grid(m))?,
        };
        for point in points(&axes) {
            match groups.iter_mut().find(|g| g.point == point) {
                Some(g) => g.methods.push(m),
                None => groups.push(Group {
                    point,
                    methods: vec![m],
                }),
            }
        }
    }
    Ok(groups)
}

/// Apply `key=value` for every method of `methods` that reads it.
fn apply(
    cfg: &mut MethodConfig,
    methods: &[MethodId],
    key: &str,
    value: &str,
) -> Result<(), String> {
    for &m in methods {
        if MethodConfig::reads(m, key) {
            cfg.set(m.family(), key, value).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Mean over the seeds of `f(run's R)` per task (`None` entries are skipped).
fn per_task_mean(
    m: &MethodResult,
    f: impl Fn(&psnn_cl::metrics::AccuracyMatrix, usize) -> Option<f64>,
) -> String {
    let n = m.runs.first().map_or(0, |r| r.r.n_tasks());
    (0..n)
        .map(|j| {
            let v: Vec<f64> = m.runs.iter().filter_map(|r| f(&r.r, j)).collect();
            if v.is_empty() {
                "-".to_string()
            } else {
                format!("{:.0}", 100.0 * v.iter().sum::<f64>() / v.len() as f64)
            }
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// Run `tune`.
pub fn run(a: &TuneCmd) -> Result<(), String> {
    let methods = a.methods.0.clone();
    let seeds = a.seeds.0.clone();
    let sets: Vec<(String, String)> = a
        .set
        .iter()
        .map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| format!("--set expects KEY=VALUE, got `{kv}`"))
        })
        .collect::<Result<_, _>>()?;
    for (k, _) in &sets {
        if !methods.iter().any(|&m| MethodConfig::reads(m, k)) {
            return Err(format!("no method in --methods reads the --set key `{k}`"));
        }
    }
    let groups = groups(&methods, a.grid.as_deref())?;
    for (k, v) in sets.iter().chain(groups.iter().flat_map(|g| &g.point)) {
        check_setting(k, v)?;
    }
    let bench = a.data.load()?.split_validation(a.val_frac, a.val_seed);
    check_samples(&bench, "validation")?;
    eprintln!("data: {}", bench.source);
    for t in &bench.tasks {
        eprintln!(
            "  {}: {} train / {} validation",
            t.name,
            t.train.len(),
            t.test.len()
        );
    }
    let runs: usize = groups.iter().map(|g| g.methods.len()).sum();
    eprintln!("{runs} method configuration(s) × seeds {seeds:?}");
    let mut results = Vec::new();
    let mut bars = Vec::new();
    for g in &groups {
        let mut mc = a.train.method_config();
        for (k, v) in sets.iter().chain(&g.point) {
            apply(&mut mc, &g.methods, k, v)?;
        }
        let cfg = ExperimentConfig {
            methods: g.methods.clone(),
            seeds: seeds.clone(),
            method: mc,
            device: false,
            cache: None,
            parallel: true,
        };
        let t = Instant::now();
        let report = runner::run(&bench, &cfg, &|m, s, p| {
            if a.verbose {
                eprintln!("  {}", progress_message(m, s, p));
            }
        })
        .map_err(|e| e.to_string())?;
        let wall = t.elapsed().as_secs_f64();
        let label: Vec<String> = g.point.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let doc = report.to_json();
        for m in &report.methods {
            let acc = m.acc();
            let bwt = m.bwt().map(|s| s.mean);
            let train: f64 = m
                .runs
                .iter()
                .map(|r| r.train_secs.iter().sum::<f64>())
                .sum::<f64>()
                / m.runs.len().max(1) as f64;
            let epochs = if m.method.is_joint() {
                cfg.method.epochs
            } else {
                cfg.method.epochs * bench.tasks.len()
            };
            let line = format!(
                "{:<10} {:<40} val ACC {:6.2} ± {:5.2} %  BWT {:+.3}  final {:<12} just-learnt {:<12} train {:.1} s ({:.2} s/epoch; {:.0} s wall)",
                m.method.name(),
                label.join(" "),
                100.0 * acc.map_or(f64::NAN, |s| s.mean),
                100.0 * acc.map_or(f64::NAN, |s| if s.sem.is_finite() { s.sem } else { 0.0 }),
                bwt.unwrap_or(f64::NAN),
                per_task_mean(m, |r, j| r.final_row().map(|row| row[j])),
                per_task_mean(m, |r, j| r.r(j, j)),
                train,
                train / epochs.max(1) as f64,
                wall
            );
            if a.json.to_stdout() {
                eprintln!("{line}");
            } else {
                println!("{line}");
            }
            bars.push(MethodAcc {
                method: if label.is_empty() {
                    m.method.name().to_string()
                } else {
                    format!("{} {}", m.method, label.join(" "))
                },
                acc: m.runs.iter().filter_map(|r| r.r.acc()).collect(),
            });
            results.push(json!({
                "method": m.method.name(), "config": label, "acc": acc.map(|s| s.mean),
                "bwt": bwt, "runs": doc["methods"][m.method.name()]["runs"].clone(),
            }));
        }
    }
    if let Some(path) = &a.figure {
        let bars: Vec<MethodAcc> = bars.into_iter().filter(|b| !b.acc.is_empty()).collect();
        plot_acc(
            path,
            &format!(
                "Validation ACC ({} seed(s), {} epochs/task)",
                seeds.len(),
                a.train.method_config().epochs
            ),
            &bars,
            (160 * bars.len().max(4) as u32, 480),
        )
        .map_err(|e| e.to_string())?;
        eprintln!("wrote {}", path.display());
    }
    let doc = json!({
        "data": bench.source.to_string(), "val_frac": a.val_frac, "val_seed": a.val_seed,
        "seeds": seeds, "results": results,
    });
    if let Some(path) = a.json.write(&doc)? {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_method_gets_the_grid_keys_it_reads() {
        let ms = [MethodId::PSNN_VCL, MethodId::ANN_EWC, MethodId::ANN_SI];
        let g = groups(&ms, Some("kl_scale=0.1,0.3;ewc_lambda=10;epochs=5")).unwrap();
        let got: Vec<(Vec<String>, Vec<&str>)> = g
            .iter()
            .map(|g| {
                (
                    g.point.iter().map(|(k, v)| format!("{k}={v}")).collect(),
                    g.methods.iter().map(|m| m.name()).collect(),
                )
            })
            .collect();
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(
            got,
            [
                (s(&["kl_scale=0.1", "epochs=5"]), vec!["psnn-vcl"]),
                (s(&["kl_scale=0.3", "epochs=5"]), vec!["psnn-vcl"]),
                (s(&["ewc_lambda=10", "epochs=5"]), vec!["ann-ewc"]),
                (s(&["epochs=5"]), vec!["ann-si"]),
            ]
        );
        assert!(groups(&ms, Some("vcl_logvar_init=-6")).is_err());
        assert!(groups(&ms, Some("kl_scale")).is_err());
    }

    #[test]
    fn without_a_grid_ann_cl_methods_get_their_strength_grid() {
        let g = groups(
            &[MethodId::ANN_LWF, MethodId::PSNN_VCL, MethodId::ANN_JT],
            None,
        )
        .unwrap();
        assert_eq!(g.len(), 5);
        assert_eq!(g[0].point, [("lwf_alpha".to_string(), "0.3".to_string())]);
        assert!(g[4].point.is_empty());
        assert_eq!(g[4].methods, [MethodId::PSNN_VCL, MethodId::ANN_JT]);
    }
}
