//! End-to-end properties of PSNN training: determinism across thread counts, exact resume from a
//! model file, and PSNN-VCL forgetting less than PSNN-NAIVE on a small task sequence.

use psnn_core::model::Numeric;
use psnn_train::data::synthetic::{generate, SyntheticConfig};
use psnn_train::data::Benchmark;
use psnn_train::export::{decode_network, encode_network};
use psnn_train::learner::ContinualLearner;
use psnn_train::methods::{build, MethodConfig};
use psnn_train::protocol::run_sequence;
use psnn_train::psnn::{PsnnConfig, PsnnVcl};

fn small_bench(per_class: usize, n_steps: usize) -> Benchmark {
    generate(&SyntheticConfig {
        seed: 3,
        per_class: Some(per_class),
        n_steps,
        ..SyntheticConfig::default()
    })
}

fn cfg(epochs: usize) -> MethodConfig {
    MethodConfig {
        epochs,
        ..MethodConfig::default()
    }
}

fn train_bytes(method: &str, bench: &Benchmark, epochs: usize, threads: usize) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut l = build(method, &cfg(epochs), 7).unwrap();
        for (k, t) in bench.tasks.iter().take(2).enumerate() {
            l.learn_task(k, t, &mut |_| {});
        }
        encode_network(l.psnn_network().unwrap(), Numeric::F32).unwrap()
    })
}

#[test]
fn same_seed_gives_the_same_model_bytes_for_any_thread_count() {
    let bench = small_bench(3, 40);
    for method in ["psnn-naive", "psnn-vcl"] {
        let a = train_bytes(method, &bench, 2, 1);
        let b = train_bytes(method, &bench, 2, 2);
        let c = train_bytes(method, &bench, 2, 3);
        assert_eq!(a, b, "{method}: 1 vs 2 threads");
        assert_eq!(a, c, "{method}: 1 vs 3 threads");
        // And the seed matters.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let other = pool.install(|| {
            let mut l = build(method, &cfg(2), 8).unwrap();
            l.learn_task(0, &bench.tasks[0], &mut |_| {});
            l.learn_task(1, &bench.tasks[1], &mut |_| {});
            encode_network(l.psnn_network().unwrap(), Numeric::F32).unwrap()
        });
        assert_ne!(a, other, "{method}: different seeds must differ");
    }
}

#[test]
fn resuming_vcl_from_its_model_file_continues_exactly() {
    let bench = small_bench(3, 40);
    let pc = PsnnConfig {
        epochs: 2,
        ..PsnnConfig::default()
    };
    let mut whole = PsnnVcl::new(pc.clone(), 5);
    whole.learn_task(0, &bench.tasks[0], &mut |_| {});
    let file = encode_network(&whole.net, Numeric::F32).unwrap();
    whole.learn_task(1, &bench.tasks[1], &mut |_| {});

    let net = decode_network(&file).unwrap();
    assert_eq!(net.heads.len(), 1);
    let mut resumed = PsnnVcl::resume(pc, net, 5);
    resumed.learn_task(1, &bench.tasks[1], &mut |_| {});
    assert_eq!(
        encode_network(&whole.net, Numeric::F32).unwrap(),
        encode_network(&resumed.net, Numeric::F32).unwrap()
    );
}

#[test]
fn vcl_forgets_measurably_less_than_naive() {
    // Container → Object, 10 samples per class, 60 steps: small enough for a test, large enough that
    // NAIVE's shared trunk is overwritten by the second task.
    let mut bench = small_bench(10, 60);
    bench.tasks.truncate(2);
    let mut bwt = Vec::new();
    for method in ["psnn-naive", "psnn-vcl"] {
        let mut l: Box<dyn ContinualLearner> = build(method, &cfg(12), 1).unwrap();
        let r = run_sequence(&mut *l, &bench, &mut |_| {});
        let first = r.r(0, 0).unwrap();
        let after = r.r(1, 0).unwrap();
        eprintln!("{method}: task 0 {first:.3} -> {after:.3}, task 1 {:.3}", r.r(1, 1).unwrap());
        assert!(first > 0.15, "{method} must learn task 0 above chance (0.05): {first}");
        bwt.push(after - first);
    }
    assert!(bwt[0] < -0.08, "NAIVE must forget on this sequence: {}", bwt[0]);
    assert!(bwt[1] > bwt[0] + 0.08, "VCL must forget clearly less: {bwt:?}");
}
