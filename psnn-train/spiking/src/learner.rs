//! The three PSNN methods of the paper's Table II: one [`ContinualLearner`] with a strategy.
//!
//! * PSNN-NAIVE: point-estimate PSNN, tasks in sequence, no CL strategy (lower bound).
//! * PSNN-JT: the same network trained jointly on all tasks (each sample's loss through its own head).
//! * PSNN-VCL: mean-field Gaussian over every trunk and head weight, local-reparameterisation form of
//!   Alg. 1 (mean current `I = Σ μ·o`, escape noise `σ_i(t) = sqrt(σ₀² + Σ σ²_w·o)`), loss
//!   `CE + KL(q‖prior)/N_task`; prior N(0, 1) for task 1 and for every new head, the previous posterior
//!   afterwards; heads of earlier tasks are kept (frozen: their KL pulls them onto themselves and no
//!   likelihood reaches them).

use super::config::{PosteriorRule, PsnnConfig};
use super::network::Network;
use super::posterior::Gaussian;
use super::trainer::{self, Item, KlTerm};
use psnn_cl::learner::{ContinualLearner, Progress};
use psnn_cl::method::{MethodId, Strategy};
use psnn_data::{Sample, TaskData, N_CHANNELS};

fn items(task: &TaskData, head: usize) -> Vec<Item<'_>> {
    task.train
        .iter()
        .map(|s| Item { sample: s, head })
        .collect()
}

/// Give `net` the head of task `task_id` if it has none yet: drawn from N(0, 1/√fan_in) and, for a
/// point-estimate head with `cfg.head_rate` > 0, calibrated to that firing rate on the task's
/// training data ([`super::head_init`]; a Gaussian head keeps the draw).
fn ensure_head(
    net: &mut Network,
    task_id: usize,
    task: &TaskData,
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
            task.n_classes,
            cfg.init_gain,
            gaussian.then_some(cfg.init_logvar),
            seed,
        );
        if cfg.head_rate > 0.0 && !gaussian {
            let cal_seed = super::mix_seed(&[seed, task_id as u64, 0xCA1B]);
            super::head_init::calibrate(net, task_id, &task.train, cfg.head_rate, cal_seed);
        }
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

/// The continual-learning strategies of the PSNN family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PsnnStrategy {
    /// PSNN-NAIVE: point estimates, tasks in sequence.
    Naive,
    /// PSNN-VCL: Gaussian posteriors, the last one as the next task's prior.
    Vcl,
    /// PSNN-JT: point estimates, all tasks at once.
    Joint,
}

impl PsnnStrategy {
    /// The PSNN form of `strategy`, if the family has one (it has no EWC, SI or LwF).
    pub fn of(strategy: Strategy) -> Option<PsnnStrategy> {
        match strategy {
            Strategy::Naive => Some(PsnnStrategy::Naive),
            Strategy::Vcl => Some(PsnnStrategy::Vcl),
            Strategy::Joint => Some(PsnnStrategy::Joint),
            Strategy::Ewc | Strategy::Si | Strategy::Lwf => None,
        }
    }

    /// The method this strategy makes of the PSNN.
    pub fn method(self) -> MethodId {
        match self {
            PsnnStrategy::Naive => MethodId::PSNN_NAIVE,
            PsnnStrategy::Vcl => MethodId::PSNN_VCL,
            PsnnStrategy::Joint => MethodId::PSNN_JT,
        }
    }
}

/// A PSNN method: the network, its hyper-parameters and the strategy that trains it.
#[derive(Clone, Debug)]
pub struct PsnnLearner {
    /// Hyper-parameters.
    pub cfg: PsnnConfig,
    /// The network (VCL: μ and log σ² of every weight).
    pub net: Network,
    strategy: PsnnStrategy,
    /// VCL: prior of the next task's trunk, N(0, prior_var) before task 1, then the last posterior
    /// (`None` for the point-estimate strategies).
    trunk_prior: Option<Vec<Gaussian>>,
    seed: u64,
}

impl PsnnLearner {
    /// A fresh PSNN: point estimates, or for VCL a trunk prior N(0, [`PsnnConfig::fresh_prior_var`])
    /// and a trunk posterior at `N(μ₀, exp(init_logvar))` (Alg. 1) or, when the variances are not
    /// learnt, at the prior's variance.
    pub fn new(strategy: PsnnStrategy, cfg: PsnnConfig, seed: u64) -> Self {
        let vcl = strategy == PsnnStrategy::Vcl;
        let mut net = Network::new(
            cfg.neuron(),
            N_CHANNELS,
            &cfg.hidden,
            cfg.init_gain,
            vcl.then_some(cfg.init_logvar),
            seed,
        );
        let trunk_prior: Option<Vec<Gaussian>> = vcl.then(|| {
            net.trunk
                .iter()
                .map(|l| Gaussian::isotropic(l.mu.len(), cfg.fresh_prior_var(l.n_in)))
                .collect()
        });
        if let (Some(prior), false) = (&trunk_prior, cfg.learn_var) {
            for (l, p) in net.trunk.iter_mut().zip(prior) {
                l.set_var(&p.var);
            }
        }
        Self {
            cfg,
            net,
            strategy,
            trunk_prior,
            seed,
        }
    }

