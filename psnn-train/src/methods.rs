//! The method registry: command-line name → a fresh [`ContinualLearner`].
//!
//! Two families: the PSNN methods (`psnn::`) and the ANN (FC + LSTM) baselines (`ann::`).

use crate::ann::AnnConfig;
use crate::learner::ContinualLearner;
use crate::psnn::{PsnnConfig, PsnnJoint, PsnnNaive, PsnnVcl};

/// Every method name [`build`] knows, in the order of the paper's Table II (lower bounds, CL
/// methods, upper bounds).
pub const NAMES: &[&str] = &[
    "ann-naive",
    "psnn-naive",
    "ann-ewc",
    "ann-si",
    "ann-lwf",
    "ann-vcl",
    "psnn-vcl",
    "ann-jt",
    "psnn-jt",
];

/// Table II's group of a method: `Lower Bounds`, `CL Methods` or `Upper Bounds`.
pub fn group(name: &str) -> &'static str {
    if name.ends_with("-naive") {
        "Lower Bounds"
    } else if name.ends_with("-jt") {
        "Upper Bounds"
    } else {
        "CL Methods"
    }
}

/// Settings shared by all methods (the protocol's) plus each family's own.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodConfig {
    /// Epochs per task (paper: 50).
    pub epochs: usize,
    /// Mini-batch size (paper: 20).
    pub batch_size: usize,
    /// Adam learning rate (paper: 1e-3).
    pub lr: f32,
    /// PSNN / PSNN-VCL hyper-parameters (its `epochs`, `batch_size` and `adam.lr` are overridden by
    /// the three protocol fields above).
    pub psnn: PsnnConfig,
    /// ANN baseline hyper-parameters (its `epochs`, `batch` and `lr` are overridden likewise).
    pub ann: AnnConfig,
}

impl Default for MethodConfig {
    fn default() -> Self {
        Self {
            epochs: 50,
            batch_size: 20,
            lr: 1e-3,
            psnn: PsnnConfig::default(),
            ann: AnnConfig::default(),
        }
    }
}

impl MethodConfig {
    /// The PSNN configuration with the protocol fields applied.
    pub fn psnn_config(&self) -> PsnnConfig {
        let mut c = self.psnn.clone();
        c.epochs = self.epochs;
        c.batch_size = self.batch_size;
        c.adam.lr = self.lr;
        c
    }

    /// The ANN configuration with the protocol fields applied.
    pub fn ann_config(&self) -> AnnConfig {
        let mut c = self.ann.clone();
        c.epochs = self.epochs;
        c.batch = self.batch_size;
        c.lr = self.lr;
        c
    }

    /// Everything that determines a run of `name` (for the run cache): the protocol and that
    /// method family's own settings.
    pub fn fingerprint(&self, name: &str) -> String {
        if let Some(m) = crate::ann::Method::from_name(name) {
            self.ann_config().fingerprint(m)
        } else {
            format!("{:?}", self.psnn_config())
        }
    }
}

/// An unknown method name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownMethod(pub String);

impl std::fmt::Display for UnknownMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unknown method `{}` (known: {})",
            self.0,
            NAMES.join(", ")
        )
    }
}

impl std::error::Error for UnknownMethod {}

/// A fresh learner for `name`, seeded with `seed`.
pub fn build(
    name: &str,
    cfg: &MethodConfig,
    seed: u64,
) -> Result<Box<dyn ContinualLearner>, UnknownMethod> {
    Ok(match name {
        "psnn-naive" => Box::new(PsnnNaive::new(cfg.psnn_config(), seed)),
        "psnn-jt" => Box::new(PsnnJoint::new(cfg.psnn_config(), seed)),
        "psnn-vcl" => Box::new(PsnnVcl::new(cfg.psnn_config(), seed)),
        _ => crate::ann::build_learner(name, &cfg.ann_config(), seed)
            .ok_or_else(|| UnknownMethod(name.to_string()))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_name_builds_and_reports_its_name() {
        for &n in NAMES {
            let l = build(n, &MethodConfig::default(), 1).unwrap();
            assert_eq!(l.name(), n);
        }
        let e = build("psnn-ewc", &MethodConfig::default(), 1)
            .err()
            .unwrap();
        assert!(e.to_string().contains("psnn-naive"));
    }

    #[test]
    fn paper_parameter_counts() {
        let c = MethodConfig::default();
        assert_eq!(build("psnn-naive", &c, 1).unwrap().trunk_params(), 36_352);
        assert_eq!(build("psnn-jt", &c, 1).unwrap().trunk_params(), 36_352);
        assert_eq!(build("psnn-vcl", &c, 1).unwrap().trunk_params(), 72_704);
        // The paper's 0.152 M / 0.304 M for the FC + LSTM trunk.
        let ann = build("ann-naive", &c, 1).unwrap().trunk_params();
        assert_eq!((ann as f64 / 1e6 * 1000.0).round() / 1000.0, 0.152, "{ann}");
        let vcl = build("ann-vcl", &c, 1).unwrap().trunk_params();
        assert_eq!(vcl, 2 * ann);
    }
}
