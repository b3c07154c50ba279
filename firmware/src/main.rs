#![no_std]
#![no_main]

use cortex_m_rt::entry;
use semihosting::{println, process};

#[inline(never)]
#[no_mangle]
pub extern "C" fn psnn_mark_begin(x: u32) -> u32 {
    core::hint::black_box(x.wrapping_add(0x5a))
}
#[inline(never)]
#[no_mangle]
pub extern "C" fn psnn_mark_end(x: u32) -> u32 {
    core::hint::black_box(x ^ 0xa5a5)
}

#[entry]
fn main() -> ! {
    let mut u = 0.0f32;
    psnn_mark_begin(1);
    for i in 0..100 {
        u = psnn_core::lif::membrane(u, false, 0.5, i as f32);
    }
    psnn_mark_end(2);
    println!("u = {}", u);
    process::exit(0)
}
