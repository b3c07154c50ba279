//! A decoded layer: borrowed weight bytes plus the shape and scales needed to read them.

use super::{DecodeError, Numeric};
use crate::lif::fixed::variance_from_code;
use crate::params::{nonneg_bits, within_bits};

/// Most inputs and neurons of a layer (below 2¹⁶, so that a current sums fewer than 2¹⁶ weights: the
/// numeric contract's bound on currents, and exact `i32` code sums on the fixed path).
pub const MAX_WIDTH: usize = 65_535;

/// Largest allowed fixed weight shift (`w = q·2^−shift`).
pub const MAX_SHIFT: u8 = 24;

/// One layer (trunk or head) of a decoded [`super::Model`]; weights stay in the source bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerView<'a> {
    numeric: Numeric,
    n_in: usize,
    n_out: usize,
    shift: u8,
    var_e0: u8,
    /// Bits of the largest variance (f32 layers; 0 without variances or for fixed layers).
    var_max_bits: u32,
    mu: &'a [u8],
    var: Option<&'a [u8]>,
}

impl<'a> LayerView<'a> {
    pub(crate) const EMPTY: LayerView<'static> = LayerView {
        numeric: Numeric::F32,
        n_in: 0,
        n_out: 0,
        shift: 0,
        var_e0: 0,
        var_max_bits: 0,
        mu: &[],
        var: None,
    };

    pub(crate) fn from_wire(
        numeric: Numeric,
        n_in: u32,
        n_out: u32,
        shift: u8,
        var_e0: u8,
        mu: &'a [u8],
        var: Option<&'a [u8]>,
    ) -> Result<Self, DecodeError> {
        let n_in = usize::try_from(n_in).map_err(|_| DecodeError::ShapeMismatch)?;
        let n_out = usize::try_from(n_out).map_err(|_| DecodeError::ShapeMismatch)?;
        if n_in == 0 || n_out == 0 || n_in > MAX_WIDTH || n_out > MAX_WIDTH {
            return Err(DecodeError::ShapeMismatch);
        }
        let n = n_in.checked_mul(n_out).ok_or(DecodeError::BadLength)?;
        let (mu_len, var_len) = match numeric {
            Numeric::F32 => (
                n.checked_mul(4).ok_or(DecodeError::BadLength)?,
                n.checked_mul(4),
            ),
            Numeric::Fixed => (n, Some(n.div_ceil(2))),
        };
        if mu.len() != mu_len || var.is_some_and(|v| Some(v.len()) != var_len) {
            return Err(DecodeError::BadLength);
        }
        let mut view = LayerView {
            numeric,
            n_in,
            n_out,
            shift,
            var_e0,
            var_max_bits: 0,
            mu,
            var,
        };
        match numeric {
            Numeric::F32 => {
                // The numeric contract: |w| ≤ 2¹⁶, 0 ≤ σ² ≤ 2¹⁶ (NaN and ±∞ fail both tests).
                let mu_ok = |b: &[u8]| b.chunks_exact(4).all(|c| within_bits(word(c)));
                let var_ok = |v: &[u8]| {
                    v.chunks_exact(4)
                        .all(|c| within_bits(word(c)) && nonneg_bits(word(c)))
                };
                if !mu_ok(mu) || !var.is_none_or(var_ok) {
                    return Err(DecodeError::InvalidValue);
                }
                if shift != 0 || var_e0 != 0 {
                    return Err(DecodeError::InvalidValue);
                }
                // Non-negative floats order like their bits (−0 folded to +0): no float compare, so the
                // fixed path's decoder links no soft-float routine.
                view.var_max_bits = var.map_or(0, |v| {
                    v.chunks_exact(4)
                        .map(|c| word(c).to_bits() & 0x7FFF_FFFF)
                        .max()
                        .unwrap_or(0)
                });
            }
            Numeric::Fixed => {
                if shift > MAX_SHIFT {
                    return Err(DecodeError::InvalidValue);
                }
            }
        }
        Ok(view)
    }

    /// Inputs of the layer.
    #[must_use]
    pub fn n_in(&self) -> usize {
        self.n_in
    }

    /// Neurons of the layer.
    #[must_use]
    pub fn n_out(&self) -> usize {
        self.n_out
    }

    /// Whether the layer carries weight variances (a VCL posterior).
    #[must_use]
    pub fn has_variance(&self) -> bool {
        self.var.is_some()
    }

    /// The largest weight variance of an f32 layer (0 without variances or for a fixed layer): with the
    /// number of active inputs it bounds every neuron's variance sum before any is computed.
    #[must_use]
    pub fn var_max_f32(&self) -> f32 {
        f32::from_bits(self.var_max_bits)
    }

    /// Fixed weight scale: `w = q·2^−shift` (0 for f32 layers).
    #[must_use]
    pub fn shift(&self) -> u8 {
        self.shift
    }

    /// Fixed variance exponent base `e0` (σ² codes are relative to `2^−e0/2`; 0 for f32 layers).
    #[must_use]
    pub fn var_e0(&self) -> u8 {
        self.var_e0
    }

    /// Weight `k = j·n_out + i` as f32 (dequantised for fixed layers); 0 beyond the end.
    #[must_use]
    pub fn mu_f32(&self, k: usize) -> f32 {
        match self.numeric {
            Numeric::F32 => self.mu_at(k),
            Numeric::Fixed => libm::ldexpf(f32::from(self.code_at(k)), -i32::from(self.shift)),
        }
    }

    /// Variance `k` as f32 (dequantised for fixed layers); 0 without variances or beyond the end.
    #[must_use]
    pub fn var_f32(&self, k: usize) -> f32 {
        match self.numeric {
            Numeric::F32 => self.var_at(k),
            Numeric::Fixed => {
                let c = self.var_code_at(k);
                if c >= 15 || self.var.is_none() {
                    return 0.0;
                }
                let e = i32::from(self.var_e0) + i32::from(c);
                let mant = if e % 2 == 0 {
                    1.0
                } else {
                    core::f32::consts::FRAC_1_SQRT_2
                };
                libm::ldexpf(mant, -(e / 2))
            }
        }
    }

    /// Copy all weights (as f32) into `out` (for resuming training); returns how many were written.
    pub fn copy_mu_f32(&self, out: &mut [f32]) -> usize {
        let n = out.len().min(self.n_in * self.n_out);
        for (k, o) in out.iter_mut().take(n).enumerate() {
            *o = self.mu_f32(k);
        }
        n
    }

    /// Copy all variances (as f32) into `out`; returns how many were written (0 without variances).
    pub fn copy_var_f32(&self, out: &mut [f32]) -> usize {
        if self.var.is_none() {
            return 0;
        }
        let n = out.len().min(self.n_in * self.n_out);
        for (k, o) in out.iter_mut().take(n).enumerate() {
            *o = self.var_f32(k);
        }
        n
    }

    /// f32 weight `k` (f32 layers).
    #[inline(always)]
    pub(crate) fn mu_at(&self, k: usize) -> f32 {
        self.mu.get(4 * k..4 * k + 4).map_or(0.0, word)
    }

    /// f32 variance `k` (f32 layers; 0 without variances).
    #[inline(always)]
    pub(crate) fn var_at(&self, k: usize) -> f32 {
        self.var
            .and_then(|v| v.get(4 * k..4 * k + 4))
            .map_or(0.0, word)
    }

    /// The f32 weights as words, when the bytes are 4-aligned in memory (a version-2 file in a 4-aligned
    /// buffer) on a little-endian target: the engine then loads each weight with one FPU load. `None`
    /// otherwise (the engine reads the same values byte-wise: identical results).
    #[inline]
    pub(crate) fn mu_words(&self) -> Option<&'a [f32]> {
        words(self.mu)
    }

    /// The f32 variances as words: `Some(None)` without variances, `None` if they are not 4-aligned.
    #[inline]
    pub(crate) fn var_words(&self) -> Option<Option<&'a [f32]>> {
        match self.var {
            None => Some(None),
            Some(v) => words(v).map(Some),
        }
    }

    /// The fixed weight codes as little-endian words of four codes, when they are 4-aligned in memory (a
    /// version-2 file in a 4-aligned buffer) on a little-endian target (the whole words of the array;
    /// `None` otherwise: the engine then sums the same codes byte by byte).
    #[inline]
    pub(crate) fn mu_code_words(&self) -> Option<&'a [u32]> {
        let whole = self.mu.get(..self.mu.len() & !3)?;
        words(whole)
    }

    /// Fixed weight code `k`.
    #[inline(always)]
    pub(crate) fn code_at(&self, k: usize) -> i8 {
        self.mu.get(k).map_or(0, |&b| b as i8)
    }

    /// Fixed 4-bit variance code `k` (low nibble for even k); 15 (= zero) without variances.
    #[inline(always)]
    pub(crate) fn var_code_at(&self, k: usize) -> u8 {
        match self.var.and_then(|v| v.get(k / 2)) {
            Some(&b) if k.is_multiple_of(2) => b & 0x0F,
            Some(&b) => b >> 4,
            None => 15,
        }
    }

    /// Fixed σ² `k` in Q8.24.
    #[must_use]
    pub fn var_q(&self, k: usize) -> fixed::types::U8F24 {
        variance_from_code(self.var_e0, self.var_code_at(k))
    }

    /// Raw borrowed bytes of the weights and variances (for encoders and tests).
    #[must_use]
    pub fn raw(&self) -> (&'a [u8], Option<&'a [u8]>) {
        (self.mu, self.var)
    }
}

/// `bytes` as little-endian words (`f32` or `u32`), if aligned (and the target is little-endian).
#[inline]
fn words<T: bytemuck::Pod>(bytes: &[u8]) -> Option<&[T]> {
    if cfg!(target_endian = "little") {
        bytemuck::try_cast_slice(bytes).ok()
    } else {
        None
    }
}

#[inline(always)]
fn word(c: &[u8]) -> f32 {
    match c {
        [a, b, c, d] => f32::from_le_bytes([*a, *b, *c, *d]),
        _ => 0.0,
    }
}
