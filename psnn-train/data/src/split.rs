//! Validation carve-outs: hyper-parameters are tuned on part of the training split, never on the
//! test split.

use super::synthetic::{mix, stratified_split};
use super::{Benchmark, DataSource, TaskData};

impl TaskData {
    /// Split the training samples stratified by class into a training part and a validation part
    /// (`frac` of each class, at least one sample per class that has ≥ 2).
    ///
    /// Returns `(tuning, validation)`: `tuning` is a complete task to tune on — `train` = the
    /// remaining training samples, `test` = the validation samples; `validation` holds only the
    /// validation samples (as `test`, `train` empty). The original test split appears in neither.
    pub fn split_validation(&self, frac: f64, seed: u64) -> (TaskData, TaskData) {
        let (train, val) = stratified_split(
            self.train.clone(),
            self.n_classes,
            frac,
            mix(&[seed, 0x7a11d]),
        );
        let tuning = TaskData {
            name: self.name.clone(),
            n_classes: self.n_classes,
            train,
            test: val.clone(),
        };
        let validation = TaskData {
            name: self.name.clone(),
            n_classes: self.n_classes,
            train: Vec::new(),
            test: val,
        };
        (tuning, validation)
    }
}

impl Benchmark {
    /// The tuning benchmark: every task's training split divided as by [`TaskData::split_validation`],
    /// with the validation part as the test set.
    pub fn split_validation(&self, frac: f64, seed: u64) -> Benchmark {
        Benchmark {
            source: DataSource::Other(format!("validation carve-out ({frac}) of: {}", self.source)),
            tasks: self
                .tasks
                .iter()
                .map(|t| t.split_validation(frac, seed).0)
                .collect(),
        }
    }
}
