//! Turning a trial's event-rate field into a binary spike train.
//!
//! Each (taxel, polarity) entry of a bin is 1 when the simulated sensor produced at least one event in
//! it (the released VT-SNN binning). Events are Poisson with rate
//! `gain_taxel · Σ_k map_k(taxel) · envelope_k,polarity(t − delay_k(taxel))`, plus background noise.

use rand::rngs::Xoshiro256PlusPlus;
use rand::RngExt;

use crate::data::{SpikeTrain, N_CHANNELS, N_TAXELS};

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
    let mut steps: Vec<Vec<u16>> = Vec::with_capacity(n_steps);
    let bg = background.clamp(0.0, 1.0);
    for t in 0..n_steps {
        let mut active = Vec::new();
        for taxel in 0..N_TAXELS {
            for pol in 0..2 {
                let mut rate = 0.0f32;
                for c in components {
                    let m = c.map[taxel];
                    if m <= 0.0 {
                        continue;
                    }
                    let d = c.delay.map_or(0, |d| d[taxel] as usize);
                    if t >= d {
                        rate += m * c.envelope[pol][t - d];
                    }
                }
                let p_event = if rate > 0.0 {
                    1.0 - (-(rate * gain[taxel])).exp()
                } else {
                    0.0
                };
                let p = 1.0 - (1.0 - p_event) * (1.0 - bg);
                if rng.random::<f32>() < p {
                    active.push((taxel * 2 + pol) as u16);
                }
            }
        }
        steps.push(active);
    }
    SpikeTrain::from_steps(N_CHANNELS, &steps)
}
