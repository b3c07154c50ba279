//! Task heads (one linear readout per task on the LSTM's last hidden state), softmax cross-entropy and
//! the LwF distillation loss.
//!
//! A head's flat buffer is `W[H][c]` (input-major) followed by `b[c]`.

use rand::{Rng, RngExt};

/// Length of a head buffer for `n_hid` inputs and `n_classes` outputs.
pub fn head_len(n_hid: usize, n_classes: usize) -> usize {
    n_hid * n_classes + n_classes
}

/// PyTorch-style `U(±1/√H)` initialisation of a head.
pub fn init_head(n_hid: usize, n_classes: usize, rng: &mut impl Rng) -> Vec<f32> {
    let a = 1.0 / (n_hid as f32).sqrt();
    (0..head_len(n_hid, n_classes))
        .map(|_| rng.random_range(-a..a))
        .collect()
}

/// `logits[c] = Σ_k h[k]·W[k][c] + b[c]` for one row.
pub fn head_forward(w: &[f32], n_hid: usize, h: &[f32], logits: &mut [f32]) {
    let c = logits.len();
    logits.copy_from_slice(&w[n_hid * c..n_hid * c + c]);
    for (k, &hk) in h[..n_hid].iter().enumerate() {
        for (l, &wk) in logits.iter_mut().zip(&w[k * c..(k + 1) * c]) {
            *l += hk * wk;
        }
    }
}

/// Backward of [`head_forward`] for one row: adds `∂L/∂w` into `gw` and `∂L/∂h` into `dh`.
pub fn head_backward(
    w: &[f32],
    n_hid: usize,
    h: &[f32],
    dlogits: &[f32],
    gw: &mut [f32],
    dh: &mut [f32],
) {
    let c = dlogits.len();
    for (k, (&hk, dhk)) in h[..n_hid].iter().zip(dh.iter_mut()).enumerate() {
        let row = &w[k * c..(k + 1) * c];
        let grow = &mut gw[k * c..(k + 1) * c];
        let mut acc = 0.0f32;
        for ((g, &wv), &d) in grow.iter_mut().zip(row).zip(dlogits) {
            *g += hk * d;
            acc += wv * d;
        }
        *dhk += acc;
    }
    for (g, &d) in gw[n_hid * c..n_hid * c + c].iter_mut().zip(dlogits) {
        *g += d;
    }
}

/// Softmax of `z / temperature` into `p`.
pub fn softmax(z: &[f32], temperature: f32, p: &mut [f32]) {
    let m = z.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
    let mut s = 0.0f32;
    for (pi, &zi) in p.iter_mut().zip(z) {
        *pi = ((zi - m) / temperature).exp();
        s += *pi;
    }
    for pi in p.iter_mut() {
        *pi /= s;
    }
}

/// Cross-entropy `−log softmax(z)[label]` scaled by `scale`; writes `scale·∂/∂z` into `dz`.
pub fn cross_entropy(z: &[f32], label: usize, scale: f32, dz: &mut [f32]) -> f32 {
    softmax(z, 1.0, dz);
    let loss = -dz[label].max(1e-30).ln();
    dz[label] -= 1.0;
    for d in dz.iter_mut() {
        *d *= scale;
    }
    loss * scale
}

/// LwF distillation (Hinton's soft targets): `T² · Σ_c −p_old,c(T) · log p_c(T)` with
/// `p(T) = softmax(z/T)`, scaled by `scale`; **adds** `scale·∂/∂z = scale·T·(p(T) − p_old(T))` into `dz`.
pub fn distillation(
    z: &[f32],
    old_logits: &[f32],
    temperature: f32,
    scale: f32,
    dz: &mut [f32],
) -> f32 {
    let n = z.len();
    let mut p = vec![0.0f32; n];
    let mut q = vec![0.0f32; n];
    softmax(z, temperature, &mut p);
    softmax(old_logits, temperature, &mut q);
    let mut loss = 0.0f32;
    for i in 0..n {
        loss -= q[i] * p[i].max(1e-30).ln();
        dz[i] += scale * temperature * (p[i] - q[i]);
    }
    loss * temperature * temperature * scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::SeedableRng;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / (a.abs() + b.abs() + 1e-4)
    }

    #[test]
    fn head_and_cross_entropy_gradients_match_finite_differences() {
        let (h, c) = (5, 4);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let w = init_head(h, c, &mut rng);
        let x: Vec<f32> = (0..h).map(|_| rng.random_range(-1.0..1.0)).collect();
        let loss = |w: &[f32], x: &[f32]| {
            let mut z = vec![0.0; c];
            head_forward(w, h, x, &mut z);
            let mut d = vec![0.0; c];
            cross_entropy(&z, 2, 1.0, &mut d) as f64
        };
        let mut z = vec![0.0; c];
        head_forward(&w, h, &x, &mut z);
        let mut dz = vec![0.0; c];
        cross_entropy(&z, 2, 1.0, &mut dz);
        let mut gw = vec![0.0; w.len()];
        let mut dx = vec![0.0; h];
        head_backward(&w, h, &x, &dz, &mut gw, &mut dx);
        let e = 1e-3;
        for i in 0..w.len() {
            let (mut p, mut m) = (w.clone(), w.clone());
            p[i] += e;
            m[i] -= e;
            let fd = (loss(&p, &x) - loss(&m, &x)) / (2.0 * e as f64);
            assert!(rel(fd, gw[i] as f64) < 1e-2, "w[{i}]: fd {fd} vs {}", gw[i]);
        }
        for i in 0..h {
            let (mut p, mut m) = (x.clone(), x.clone());
            p[i] += e;
            m[i] -= e;
            let fd = (loss(&w, &p) - loss(&w, &m)) / (2.0 * e as f64);
            assert!(rel(fd, dx[i] as f64) < 1e-2, "x[{i}]: fd {fd} vs {}", dx[i]);
        }
    }

    #[test]
    fn distillation_gradient_matches_finite_differences() {
        let z = [0.3f32, -1.2, 2.0, 0.1];
        let old = [1.0f32, 0.5, -0.5, 0.0];
        let mut dz = vec![0.0; 4];
        distillation(&z, &old, 2.0, 0.7, &mut dz);
        for i in 0..4 {
            let e = 1e-3;
            let (mut p, mut m) = (z, z);
            p[i] += e;
            m[i] -= e;
            let mut sink = vec![0.0; 4];
            let fd = (distillation(&p, &old, 2.0, 0.7, &mut sink) as f64
                - distillation(&m, &old, 2.0, 0.7, &mut sink) as f64)
                / (2.0 * e as f64);
            assert!(rel(fd, dz[i] as f64) < 1e-2, "{i}: fd {fd} vs {}", dz[i]);
        }
    }

    #[test]
    fn distillation_is_minimal_when_the_new_logits_equal_the_old() {
        let old = [1.0f32, 0.5, -0.5];
        let mut d = vec![0.0; 3];
        let at = distillation(&old, &old, 2.0, 1.0, &mut d);
        assert!(d.iter().all(|x| x.abs() < 1e-6));
        let off = distillation(&[0.0, 0.0, 3.0], &old, 2.0, 1.0, &mut d);
        assert!(off > at);
    }
}
