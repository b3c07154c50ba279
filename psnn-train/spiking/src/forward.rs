//! The forward pass of one sample through trunk and one head, recording what BPTT needs.
//!
//! Op order and random stream follow the CORE CONTRACT exactly (so the device engine reproduces the
//! trainer bit for bit): time-major; at each step the layers are visited input first, then the head;
//! per layer, `I` (and `Σσ²`) are accumulated over the active inputs in ascending order (row-wise,
//! which is the same sequence of additions per neuron), then per neuron in index order
//! `escape_sigma → membrane → firing_probability → bernoulli_spike(next_u32)`.

use psnn_core::lif;

use super::config::NeuronParams;
use super::draws::Ahead;
use super::network::{Layer, Network};
use super::rows::add_rows;
use super::SampleRng;
use psnn_data::SpikeTrain;

/// Anything that lists the active inputs of a layer per timestep.
pub trait ActiveSource {
    /// Active channels at step `t`, ascending.
    fn active_at(&self, t: usize) -> &[u16];
}

impl ActiveSource for SpikeTrain {
    fn active_at(&self, t: usize) -> &[u16] {
        self.active(t)
    }
}

/// Per-timestep record of one layer: membrane, firing probability, escape noise, spikes.
#[derive(Clone, Debug, Default)]
pub struct LayerTape {
    /// Neurons.
    pub n: usize,
    /// Timesteps recorded.
    pub steps: usize,
    /// `u[t * n + i]`.
    pub u: Vec<f32>,
    /// `ρ[t * n + i]`.
    pub rho: Vec<f32>,
    /// `σ[t * n + i]`.
    pub sigma: Vec<f32>,
    /// Spikes `o[t * n + i]` ∈ {0, 1}.
    pub o: Vec<u8>,
    offsets: Vec<u32>,
    idx: Vec<u16>,
}

impl LayerTape {
    fn reset(&mut self, n: usize, steps: usize) {
        self.n = n;
        self.steps = 0;
        // Every entry of the first `steps` steps is written by `step` before it is read: resize only
        // (stale values beyond `self.steps` are never read), no need to zero.
        for v in [&mut self.u, &mut self.rho, &mut self.sigma] {
            v.resize(n * steps, 0.0);
        }
        self.o.resize(n * steps, 0);
        self.offsets.clear();
        self.offsets.push(0);
        self.idx.clear();
    }

    /// Spike count of neuron `i` over the recorded window.
    pub fn count(&self, i: usize) -> u32 {
        (0..self.steps).map(|t| self.o[t * self.n + i] as u32).sum()
    }
}

impl ActiveSource for LayerTape {
    fn active_at(&self, t: usize) -> &[u16] {
        &self.idx[self.offsets[t] as usize..self.offsets[t + 1] as usize]
    }
}

/// Reusable buffers of a forward pass (one per worker thread).
#[derive(Clone, Debug, Default)]
pub struct Forward {
    /// Tapes of the trunk layers then the head.
    pub tapes: Vec<LayerTape>,
    scratch: StepScratch,
    /// The random words of the next steps, drawn before they run (one per neuron and step, in the
    /// contract's order).
    words: Vec<u32>,
    ahead: Ahead,
}

/// Steps whose random words are drawn at once.
const AHEAD_STEPS: usize = 16;

/// Per-step buffers of [`step`]: the summed input currents and variances.
#[derive(Clone, Debug, Default)]
struct StepScratch {
    acc: Vec<f32>,
    vacc: Vec<f32>,
}

impl Forward {
    /// Spike counts of the head after [`run`].
    pub fn head_counts(&self) -> Vec<u32> {
        let h = self.tapes.last().expect("run first");
        (0..h.n).map(|i| h.count(i)).collect()
    }
}

/// Accumulate `rows[j]` for the active `j` into `acc` (length `n`), ascending `j`, starting from 0.
#[inline(always)]
fn accumulate(acc: &mut [f32], rows: &[f32], active: &[u16]) {
    let n = acc.len();
    acc.fill(0.0);
    add_rows(acc, rows, active.iter().map(|&j| j as usize * n));
}

