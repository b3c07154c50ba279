//! `psnn-cli import FILE…`: put the runs of results files (`eval --json`, `merge`) into a run
//! cache, so that `eval` reuses them instead of training them again — a published sweep extended by
//! more seeds, or a results file moved between machines. Each run is stored under the key it was
//! computed with (method, seed, resolved configuration, data content hash, code version); `eval`
//! reuses it only when its own key is the same, so a run of other code or data is stored but never
//! served.
//!
//! [`runs_of`] is the inverse of `psnn_train::report::Report::to_json`; it lives here, outside the
//! runner, so that it is not part of the code version every cached run is keyed by. The round trip
//! (`eval` → `import` → `eval` served from the cache, the same document) is tested in
//! `tests/cli_scale_out.rs`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use clap::Args;
use psnn_cl::method::MethodId;
use psnn_cl::metrics::AccuracyMatrix;
use psnn_train::cache::{Lookup, RunCache};
use psnn_train::files::read_text_capped;
use psnn_train::report::Run;
use psnn_train::run_key::{run_code_version, DataId, RunKey};
use serde_json::Value;

/// Arguments of `import`.
#[derive(Args, Debug)]
pub struct ImportCmd {
    /// Results files written by `eval` or `merge` (their runs' matrices, calibration and keys).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Folder whose `cache/` receives the runs (`eval --out`'s folder).
    #[arg(
        long = "out",
        visible_alias = "out-dir",
        default_value = "results",
        value_name = "DIR"
    )]
    pub out_dir: PathBuf,
}

/// Run `import`.
pub fn run(a: &ImportCmd) -> Result<(), String> {
    let cache = RunCache::new(a.out_dir.join("cache"));
    // Per method: (stored, already cached, of another code version than this build's).
    let mut tally: BTreeMap<String, (usize, usize, usize)> = BTreeMap::new();
    // Every file is read and checked before anything is stored.
    let mut all = Vec::new();
    for file in &a.files {
        let text = read_text_capped(file, 256 << 20, "a results file's limit")
            .map_err(|e| e.to_string())?;
        let doc: Value = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not JSON: {e}", file.display()))?;
        all.extend(runs_of(&doc).map_err(|e| format!("{}: {e}", file.display()))?);
    }
    for (key, run) in all {
        let t = tally.entry(key.method.clone()).or_default();
        let current = key
            .method
            .parse::<MethodId>()
            .is_ok_and(|m| run_code_version(m) == key.code);
        if !current {
            t.2 += 1;
        }
        match cache.get::<Run>(&key) {
            Lookup::Hit(_) => t.1 += 1,
            Lookup::Missing | Lookup::Invalid(_) => {
                cache
                    .put(&key, &run)
                    .map_err(|e| format!("{}: {e}", cache.dir().display()))?;
                t.0 += 1;
            }
        }
    }
    let (mut stored, mut had, mut stale) = (0, 0, 0);
    for (method, (s, h, o)) in &tally {
        println!("{method}: {s} stored, {h} already cached, {o} of another code version");
        stored += s;
        had += h;
        stale += o;
    }
    println!(
        "{stored} runs stored in {} ({had} already there)",
        cache.dir().display()
    );
    if stale > 0 {
        println!(
            "{stale} runs were computed by other code than this build's: eval keeps them but \
             retrains those runs"
        );
    }
    Ok(())
}

/// Why a results file's runs could not be read back.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NotAResultsFile(pub String);

impl std::fmt::Display for NotAResultsFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "not a psnn results file: {}", self.0)
    }
}

impl std::error::Error for NotAResultsFile {}

/// A field read by `serde_json::from_value`, its error naming `what`.
fn typed<T>(read: serde_json::Result<T>, what: String) -> Result<T, NotAResultsFile> {
    read.map_err(|e| NotAResultsFile(format!("{what}: {e}")))
}

/// The test-set size in a task description `name: C classes, N train / M test`.
fn n_test_of(task: &str) -> Option<usize> {
    let (_, tail) = task.rsplit_once('/')?;
    tail.trim().strip_suffix("test")?.trim().parse().ok()
}

