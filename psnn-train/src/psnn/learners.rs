//! The three PSNN methods of the paper's Table II behind [`ContinualLearner`].
//!
//! * PSNN-NAIVE: point-estimate PSNN, tasks in sequence, no CL strategy (lower bound).
//! * PSNN-JT: the same network trained jointly on all tasks (each sample's loss through its own head).
//! * PSNN-VCL: mean-field Gaussian over every trunk and head weight, local-reparameterisation form of
//!   Alg. 1 (mean current `I = Σ μ·o`, escape noise `σ_i(t) = sqrt(σ₀² + Σ σ²_w·o)`), loss
//!   `CE + KL(q‖prior)/N_task`; prior N(0, 1) for task 1 and for every new head, the previous posterior
//!   afterwards; heads of earlier tasks are kept (frozen: their KL pulls them onto themselves and no
//!   likelihood reaches them).

use super::config::PsnnConfig;
use super::network::Network;
use super::posterior::Gaussian;
use super::trainer::{self, Item, KlTerm};
use crate::learner::{ContinualLearner, Progress};
use psnn_data::{Sample, TaskData, N_CHANNELS};

fn items(task: &TaskData, head: usize) -> Vec<Item<'_>> {
    task.train
        .iter()
        .map(|s| Item { sample: s, head })
        .collect()
}

fn ensure_head(
    net: &mut Network,
    task_id: usize,
    n_classes: usize,
    cfg: &PsnnConfig,
    seed: u64,
    gaussian: bool,
) {
    assert!(
        task_id <= net.heads.len(),
        "task {task_id} learnt before task {}",
        net.heads.len()
    );
    if task_id == net.heads.len() {
        net.add_head(
            n_classes,
            cfg.init_gain,
            gaussian.then_some(cfg.init_logvar),
            seed,
        );
    }
}

/// Evaluation seed of head `head` of a run seeded `seed` (shared with the device evaluation).
pub fn eval_seed(seed: u64, head: usize) -> u64 {
    super::mix_seed(&[seed, head as u64, 0xE7A1])
}

/// Predictions through `head`; a head that does not exist yet (a task not learnt) predicts class 0
/// for every sample — the untrained baseline of the protocol's `b` row.
fn predict_or_untrained(
    net: &Network,
    head: usize,
    samples: &[Sample],
    cfg: &PsnnConfig,
    seed: u64,
) -> Vec<u16> {
    if head >= net.heads.len() {
        return vec![0; samples.len()];
    }
    trainer::predict(net, head, samples, cfg.eval, eval_seed(seed, head))
}

/// PSNN-NAIVE.
#[derive(Clone, Debug)]
pub struct PsnnNaive {
    /// Hyper-parameters.
    pub cfg: PsnnConfig,
    /// The network.
    pub net: Network,
    seed: u64,
}

impl PsnnNaive {
    /// A fresh point-estimate PSNN.
    pub fn new(cfg: PsnnConfig, seed: u64) -> Self {
        let net = Network::new(
            cfg.neuron(),
            N_CHANNELS,
            &cfg.hidden,
            cfg.init_gain,
            None,
            seed,
        );
        Self { cfg, net, seed }
    }
}

impl ContinualLearner for PsnnNaive {
    fn name(&self) -> &'static str {
        "psnn-naive"
    }
    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress)) {
        ensure_head(
            &mut self.net,
            task_id,
            task.n_classes,
            &self.cfg,
            self.seed,
            false,
        );
        let it = items(task, task_id);
        trainer::fit(
            &mut self.net,
            &it,
            &[task_id],
            &self.cfg,
            None,
            self.seed,
            task_id,
            progress,
        );
    }
    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16> {
        predict_or_untrained(&self.net, task_id, samples, &self.cfg, self.seed)
    }
    fn trunk_params(&self) -> usize {
        self.net.trunk_params()
    }
    fn head_params(&self) -> usize {
        self.net.head_params()
    }
    fn psnn_network(&self) -> Option<&Network> {
        Some(&self.net)
    }
    fn psnn_eval_mode(&self) -> Option<super::EvalMode> {
        Some(self.cfg.eval)
    }
}

/// PSNN-JT (multi-task upper bound): the point-estimate PSNN of [`PsnnNaive`], trained once on the
/// union of all tasks (each batch from the union, each sample's loss through its own head).
#[derive(Clone, Debug)]
pub struct PsnnJoint {
    /// The network and its hyper-parameters (shared with PSNN-NAIVE: only the data schedule differs).
    pub inner: PsnnNaive,
}

impl PsnnJoint {
    /// A fresh point-estimate PSNN for joint training.
    pub fn new(cfg: PsnnConfig, seed: u64) -> Self {
        Self {
            inner: PsnnNaive::new(cfg, seed),
        }
    }
}

