//! psnn-core: probabilistic LIF inference (PSNN / PSNN-VCL) for tactile microcontrollers.
//!
//! `no_std`, no heap, no `unsafe`. Read top-down:
//!
//! 1. **Neuron** ([`lif`]): Eq. 1 membrane `u(t) = τ·u(t−1)·(1 − o(t−1)) + I(t)`, the escape noise
//!    `σ_i(t) = max(sqrt(σ₀² + Σ_j σ²_ij·o_j(t)), σ_floor)` (Alg. 1 line 9 with a base term), Eq. 4
//!    `ρ = 1/(1 + e^−(u−V_th)/σ)` and Eq. 5 `o ~ Bernoulli(ρ)`; in f32 and in fixed point ([`lif::fixed`]).
//!    The engine draws first and decides most spikes exactly without ρ ([`lif::stochastic_spike`],
//!    [`lif::SigmaRange`], [`lif::fixed::FarBelow`]): the same spikes, no exp/√ for nearly every neuron.
//! 2. **Random stream** ([`rng`]): xoshiro128++, one `next_u32` per neuron per step, stochastic mode only.
//! 3. **Layer and network** ([`engine`]): event-driven — a step touches only the weight rows of the inputs
//!    that spiked, so its cost follows the spike count; hidden layers pass on their spike lists.
//!    The head's spike counts give logits `λ·Σ_t o(t)`, a prediction (argmax) and softmax probabilities.
//! 4. **Model format** ([`model`], `FORMAT.md`): postcard body between a magic/version header and a CRC-32,
//!    f32 or fixed-point (8-bit weights, 4-bit variance codes), decoded zero-copy from flash.
//! 5. **Streaming API** ([`engine::Engine`]): `reset`, `step` once per timestep, an anytime prediction,
//!    a whole-window `classify`, and K-pass Monte-Carlo voting ([`mc`]) with predictive entropy.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod crc;
pub mod engine;
pub mod lif;
pub mod mc;
pub mod model;
mod params;
pub mod rng;
#[cfg(test)]
mod testutil;
pub mod vectors;

pub use engine::{Engine, EngineError, Mode, Potential, StepError, Window};
/// The fixed path's Q16.16 (potentials, parameters) and Q8.24 (variances, probabilities) types.
pub use fixed::types::{I16F16, U8F24};
pub use model::{DecodeError, EncodeError, LayerParts, Model, ModelParts, Numeric};
pub use params::{NeuronParams, MAX_MAGNITUDE, MIN_SIGMA};
