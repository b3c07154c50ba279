//! A forward pass's random words drawn ahead, eight generators at once.
//!
//! A stochastic forward pass draws exactly one word per neuron and step from the sample's
//! xoshiro128++ stream, so the number N of words a sample takes is known before it starts. One
//! generator stepped N times is a serial chain of integer operations. xoshiro128++'s state
//! transition is linear over GF(2): the state after k steps is `Aᵏ·s`. Eight copies started at
//! `s, Aᴸ·s, …, A⁷ᴸ·s` (L = ⌊N/8⌋) and stepped in lockstep, one 8-lane vector per state word,
//! produce the stream's words `0..8L` in eight contiguous pieces; the last few words come from the
//! eighth copy, and the generator is left where N serial draws leave it. The words are exactly
//! the serial stream's (tested), so the spikes, the tapes and the trained models are unchanged.
//! The lanes run in AVX2; a CPU without it draws the words serially.

use psnn_core::rng::{Rng, SeedableRng};

use super::SampleRng;

/// Generators stepped in lockstep.
const LANES: usize = 8;

/// A state of the generator as one 128-bit vector over GF(2): word `w` is bits `32w..32w + 32`.
fn pack(s: [u32; 4]) -> u128 {
    s.iter()
        .enumerate()
        .fold(0u128, |v, (w, &x)| v | (u128::from(x) << (32 * w)))
}

fn unpack(v: u128) -> [u32; 4] {
    core::array::from_fn(|w| (v >> (32 * w)) as u32)
}

/// The state transition of xoshiro128++: psnn-core's own step, its output discarded (`s` is never all
/// zero here: the transition is applied to unit vectors only).
fn transition(s: [u32; 4]) -> [u32; 4] {
    let mut g = from_state(s);
    g.next_word();
    g.state()
}

/// A linear map of the 128-bit state, by the images of the 128 unit vectors.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Linear {
    cols: Vec<u128>,
}

impl Linear {
    fn one_step() -> Self {
        Self {
            cols: (0..128)
                .map(|i| pack(transition(unpack(1u128 << i))))
                .collect(),
        }
    }

    fn identity() -> Self {
        Self {
            cols: (0..128).map(|i| 1u128 << i).collect(),
        }
    }

    fn apply(&self, v: u128) -> u128 {
        let mut out = 0u128;
        let mut rest = v;
        while rest != 0 {
            let i = rest.trailing_zeros() as usize;
            out ^= self.cols[i];
            rest &= rest - 1;
        }
        out
    }

    /// `self ∘ other`.
    fn after(&self, other: &Linear) -> Linear {
        Linear {
            cols: other.cols.iter().map(|&c| self.apply(c)).collect(),
        }
    }

    /// `A^k` for the one-step map `A`, by squaring.
    fn steps(k: usize) -> Linear {
        let mut result = Linear::identity();
        let mut base = Linear::one_step();
        let mut k = k;
        while k != 0 {
            if k & 1 == 1 {
                result = result.after(&base);
            }
            base = base.after(&base);
            k >>= 1;
        }
        result
    }
}

/// Jumps a worker keeps: one per piece length, which depends only on the sample's shape (steps and
/// head), so a worker computes one per head it meets.
const KEPT_JUMPS: usize = 8;

/// Reusable state of [`Ahead::fill`]: the jumps `Aᴸ` of the piece lengths met last.
#[derive(Clone, Debug, Default)]
pub(crate) struct Ahead {
    jumps: Vec<(usize, Linear)>,
}

impl Ahead {
    /// Write the next `out.len()` words of `rng`'s stream to `out`, in stream order, and advance
    /// `rng` past them: the same words and final state as `out.len()` calls of `next_u32`.
    #[inline(always)]
    pub(crate) fn fill(&mut self, rng: &mut SampleRng, out: &mut [u32]) {
        let n = out.len();
        let l = n / LANES;
        // Short streams (tests, tiny layers) are drawn serially: the jump would cost more. So are all
        // streams on a CPU without 8-lane integer vectors (not x86-64 with AVX2).
        let simd = match lockstep_unit() {
            Some(simd) if l >= 64 => simd,
            _ => {
                for w in out.iter_mut() {
                    *w = rng.next_u32();
                }
                return;
            }
        };
        let at = match self.jumps.iter().position(|(len, _)| *len == l) {
            Some(at) => at,
            None => {
                if self.jumps.len() == KEPT_JUMPS {
                    self.jumps.remove(0);
                }
                self.jumps.push((l, Linear::steps(l)));
                self.jumps.len() - 1
            }
        };
        let jump = &self.jumps[at].1;
        let mut starts = [0u128; LANES];
        starts[0] = pack(rng.state());
        for k in 1..LANES {
            starts[k] = jump.apply(starts[k - 1]);
        }
        // Lane-major state words: `s[w][k]` is word w of lane k.
        let mut s: [[u32; LANES]; 4] =
            core::array::from_fn(|w| core::array::from_fn(|k| unpack(starts[k])[w]));
        let (pieces, tail) = out.split_at_mut(LANES * l);
        let mut chunks = pieces.chunks_exact_mut(l);
        let mut lanes: [&mut [u32]; LANES] =
            core::array::from_fn(|_| chunks.next().expect("eight pieces"));
        lockstep(simd, &mut s, &mut lanes, l);
        // The eighth lane now holds the state after 8L words: the rest of the stream from there.
        let last: [u32; 4] = core::array::from_fn(|w| s[w][LANES - 1]);
        let mut tail_rng = from_state(last);
        for w in tail.iter_mut() {
            *w = tail_rng.next_u32();
        }
        *rng = tail_rng;
    }
}

