//! PSNN trainer cost per training sample: the stochastic forward pass (with its BPTT tape) alone,
//! the deterministic one, and the stochastic one followed by the backward pass, of one 150-step
//! recording through the paper's 156→128→128→20 PSNN-VCL network (fresh weights and variances; μ
//! gradients only, as the shipped PSNN-VCL trains),
//! on the built-in synthetic benchmark's Container task. Criterion's throughput is samples/s. The
//! spikes per sample of every layer are printed first: the forward pass is event-driven (its row sums
//! follow the spike count); the backward pass is dominated by two dense products per layer
//! (`∂L/∂I·μᵀ` and `∂L/∂S·σ²ᵀ`, 5.7 M multiply-adds per sample).
//!
//! Run: `cargo bench -p psnn-tests --bench trainer`
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use psnn_data::synthetic::{generate, SyntheticConfig};
use psnn_spiking::backward::{add_sample_gradient, Backward, LayerGrad};
use psnn_spiking::forward::{run, Forward};
use psnn_spiking::{sample_rng, Network, PsnnConfig};
use std::hint::black_box;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let bench = generate(&SyntheticConfig::default());
    let cfg = PsnnConfig::default();
    let mut net = Network::new(
        cfg.neuron(),
        156,
        &cfg.hidden,
        cfg.init_gain,
        Some(cfg.init_logvar),
        1,
    );
    net.add_head(20, cfg.init_gain, Some(cfg.init_logvar), 1);
    // Every tenth training recording: all 20 classes, 64 samples.
    let samples: Vec<_> = bench.tasks[0].train.iter().step_by(10).take(64).collect();
    let mut fwd = Forward::default();
    let mut spikes = vec![0usize; net.trunk.len() + 1];
    let mut input = 0usize;
    for (k, s) in samples.iter().enumerate() {
        run(
            &net,
            0,
            &s.spikes,
            Some(&mut sample_rng(k as u64)),
            &mut fwd,
        );
        for (n, tape) in spikes.iter_mut().zip(&fwd.tapes) {
            *n += (0..tape.n).map(|i| tape.count(i) as usize).sum::<usize>();
        }
        input += (0..s.spikes.n_steps())
            .map(|t| s.spikes.active(t).len())
            .sum::<usize>();
    }
    let per = |x: usize| x as f64 / samples.len() as f64;
    eprintln!(
        "spikes per sample: input {:.0}, hidden1 {:.0}, hidden2 {:.0}, head {:.0} (150 steps)",
        per(input),
        per(spikes[0]),
        per(spikes[1]),
        per(spikes[2])
    );

    let mut g = c.benchmark_group("psnn_vcl_sample");
    g.throughput(Throughput::Elements(samples.len() as u64));
    g.bench_function("forward", |b| {
        b.iter(|| {
            for (k, s) in samples.iter().enumerate() {
                let mut rng = sample_rng(k as u64);
                run(&net, 0, black_box(&s.spikes), Some(&mut rng), &mut fwd);
            }
        })
    });
    // The deterministic rule (`u ≥ V_th`): no draws, and fewer spikes. Against `forward` it shows
    // what the random stream and the extra spikes' row sums cost.
    g.bench_function("forward_deterministic", |b| {
        b.iter(|| {
            for s in &samples {
                run(&net, 0, black_box(&s.spikes), None, &mut fwd);
            }
        })
    });
    // As the trainer runs it: each sample's backward pass right after its forward pass, on the same
    // tape (kept in cache). The backward pass's cost is this one's minus `forward`.
    let mut bwd = Backward::default();
    // The shipped PSNN-VCL holds its variances during a task: no σ² weight gradient is kept (BPTT
    // still runs the σ path, which the means' input gradients need).
    let no_var = |l| LayerGrad {
        var: None,
        ..LayerGrad::zeros_like(l)
    };
    let mut trunk: Vec<LayerGrad> = net.trunk.iter().map(no_var).collect();
    let mut head = no_var(&net.heads[0]);
    g.bench_function("forward_backward", |b| {
        b.iter(|| {
            for (k, s) in samples.iter().enumerate() {
                let mut rng = sample_rng(k as u64);
                run(&net, 0, black_box(&s.spikes), Some(&mut rng), &mut fwd);
                black_box(add_sample_gradient(
                    &net,
                    0,
                    s.label as usize,
                    &s.spikes,
                    &fwd,
                    &cfg,
                    &mut trunk,
                    &mut head,
                    &mut bwd,
                ));
            }
        })
    });
    g.finish();
}

criterion_group! {
    name = trainer;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4))
        .sample_size(20);
    targets = benches
}
criterion_main!(trainer);
