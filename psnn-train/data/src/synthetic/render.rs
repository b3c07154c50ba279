//! Turning a trial's event-rate field into a binary spike train.
//!
//! Each (taxel, polarity) entry of a bin is 1 when the simulated sensor produced at least one event in
//! it (the released VT-SNN binning). Events are Poisson with rate
//! `gain_taxel · Σ_k map_k(taxel) · envelope_k,polarity(t − delay_k(taxel))`, plus background noise.

use rand::rngs::Xoshiro256PlusPlus;
use rand::RngExt;

use crate::{SpikeTrain, N_CHANNELS, N_TAXELS};

/// One physical source of events: a spatial map over the taxels and a temporal envelope per polarity.
pub struct Component {
    /// Weight of the source on each taxel (contact pressure, shear, ...), ≥ 0.
    pub map: [f32; N_TAXELS],
    /// Event rate per bin for channel polarity 0 and 1, indexed by timestep.
    pub envelope: [Vec<f32>; 2],
    /// Per-taxel delay in bins (a sweeping front); `None` = all taxels in sync.
    pub delay: Option<[u16; N_TAXELS]>,
}

/// Draw the spike train of one trial.
pub fn render(
    rng: &mut Xoshiro256PlusPlus,
    n_steps: usize,
    gain: &[f32; N_TAXELS],
    components: &[Component],
    background: f32,
) -> SpikeTrain {
    let bg = background.clamp(0.0, 1.0);
    // Per component, the taxels it touches with their weight (map × taxel gain) and delay.
    let touched: Vec<Vec<(usize, f32, usize)>> = components
        .iter()
        .map(|c| {
            (0..N_TAXELS)
                .filter(|&i| c.map[i] > 0.0)
                .map(|i| (i, c.map[i] * gain[i], c.delay.map_or(0, |d| d[i] as usize)))
                .collect()
        })
        .collect();
    let mut steps: Vec<Vec<u16>> = Vec::with_capacity(n_steps);
    let mut rate = [0.0f32; N_CHANNELS];
    for t in 0..n_steps {
        rate.fill(0.0);
        for (c, taxels) in components.iter().zip(&touched) {
            for &(i, w, d) in taxels {
                if t >= d {
                    rate[2 * i] += w * c.envelope[0][t - d];
                    rate[2 * i + 1] += w * c.envelope[1][t - d];
                }
            }
        }
        let mut active = Vec::new();
        for (ch, &r) in rate.iter().enumerate() {
            let p_event = if r > 0.0 { 1.0 - (-r).exp() } else { 0.0 };
            let p = p_event + bg - p_event * bg;
            if rng.random::<f32>() < p {
                active.push(ch as u16);
            }
        }
        steps.push(active);
    }
    SpikeTrain::from_steps(N_CHANNELS, &steps)
}
