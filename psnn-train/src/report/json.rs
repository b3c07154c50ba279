//! The JSON document of `psnn-cli eval --json`: per method its parameter counts, summaries and
//! every run's accuracy matrices.

use psnn_cl::metrics::{AccuracyMatrix, Summary};
use serde_json::{json, Value};

use super::Report;
use crate::run_key::code_version;

fn summary_json(s: Option<Summary>) -> Value {
    match s {
        Some(s) => {
            json!({"mean": s.mean, "sem": if s.sem.is_finite() { json!(s.sem) } else { Value::Null }, "n": s.n})
        }
        None => Value::Null,
    }
}

fn rows_json(m: &AccuracyMatrix) -> Value {
    json!(m.rows)
}

impl Report {
    /// The JSON document of `psnn-cli eval --json`.
    pub fn to_json(&self) -> Value {
        let mut methods = serde_json::Map::new();
        for m in &self.methods {
            let runs: Vec<Value> = m
                .runs
                .iter()
                .map(|r| {
                    json!({
                        "seed": r.seed,
                        "R": rows_json(&r.r),
                        "acc": r.r.acc(),
                        "bwt": r.r.bwt_paper(),
                        "bwt_gem": r.r.bwt_gem(),
                        "untrained": r.r.untrained,
                        "R_fixed": r.r_fixed.as_ref().map(rows_json),
                        "acc_fixed": r.r_fixed.as_ref().and_then(AccuracyMatrix::acc),
                        "train_secs": r.train_secs,
                        "model_bytes": r.model_bytes.map(|(f, q)| json!({"f32": f, "fixed": q})),
                    })
                })
                .collect();
            let gap = match (m.acc(), m.acc_fixed()) {
                (Some(a), Some(q)) => json!(a.mean - q.mean),
                _ => Value::Null,
            };
            methods.insert(
                m.method.name().to_string(),
                json!({
                    "params": m.params,
                    "head_params": m.head_params,
                    "acc": summary_json(m.acc()),
                    "bwt": summary_json(m.bwt()),
                    "bwt_gem": summary_json(m.bwt_gem()),
                    "acc_fixed": summary_json(m.acc_fixed()),
                    "quantisation_gap": gap,
                    "tasks": m.runs.first().map(|r| r.r.tasks.clone()),
                    "runs": runs,
                }),
            );
        }
        // `code`: the build that wrote the report; cached runs in it came from builds with the same
        // source hash (`run_key::run_code_version`).
        json!({"data": self.data, "code": code_version(), "methods": methods})
    }
}