/// The vector unit that steps the eight lanes: AVX2 (pulp's `V3`) where the CPU has it.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
type Unit = pulp::x86::V3;

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
fn lockstep_unit() -> Option<Unit> {
    pulp::x86::V3::try_new()
}

/// The eight lanes stepped `l` times, lane k's words written to `lanes[k]`.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
fn lockstep(simd: Unit, s: &mut [[u32; LANES]; 4], lanes: &mut [&mut [u32]; LANES], l: usize) {
    pulp::Simd::vectorize(simd, LockstepV3 { simd, s, lanes, l });
}

/// No 8-lane unit elsewhere: [`Ahead::fill`] draws serially.
#[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
#[derive(Clone, Copy)]
enum Unit {}

#[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
fn lockstep_unit() -> Option<Unit> {
    None
}

#[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
fn lockstep(simd: Unit, _: &mut [[u32; LANES]; 4], _: &mut [&mut [u32]; LANES], _: usize) {
    match simd {}
}

/// The eight lanes stepped `l` times with AVX2 (one 8-lane vector per state word), lane k's words
/// written to `lanes[k]`.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
struct LockstepV3<'a, 'b> {
    simd: pulp::x86::V3,
    s: &'a mut [[u32; LANES]; 4],
    lanes: &'a mut [&'b mut [u32]; LANES],
    l: usize,
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
impl pulp::WithSimd for LockstepV3<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let LockstepV3 { simd, s, lanes, l } = self;
        use pulp::bytemuck::cast;
        use pulp::u32x8;
        let [mut s0, mut s1, mut s2, mut s3]: [u32x8; 4] = s.map(cast);
        let rotl7 =
            |x: u32x8| simd.or_u32x8(simd.shl_const_u32x8::<7>(x), simd.shr_const_u32x8::<25>(x));
        let rotl11 =
            |x: u32x8| simd.or_u32x8(simd.shl_const_u32x8::<11>(x), simd.shr_const_u32x8::<21>(x));
        for j in 0..l {
            let r = simd.wrapping_add_u32x8(rotl7(simd.wrapping_add_u32x8(s0, s3)), s0);
            let t = simd.shl_const_u32x8::<9>(s1);
            s2 = simd.xor_u32x8(s2, s0);
            s3 = simd.xor_u32x8(s3, s1);
            s1 = simd.xor_u32x8(s1, s2);
            s0 = simd.xor_u32x8(s0, s3);
            s2 = simd.xor_u32x8(s2, t);
            s3 = rotl11(s3);
            let r: [u32; LANES] = cast(r);
            for (lane, &x) in lanes.iter_mut().zip(&r) {
                lane[j] = x;
            }
        }
        *s = [s0, s1, s2, s3].map(cast);
    }
}

/// The generator in state `s` (never all zero: it was reached from a non-zero state by an
/// invertible map).
fn from_state(s: [u32; 4]) -> SampleRng {
    let mut seed = [0u8; 16];
    for (c, w) in seed.chunks_exact_mut(4).zip(s) {
        c.copy_from_slice(&w.to_le_bytes());
    }
    SampleRng::from_seed(seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_state_round_trips_through_the_generator() {
        let rng = crate::sample_rng(11);
        assert_eq!(from_state(rng.state()).state(), rng.state());
    }

    #[test]
    fn jumps_equal_stepping() {
        let rng = crate::sample_rng(3);
        let s = pack(rng.state());
        for k in [0usize, 1, 2, 5, 64, 1000] {
            let mut serial = from_state(unpack(s));
            for _ in 0..k {
                serial.next_u32();
            }
            assert_eq!(unpack(Linear::steps(k).apply(s)), serial.state(), "k = {k}");
        }
    }

    #[test]
    fn drawn_ahead_words_are_the_serial_stream() {
        let mut ahead = Ahead::default();
        // Lengths below and above the serial cut-off, multiples of eight and not, and a repeated
        // length (the cached jump).
        for (seed, n) in [
            (1u64, 7usize),
            (2, 511),
            (3, 512),
            (4, 4_143),
            (5, 41_400),
            (6, 41_400),
        ] {
            let mut serial = crate::sample_rng(seed);
            let want: Vec<u32> = (0..n).map(|_| serial.next_u32()).collect();
            let mut rng = crate::sample_rng(seed);
            let mut got = vec![0u32; n];
            ahead.fill(&mut rng, &mut got);
            assert_eq!(got, want, "seed {seed}, {n} words");
            assert_eq!(rng.state(), serial.state(), "final state, {n} words");
        }
    }
}
