//! Synaptic intelligence (Zenke et al. 2017): each weight's importance is the path integral of
//! `−g·Δθ` along the training trajectory of a task (g = gradient of the task loss alone, as Zenke et
//! al.; or of the total loss with `si_path_total`, as van de Ven's implementation), normalised by the
//! task's total squared displacement plus a damping ξ, and accumulated over tasks.

/// Running SI state over the trunk.
#[derive(Clone, Debug, PartialEq)]
pub struct SynapticIntelligence {
    /// Accumulated importance Ω (over finished tasks).
    pub omega: Vec<f32>,
    /// Weights at the end of the last finished task θ*.
    pub theta_star: Vec<f32>,
    /// Path integral ω of the current task.
    path: Vec<f32>,
    /// Weights at the start of the current task.
    start: Vec<f32>,
    /// Whether any task has finished (penalty active).
    pub active: bool,
}

impl SynapticIntelligence {
    /// Fresh state for `n` weights.
    pub fn new(n: usize) -> Self {
        Self {
            omega: vec![0.0; n],
            theta_star: vec![0.0; n],
            path: vec![0.0; n],
            start: vec![0.0; n],
            active: false,
        }
    }

    /// Begin a task at weights `theta`.
    pub fn begin_task(&mut self, theta: &[f32]) {
        self.start.copy_from_slice(theta);
        self.path.fill(0.0);
    }

    /// Accumulate one optimiser step: `ω −= g · (θ_after − θ_before)`.
    pub fn accumulate(&mut self, task_grad: &[f32], before: &[f32], after: &[f32]) {
        for (((w, &g), &b), &a) in self.path.iter_mut().zip(task_grad).zip(before).zip(after) {
            *w -= g * (a - b);
        }
    }

    /// End the task at weights `theta`: `Ω += max(0, ω / ((θ − θ_start)² + ξ))`, `θ* = θ`.
    ///
    /// The clamp matters: with Adam's noisy steps ω can come out negative for some weights, and a
    /// negative Ω turns the quadratic surrogate into an unbounded reward for moving away from θ*
    /// (unclamped, c = 1 wiped out Object when Slip was learnt in `psnn-cli tune`).
    pub fn end_task(&mut self, theta: &[f32], xi: f32) {
        for (((o, &w), &t), &s) in self
            .omega
            .iter_mut()
            .zip(&self.path)
            .zip(theta)
            .zip(&self.start)
        {
            let d = t - s;
            *o += (w / (d * d + xi)).max(0.0);
        }
        self.theta_star.copy_from_slice(theta);
        self.active = true;
    }

    /// Surrogate loss `c · Σ_i Ω_i (θ_i − θ*_i)²`; adds its gradient into `grad`.
    pub fn penalty(&self, c: f32, theta: &[f32], grad: &mut [f32]) -> f32 {
        if !self.active {
            return 0.0;
        }
        let mut total = 0.0f64;
        for (((g, &w), &o), &t) in grad
            .iter_mut()
            .zip(theta)
            .zip(&self.omega)
            .zip(&self.theta_star)
        {
            let d = w - t;
            total += (o * d * d) as f64;
            *g += 2.0 * c * o * d;
        }
        (c as f64 * total) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn importance_is_the_path_integral_over_displacement() {
        // Quadratic loss L = ½ a θ², gradient descent from θ0: ω = Σ −g·Δθ = L(θ0) − L(θ_end) exactly
        // in the continuous limit; with small steps the sum is close.
        let a = 2.0f32;
        let mut si = SynapticIntelligence::new(1);
        let mut th = vec![1.0f32];
        si.begin_task(&th);
        for _ in 0..2000 {
            let g = vec![a * th[0]];
            let before = th.clone();
            th[0] -= 1e-3 * g[0];
            si.accumulate(&g, &before, &th);
        }
        let drop = 0.5 * a * (1.0 - th[0] * th[0]);
        assert!(
            (si.path[0] - drop).abs() < 5e-3 * drop,
            "{} vs {drop}",
            si.path[0]
        );
        si.end_task(&th, 0.1);
        let d = th[0] - 1.0;
        assert!((si.omega[0] - si.path[0] / (d * d + 0.1)).abs() < 1e-6);
    }

    #[test]
    fn negative_path_integrals_give_no_importance() {
        // A step against the gradient (loss went up) gives ω < 0; Ω must stay ≥ 0.
        let mut si = SynapticIntelligence::new(2);
        si.begin_task(&[0.0, 0.0]);
        si.accumulate(&[1.0, 1.0], &[0.0, 0.0], &[0.5, -0.5]);
        si.end_task(&[0.5, -0.5], 0.1);
        assert_eq!(si.omega[0], 0.0);
        assert!(si.omega[1] > 0.0);
    }

    #[test]
    fn surrogate_gradient_matches_finite_differences() {
        let mut si = SynapticIntelligence::new(3);
        si.omega = vec![0.5, 2.0, 0.1];
        si.theta_star = vec![1.0, -1.0, 0.0];
        si.active = true;
        let th = vec![0.2f32, 0.4, -0.7];
        let mut g = vec![0.0; 3];
        si.penalty(0.8, &th, &mut g);
        for i in 0..3 {
            let e = 1e-2;
            let (mut a, mut b) = (th.clone(), th.clone());
            a[i] += e;
            b[i] -= e;
            let mut s = vec![0.0; 3];
            let fd = (si.penalty(0.8, &a, &mut s) - si.penalty(0.8, &b, &mut s)) / (2.0 * e);
            assert!(
                (fd - g[i]).abs() < 1e-2 * (1.0 + g[i].abs()),
                "{i}: {fd} vs {}",
                g[i]
            );
        }
    }
}
