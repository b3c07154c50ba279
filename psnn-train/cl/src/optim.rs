//! Adam (Kingma & Ba), the optimiser of the paper's protocol, over flat f32 parameter buffers.

/// Adam hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AdamConfig {
    /// Learning rate (paper: 1e-3).
    pub lr: f32,
    /// First-moment decay.
    pub beta1: f32,
    /// Second-moment decay.
    pub beta2: f32,
    /// Denominator epsilon.
    pub eps: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam state for one flat parameter buffer.
#[derive(Clone, Debug)]
pub struct Adam {
    cfg: AdamConfig,
    m: Vec<f32>,
    /// Second moments: one per parameter, or a single one for the buffer ([`Adam::tensorwise`]).
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, cfg: AdamConfig) -> Self {
        Self {
            cfg,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// Adam with one second moment for the whole buffer (the EMA of mean g²): every parameter is
    /// divided by the same denominator, so parameters whose gradients differ move at different rates
    /// instead of all at ≈ lr per step. Tried for VCL's log-variances, whose KL gradient is the same
    /// for every weight (`PsnnConfig::logvar_tensorwise`; TRAINING.md: it did not help).
    pub fn tensorwise(n: usize, cfg: AdamConfig) -> Self {
        Self {
            cfg,
            m: vec![0.0; n],
            v: vec![0.0; 1],
            t: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> AdamConfig {
        self.cfg
    }

    /// One step: `params -= lr · m̂ / (sqrt(v̂) + eps)`.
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
        let bc1 = 1.0 - beta1.powi(self.t);
        let bc2 = 1.0 - beta2.powi(self.t);
        let step = lr / bc1;
        let inv_bc2 = 1.0 / bc2;
        if self.v.len() != self.m.len() {
            let ms = grads
                .iter()
                .map(|&g| f64::from(g) * f64::from(g))
                .sum::<f64>()
                / grads.len().max(1) as f64;
            self.v[0] = beta2 * self.v[0] + (1.0 - beta2) * ms as f32;
            let denom = (self.v[0] * inv_bc2).sqrt() + eps;
            for ((p, &g), m) in params.iter_mut().zip(grads).zip(&mut self.m) {
                *m = beta1 * *m + (1.0 - beta1) * g;
                *p -= step * *m / denom;
            }
            return;
        }
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(&mut self.m)
            .zip(&mut self.v)
        {
            *m = beta1 * *m + (1.0 - beta1) * g;
            *v = beta2 * *v + (1.0 - beta2) * g * g;
            *p -= step * *m / ((*v * inv_bc2).sqrt() + eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_lr_against_the_gradient_sign() {
        // With bias correction, step 1 is exactly lr·g/(|g| + eps) ≈ lr·sign(g).
        let mut p = vec![1.0f32, -2.0, 0.5];
        let g = vec![0.3f32, -4.0, 1e-3];
        let mut a = Adam::new(3, AdamConfig::default());
        a.step(&mut p, &g);
        assert!((p[0] - (1.0 - 1e-3)).abs() < 1e-6);
        assert!((p[1] - (-2.0 + 1e-3)).abs() < 1e-6);
        assert!((p[2] - (0.5 - 1e-3 * 1e-3 / (1e-3 + 1e-8))).abs() < 1e-6);
    }

    #[test]
    fn tensorwise_keeps_relative_gradient_sizes() {
        // One shared denominator: a 10× larger gradient moves its parameter 10× further, and the
        // first step divides by the rms over the buffer, sqrt((1 + 0.01)/2).
        let mut p = vec![0.0f32, 0.0];
        let mut a = Adam::tensorwise(2, AdamConfig::default());
        a.step(&mut p, &[1.0, 0.1]);
        assert!((p[0] / p[1] - 10.0).abs() < 1e-3, "{p:?}");
        let rms = (1.01f32 / 2.0).sqrt();
        assert!((p[0] + 1e-3 / rms).abs() < 1e-7, "{p:?}");
        // Per-parameter Adam moves both by ≈ lr.
        let mut q = vec![0.0f32, 0.0];
        let mut b = Adam::new(2, AdamConfig::default());
        b.step(&mut q, &[1.0, 0.1]);
        assert!((q[0] - q[1]).abs() < 1e-6, "{q:?}");
    }

    #[test]
    fn minimises_a_quadratic() {
        let mut p = vec![3.0f32, -1.5];
        let mut a = Adam::new(
            2,
            AdamConfig {
                lr: 0.05,
                ..Default::default()
            },
        );
        for _ in 0..2000 {
            let g = vec![2.0 * (p[0] - 1.0), 2.0 * (p[1] + 0.5)];
            a.step(&mut p, &g);
        }
        assert!(
            (p[0] - 1.0).abs() < 1e-3 && (p[1] + 0.5).abs() < 1e-3,
            "{p:?}"
        );
    }
}
