//! Neuron parameters shared by every layer of a network (paper Eq. 1–5).

use serde::{Deserialize, Serialize};

/// Parameters of the probabilistic LIF neuron, shared by all layers and heads of a model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NeuronParams {
    /// Membrane decay τ of Eq. 1 (`u(t) = τ·u(t−1)·(1 − o(t−1)) + I(t)`).
    pub tau: f32,
    /// Firing threshold V_th of Eq. 4.
    pub v_th: f32,
    /// Logit scale λ: `logit_c = λ·Σ_t o_c(t)` (softmax temperature of the head's spike counts).
    pub lambda: f32,
    /// σ₀: a point-estimate model's constant escape noise, and the base term of VCL's
    /// `σ_i(t) = max(sqrt(σ₀² + Σ_j σ²_ij·o_j(t)), σ_floor)`.
    pub base_sigma: f32,
    /// Lower bound of σ_i(t), so a neuron with silent inputs and σ₀ = 0 never divides by zero.
    pub sigma_floor: f32,
}

impl NeuronParams {
    /// True when every field is finite and `tau`, `base_sigma`, `sigma_floor` are non-negative.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        let all = [
            self.tau,
            self.v_th,
            self.lambda,
            self.base_sigma,
            self.sigma_floor,
        ];
        all.iter().all(|x| x.is_finite())
            && self.tau >= 0.0
            && self.base_sigma >= 0.0
            && self.sigma_floor >= 0.0
    }
}