impl ContinualLearner for PsnnJoint {
    fn name(&self) -> &'static str {
        "psnn-jt"
    }
    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress)) {
        // Called only by runners that ignore `is_joint`: a single task is its own union.
        self.inner.learn_task(task_id, task, progress);
    }
    fn is_joint(&self) -> bool {
        true
    }
    fn learn_joint(&mut self, tasks: &[TaskData], progress: &mut dyn FnMut(&Progress)) {
        let PsnnNaive { cfg, net, seed } = &mut self.inner;
        let mut all = Vec::new();
        for (k, t) in tasks.iter().enumerate() {
            ensure_head(net, k, t.n_classes, cfg, *seed, false);
            all.extend(items(t, k));
        }
        let heads: Vec<usize> = (0..tasks.len()).collect();
        trainer::fit(net, &all, &heads, cfg, None, *seed, 0, progress);
    }
    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16> {
        self.inner.predict(task_id, samples)
    }
    fn trunk_params(&self) -> usize {
        self.inner.trunk_params()
    }
    fn head_params(&self) -> usize {
        self.inner.head_params()
    }
    fn psnn_network(&self) -> Option<&Network> {
        self.inner.psnn_network()
    }
    fn psnn_eval_mode(&self) -> Option<super::EvalMode> {
        self.inner.psnn_eval_mode()
    }
}

/// PSNN-VCL.
#[derive(Clone, Debug)]
pub struct PsnnVcl {
    /// Hyper-parameters.
    pub cfg: PsnnConfig,
    /// The network (μ and log σ² of every weight).
    pub net: Network,
    /// Prior of the next task's trunk: N(0, prior_var) before task 1, then the last posterior.
    trunk_prior: Vec<Gaussian>,
    seed: u64,
}

impl PsnnVcl {
    /// A fresh PSNN-VCL (trunk posterior at `N(μ₀, exp(init_logvar))`, prior N(0, prior_var)).
    pub fn new(cfg: PsnnConfig, seed: u64) -> Self {
        let net = Network::new(
            cfg.neuron(),
            N_CHANNELS,
            &cfg.hidden,
            cfg.init_gain,
            Some(cfg.init_logvar),
            seed,
        );
        let trunk_prior = net
            .trunk
            .iter()
            .map(|l| Gaussian::isotropic(l.mu.len(), cfg.prior_var))
            .collect();
        Self {
            cfg,
            net,
            trunk_prior,
            seed,
        }
    }

    /// Continue from a trained network (e.g. decoded from a model file): its posterior is the prior of
    /// the next task, whose index is the number of heads it has.
    pub fn resume(cfg: PsnnConfig, net: Network, seed: u64) -> Self {
        assert!(
            net.trunk.iter().all(|l| l.is_gaussian()),
            "resume needs a VCL model"
        );
        let trunk_prior = net.trunk.iter().map(Gaussian::of_layer).collect();
        Self {
            cfg,
            net,
            trunk_prior,
            seed,
        }
    }
}

impl ContinualLearner for PsnnVcl {
    fn name(&self) -> &'static str {
        "psnn-vcl"
    }
    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress)) {
        ensure_head(
            &mut self.net,
            task_id,
            task.n_classes,
            &self.cfg,
            self.seed,
            true,
        );
        let head_prior = Gaussian::isotropic(self.net.heads[task_id].mu.len(), self.cfg.prior_var);
        let kl = KlTerm {
            trunk: self.trunk_prior.clone(),
            heads: vec![(task_id, head_prior)],
            n_data: task.train.len().max(1),
        };
        let it = items(task, task_id);
        trainer::fit(
            &mut self.net,
            &it,
            &[task_id],
            &self.cfg,
            Some(&kl),
            self.seed,
            task_id,
            progress,
        );
        for l in self.net.trunk.iter_mut().chain(self.net.heads.iter_mut()) {
            l.canonicalise();
        }
        if self.cfg.curvature > 0.0 {
            let fisher =
                super::curvature::trunk_fisher(&self.net, &it, &self.cfg, self.seed, task_id);
            super::curvature::sharpen(&mut self.net, &fisher, self.cfg.curvature, task.train.len());
        }
        // Alg. 1 line 6: this posterior is the next task's prior.
        self.trunk_prior = self.net.trunk.iter().map(Gaussian::of_layer).collect();
    }
    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16> {
        predict_or_untrained(&self.net, task_id, samples, &self.cfg, self.seed)
    }
    fn trunk_params(&self) -> usize {
        self.net.trunk_params()
    }
    fn head_params(&self) -> usize {
        self.net.head_params()
    }
    fn psnn_network(&self) -> Option<&Network> {
        Some(&self.net)
    }
    fn psnn_eval_mode(&self) -> Option<super::EvalMode> {
        Some(self.cfg.eval)
    }
}
