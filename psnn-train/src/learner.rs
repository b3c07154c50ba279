//! The contract between continual-learning methods (PSNN, PSNN-VCL, ANN baselines) and the protocol
//! runner that builds accuracy matrices from them.

use psnn_data::{Sample, TaskData};

/// What a learner reports while it trains (drives the progress display).
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Position of the task in the sequence (0-based).
    pub task: usize,
    /// Epoch just finished (1-based).
    pub epoch: usize,
    /// Epochs per task.
    pub epochs: usize,
    /// Mean training loss of the epoch (cross-entropy plus any regulariser).
    pub loss: f32,
}

/// A method of the task-incremental protocol: one head per task, the task id known at test time.
pub trait ContinualLearner: Send {
    /// The method's name on the command line and in JSON (`psnn-vcl`, `ann-ewc`, ...).
    fn name(&self) -> &'static str;

    /// Learn task `task_id` (its position in the sequence) from its training split only.
    /// Data of earlier tasks is not available (joint-training methods override [`Self::learn_joint`]).
    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress));

    /// Whether this method trains on all tasks at once (the multi-task upper bound).
    fn is_joint(&self) -> bool {
        false
    }

    /// Joint (multi-task) training on all tasks at once. Only called when [`Self::is_joint`].
    fn learn_joint(&mut self, tasks: &[TaskData], progress: &mut dyn FnMut(&Progress)) {
        let _ = (tasks, progress);
        unimplemented!("{} is not a joint-training method", self.name())
    }

    /// Predicted labels for samples of task `task_id`, through that task's head.
    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16>;

    /// Trainable trunk parameters as the paper counts them (heads excluded; ×2 for Gaussian posteriors).
    fn trunk_params(&self) -> usize;

    /// Parameters of the task heads (reported separately).
    fn head_params(&self) -> usize;

    /// The trained PSNN, for methods that have one (lets the runner export it and evaluate it through
    /// psnn-core). `None` for ANN methods.
    fn psnn_network(&self) -> Option<&crate::psnn::Network> {
        None
    }

    /// How the PSNN is queried at test time (so the device evaluation matches `predict`).
    fn psnn_eval_mode(&self) -> Option<crate::psnn::EvalMode> {
        None
    }
}
