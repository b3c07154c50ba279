//! Variational continual learning (Nguyen et al. 2018) for the ANN: a mean-field Gaussian
//! `q(θ) = Π N(μ_i, exp(ℓ_i))` over every weight (FC, LSTM and heads), trained by the reparameterised
//! ELBO `E_q[CE] + KL(q ‖ p) / N_task`, where the prior `p` is the previous task's posterior (the
//! N(0, σ_p²) prior for the first task and for every new head).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// A diagonal Gaussian over a flat weight buffer: means and log-variances.
#[derive(Clone, Debug, PartialEq)]
pub struct Gaussian {
    /// Means μ.
    pub mu: Vec<f32>,
    /// Log-variances ℓ = log σ².
    pub logvar: Vec<f32>,
}

impl Gaussian {
    /// A posterior with the given means and a constant log-variance.
    pub fn with_logvar(mu: Vec<f32>, logvar: f32) -> Self {
        let n = mu.len();
        Self {
            mu,
            logvar: vec![logvar; n],
        }
    }

    /// Reparameterised sample `w = μ + exp(ℓ/2)·ε`; the drawn ε is kept in `eps` for the backward.
    pub fn sample(&self, rng: &mut impl Rng, eps: &mut Vec<f32>, w: &mut Vec<f32>) {
        eps.clear();
        eps.extend((0..self.mu.len()).map(|_| -> f32 { StandardNormal.sample(rng) }));
        self.sample_with(eps, w);
    }

    /// `w = μ + exp(ℓ/2)·ε` for a given ε.
    pub fn sample_with(&self, eps: &[f32], w: &mut Vec<f32>) {
        w.clear();
        w.extend(
            self.mu
                .iter()
                .zip(&self.logvar)
                .zip(eps)
                .map(|((&m, &l), &e)| m + (0.5 * l).exp() * e),
        );
    }

    /// Chain `∂L/∂w` of a sample drawn with `eps` into `∂L/∂μ` and `∂L/∂ℓ` (scaled, added).
    pub fn backprop_sample(
        &self,
        gw: &[f32],
        eps: &[f32],
        scale: f32,
        gmu: &mut [f32],
        glv: &mut [f32],
    ) {
        for i in 0..self.mu.len() {
            let g = gw[i] * scale;
            gmu[i] += g;
            glv[i] += g * eps[i] * 0.5 * (0.5 * self.logvar[i]).exp();
        }
    }

    /// `scale · KL(self ‖ prior)`; adds its gradient into `gmu`, `glv`.
    pub fn kl(&self, prior: &Gaussian, scale: f32, gmu: &mut [f32], glv: &mut [f32]) -> f32 {
        let mut total = 0.0f64;
        for i in 0..self.mu.len() {
            let (qm, ql, pm, pl) = (self.mu[i], self.logvar[i], prior.mu[i], prior.logvar[i]);
            let inv_pv = (-pl).exp();
            let qv = ql.exp();
            let d = qm - pm;
            total += 0.5 * (pl - ql + (qv + d * d) * inv_pv - 1.0) as f64;
            gmu[i] += scale * d * inv_pv;
            glv[i] += scale * 0.5 * (qv * inv_pv - 1.0);
        }
        (scale as f64 * total) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::SeedableRng;

    fn fd_check(f: &dyn Fn(&Gaussian) -> f64, q: &Gaussian, gmu: &[f32], glv: &[f32]) {
        for i in 0..q.mu.len() {
            for which in 0..2 {
                let e = 1e-3f32;
                let (mut a, mut b) = (q.clone(), q.clone());
                if which == 0 {
                    a.mu[i] += e;
                    b.mu[i] -= e;
                } else {
                    a.logvar[i] += e;
                    b.logvar[i] -= e;
                }
                let fd = (f(&a) - f(&b)) / (2.0 * e as f64);
                let an = if which == 0 { gmu[i] } else { glv[i] } as f64;
                assert!(
                    (fd - an).abs() < 2e-3 * (1.0 + an.abs()),
                    "{which} {i}: fd {fd} vs {an}"
                );
            }
        }
    }

    #[test]
    fn kl_is_zero_at_the_prior_and_its_gradient_matches_finite_differences() {
        let p = Gaussian {
            mu: vec![0.1, -0.3, 0.0],
            logvar: vec![-1.0, 0.0, -6.0],
        };
        let mut s1 = vec![0.0; 3];
        let mut s2 = vec![0.0; 3];
        assert!(p.kl(&p, 1.0, &mut s1, &mut s2).abs() < 1e-6);
        let q = Gaussian {
            mu: vec![0.5, 0.2, -0.1],
            logvar: vec![-2.0, 0.3, -5.0],
        };
        let (mut gm, mut gl) = (vec![0.0; 3], vec![0.0; 3]);
        q.kl(&p, 0.5, &mut gm, &mut gl);
        fd_check(
            &|q: &Gaussian| q.kl(&p, 0.5, &mut [0.0; 3], &mut [0.0; 3]) as f64,
            &q,
            &gm,
            &gl,
        );
        // Known answer: KL(N(1,1) ‖ N(0,1)) = 1/2.
        let a = Gaussian::with_logvar(vec![1.0], 0.0);
        let b = Gaussian::with_logvar(vec![0.0], 0.0);
        assert!((a.kl(&b, 1.0, &mut [0.0], &mut [0.0]) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn reparameterised_gradient_matches_finite_differences_with_fixed_noise() {
        // L(w) = Σ c_i w_i² with w = μ + exp(ℓ/2)ε for a fixed ε.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let q = Gaussian {
            mu: vec![0.4, -0.2, 1.0],
            logvar: vec![-1.0, -3.0, 0.5],
        };
        let (mut eps, mut w) = (Vec::new(), Vec::new());
        q.sample(&mut rng, &mut eps, &mut w);
        let c = [1.0f32, -2.0, 0.5];
        let loss = |q: &Gaussian| {
            let mut w = Vec::new();
            q.sample_with(&eps, &mut w);
            w.iter()
                .zip(&c)
                .map(|(&x, &k)| (k * x * x) as f64)
                .sum::<f64>()
        };
        let gw: Vec<f32> = w.iter().zip(&c).map(|(&x, &k)| 2.0 * k * x).collect();
        let (mut gm, mut gl) = (vec![0.0; 3], vec![0.0; 3]);
        q.backprop_sample(&gw, &eps, 1.0, &mut gm, &mut gl);
        fd_check(&loss, &q, &gm, &gl);
    }
}
