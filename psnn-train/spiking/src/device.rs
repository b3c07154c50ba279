//! Evaluation through psnn-core: the device's inference engine (f32 or fixed-point) on a decoded
//! model file — what runs on the sensor, not the trainer's forward pass.
//!
//! One loop serves both the accuracy and the calibration figures: per sample, K Monte-Carlo passes
//! (pass `p` of sample `k` seeded `sample_seed(seed, k) + p`, exactly as psnn-core's `mc_vote`, which
//! the tests compare it with), each giving the engine's class and its softmax of `λ·spike count`.

use core::fmt;

use psnn_core::engine::{Engine, Mode, Potential, Window};
use psnn_core::model::{Model, Numeric};
use psnn_core::{EngineError, StepError};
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

/// Why the device path could not evaluate a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceError {
    /// The model does not fit the host engine, or the head does not exist.
    Engine(EngineError),
    /// A sample's spike train was rejected by the engine.
    Sample {
        /// Index of the sample in the evaluated slice.
        index: usize,
        /// What the engine found.
        error: StepError,
    },
    /// More Monte-Carlo passes than psnn-core's `u16` vote counters hold.
    TooManyPasses(usize),
}

impl fmt::Display for DeviceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeviceError::Engine(e) => write!(f, "{e}"),
            DeviceError::Sample { index, error } => write!(f, "sample {index}: {error}"),
            DeviceError::TooManyPasses(p) => write!(
                f,
                "{p} evaluation passes: psnn-core counts at most {} votes",
                u16::MAX
            ),
        }
    }
}

impl std::error::Error for DeviceError {}

impl From<EngineError> for DeviceError {
    fn from(e: EngineError) -> Self {
        DeviceError::Engine(e)
    }
}

/// What the device's passes over one sample give.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleVotes {
    /// The majority vote over the passes, ties to the lowest class (`McVotes::prediction`).
    pub prediction: u16,
    /// Passes that voted for each class.
    pub votes: Vec<u16>,
    /// Mean over the passes of the engine's `softmax(λ · head spike counts)`.
    pub spike_softmax: Vec<f32>,
}

/// A numeric path whose probabilities can be read as f32.
trait ToF32: Potential {
    fn to_f32(self) -> f32;
}

impl ToF32 for f32 {
    fn to_f32(self) -> f32 {
        self
    }
}

impl ToF32 for psnn_core::I16F16 {
    fn to_f32(self) -> f32 {
        self.to_num()
    }
}

fn run<T: ToF32>(
    model: &Model<'_>,
    head: usize,
    samples: &[Sample],
    mode: EvalMode,
    seed: u64,
) -> Result<Vec<SampleVotes>, DeviceError> {
    let (core_mode, passes) = match mode {
        EvalMode::Deterministic => (Mode::Deterministic, 1u16),
        EvalMode::Stochastic { passes } => (
            Mode::Stochastic,
            u16::try_from(passes.max(1)).map_err(|_| DeviceError::TooManyPasses(passes))?,
        ),
    };
    // Validate once (capacity, numeric, head) before the parallel loop.
    let n = HostEngine::<T>::new(model, head, core_mode, 0)?.n_classes();
    samples
        .par_iter()
        .enumerate()
        .map(|(k, s)| {
            let mut e = HostEngine::<T>::new(model, head, core_mode, 0)?;
            let w = TrainWindow(&s.spikes);
            let base = sample_seed(seed, k);
            let mut votes = vec![0u16; n];
            let mut soft = vec![0f64; n];
            let mut buf = [T::default(); 64];
            for p in 0..passes {
                let c = e
                    .classify(&w, base.wrapping_add(u64::from(p)))
                    .map_err(|error| DeviceError::Sample { index: k, error })?;
                votes[c] += 1;
                let m = e.probabilities(&mut buf[..n]);
                for (a, b) in soft.iter_mut().zip(&buf[..m]) {
                    *a += f64::from(b.to_f32());
                }
            }
            Ok(SampleVotes {
                prediction: psnn_core::engine::argmax(&votes) as u16,
                votes,
                spike_softmax: soft
                    .iter()
                    .map(|&s| (s / f64::from(passes)) as f32)
                    .collect(),
            })
        })
        .collect()
}

