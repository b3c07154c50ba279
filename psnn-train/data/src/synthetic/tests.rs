use super::*;
use crate::stats::task_stats;

#[test]
fn shapes_and_counts_match_table_one() {
    let b = generate(&SyntheticConfig::default());
    let want = [
        ("containers", 20, 640, 160),
        ("objects", 36, 720, 180),
        ("slip", 2, 80, 20),
    ];
    assert_eq!(b.tasks.len(), 3);
    for (t, &(name, k, ntr, nte)) in b.tasks.iter().zip(&want) {
        assert_eq!(
            (t.name.as_str(), t.n_classes, t.train.len(), t.test.len()),
            (name, k, ntr, nte)
        );
        let per_class = (ntr + nte) / k;
        for s in t.train.iter().chain(&t.test) {
            assert_eq!(s.spikes.n_steps(), 150);
            assert_eq!(s.spikes.n_channels(), 156);
            assert_eq!(s.label as usize, s.index as usize / per_class);
        }
        // Stratified: every class has exactly 20 % of its samples in the test split.
        for c in 0..k {
            let n = t.test.iter().filter(|s| s.label as usize == c).count();
            assert_eq!(n, per_class / 5, "{name} class {c}");
        }
        // Disjoint and complete.
        let mut idx: Vec<u32> = t.train.iter().chain(&t.test).map(|s| s.index).collect();
        idx.sort_unstable();
        assert_eq!(idx, (0..(ntr + nte) as u32).collect::<Vec<_>>());
    }
}

#[test]
fn same_seed_same_data_other_seed_other_data() {
    let cfg = SyntheticConfig {
        per_class: Some(5),
        ..SyntheticConfig::default()
    };
    let a = generate(&cfg);
    assert_eq!(a, generate(&cfg));
    let b = generate(&SyntheticConfig { seed: 1, ..cfg });
    assert_ne!(a.tasks[0].train[0].spikes, b.tasks[0].train[0].spikes);
}

#[test]
fn contact_is_silent_before_onset_and_bursts_after() {
    let b = generate(&SyntheticConfig {
        per_class: Some(10),
        ..SyntheticConfig::default()
    });
    let s = task_stats(&b.tasks[0]);
    assert!(
        s.band_mean(0, 60) < 1.0,
        "pre-contact activity {}",
        s.band_mean(0, 60)
    );
    assert!(
        (30.0..=50.0).contains(&s.burst_peak),
        "burst peak {}",
        s.burst_peak
    );
    assert!(
        (75.0..=105.0).contains(&s.onset_mean),
        "onset {}",
        s.onset_mean
    );
    assert!(s.post_burst < 10.0, "decayed level {}", s.post_burst);
    assert!(
        (1.4..=2.6).contains(&s.polarity_ratio),
        "polarity ratio {}",
        s.polarity_ratio
    );
}

#[test]
fn difficulty_zero_removes_background_noise() {
    let b = generate(&SyntheticConfig {
        per_class: Some(4),
        difficulty: 0.0,
        ..SyntheticConfig::default()
    });
    // Without background noise nothing fires before the earliest possible contact (bin 78 for
    // objects, 80 for containers with zero timing jitter).
    for t in &b.tasks[..2] {
        for s in t.train.iter().chain(&t.test) {
            assert!(
                (0..70).all(|k| s.spikes.active(k).is_empty()),
                "{} sample {}",
                t.name,
                s.index
            );
        }
    }
}

#[test]
fn split_validation_is_stratified_and_disjoint_from_test() {
    let b = generate(&SyntheticConfig {
        per_class: Some(10),
        ..SyntheticConfig::default()
    });
    let t = &b.tasks[0];
    let (tune, val) = t.split_validation(0.25, 3);
    assert_eq!(tune.test, val.test);
    assert!(val.train.is_empty());
    assert_eq!(tune.train.len() + val.test.len(), t.train.len());
    for c in 0..t.n_classes {
        let n_tr = t.train.iter().filter(|s| s.label as usize == c).count();
        let n_val = val.test.iter().filter(|s| s.label as usize == c).count();
        assert_eq!(n_val, ((n_tr as f64) * 0.25).round() as usize);
    }
    let test_idx: Vec<u32> = t.test.iter().map(|s| s.index).collect();
    assert!(tune
        .train
        .iter()
        .chain(&val.test)
        .all(|s| !test_idx.contains(&s.index)));
    assert!(tune
        .train
        .iter()
        .all(|s| !val.test.iter().any(|v| v.index == s.index)));
    assert_eq!(t.split_validation(0.25, 3), (tune, val));
}
