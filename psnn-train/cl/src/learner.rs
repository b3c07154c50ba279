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

    /// Class probabilities for samples of task `task_id`, through that task's head: one distribution
    /// over the task's classes per sample (what the learner would answer if asked how sure it is;
    /// calibration metrics read it). A task not learnt yet has no head and answers class 0 with
    /// certainty (`[1.0]` for every sample), as [`Self::predict`] answers 0.
    fn predict_proba(&self, task_id: usize, samples: &[Sample]) -> Vec<Vec<f32>>;

    /// Predicted labels for samples of task `task_id`, through that task's head. By default the
    /// most probable class of [`Self::predict_proba`] (ties to the lowest class); learners whose
    /// labels do not come from those probabilities override it.
    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16> {
        self.predict_proba(task_id, samples)
            .iter()
            .map(|p| argmax(p))
            .collect()
    }

    /// Trainable trunk parameters as the paper counts them (heads excluded; ×2 for Gaussian posteriors).
    fn trunk_params(&self) -> usize;

    /// Parameters of the task heads (reported separately).
    fn head_params(&self) -> usize;
}

/// Index of the largest value, ties to the lowest index (0 for an empty slice).
pub fn argmax<T: PartialOrd>(p: &[T]) -> u16 {
    let mut best = 0;
    for (i, x) in p.iter().enumerate() {
        if *x > p[best] {
            best = i;
        }
    }
    best as u16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_breaks_ties_to_the_lowest_class() {
        assert_eq!(argmax(&[0.2, 0.4, 0.4]), 1);
        assert_eq!(argmax(&[0.5, 0.5]), 0);
        assert_eq!(argmax(&[0.1, 0.2, 0.7]), 2);
        assert_eq!(argmax::<f32>(&[]), 0);
        assert_eq!(argmax(&[3u32, 5, 5, 1]), 1);
    }
}
