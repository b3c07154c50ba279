//! psnn-core: probabilistic LIF inference (PSNN / PSNN-VCL) for tactile microcontrollers.
//!
//! `no_std`, no heap, no `unsafe`; builds for `thumbv7em-none-eabihf` (Cortex-M4F: f32 or fixed point)
//! and `thumbv6m-none-eabi` (Cortex-M0/M0+: fixed point, integer operations only). The network is the
//! one of "Probabilistic Spiking Neural Network for Robotic Tactile Continual Learning" (PSNN-VCL); the
//! trainer (`psnn-train`) calls this crate's neuron, so a model behaves on the device exactly as it did
//! when it was trained.
//!
//! # Quick start: from flash to a prediction
//!
//! Decode the model once (zero-copy: the weights stay where the bytes are), bind an [`Engine`] to it,
//! call [`Engine::step`] once per sensor frame with the channels that spiked, read the prediction at
//! any time:
//!
//! ```
//! use psnn_core::{Engine, Mode, Model, I16F16};
//!
//! /// The model file at a 4-aligned address (then the engine reads its arrays as words).
//! #[repr(C, align(4))]
//! struct Aligned<T: ?Sized>(T);
//! static MODEL: &Aligned<[u8]> =
//!     &Aligned(*include_bytes!("../../firmware/assets/model-fixed.psnn"));
//!
//! // 156 taxel channels → 128 → 128 → task heads of 20, 36 and 2 classes, fixed point.
//! let model = Model::decode(&MODEL.0)?;
//! // Capacities: 2 trunk layers of ≤ 128 neurons, heads of ≤ 36 classes (≈ 1.7 KB of state).
//! let mut engine: Engine<'_, I16F16, 2, 128, 36> = Engine::new(&model, 0, Mode::Stochastic, 7)?;
//! for frame in 0..150u16 {
//!     // The channels that spiked in this frame, strictly ascending (from the sensor's encoder).
//!     let active = [frame % 78, 78 + frame % 78];
//!     engine.step(&active)?;
//! }
//! let class = engine.prediction(); // argmax of the head's spike counts so far
//! assert!(class < 20);
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
//!
//! `examples/sensor_loop.rs` runs this loop over the recorded windows of the firmware assets
//! (`cargo run -p psnn-core --example sensor_loop`). On a microcontroller, build the engine in place
//! ([`Engine::unloaded`] + [`Engine::load`], [`Model::decode_in_place`]) to keep one copy on the stack;
//! `firmware/` is a complete Cortex-M program under QEMU with its measured cost per step.
//!
//! # The crate, top-down
//!
//! 1. **Neuron** ([`lif`]): Eq. 1 membrane `u(t) = τ·u(t−1)·(1 − o(t−1)) + I(t)`, the escape noise
//!    `σ_i(t) = max(sqrt(σ₀² + Σ_j σ²_ij·o_j(t)), σ_floor)` (Alg. 1 line 9 with a base term), Eq. 4
//!    `ρ = 1/(1 + e^−(u−V_th)/σ)` and Eq. 5 `o ~ Bernoulli(ρ)`; in f32 and in fixed point ([`lif::fixed`]).
//!    The engine draws first and decides nearly every spike exactly without ρ ([`lif::stochastic_spike`],
//!    [`lif::SigmaRange`], [`lif::fixed::SigmaRange`]): the same spikes, no exp/√ for nearly every neuron.
//! 2. **Random stream** ([`rng`]): xoshiro128++, one `next_u32` per neuron per step, stochastic mode only.
//! 3. **Layer and network** ([`engine`]): event-driven — a step touches only the weight rows of the inputs
//!    that spiked, so its cost follows the spike count; hidden layers pass on their spike lists.
//!    The head's spike counts give logits `λ·Σ_t o(t)`, a prediction (argmax) and softmax probabilities.
//! 4. **Model format** ([`model`], `FORMAT.md`): postcard body between a magic/version header and a CRC-32,
//!    f32 or fixed-point (8-bit weights, 4-bit variance codes), decoded zero-copy from flash.
//! 5. **Streaming API** ([`engine::Engine`]): `reset`, `step` once per timestep, an anytime prediction,
//!    a whole-window `classify`, and K-pass Monte-Carlo voting ([`mc`]) with predictive entropy.
//!
//! # Core contract
//!
//! The operation order and random stream that the trainer's forward pass and this engine share, so
//! that the same weights, inputs and seed give the same potentials and spikes bit for bit (tested
//! against the trainer in `tests/tests/trainer_core_agree.rs` and against a dense rewrite of the rule
//! in `engine::tests`). For one sample pass:
//!
//! 1. **One stream per pass**: a [`rng::Xoshiro128PlusPlus`] seeded with `seed_from_u64(seed)`
//!    (SplitMix64 expansion) at the start of the pass ([`Engine::reset`]).
//! 2. **Time-major**: timestep `t = 0, 1, …`; within a step the layers in order — trunk layer 1, 2, …,
//!    then the selected head. A layer's input is the list of channels active at `t` (first layer) or the
//!    previous layer's neurons that spiked at this same `t`, ascending.
//! 3. **Per layer, per neuron `i` in index order**:
//!    - current `I_i = ((0 + μ_{j₁,i}) + μ_{j₂,i}) + …` over the active inputs `j₁ < j₂ < …` in
//!      ascending order (f32 additions, left to right; fixed point: the exact integer sum of the codes,
//!      then [`lif::fixed::current_from_codes`]); for a VCL layer the variance sum `Σσ²` the same way;
//!    - `u_i ← lif::membrane(u_i, o_i(t−1), τ, I_i)` (reset to 0 if the neuron spiked at `t − 1`);
//!    - stochastic rule: exactly **one** `next_u32` per neuron, drawn in index order, and
//!      `o_i = bernoulli_spike(firing_probability(u_i, V_th, escape_sigma(σ₀, Σσ², σ_floor)), r)`
//!      ([`lif`]; fixed point: the same composition in [`lif::fixed`]). The engine's shortcuts
//!      ([`lif::stochastic_spike`], the two `SigmaRange`s) return this value exactly, so the
//!      composition is the definition;
//!    - deterministic rule: `o_i = [u_i ≥ V_th]`, and **no** draw.
//! 4. **Output**: the head's spike counts since the reset; logits `λ·count`.
//!
//! # Numeric contract
//!
//! What a model may contain ([`NeuronParams::is_valid`], checked by [`Model::decode`] and by the
//! encoder): every weight `|w| ≤ 2¹⁶` ([`MAX_MAGNITUDE`]); every variance `0 ≤ σ² ≤ 2¹⁶`; `τ ∈ [0, 1]`;
//! `|V_th| ≤ 2¹⁶`, `|λ| ≤ 2¹⁶`; `σ₀, σ_floor ∈ [0, 2¹⁶]` with the larger at least `2⁻²⁰`
//! ([`MIN_SIGMA`]); layer widths below 2¹⁶ ([`model::MAX_WIDTH`]); NaN and ±∞ nowhere. Fixed-point
//! files: τ in `[0, 1]`, σ₀, σ_floor `≥ 0`, weight shifts `≤ 24` (their codes and Q16.16 fields are
//! bounded by construction). A file outside the contract is a [`DecodeError`], never a model.
//!
//! Why no input window, of any length, can then make a potential, σ or probability non-finite in f32:
//! - *Currents*: at most `n < 2¹⁶` weights of magnitude `≤ 2¹⁶` are added (rounded sums grow by at
//!   most a factor `(1 + 2⁻²⁴)` per addition), so `|I| ≤ I_max < 2³³`.
//! - *Potentials*: with `0 ≤ τ ≤ 1`, `|fl(τ·u)| ≤ |u|`, and rounding is monotone, so `|u(t)| ≤ M_t`
//!   with `M_{t+1} = fl(M_t + I_max)`. Once `M_t ≥ 2²⁶·I_max`, half an ulp of `M_t` exceeds `I_max`, so
//!   `fl(M_t + I_max) = M_t`: the bound stops growing, and `|u| ≤ 2²⁷·I_max < 2⁶⁰` at every step.
//! - *σ*: `σ² = max(σ₀² + Σσ², σ_floor²) ≤ 2³² + 2¹⁶·2¹⁶·(1 + 2⁻⁸) < 2³⁴` and `σ ≥ 2⁻²⁰` (so `σ² ≥ 2⁻⁴⁰`,
//!   a normal number): σ is finite and positive.
//! - *ρ*: `|u − V_th| < 2⁶¹`, so `z = (u − V_th)/σ` is finite (`< 2⁸¹`); `e^−z` is finite or `+∞`, and
//!   `1/(1 + e^−z)` lies in `[0, 1]` (0 for `+∞`). Logits `λ·count` are below `2³²`; the softmax
//!   subtracts the largest logit, so every `e^x ≤ 1` and the sum is `≥ 1`.
//!
//! The fixed path never overflows: code sums are exact in `i32` (`< 2¹⁶` codes of magnitude `≤ 128`),
//! `τ·u` is an exact product for `τ ∈ [0, 1]`, and every other step saturates or is bounded in its
//! documentation ([`lif::fixed`]). `engine::tests_contract` tests both claims on random models at the
//! bounds (long windows, every input active, overflow checks on) and the refusal of models just
//! outside them.
//!
//! # Features
//!
//! - `fast-math`: micromath's `exp` on the f32 path (faster, not bit-identical to the trainer; measured
//!   error bound in [`lif::fast`]).
//! - `defmt`: `defmt::Format` for the error types and the `Mode` and `Numeric` enums.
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
