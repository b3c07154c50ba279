//! The probabilistic LIF neuron of the paper (Eq. 1–5, Alg. 1 lines 9–14), as scalar kernels.
//!
//! These functions are **the one definition** of the neuron: the f32 inference path of this crate
//! and the trainer in `psnn-train` both call them, so the two cannot drift apart.
//! [`fixed`] is the same neuron in integer arithmetic; [`fast`] swaps libm for micromath's
//! approximations (feature `fast-math`, with a measured error bound).

mod decide;
pub mod f32math;
pub mod fixed;
mod slices;

pub use slices::{escape_sigmas, firing_probabilities};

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
/// The root is [`f32math::sqrt`] (≤ 1 ulp, FPU-only, same bits on every target).
#[inline(always)]
#[must_use]
pub fn escape_sigma(base_sigma: f32, var_sum: f32, sigma_floor: f32) -> f32 {
    let s = f32math::sqrt(base_sigma * base_sigma + var_sum);
    if s > sigma_floor {
        s
    } else {
        sigma_floor
    }
}

/// Firing probability, Eq. 4: `ρ = 1 / (1 + exp(−(u − V_th)/σ))`.
///
/// The exponential is [`f32math::exp`] (single precision only, ≤ 2 ulp): ρ is exactly 0 for
/// `z < −88.72` (e^−z = ∞), exactly 1 for `z > 87.33` (e^−z = 0), and monotone in `u`.
#[inline(always)]
#[must_use]
pub fn firing_probability(u: f32, v_th: f32, sigma: f32) -> f32 {
    let z = (u - v_th) / sigma;
    1.0 / (1.0 + f32math::exp(-z))
}

/// Bernoulli draw, Eq. 5, from one 32-bit PRNG output: spike iff `U < ρ` with
/// `U = (r >> 8)·2⁻²⁴` uniform on `[0, 1)` with 24-bit resolution (exact in f32).
#[inline(always)]
#[must_use]
pub fn bernoulli_spike(rho: f32, r: u32) -> bool {
    ((r >> 8) as f32) * (1.0 / 16_777_216.0) < rho
}

/// The whole stochastic rule from the raw inputs, **exactly**
/// `bernoulli_spike(firing_probability(u, v_th, escape_sigma(base_sigma, var_sum, sigma_floor)), r)`
/// for every input, but usually without the root, the exponential and the second division.
///
/// The draw is known before ρ, and for most neurons it lies far from ρ: from `w = (u − V_th)²/σ²`
/// alone (σ² = `max(σ₀² + var_sum, σ_floor²)`, no root) a table gives rigorous bounds on the f32 ρ
/// that the exact composition would compute, and only a draw inside the bounds (≈ 1 % of them) takes
/// the exact route. How the bounds are built and why they hold: `lif/decide.rs`; the tests compare both
/// routes bin by bin and on random inputs. The trainer, which needs ρ itself, calls the composition.
#[inline(always)]
#[must_use]
pub fn stochastic_spike(
    u: f32,
    v_th: f32,
    base_sigma: f32,
    var_sum: f32,
    sigma_floor: f32,
    r: u32,
) -> bool {
    let d = u - v_th;
    let s2 = base_sigma * base_sigma + var_sum;
    let f2 = sigma_floor * sigma_floor;
    let s2 = if s2 > f2 { s2 } else { f2 };
    if s2 >= decide::MIN_S2 {
        if let Some(o) = decide::decide((d * d) / s2, d < 0.0, r >> 8) {
            return o;
        }
    }
    exact_stochastic_spike(u, v_th, base_sigma, var_sum, sigma_floor, r)
}

/// [`stochastic_spike`] before the variance sum is known, for one layer step: [`SigmaRange::decide`]
/// gives `Some(o)` when `o` is its result for **every** `var_sum` in `[0, var_bound]` (then the sum need
/// not be computed at all), `None` otherwise.
///
/// A VCL layer's variance sums are small next to σ₀² (σ² moves by ≈ 1 % in the trained model), so the
/// range of `w = (u − V_th)²/σ²` is narrow and nearly every draw is decided. Sound because σ², hence `w`
/// and its table bin, is monotone in `var_sum` and the bin bounds are monotone in `w` (`lif/decide.rs`).
/// The two divisions become multiplications by reciprocals computed once, rounded outward by 2⁻²⁰
/// so that they still bound the exact route's `w` from below and above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaRange {
    v_th: f32,
    inv_min: f32,
    inv_max: f32,
    usable: bool,
    /// Potentials `u ≤ u_far` are far below threshold: every `w` of theirs is in a bin whose `A_hi` is at
    /// most `u24_far` (−∞: shortcut off).
    u_far: f32,
    u24_far: u32,
}

