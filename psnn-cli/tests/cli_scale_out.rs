//! Sweeps across processes: shards + merge reproduce the single-process JSON, an eval killed with
//! SIGKILL resumes from its finished runs to the same JSON, two evals on one out-dir compute each
//! run once, results files are named after what ran and never replaced by other settings, and
//! progress goes to stderr as plain lines when stderr is not a terminal.
//!
//! The protocol is tiny (PSNN-NAIVE, 1 epoch per task, 2 windows per class of the built-in
//! synthetic generator) so each run takes about a second.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_psnn-cli");

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("psnn-scale-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `eval` of the tiny protocol with `seeds` into `out`, plus `extra` arguments.
fn eval(out: &Path, seeds: &str, extra: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args([
        "eval",
        "--methods",
        "psnn-naive",
        "--seeds",
        seeds,
        "--epochs",
        "1",
    ])
    .args(["--per-class", "2", "--sequential", "--out-dir"])
    .arg(out)
    .args(extra)
    .stdin(Stdio::null());
    c
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The single results file `eval-*.json` of `dir` (shard manifests excluded).
fn results_file(dir: &Path) -> PathBuf {
    let files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_str().unwrap();
            n.starts_with("eval-") && n.ends_with(".json") && !n.contains(".shard-")
        })
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    files.into_iter().next().unwrap()
}

/// The results JSON without the training times (wall-clock, different in every process).
fn results(path: &Path) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.remove("train_secs");
                m.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    strip(&mut v);
    v
}

/// `(computed, reused)` from an eval's `runs:` line.
fn origins(o: &Output) -> (usize, usize) {
    let text = stdout(o);
    let line = text
        .lines()
        .find(|l| l.contains("runs: "))
        .unwrap_or_else(|| panic!("no runs line in\n{text}"));
    let n = |word: &str| -> usize {
        let before = &line[..line.find(word).unwrap()];
        before.split_whitespace().last().unwrap().parse().unwrap()
    };
    (n(" computed"), n(" reused"))
}

fn entries(cache: &Path) -> usize {
    std::fs::read_dir(cache).map_or(0, |d| {
        d.filter(|e| {
            let n = e.as_ref().unwrap().file_name();
            let n = n.to_str().unwrap();
            n.ends_with(".json") && !n.starts_with('.')
        })
        .count()
    })
}

fn wait(c: Child) -> Output {
    c.wait_with_output().unwrap()
}

/// `merge DIRS --out-dir OUT`; a failure is asserted to exit non-zero with an `error:` line.
fn merge(dirs: &[&PathBuf], out: &Path) -> Output {
    let o = Command::new(BIN)
        .arg("merge")
        .args(dirs)
        .arg("--out-dir")
        .arg(out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.success(),
        !stderr(&o).contains("error:"),
        "{}",
        stderr(&o)
    );
    o
}

