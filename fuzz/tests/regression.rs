//! The regression corpus (`fuzz/corpus/<target>/`: inputs that once crashed or misbehaved, kept) runs
//! through every target without a panic, and a short fuzzing run from a fixed seed finds nothing.

use psnn_core::{DecodeError, Model};
use psnn_fuzz::{fuzz, model, run_one, Limits, TARGETS};
use std::path::Path;
use std::time::Duration;

#[test]
fn regression_corpus_runs_clean() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let mut n = 0;
    for t in TARGETS {
        let dir = root.join(t.name());
        for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let p = e.unwrap().path();
            let input = std::fs::read(&p).unwrap();
            if let Err(msg) = run_one(*t, &input) {
                panic!("{}: {msg}", p.display());
            }
            n += 1;
        }
    }
    assert!(n >= 1, "empty regression corpus");
}

/// The huge-weights model of the corpus is the generator's, and it is refused, not run.
#[test]
fn huge_weights_model_is_refused() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/model/huge-weights.psnn");
    let file = std::fs::read(&p).unwrap();
    assert_eq!(file, model::huge_weights());
    assert_eq!(Model::decode(&file).unwrap_err(), DecodeError::InvalidValue);
}

#[test]
fn short_fuzzing_run_finds_nothing() {
    for t in TARGETS {
        let r = fuzz(
            *t,
            &[],
            Limits {
                seed: 1,
                execs: 20_000,
                time: Duration::from_secs(60),
                ..Limits::default()
            },
        );
        assert!(r.crashes.is_empty(), "{}: {:?}", t.name(), r.crashes[0].1);
        assert_eq!(r.execs, 20_000);
        assert!(
            r.features > 20,
            "{}: only {} features",
            t.name(),
            r.features
        );
    }
}