impl SigmaRange {
    /// The range for threshold `v_th` and variance sums in `[0, var_bound]` (`var_bound = 0` for a
    /// point-estimate layer).
    #[must_use]
    pub fn new(v_th: f32, base_sigma: f32, var_bound: f32, sigma_floor: f32) -> Self {
        let b2 = base_sigma * base_sigma;
        let f2 = sigma_floor * sigma_floor;
        let (lo, hi) = (b2 + 0.0, b2 + var_bound);
        let s2_lo = if lo > f2 { lo } else { f2 };
        let s2_hi = if hi > f2 { hi } else { f2 };
        let mut range = SigmaRange {
            v_th,
            inv_min: (1.0 / s2_hi) * (1.0 - 1.0 / 1_048_576.0),
            inv_max: (1.0 / s2_lo) * (1.0 + 1.0 / 1_048_576.0),
            usable: (decide::MIN_S2..=f32::MAX).contains(&s2_lo),
            u_far: f32::NEG_INFINITY,
            u24_far: u32::MAX,
        };
        // Far-below shortcut: a candidate u_far ≈ V_th − √(W/inv_min), kept only if the very operations
        // of `decide` map it to w ≥ W; every smaller u then does too (each rounded step is monotone).
        let w_far = decide::FAR_W;
        if range.usable && range.inv_min > 0.0 {
            let u_far = v_th - f32math::sqrt(w_far / range.inv_min) * (1.0 + 1.0 / 256.0);
            let d = u_far - v_th;
            if d < 0.0 && (d * d) * range.inv_min >= w_far {
                range.u_far = u_far;
                range.u24_far = decide::far_hi();
            }
        }
        range
    }

    /// `Some(stochastic_spike(u, v_th, σ₀, var_sum, σ_floor, r))` if that is the same for every
    /// `var_sum` in the range; `None` if the variance sum matters (or the inputs are special values).
    #[inline(always)]
    #[must_use]
    pub fn decide(&self, u: f32, r: u32) -> Option<bool> {
        // Exactly what `decide_range` answers for these u and draws, without computing w.
        if u <= self.u_far && (r >> 8) >= self.u24_far {
            return Some(false);
        }
        if !self.usable {
            return None;
        }
        let d = u - self.v_th;
        let dd = d * d;
        decide::decide_range(dd * self.inv_min, dd * self.inv_max, d < 0.0, r >> 8)
    }
}

/// The composition itself, out of line: it runs for ≈ 1 % of the draws.
#[inline(never)]
fn exact_stochastic_spike(
    u: f32,
    v_th: f32,
    base_sigma: f32,
    var_sum: f32,
    sigma_floor: f32,
    r: u32,
) -> bool {
    let sigma = escape_sigma(base_sigma, var_sum, sigma_floor);
    bernoulli_spike(firing_probability(u, v_th, sigma), r)
}

/// Deterministic firing rule: fire iff `ρ ≥ ½`, i.e. iff `u ≥ V_th` (independent of σ).
#[inline(always)]
#[must_use]
pub fn deterministic_spike(u: f32, v_th: f32) -> bool {
    u >= v_th
}

/// micromath's `exp` in [`firing_probability`], selected by the f32 engine when the `fast-math` feature
/// is on. Not bit-identical to the trainer: the test below measures `|ρ_fast − ρ_libm| < 2·10⁻³`.
/// σ keeps the exact root: micromath's `sqrt` is off by several percent (also asserted below).
pub mod fast {
    use micromath::F32Ext;

    pub use super::escape_sigma;