/// Append the indices of the spikes in `o` (0/1 per neuron) to `list`, ascending. Spikes are sparse
/// (a few per cent): eight neurons are tested at once as one word, and only a non-zero word is
/// taken apart.
#[inline(always)]
fn push_spikes(o: &[u8], list: &mut Vec<u16>) {
    let mut chunks = o.chunks_exact(8);
    let mut base = 0usize;
    for c in &mut chunks {
        let mut w = u64::from_le_bytes(c.try_into().expect("8 bytes"));
        while w != 0 {
            let b = w.trailing_zeros() as usize / 8;
            list.push((base + b) as u16);
            w &= w - 1;
        }
        base += 8;
    }
    for (i, &s) in chunks.remainder().iter().enumerate() {
        if s != 0 {
            list.push((base + i) as u16);
        }
    }
}

/// One timestep of one layer: `words` are its neurons' random words, in neuron order; `None` is the
/// deterministic rule `u ≥ V_th`.
#[inline(always)]
fn step(
    layer: &Layer,
    p: &NeuronParams,
    input: &[u16],
    tape: &mut LayerTape,
    scratch: &mut StepScratch,
    words: Option<&[u32]>,
) {
    let StepScratch { acc, vacc } = scratch;
    let n = layer.n_out;
    acc.resize(n, 0.0);
    accumulate(acc, &layer.mu, input);
    let has_var = if let Some(var) = &layer.var {
        vacc.resize(n, 0.0);
        accumulate(vacc, var, input);
        true
    } else {
        false
    };
    // Without weight variances σ is the same for every neuron: the same call, hoisted.
    let const_sigma = lif::escape_sigma(p.base_sigma, 0.0, p.sigma_floor);
    let t = tape.steps;
    let (u_hist, u_cur) = tape.u.split_at_mut(t * n);
    let (o_hist, o_cur) = tape.o.split_at_mut(t * n);
    let u_cur = &mut u_cur[..n];
    let o_cur = &mut o_cur[..n];
    let rho_cur = &mut tape.rho[t * n..t * n + n];
    let sigma_cur = &mut tape.sigma[t * n..t * n + n];
    let (u_prev, o_prev): (&[f32], &[u8]) = if t == 0 {
        (&[], &[])
    } else {
        (&u_hist[(t - 1) * n..], &o_hist[(t - 1) * n..])
    };
    // Each neuron's ops run in the contract's order (σ → u → ρ → spike), but in separate passes over
    // the neurons: the neurons are independent, so the values are the same, and the passes vectorise
    // (`lif::escape_sigmas` / `lif::firing_probabilities`, bit-identical to the scalar kernels).
    if has_var {
        lif::escape_sigmas(p.base_sigma, &vacc[..n], p.sigma_floor, sigma_cur);
    } else {
        sigma_cur.fill(const_sigma);
    }
    let acc = &acc[..n];
    if t == 0 {
        for (u, &a) in u_cur.iter_mut().zip(acc) {
            *u = lif::membrane(0.0, false, p.tau, a);
        }
    } else {
        // τ in a local and slices of one length: with `p.tau` read through the reference inside
        // the loop, the compiler kept a scalar, branching loop; this form vectorises (the reset is
        // a lane select).
        let tau = p.tau;
        let (u_prev, o_prev) = (&u_prev[..n], &o_prev[..n]);
        for i in 0..n {
            u_cur[i] = lif::membrane(u_prev[i], o_prev[i] != 0, tau, acc[i]);
        }
    }
    lif::firing_probabilities(u_cur, p.v_th, sigma_cur, rho_cur);
    match words {
        Some(words) => {
            for ((o, &rho), &d) in o_cur.iter_mut().zip(&*rho_cur).zip(&words[..n]) {
                *o = lif::bernoulli_spike(rho, d) as u8;
            }
        }
        None => {
            for (o, &u) in o_cur.iter_mut().zip(&*u_cur) {
                *o = lif::deterministic_spike(u, p.v_th) as u8;
            }
        }
    }
    push_spikes(o_cur, &mut tape.idx);
    tape.offsets.push(tape.idx.len() as u32);
    tape.steps += 1;
}

/// Run `spikes` through the trunk and head `head`; tapes land in `fwd.tapes` (trunk layers, then the
/// head). `rng = None` runs the deterministic rule.
///
/// The whole pass is compiled for the widest vector unit the CPU has (`pulp` dispatch: AVX-512 or
/// AVX2 on x86-64, baseline otherwise): the per-neuron passes and the row accumulations vectorise at
/// that width. Every lane does the same IEEE operations in the same order as the scalar code, so the
/// tapes are bit-identical on every CPU (tested against the baseline build of the same pass).
pub fn run(
    net: &Network,
    head: usize,
    spikes: &SpikeTrain,
    rng: Option<&mut SampleRng>,
    fwd: &mut Forward,
) {
    pulp::Arch::new().dispatch(Pass {
        net,
        head,
        spikes,
        rng,
        fwd,
    });
}

