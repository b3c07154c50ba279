//! psnn-core inference cost: ns per timestep of 156→128→128→20, f32 and fixed, stochastic and
//! deterministic, at input densities 2 %, 10 %, 30 %. Each iteration runs a 150-step window (reset + 150
//! `step`s); criterion's throughput is timesteps/s. The spikes per step of every configuration are printed
//! first, so the cost can be read against the spike count (event-driven: cost ∝ active inputs · n_out).
//!
//! Run: `cargo bench -p psnn-tests --bench core`
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use psnn_core::model::{encode, encoded_len, LayerParts, ModelParts, Numeric};
use psnn_core::rng::{Rng, SeedableRng, Xoshiro128PlusPlus};
use psnn_core::{Engine, Mode, Model, NeuronParams, Potential, I16F16};
use std::hint::black_box;
use std::time::Duration;

const STEPS: usize = 150;

fn uniform(rng: &mut Xoshiro128PlusPlus) -> f32 {
    (rng.next_u32() >> 8) as f32 / 16_777_216.0
}

/// A random VCL model 156→128→128→20 (weights ±4.5/√fan_in, log-variances around −11).
fn model_bytes(numeric: Numeric) -> Vec<u8> {
    let mut rng = Xoshiro128PlusPlus::seed_from_u64(1);
    let dims = [(156, 128), (128, 128), (128, 20)];
    let weights: Vec<(Vec<f32>, Vec<f32>)> = dims
        .iter()
        .map(|&(i, o)| {
            let a = 4.5 / (i as f32).sqrt();
            let mu = (0..i * o)
                .map(|_| (2.0 * uniform(&mut rng) - 1.0) * a)
                .collect();
            let var = (0..i * o)
                .map(|_| (-11.0 - uniform(&mut rng)).exp())
                .collect();
            (mu, var)
        })
        .collect();
    let parts: Vec<LayerParts<'_>> = dims
        .iter()
        .zip(&weights)
        .map(|(&(n_in, n_out), (mu, var))| LayerParts {
            n_in,
            n_out,
            mu,
            var: Some(var),
        })
        .collect();
    let params = NeuronParams {
        tau: 0.5,
        v_th: 1.0,
        lambda: 0.2,
        base_sigma: 0.25,
        sigma_floor: 0.01,
    };
    let m = ModelParts {
        params,
        layers: &parts[..2],
        heads: &parts[2..],
    };
    let mut buf = vec![0u8; encoded_len(&m, numeric)];
    encode(&m, numeric, &mut buf).expect("encode");
    buf
}

fn window(density: f32) -> Vec<Vec<u16>> {
    let mut rng = Xoshiro128PlusPlus::seed_from_u64(7);
    (0..STEPS)
        .map(|_| {
            (0..156u16)
                .filter(|_| uniform(&mut rng) < density)
                .collect()
        })
        .collect()
}

fn run<T: Potential>(e: &mut Engine<'_, T, 2, 128, 36>, w: &[Vec<u16>]) -> usize {
    e.reset(3);
    for a in w {
        e.step(a).expect("valid input");
    }
    e.prediction()
}

fn spikes_per_step<T: Potential>(
    e: &mut Engine<'_, T, 2, 128, 36>,
    w: &[Vec<u16>],
) -> (f64, f64, f64) {
    run(e, w);
    let input: usize = w.iter().map(Vec::len).sum();
    let l0 = e.layer(0).map_or(0, |l| l.total_spikes());
    let l1 = e.layer(1).map_or(0, |l| l.total_spikes());
    let s = STEPS as f64;
    (input as f64 / s, f64::from(l0) / s, f64::from(l1) / s)
}

fn bench_path<T: Potential>(c: &mut Criterion, name: &str, model: &Model<'_>) {
    let mut g = c.benchmark_group(format!("step_{name}"));
    g.throughput(Throughput::Elements(STEPS as u64));
    for mode in [Mode::Stochastic, Mode::Deterministic] {
        for density in [0.02f32, 0.10, 0.30] {
            let w = window(density);
            let mut e = Engine::<T, 2, 128, 36>::new(model, 0, mode, 3).expect("capacity");
            let (i, h1, h2) = spikes_per_step(&mut e, &w);
            eprintln!("{name} {mode:?} density {density}: spikes/step input {i:.1}, hidden1 {h1:.1}, hidden2 {h2:.1}");
            let id = BenchmarkId::new(format!("{mode:?}"), format!("{:.0}%", density * 100.0));
            g.bench_with_input(id, &w, |b, w| {
                b.iter(|| black_box(run(&mut e, black_box(w))))
            });
        }
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    let fb = model_bytes(Numeric::F32);
    let qb = model_bytes(Numeric::Fixed);
    let fm = Model::decode(&fb).expect("f32 model");
    let qm = Model::decode(&qb).expect("fixed model");
    eprintln!(
        "state RAM: Engine<f32, 2, 128, 36> = {} B, Engine<I16F16, 2, 128, 36> = {} B; fixed model file {} B, f32 {} B",
        std::mem::size_of::<Engine<'_, f32, 2, 128, 36>>(),
        std::mem::size_of::<Engine<'_, I16F16, 2, 128, 36>>(),
        qb.len(),
        fb.len()
    );
    bench_path::<f32>(c, "f32", &fm);
    bench_path::<I16F16>(c, "fixed", &qm);
}

criterion_group! {
    name = core;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    targets = benches
}
criterion_main!(core);
