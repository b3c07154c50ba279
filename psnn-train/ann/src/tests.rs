//! End-to-end behaviour of the ANN learners on small, learnable toy tasks.

use super::{AnnConfig, AnnLearner, TrunkShape};
use psnn_cl::learner::ContinualLearner;
use psnn_cl::method::{MethodId, Strategy};
use psnn_data::{Sample, SpikeTrain, TaskData};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

const C: usize = 8;
const T: usize = 12;

/// Class k of a task fires channel `(k + shift) % C` densely in the first half of the window and
/// `(k + shift + 3) % C` in the second half, over sparse background noise.
fn toy_task(name: &str, n_classes: usize, shift: usize, per_class: usize, seed: u64) -> TaskData {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut make = |n: usize| -> Vec<Sample> {
        let mut out = Vec::new();
        for i in 0..n {
            for k in 0..n_classes {
                let steps: Vec<Vec<u16>> = (0..T)
                    .map(|t| {
                        let mut a: Vec<u16> = (0..C as u16)
                            .filter(|_| rng.random::<f32>() < 0.05)
                            .collect();
                        let ch = if t < T / 2 { k + shift } else { k + shift + 3 };
                        if rng.random::<f32>() < 0.8 {
                            a.push((ch % C) as u16);
                        }
                        a
                    })
                    .collect();
                out.push(Sample {
                    spikes: SpikeTrain::from_steps(C, &steps),
                    label: k as u16,
                    index: (i * n_classes + k) as u32,
                });
            }
        }
        out
    };
    TaskData {
        name: name.into(),
        n_classes,
        train: make(per_class),
        test: make(per_class / 2),
    }
}

fn shape() -> TrunkShape {
    TrunkShape {
        n_in: C,
        n_fc: 12,
        n_hid: 10,
    }
}

fn cfg() -> AnnConfig {
    AnnConfig {
        epochs: 40,
        batch: 8,
        lr: 1e-2,
        t_steps: T,
        vcl_logvar_init: -10.0,
        ..AnnConfig::default()
    }
}

fn accuracy(l: &dyn ContinualLearner, task: usize, t: &TaskData) -> f64 {
    let p = l.predict(task, &t.test);
    p.iter()
        .zip(&t.test)
        .filter(|(a, s)| **a == s.label)
        .count() as f64
        / t.test.len() as f64
}

fn tasks() -> Vec<TaskData> {
    vec![toy_task("a", 4, 0, 12, 1), toy_task("b", 3, 2, 12, 2)]
}

#[test]
fn every_method_learns_each_toy_task() {
    let ts = tasks();
    for m in Strategy::ALL {
        let mut l = AnnLearner::with_shape(m, &cfg(), shape(), 7);
        if l.is_joint() {
            l.learn_joint(&ts, &mut |_| {});
            for (k, t) in ts.iter().enumerate() {
                let a = accuracy(&l, k, t);
                assert!(a > 0.9, "{} task {k}: {a}", MethodId::ann(m).name());
            }
        } else {
            for (k, t) in ts.iter().enumerate() {
                l.learn_task(k, t, &mut |_| {});
                let a = accuracy(&l, k, t);
                assert!(
                    a > 0.9,
                    "{} task {k} right after learning it: {a}",
                    MethodId::ann(m).name()
                );
            }
        }
    }
}

#[test]
fn strategies_keep_their_state_and_count_parameters_like_the_paper() {
    let ts = tasks();
    let mut ewc = AnnLearner::with_shape(Strategy::Ewc, &cfg(), shape(), 1);
    ewc.learn_task(0, &ts[0], &mut |_| {});
    let f = ewc.ewc_fishers();
    assert_eq!(f.len(), 1);
    assert!(f[0].iter().all(|&x| x >= 0.0) && f[0].iter().any(|&x| x > 0.0));
    let mut si = AnnLearner::with_shape(Strategy::Si, &cfg(), shape(), 1);
    si.learn_task(0, &ts[0], &mut |_| {});
    assert!(si.si_importance().unwrap().iter().any(|&x| x > 0.0));
    let mut vcl = AnnLearner::with_shape(Strategy::Vcl, &cfg(), shape(), 1);
    vcl.learn_task(0, &ts[0], &mut |_| {});
    let lv = vcl.trunk_logvar().unwrap();
    assert!(lv.iter().any(|&x| x != -10.0), "log-variances never moved");
    assert_eq!(vcl.trunk_params(), 2 * shape().len());
    assert_eq!(ewc.trunk_params(), shape().len());
    assert_eq!(ewc.head_params(), 10 * 4 + 4);
    assert_eq!(vcl.head_params(), 2 * (10 * 4 + 4));
    let paper = AnnLearner::new(Strategy::Vcl, &AnnConfig::default(), 0);
    assert_eq!(paper.trunk_params(), 303_360);
}

