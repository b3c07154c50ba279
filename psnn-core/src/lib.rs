//! psnn-core: probabilistic LIF inference (PSNN / PSNN-VCL) for tactile microcontrollers.
//!
//! (Crate-level documentation is written top-down: neuron → layer → network → model format →
//! streaming API. See the modules.)
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod lif;
pub mod vectors;