/// The passes of `model`'s head `head` over `samples`, on the engine matching the file's numeric
/// (deterministic firing is one pass).
pub fn evaluate(
    model: &Model<'_>,
    head: usize,
    samples: &[Sample],
    mode: EvalMode,
    seed: u64,
) -> Result<Vec<SampleVotes>, DeviceError> {
    match model.numeric() {
        Numeric::F32 => run::<f32>(model, head, samples, mode, seed),
        Numeric::Fixed => run::<psnn_core::I16F16>(model, head, samples, mode, seed),
    }
}

/// Predictions of `model`'s head `head` for `samples` ([`evaluate`]'s majority votes). Sample `k` pass
/// `p` is seeded `sample_seed(seed, k) + p`, as in the trainer's `predict`.
pub fn predict(
    model: &Model<'_>,
    head: usize,
    samples: &[Sample],
    mode: EvalMode,
    seed: u64,
) -> Result<Vec<u16>, DeviceError> {
    Ok(evaluate(model, head, samples, mode, seed)?
        .into_iter()
        .map(|v| v.prediction)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::encode_network;
    use crate::{Network, PsnnConfig};
    use psnn_core::mc::mc_vote;
    use psnn_data::synthetic::{generate, SyntheticConfig};

    fn model_bytes(numeric: Numeric) -> (Vec<u8>, Vec<Sample>) {
        let bench = generate(&SyntheticConfig {
            per_class: Some(2),
            n_steps: 40,
            ..SyntheticConfig::default()
        });
        let cfg = PsnnConfig::default();
        let mut net = Network::new(cfg.neuron(), 156, &[32, 32], 2.0, Some(-6.0), 5);
        net.add_head(20, 2.0, Some(-6.0), 5);
        (
            encode_network(&net, numeric).unwrap(),
            bench.tasks[0].test.clone(),
        )
    }

    /// psnn-core's own `mc_vote` over 7 passes: the votes and the prediction.
    fn core_vote<T: Potential>(model: &Model<'_>, s: &Sample, seed: u64) -> (Vec<u16>, usize) {
        let mut e = HostEngine::<T>::new(model, 0, Mode::Stochastic, 0).unwrap();
        let r = mc_vote(&mut e, &TrainWindow(&s.spikes), 7, seed).unwrap();
        (r.votes().to_vec(), r.prediction())
    }

    #[test]
    fn the_passes_are_psnn_cores_mc_vote() {
        for numeric in [Numeric::F32, Numeric::Fixed] {
            let (bytes, samples) = model_bytes(numeric);
            let model = Model::decode(&bytes).unwrap();
            let got = evaluate(&model, 0, &samples, EvalMode::Stochastic { passes: 7 }, 3).unwrap();
            let mut spread = 0;
            for (k, (v, s)) in got.iter().zip(&samples).enumerate() {
                let want = match numeric {
                    Numeric::F32 => core_vote::<f32>(&model, s, sample_seed(3, k)),
                    Numeric::Fixed => core_vote::<psnn_core::I16F16>(&model, s, sample_seed(3, k)),
                };
                assert_eq!(v.votes, want.0[..v.votes.len()], "{numeric:?} sample {k}");
                assert_eq!(usize::from(v.prediction), want.1, "{numeric:?} sample {k}");
                spread += usize::from(v.votes.iter().filter(|&&c| c > 0).count() > 1);
                let sum: f32 = v.spike_softmax.iter().sum();
                assert!((sum - 1.0).abs() < 2e-3, "softmax sums to {sum}");
            }
            // The passes differ (the test would pass trivially if every pass gave the same class).
            assert!(spread > 0, "{numeric:?}: every sample's passes agree");
        }
    }

    #[test]
    fn bad_requests_are_errors() {
        let (bytes, samples) = model_bytes(Numeric::F32);
        let model = Model::decode(&bytes).unwrap();
        let e = evaluate(
            &model,
            0,
            &samples,
            EvalMode::Stochastic { passes: 65_536 },
            1,
        )
        .unwrap_err();
        assert_eq!(e, DeviceError::TooManyPasses(65_536));
        assert!(e.to_string().contains("65536"), "{e}");
        let e = predict(&model, 1, &samples, EvalMode::Deterministic, 1).unwrap_err();
        assert!(matches!(e, DeviceError::Engine(_)), "{e:?}");
    }
}
