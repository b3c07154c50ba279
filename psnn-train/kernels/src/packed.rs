//! The LSTM's recurrent product `C = A·B + β·C` with `B` packed once and reused by every step.
//!
//! Each of the 150 steps of a batch multiplies a few rows (`B × H`) by the same `W_h` (or `W_hᵀ`
//! backward). `matrixmultiply` repacks both operands on every call, and for these small-`m` products
//! repacking `W_h` cost about a fifth of the trunk's time. Here `W_h` is packed once per pass into
//! column panels of two vectors, and a micro-kernel (AVX-512, or AVX2 + FMA, dispatched at run time
//! through `pulp`, so this crate stays free of `unsafe`) reads the panels directly.
//!
//! The kernel is **bit-identical** to [`crate::gemm::gemm`]. Where `matrixmultiply` has a fused kernel
//! (AVX2 + FMA or AVX-512), it computes each element as one fused multiply-add chain over `k` in
//! order, in blocks of [`KC`], each block added to `C` once. This kernel does the same, and the vector
//! width does not enter. Without AVX2 + FMA (where `matrixmultiply` does not fuse) the product falls
//! back to [`crate::gemm::gemm`] itself. The one difference is the sign of an exact zero when the
//! block sum is −0.

// Outside x86 only the sgemm fallback runs: the micro-kernel's constants and tile code go unused.
#![cfg_attr(
    not(any(target_arch = "x86", target_arch = "x86_64")),
    allow(dead_code)
)]

use crate::gemm::{gemm, Op};

/// Rows per micro-tile (20-row batches and their 10-row halves tile exactly).
const MR: usize = 5;
/// `matrixmultiply`'s k-block for f32 (`S_KC`). Using the same blocking keeps the bits identical;
/// `packed_product_is_bit_identical_to_gemm` checks it with `k` > `KC`.
const KC: usize = 256;
/// The widest panel: two 16-lane AVX-512 vectors.
const MAX_PANEL: usize = 32;

/// The instruction sets the kernel runs on (none outside x86).
#[derive(Clone, Copy, Debug)]
enum Isa {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    Avx2(pulp::x86::V3),
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    Avx512(pulp::x86::V4),
}

impl Isa {
    /// Columns per packed panel: two vectors.
    fn panel(self) -> usize {
        match self {
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Isa::Avx2(_) => 16,
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Isa::Avx512(_) => 32,
        }
    }
}

/// A fused kernel wherever `matrixmultiply` has one (AVX2 + FMA, detected exactly as it selects its
/// fused kernel), AVX-512 when the CPU has it.
fn detect() -> Option<Isa> {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2") {
        if let Some(v4) = pulp::x86::V4::try_new() {
            return Some(Isa::Avx512(v4));
        }
        return pulp::x86::V3::try_new().map(Isa::Avx2);
    }
    None
}

/// A right-hand operand `op(B)` (`k × n`) packed for repeated products.
#[derive(Clone, Debug)]
pub struct PackedRhs {
    k: usize,
    n: usize,
    simd: Option<Isa>,
    /// Panel-major (`[panel][k][width]`, zero-padded) with the kernel; row-major `k × n` without.
    buf: Vec<f32>,
}

impl Default for PackedRhs {
    fn default() -> Self {
        Self::new()
    }
}

impl PackedRhs {
    /// An empty operand; the kernel is chosen for this CPU.
    pub fn new() -> Self {
        Self {
            k: 0,
            n: 0,
            simd: detect(),
            buf: Vec::new(),
        }
    }

    /// The same on a given instruction set, or always taking the `gemm` fallback (for tests).
    #[cfg(test)]
    fn with_isa(simd: Option<Isa>) -> Self {
        Self {
            simd,
            ..Self::new()
        }
    }

