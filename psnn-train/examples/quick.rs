//! Development probe: train one PSNN method on the synthetic benchmark, print per-task timing and
//! the accuracy matrix on a validation carve-out. `cargo run --release --example quick -- METHOD EPOCHS [key=value...]`
use psnn_data::synthetic::{generate, SyntheticConfig};
use psnn_train::learner::ContinualLearner;
use psnn_train::psnn::{PsnnConfig, PsnnJoint, PsnnNaive, PsnnVcl};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = args.get(1).map(String::as_str).unwrap_or("psnn-naive");
    let epochs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let mut cfg = PsnnConfig {
        epochs,
        ..PsnnConfig::default()
    };
    let mut data_seed = 0u64;
    let mut difficulty = 1.0f32;
    let mut tasks_n = 3usize;
    let mut only: Option<usize> = None;
    for kv in &args[3.min(args.len())..] {
        let (k, v) = kv.split_once('=').expect("key=value");
        let f: f32 = v.parse().unwrap();
        match k {
            "lr" => cfg.adam.lr = f,
            "data" => data_seed = f as u64,
            "diff" => difficulty = f,
            "tasks" => tasks_n = f as usize,
            "only" => only = Some(f as usize),
            // Short aliases of the tuning grid's names.
            _ => {
                let name = match k {
                    "vth" => "v_th",
                    "sigma" => "base_sigma",
                    "lv" => "init_logvar",
                    "prior" => "prior_var",
                    "kl" => "kl_scale",
                    "lvlr" => "logvar_lr_scale",
                    "gain" => "init_gain",
                    other => other,
                };
                cfg.set(name, f).unwrap_or_else(|e| panic!("{e}"));
            }
        }
    }
    let t0 = Instant::now();
    let bench = generate(&SyntheticConfig {
        seed: data_seed,
        difficulty,
        ..Default::default()
    });
    let mut val = bench.split_validation(0.2, 1);
    if let Some(k) = only {
        val.tasks = vec![val.tasks[k].clone()];
        tasks_n = 1;
    }
    let tasks = &val.tasks[..tasks_n];
    eprintln!("data {:.1}s", t0.elapsed().as_secs_f32());
    let mut l: Box<dyn ContinualLearner> = match method {
        "psnn-naive" => Box::new(PsnnNaive::new(cfg.clone(), 1)),
        "psnn-jt" => Box::new(PsnnJoint::new(cfg.clone(), 1)),
        _ => Box::new(PsnnVcl::new(cfg.clone(), 1)),
    };
    let acc = |l: &dyn ContinualLearner, k: usize| {
        let p = l.predict(k, &tasks[k].test);
        p.iter()
            .zip(&tasks[k].test)
            .filter(|(a, s)| **a == s.label)
            .count() as f32
            / p.len() as f32
    };
    let mut pr = |p: &psnn_train::learner::Progress| {
        if p.epoch.is_multiple_of(5) || p.epoch == p.epochs {
            eprintln!(
                "  task {} epoch {}/{} loss {:.4}",
                p.task, p.epoch, p.epochs, p.loss
            )
        }
    };
    if l.is_joint() {
        let t = Instant::now();
        l.learn_joint(tasks, &mut pr);
        eprintln!("joint {:.2}s", t.elapsed().as_secs_f32());
        let r: Vec<f32> = (0..tasks.len()).map(|k| acc(&*l, k)).collect();
        println!(
            "JT accs {:?} mean {:.3}",
            r,
            r.iter().sum::<f32>() / r.len() as f32
        );
        return;
    }
    let mut rows = Vec::new();
    for (k, t) in tasks.iter().enumerate() {
        let s = Instant::now();
        l.learn_task(k, t, &mut pr);
        let dt = s.elapsed().as_secs_f32();
        let row: Vec<f32> = (0..=k).map(|j| acc(&*l, j)).collect();
        eprintln!(
            "task {k} {:.2}s ({:.3} s/epoch) R row {:?}",
            dt,
            dt / epochs as f32,
            row
        );
        rows.push(row);
    }
    if let Some(net) = l.psnn_network() {
        let mut fwd = psnn_train::psnn::forward::Forward::default();
        let mut rng = psnn_train::psnn::sample_rng(3);
        let mut rates = vec![0.0f64; net.trunk.len() + 1];
        let mut input_rate = 0.0;
        let ns = 40.min(tasks[0].test.len());
        for s in &tasks[0].test[..ns] {
            psnn_train::psnn::forward::run(net, 0, &s.spikes, Some(&mut rng), &mut fwd);
            input_rate += s.spikes.density() / ns as f64;
            for (r, t) in rates.iter_mut().zip(&fwd.tapes) {
                *r += t.o.iter().map(|&x| x as f64).sum::<f64>() / t.o.len() as f64 / ns as f64;
            }
        }
        eprintln!("input density {input_rate:.3}, layer firing rates {rates:?}");
    }
    let n = tasks.len();
    let accm = rows[n - 1].iter().sum::<f32>() / n as f32;
    let bwt = (0..n).map(|j| rows[n - 1][j] - rows[j][j]).sum::<f32>() / n as f32;
    println!(
        "{method} ACC {accm:.3} BWT {bwt:.3} total {:.1}s rows {rows:?}",
        t0.elapsed().as_secs_f32()
    );
}
