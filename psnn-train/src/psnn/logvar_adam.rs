//! The optimiser of VCL's log-variances: Adam per weight (the default) or with one second moment per
//! layer.
//!
//! Under per-weight Adam every log σ²_w moves ≈ lr per step in the direction of its gradient's sign,
//! and the KL's gradient on log σ² is the same for every weight, so all log-variances drift together.
//! With one shared denominator (the rms of the layer's gradient) parameters whose gradients differ
//! move at different rates. TRAINING.md has the experiment; it did not help.

use crate::optim::{Adam, AdamConfig};

/// Adam with a single second moment (the mean of g² over the buffer).
#[derive(Clone, Debug)]
pub struct LayerAdam {
    cfg: AdamConfig,
    m: Vec<f32>,
    v: f32,
    t: i32,
}

impl LayerAdam {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, cfg: AdamConfig) -> Self {
        Self {
            cfg,
            m: vec![0.0; n],
            v: 0.0,
            t: 0,
        }
    }

    /// One step: `params -= lr · m̂ / (sqrt(v̂) + eps)` with `v` the EMA of mean(g²).
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grads.len(), self.m.len());
        self.t += 1;
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
        } = self.cfg;
        let step = lr / (1.0 - beta1.powi(self.t));
        let ms = grads
            .iter()
            .map(|&g| f64::from(g) * f64::from(g))
            .sum::<f64>()
            / grads.len().max(1) as f64;
        self.v = beta2 * self.v + (1.0 - beta2) * ms as f32;
        let denom = (self.v / (1.0 - beta2.powi(self.t))).sqrt() + eps;
        for ((p, &g), m) in params.iter_mut().zip(grads).zip(&mut self.m) {
            *m = beta1 * *m + (1.0 - beta1) * g;
            *p -= step * *m / denom;
        }
    }
}

/// The log-variance optimiser of one layer.
#[derive(Clone, Debug)]
pub enum LogvarAdam {
    /// Per-weight Adam (the default).
    PerWeight(Adam),
    /// One second moment per layer.
    PerLayer(LayerAdam),
}

impl LogvarAdam {
    /// Fresh state for `n` log-variances.
    pub fn new(n: usize, cfg: AdamConfig, per_layer: bool) -> Self {
        if per_layer {
            Self::PerLayer(LayerAdam::new(n, cfg))
        } else {
            Self::PerWeight(Adam::new(n, cfg))
        }
    }

    /// One step.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        match self {
            Self::PerWeight(a) => a.step(params, grads),
            Self::PerLayer(a) => a.step(params, grads),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_layer_keeps_relative_gradient_sizes() {
        // One shared denominator: a 10× larger gradient moves its parameter 10× further, and the
        // first step divides by the rms over the buffer, sqrt((1 + 0.01)/2).
        let mut p = vec![0.0f32, 0.0];
        let mut a = LogvarAdam::new(2, AdamConfig::default(), true);
        a.step(&mut p, &[1.0, 0.1]);
        assert!((p[0] / p[1] - 10.0).abs() < 1e-3, "{p:?}");
        let rms = (1.01f32 / 2.0).sqrt();
        assert!((p[0] + 1e-3 / rms).abs() < 1e-7, "{p:?}");
        // Per-weight Adam moves both by ≈ lr.
        let mut q = vec![0.0f32, 0.0];
        let mut b = LogvarAdam::new(2, AdamConfig::default(), false);
        b.step(&mut q, &[1.0, 0.1]);
        assert!((q[0] - q[1]).abs() < 1e-6, "{q:?}");
    }
}
