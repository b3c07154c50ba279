//! Predictive distributions of a trained model on a test set, next to the predictions the accuracy
//! counts, for the calibration figures ([`psnn_cl::calibration`]).
//!
//! - A PSNN is evaluated on **psnn-core's engine** (the device path), f32 or fixed point as its model
//!   file says, by [`psnn_spiking::device::evaluate`] (K Monte-Carlo passes per sample, as psnn-core's
//!   `mc_vote`). Two distributions come out of the same passes: [`Distribution::Vote`], the vote fractions (coarse:
//!   steps of 1/K), and [`Distribution::SpikeSoftmax`], the mean over the passes of the engine's
//!   softmax of `λ·spike count`. Deterministic firing is one pass.
//! - Any learner through [`psnn_cl::ContinualLearner::predict_proba`]: [`Distribution::Softmax`]
//!   for the ANN baselines (ANN-VCL: the mean over its weight samples); for a PSNN evaluated with the
//!   trainer's forward pass it is the vote distribution.

use psnn_cl::learner::{argmax, ContinualLearner};
use psnn_core::model::Model;
use psnn_data::Sample;
use psnn_spiking::device::{DeviceError, SampleVotes};
use psnn_spiking::EvalMode;
use serde::{Deserialize, Serialize};

/// Which predictive distribution a figure is of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    /// PSNN: the fraction of the K Monte-Carlo passes that voted for each class.
    Vote,
    /// PSNN: the mean over the K passes of `softmax(λ · head spike counts)`.
    SpikeSoftmax,
    /// ANN: the softmax of the head's logits (ANN-VCL: averaged over its weight samples).
    Softmax,
}

impl Distribution {
    /// The JSON and table name.
    pub fn name(self) -> &'static str {
        match self {
            Distribution::Vote => "vote",
            Distribution::SpikeSoftmax => "spike_softmax",
            Distribution::Softmax => "softmax",
        }
    }

    /// One line saying what the distribution is (written into the results JSON).
    pub fn description(self) -> &'static str {
        match self {
            Distribution::Vote => {
                "PSNN on psnn-core: fraction of the K Monte-Carlo passes voting for each class (steps of 1/K)"
            }
            Distribution::SpikeSoftmax => {
                "PSNN on psnn-core: mean over the K passes of softmax(lambda * head spike counts)"
            }
            Distribution::Softmax => {
                "ANN: softmax of the head's logits (ANN-VCL: mean over its weight samples); a PSNN evaluated by the trainer: its vote distribution"
            }
        }
    }
}

/// Predictions and predictive distributions of one head on one test set.
#[derive(Clone, Debug, PartialEq)]
pub struct Predictive {
    /// The predictions the accuracy counts (PSNN: majority vote, ties to the lowest class).
    pub labels: Vec<u16>,
    /// The distributions, one row per sample.
    pub dists: Vec<(Distribution, Vec<Vec<f32>>)>,
}

/// Predictions and the vote and spike-softmax distributions of `model`'s head `head` on `samples`,
/// on the engine of the file's numeric.
pub fn device(
    model: &Model<'_>,
    head: usize,
    samples: &[Sample],
    mode: EvalMode,
    seed: u64,
) -> Result<Predictive, DeviceError> {
    let out = psnn_spiking::device::evaluate(model, head, samples, mode, seed)?;
    // Every pass casts one vote, so the votes sum to the pass count.
    let fractions = |v: &SampleVotes| {
        let passes = f32::from(v.votes.iter().sum::<u16>());
        v.votes.iter().map(|&c| f32::from(c) / passes).collect()
    };
    let vote = out.iter().map(fractions).collect();
    let labels = out.iter().map(|v| v.prediction).collect();
    let soft = out.into_iter().map(|v| v.spike_softmax).collect();
    Ok(Predictive {
        labels,
        dists: vec![
            (Distribution::Vote, vote),
            (Distribution::SpikeSoftmax, soft),
        ],
    })
}

/// Predictions (the argmax, ties to the lowest class — every learner's default `predict`) and the
/// distribution of `learner.predict_proba`.
pub fn learner(learner: &dyn ContinualLearner, task: usize, samples: &[Sample]) -> Predictive {
    let p = learner.predict_proba(task, samples);
    Predictive {
        labels: p.iter().map(|r| argmax(r)).collect(),
        dists: vec![(Distribution::Softmax, p)],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use psnn_core::model::Numeric;
    use psnn_data::synthetic::{generate, SyntheticConfig};
    use psnn_spiking::export::encode_network;
    use psnn_spiking::{Network, PsnnConfig};

    #[test]
    fn device_distributions_are_proper_and_their_vote_argmax_is_the_prediction() {
        let bench = generate(&SyntheticConfig {
            per_class: Some(2),
            n_steps: 40,
            ..SyntheticConfig::default()
        });
        let cfg = PsnnConfig::default();
        let mut net = Network::new(cfg.neuron(), 156, &[32, 32], 2.0, Some(-6.0), 5);
        net.add_head(20, 2.0, Some(-6.0), 5);
        let samples = &bench.tasks[0].test;
        for numeric in [Numeric::F32, Numeric::Fixed] {
            let bytes = encode_network(&net, numeric).unwrap();
            let model = Model::decode(&bytes).unwrap();
            for mode in [EvalMode::Stochastic { passes: 5 }, EvalMode::Deterministic] {
                let p = device(&model, 0, samples, mode, 9).unwrap();
                let k = match mode {
                    EvalMode::Stochastic { passes } => passes as f32,
                    EvalMode::Deterministic => 1.0,
                };
                for (d, rows) in &p.dists {
                    assert_eq!(rows.len(), samples.len());
                    for (r, &l) in rows.iter().zip(&p.labels) {
                        assert_eq!(r.len(), 20);
                        let sum: f32 = r.iter().sum();
                        assert!((sum - 1.0).abs() < 2e-3, "{d:?} sums to {sum}");
                        if *d == Distribution::Vote {
                            assert!(r.iter().all(|&x| (x * k - (x * k).round()).abs() < 1e-4));
                            assert_eq!(argmax(r), l, "the vote's argmax is the prediction");
                        }
                    }
                }
            }
        }
        let e = device(
            &Model::decode(&encode_network(&net, Numeric::F32).unwrap()).unwrap(),
            0,
            samples,
            EvalMode::Stochastic { passes: 65_536 },
            1,
        )
        .unwrap_err();
        assert!(e.to_string().contains("65536"), "{e}");
    }
}
