//! psnn-ann: the paper's ANN baselines — FC(156→128, ReLU) → LSTM(128) → one linear head per task
//! on the last hidden state, trained with BPTT, and the continual-learning strategies compared
//! against PSNN-VCL: ANN-NAIVE, ANN-EWC, ANN-SI, ANN-LwF, ANN-VCL and the joint-training upper bound
//! ANN-JT, all one [`AnnLearner`] with a [`psnn_cl::Strategy`].
//!
//! The crate depends on psnn-cl, psnn-kernels and psnn-data only: it cannot reach psnn-core or the
//! spiking family, so nothing they change can change an ANN result.
#![forbid(unsafe_code)]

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

psnn_build::code_version!(psnn_cl, psnn_data, psnn_kernels);