    /// Pack `op(B)` (`k × n`): `B` is stored row-major `k × n` (`Op::N`) or `n × k` (`Op::T`).
    /// Reuses the buffer.
    pub fn pack(&mut self, k: usize, n: usize, b: &[f32], op_b: Op) {
        assert!(b.len() >= k * n, "packed operand too short");
        self.k = k;
        self.n = n;
        let at = |kk: usize, j: usize| match op_b {
            Op::N => b[kk * n + j],
            Op::T => b[j * k + kk],
        };
        self.buf.clear();
        if let Some(isa) = self.simd {
            let w = isa.panel();
            for p in 0..n.div_ceil(w) {
                for kk in 0..k {
                    let cols = p * w..(p + 1) * w;
                    self.buf
                        .extend(cols.map(|j| if j < n { at(kk, j) } else { 0.0 }));
                }
            }
        } else {
            for kk in 0..k {
                self.buf.extend((0..n).map(|j| at(kk, j)));
            }
        }
    }

    /// `C[m×n] = A·op(B) + β·C` with `A` row-major `m × k`. `C` is not read when `β = 0`.
    pub fn mul(&self, m: usize, a: &[f32], beta: f32, c: &mut [f32]) {
        let (k, n) = (self.k, self.n);
        if m == 0 || n == 0 {
            return;
        }
        assert!(
            a.len() >= m * k && c.len() >= m * n,
            "packed product shapes"
        );
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        if let Some(isa) = self.simd {
            let kernel = Kernel {
                m,
                n,
                k,
                a,
                b: &self.buf,
                width: isa.panel(),
                beta,
                c,
            };
            match isa {
                Isa::Avx2(simd) => pulp::Simd::vectorize(simd, kernel),
                Isa::Avx512(simd) => pulp::Simd::vectorize(simd, kernel),
            }
            return;
        }
        gemm(m, n, k, 1.0, a, Op::N, &self.buf, Op::N, beta, c);
    }
}

/// One product, run inside the target-feature context.
#[cfg_attr(
    not(any(target_arch = "x86", target_arch = "x86_64")),
    allow(dead_code)
)]
struct Kernel<'a> {
    m: usize,
    n: usize,
    k: usize,
    a: &'a [f32],
    b: &'a [f32],
    width: usize,
    beta: f32,
    c: &'a mut [f32],
}

impl pulp::WithSimd for Kernel<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Kernel {
            m,
            n,
            k,
            a,
            b,
            width,
            beta,
            c,
        } = self;
        assert_eq!(S::F32_LANES * 2, width, "a panel is two vectors");
        for k0 in (0..k).step_by(KC) {
            let k1 = (k0 + KC).min(k);
            // The first block applies β; later blocks add to what is there, as matrixmultiply.
            let beta = if k0 == 0 { beta } else { 1.0 };
            for p in 0..n.div_ceil(width) {
                let t = Tile {
                    a,
                    lda: k,
                    k0,
                    width,
                    panel: &b[(p * k + k0) * width..(p * k + k1) * width],
                    beta,
                    ldc: n,
                    j0: p * width,
                    cols: width.min(n - p * width),
                };
                let mut i = 0;
                while i + MR <= m {
                    t.run::<S, MR>(simd, i, c);
                    i += MR;
                }
                match m - i {
                    0 => {}
                    1 => t.run::<S, 1>(simd, i, c),
                    2 => t.run::<S, 2>(simd, i, c),
                    3 => t.run::<S, 3>(simd, i, c),
                    _ => t.run::<S, 4>(simd, i, c),
                }
            }
        }
    }
}

/// One k-block of one column panel.
#[cfg_attr(
    not(any(target_arch = "x86", target_arch = "x86_64")),
    allow(dead_code)
)]
struct Tile<'a> {
    a: &'a [f32],
    lda: usize,
    k0: usize,
    width: usize,
    panel: &'a [f32],
    beta: f32,
    ldc: usize,
    j0: usize,
    cols: usize,
}

