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

/// How PSNN-VCL sets its posterior variances (the `posterior` knob).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum PosteriorRule {
    /// Alg. 1 as written: log σ² learnt by Adam on CE + KL (Eq. 8); the learnt posterior is the next
    /// task's prior (optionally sharpened by [`PsnnConfig::curvature`]).
    Alg1,
    /// Online Laplace (Ritter et al. 2018): after each task the precision of every weight is set to
    /// `1/σ²_prior + γ·N_task·F` (F = sampled diagonal Fisher of the means, γ = `curvature`),
    /// replacing whatever the variances did during the task ([`super::laplace`]).
    Laplace,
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
    /// Target spike rate of every neuron of a new point-estimate head (PSNN-NAIVE, PSNN-JT) on its
    /// task's training data, reached by shifting each neuron's incoming weights after the
    /// N(0, 1/√fan_in) draw ([`super::head_init`]); 0 = the plain draw (the paper's). 0.05: on
    /// trained trunks the plain 2-class Slip head ends one-class in 8 of 30 validation runs, a head
    /// calibrated to 0.05–0.2 in none (0.01: 6, 0.02: 3). PSNN-VCL's heads keep the plain draw
    /// (with the Alg. 1 posterior it never ended one-class there, and calibrated its ACC was 81.0
    /// against 82.4 %, 4 seeds).
    pub head_rate: f32,
    /// Initial log σ_w² of VCL posteriors (−11: the reference's working value; −6 forgot as NAIVE).
    pub init_logvar: f32,
    /// Variance of the task-1 prior and of every new head's prior (Alg. 1 line 1: N(0, 1)).
    pub prior_var: f32,
    /// When > 0, the task-1 and new-head priors are N(0, prior_fan_in / fan_in) per layer instead of
    /// N(0, prior_var) (a prior as wide as the initialisation; 0 = off, Alg. 1).
    pub prior_fan_in: f32,
    /// How the posterior variances are set ([`PosteriorRule`]).
    pub posterior: PosteriorRule,
    /// Whether log σ² is trained by Adam during a task. Alg. 1 does; under
    /// [`PosteriorRule::Laplace`] the variances can instead be held at the prior's during the task
    /// (the Laplace step sets them afterwards).
    pub learn_var: bool,
    /// Under [`PosteriorRule::Laplace`]: multiplier of the rank-one precision term along each
    /// neuron's mean presynaptic activity (the Fisher along that direction beyond what the diagonal
    /// already holds; 0 = diagonal Laplace, 1 = the Laplace estimate).
    pub coherent: f32,
    /// Under [`PosteriorRule::Laplace`] with `coherent > 0`: rank-one directions per trunk layer
    /// and task (the mean presynaptic activity, then the main axes of its variation between
    /// samples; [`super::laplace::input_directions`]).
    pub directions: usize,
    /// Stochastic passes per training sample of the Fisher after a task (curvature correction and
    /// Laplace step; 1 = one pass, as ANN-EWC).
    pub fisher_passes: usize,
    /// Size the KL is divided by: 0 = the task's training-set size N_task (Eq. 8 per sample), else
    /// this fixed number, so that the anchor's weight relative to the mean cross-entropy does not
    /// grow for a small task.
    pub kl_n: usize,
    /// Multiplier of KL/N_task in the loss (1.0 = Eq. 8 per sample). 0.1, chosen on the validation
    /// carve-out over 4 run seeds (TRAINING.md): with 1.0 the anchor, ∝ 1/N_task, all but freezes the
    /// small last task (Slip, 64 training samples there) — ACC 76.1 against 81.7 %. The Laplace
    /// rule's 3·10⁻⁵ (per `kl_n` samples) is the best of 10⁻⁵, 3·10⁻⁵ and 10⁻⁴ on the validation
    /// carve-outs of two generators (`docs/slip-shift.md`).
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
    /// The working configuration: PSNN-VCL's posterior is the online-Laplace one
    /// ([`PsnnConfig::set_posterior`] with [`PosteriorRule::Laplace`]).
    fn default() -> Self {
        let mut c = Self::alg1();
        c.set_posterior(PosteriorRule::Laplace);
        c
    }
}

