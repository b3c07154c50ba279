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

pub use config::AnnConfig;
pub use learner::AnnLearner;
pub use trunk::{TrunkCache, TrunkShape};
