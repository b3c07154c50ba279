use super::*;
use crate::synthetic::{generate, SyntheticConfig};
use std::sync::atomic::{AtomicUsize, Ordering};

const T: usize = 6;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// The pattern `make_fixtures.py` writes.
fn expected_bit(n: usize, taxel: usize, pol: usize, t: usize) -> bool {
    (7 * n + 3 * taxel + 5 * pol + 11 * t).is_multiple_of(13)
}

/// A fresh empty folder under the system temp dir, removed again when the test is done.
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn scratch() -> Scratch {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "psnn-loader-test-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// Copy a fixture folder into a scratch folder.
fn copy_of(name: &str) -> Scratch {
    let d = scratch();
    for e in fs::read_dir(fixtures().join(name)).unwrap() {
        let e = e.unwrap();
        fs::copy(e.path(), d.join(e.file_name())).unwrap();
    }
    d
}

fn load(dir: &Path, crop: usize) -> Result<TaskData, LoadError> {
    load_task(dir, "toy", 2, crop, 1)
}

fn check_pattern(t: &TaskData, crop: usize) {
    assert_eq!(
        t.train.iter().map(|s| s.index).collect::<Vec<_>>(),
        [0, 1, 2, 3, 5, 6, 7, 8]
    );
    assert_eq!(t.test.iter().map(|s| s.index).collect::<Vec<_>>(), [4, 9]);
    for s in t.train.iter().chain(&t.test) {
        assert_eq!(s.label as u32, s.index / 5);
        assert_eq!(s.spikes.n_steps(), crop);
        for step in 0..crop {
            let want: Vec<u16> = (0..156u16)
                .filter(|&c| expected_bit(s.index as usize, c as usize / 2, c as usize % 2, step))
                .collect();
            assert_eq!(
                s.spikes.active(step),
                &want[..],
                "sample {} step {step}",
                s.index
            );
        }
    }
}

#[test]
fn zip_legacy_strided_and_npy_fixtures_load_to_the_known_pattern() {
    let zip = load(&fixtures().join("pt_zip"), T).unwrap();
    check_pattern(&zip, T);
    for name in ["pt_legacy", "pt_strided", "npy"] {
        let t = load(&fixtures().join(name), T).unwrap();
        assert_eq!(t, zip, "{name}");
    }
    // Cropping keeps the first steps.
    let short = load(&fixtures().join("npy"), 4).unwrap();
    check_pattern(&short, 4);
}

#[test]
fn tensor_reader_reports_shape_of_real_torch_files() {
    for name in ["pt_zip", "pt_legacy", "pt_strided"] {
        let bytes = fs::read(fixtures().join(name).join("tact.pt")).unwrap();
        let t = torch::read_tensor(&bytes).unwrap();
        assert_eq!(t.shape, [10, 78, 2, T], "{name}");
        assert_eq!(t.data[1], if expected_bit(0, 0, 0, 1) { 1.0 } else { 0.0 });
    }
}

fn kind_with_pt(file: &str) -> (LoadError, PathBuf) {
    let d = copy_of("pt_zip");
    fs::copy(fixtures().join("bad").join(file), d.join("tact.pt")).unwrap();
    (load(&d, T).unwrap_err(), d.join("tact.pt"))
}

fn kind_with_npy(file: &str) -> (LoadError, PathBuf) {
    let d = copy_of("npy");
    fs::copy(fixtures().join("bad").join(file), d.join("0_tact.npy")).unwrap();
    (load(&d, T).unwrap_err(), d.join("0_tact.npy"))
}

#[test]
fn wrong_dtype_is_reported_with_the_file() {
    let (e, p) = kind_with_pt("float64.pt");
    assert_eq!(e.path, p);
    assert!(
        matches!(&e.kind, LoadErrorKind::Dtype { found, .. } if found.contains("DoubleStorage")),
        "{e}"
    );
    let (e, p) = kind_with_npy("float64.npy");
    assert_eq!(e.path, p);
    assert!(
        matches!(&e.kind, LoadErrorKind::Dtype { found, .. } if found == "<f8"),
        "{e}"
    );
    assert!(e.to_string().contains("0_tact.npy") && e.to_string().contains("uint8"));
}

#[test]
fn wrong_shape_is_reported() {
    let (e, _) = kind_with_pt("shape.pt");
    assert_eq!(
        e.kind,
        LoadErrorKind::Shape {
            expected: "[N, 78, 2, T]".into(),
            found: vec![1, 156, T]
        }
    );
    let (e, _) = kind_with_npy("shape.npy");
    assert_eq!(
        e.kind,
        LoadErrorKind::Shape {
            expected: "[78, 2, T]".into(),
            found: vec![78, 3, T]
        }
    );
}

#[test]
fn non_binary_values_are_reported_with_their_position() {
    let (e, _) = kind_with_pt("nonbinary.pt");
    assert_eq!(
        e.kind,
        LoadErrorKind::NotBinary {
            value: 0.5,
            sample: 3,
            taxel: 10,
            polarity: 1,
            step: 2
        }
    );
    let (e, _) = kind_with_npy("nonbinary.npy");
    assert_eq!(
        e.kind,
        LoadErrorKind::NotBinary {
            value: 2.0,
            sample: 0,
            taxel: 5,
            polarity: 0,
            step: 1
        }
    );
}

#[test]
fn a_pickled_dict_is_not_a_tensor() {
    let (e, _) = kind_with_pt("dict.pt");
    assert!(
        matches!(&e.kind, LoadErrorKind::Format(m) if m.contains("not hold a single tensor")),
        "{e}"
    );
}

#[test]
fn missing_files_are_named() {
    let e = load(&fixtures().join("no-such-folder"), T).unwrap_err();
    assert_eq!(e.kind, LoadErrorKind::Missing);
    let d = copy_of("npy");
    fs::remove_file(d.join("3_tact.npy")).unwrap();
    let e = load(&d, T).unwrap_err();
    assert_eq!(
        (e.path, e.kind),
        (d.join("3_tact.npy"), LoadErrorKind::Missing)
    );
    let d = copy_of("pt_zip");
    fs::remove_file(d.join("test_80_20_1.txt")).unwrap();
    let e = load(&d, T).unwrap_err();
    assert_eq!(
        (e.path, e.kind),
        (d.join("test_80_20_1.txt"), LoadErrorKind::Missing)
    );
    let d = scratch();
    fs::write(d.join("train_80_20_1.txt"), "0\t0\n").unwrap();
    let e = load(&d, T).unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::Format(_)), "{e}");
}