#[test]
fn penalties_keep_the_important_weights_near_the_old_optimum() {
    // After task b, the importance-weighted distance Σ F_i (θ_i − θ_a,i)² from task a's optimum must be
    // much smaller with EWC (and Σ Ω_i (θ_i − θ_a,i)² with SI) than with plain fine-tuning.
    let ts = [toy_task("a", 4, 0, 12, 1), toy_task("b", 4, 4, 12, 2)];
    let run = |m: Strategy, c: AnnConfig| {
        let mut l = AnnLearner::with_shape(m, &c, shape(), 3);
        l.learn_task(0, &ts[0], &mut |_| {});
        let theta_a = l.trunk_weights().to_vec();
        let imp = match m {
            Strategy::Ewc => l.ewc_fishers()[0].to_vec(),
            Strategy::Si => l.si_importance().unwrap().to_vec(),
            _ => Vec::new(),
        };
        l.learn_task(1, &ts[1], &mut |_| {});
        (theta_a, imp, l.trunk_weights().to_vec())
    };
    let dist = |imp: &[f32], a: &[f32], b: &[f32]| -> f64 {
        imp.iter()
            .zip(a)
            .zip(b)
            .map(|((&f, &x), &y)| (f * (x - y) * (x - y)) as f64)
            .sum()
    };
    let (theta_naive_a, _, naive) = run(Strategy::Naive, cfg());
    let (theta_a, fisher, ewc) = run(
        Strategy::Ewc,
        AnnConfig {
            ewc_lambda: 1e4,
            ..cfg()
        },
    );
    assert_eq!(
        theta_a, theta_naive_a,
        "task a is learnt identically before any penalty"
    );
    let (d_naive, d_ewc) = (
        dist(&fisher, &theta_a, &naive),
        dist(&fisher, &theta_a, &ewc),
    );
    assert!(d_ewc < 0.2 * d_naive, "EWC {d_ewc} vs NAIVE {d_naive}");
    let (theta_si_a, omega, si) = run(
        Strategy::Si,
        AnnConfig {
            si_c: 10.0,
            ..cfg()
        },
    );
    let omega: Vec<f32> = omega.iter().map(|&o| o.max(0.0)).collect();
    let (d_naive, d_si) = (
        dist(&omega, &theta_si_a, &naive),
        dist(&omega, &theta_si_a, &si),
    );
    assert!(d_si < 0.2 * d_naive, "SI {d_si} vs NAIVE {d_naive}");
}

#[test]
fn same_seed_gives_identical_weights_on_any_thread_count() {
    let ts = tasks();
    let train = |threads: usize, m: Strategy| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut l = AnnLearner::with_shape(m, &AnnConfig { epochs: 3, ..cfg() }, shape(), 11);
            l.learn_task(0, &ts[0], &mut |_| {});
            l.learn_task(1, &ts[1], &mut |_| {});
            (l.trunk_weights().to_vec(), l.predict(0, &ts[0].test))
        })
    };
    for m in [Strategy::Si, Strategy::Vcl, Strategy::Lwf] {
        let a = train(1, m);
        let b = train(2, m);
        let c = train(3, m);
        assert_eq!(a, b, "{}", MethodId::ann(m).name());
        assert_eq!(a, c, "{}", MethodId::ann(m).name());
    }
    let other = {
        let mut l =
            AnnLearner::with_shape(Strategy::Si, &AnnConfig { epochs: 3, ..cfg() }, shape(), 12);
        l.learn_task(0, &ts[0], &mut |_| {});
        l.trunk_weights().to_vec()
    };
    assert_ne!(other, train(1, Strategy::Si).0);
}

#[test]
fn every_strategy_has_an_ann_learner_named_after_its_method() {
    for m in Strategy::ALL {
        let l = AnnLearner::new(m, &AnnConfig::default(), 0);
        assert_eq!(l.name(), MethodId::ann(m).name());
        assert_eq!(l.is_joint(), m == Strategy::Joint);
    }
}
