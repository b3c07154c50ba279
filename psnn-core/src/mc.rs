//! K-pass Monte-Carlo voting: run a window K times with independent random streams, count each pass's
//! prediction, and report vote fractions and the predictive entropy as an uncertainty figure.
//!
//! Pass `p` (0-based) is reset with seed `seed.wrapping_add(p)`. In [`crate::Mode::Deterministic`] every pass
//! is identical (entropy 0), so MC voting is meant for the stochastic mode.

use crate::engine::{Engine, Potential, StepError, Window};

/// Vote counts of K Monte-Carlo passes over one window.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct McVotes<const C: usize> {
    votes: [u16; C],
    n_classes: usize,
    passes: u16,
}

impl<const C: usize> McVotes<C> {
    /// Votes per class.
    #[must_use]
    pub fn votes(&self) -> &[u16] {
        self.votes.get(..self.n_classes).unwrap_or(&[])
    }

    /// Number of passes K.
    #[must_use]
    pub fn passes(&self) -> u16 {
        self.passes
    }

    /// Majority class (ties to the lowest index).
    #[must_use]
    pub fn prediction(&self) -> usize {
        crate::engine::argmax(self.votes())
    }

    /// Vote fraction of class `c` in Q0.16 (65536 = 1); integer only.
    #[must_use]
    pub fn probability_q16(&self, c: usize) -> u32 {
        let v = u32::from(self.votes().get(c).copied().unwrap_or(0));
        (v << 16) / u32::from(self.passes.max(1))
    }

    /// Predictive entropy of the vote distribution in bits, Q16.16; integer only:
    /// `H = log₂K − (1/K)·Σ_c v_c·log₂v_c`.
    #[must_use]
    pub fn entropy_bits_q16(&self) -> u32 {
        let k = u64::from(self.passes.max(1));
        let s: u64 = self
            .votes()
            .iter()
            .map(|&v| u64::from(v) * u64::from(log2_q16(u32::from(v))))
            .sum();
        u64::from(log2_q16(k as u32)).saturating_sub(s / k) as u32
    }

    /// Vote fractions as f32 into `out`; returns the number written.
    pub fn probabilities_f32(&self, out: &mut [f32]) -> usize {
        let k = f32::from(self.passes.max(1));
        let mut n = 0;
        for (o, &v) in out.iter_mut().zip(self.votes()) {
            *o = f32::from(v) / k;
            n += 1;
        }
        n
    }

    /// Predictive entropy in bits as f32 (`−Σ p·log₂p`).
    #[must_use]
    pub fn entropy_bits(&self) -> f32 {
        let k = f32::from(self.passes.max(1));
        self.votes()
            .iter()
            .filter(|&&v| v > 0)
            .map(|&v| {
                let p = f32::from(v) / k;
                -p * libm::log2f(p)
            })
            .sum()
    }
}

/// `log₂x` in Q16.16 for `x ≥ 1` (0 for x ≤ 1), by normalisation and repeated squaring (integer only).
#[must_use]
pub fn log2_q16(x: u32) -> u32 {
    if x <= 1 {
        return 0;
    }
    let int = 31 - x.leading_zeros();
    // Mantissa in [1, 2) as Q2.30.
    let mut m = (u64::from(x) << 30) >> int;
    let mut frac = 0u32;
    for bit in (0..16).rev() {
        m = (m * m) >> 30;
        if m >= 2 << 30 {
            m >>= 1;
            frac |= 1 << bit;
        }
    }
    (int << 16) | frac
}

/// Run `passes` Monte-Carlo passes of `window` through `engine` and count their predictions.
pub fn mc_vote<
    T: Potential,
    const L: usize,
    const W: usize,
    const C: usize,
    Win: Window + ?Sized,
>(
    engine: &mut Engine<'_, T, L, W, C>,
    window: &Win,
    passes: u16,
    seed: u64,
) -> Result<McVotes<C>, StepError> {
    let mut votes = [0u16; C];
    for p in 0..passes {
        let c = engine.classify(window, seed.wrapping_add(u64::from(p)))?;
        if let Some(v) = votes.get_mut(c) {
            *v += 1;
        }
    }
    Ok(McVotes {
        votes,
        n_classes: engine.n_classes(),
        passes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log2_known_answers() {
        assert_eq!(log2_q16(1), 0);
        assert_eq!(log2_q16(2), 1 << 16);
        assert_eq!(log2_q16(1024), 10 << 16);
        for x in [3u32, 5, 7, 10, 100, 1000, 65535] {
            let exact = f64::from(x).log2() * 65536.0;
            assert!((f64::from(log2_q16(x)) - exact).abs() <= 2.0, "x={x}");
        }
    }

    #[test]
    fn entropy_of_known_votes() {
        let uniform = McVotes::<4> {
            votes: [5, 5, 5, 5],
            n_classes: 4,
            passes: 20,
        };
        assert!((uniform.entropy_bits() - 2.0).abs() < 1e-6);
        assert!((i64::from(uniform.entropy_bits_q16()) - (2 << 16)).abs() <= 4);
        let sure = McVotes::<4> {
            votes: [0, 20, 0, 0],
            n_classes: 4,
            passes: 20,
        };
        assert_eq!(sure.entropy_bits(), 0.0);
        assert_eq!(sure.entropy_bits_q16(), 0);
        assert_eq!(sure.prediction(), 1);
        assert_eq!(sure.probability_q16(1), 1 << 16);
        let mixed = McVotes::<3> {
            votes: [10, 5, 5],
            n_classes: 3,
            passes: 20,
        };
        assert!((mixed.entropy_bits() - 1.5).abs() < 1e-6);
        assert!((i64::from(mixed.entropy_bits_q16()) - (3 << 15)).abs() <= 4);
    }
}
