//! psnn-spiking: the probabilistic spiking network (PSNN) and its variational continual-learning
//! form (PSNN-VCL), the family of methods that runs on psnn-core.
//!
//! Top-down: [`config`] holds every hyper-parameter the paper leaves open (with the reason for each
//! default), [`network`] the layers (μ and, for VCL, log σ²), [`forward`] the stochastic forward pass that
//! records what BPTT needs, [`backward`] the straight-through BPTT, [`posterior`] the Gaussian KL of
//! Eq. 8, [`trainer`] the data-parallel mini-batch loop, and [`learner`] the one learner whose
//! strategy makes it PSNN-NAIVE, PSNN-JT or PSNN-VCL behind [`psnn_cl::ContinualLearner`]. Between
//! the trainer and psnn-core: [`export`] converts a network to and from psnn-core's model file, and
//! [`device`] evaluates a model file through psnn-core's engine (what runs on the sensor).
//!
//! The neuron itself is not defined here: every step calls `psnn_core::lif`.
#![forbid(unsafe_code)]

pub mod backward;
pub mod config;
pub mod curvature;
pub mod device;
pub mod diagnostics;
mod draws;
pub mod export;
pub mod forward;
#[cfg(test)]
mod gradcheck;
pub mod head_init;
pub mod laplace;
pub mod learner;
pub mod network;
pub mod posterior;
mod rows;
pub mod trainer;

pub use config::{EvalMode, PsnnConfig};
pub use learner::{eval_seed, PsnnLearner, PsnnStrategy};
pub use network::{Layer, Network};

/// The per-sample random stream of the forward pass (the one psnn-core's engine uses, so a trainer
/// forward and a device forward with the same seed draw the same spikes).
pub type SampleRng = psnn_core::rng::Xoshiro128PlusPlus;

/// A fresh per-sample stream from a 64-bit seed.
pub fn sample_rng(seed: u64) -> SampleRng {
    use rand::SeedableRng;
    SampleRng::seed_from_u64(seed)
}

/// Mix several words into one seed (SplitMix64 finaliser), so that per-sample streams derived from
/// (run seed, task, epoch, position) are independent of thread scheduling.
pub fn mix_seed(words: &[u64]) -> u64 {
    let mut h: u64 = 0x9E37_79B9_7F4A_7C15;
    for &w in words {
        h ^= w.wrapping_add(0x9E37_79B9_7F4A_7C15);
        h = h.wrapping_add(h << 6).wrapping_add(h >> 2);
        let mut z = h;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h = z ^ (z >> 31);
    }
    h
}

/// Map every `chunk`-sized slice of `items` (slice `c` is `items[c·chunk ..]`) in parallel and fold
/// the results in slice order, `window` slices at a time: the fold sees exactly the sequence of a
/// full `par_chunks(chunk).map(..).collect()` followed by an in-order fold (so the result does not
/// depend on the thread count or on `window`), but at most `window` results are alive at once — a
/// per-slice result can be a full copy of the network's weights.
pub(crate) fn map_fold_in_order<I: Sync, T: Send>(
    items: &[I],
    chunk: usize,
    window: usize,
    map: impl Fn(usize, &[I]) -> T + Sync,
    mut fold: impl FnMut(T),
) {
    use rayon::prelude::*;
    let slices: Vec<&[I]> = items.chunks(chunk.max(1)).collect();
    let window = window.max(1);
    for (w, group) in slices.chunks(window).enumerate() {
        let parts: Vec<T> = group
            .par_iter()
            .enumerate()
            .map(|(k, s)| map(w * window + k, s))
            .collect();
        parts.into_iter().for_each(&mut fold);
    }
}

psnn_build::code_version!(psnn_cl, psnn_data, psnn_kernels);

#[cfg(test)]
mod tests {
    use super::map_fold_in_order;

    #[test]
    fn the_in_order_fold_does_not_depend_on_the_window() {
        // Float sums of chunk sums: any reordering would change the bits.
        let items: Vec<f32> = (0..203)
            .map(|i| ((i * 7919) % 1000) as f32 * 1e-3 + 1e-7)
            .collect();
        let fold_with = |window: usize| {
            let mut order = Vec::new();
            let mut total = 0.0f32;
            map_fold_in_order(
                &items,
                8,
                window,
                |c, s| (c, s.iter().fold(0.0f32, |a, &x| a + x)),
                |(c, x)| {
                    order.push(c);
                    total += x;
                },
            );
            (order, total.to_bits())
        };
        let (order, bits) = fold_with(1);
        assert_eq!(order, (0..items.len().div_ceil(8)).collect::<Vec<_>>());
        for w in [2, 3, 16, 1000] {
            assert_eq!(fold_with(w), (order.clone(), bits), "window {w}");
        }
    }
}
