//! psnn-train: the host side of psnn — tactile continual-learning data, training (PSNN, PSNN-VCL and
//! the ANN baselines), continual-learning metrics, and export of models that `psnn-core` runs.
#![forbid(unsafe_code)]

pub mod cache;
pub mod experiment;
pub mod firmware;
pub mod methods;
pub mod parallel;
pub mod report;
