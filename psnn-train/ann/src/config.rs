//! Hyper-parameters of the ANN baselines.

use psnn_cl::method::Strategy;

/// Training and strategy hyper-parameters. Defaults: the paper's protocol (batch 20, Adam 1e-3,
/// 50 epochs, 150 steps) and penalty strengths chosen with `psnn-cli tune` on a validation split
/// (see `psnn-train/ann/README.md`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AnnConfig {
    /// Epochs per task (joint training: epochs over the union of the tasks).
    pub epochs: usize,
    /// Mini-batch size.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f32,
    /// Timesteps of each recording used (the paper: first 150).
    pub t_steps: usize,
    /// Constant added to the LSTM forget-gate biases at initialisation (0 = PyTorch's init;
    /// default 1, the usual LSTM practice: it learnt the 150-step tasks faster in `psnn-cli tune`).
    pub forget_bias: f32,
    /// ReLU after the FC layer (`false`: the FC layer is linear).
    pub fc_relu: bool,
    /// EWC penalty strength λ in `λ/2 · Σ_k Σ_i F_k,i (θ_i − θ*_k,i)²`.
    pub ewc_lambda: f32,
    /// EWC: training samples of a task used to estimate its Fisher (0 = all).
    pub ewc_fisher_samples: usize,
    /// SI strength c in `c · Σ_i Ω_i (θ_i − θ*_i)²` (100: the highest mean validation ACC over two
    /// generators among c = 10 … 1000; see the crate README, "Wider search").
    pub si_c: f32,
    /// SI damping ξ in `Ω += ω / (Δθ² + ξ)`.
    pub si_xi: f32,
    /// SI: the path integral ω takes the gradient of the total loss, surrogate penalty included
    /// (van de Ven's implementation), instead of the task loss alone (Zenke et al.).
    pub si_path_total: bool,
    /// LwF weight α of the distillation term (3 with T = 4: best on the validation carve-outs of two
    /// generators, `psnn-train/ann/README.md`).
    pub lwf_alpha: f32,
    /// LwF distillation temperature.
    pub lwf_temperature: f32,
    /// VCL: Monte-Carlo weight samples per training batch.
    pub vcl_train_samples: usize,
    /// VCL: Monte-Carlo weight samples averaged at prediction.
    pub vcl_test_samples: usize,
    /// VCL: initial log-variance of every posterior weight (−9: best on the validation carve-outs of two
    /// generators).
    pub vcl_logvar_init: f32,
    /// VCL: variance of the N(0, σ²) prior of the first task and of every new head.
    pub vcl_prior_var: f32,
}

impl Default for AnnConfig {
    fn default() -> Self {
        Self {
            epochs: 50,
            batch: 20,
            lr: 1e-3,
            t_steps: psnn_data::T_DEFAULT,
            forget_bias: 1.0,
            fc_relu: true,
            ewc_lambda: 1000.0,
            ewc_fisher_samples: 0,
            si_c: 100.0,
            si_xi: 0.1,
            si_path_total: false,
            lwf_alpha: 3.0,
            lwf_temperature: 4.0,
            vcl_train_samples: 1,
            vcl_test_samples: 10,
            vcl_logvar_init: -9.0,
            vcl_prior_var: 1.0,
        }
    }
}

impl AnnConfig {
    /// The settings [`AnnConfig::set`] takes, by name (the field names).
    pub const KNOBS: [&'static str; 17] = [
        "epochs",
        "batch",
        "lr",
        "t_steps",
        "forget_bias",
        "fc_relu",
        "ewc_lambda",
        "ewc_fisher_samples",
        "si_c",
        "si_xi",
        "si_path_total",
        "lwf_alpha",
        "lwf_temperature",
        "vcl_train_samples",
        "vcl_test_samples",
        "vcl_logvar_init",
        "vcl_prior_var",
    ];