/// The arguments of [`run`], as the operation `pulp` compiles for each instruction set.
struct Pass<'a> {
    net: &'a Network,
    head: usize,
    spikes: &'a SpikeTrain,
    rng: Option<&'a mut SampleRng>,
    fwd: &'a mut Forward,
}

impl pulp::WithSimd for Pass<'_> {
    type Output = ();

    // Inlined (with everything it calls) into pulp's target-feature function: that is what makes
    // the loops vectorise at the wider width.
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        run_with(self.net, self.head, self.spikes, self.rng, self.fwd);
    }
}

/// The pass itself, compiled for the instruction set of its caller: [`run`] dispatches it, and the
/// tests call it directly as the baseline build.
#[inline(always)]
pub(crate) fn run_with(
    net: &Network,
    head: usize,
    spikes: &SpikeTrain,
    mut rng: Option<&mut SampleRng>,
    fwd: &mut Forward,
) {
    let steps = spikes.n_steps();
    let n_layers = net.trunk.len() + 1;
    fwd.tapes.resize_with(n_layers, LayerTape::default);
    let layer = |k: usize| -> &Layer {
        if k < net.trunk.len() {
            &net.trunk[k]
        } else {
            &net.heads[head]
        }
    };
    for k in 0..n_layers {
        fwd.tapes[k].reset(layer(k).n_out, steps);
    }
    let Forward {
        tapes,
        scratch,
        words,
        ahead,
    } = fwd;
    // Every neuron of every layer draws one word per step, so the words of the next steps are known
    // before they run: they are drawn ahead for `AHEAD_STEPS` steps at a time (a buffer that stays
    // in cache next to the tapes).
    let width: usize = (0..n_layers).map(|k| layer(k).n_out).sum();
    for t in 0..steps {
        let at = (t % AHEAD_STEPS) * width;
        if let Some(r) = rng.as_deref_mut() {
            if at == 0 {
                let n = AHEAD_STEPS.min(steps - t) * width;
                words.resize(n, 0);
                ahead.fill(r, &mut words[..n]);
            }
        }
        let stochastic = rng.is_some();
        let mut next = at;
        let mut take = |n: usize| {
            let w = stochastic.then(|| &words[next..next + n]);
            next += n;
            w
        };
        step(
            layer(0),
            &net.neuron,
            spikes.active(t),
            &mut tapes[0],
            scratch,
            take(layer(0).n_out),
        );
        for k in 1..n_layers {
            let (lower, upper) = tapes.split_at_mut(k);
            let input = lower[k - 1].active_at(t);
            step(
                layer(k),
                &net.neuron,
                input,
                &mut upper[0],
                scratch,
                take(layer(k).n_out),
            );
        }
    }
}

/// Head spike counts of one sample (no tape kept beyond `fwd`).
pub fn counts(
    net: &Network,
    head: usize,
    spikes: &SpikeTrain,
    rng: Option<&mut SampleRng>,
    fwd: &mut Forward,
) -> Vec<u32> {
    run(net, head, spikes, rng, fwd);
    fwd.head_counts()
}

/// Argmax with ties to the lowest index.
pub fn argmax(counts: &[u32]) -> u16 {
    psnn_cl::learner::argmax(counts)
}

#[cfg(test)]
mod tests {
    use super::push_spikes;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn spike_lists_name_exactly_the_spiking_neurons_in_order() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        // Lengths around the 8-neuron words (the heads are 2, 20 and 36 wide), and densities from
        // silent to every neuron firing.
        for n in [0usize, 1, 2, 7, 8, 9, 20, 36, 128, 131] {
            for density in [0.0f64, 0.03, 0.3, 1.0] {
                let o: Vec<u8> = (0..n).map(|_| rng.random_bool(density) as u8).collect();
                let want: Vec<u16> = (0..n as u16).filter(|&i| o[i as usize] == 1).collect();
                let mut list = vec![7u16];
                push_spikes(&o, &mut list);
                assert_eq!(list[0], 7, "appends, keeps what was there");
                assert_eq!(&list[1..], &want[..], "n {n}, density {density}");
            }
        }
    }
}
