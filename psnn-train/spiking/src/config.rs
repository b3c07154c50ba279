//! Hyper-parameters of PSNN / PSNN-VCL. The paper fixes the architecture (156→128→128→c), batch 20,
//! Adam 1e-3 and 50 epochs; everything else is our choice, documented here with the reason.

use psnn_cl::optim::AdamConfig;
pub use psnn_core::NeuronParams;
use serde::Serialize;

/// How a trained network is queried at evaluation time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum EvalMode {
    /// Stochastic spikes (the trained regime); `passes` independent passes, each predicting the argmax
    /// of its spike counts, majority vote (ties to the lowest class) — psnn-core's `mc_vote`, pass `p`
    /// seeded with `seed + p`.
    Stochastic {
        /// Number of passes (≥ 1).
        passes: usize,
    },
    /// Deterministic firing `u ≥ V_th` (one pass, draws nothing).
    Deterministic,
}

/// Everything a PSNN learner needs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PsnnConfig {
    /// Hidden layer widths (paper: 128, 128).
    pub hidden: Vec<usize>,
    /// Membrane decay τ. 0.5: the reference found 0.5–0.95 trainable and 0.95 broke Slip.
    pub tau: f32,
    /// Firing threshold V_th (1.0; 0.5 was clearly worse in the reference).
    pub v_th: f32,
    /// Logit scale λ: logits = λ · spike count of the head (0.2, the reference's value; 0.5 trained
    /// Container no better and forgot more under NAIVE — see TRAINING.md).
    pub lambda: f32,
    /// Base escape noise σ₀: the point-estimate PSNN's σ, and the base term of VCL's σ_i(t) (0.25;
    /// 0.5 was clearly worse; without a base term VCL's σ is set by weight variances alone and the
    /// reference collapsed).
    pub base_sigma: f32,
    /// Lower bound of σ_i(t) (guards a silent-input neuron in a σ₀ = 0 model from dividing by 0).
    pub sigma_floor: f32,
    /// Mini-batch size (paper: 20).
    pub batch_size: usize,
    /// Epochs per task (paper: 50). Joint training runs this many epochs over the union.
    pub epochs: usize,
    /// Adam settings (paper: lr 1e-3).
    pub adam: AdamConfig,
    /// Learning-rate multiplier for log-variances (1.0 = same as μ).
    pub logvar_lr_scale: f32,
    /// Normalise the log-variances' Adam steps per layer instead of per weight
    /// ([`psnn_cl::optim::Adam::tensorwise`]).
    pub logvar_tensorwise: bool,
    /// Initial weight std = `init_gain / sqrt(fan_in)` (the reference's N(0, 1/√fan_in)).
    pub init_gain: f32,
    /// Initial log σ_w² of VCL posteriors (−11: the reference's working value; −6 forgot as NAIVE).
    pub init_logvar: f32,
    /// Variance of the task-1 prior and of every new head's prior (Alg. 1 line 1: N(0, 1)).
    pub prior_var: f32,
    /// Multiplier of KL/N_task in the loss (1.0 = Eq. 8 per sample). 0.1, chosen on the validation
    /// carve-out over 4 run seeds (TRAINING.md): with 1.0 the anchor, ∝ 1/N_task, all but freezes the
    /// small last task (Slip, 64 training samples there) — ACC 76.1 against 81.7 %.
    pub kl_scale: f32,
    /// γ of the curvature correction ([`super::curvature`]): after each task the trunk precision
    /// gains `γ·N_task·F` (sampled Fisher of the means). 0 = off (Alg. 1 as written).
    pub curvature: f32,
    /// Evaluation mode of `predict` (default 5-pass MC voting: the network is trained stochastic, and
    /// voting only costs inference).
    pub eval: EvalMode,
    /// Gradient magnitudes below this are flushed to zero in BPTT (τ^t decay otherwise produces
    /// subnormal floats, which made the reference 70× slower).
    pub flush_below: f32,
}

impl Default for PsnnConfig {
    fn default() -> Self {
        Self {
            hidden: vec![128, 128],
            tau: 0.5,
            v_th: 1.0,
            lambda: 0.2,
            base_sigma: 0.25,
            sigma_floor: 1e-3,
            batch_size: 20,
            epochs: 50,
            adam: AdamConfig::default(),
            logvar_lr_scale: 1.0,
            logvar_tensorwise: false,
            init_gain: 1.0,
            init_logvar: -11.0,
            prior_var: 1.0,
            kl_scale: 0.1,
            curvature: 0.0,
            eval: EvalMode::Stochastic { passes: 5 },
            flush_below: 1e-30,
        }
    }
}

/// A knob name [`PsnnConfig::set`] does not know.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownKnob(pub String);

impl std::fmt::Display for UnknownKnob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "unknown PSNN knob `{}`", self.0)
    }
}

impl std::error::Error for UnknownKnob {}

impl PsnnConfig {
    /// The knobs [`PsnnConfig::set`] takes, by name (the tuning grid's keys).
    pub const KNOBS: [&'static str; 12] = [
        "tau",
        "v_th",
        "lambda",
        "base_sigma",
        "init_logvar",
        "prior_var",
        "kl_scale",
        "curvature",
        "logvar_lr_scale",
        "logvar_tensorwise",
        "init_gain",
        "eval_passes",
    ];

    /// Set one knob by name from a number (`logvar_tensorwise`: ≠ 0 = on; `eval_passes`: < 1 =
    /// deterministic firing, else that many MC votes) — the one place tuning commands map names to
    /// fields.
    pub fn set(&mut self, key: &str, v: f32) -> Result<(), UnknownKnob> {
        match key {
            "tau" => self.tau = v,
            "v_th" => self.v_th = v,
            "lambda" => self.lambda = v,
            "base_sigma" => self.base_sigma = v,
            "init_logvar" => self.init_logvar = v,
            "prior_var" => self.prior_var = v,
            "kl_scale" => self.kl_scale = v,
            "curvature" => self.curvature = v,
            "logvar_lr_scale" => self.logvar_lr_scale = v,
            "logvar_tensorwise" => self.logvar_tensorwise = v != 0.0,
            "init_gain" => self.init_gain = v,
            "eval_passes" => {
                self.eval = if v < 1.0 {
                    EvalMode::Deterministic
                } else {
                    EvalMode::Stochastic { passes: v as usize }
                }
            }
            _ => return Err(UnknownKnob(key.to_string())),
        }
        Ok(())
    }

    /// The neuron parameters shared with psnn-core.
    pub fn neuron(&self) -> NeuronParams {
        NeuronParams {
            tau: self.tau,
            v_th: self.v_th,
            lambda: self.lambda,
            base_sigma: self.base_sigma,
            sigma_floor: self.sigma_floor,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_knob_is_settable_and_changes_the_config() {
        for key in PsnnConfig::KNOBS {
            let mut c = PsnnConfig::default();
            c.set(key, 7.0).unwrap();
            assert_ne!(
                format!("{c:?}"),
                format!("{:?}", PsnnConfig::default()),
                "{key}"
            );
        }
        let mut c = PsnnConfig::default();
        c.set("eval_passes", 3.0).unwrap();
        assert_eq!(c.eval, EvalMode::Stochastic { passes: 3 });
        assert_eq!(c.set("sigma", 1.0), Err(UnknownKnob("sigma".into())));
    }
}
