//! Test support (host only): owned random models and random spike windows.

use crate::model::{encode, encoded_len, LayerParts, ModelParts, Numeric};
use crate::params::NeuronParams;
use crate::rng::{Rng, Xoshiro128PlusPlus};
use rand_core::SeedableRng;
use std::vec::Vec;

pub struct OwnedLayer {
    pub n_in: usize,
    pub n_out: usize,
    pub mu: Vec<f32>,
    pub var: Option<Vec<f32>>,
}

pub struct OwnedModel {
    pub params: NeuronParams,
    pub layers: Vec<OwnedLayer>,
    pub heads: Vec<OwnedLayer>,
}

pub fn uniform(rng: &mut Xoshiro128PlusPlus) -> f32 {
    (rng.next_u32() >> 8) as f32 / 16_777_216.0
}

pub const PARAMS: NeuronParams = NeuronParams {
    tau: 0.5,
    v_th: 1.0,
    lambda: 0.2,
    base_sigma: 0.25,
    sigma_floor: 0.01,
};

impl OwnedModel {
    /// Random weights uniform in ±`gain`·sqrt(3/fan_in)·…; variances log-uniform in [e^−12, e^−2] if `vcl`.
    pub fn random(seed: u64, dims: &[usize], heads: &[usize], gain: f32, vcl: bool) -> Self {
        let mut rng = Xoshiro128PlusPlus::seed_from_u64(seed);
        let layer = |n_in: usize, n_out: usize, rng: &mut Xoshiro128PlusPlus| {
            let a = gain / (n_in as f32).sqrt();
            let mu = (0..n_in * n_out)
                .map(|_| (2.0 * uniform(rng) - 1.0) * a)
                .collect();
            let var = vcl.then(|| {
                (0..n_in * n_out)
                    .map(|_| (-2.0 - 10.0 * uniform(rng)).exp())
                    .collect()
            });
            OwnedLayer {
                n_in,
                n_out,
                mu,
                var,
            }
        };
        let trunk: Vec<OwnedLayer> = dims
            .windows(2)
            .map(|w| layer(w[0], w[1], &mut rng))
            .collect();
        let last = *dims.last().unwrap();
        let hs = heads.iter().map(|&c| layer(last, c, &mut rng)).collect();
        OwnedModel {
            params: PARAMS,
            layers: trunk,
            heads: hs,
        }
    }

    pub fn with_parts<R>(&self, f: impl FnOnce(&ModelParts<'_>) -> R) -> R {
        fn conv(l: &OwnedLayer) -> LayerParts<'_> {
            LayerParts {
                n_in: l.n_in,
                n_out: l.n_out,
                mu: &l.mu,
                var: l.var.as_deref(),
            }
        }
        let layers: Vec<LayerParts<'_>> = self.layers.iter().map(conv).collect();
        let heads: Vec<LayerParts<'_>> = self.heads.iter().map(conv).collect();
        f(&ModelParts {
            params: self.params,
            layers: &layers,
            heads: &heads,
        })
    }

    pub fn encode(&self, numeric: Numeric) -> Vec<u8> {
        self.with_parts(|p| {
            let mut buf = std::vec![0u8; encoded_len(p, numeric)];
            let n = encode(p, numeric, &mut buf).unwrap();
            assert_eq!(n, buf.len());
            buf
        })
    }
}

/// A window of `steps` steps over `n` channels, each active with probability `density`.
pub fn random_window(seed: u64, n: usize, steps: usize, density: f32) -> Vec<Vec<u16>> {
    let mut rng = Xoshiro128PlusPlus::seed_from_u64(seed);
    (0..steps)
        .map(|_| {
            (0..n as u16)
                .filter(|_| uniform(&mut rng) < density)
                .collect()
        })
        .collect()
}

pub fn as_slices(w: &[Vec<u16>]) -> Vec<&[u16]> {
    w.iter().map(Vec::as_slice).collect()
}