impl PsnnConfig {
    /// The working configuration with PSNN-VCL's posterior as the paper's Alg. 1 (the method
    /// PSNN-VCL-ALG1).
    pub fn alg1() -> Self {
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
            head_rate: 0.05,
            init_logvar: -11.0,
            prior_var: 1.0,
            prior_fan_in: 0.0,
            posterior: PosteriorRule::Alg1,
            learn_var: true,
            kl_n: 0,
            coherent: 0.0,
            directions: 1,
            fisher_passes: 1,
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
    pub const KNOBS: [&'static str; 20] = [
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
        "head_rate",
        "eval_passes",
        "prior_fan_in",
        "posterior",
        "learn_var",
        "kl_n",
        "coherent",
        "directions",
        "fisher_passes",
    ];

    /// Set one knob by name from a number (`logvar_tensorwise`, `learn_var`: ≠ 0 = on;
    /// `eval_passes`: < 1 = deterministic firing, else that many MC votes; `posterior`: 0 = Alg. 1,
    /// 1 = Laplace, with all posterior knobs set as [`PsnnConfig::set_posterior`] does) — the one place tuning commands map names to fields.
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
            "head_rate" => self.head_rate = v,
            "prior_fan_in" => self.prior_fan_in = v,
            "posterior" => self.set_posterior(if v == 0.0 {
                PosteriorRule::Alg1
            } else {
                PosteriorRule::Laplace
            }),
            "learn_var" => self.learn_var = v != 0.0,
            "kl_n" => self.kl_n = v.max(0.0) as usize,
            "coherent" => self.coherent = v,
            "directions" => self.directions = v.max(0.0) as usize,
            "fisher_passes" => self.fisher_passes = v.max(1.0) as usize,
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

    /// Switch to the named configuration of `rule`: every posterior knob (`init_logvar`,
    /// `prior_var`, `prior_fan_in`, `learn_var`, `kl_n`, `kl_scale`, `curvature`, `coherent`,
    /// `directions`, `fisher_passes`) takes that rule's value; the other knobs are kept. The tuning
    /// knob `posterior` does this, so it goes first in a grid.
    ///
    /// * [`PosteriorRule::Alg1`]: the paper's Alg. 1 with this trainer's earlier choices (log σ²
    ///   init −11, N(0, 1) prior, KL × 0.1 / N_task, Adam on log σ², no curvature).
    /// * [`PosteriorRule::Laplace`]: the online-Laplace posterior ([`super::laplace`]) chosen on the
    ///   validation carve-out (TRAINING.md): prior N(0, 0.1/fan_in), variances held during a task,
    ///   KL × 3·10⁻⁵ per 500 samples, γ = 10⁶, rank-one terms × 3 along 4 activity directions.
    pub fn set_posterior(&mut self, rule: PosteriorRule) {
        self.posterior = rule;
        self.fisher_passes = 1;
        match rule {
            PosteriorRule::Alg1 => {
                self.init_logvar = -11.0;
                self.prior_var = 1.0;
                self.prior_fan_in = 0.0;
                self.learn_var = true;
                self.kl_n = 0;
                self.kl_scale = 0.1;
                self.curvature = 0.0;
                self.coherent = 0.0;
                self.directions = 1;
            }
            PosteriorRule::Laplace => {
                self.init_logvar = -11.0;
                self.prior_var = 1.0;
                self.prior_fan_in = 0.1;
                self.learn_var = false;
                self.kl_n = 500;
                self.kl_scale = 3e-5;
                self.curvature = 1e6;
                self.coherent = 3.0;
                self.directions = 4;
            }
        }
    }

    /// Variance of the fresh prior (task 1, new heads) of a layer with `fan_in` inputs.
    pub fn fresh_prior_var(&self, fan_in: usize) -> f32 {
        if self.prior_fan_in > 0.0 {
            self.prior_fan_in / fan_in.max(1) as f32
        } else {
            self.prior_var
        }
    }

    /// The size the KL of a task with `n_task` training samples is divided by.
    pub fn kl_divisor(&self, n_task: usize) -> usize {
        if self.kl_n > 0 {
            self.kl_n
        } else {
            n_task.max(1)
        }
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
            // 7 changes every numeric knob; 0 switches off the flags that are on by default.
            let changed = [7.0, 0.0].iter().any(|&v| {
                let mut c = PsnnConfig::default();
                c.set(key, v).unwrap();
                format!("{c:?}") != format!("{:?}", PsnnConfig::default())
            });
            assert!(changed, "{key}");
        }
        let mut c = PsnnConfig::default();
        c.set("eval_passes", 3.0).unwrap();
        assert_eq!(c.eval, EvalMode::Stochastic { passes: 3 });
        assert_eq!(c.set("sigma", 1.0), Err(UnknownKnob("sigma".into())));
    }

    #[test]
    fn the_working_configuration_is_the_laplace_recipe_and_alg1_is_one_knob_away() {
        let c = PsnnConfig::default();
        assert_eq!(c.posterior, PosteriorRule::Laplace);
        assert_eq!(
            (c.prior_fan_in, c.learn_var, c.kl_n, c.kl_scale, c.curvature),
            (0.1, false, 500, 3e-5, 1e6)
        );
        assert_eq!((c.coherent, c.directions, c.fisher_passes), (3.0, 4, 1));
        assert_eq!(c.fresh_prior_var(128), 0.1 / 128.0);
        assert_eq!(c.kl_divisor(64), 500);
        let a = PsnnConfig::alg1();
        assert_eq!(a.posterior, PosteriorRule::Alg1);
        assert_eq!((a.fresh_prior_var(128), a.kl_divisor(64)), (1.0, 64));
        assert!(a.learn_var && a.curvature == 0.0 && a.kl_scale == 0.1);
        let mut b = c.clone();
        b.set("posterior", 0.0).unwrap();
        assert_eq!(b, a);
        b.set("posterior", 1.0).unwrap();
        assert_eq!(b, c);
    }
}