fn spawn(mut c: Command) -> Child {
    c.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn three_shards_merge_to_the_single_process_json() {
    let root = scratch("shards");
    let single = root.join("single");
    let o = ok(eval(&single, "1,2,3", &[]).output().unwrap());
    // Progress as plain lines (stderr is a pipe here, not a terminal).
    let err = stderr(&o);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("progress: "))
        .collect();
    assert_eq!(lines.len(), 9, "3 seeds × 3 tasks × 1 epoch:\n{err}");
    for l in &lines {
        assert!(
            l.contains("psnn-naive seed ")
                && l.contains(" task ")
                && l.contains(" epoch 1/1 ")
                && l.contains(" loss ")
                && l.contains(" ETA "),
            "{l}"
        );
    }
    assert!(lines[8].contains("9/9 epochs, ETA 0 s"), "{}", lines[8]);
    // Named after what ran, not after the protocol.
    let single_json = results_file(&single);
    let name = single_json
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();
    assert!(name.starts_with("eval-quick-psnn-naive-s1-3-e1-"), "{name}");
    assert!(stdout(&o).contains("Calibration") && stdout(&o).contains("spike_softmax"));

    // Three shards in three processes at once, each into its own folder.
    let dirs: Vec<PathBuf> = (1..=3).map(|i| root.join(format!("shard{i}"))).collect();
    let children: Vec<Child> = dirs
        .iter()
        .enumerate()
        .map(|(i, d)| spawn(eval(d, "1,2,3", &["--shard", &format!("{}/3", i + 1)])))
        .collect();
    for (c, d) in children.into_iter().zip(&dirs) {
        let o = ok(wait(c));
        assert_eq!(origins(&o), (1, 0), "{}", stdout(&o));
        assert_eq!(
            entries(&d.join("cache")),
            1,
            "a shard writes only its own runs"
        );
        assert!(!d.join(&name).exists(), "a shard writes no results file");
    }
    let merged = root.join("merged");
    let o = ok(merge(&dirs.iter().collect::<Vec<_>>(), &merged));
    assert!(stdout(&o).contains("merged 3 runs"), "{}", stdout(&o));
    assert_eq!(results_file(&merged).file_name().unwrap(), name.as_str());
    assert_eq!(results(&results_file(&merged)), results(&single_json));

    // Missing runs are reported by method and seed.
    let o = merge(&[&dirs[0], &dirs[1]], &root.join("partial"));
    assert!(
        !o.status.success()
            && stderr(&o).contains("1 of 3 runs missing")
            && stderr(&o).contains("psnn-naive seed 3"),
        "{}",
        stderr(&o)
    );
    // A shard of a sweep with other settings is refused.
    let other = root.join("other");
    ok(
        eval(&other, "1,2,3", &["--shard", "3/3", "--batch-size", "10"])
            .output()
            .unwrap(),
    );
    let o = merge(&[&dirs[0], &dirs[1], &other], &root.join("mixed"));
    assert!(
        !o.status.success()
            && stderr(&o).contains("mixed sweeps")
            && stderr(&o).contains("psnn-naive configuration"),
        "{}",
        stderr(&o)
    );

    // A results file is never replaced by one computed with other settings (refused before work).
    let t = Instant::now();
    let o = eval(
        &root.join("x"),
        "1",
        &["--json", single_json.to_str().unwrap()],
    )
    .output()
    .unwrap();
    assert!(
        !o.status.success() && stderr(&o).contains("other settings"),
        "{}",
        stderr(&o)
    );
    assert!(
        !stderr(&o).contains("progress: "),
        "refused before training"
    );
    assert!(t.elapsed() < Duration::from_secs(60));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn an_eval_killed_mid_run_resumes_from_its_finished_runs_to_the_same_json() {
    let root = scratch("kill");
    let whole = root.join("whole");
    ok(eval(&whole, "1..5", &[]).output().unwrap());
    let out = root.join("killed");
    let cache = out.join("cache");
    let mut child = eval(&out, "1..5", &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while entries(&cache) < 2 {
        assert!(t.elapsed() < Duration::from_secs(300), "no run finished");
        if child.try_wait().unwrap().is_some() {
            panic!("finished before it could be killed");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let finished = entries(&cache);
    assert!((2..4).contains(&finished), "{finished} runs finished");
    let o = ok(eval(&out, "1..5", &[]).output().unwrap());
    assert_eq!(origins(&o), (4 - finished, finished), "{}", stdout(&o));
    // The progress total counts only the epochs still to train (3 tasks × 1 epoch per run left).
    let left = 3 * (4 - finished);
    let last = stderr(&o)
        .lines()
        .rfind(|l| l.starts_with("progress: "))
        .map(str::to_string);
    assert!(
        last.as_deref()
            .is_some_and(|l| l.contains(&format!(" {left}/{left} epochs, ETA 0 s"))),
        "{last:?}"
    );
    assert_eq!(results(&results_file(&out)), results(&results_file(&whole)));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn two_concurrent_evals_on_one_out_dir_compute_each_run_once() {
    let root = scratch("concurrent");
    let out = root.join("shared");
    let a = spawn(eval(
        &out,
        "1..5",
        &["--json", root.join("a.json").to_str().unwrap()],
    ));
    let b = spawn(eval(
        &out,
        "1..5",
        &["--json", root.join("b.json").to_str().unwrap()],
    ));
    let (a, b) = (ok(wait(a)), ok(wait(b)));
    let (ca, cb) = (origins(&a), origins(&b));
    assert_eq!(ca.0 + cb.0, 4, "each run computed once: {ca:?} {cb:?}");
    assert_eq!((ca.0 + ca.1, cb.0 + cb.1), (4, 4));
    assert_eq!(results(&root.join("a.json")), results(&root.join("b.json")));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn an_imported_results_file_is_reproduced_from_the_cache_without_training() {
    let root = scratch("import");
    let first = root.join("first");
    ok(eval(&first, "2,0", &[]).output().unwrap());
    let published = results_file(&first);
    // A fresh folder that only has the results file: eval serves every run from the import.
    let fresh = root.join("fresh");
    let o = ok(Command::new(BIN)
        .arg("import")
        .arg(&published)
        .arg("--out-dir")
        .arg(&fresh)
        .output()
        .unwrap());
    assert!(
        stdout(&o).contains("psnn-naive: 2 stored, 0 already cached, 0 of another code version"),
        "{}",
        stdout(&o)
    );
    let o = ok(eval(&fresh, "2,0", &[]).output().unwrap());
    assert_eq!(origins(&o), (0, 2), "{}", stdout(&o));
    let again = results_file(&fresh);
    let raw =
        |p: &Path| -> Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    assert_eq!(
        raw(&again),
        raw(&published),
        "the same document, training times included"
    );
    // Importing twice stores nothing new.
    let o = ok(Command::new(BIN)
        .args(["import"])
        .arg(&published)
        .arg("--out-dir")
        .arg(&fresh)
        .output()
        .unwrap());
    assert!(stdout(&o).contains("0 runs stored"), "{}", stdout(&o));
    // A damaged document is refused with the file and the field named, and nothing is stored.
    let mut doc = raw(&published);
    doc["methods"]["psnn-naive"]["runs"][0]["R"][1] = serde_json::json!([0.5]);
    let bad = root.join("bad.json");
    std::fs::write(&bad, doc.to_string()).unwrap();
    let empty = root.join("empty");
    let o = Command::new(BIN)
        .arg("import")
        .arg(&bad)
        .arg("--out-dir")
        .arg(&empty)
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("bad.json") && err.contains("psnn-naive") && err.contains("`R`"),
        "{err}"
    );
    assert_eq!(entries(&empty.join("cache")), 0);
    let _ = std::fs::remove_dir_all(&root);
}