    /// Continue PSNN-VCL from a trained network (e.g. decoded from a model file): its posterior is
    /// the prior of the next task, whose index is the number of heads it has. A model file holds
    /// each weight's marginal σ², not an online-Laplace posterior's rank-one precision terms: under
    /// [`PosteriorRule::Laplace`] the resumed prior is the diagonal of those marginals (exact for
    /// [`PosteriorRule::Alg1`]).
    pub fn resume(cfg: PsnnConfig, net: Network, seed: u64) -> Self {
        assert!(
            net.trunk.iter().all(|l| l.is_gaussian()),
            "resume needs a VCL model"
        );
        let trunk_prior = Some(net.trunk.iter().map(Gaussian::of_layer).collect());
        Self {
            cfg,
            net,
            strategy: PsnnStrategy::Vcl,
            trunk_prior,
            seed,
        }
    }

    /// The strategy.
    pub fn strategy(&self) -> PsnnStrategy {
        self.strategy
    }

    /// The trained network (what the runner exports and evaluates through psnn-core).
    pub fn network(&self) -> &Network {
        &self.net
    }

    /// How the network is queried at test time (so a device evaluation matches `predict`).
    pub fn eval_mode(&self) -> super::EvalMode {
        self.cfg.eval
    }

    /// The VCL part of a task's training: the KL term against the trunk's prior and a fresh
    /// N(0, [`PsnnConfig::fresh_prior_var`]) for head `task_id` (`None` for the point-estimate
    /// strategies). A fresh head whose variances are not learnt starts at its prior's.
    fn kl_term(&mut self, task_id: usize, task: &TaskData, fresh_head: bool) -> Option<KlTerm> {
        let trunk = self.trunk_prior.clone()?;
        let head = &mut self.net.heads[task_id];
        let head_prior = Gaussian::isotropic(head.mu.len(), self.cfg.fresh_prior_var(head.n_in));
        if fresh_head && !self.cfg.learn_var {
            head.set_var(&head_prior.var);
        }
        Some(KlTerm {
            trunk,
            heads: vec![(task_id, head_prior)],
            n_data: self.cfg.kl_divisor(task.train.len()),
        })
    }

    /// After a VCL task: the next task's prior. Alg. 1: canonical variances, the optional
    /// curvature correction, and this posterior as the prior (line 6). Laplace: the online-Laplace
    /// step ([`super::laplace::laplace_step`]) replaces the variances and returns the structured
    /// prior.
    fn finish_vcl_task(&mut self, task_id: usize, task: &TaskData, it: &[Item], kl: &KlTerm) {
        for l in self.net.trunk.iter_mut().chain(self.net.heads.iter_mut()) {
            l.canonicalise();
        }
        let prior = match self.cfg.posterior {
            PosteriorRule::Alg1 => {
                if self.cfg.curvature > 0.0 {
                    use super::curvature::{self, FisherLabels};
                    let f = curvature::fisher(
                        &self.net,
                        it,
                        &self.cfg,
                        FisherLabels::Sampled,
                        self.seed,
                        task_id,
                        curvature::TRAIN_STREAM,
                        None,
                    );
                    let n = task.train.len();
                    curvature::sharpen(&mut self.net, &f.trunk, self.cfg.curvature, n);
                }
                self.net.trunk.iter().map(Gaussian::of_layer).collect()
            }
            PosteriorRule::Laplace => super::laplace::laplace_step(
                &mut self.net,
                it,
                &self.cfg,
                &kl.trunk,
                &kl.heads[0].1,
                self.seed,
                task_id,
            ),
        };
        self.trunk_prior = Some(prior);
    }
}

