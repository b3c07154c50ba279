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
    /// True when the parameters are inside the engine's numeric contract (crate docs, "Numeric
    /// contract"): `τ ∈ [0, 1]`; `|V_th|`, `|λ|` at most [`MAX_MAGNITUDE`]; `σ₀`, `σ_floor` in
    /// `[0, MAX_MAGNITUDE]` with at least one of them `≥ 2⁻²⁰` ([`MIN_SIGMA`]). NaN and ±∞ are outside.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        let unit = nonneg_bits(self.tau) && magnitude_bits(self.tau) <= 1.0f32.to_bits();
        let sigma_ok = |x: f32| nonneg_bits(x) && within_bits(x);
        unit && within_bits(self.v_th)
            && within_bits(self.lambda)
            && sigma_ok(self.base_sigma)
            && sigma_ok(self.sigma_floor)
            && (magnitude_bits(self.base_sigma) >= MIN_SIGMA.to_bits()
                || magnitude_bits(self.sigma_floor) >= MIN_SIGMA.to_bits())
    }
}

/// Largest magnitude of a weight, a weight variance, `V_th`, `λ`, `σ₀` and `σ_floor` in a model (2¹⁶):
/// the numeric contract's bound (crate docs).
pub const MAX_MAGNITUDE: f32 = 65_536.0;

/// The smaller of `σ₀` and `σ_floor` may be 0, the larger must be at least `2⁻²⁰`, so that every σ² of
/// the f32 path is a normal number `≥ 2⁻⁴⁰` (crate docs, "Numeric contract").
pub const MIN_SIGMA: f32 = 9.536_743e-7; // 2⁻²⁰

/// `|x|` as bits (NaN and ±∞ above every finite value).
pub(crate) fn magnitude_bits(x: f32) -> u32 {
    x.to_bits() & 0x7FFF_FFFF
}

/// `|x| ≤ MAX_MAGNITUDE` (false for NaN and ±∞).
pub(crate) fn within_bits(x: f32) -> bool {
    magnitude_bits(x) <= MAX_MAGNITUDE.to_bits()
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
            assert!(!finite_bits(x) && !nonneg_bits(x) && !within_bits(x));
        }
        for (x, within) in [
            (65_536.0f32, true),
            (-65_536.0, true),
            (65_536.01, false),
            (-1e30, false),
            (0.0, true),
            (-0.0, true),
        ] {
            assert_eq!(within_bits(x), within, "{x}");
        }
        assert_eq!(MIN_SIGMA, 2f32.powi(-20));
    }
}
