//! The probabilistic LIF neuron of the paper (Eq. 1–5, Alg. 1 lines 9–14), as scalar kernels.
//!
//! These functions are **the one definition** of the neuron: the f32 inference path of this crate
//! and the trainer in `psnn-train` both call them, so the two cannot drift apart.

/// Membrane update, Eq. 1: `u(t) = τ·u(t−1)·(1 − o(t−1)) + I(t)`.
///
/// The reset is multiplicative: a neuron that spiked at `t−1` starts from zero.
#[inline(always)]
#[must_use]
pub fn membrane(u_prev: f32, spiked_prev: bool, tau: f32, current: f32) -> f32 {
    let kept = if spiked_prev { 0.0 } else { tau * u_prev };
    kept + current
}

/// Escape-noise scale, Alg. 1 line 9 with a base term:
/// `σ_i(t) = max(sqrt(σ₀² + Σ_j σ²_w,ij·o_j(t)), σ_floor)`.
///
/// `var_sum` is `Σ_j σ²_w,ij·o_j(t)` (o is binary, so `o² = o`). `base_sigma` σ₀ is the point-estimate
/// network's constant noise; with `σ₀ = 0` this is exactly the paper's line 9, and `sigma_floor`
/// keeps a neuron whose inputs are all silent from dividing by zero.
#[inline(always)]
#[must_use]
pub fn escape_sigma(base_sigma: f32, var_sum: f32, sigma_floor: f32) -> f32 {
    let s = libm::sqrtf(base_sigma * base_sigma + var_sum);
    if s > sigma_floor {
        s
    } else {
        sigma_floor
    }
}

/// Firing probability, Eq. 4: `ρ = 1 / (1 + exp(−(u − V_th)/σ))`.
#[inline(always)]
#[must_use]
pub fn firing_probability(u: f32, v_th: f32, sigma: f32) -> f32 {
    let z = (u - v_th) / sigma;
    1.0 / (1.0 + libm::expf(-z))
}

/// Bernoulli draw, Eq. 5, from one 32-bit PRNG output: spike iff `U < ρ` with
/// `U = (r >> 8)·2⁻²⁴` uniform on `[0, 1)` with 24-bit resolution (exact in f32).
#[inline(always)]
#[must_use]
pub fn bernoulli_spike(rho: f32, r: u32) -> bool {
    ((r >> 8) as f32) * (1.0 / 16_777_216.0) < rho
}

/// Deterministic firing rule: fire iff `ρ ≥ ½`, i.e. iff `u ≥ V_th` (independent of σ).
#[inline(always)]
#[must_use]
pub fn deterministic_spike(u: f32, v_th: f32) -> bool {
    u >= v_th
}