    /// Set one field from its name and a textual value (`lr=3e-3`, `fc_relu=false`): the
    /// command line's `--set` and the tuning grid's ANN keys.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        fn num<T: std::str::FromStr>(k: &str, v: &str) -> Result<T, String> {
            v.parse::<T>()
                .map_err(|_| format!("bad value `{v}` for `{k}`"))
        }
        match key {
            "epochs" => self.epochs = num(key, value)?,
            "batch" => self.batch = num(key, value)?,
            "lr" => self.lr = num(key, value)?,
            "t_steps" => self.t_steps = num(key, value)?,
            "forget_bias" => self.forget_bias = num(key, value)?,
            "fc_relu" => self.fc_relu = num(key, value)?,
            "ewc_lambda" => self.ewc_lambda = num(key, value)?,
            "ewc_fisher_samples" => self.ewc_fisher_samples = num(key, value)?,
            "si_c" => self.si_c = num(key, value)?,
            "si_xi" => self.si_xi = num(key, value)?,
            "si_path_total" => self.si_path_total = num(key, value)?,
            "lwf_alpha" => self.lwf_alpha = num(key, value)?,
            "lwf_temperature" => self.lwf_temperature = num(key, value)?,
            "vcl_train_samples" => self.vcl_train_samples = num(key, value)?,
            "vcl_test_samples" => self.vcl_test_samples = num(key, value)?,
            "vcl_logvar_init" => self.vcl_logvar_init = num(key, value)?,
            "vcl_prior_var" => self.vcl_prior_var = num(key, value)?,
            _ => return Err(format!("unknown ANN setting `{key}`")),
        }
        Ok(())
    }

    /// The settings that only `strategy` reads (its penalty or posterior knobs); every ANN method
    /// reads all the others (the protocol and the network). The run cache leaves the other
    /// strategies' knobs out of a run's key, so that re-tuning one method's strength does not throw
    /// away the finished runs of the others.
    pub fn own_knobs(strategy: Strategy) -> &'static [&'static str] {
        match strategy {
            Strategy::Naive | Strategy::Joint => &[],
            Strategy::Ewc => &["ewc_lambda", "ewc_fisher_samples"],
            Strategy::Si => &["si_c", "si_xi", "si_path_total"],
            Strategy::Lwf => &["lwf_alpha", "lwf_temperature"],
            Strategy::Vcl => &[
                "vcl_train_samples",
                "vcl_test_samples",
                "vcl_logvar_init",
                "vcl_prior_var",
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use psnn_cl::method::MethodId;

    /// The settings every ANN method reads.
    const COMMON: [&str; 6] = ["epochs", "batch", "lr", "t_steps", "forget_bias", "fc_relu"];

    #[test]
    fn every_setting_is_common_or_one_strategys_own() {
        let json = serde_json::to_value(AnnConfig::default()).unwrap();
        let fields = json.as_object().unwrap();
        for key in fields.keys() {
            let owners = Strategy::ALL
                .into_iter()
                .filter(|&s| AnnConfig::own_knobs(s).contains(&key.as_str()))
                .count();
            let common = COMMON.contains(&key.as_str());
            assert!(
                (common && owners == 0) || (!common && owners == 1),
                "`{key}`: place it in COMMON or in exactly one strategy's own_knobs"
            );
        }
        for s in Strategy::ALL {
            for k in AnnConfig::own_knobs(s) {
                assert!(
                    fields.contains_key(*k),
                    "{}: no setting `{k}`",
                    MethodId::ann(s)
                );
            }
        }
    }

    #[test]
    fn every_knob_is_a_field_and_settable() {
        let json = serde_json::to_value(AnnConfig::default()).unwrap();
        let mut fields: Vec<&str> = json.as_object().unwrap().keys().map(|k| &k[..]).collect();
        let mut knobs = AnnConfig::KNOBS.to_vec();
        fields.sort_unstable();
        knobs.sort_unstable();
        assert_eq!(fields, knobs);
        for key in AnnConfig::KNOBS {
            let mut c = AnnConfig::default();
            let value = match key {
                "fc_relu" => "false",
                "si_path_total" => "true",
                _ => "7",
            };
            c.set(key, value).unwrap();
            assert_ne!(c, AnnConfig::default(), "{key}");
        }
        let mut c = AnnConfig::default();
        assert!(c.set("tau", "1").is_err() && c.set("lr", "fast").is_err());
    }
}
