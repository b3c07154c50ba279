//! Dense products for both model families: `C = α·op(A)·op(B) + β·C` on row-major f32 slices.
//!
//! The kernel is `matrixmultiply`'s sgemm (runtime AVX-512 / AVX2 + FMA dispatch) reached through `ndarray`'s safe
//! `general_mat_mul`, so this crate stays free of `unsafe`. The kernel is single-threaded and its
//! k-loop order does not depend on m or n, so splitting a product by rows or columns (as
//! [`gemm_par_rows`] does with a fixed number of pieces) gives bit-identical results on any thread count.

use ndarray::linalg::general_mat_mul;
use ndarray::{ArrayView2, ArrayViewMut2, ShapeBuilder};

/// Whether an operand is used as stored or transposed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// As stored (row-major `rows × cols`).
    N,
    /// Transposed.
    T,
}

fn view<'a>(a: &'a [f32], rows: usize, cols: usize, op: Op) -> ArrayView2<'a, f32> {
    // `a` is stored row-major as `rows × cols`; op(a) is that or its transpose.
    let v = ArrayView2::from_shape((rows, cols).strides((cols, 1)), &a[..rows * cols])
        .expect("gemm operand shape");
    match op {
        Op::N => v,
        Op::T => v.reversed_axes(),
    }
}

/// `op(A)` (`m×k`) and `op(B)` (`k×n`) as views of the row-major buffers.
fn operands<'a>(
    m: usize,
    n: usize,
    k: usize,
    a: &'a [f32],
    op_a: Op,
    b: &'a [f32],
    op_b: Op,
) -> (ArrayView2<'a, f32>, ArrayView2<'a, f32>) {
    let av = match op_a {
        Op::N => view(a, m, k, Op::N),
        Op::T => view(a, k, m, Op::T),
    };
    let bv = match op_b {
        Op::N => view(b, k, n, Op::N),
        Op::T => view(b, n, k, Op::T),
    };
    (av, bv)
}

/// `C[m×n] = α·op(A)·op(B) + β·C`. `A` is stored `m×k` (`Op::N`) or `k×m` (`Op::T`); likewise `B` is
/// `k×n` or `n×k`. `C` is row-major `m×n`.
#[allow(clippy::too_many_arguments)]
pub fn gemm(
    m: usize,
    n: usize,
    k: usize,
    alpha: f32,
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    beta: f32,
    c: &mut [f32],
) {
    if m == 0 || n == 0 {
        return;
    }
    let (av, bv) = operands(m, n, k, a, op_a, b, op_b);
    let mut cv = ArrayViewMut2::from_shape((m, n), &mut c[..m * n]).expect("gemm output shape");
    general_mat_mul(alpha, &av, &bv, beta, &mut cv);
}

/// [`gemm`] with `op(A) = A` (`m×k` row-major), split into `pieces` fixed row blocks run with rayon.
/// The split does not depend on the thread count, and each output element is computed by the same
/// sequence of operations as in the unsplit product.
#[allow(clippy::too_many_arguments)]
pub fn gemm_par_rows(
    pieces: usize,
    m: usize,
    n: usize,
    k: usize,
    alpha: f32,
    a: &[f32],
    b: &[f32],
    op_b: Op,
    beta: f32,
    c: &mut [f32],
) {
    use rayon::prelude::*;
    let pieces = pieces.clamp(1, m.max(1));
    let rows = m.div_ceil(pieces);
    c[..m * n]
        .par_chunks_mut(rows * n)
        .zip(a[..m * k].par_chunks(rows * k))
        .for_each(|(cc, aa)| {
            let mm = cc.len() / n;
            gemm(mm, n, k, alpha, aa, Op::N, b, op_b, beta, cc);
        });
}

