//! The simulated sensor: two 39-taxel NeuTouch-like pads with a 2-D layout and a per-taxel gain
//! field that is heterogeneous (≈15× spread) and spatially clustered, like the real fingertips.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use super::mix;
use crate::N_TAXELS;

/// Taxels per fingertip pad.
pub const TAXELS_PER_PAD: usize = 39;
/// Taxels per row of one pad (a staggered, hexagon-like grid; rows bottom to top).
const ROWS: [usize; 6] = [6, 7, 7, 7, 6, 6];

/// Max/min ratio of the per-taxel gain field before saturation.
const GAIN_SPREAD: f32 = 80.0;

/// Geometry and gain of the two pads. Taxels `0..39` are the left finger, `39..78` the right one.
#[derive(Clone, Debug)]
pub struct Sensor {
    /// Taxel position on its own pad in `[-1, 1]²` (x across the finger, y along it, bottom = -1).
    /// The right pad is mirrored in x so both pads share the object's frame (the fingers face each other).
    pub pos: [(f32, f32); N_TAXELS],
    /// Multiplicative per-taxel gain (geometric mean 1).
    pub gain: [f32; N_TAXELS],
}

impl Sensor {
    /// Build the pad layout and draw the gain field from `seed`.
    pub fn new(seed: u64) -> Self {
        let mut pos = [(0.0f32, 0.0f32); N_TAXELS];
        let mut k = 0;
        for (r, &n) in ROWS.iter().enumerate() {
            let y = -1.0 + 2.0 * r as f32 / (ROWS.len() - 1) as f32;
            for c in 0..n {
                let x = (c as f32 - (n as f32 - 1.0) / 2.0) * (2.0 / 6.0);
                pos[k] = (x, y);
                pos[k + TAXELS_PER_PAD] = (-x, y);
                k += 1;
            }
        }
        debug_assert_eq!(k, TAXELS_PER_PAD);

        let mut rng = Xoshiro256PlusPlus::seed_from_u64(mix(&[seed, 0x5e45_0a11]));
        let mut logg = [0.0f32; N_TAXELS];
        for pad in 0..2 {
            // A few smooth bumps (clusters of sensitive / dull taxels) plus a little independent spread.
            let bumps: Vec<(f32, f32, f32)> = (0..4)
                .map(|_| {
                    (
                        rng.random_range(-1.0f32..1.0),
                        rng.random_range(-1.0f32..1.0),
                        rng.sample::<f32, _>(StandardNormal),
                    )
                })
                .collect();
            for i in pad * TAXELS_PER_PAD..(pad + 1) * TAXELS_PER_PAD {
                let (x, y) = pos[i];
                let mut v = 0.3 * rng.sample::<f32, _>(StandardNormal);
                for &(bx, by, a) in &bumps {
                    let d2 = (x - bx).powi(2) + (y - by).powi(2);
                    v += a * (-d2 / (2.0 * 0.4 * 0.4)).exp();
                }
                logg[i] = v;
            }
        }
        let (lo, hi) = logg
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        let scale = GAIN_SPREAD.ln() / (hi - lo).max(1e-6);
        let mean = logg.iter().sum::<f32>() / N_TAXELS as f32;
        let mut gain = [0.0f32; N_TAXELS];
        for i in 0..N_TAXELS {
            gain[i] = ((logg[i] - mean) * scale).exp();
        }
        Self { pos, gain }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_has_two_mirrored_pads_inside_the_unit_square() {
        let s = Sensor::new(1);
        for i in 0..TAXELS_PER_PAD {
            let (x, y) = s.pos[i];
            assert!(x.abs() <= 1.0 && y.abs() <= 1.0);
            assert_eq!(s.pos[i + TAXELS_PER_PAD], (-x, y));
        }
    }

    #[test]
    fn gain_spread_is_about_fifteenfold_and_spatially_clustered() {
        let s = Sensor::new(7);
        let (lo, hi) = s
            .gain
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        assert!((hi / lo - GAIN_SPREAD).abs() < 0.01 * GAIN_SPREAD);
        // Neighbours (distance < 0.4) have more similar log-gains than random pairs.
        let (mut near, mut nn, mut far, mut nf) = (0.0, 0, 0.0, 0);
        for i in 0..TAXELS_PER_PAD {
            for j in 0..TAXELS_PER_PAD {
                if i == j {
                    continue;
                }
                let d =
                    ((s.pos[i].0 - s.pos[j].0).powi(2) + (s.pos[i].1 - s.pos[j].1).powi(2)).sqrt();
                let diff = (s.gain[i].ln() - s.gain[j].ln()).abs();
                if d < 0.4 {
                    near += diff;
                    nn += 1;
                } else {
                    far += diff;
                    nf += 1;
                }
            }
        }
        assert!(near / nn as f32 <= far / nf as f32);
    }
}
