//! Evaluation through psnn-core: the device's inference engine (f32 or fixed-point) on a decoded
//! model file — what runs on the sensor, not the trainer's forward pass.

use psnn_core::engine::{Engine, Mode, Potential, Window};
use psnn_core::mc::mc_vote;
use psnn_core::model::{Model, Numeric};
use psnn_core::EngineError;
use rayon::prelude::*;

use crate::trainer::sample_seed;
use crate::EvalMode;
use psnn_data::{Sample, SpikeTrain};

/// A sample's spike train as a psnn-core input window.
struct TrainWindow<'a>(&'a SpikeTrain);

impl Window for TrainWindow<'_> {
    fn steps(&self) -> usize {
        self.0.n_steps()
    }
    fn active(&self, t: usize) -> &[u16] {
        if t < self.0.n_steps() {
            self.0.active(t)
        } else {
            &[]
        }
    }
}

/// Engine capacities for host-side evaluation: up to 4 trunk layers of ≤ 256 neurons, heads ≤ 64.
type HostEngine<'m, T> = Engine<'m, T, 4, 256, 64>;

fn run<T: Potential>(
    model: &Model<'_>,
    head: usize,
    samples: &[Sample],
    mode: EvalMode,
    seed: u64,
) -> Result<Vec<u16>, EngineError> {
    let core_mode = match mode {
        EvalMode::Deterministic => Mode::Deterministic,
        EvalMode::Stochastic { .. } => Mode::Stochastic,
    };
    // Validate once (capacity, numeric, head) before the parallel loop.
    HostEngine::<T>::new(model, head, core_mode, 0)?;
    Ok(samples
        .par_iter()
        .enumerate()
        .map(|(k, s)| {
            let mut e = HostEngine::<T>::new(model, head, core_mode, 0).expect("validated");
            let w = TrainWindow(&s.spikes);
            let base = sample_seed(seed, k);
            let c = match mode {
                EvalMode::Deterministic => e.classify(&w, base),
                EvalMode::Stochastic { passes } => {
                    mc_vote(&mut e, &w, passes.max(1) as u16, base).map(|v| v.prediction())
                }
            };
            c.expect("spike trains are ascending and in range") as u16
        })
        .collect())
}

/// Predictions of `model`'s head `head` for `samples`, on the engine matching the file's numeric.
/// Sample `k` pass `p` is seeded `sample_seed(seed, k) + p`, as in the trainer's `predict`.
pub fn predict(
    model: &Model<'_>,
    head: usize,
    samples: &[Sample],
    mode: EvalMode,
    seed: u64,
) -> Result<Vec<u16>, EngineError> {
    match model.numeric() {
        Numeric::F32 => run::<f32>(model, head, samples, mode, seed),
        Numeric::Fixed => run::<fixed::types::I16F16>(model, head, samples, mode, seed),
    }
}
