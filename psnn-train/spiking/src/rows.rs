//! The one event-driven kernel of the trainer: add a set of rows of a matrix to one row.
//!
//! The forward pass sums the weight rows of the active inputs (`I = Σ_j μ_j·o_j`), and BPTT sums,
//! for one input, the gradient rows of the steps at which it was active. Both are
//! `dst[i] += Σ_k src[start_k + i]` over a short list of row starts, in list order.

/// Neurons whose partial sums one pass keeps in registers (four AVX2 vectors).
const WIDE: usize = 32;
/// The blocks for what is left (one AVX2 vector, one SSE vector): the heads are 2 to 36 wide.
const NARROW: usize = 8;
const QUARTER: usize = 4;

/// `dst[i] += Σ_k src[s_k + i]` for every start `s_k` of `starts`, the additions of each element in
/// the order of `starts`.
///
/// Blocked over `dst`: a block's sums stay in registers while the rows are added, instead of being
/// loaded and stored once per row. Every element sees the same sequence of additions as the plain
/// row-by-row loop, so the result is the same to the bit.
#[inline(always)]
pub(crate) fn add_rows<I>(dst: &mut [f32], src: &[f32], starts: I)
where
    I: Iterator<Item = usize> + Clone,
{
    let mut done = add_blocks::<WIDE, I>(dst, 0, src, starts.clone());
    done = add_blocks::<NARROW, I>(dst, done, src, starts.clone());
    done = add_blocks::<QUARTER, I>(dst, done, src, starts.clone());
    let rest = &mut dst[done..];
    let len = rest.len();
    for s in starts {
        for (a, &w) in rest.iter_mut().zip(&src[s + done..s + done + len]) {
            *a += w;
        }
    }
}

/// [`add_rows`] over the whole blocks of `B` elements of `dst[from..]`; returns where they end.
#[inline(always)]
fn add_blocks<const B: usize, I>(dst: &mut [f32], from: usize, src: &[f32], starts: I) -> usize
where
    I: Iterator<Item = usize> + Clone,
{
    let mut at = from;
    for block in dst[from..].chunks_exact_mut(B) {
        let mut sum: [f32; B] = block.try_into().expect("block of B");
        for s in starts.clone() {
            let row: &[f32; B] = src[s + at..s + at + B].try_into().expect("row block of B");
            for (a, &w) in sum.iter_mut().zip(row) {
                *a += w;
            }
        }
        block.copy_from_slice(&sum);
        at += B;
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The plain loop the kernel must equal bit for bit.
    fn reference(dst: &mut [f32], src: &[f32], starts: &[usize]) {
        for &s in starts {
            for (i, a) in dst.iter_mut().enumerate() {
                *a += src[s + i];
            }
        }
    }

    #[test]
    fn blocked_sums_equal_the_row_by_row_loop_bit_for_bit() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        // Widths that exercise every path: below one narrow block, narrow blocks only, a wide block
        // plus narrow blocks plus a tail, and the network's 128.
        for n in [1usize, 2, 7, 8, 12, 20, 36, 45, 128, 156] {
            for n_rows in [0usize, 1, 2, 5, 17] {
                let rows = 40;
                // Values of mixed magnitude and sign, so the order of the additions shows in the bits.
                let src: Vec<f32> = (0..rows * n)
                    .map(|_| {
                        let m: f32 = rng.random_range(-1.0..1.0);
                        m * 10f32.powi(rng.random_range(-6..6))
                    })
                    .collect();
                let starts: Vec<usize> =
                    (0..n_rows).map(|_| rng.random_range(0..rows) * n).collect();
                let init: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let mut want = init.clone();
                reference(&mut want, &src, &starts);
                let mut got = init.clone();
                add_rows(&mut got, &src, starts.iter().copied());
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "n {n}, {n_rows} rows");
            }
        }
    }
}
