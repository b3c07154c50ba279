//! The paper's ANN baselines: FC(156→128, ReLU) → LSTM(128) → one linear head per task on the last
//! hidden state, trained with BPTT, and the continual-learning strategies compared against PSNN-VCL:
//! ANN-NAIVE, ANN-EWC, ANN-SI, ANN-LwF, ANN-VCL and the joint-training upper bound ANN-JT.

pub mod config;
pub mod ewc;
pub mod head;
pub mod learner;
pub mod si;
#[cfg(test)]
mod tests;
pub mod trunk;
pub mod vcl;

pub use config::{AnnConfig, Method};
pub use learner::AnnLearner;
pub use trunk::{TrunkCache, TrunkShape};

use crate::learner::ContinualLearner;

/// The ANN learner for a method name (`ann-naive`, `ann-ewc`, `ann-si`, `ann-lwf`, `ann-vcl`,
/// `ann-jt`), or `None` for any other name.
pub fn build_learner(name: &str, cfg: &AnnConfig, seed: u64) -> Option<Box<dyn ContinualLearner>> {
    Method::from_name(name)
        .map(|m| Box::new(AnnLearner::new(m, cfg, seed)) as Box<dyn ContinualLearner>)
}
