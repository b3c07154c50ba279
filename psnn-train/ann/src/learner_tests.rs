//! Gradient check of the learners' batch loss (CE + LwF distillation through the trunk).
use super::*;

#[test]
fn batch_loss_with_distillation_matches_finite_differences() {
    // CE through the current head plus LwF distillation through two old heads, all through
    // the trunk: checks head indexing and the accumulation of ∂L/∂readout from several heads.
    let shape = TrunkShape {
        n_in: 5,
        n_fc: 4,
        n_hid: 3,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let trunk: Vec<f32> = shape.init(&mut rng).iter().map(|x| 2.0 * x).collect();
    let heads: Vec<Vec<f32>> = [2usize, 3, 4]
        .iter()
        .map(|&c| init_head(3, c, &mut rng).iter().map(|x| 3.0 * x).collect())
        .collect();
    let xs: Vec<SpikeTrain> = (0..3)
        .map(|_| {
            let d: Vec<u8> = (0..6 * 5)
                .map(|_| (rng.random::<f32>() < 0.4) as u8)
                .collect();
            SpikeTrain::from_dense(6, 5, &d)
        })
        .collect();
    let old: Vec<Vec<f32>> = (0..3)
        .map(|_| (0..5).map(|_| rng.random_range(-2.0..2.0)).collect())
        .collect();
    let items: Vec<Item> = (0..3)
        .map(|b| Item {
            x: &xs[b],
            head: 2,
            label: b % 4,
            old: &old[b],
        })
        .collect();
    let lwf = Some((0.7, 2.0, 2));
    let eval = |trunk: &[f32], heads: &[Vec<f32>]| -> f64 {
        let mut c = TrunkCache::default();
        let mut gt = vec![0.0; trunk.len()];
        let mut gh: Vec<Vec<f32>> = heads.iter().map(|h| vec![0.0; h.len()]).collect();
        batch_loss(
            &shape, &mut c, 6, trunk, heads, &items, lwf, true, &mut gt, &mut gh,
        ) as f64
    };
    let mut c = TrunkCache::default();
    let mut gt = vec![0.0; trunk.len()];
    let mut gh: Vec<Vec<f32>> = heads.iter().map(|h| vec![0.0; h.len()]).collect();
    batch_loss(
        &shape, &mut c, 6, &trunk, &heads, &items, lwf, true, &mut gt, &mut gh,
    );
    let e = 2e-3f32;
    // Central differences of an f32 loss (≈ 2) resolve ≈ ulp/2ε ≈ 6e-5: 2 % relative error
    // plus an absolute 3e-4.
    let check = |fd: f64, an: f32, what: &str| {
        let err = (fd - an as f64).abs();
        assert!(
            err < 2e-2 * (fd.abs() + an.abs() as f64) + 3e-4,
            "{what}: fd {fd} vs {an}"
        );
    };
    for k in 0..heads.len() {
        for i in 0..heads[k].len() {
            let (mut p, mut m) = (heads.clone(), heads.clone());
            p[k][i] += e;
            m[k][i] -= e;
            check(
                (eval(&trunk, &p) - eval(&trunk, &m)) / (2.0 * e as f64),
                gh[k][i],
                &format!("head {k}[{i}]"),
            );
        }
    }
    for i in (0..trunk.len()).step_by(3) {
        let (mut p, mut m) = (trunk.clone(), trunk.clone());
        p[i] += e;
        m[i] -= e;
        check(
            (eval(&p, &heads) - eval(&m, &heads)) / (2.0 * e as f64),
            gt[i],
            &format!("trunk[{i}]"),
        );
    }
    // The distilled heads got gradient, the untouched CE-only path did not zero them.
    assert!(gh[0].iter().any(|&g| g != 0.0) && gh[1].iter().any(|&g| g != 0.0));
}
