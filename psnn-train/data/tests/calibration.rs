//! The synthetic generator's calibration: linear probes on its tasks land in the bands the crate
//! docs report.

mod probe;

use probe::{calibrate, ProbeConfig};
use psnn_data::synthetic::{generate, SyntheticConfig};

/// The calibration the crate docs report (seed 0, difficulty 1, validation = 20 % of each
/// training split): the count probe must not solve the tasks, the onset-aligned probe must do
/// clearly better on Container, and harder difficulty must hurt.
#[test]
fn calibration_probe_stays_in_its_band() {
    let b = generate(&SyntheticConfig::default());
    let counts = calibrate(&b, 0.2, 1, &ProbeConfig::default());
    let aligned = calibrate(&b, 0.2, 1, &ProbeConfig::onset_aligned());
    let bands = [(0.78, 0.95), (0.80, 0.97), (0.65, 0.97)];
    for ((name, acc), (lo, hi)) in counts.iter().zip(bands) {
        assert!((lo..=hi).contains(acc), "{name}: count probe {acc}");
    }
    assert!(
        aligned[0].1 > counts[0].1 + 0.08,
        "containers: {aligned:?} vs {counts:?}"
    );
    let hard = generate(&SyntheticConfig {
        difficulty: 2.0,
        ..SyntheticConfig::default()
    });
    let hard_counts = calibrate(&hard, 0.2, 1, &ProbeConfig::default());
    assert!(
        hard_counts[0].1 < counts[0].1 && hard_counts[1].1 < counts[1].1,
        "{hard_counts:?}"
    );
}
