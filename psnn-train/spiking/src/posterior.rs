//! Mean-field Gaussian posteriors and the KL term of Eq. 8.
//!
//! `KL(q‖p) = ½ Σ [ log σ²_p − log σ²_q + (σ²_q + (μ_q − μ_p)²)/σ²_p − 1 ]` per weight, with gradients
//! `∂/∂μ_q = (μ_q − μ_p)/σ²_p` and `∂/∂log σ²_q = ½(σ²_q/σ²_p − 1)`.

use super::network::Layer;

/// A diagonal Gaussian over one layer's weights (a prior, or a frozen copy of a posterior).
#[derive(Clone, Debug, PartialEq)]
pub struct Gaussian {
    /// Means.
    pub mu: Vec<f32>,
    /// Variances.
    pub var: Vec<f32>,
}

impl Gaussian {
    /// N(0, var) for `n` weights (Alg. 1 line 1 with var = 1).
    pub fn isotropic(n: usize, var: f32) -> Self {
        Self {
            mu: vec![0.0; n],
            var: vec![var; n],
        }
    }

    /// The current posterior of a Gaussian layer (the next task's prior, Alg. 1 line 6).
    pub fn of_layer(layer: &Layer) -> Self {
        Self {
            mu: layer.mu.clone(),
            var: layer
                .var
                .clone()
                .expect("posterior of a point-estimate layer"),
        }
    }
}

/// KL(q‖p) of a Gaussian layer q against p, in f64.
pub fn kl(q: &Layer, p: &Gaussian) -> f64 {
    let lv = q.logvar.as_ref().expect("KL of a point-estimate layer");
    let mut s = 0.0f64;
    for (((&mq, &lq), &mp), &vp) in q.mu.iter().zip(lv).zip(&p.mu).zip(&p.var) {
        let (mq, lq, mp, vp) = (mq as f64, lq as f64, mp as f64, vp as f64);
        s += vp.ln() - lq + (lq.exp() + (mq - mp) * (mq - mp)) / vp - 1.0;
    }
    0.5 * s
}

/// Add `scale · ∂KL/∂μ` to `g_mu` and `scale · ∂KL/∂log σ²` to `g_logvar`.
pub fn add_kl_grad(q: &Layer, p: &Gaussian, scale: f32, g_mu: &mut [f32], g_logvar: &mut [f32]) {
    let var = q.var.as_ref().expect("KL of a point-estimate layer");
    for k in 0..q.mu.len() {
        g_mu[k] += scale * (q.mu[k] - p.mu[k]) / p.var[k];
        g_logvar[k] += scale * 0.5 * (var[k] / p.var[k] - 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kl_known_answer_and_zero_at_prior() {
        // KL(N(1, e^-1) ‖ N(0, 1)) = ½(0 + 1 + e^-1 + 1 − 1) = ½(1 + e^-1).
        let q = Layer::from_parts(1, 1, vec![1.0], Some(vec![(-1.0f32).exp()]));
        let p = Gaussian::isotropic(1, 1.0);
        let want = 0.5 * (1.0 + (-1.0f64).exp());
        assert!((kl(&q, &p) - want).abs() < 1e-6);
        let same = Gaussian::of_layer(&q);
        assert!(kl(&q, &same).abs() < 1e-6);
    }

    #[test]
    fn kl_gradient_matches_finite_differences() {
        let mut q = Layer::from_parts(
            2,
            2,
            vec![0.3, -0.2, 0.5, 0.1],
            Some(vec![0.1, 0.2, 0.05, 0.4]),
        );
        let p = Gaussian {
            mu: vec![0.0, 0.1, -0.3, 0.2],
            var: vec![1.0, 0.5, 0.2, 2.0],
        };
        let mut gm = vec![0.0; 4];
        let mut gl = vec![0.0; 4];
        add_kl_grad(&q, &p, 1.0, &mut gm, &mut gl);
        let h = 1e-3f32;
        for k in 0..4 {
            let m0 = q.mu[k];
            q.mu[k] = m0 + h;
            let a = kl(&q, &p);
            q.mu[k] = m0 - h;
            let b = kl(&q, &p);
            q.mu[k] = m0;
            let fd = (a - b) / (2.0 * h as f64);
            assert!(
                (fd - gm[k] as f64).abs() < 1e-3,
                "mu {k}: {fd} vs {}",
                gm[k]
            );
            let l0 = q.logvar.as_ref().unwrap()[k];
            q.logvar.as_mut().unwrap()[k] = l0 + h;
            let a = kl(&q, &p);
            q.logvar.as_mut().unwrap()[k] = l0 - h;
            let b = kl(&q, &p);
            q.logvar.as_mut().unwrap()[k] = l0;
            let fd = (a - b) / (2.0 * h as f64);
            assert!(
                (fd - gl[k] as f64).abs() < 1e-3,
                "lv {k}: {fd} vs {}",
                gl[k]
            );
        }
    }
}
