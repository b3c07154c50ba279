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
        all.iter().all(|&x| finite_bits(x))
            && nonneg_bits(self.tau)
            && nonneg_bits(self.base_sigma)
            && nonneg_bits(self.sigma_floor)
    }
}

// Bit tests instead of float comparisons, so decoding links no soft-float routine on an FPU-less core.

/// `x` is neither infinite nor NaN.
pub(crate) fn finite_bits(x: f32) -> bool {
    x.to_bits() & 0x7F80_0000 != 0x7F80_0000
}

/// `x` is finite and `≥ 0` (−0 included).
pub(crate) fn nonneg_bits(x: f32) -> bool {
    let b = x.to_bits();
    finite_bits(x) && (b >> 31 == 0 || b == 0x8000_0000)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bit_tests_match_float_semantics() {
        for x in [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::MAX,
            f32::MIN,
            1e-45,
        ] {
            assert_eq!(finite_bits(x), x.is_finite(), "{x}");
            assert_eq!(nonneg_bits(x), x >= 0.0, "{x}");
        }
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -f32::NAN] {
            assert!(!finite_bits(x) && !nonneg_bits(x));
        }
    }
}