/// Load the zip fixture with a replaced split file.
fn with_split(file: &str, text: &str) -> LoadError {
    let d = copy_of("pt_zip");
    fs::write(d.join(file), text).unwrap();
    let e = load(&d, T).unwrap_err();
    assert_eq!(e.path, d.join(file), "{e}");
    e
}

#[test]
fn bad_split_files_are_rejected() {
    let e = with_split("train_80_20_1.txt", "0\t0\n1\t7\n");
    assert_eq!(
        e.kind,
        LoadErrorKind::LabelOutOfRange {
            line: 2,
            label: 7,
            n_classes: 2
        }
    );
    let e = with_split("train_80_20_1.txt", "0\t0\n6\t0\n");
    assert_eq!(
        e.kind,
        LoadErrorKind::LabelMismatch {
            line: 2,
            index: 6,
            label: 0,
            expected: 1
        }
    );
    let e = with_split("test_80_20_1.txt", "4\t0\n12\t1\n");
    assert_eq!(
        e.kind,
        LoadErrorKind::IndexOutOfRange {
            line: 2,
            index: 12,
            n_samples: 10
        }
    );
    let e = with_split("train_80_20_1.txt", "0\t0\n4\t0\n");
    assert!(
        matches!(e.kind, LoadErrorKind::InBothSplits { index: 4, .. }),
        "{e}"
    );
    let e = with_split("train_80_20_1.txt", "0\t0\n0\t0\n");
    assert_eq!(e.kind, LoadErrorKind::DuplicateIndex { line: 2, index: 0 });
    let e = with_split("train_80_20_1.txt", "0 zero\n");
    assert!(
        matches!(e.kind, LoadErrorKind::SplitLine { line: 1, .. }),
        "{e}"
    );
    // Float labels as numpy.savetxt writes them are fine.
    let d = copy_of("pt_zip");
    fs::write(d.join("test_80_20_1.txt"), "4\t0.0\r\n9\t1.0\r\n").unwrap();
    assert_eq!(load(&d, T).unwrap().test.len(), 2);
}

#[test]
fn uneven_class_sizes_and_short_recordings_are_rejected() {
    let e = load_task(&fixtures().join("pt_zip"), "toy", 3, T, 1).unwrap_err();
    assert_eq!(
        e.kind,
        LoadErrorKind::UnevenClasses {
            n_samples: 10,
            n_classes: 3
        }
    );
    let e = load(&fixtures().join("pt_legacy"), T + 1).unwrap_err();
    assert_eq!(
        e.kind,
        LoadErrorKind::TooShort {
            steps: T,
            crop: T + 1
        }
    );
    assert!(e.to_string().contains("tact.pt"));
}

#[test]
fn generated_benchmark_round_trips_through_the_published_layout() {
    let bench = generate(&SyntheticConfig {
        per_class: Some(5),
        ..SyntheticConfig::default()
    });
    let d = scratch();
    write_benchmark(&bench, &d, 1).unwrap();
    let mut cfg = NeuTouchConfig::new(d.as_path());
    assert_eq!(cfg.crop, 150);
    let loaded = load_benchmark(&cfg).unwrap();
    assert_eq!(loaded.tasks, bench.tasks);
    assert_eq!(
        loaded.source,
        DataSource::NeuTouch {
            path: d.clone(),
            split: 1
        }
    );
    // Folder overrides.
    fs::rename(d.join("slip"), d.join("slip-v2")).unwrap();
    assert_eq!(load_benchmark(&cfg).unwrap_err().path, d.join("slip"));
    cfg = cfg.with_folder("slip", "slip-v2");
    assert_eq!(load_benchmark(&cfg).unwrap().tasks, bench.tasks);
}
