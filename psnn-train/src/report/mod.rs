//! The results of an experiment — every run of every method, and their summaries across seeds —
//! and their renderings: the JSON document ([`json`]), the text tables ([`tables`]) and the
//! figures ([`figure`]).

pub mod figure;
pub mod json;
pub mod tables;

use psnn_cl::method::MethodId;
use psnn_cl::metrics::{AccuracyMatrix, Summary};
use serde::{Deserialize, Serialize};

/// One run (one method, one seed).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Run {
    /// The seed.
    pub seed: u64,
    /// Accuracy matrix (f32 device engine for PSNN methods, else the learner's predict).
    pub r: AccuracyMatrix,
    /// Accuracy matrix on the fixed-point engine (PSNN methods evaluated on the device).
    pub r_fixed: Option<AccuracyMatrix>,
    /// Training seconds per task (one entry for joint training).
    pub train_secs: Vec<f64>,
    /// Sizes of the final f32 and fixed-point model files.
    pub model_bytes: Option<(usize, usize)>,
    /// Trunk parameters (the paper's #Params) and head parameters of the final model.
    pub params: (usize, usize),
    /// Whether this run came from the cache rather than being computed now.
    #[serde(skip)]
    pub cached: bool,
}

/// All runs of one method.
#[derive(Clone, Debug)]
pub struct MethodResult {
    /// The method.
    pub method: MethodId,
    /// Trunk parameters (the paper's #Params).
    pub params: usize,
    /// Head parameters of the final model.
    pub head_params: usize,
    /// Runs in seed order.
    pub runs: Vec<Run>,
}

impl MethodResult {
    fn summary(&self, f: impl Fn(&Run) -> Option<f64>) -> Option<Summary> {
        let v: Vec<f64> = self.runs.iter().filter_map(f).collect();
        Summary::of(&v)
    }
    /// ACC across seeds.
    pub fn acc(&self) -> Option<Summary> {
        self.summary(|r| r.r.acc())
    }
    /// BWT (Eq. 9, divided by T) across seeds.
    pub fn bwt(&self) -> Option<Summary> {
        self.summary(|r| r.r.bwt_paper())
    }
    /// BWT divided by T − 1 (GEM paper form) across seeds.
    pub fn bwt_gem(&self) -> Option<Summary> {
        self.summary(|r| r.r.bwt_gem())
    }
    /// ACC of the fixed-point engine across seeds.
    pub fn acc_fixed(&self) -> Option<Summary> {
        self.summary(|r| r.r_fixed.as_ref().and_then(AccuracyMatrix::acc))
    }
}

/// The whole experiment.
#[derive(Clone, Debug)]
pub struct Report {
    /// Where the data came from.
    pub data: String,
    /// Results per method, in the requested order.
    pub methods: Vec<MethodResult>,
}
