//! The random stream of the stochastic neurons: xoshiro128++ (Blackman & Vigna), 32-bit operations only,
//! so it is as cheap on a Cortex-M0+ as on a host, and bit-identical everywhere.
//!
//! One generator drives one forward pass of one sample: at each timestep the layers are visited in order
//! (hidden 1, hidden 2, …, head) and each layer draws exactly one [`Rng::next_u32`] per neuron in index order.
//! The trainer uses the same generator, so core and trainer see the same spikes.
//!
//! Seeding: [`SeedableRng::seed_from_u64`] expands the `u64` with SplitMix64 exactly as `rand_xoshiro` does:
//! two SplitMix64 outputs `z₀, z₁` give the state words `[lo(z₀), hi(z₀), lo(z₁), hi(z₁)]` (little-endian
//! byte order of the 16-byte seed). An all-zero seed (the one fixed point of xoshiro) passed to
//! [`SeedableRng::from_seed`] is replaced by `seed_from_u64(0)`, again as `rand_xoshiro` does.

use core::convert::Infallible;
use rand_core::TryRng;
pub use rand_core::{Rng, SeedableRng};

/// xoshiro128++ 1.0: 128-bit state, period 2¹²⁸ − 1, output `rotl(s0 + s3, 7) + s0`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Xoshiro128PlusPlus {
    s: [u32; 4],
}

impl Xoshiro128PlusPlus {
    /// The generator's raw state (for tests and for checkpointing a stream).
    #[must_use]
    pub fn state(&self) -> [u32; 4] {
        self.s
    }

    /// Next 32-bit output (the reference `next()` of `xoshiro128plusplus.c`).
    #[inline]
    pub fn next_word(&mut self) -> u32 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(7).wrapping_add(s[0]);
        let t = s[1] << 9;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(11);
        result
    }
}

/// SplitMix64 step (Steele, Lea & Flood), used only to expand a `u64` seed.
#[must_use]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl TryRng for Xoshiro128PlusPlus {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok(self.next_word())
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        // Low word first, as rand_core's `next_u64_via_u32`.
        let lo = u64::from(self.next_word());
        let hi = u64::from(self.next_word());
        Ok((hi << 32) | lo)
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(4) {
            let w = self.next_word().to_le_bytes();
            for (d, s) in chunk.iter_mut().zip(w) {
                *d = s;
            }
        }
        Ok(())
    }
}

impl SeedableRng for Xoshiro128PlusPlus {
    type Seed = [u8; 16];

    fn from_seed(seed: [u8; 16]) -> Self {
        if seed.iter().all(|&b| b == 0) {
            return Self::seed_from_u64(0);
        }
        let mut s = [0u32; 4];
        for (w, c) in s.iter_mut().zip(seed.chunks_exact(4)) {
            *w = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        }
        Self { s }
    }

    fn seed_from_u64(seed: u64) -> Self {
        let mut st = seed;
        let z0 = splitmix64(&mut st);
        let z1 = splitmix64(&mut st);
        let s = [z0 as u32, (z0 >> 32) as u32, z1 as u32, (z1 >> 32) as u32];
        if s == [0; 4] {
            // Unreachable for SplitMix64 (a bijection never gives two zero outputs in a row from
            // consecutive states), kept so the degenerate state cannot arise by construction.
            return Self { s: [1, 0, 0, 0] };
        }
        Self { s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// rand_xoshiro's `reference` test (rust-random/rngs, rand_xoshiro/src/xoshiro128plusplus.rs),
    /// "produced with the reference implementation http://xoshiro.di.unimi.it/xoshiro128plusplus.c".
    #[test]
    fn reference_vector_seed_1234() {
        let mut rng =
            Xoshiro128PlusPlus::from_seed([1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, 4, 0, 0, 0]);
        let expected = [
            641, 1573767, 3222811527, 3517856514, 836907274, 4247214768, 3867114732, 1355841295,
            495546011, 621204420,
        ];
        for e in expected {
            assert_eq!(rng.next_u32(), e);
        }
    }

    /// State [0, 1, 2, 3]: the sequence several independent ports test against, "sourced from the
    /// C reference implementation" (e.g. the TypeScript `xoshiro128++` suites found with the code search).
    #[test]
    fn reference_vector_seed_0123() {
        let mut rng =
            Xoshiro128PlusPlus::from_seed([0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0]);
        let expected = [
            384, 524546, 1075056769, 2828078338, 1617561924, 3403628308, 1563858755, 3600111265,
            3629013629, 1801479719, 4063654329, 144202860,
        ];
        for e in expected {
            assert_eq!(rng.next_u32(), e);
        }
    }

    /// SplitMix64 known answers for seed 1234567 (Rosetta Code, "Pseudo-random numbers/Splitmix64",
    /// from the reference `splitmix64.c`).
    #[test]
    fn splitmix_reference() {
        let mut st = 1_234_567u64;
        let expected = [
            6457827717110365317u64,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for e in expected {
            assert_eq!(splitmix64(&mut st), e);
        }
    }

    #[test]
    fn seed_from_u64_is_splitmix_expansion() {
        let mut st = 42u64;
        let (z0, z1) = (splitmix64(&mut st), splitmix64(&mut st));
        let rng = Xoshiro128PlusPlus::seed_from_u64(42);
        assert_eq!(
            rng.state(),
            [z0 as u32, (z0 >> 32) as u32, z1 as u32, (z1 >> 32) as u32]
        );
        assert_ne!(
            Xoshiro128PlusPlus::seed_from_u64(1),
            Xoshiro128PlusPlus::seed_from_u64(2)
        );
    }

    #[test]
    fn zero_seed_is_remapped() {
        let mut rng = Xoshiro128PlusPlus::from_seed([0; 16]);
        assert_eq!(rng, Xoshiro128PlusPlus::seed_from_u64(0));
        assert_ne!(rng.next_u32() | rng.next_u32(), 0);
    }

    #[test]
    fn next_u64_and_fill_bytes_follow_next_u32() {
        let mut a = Xoshiro128PlusPlus::seed_from_u64(7);
        let mut b = a.clone();
        let (w0, w1) = (a.next_u32(), a.next_u32());
        assert_eq!(b.next_u64(), (u64::from(w1) << 32) | u64::from(w0));
        let mut c = Xoshiro128PlusPlus::seed_from_u64(7);
        let mut bytes = [0u8; 6];
        c.fill_bytes(&mut bytes);
        assert_eq!(&bytes[..4], &w0.to_le_bytes());
        assert_eq!(&bytes[4..], &w1.to_le_bytes()[..2]);
    }
}