impl ContinualLearner for PsnnLearner {
    /// The method's name; a PSNN-VCL learner with the Alg. 1 posterior is PSNN-VCL-ALG1.
    fn name(&self) -> &'static str {
        match (self.strategy, self.cfg.posterior) {
            (PsnnStrategy::Vcl, PosteriorRule::Alg1) => MethodId::PSNN_VCL_ALG1.name(),
            (s, _) => s.method().name(),
        }
    }
    /// PSNN-NAIVE: likelihood training. PSNN-VCL: likelihood + KL to the prior, then this
    /// posterior becomes the next prior. (PSNN-JT is called per task only by runners that ignore
    /// `is_joint`: a single task is its own union, trained as PSNN-NAIVE.)
    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress)) {
        let vcl = self.strategy == PsnnStrategy::Vcl;
        let fresh_head = task_id == self.net.heads.len();
        ensure_head(&mut self.net, task_id, task, &self.cfg, self.seed, vcl);
        let kl = self.kl_term(task_id, task, fresh_head);
        let it = items(task, task_id);
        trainer::fit(
            &mut self.net,
            &it,
            &[task_id],
            &self.cfg,
            kl.as_ref(),
            self.seed,
            task_id,
            progress,
        );
        if let Some(kl) = &kl {
            self.finish_vcl_task(task_id, task, &it, kl);
        }
    }
    fn is_joint(&self) -> bool {
        self.strategy == PsnnStrategy::Joint
    }
    /// PSNN-JT (multi-task upper bound): the point-estimate PSNN trained once on the union of all
    /// tasks (each batch from the union, each sample's loss through its own head).
    fn learn_joint(&mut self, tasks: &[TaskData], progress: &mut dyn FnMut(&Progress)) {
        assert!(
            self.is_joint(),
            "{} is not a joint-training method",
            self.name()
        );
        let Self { cfg, net, seed, .. } = self;
        let mut all = Vec::new();
        for (k, t) in tasks.iter().enumerate() {
            ensure_head(net, k, t, cfg, *seed, false);
            all.extend(items(t, k));
        }
        let heads: Vec<usize> = (0..tasks.len()).collect();
        trainer::fit(net, &all, &heads, cfg, None, *seed, 0, progress);
    }
    fn predict_proba(&self, task_id: usize, samples: &[Sample]) -> Vec<Vec<f32>> {
        if task_id >= self.net.heads.len() {
            return vec![vec![1.0]; samples.len()];
        }
        let seed = eval_seed(self.seed, task_id);
        trainer::predict_proba(&self.net, task_id, samples, self.cfg.eval, seed)
    }
    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16> {
        predict_or_untrained(&self.net, task_id, samples, &self.cfg, self.seed)
    }
    /// The trunk's weights (VCL: μ and σ² of each), plus the rank-one terms an online-Laplace
    /// posterior keeps for the next task (per term a direction over a layer's inputs and a
    /// coefficient per neuron).
    fn trunk_params(&self) -> usize {
        let rank_one: usize = self
            .trunk_prior
            .iter()
            .flatten()
            .flat_map(|g| &g.rank_one)
            .map(|r| r.dir.len() + r.coef.len())
            .sum();
        self.net.trunk_params() + rank_one
    }
    fn head_params(&self) -> usize {
        self.net.head_params()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EvalMode;
    use psnn_cl::learner::argmax;
    use psnn_data::synthetic::{generate, SyntheticConfig};

    #[test]
    fn predict_is_the_argmax_of_the_vote_distribution() {
        let bench = generate(&SyntheticConfig {
            per_class: Some(2),
            n_steps: 40,
            ..SyntheticConfig::default()
        });
        let samples = &bench.tasks[0].test;
        for mode in [
            EvalMode::Deterministic,
            EvalMode::Stochastic { passes: 1 },
            EvalMode::Stochastic { passes: 4 },
        ] {
            let cfg = PsnnConfig {
                eval: mode,
                init_gain: 3.0,
                ..PsnnConfig::default()
            };
            let mut l = PsnnLearner::new(PsnnStrategy::Vcl, cfg, 2);
            assert_eq!(l.predict_proba(0, samples), vec![vec![1.0]; samples.len()]);
            l.net.add_head(20, 3.0, Some(-11.0), 2);
            let proba = l.predict_proba(0, samples);
            let passes = match mode {
                EvalMode::Deterministic => 1.0,
                EvalMode::Stochastic { passes } => passes as f32,
            };
            for p in &proba {
                assert_eq!(p.len(), 20);
                assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-6, "{p:?}");
                assert!(p.iter().all(|&x| (x * passes).fract() == 0.0), "{p:?}");
            }
            let labels: Vec<u16> = proba.iter().map(|p| argmax(p)).collect();
            if passes > 1.0 {
                let tied =
                    |p: &Vec<f32>| p.iter().filter(|&&x| x == p[argmax(p) as usize]).count() > 1;
                assert!(proba.iter().any(tied), "no tie exercised");
            }
            assert_eq!(labels, l.predict(0, samples), "{mode:?}");
        }
    }
}