/// [`gemm`] split into `pieces` fixed blocks of output **columns** run with rayon (for products whose
/// `m` is too small to split by rows). Each output element is computed by the same sequence of
/// operations as in the unsplit product, so the split is bit-identical on any thread count.
#[allow(clippy::too_many_arguments)]
pub fn gemm_par_cols(
    pieces: usize,
    m: usize,
    n: usize,
    k: usize,
    alpha: f32,
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    beta: f32,
    c: &mut [f32],
) {
    use ndarray::{Axis, Slice};
    use rayon::prelude::*;
    if m == 0 || n == 0 {
        return;
    }
    let (av, bv) = operands(m, n, k, a, op_a, b, op_b);
    let pieces = pieces.clamp(1, n);
    let cols = n.div_ceil(pieces);
    let mut rest = ArrayViewMut2::from_shape((m, n), &mut c[..m * n]).expect("gemm output shape");
    let mut jobs = Vec::with_capacity(pieces);
    let mut j0 = 0;
    while j0 < n {
        let w = cols.min(n - j0);
        let (left, right) = rest.split_at(Axis(1), w);
        jobs.push((bv.slice_axis(Axis(1), Slice::from(j0..j0 + w)), left));
        rest = right;
        j0 += w;
    }
    jobs.into_par_iter().for_each(|(bb, mut cc)| {
        general_mat_mul(alpha, &av, &bb, beta, &mut cc);
    });
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn naive(m: usize, n: usize, k: usize, a: &[f32], ta: Op, b: &[f32], tb: Op) -> Vec<f32> {
        let mut c = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut s = 0.0f64;
                for p in 0..k {
                    let x = if ta == Op::N {
                        a[i * k + p]
                    } else {
                        a[p * m + i]
                    };
                    let y = if tb == Op::N {
                        b[p * n + j]
                    } else {
                        b[j * k + p]
                    };
                    s += x as f64 * y as f64;
                }
                c[i * n + j] = s as f32;
            }
        }
        c
    }

    /// Deterministic test operands in [−1, 1).
    pub(crate) fn pseudo(n: usize, s: u32) -> Vec<f32> {
        (0..n)
            .map(|i| {
                (((i as u32).wrapping_mul(2654435761).wrapping_add(s) >> 8) % 1000) as f32 / 500.0
                    - 1.0
            })
            .collect()
    }

    #[test]
    fn matches_naive_product_for_all_transpositions() {
        let (m, n, k) = (7, 9, 13);
        for &ta in &[Op::N, Op::T] {
            for &tb in &[Op::N, Op::T] {
                let a = pseudo(m * k, 1);
                let b = pseudo(k * n, 2);
                let mut c = pseudo(m * n, 3);
                let c0 = c.clone();
                gemm(m, n, k, 0.5, &a, ta, &b, tb, 2.0, &mut c);
                let r = naive(m, n, k, &a, ta, &b, tb);
                for i in 0..m * n {
                    let want = 0.5 * r[i] + 2.0 * c0[i];
                    assert!(
                        (c[i] - want).abs() < 1e-4,
                        "{ta:?}{tb:?} {i}: {} vs {want}",
                        c[i]
                    );
                }
            }
        }
    }

    #[test]
    fn row_split_is_bit_identical_to_the_whole_product() {
        let (m, n, k) = (301, 64, 128);
        let a = pseudo(m * k, 4);
        let b = pseudo(k * n, 5);
        let mut whole = vec![0.0; m * n];
        gemm(m, n, k, 1.0, &a, Op::N, &b, Op::N, 0.0, &mut whole);
        for pieces in [1, 2, 3, 7] {
            let mut split = vec![0.0; m * n];
            gemm_par_rows(pieces, m, n, k, 1.0, &a, &b, Op::N, 0.0, &mut split);
            assert_eq!(whole, split, "pieces {pieces}");
        }
    }

    #[test]
    fn column_split_is_bit_identical_to_the_whole_product() {
        // The shapes of the BPTT weight-gradient products: a long k (all timesteps × batch).
        let (m, n, k) = (37, 70, 301);
        for &ta in &[Op::N, Op::T] {
            let a = pseudo(m * k, 6);
            let b = pseudo(k * n, 7);
            let c0 = pseudo(m * n, 8);
            let mut whole = c0.clone();
            gemm(m, n, k, 1.0, &a, ta, &b, Op::N, 1.0, &mut whole);
            for pieces in [1, 2, 3, 8] {
                let mut split = c0.clone();
                gemm_par_cols(pieces, m, n, k, 1.0, &a, ta, &b, Op::N, 1.0, &mut split);
                assert_eq!(whole, split, "{ta:?} pieces {pieces}");
            }
        }
    }
}
