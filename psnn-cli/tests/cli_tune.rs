//! `tune` searches both families with one grid on the validation carve-out.

use std::process::Command;

#[test]
fn one_grid_tunes_a_psnn_and_an_ann_method() {
    let json = std::env::temp_dir().join(format!("psnn-cli-tune-{}.json", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_psnn-cli"))
        .args([
            "tune",
            "--methods",
            "psnn-naive,ann-ewc",
            "--grid",
            "tau=0.5,0.6;ewc_lambda=10",
            "--epochs",
            "1",
            "--per-class",
            "3",
            "--json",
            json.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let got: Vec<(String, String)> = v["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["method"].as_str().unwrap().to_string(),
                r["config"][0].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let want = [
        ("psnn-naive", "tau=0.5"),
        ("psnn-naive", "tau=0.6"),
        ("ann-ewc", "ewc_lambda=10"),
    ];
    assert_eq!(
        got,
        want.map(|(m, c)| (m.to_string(), c.to_string())),
        "each method varies the keys it reads"
    );
    assert!(v["data"].as_str().unwrap().contains("synthetic"));
    assert!(v["results"][0]["acc"].is_number());
    // A key no listed method reads is an error, not a silent no-op.
    let o = Command::new(env!("CARGO_BIN_EXE_psnn-cli"))
        .args(["tune", "--methods", "ann-si", "--grid", "kl_scale=0.1"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("kl_scale"));
    let _ = std::fs::remove_file(&json);
}
