//! The per-frame loop of a tactile device, run on the host: the committed fixed-point model in a
//! `static` (as it sits in flash), one engine built in place, one `step` per sensor frame, a prediction
//! per window. The frames are the recorded test windows of the firmware assets.
//!
//! `cargo run -p psnn-core --example sensor_loop`

use psnn_core::vectors::Vectors;
use psnn_core::{Engine, Mode, Model, I16F16};

/// The model bytes at a 4-aligned address, as the firmware embeds them.
#[repr(C, align(4))]
struct Aligned<T: ?Sized>(T);

static MODEL: &Aligned<[u8]> = &Aligned(*include_bytes!("../../firmware/assets/model-fixed.psnn"));
static WINDOWS: &[u8] = include_bytes!("../../firmware/assets/samples.bin");

/// 2 trunk layers of ≤ 128 neurons, heads of ≤ 36 classes, integer-only arithmetic.
type Net<'m> = Engine<'m, I16F16, 2, 128, 36>;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut model = Model::empty();
    model.decode_in_place(&MODEL.0)?;
    let mut engine: Net<'_> = Engine::unloaded();
    engine.load(&model, 0, Mode::Stochastic, 0)?;
    println!(
        "model: {} inputs, {} trunk layers, heads of {:?} classes; engine state {} bytes",
        model.n_inputs(),
        model.layers().len(),
        model.heads().iter().map(|h| h.n_out()).collect::<Vec<_>>(),
        core::mem::size_of::<Net<'_>>()
    );
    for (i, window) in Vectors::parse(WINDOWS)?.iter().enumerate() {
        // A window is one touch: its task selects the head; the seed makes the run reproducible.
        engine.select_head(usize::from(window.task), u64::from(window.seed))?;
        let mut frames = 0;
        for active in window.steps() {
            // One sensor frame: the channels that spiked, ascending.
            engine.step_iter(active.iter().map(|&c| usize::from(c)))?;
            frames += 1;
        }
        println!(
            "window {i}: task {}, {frames} frames, predicted class {} (head spike counts {:?})",
            window.task,
            engine.prediction(),
            engine.counts()
        );
    }
    Ok(())
}
