//! The trainer and the core share one LIF definition.
#[test]
fn membrane_known_answer() {
    // u = 0.5·1.0 + 0.25 without a previous spike; reset to I when it spiked.
    assert_eq!(psnn_core::lif::membrane(1.0, false, 0.5, 0.25), 0.75);
    assert_eq!(psnn_core::lif::membrane(1.0, true, 0.5, 0.25), 0.25);
}