/// Every run of a document written by `Report::to_json`, with the cache key it was computed
/// under (method, seed, resolved configuration, data, code version): the inverse of `to_json`, so
/// a published results file can seed a run cache. Malformed parts are refused with the field
/// that is wrong, never guessed.
pub fn runs_of(doc: &Value) -> Result<Vec<(RunKey, Run)>, NotAResultsFile> {
    let bad = |what: String| NotAResultsFile(what);
    let data: DataId = typed(serde_json::from_value(doc["data"].clone()), "`data`".into())?;
    let n_test: Vec<usize> = data
        .tasks
        .iter()
        .map(|t| n_test_of(t).ok_or_else(|| bad(format!("task `{t}` has no test size"))))
        .collect::<Result<_, _>>()?;
    let methods = doc["methods"]
        .as_object()
        .ok_or_else(|| bad("no `methods` object".into()))?;
    let mut out = Vec::new();
    for (name, m) in methods {
        let field = |k: &str| format!("method `{name}`: `{k}`");
        let tasks: Vec<String> = typed(serde_json::from_value(m["tasks"].clone()), field("tasks"))?;
        if tasks.len() != n_test.len() {
            return Err(bad(format!(
                "{}: {} tasks, the data has {}",
                field("tasks"),
                tasks.len(),
                n_test.len()
            )));
        }
        let code = m["code"]
            .as_str()
            .ok_or_else(|| bad(field("code")))?
            .to_string();
        let count = |k: &str| {
            m[k].as_u64()
                .map(|v| v as usize)
                .ok_or_else(|| bad(field(k)))
        };
        let params = (count("params")?, count("head_params")?);
        let runs = m["runs"].as_array().ok_or_else(|| bad(field("runs")))?;
        for r in runs {
            let seed = r["seed"]
                .as_u64()
                .ok_or_else(|| bad(field("runs[].seed")))?;
            let at = |k: &str| format!("method `{name}` seed {seed}: `{k}`");
            let untrained: Vec<f64> = typed(
                serde_json::from_value(r["untrained"].clone()),
                at("untrained"),
            )?;
            let matrix = |k: &str| -> Result<Option<AccuracyMatrix>, NotAResultsFile> {
                let rows: Option<Vec<Option<Vec<f64>>>> =
                    typed(serde_json::from_value(r[k].clone()), at(k))?;
                let Some(rows) = rows else { return Ok(None) };
                let t = tasks.len();
                let shaped = rows.len() == t
                    && untrained.len() == t
                    && rows.iter().flatten().all(|row| row.len() == t);
                if !shaped {
                    return Err(bad(format!("{}: not a {t} × {t} matrix", at(k))));
                }
                Ok(Some(AccuracyMatrix {
                    tasks: tasks.clone(),
                    n_test: n_test.clone(),
                    untrained: untrained.clone(),
                    rows,
                }))
            };
            let r_main = matrix("R")?.ok_or_else(|| bad(at("R")))?;
            let model_bytes = match &r["model_bytes"] {
                Value::Null => None,
                v => Some((
                    v["f32"]
                        .as_u64()
                        .ok_or_else(|| bad(at("model_bytes.f32")))? as usize,
                    v["fixed"]
                        .as_u64()
                        .ok_or_else(|| bad(at("model_bytes.fixed")))? as usize,
                )),
            };
            let run = Run {
                seed,
                r: r_main,
                r_fixed: matrix("R_fixed")?,
                calibration: typed(
                    serde_json::from_value(r["calibration"].clone()),
                    at("calibration"),
                )?,
                train_secs: typed(
                    serde_json::from_value(r["train_secs"].clone()),
                    at("train_secs"),
                )?,
                model_bytes,
                params,
                computed_by: r["computed_by"]
                    .as_str()
                    .ok_or_else(|| bad(at("computed_by")))?
                    .to_string(),
                origin: Default::default(),
            };
            let key = RunKey {
                method: name.clone(),
                seed,
                config: m["config"].clone(),
                data: data.clone(),
                code: code.clone(),
            };
            out.push((key, run));
        }
    }
    Ok(out)
}
