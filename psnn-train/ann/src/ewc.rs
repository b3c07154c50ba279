//! Elastic weight consolidation (Kirkpatrick et al. 2017): after each task a diagonal Fisher of the
//! trunk is stored with the task's optimum; learning later tasks adds one quadratic penalty per
//! earlier task (not the "online" merged variant).
//!
//! The Fisher is the *sampled* one: for each training input a label is drawn from the model's own
//! predictive distribution and the squared gradient of its log-likelihood is averaged (an unbiased
//! estimate of the true Fisher, unlike the empirical Fisher that uses the data's labels).

/// One earlier task's anchor: its diagonal Fisher and the trunk weights at the end of that task.
#[derive(Clone, Debug, PartialEq)]
pub struct EwcAnchor {
    /// Diagonal Fisher `E_x E_{y~p(y|x)} [(∂ log p(y|x) / ∂θ)²]`.
    pub fisher: Vec<f32>,
    /// Optimum θ* of the task.
    pub theta: Vec<f32>,
}

/// `λ/2 · Σ_k Σ_i F_k,i (θ_i − θ*_k,i)²`; adds its gradient into `grad`.
pub fn ewc_penalty(anchors: &[EwcAnchor], lambda: f32, theta: &[f32], grad: &mut [f32]) -> f32 {
    let mut total = 0.0f64;
    for a in anchors {
        for (((g, &w), &f), &t) in grad.iter_mut().zip(theta).zip(&a.fisher).zip(&a.theta) {
            let d = w - t;
            total += (f * d * d) as f64;
            *g += lambda * f * d;
        }
    }
    (0.5 * lambda as f64 * total) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn penalty_gradient_matches_finite_differences() {
        let anchors = vec![
            EwcAnchor {
                fisher: vec![0.5, 2.0, 0.0],
                theta: vec![1.0, -1.0, 3.0],
            },
            EwcAnchor {
                fisher: vec![1.0, 0.1, 4.0],
                theta: vec![0.0, 0.5, -2.0],
            },
        ];
        let th = vec![0.3f32, 0.2, 1.0];
        let mut g = vec![0.0; 3];
        let p0 = ewc_penalty(&anchors, 3.0, &th, &mut g);
        assert!(p0 > 0.0);
        for i in 0..3 {
            let e = 1e-2;
            let (mut a, mut b) = (th.clone(), th.clone());
            a[i] += e;
            b[i] -= e;
            let mut s = vec![0.0; 3];
            let fd = (ewc_penalty(&anchors, 3.0, &a, &mut s)
                - ewc_penalty(&anchors, 3.0, &b, &mut s))
                / (2.0 * e);
            assert!(
                (fd - g[i]).abs() < 1e-2 * (1.0 + g[i].abs()),
                "{i}: {fd} vs {}",
                g[i]
            );
        }
        // Zero at the single anchor's optimum.
        let mut s = vec![0.0; 3];
        assert_eq!(
            ewc_penalty(&anchors[..1], 3.0, &anchors[0].theta, &mut s),
            0.0
        );
    }
}
