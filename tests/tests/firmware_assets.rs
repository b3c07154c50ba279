//! The committed firmware assets are current: host psnn-core still produces the committed expected
//! output for the committed model and windows (so a numeric change in the core that would make the
//! device disagree with the files is caught, and `psnn-cli export-firmware` must be rerun).

use psnn_train::firmware::host_replay;
use std::path::Path;

fn asset(name: &str) -> Vec<u8> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../firmware/assets")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn committed_expected_output_matches_host_replay() {
    let samples = asset("samples.bin");
    for (model, expected) in [
        ("model-f32.psnn", "expected-f32.txt"),
        ("model-fixed.psnn", "expected-fixed.txt"),
    ] {
        let lines = host_replay(&asset(model), &samples).expect(model);
        let want = String::from_utf8(asset(expected)).unwrap();
        let want: Vec<&str> = want.lines().collect();
        assert!(want.len() >= 2 * 9, "{expected}: too few windows");
        assert_eq!(lines, want, "{model}: rerun `psnn-cli export-firmware`");
    }
}
