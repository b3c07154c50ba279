//! The method registry: a [`MethodId`] → a fresh learner of its family.
//!
//! Two families: the PSNN methods (psnn-spiking) and the ANN (FC + LSTM) baselines (psnn-ann). A
//! [`Learner`] says which one it holds, so the runner can export a PSNN and evaluate it through
//! psnn-core without asking the learner trait about families.

use std::ops::{Deref, DerefMut};

use psnn_ann::{AnnConfig, AnnLearner};
use psnn_cl::learner::ContinualLearner;
use psnn_cl::method::{Family, MethodId, Strategy};
use psnn_spiking::{PsnnConfig, PsnnLearner, PsnnStrategy};
use serde::Serialize;
use serde_json::Value;

/// Settings shared by all methods (the protocol's) plus each family's own.
#[derive(Clone, Debug, PartialEq, Serialize)]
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

    /// Everything a run of `method` reads, as JSON (for the run cache): its family's configuration
    /// with the protocol applied; for an ANN method without the other strategies' knobs
    /// ([`AnnConfig::own_knobs`]).
    pub fn fingerprint(&self, method: MethodId) -> Value {
        match method.family() {
            Family::Psnn => json_of(&self.psnn_config()),
            Family::Ann => {
                let mut v = json_of(&self.ann_config());
                if let Value::Object(fields) = &mut v {
                    for other in Strategy::ALL
                        .into_iter()
                        .filter(|&s| s != method.strategy())
                    {
                        for knob in AnnConfig::own_knobs(other) {
                            fields.remove(*knob);
                        }
                    }
                }
                v
            }
        }
    }
}

/// `value` as JSON, through its text form so that f32 settings read as written (`0.001`, not their
/// f64 widening `0.0010000000474974513`).
fn json_of(value: &impl Serialize) -> Value {
    let text = serde_json::to_string(value).expect("configurations serialise");
    serde_json::from_str(&text).expect("serde_json reads what it writes")
}

/// A fresh learner of either family (boxed: both are a few hundred bytes of buffers and settings).
pub enum Learner {
    /// A PSNN method (exportable to psnn-core).
    Psnn(Box<PsnnLearner>),
    /// An ANN baseline.
    Ann(Box<AnnLearner>),
}

impl Deref for Learner {
    type Target = dyn ContinualLearner;

    fn deref(&self) -> &Self::Target {
        match self {
            Learner::Psnn(l) => &**l,
            Learner::Ann(l) => &**l,
        }
    }
}

impl DerefMut for Learner {
    fn deref_mut(&mut self) -> &mut Self::Target {
        match self {
            Learner::Psnn(l) => &mut **l,
            Learner::Ann(l) => &mut **l,
        }
    }
}

/// A fresh learner for `method`, seeded with `seed`.
pub fn build(method: MethodId, cfg: &MethodConfig, seed: u64) -> Learner {
    match method.family() {
        Family::Psnn => {
            let strategy = PsnnStrategy::of(method.strategy())
                .expect("MethodId has PSNN methods only for strategies the PSNN implements");
            Learner::Psnn(Box::new(PsnnLearner::new(
                strategy,
                cfg.psnn_config(),
                seed,
            )))
        }
        Family::Ann => Learner::Ann(Box::new(AnnLearner::new(
            method.strategy(),
            &cfg.ann_config(),
            seed,
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_builds_a_learner_of_its_family_and_name() {
        for m in MethodId::ALL {
            let l = build(m, &MethodConfig::default(), 1);
            assert_eq!(l.name(), m.name());
            assert_eq!(l.is_joint(), m.is_joint());
            assert_eq!(matches!(l, Learner::Psnn(_)), m.family() == Family::Psnn);
        }
    }

    #[test]
    fn paper_parameter_counts() {
        let c = MethodConfig::default();
        let trunk = |m| build(m, &c, 1).trunk_params();
        assert_eq!(trunk(MethodId::PSNN_NAIVE), 36_352);
        assert_eq!(trunk(MethodId::PSNN_JT), 36_352);
        assert_eq!(trunk(MethodId::PSNN_VCL), 72_704);
        // The paper's 0.152 M / 0.304 M for the FC + LSTM trunk.
        let ann = trunk(MethodId::ANN_NAIVE);
        assert_eq!((ann as f64 / 1e6 * 1000.0).round() / 1000.0, 0.152, "{ann}");
        assert_eq!(trunk(MethodId::ANN_VCL), 2 * ann);
    }
}
