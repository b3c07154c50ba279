use super::*;
use psnn_data::synthetic::{generate, SyntheticConfig};

#[test]
fn task_order_parses_any_order_and_subset() {
    assert_eq!(
        "containers,objects,slip".parse::<TaskOrder>().unwrap(),
        TaskOrder::default()
    );
    assert_eq!(
        " Slip , container ".parse::<TaskOrder>().unwrap(),
        TaskOrder(vec!["slip".into(), "containers".into()])
    );
    assert_eq!("".parse::<TaskOrder>(), Err(ProtocolError::Empty));
    assert_eq!(
        "slip,slip".parse::<TaskOrder>(),
        Err(ProtocolError::Duplicate("slip".into()))
    );
    assert_eq!(TaskOrder::default().to_string(), "containers,objects,slip");
}

#[test]
fn apply_reorders_and_rejects_unknown_tasks() {
    let b = generate(&SyntheticConfig {
        per_class: Some(2),
        ..SyntheticConfig::default()
    });
    let r = "slip,containers"
        .parse::<TaskOrder>()
        .unwrap()
        .apply(&b)
        .unwrap();
    assert_eq!(
        r.tasks.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(),
        ["slip", "containers"]
    );
    let e = "slip,grapes"
        .parse::<TaskOrder>()
        .unwrap()
        .apply(&b)
        .unwrap_err();
    assert!(
        e.to_string().contains("grapes") && e.to_string().contains("objects"),
        "{e}"
    );
}

/// Remembers the label of every training sample it saw, per head; after learning task `i` a
/// "forgetful" variant wipes what it knew of earlier tasks. Unknown samples get label 0.
struct Lookup {
    known: Vec<Vec<(u32, u16)>>,
    forgetful: bool,
    joint: bool,
    calls: Vec<String>,
}

impl ContinualLearner for Lookup {
    fn name(&self) -> &'static str {
        "lookup"
    }
    fn learn_task(&mut self, task_id: usize, task: &TaskData, progress: &mut dyn FnMut(&Progress)) {
        self.calls.push(format!("learn {task_id}"));
        if self.forgetful {
            self.known.iter_mut().for_each(Vec::clear);
        }
        self.known[task_id] = task
            .train
            .iter()
            .chain(&task.test)
            .map(|s| (s.index, s.label))
            .collect();
        progress(&Progress {
            task: task_id,
            epoch: 1,
            epochs: 1,
            loss: 0.0,
        });
    }
    fn is_joint(&self) -> bool {
        self.joint
    }
    fn learn_joint(&mut self, tasks: &[TaskData], _progress: &mut dyn FnMut(&Progress)) {
        self.calls.push("joint".into());
        for (i, t) in tasks.iter().enumerate() {
            self.known[i] = t.test.iter().map(|s| (s.index, s.label)).collect();
        }
    }
    fn predict_proba(&self, task_id: usize, samples: &[Sample]) -> Vec<Vec<f32>> {
        self.predict(task_id, samples)
            .into_iter()
            .map(|label| {
                let mut p = vec![0.0; label as usize + 1];
                p[label as usize] = 1.0;
                p
            })
            .collect()
    }
    fn predict(&self, task_id: usize, samples: &[Sample]) -> Vec<u16> {
        samples
            .iter()
            .map(|s| {
                self.known[task_id]
                    .iter()
                    .find(|k| k.0 == s.index)
                    .map_or(0, |k| k.1)
            })
            .collect()
    }
    fn trunk_params(&self) -> usize {
        0
    }
    fn head_params(&self) -> usize {
        0
    }
}

fn lookup(forgetful: bool, joint: bool) -> Lookup {
    Lookup {
        known: vec![Vec::new(); 3],
        forgetful,
        joint,
        calls: Vec::new(),
    }
}

#[test]
#[allow(clippy::needless_range_loop)]
fn sequential_run_fills_every_row_and_measures_forgetting() {
    let b = generate(&SyntheticConfig {
        per_class: Some(5),
        ..SyntheticConfig::default()
    });
    // Chance for "always label 0": 1/20, 1/36, 1/2 (stratified test sets).
    let chance = [1.0 / 20.0, 1.0 / 36.0, 0.5];
    let mut n_progress = 0;
    let mut l = lookup(true, false);
    let m = run_sequence(&mut l, &b, &mut |_| n_progress += 1);
    assert_eq!(n_progress, 3);
    assert_eq!(l.calls, ["learn 0", "learn 1", "learn 2"]);
    assert_eq!(m.n_test, vec![20, 36, 2]);
    for j in 0..3 {
        assert!((m.untrained[j] - chance[j]).abs() < 1e-12);
        for i in 0..3 {
            let want = if i == j { 1.0 } else { chance[j] };
            assert!((m.r(i, j).unwrap() - want).abs() < 1e-12, "R[{i}][{j}]");
        }
    }
    // Forgets tasks 0 and 1 completely: forgetting = mean(1 − 1/20, 1 − 1/36).
    let f = ((1.0 - chance[0]) + (1.0 - chance[1])) / 2.0;
    assert!((m.forgetting_avalanche().unwrap() - f).abs() < 1e-12);
    assert!((m.bwt_gem().unwrap() + f).abs() < 1e-12);
    // A learner that keeps everything has zero forgetting.
    let m = run_sequence(&mut lookup(false, false), &b, &mut |_| {});
    assert_eq!(m.final_row().unwrap(), &[1.0, 1.0, 1.0]);
    assert!(m.bwt_paper().unwrap().abs() < 1e-12);
}

#[test]
fn joint_run_trains_once_and_fills_only_the_final_row() {
    let b = generate(&SyntheticConfig {
        per_class: Some(5),
        ..SyntheticConfig::default()
    });
    let mut l = lookup(false, true);
    let m = run_sequence(&mut l, &b, &mut |_| {});
    assert_eq!(l.calls, ["joint"]);
    assert_eq!(m.rows[..2], [None, None]);
    assert_eq!(m.final_row().unwrap(), &[1.0, 1.0, 1.0]);
    assert_eq!(m.bwt_paper(), None);
}
