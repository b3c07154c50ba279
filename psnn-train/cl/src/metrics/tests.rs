use super::*;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

/// A hand-worked 3-task matrix.
///   b    = [0.05, 0.03, 0.50]
///   R[0] = [0.90, 0.04, 0.45]
///   R[1] = [0.70, 0.80, 0.55]
///   R[2] = [0.60, 0.75, 0.95]
fn example() -> AccuracyMatrix {
    AccuracyMatrix {
        tasks: vec!["containers".into(), "objects".into(), "slip".into()],
        n_test: vec![160, 180, 20],
        untrained: vec![0.05, 0.03, 0.50],
        rows: vec![
            Some(vec![0.90, 0.04, 0.45]),
            Some(vec![0.70, 0.80, 0.55]),
            Some(vec![0.60, 0.75, 0.95]),
        ],
    }
}

#[test]
fn acc_is_the_unweighted_mean_of_the_last_row() {
    let m = example();
    assert!(close(m.acc().unwrap(), (0.60 + 0.75 + 0.95) / 3.0));
    // Sample-weighted: (0.6·160 + 0.75·180 + 0.95·20) / 360 = (96 + 135 + 19) / 360.
    assert!(close(m.acc_sample_weighted().unwrap(), 250.0 / 360.0));
}

#[test]
fn bwt_in_both_normalisations() {
    let m = example();
    // Σ_{j<2} R[2][j] − R[j][j] = (0.60 − 0.90) + (0.75 − 0.80) = −0.35.
    assert!(close(m.bwt_paper().unwrap(), -0.35 / 3.0));
    assert!(close(m.bwt_gem().unwrap(), -0.35 / 2.0));
    assert!(close(
        m.bwt_paper().unwrap(),
        m.bwt_gem().unwrap() * 2.0 / 3.0
    ));
}

#[test]
fn fwt_uses_the_untrained_row() {
    // ((R[0][1] − b1) + (R[1][2] − b2)) / 2 = ((0.04 − 0.03) + (0.55 − 0.50)) / 2 = 0.03.
    assert!(close(example().fwt().unwrap(), 0.03));
}

#[test]
fn forgetting_avalanche_and_chaudhry_differ_when_accuracy_peaks_late() {
    let mut m = example();
    // Task 0: R[0][0] = 0.90 → 0.60 (0.30). Task 1: R[1][1] = 0.80 → 0.75 (0.05).
    assert_eq!(m.forgetting_per_task_avalanche().unwrap().len(), 2);
    assert!(close(
        m.forgetting_avalanche().unwrap(),
        (0.30 + 0.05) / 2.0
    ));
    assert!(close(m.forgetting_chaudhry().unwrap(), (0.30 + 0.05) / 2.0));
    // Backward transfer lifts task 0 to 0.95 after task 1: Avalanche sees negative forgetting,
    // Chaudhry measures from the best earlier value.
    m.rows[1].as_mut().unwrap()[0] = 0.95;
    let av = m.forgetting_per_task_avalanche().unwrap();
    let ch = m.forgetting_per_task_chaudhry().unwrap();
    assert!(close(av[0], 0.30) && close(ch[0], 0.35));
}

#[test]
fn joint_runs_have_acc_but_no_transfer_metrics() {
    let mut m = example();
    m.rows[0] = None;
    m.rows[1] = None;
    assert!(!m.is_sequential());
    assert!(m.acc().is_some());
    assert_eq!(
        (m.bwt_paper(), m.bwt_gem(), m.fwt(), m.forgetting_chaudhry()),
        (None, None, None, None)
    );
    let json = serde_json::to_string(&m.scores()).unwrap();
    assert!(json.contains("\"bwt_paper_div_t\":null"), "{json}");
}

#[test]
fn summary_matches_hand_computation() {
    // Values 0.8, 0.9, 1.0: mean 0.9, s = 0.1, sem = 0.1/√3, t(0.975, 2) = 4.302653.
    let s = Summary::of(&[0.8, 0.9, 1.0]).unwrap();
    let sem = 0.1 / 3f64.sqrt();
    assert!((s.mean - 0.9).abs() < 1e-12 && (s.sem - sem).abs() < 1e-12 && s.n == 3);
    assert!((s.ci95_high - (0.9 + 4.302653 * sem)).abs() < 1e-9);
    assert!((s.ci95_low - (0.9 - 4.302653 * sem)).abs() < 1e-9);
    assert!(Summary::of(&[]).is_none());
    let one = Summary::of(&[0.5]).unwrap();
    assert!(one.mean == 0.5 && one.sem.is_nan());
    assert!(serde_json::to_string(&one)
        .unwrap()
        .contains("\"sem\":null"));
}

#[test]
fn t_quantile_is_continuous_across_the_table_boundary() {
    // Published values: t(0.975, 40) = 2.021075, t(0.975, 120) = 1.979930.
    assert!((t_quantile_975(40) - 2.021075).abs() < 1e-4);
    assert!((t_quantile_975(120) - 1.979930).abs() < 1e-4);
    assert!(t_quantile_975(31) < t_quantile_975(30) && t_quantile_975(31) > 2.03);
}
