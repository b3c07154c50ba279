//! Slice forms of [`super::escape_sigma`] and [`super::firing_probability`] for a whole layer,
//! bit-identical to the scalar kernels element by element.
//!
//! The scalar `exp` and `sqrt` branch to an out-of-line routine for rare arguments, which keeps a
//! loop over neurons from vectorising. Here the common case runs branch-free over the slice (the
//! compiler vectorises it: the trainer's forward spends most of its time in these two passes), and
//! the few elements outside it are recomputed by the scalar kernel.

use super::f32math::{exp_in_range, sqrt_normal};

/// `out[i] = escape_sigma(base_sigma, var_sums[i], sigma_floor)` (the shorter slice sets the length).
///
/// Inlined, so that a caller compiled for a wider vector unit (the trainer's AVX2 forward pass)
/// vectorises it at that width; the lanes compute the same IEEE operations, so the bits are the same.
#[inline]
pub fn escape_sigmas(base_sigma: f32, var_sums: &[f32], sigma_floor: f32, out: &mut [f32]) {
    let b2 = base_sigma * base_sigma;
    let mut edge = false;
    for (o, &v) in out.iter_mut().zip(var_sums) {
        let x = b2 + v;
        edge |= !(f32::MIN_POSITIVE..f32::INFINITY).contains(&x);
        let s = sqrt_normal(x);
        *o = if s > sigma_floor { s } else { sigma_floor };
    }
    if edge {
        for (o, &v) in out.iter_mut().zip(var_sums) {
            let x = b2 + v;
            if !(f32::MIN_POSITIVE..f32::INFINITY).contains(&x) {
                *o = super::escape_sigma(base_sigma, v, sigma_floor);
            }
        }
    }
}

/// `out[i] = firing_probability(u[i], v_th, sigma[i])` (the shortest slice sets the length).
/// Inlined for the same reason as [`escape_sigmas`].
#[inline]
pub fn firing_probabilities(u: &[f32], v_th: f32, sigma: &[f32], out: &mut [f32]) {
    let mut edge = false;
    for ((o, &u), &s) in out.iter_mut().zip(u).zip(sigma) {
        let x = -((u - v_th) / s);
        edge |= !(x > -87.0 && x < 88.0);
        // In range the clamp is the identity; outside it only keeps 2^k a normal number (the
        // element is redone below). `max`/`min`, not `clamp`: NaN must map to a finite value.
        #[allow(clippy::manual_clamp)]
        let e = exp_in_range(x.max(-87.0).min(88.0));
        *o = 1.0 / (1.0 + e);
    }
    if edge {
        for ((o, &u), &s) in out.iter_mut().zip(u).zip(sigma) {
            let x = -((u - v_th) / s);
            if !(x > -87.0 && x < 88.0) {
                *o = super::firing_probability(u, v_th, s);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{escape_sigma, firing_probability};
    use super::*;
    use crate::rng::Xoshiro128PlusPlus;
    use rand_core::{Rng, SeedableRng};

    fn uniform(rng: &mut Xoshiro128PlusPlus, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((rng.next_u32() >> 8) as f32 / 16_777_216.0)
    }

    #[test]
    fn slices_equal_the_scalar_kernels_bit_for_bit() {
        let mut rng = Xoshiro128PlusPlus::seed_from_u64(9);
        let specials = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            1e-40,
            -1e-3,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            21.75,
            -21.75,
            22.2,
            -22.0,
            1e30,
            -1e30,
        ];
        for round in 0..200 {
            let n = 1 + round % 37;
            let mut u = [0f32; 37];
            let mut v = [0f32; 37];
            let mut s = [0f32; 37];
            for i in 0..n {
                u[i] = uniform(&mut rng, -30.0, 30.0);
                v[i] = uniform(&mut rng, 0.0, 2.0) * if round % 3 == 0 { 1e-5 } else { 1.0 };
                s[i] = uniform(&mut rng, 1e-3, 3.0);
                if rng.next_u32() % 7 == 0 {
                    let k = rng.next_u32() as usize % specials.len();
                    match rng.next_u32() % 3 {
                        0 => u[i] = specials[k],
                        1 => v[i] = specials[k],
                        _ => s[i] = specials[k],
                    }
                }
            }
            for (base, floor) in [(0.25f32, 1e-3f32), (0.0, 1e-3), (0.0, 0.0)] {
                let mut got = [0f32; 37];
                escape_sigmas(base, &v[..n], floor, &mut got[..n]);
                for i in 0..n {
                    let want = escape_sigma(base, v[i], floor);
                    assert_eq!(
                        got[i].to_bits(),
                        want.to_bits(),
                        "σ({base}, {}, {floor})",
                        v[i]
                    );
                }
            }
            let mut got = [0f32; 37];
            firing_probabilities(&u[..n], 1.0, &s[..n], &mut got[..n]);
            for i in 0..n {
                let want = firing_probability(u[i], 1.0, s[i]);
                assert_eq!(got[i].to_bits(), want.to_bits(), "ρ({}, {})", u[i], s[i]);
            }
        }
    }

    #[test]
    fn dense_sweep_of_z_matches_the_scalar_kernel() {
        // Every z = (u − 1)/0.25 on a fine grid across the fast range and both edges.
        let u: [f32; 64] = core::array::from_fn(|i| i as f32);
        let s = [0.25f32; 64];
        let mut got = [0f32; 64];
        let mut x = -25.0f32;
        while x < 25.0 {
            let us: [f32; 64] = core::array::from_fn(|i| x + u[i] * 1e-3);
            firing_probabilities(&us, 1.0, &s, &mut got);
            for i in 0..64 {
                assert_eq!(
                    got[i].to_bits(),
                    firing_probability(us[i], 1.0, 0.25).to_bits()
                );
            }
            x += 0.061;
        }
    }
}