    /// [`super::firing_probability`] with micromath's `exp`.
    #[inline(always)]
    #[must_use]
    ///
    /// The exponent is clamped to `[−87, 88]`, inside micromath's range (beyond it its `exp` asserts in
    /// debug builds and returns arbitrary values in release builds); ρ there is 0 or 1 to f32 precision.
    pub fn firing_probability(u: f32, v_th: f32, sigma: f32) -> f32 {
        let z = (u - v_th) / sigma;
        // `max`/`min`, not `clamp`: NaN maps to a finite value instead of panicking.
        #[allow(clippy::manual_clamp)]
        let x = (-z).max(-87.0).min(88.0);
        1.0 / (1.0 + F32Ext::exp(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked trace, τ = 0.5, V_th = 1, I = 0.75 every step:
    /// u = 0.75, 0.375 + 0.75 = 1.125 (fires), reset → 0.75, 1.125 (fires).
    #[test]
    fn lif_trace_by_hand() {
        let mut u = 0.0;
        let mut o = false;
        let mut got = [(0.0f32, false); 4];
        for g in &mut got {
            u = membrane(u, o, 0.5, 0.75);
            o = deterministic_spike(u, 1.0);
            *g = (u, o);
        }
        assert_eq!(
            got,
            [(0.75, false), (1.125, true), (0.75, false), (1.125, true)]
        );
    }

    #[test]
    fn sigma_and_probability_known_answers() {
        assert_eq!(escape_sigma(0.3, 0.16, 0.01), 0.5);
        assert_eq!(escape_sigma(0.0, 0.0, 0.05), 0.05);
        assert_eq!(firing_probability(1.0, 1.0, 0.25), 0.5);
        let p = firing_probability(1.25, 1.0, 0.25);
        assert!((p - 0.731_058_6).abs() < 1e-6);
        // U = 0.5 exactly for r = 0x8000_0000: not < 0.5.
        assert!(!bernoulli_spike(0.5, 0x8000_0000));
        assert!(bernoulli_spike(0.5, 0x7FFF_FFFF));
        assert!(!bernoulli_spike(0.0, 0));
        assert!(bernoulli_spike(1.0, u32::MAX));
    }

    /// ρ against f64, monotone in u, exactly 0/1 at the extremes, never NaN for finite u and σ > 0.
    #[test]
    fn firing_probability_accuracy_and_monotonicity() {
        let mut prev = 0.0f32;
        let mut worst = 0.0f64;
        for i in -400_000..=400_000 {
            let u = i as f32 * 1e-4;
            let rho = firing_probability(u, 1.0, 0.25);
            assert!(!rho.is_nan() && (0.0..=1.0).contains(&rho), "u={u}");
            assert!(rho >= prev, "not monotone at u={u}");
            prev = rho;
            let z = (f64::from(u) - 1.0) / 0.25;
            worst = worst.max((f64::from(rho) - 1.0 / (1.0 + (-z).exp())).abs());
        }
        assert!(worst < 2e-7, "worst {worst}");
        assert_eq!(firing_probability(-1e6, 1.0, 0.01), 0.0);
        assert_eq!(firing_probability(1e6, 1.0, 0.01), 1.0);
        assert_eq!(firing_probability(f32::MAX, 0.0, 1e-3), 1.0);
        assert_eq!(firing_probability(f32::MIN, 0.0, 1e-3), 0.0);
        assert_eq!(firing_probability(1.0 + 25.0, 1.0, 0.25), 1.0);
    }

    /// The measured error bound of the `fast` kernels against libm.
    #[test]
    fn fast_math_error_bound() {
        let mut worst_rho = 0.0f32;
        for i in -4000..=4000 {
            let u = i as f32 / 1000.0;
            let d =
                (fast::firing_probability(u, 1.0, 0.25) - firing_probability(u, 1.0, 0.25)).abs();
            worst_rho = worst_rho.max(d);
        }
        let mut worst_sqrt = 0.0f32;
        for i in 1..=2000 {
            let v = i as f32 / 100.0;
            let exact = libm::sqrtf(v);
            worst_sqrt = worst_sqrt.max((micromath::F32Ext::sqrt(v) - exact).abs() / exact);
        }
        assert!(worst_rho < 2e-3, "rho error {worst_rho}");
        // (measured against this crate's exp/sqrt, which track f64 to ≤ 2 ulp)
        // Why σ does not use micromath: its sqrt is off by several percent.
        assert!(
            worst_sqrt > 0.01 && worst_sqrt < 0.07,
            "micromath sqrt rel error {worst_sqrt}"
        );
    }

    /// What `stochastic_spike` must equal.
    fn composed(u: f32, v_th: f32, b: f32, vs: f32, fl: f32, r: u32) -> bool {
        bernoulli_spike(firing_probability(u, v_th, escape_sigma(b, vs, fl)), r)
    }

    /// Draws at the edges of every decided range of the input's bin, plus a few others.
    fn edge_draws(u: f32, v_th: f32, b: f32, vs: f32, fl: f32) -> [u32; 10] {
        let d = u - v_th;
        let s2 = (b * b + vs).max(fl * fl);
        let [lo, hi] = decide::slot((d * d) / s2).map_or([0, 0], |k| decide::BOUNDS[k]);
        let top = 1u32 << 24;
        let c = |x: u32| x.min(top - 1) << 8 | 0xA5;
        [
            c(lo.saturating_sub(1)),
            c(lo),
            c(hi.saturating_sub(1)),
            c(hi),
            c(top - hi.min(top)).wrapping_sub(256),
            c(top - hi.min(top)),
            c(top - lo.max(1)),
            c(top - lo - 1 + u32::from(lo == 0)),
            0,
            u32::MAX,
        ]
    }

    fn assert_same(u: f32, v_th: f32, b: f32, vs: f32, fl: f32, r: u32) {
        assert_eq!(
            stochastic_spike(u, v_th, b, vs, fl, r),
            composed(u, v_th, b, vs, fl, r),
            "u={u} v_th={v_th} b={b} vs={vs} floor={fl} r={r:#x}"
        );
    }

    /// Every bin, both sides of the threshold, several σ (from σ₀, from the variance sum, from the
    /// floor): at the draws where the table's decision changes, the shortcut equals the composition.
    #[test]
    fn stochastic_spike_equals_composition_at_every_bin_edge() {
        let sigmas: [(f32, f32, f32); 5] = [
            (0.25, 0.0, 0.01),
            (0.0, 0.0, 0.05),
            (0.3, 0.16, 0.01),
            (1.0, 2.5, 0.0),
            (0.01, 1e-6, 0.02),
        ];
        for (b, vs, fl) in sigmas {
            let sigma = f64::from(escape_sigma(b, vs, fl));
            for k in 0..decide::SLOTS {
                // 48 values of w spread over the bin (and across its lower edge).
                let w_lo = if k == 0 {
                    0.0
                } else {
                    2f64.powf(-8.0 + (k as f64 - 1.0) / 8.0)
                };
                for m in 0..48 {
                    let w = w_lo * (1.0 + 0.0909 * f64::from(m) / 48.0)
                        + if k == 0 { f64::from(m) * 8e-5 } else { 0.0 };
                    for side in [-1.0f64, 1.0] {
                        let v_th = 1.0f32;
                        let u = (1.0 + side * w.sqrt() * sigma) as f32;
                        for r in edge_draws(u, v_th, b, vs, fl) {
                            assert_same(u, v_th, b, vs, fl, r);
                        }
                    }
                }
            }
        }
    }

    /// Random inputs over a wide range (including ρ ≈ 0, ½, 1, σ at the floor, huge and tiny σ, NaN
    /// and infinite potentials): the shortcut equals the composition for every draw tried.
    #[test]
    fn stochastic_spike_equals_composition_on_random_inputs() {
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut exact_route = 0u32;
        let n = 300_000;
        for i in 0..n {
            let a = next();
            let scale = [0.01f32, 0.1, 1.0, 10.0, 1e3][(a % 5) as usize];
            let u = ((a >> 8) as u32 as f32 / 4_294_967_296.0 - 0.5) * 2.0 * scale;
            let v_th = [1.0f32, 0.0, 0.3, -2.0][((a >> 3) % 4) as usize];
            let b = [0.0f32, 0.05, 0.25, 1.0, 1e-25][((a >> 5) % 5) as usize];
            let vs = [0.0f32, 1e-4, 0.02, 0.5, 3.0][((a >> 40) % 5) as usize];
            let fl = [0.0f32, 0.01, 0.3, 1e-30][((a >> 44) % 4) as usize];
            let u = match i % 1000 {
                0 => f32::NAN,
                1 => f32::INFINITY,
                2 => f32::NEG_INFINITY,
                3 => v_th,
                _ => u,
            };
            let r = next() as u32;
            assert_same(u, v_th, b, vs, fl, r);
            for r in edge_draws(u, v_th, b, vs, fl) {
                assert_same(u, v_th, b, vs, fl, r);
            }
            let d = u - v_th;
            let s2 = (b * b + vs).max(fl * fl);
            if !(s2 >= decide::MIN_S2 && decide::decide((d * d) / s2, d < 0.0, r >> 8).is_some()) {
                exact_route += 1;
            }
        }
        // Most draws are decided by the table (the exact route is for draws near ρ).
        assert!(exact_route < n / 20, "exact route {exact_route} of {n}");
    }

    /// When the range form decides, the decision holds for every variance sum in the range (tried at
    /// both ends and inside), and the range form decides most draws for trained-model-like ranges.
    #[test]
    fn range_decision_holds_for_every_variance_sum() {
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let (mut decided, n) = (0u32, 200_000u32);
        for _ in 0..n {
            let a = next();
            let u = ((a >> 8) as u32 as f32 / 4_294_967_296.0 - 0.5) * 4.0;
            let b = [0.25f32, 0.0, 0.1][(a % 3) as usize];
            let fl = [0.001f32, 0.05][((a >> 2) % 2) as usize];
            let bound = [0.0f32, 6.6e-4, 0.01, 0.5, f32::INFINITY][((a >> 4) % 5) as usize];
            let r = next() as u32;
            for r in [r, r & 0xFF00_00FF, r | 0x00FF_FF00] {
                if let Some(o) = SigmaRange::new(1.0, b, bound, fl).decide(u, r) {
                    decided += 1;
                    for f in [0.0f32, 0.25, 0.5, 0.999, 1.0] {
                        let vs = if bound.is_finite() {
                            bound * f
                        } else {
                            1e30 * f
                        };
                        assert_eq!(
                            o,
                            composed(u, 1.0, b, vs, fl, r),
                            "u={u} b={b} vs={vs} r={r:#x}"
                        );
                    }
                }
            }
        }
        assert!(decided > 3 * n * 7 / 10, "decided {decided} of {}", 3 * n);
    }
}
