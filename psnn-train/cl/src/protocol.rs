//! The task-incremental protocol: one head per task, the task id known at test time, tasks learnt
//! in a configurable order; produces the accuracy matrix.

use std::fmt;
use std::str::FromStr;

use crate::learner::{ContinualLearner, Progress};
use crate::metrics::AccuracyMatrix;
use psnn_data::{Benchmark, Sample, TaskData};

/// The task sequence, by task name (default `containers,objects,slip`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskOrder(pub Vec<String>);

impl Default for TaskOrder {
    fn default() -> Self {
        Self(vec!["containers".into(), "objects".into(), "slip".into()])
    }
}

/// Why a task order is unusable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ProtocolError {
    /// The order names no task.
    Empty,
    /// A task appears twice.
    Duplicate(String),
    /// A task the benchmark does not have (with the names it has).
    UnknownTask {
        name: String,
        available: Vec<String>,
    },
}

impl fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProtocolError::Empty => write!(
                f,
                "task order is empty (expected e.g. \"containers,objects,slip\")"
            ),
            ProtocolError::Duplicate(n) => write!(f, "task `{n}` appears twice in the task order"),
            ProtocolError::UnknownTask { name, available } => {
                write!(
                    f,
                    "unknown task `{name}` (the benchmark has: {})",
                    available.join(", ")
                )
            }
        }
    }
}

impl std::error::Error for ProtocolError {}

/// Canonical task name: accepts the singular forms `container` and `object`, any case.
fn canonical(name: &str) -> String {
    let n = name.trim().to_ascii_lowercase();
    match n.as_str() {
        "container" => "containers".into(),
        "object" => "objects".into(),
        _ => n,
    }
}

impl FromStr for TaskOrder {
    type Err = ProtocolError;

    /// Parse a comma-separated list such as `"containers,objects,slip"` or `"slip,container"`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut names: Vec<String> = Vec::new();
        for part in s.split(',').map(canonical).filter(|p| !p.is_empty()) {
            if names.contains(&part) {
                return Err(ProtocolError::Duplicate(part));
            }
            names.push(part);
        }
        if names.is_empty() {
            return Err(ProtocolError::Empty);
        }
        Ok(TaskOrder(names))
    }
}

impl fmt::Display for TaskOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0.join(","))
    }
}

impl TaskOrder {
    /// The benchmark's tasks in this order (a subset is allowed).
    pub fn apply(&self, bench: &Benchmark) -> Result<Benchmark, ProtocolError> {
        if self.0.is_empty() {
            return Err(ProtocolError::Empty);
        }
        let tasks = self
            .0
            .iter()
            .map(|name| {
                bench
                    .tasks
                    .iter()
                    .find(|t| canonical(&t.name) == *name)
                    .cloned()
                    .ok_or_else(|| ProtocolError::UnknownTask {
                        name: name.clone(),
                        available: bench.tasks.iter().map(|t| t.name.clone()).collect(),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Benchmark {
            source: bench.source.clone(),
            tasks,
        })
    }
}

/// Fraction of `samples` the learner labels correctly through head `task_id` (NaN if empty).
pub fn accuracy(learner: &dyn ContinualLearner, task_id: usize, samples: &[Sample]) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    accuracy_of(&learner.predict(task_id, samples), samples)
}

/// Fraction of `samples` whose label is `pred`'s (NaN if empty).
pub fn accuracy_of(pred: &[u16], samples: &[Sample]) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    let correct = pred
        .iter()
        .zip(samples)
        .filter(|(p, s)| **p == s.label)
        .count();
    correct as f64 / samples.len() as f64
}

fn evaluate_all(learner: &dyn ContinualLearner, tasks: &[TaskData]) -> Vec<f64> {
    tasks
        .iter()
        .enumerate()
        .map(|(j, t)| accuracy(learner, j, &t.test))
        .collect()
}

/// Run the protocol over `bench.tasks` in their order (reorder with [`TaskOrder::apply`] first).
///
/// Evaluates the untrained model on every task (the `b` row of FWT), then after each task every
/// task's test set. A joint learner trains once on all tasks and only the final row is filled.
pub fn run_sequence(
    learner: &mut dyn ContinualLearner,
    bench: &Benchmark,
    progress: &mut dyn FnMut(&Progress),
) -> AccuracyMatrix {
    let tasks = &bench.tasks;
    let untrained = evaluate_all(learner, tasks);
    let mut rows: Vec<Option<Vec<f64>>> = vec![None; tasks.len()];
    if learner.is_joint() {
        learner.learn_joint(tasks, progress);
        if let Some(last) = rows.last_mut() {
            *last = Some(evaluate_all(learner, tasks));
        }
    } else {
        for (i, task) in tasks.iter().enumerate() {
            learner.learn_task(i, task, progress);
            rows[i] = Some(evaluate_all(learner, tasks));
        }
    }
    AccuracyMatrix {
        tasks: tasks.iter().map(|t| t.name.clone()).collect(),
        n_test: tasks.iter().map(|t| t.test.len()).collect(),
        untrained,
        rows,
    }
}

#[cfg(test)]
mod tests;
