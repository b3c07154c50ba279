//! Everything a fixed-point firmware calls: decode, engine, steps, prediction, probabilities, MC voting.
#![no_std]
// `no_mangle` counts as unsafe code under forbid(unsafe_code); nothing else here is unsafe.

use psnn_core::{Engine, Mode, Model, I16F16};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

static MODEL: [u8; 64] = [0; 64];

/// Entry point kept alive by `no_mangle`; its argument and statics are opaque to the optimiser.
#[no_mangle]
pub extern "C" fn psnn_probe(steps: u32) -> i32 {
    let bytes: &'static [u8] = core::hint::black_box(&MODEL);
    let Ok(m) = Model::decode(bytes) else { return -1 };
    let Ok(mut e) = Engine::<I16F16, 2, 128, 36>::new(&m, 0, Mode::Stochastic, 1) else {
        return -2;
    };
    let input: [u16; 3] = core::hint::black_box([1, 5, 9]);
    let words: [u32; 5] = core::hint::black_box([0x22, 0, 0, 0, 0]);
    for _ in 0..steps {
        if e.step(&input).is_err() || e.step_bitset(&words).is_err() {
            return -3;
        }
    }
    let mut p = [I16F16::ZERO; 36];
    e.probabilities(&mut p);
    let window: [&[u16]; 2] = [&input, &input];
    let h = psnn_core::mc::mc_vote(&mut e, &window, 4, 1).map_or(0, |v| v.entropy_bits_q16());
    e.prediction() as i32 + h as i32 + p[0].to_bits()
}
