//! The method registry: a [`MethodId`] → a fresh learner of its family.
//!
//! Two families: the PSNN methods (`psnn::`) and the ANN (FC + LSTM) baselines (`ann::`). A
//! [`Learner`] says which one it holds, so the runner can export a PSNN and evaluate it through
//! psnn-core without asking the learner trait about families.

use std::ops::{Deref, DerefMut};

use psnn_ann::{AnnConfig, AnnLearner};
use psnn_cl::learner::ContinualLearner;
use psnn_cl::method::{Family, MethodId};
use psnn_spiking::{PsnnConfig, PsnnLearner, PsnnStrategy};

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

    /// Everything that determines a run of `method` (for the run cache): the protocol and that
    /// method family's own settings.
    pub fn fingerprint(&self, method: MethodId) -> String {
        match method.family() {
            Family::Ann => self.ann_config().fingerprint(method.strategy()),
            Family::Psnn => format!("{:?}", self.psnn_config()),
        }
    }
}

/// A fresh learner of either family.
pub enum Learner {
    /// A PSNN method (exportable to psnn-core).
    Psnn(PsnnLearner),
    /// An ANN baseline.
    Ann(AnnLearner),
}

impl Deref for Learner {
    type Target = dyn ContinualLearner;

    fn deref(&self) -> &Self::Target {
        match self {
            Learner::Psnn(l) => l,
            Learner::Ann(l) => l,
        }
    }
}

impl DerefMut for Learner {
    fn deref_mut(&mut self) -> &mut Self::Target {
        match self {
            Learner::Psnn(l) => l,
            Learner::Ann(l) => l,
        }
    }
}

/// A fresh learner for `method`, seeded with `seed`.
pub fn build(method: MethodId, cfg: &MethodConfig, seed: u64) -> Learner {
    match method.family() {
        Family::Psnn => {
            let strategy = PsnnStrategy::of(method.strategy())
                .expect("MethodId has PSNN methods only for strategies the PSNN implements");
            Learner::Psnn(PsnnLearner::new(strategy, cfg.psnn_config(), seed))
        }
        Family::Ann => Learner::Ann(AnnLearner::new(method.strategy(), &cfg.ann_config(), seed)),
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