impl Tile<'_> {
    /// Rows `i0..i0 + R`: `R × width` accumulators in registers, one fused multiply-add chain each.
    #[inline(always)]
    fn run<S: pulp::Simd, const R: usize>(&self, simd: S, i0: usize, c: &mut [f32]) {
        let len = self.panel.len() / self.width;
        let rows: [&[f32]; R] = core::array::from_fn(|r| {
            let s = (i0 + r) * self.lda + self.k0;
            &self.a[s..s + len]
        });
        let zero = simd.splat_f32s(0.0);
        let mut acc = [[zero; 2]; R];
        for (kk, brow) in self.panel.chunks_exact(self.width).enumerate() {
            let (bv, _) = S::as_simd_f32s(brow);
            let (b0, b1) = (bv[0], bv[1]);
            for r in 0..R {
                let av = simd.splat_f32s(rows[r][kk]);
                acc[r][0] = simd.mul_add_f32s(av, b0, acc[r][0]);
                acc[r][1] = simd.mul_add_f32s(av, b1, acc[r][1]);
            }
        }
        for (r, acc) in acc.iter().enumerate() {
            let mut sum = [0.0f32; MAX_PANEL];
            let (sv, _) = S::as_mut_simd_f32s(&mut sum[..self.width]);
            sv[0] = acc[0];
            sv[1] = acc[1];
            let s = (i0 + r) * self.ldc + self.j0;
            let out = &mut c[s..s + self.cols];
            if self.beta == 0.0 {
                // The AVX2 sgemm adds the sum to a zero register (−0 becomes +0); its AVX-512
                // kernel multiplies by α = 1 (−0 stays). This follows the AVX2 one.
                for (o, &x) in out.iter_mut().zip(&sum) {
                    *o = x + 0.0;
                }
            } else {
                for (o, &x) in out.iter_mut().zip(&sum) {
                    *o = *o * self.beta + x;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gemm::tests::pseudo;

    #[test]
    fn packed_product_is_bit_identical_to_gemm() {
        // The trunk's shapes (forward 20/10 rows × 512 × 128, backward × 128 × 512 through Wᵀ, so
        // two k-blocks), odd shapes with partial tiles and panels, and β ∈ {0, 1, 0.5}.
        let shapes = [
            (20, 512, 128, Op::N, 1.0),
            (10, 512, 128, Op::N, 1.0),
            (20, 128, 512, Op::T, 0.0),
            (10, 128, 512, Op::T, 0.0),
            (7, 37, 300, Op::N, 1.0),
            (3, 5, 600, Op::T, 0.5),
            (1, 16, 1, Op::N, 0.0),
            (50, 512, 128, Op::N, 1.0),
        ];
        #[allow(unused_mut)]
        let mut isas = vec![None];
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
        {
            assert!(detect().is_some(), "the kernel must run where it can");
            isas.extend(pulp::x86::V3::try_new().map(|v| Some(Isa::Avx2(v))));
            isas.extend(pulp::x86::V4::try_new().map(|v| Some(Isa::Avx512(v))));
        }
        for (i, &(m, n, k, op, beta)) in shapes.iter().enumerate() {
            let a = pseudo(m * k, 10 + i as u32);
            let b = pseudo(k * n, 20 + i as u32);
            let c0 = pseudo(m * n, 30 + i as u32);
            let mut want = c0.clone();
            gemm(m, n, k, 1.0, &a, Op::N, &b, op, beta, &mut want);
            for &isa in &isas {
                let mut packed = PackedRhs::with_isa(isa);
                packed.pack(k, n, &b, op);
                let mut got = if beta == 0.0 {
                    vec![f32::NAN; m * n] // β = 0 must not read C
                } else {
                    c0.clone()
                };
                packed.mul(m, &a, beta, &mut got);
                let same = want
                    .iter()
                    .zip(&got)
                    .all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "shape {i} ({m}×{n}×{k}, {isa:?})");
            }
        }
    }

    #[test]
    fn repacking_reuses_the_buffer_for_a_new_shape() {
        let mut packed = PackedRhs::new();
        packed.pack(64, 48, &pseudo(64 * 48, 1), Op::N);
        let b = pseudo(9 * 21, 2);
        packed.pack(9, 21, &b, Op::N);
        let a = pseudo(4 * 9, 3);
        let (mut got, mut want) = (vec![0.0; 4 * 21], vec![0.0; 4 * 21]);
        packed.mul(4, &a, 0.0, &mut got);
        gemm(4, 21, 9, 1.0, &a, Op::N, &b, Op::N, 0.0, &mut want);
        assert_eq!(got, want);
    }
}
