//! Writing `.psnn` files from f32 parts (the trainer's export), with quantisation for [`Numeric::Fixed`].
//!
//! The body is written by hand in postcard's wire encoding (unsigned LEB128 varints, `u8` as one byte,
//! byte strings as varint length + bytes, `Option` as 0/1 + value) so no heap or staging buffer is needed;
//! [`super::Model::decode`] parses it with postcard itself, and the round-trip tests tie the two together.

use super::layer::MAX_SHIFT;
use super::{
    LayerParts, ModelParts, Numeric, FORMAT_VERSION, HEADER_LEN, MAGIC, MAX_HEADS, MAX_LAYERS,
};
use crate::crc::crc32;
use fixed::types::I16F16;

/// Why a model cannot be encoded.
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is shorter than [`encoded_len`] (`needed` bytes).
    BufferTooSmall {
        /// Bytes the model needs.
        needed: usize,
    },
    /// Zero layers or zero heads.
    Empty,
    /// More than [`MAX_LAYERS`] layers or [`MAX_HEADS`] heads.
    TooManyLayers,
    /// Shapes do not chain, or a width is zero or exceeds `u32`.
    ShapeMismatch,
    /// `mu`/`var` length differs from `n_in·n_out`.
    BadLength,
    /// A weight is not finite or a variance is negative or not finite.
    InvalidValue,
    /// Neuron parameters are not finite or negative where they must not be.
    InvalidParams,
}

impl core::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EncodeError::BufferTooSmall { needed } => {
                write!(f, "output buffer too small ({needed} bytes needed)")
            }
            EncodeError::Empty => f.write_str("model has no layers or no heads"),
            EncodeError::TooManyLayers => {
                f.write_str("more layers or heads than the format supports")
            }
            EncodeError::ShapeMismatch => f.write_str("layer shapes do not chain"),
            EncodeError::BadLength => f.write_str("weight array length does not match its shape"),
            EncodeError::InvalidValue => f.write_str("non-finite weight or negative variance"),
            EncodeError::InvalidParams => f.write_str("invalid neuron parameters"),
        }
    }
}

impl core::error::Error for EncodeError {}

fn varint_len(mut v: u32) -> usize {
    let mut n = 1;
    while v >= 0x80 {
        v >>= 7;
        n += 1;
    }
    n
}

fn bytes_len(n: usize) -> usize {
    varint_len(n as u32).saturating_add(n)
}

fn mu_bytes(numeric: Numeric, n: usize) -> usize {
    match numeric {
        Numeric::F32 => n.saturating_mul(4),
        Numeric::Fixed => n,
    }
}

fn var_bytes(numeric: Numeric, n: usize) -> usize {
    match numeric {
        Numeric::F32 => n.saturating_mul(4),
        Numeric::Fixed => n.div_ceil(2),
    }
}

fn param_bits(parts: &ModelParts<'_>, numeric: Numeric) -> [u32; 5] {
    let p = parts.params;
    let all = [p.tau, p.v_th, p.lambda, p.base_sigma, p.sigma_floor];
    all.map(|x| match numeric {
        Numeric::F32 => x.to_bits(),
        Numeric::Fixed => I16F16::saturating_from_num(x).to_bits() as u32,
    })
}

/// Zero bytes of padding before an array of `len` bytes whose pad field starts at `pos`: the pad field
/// (varint length ≤ 3, one byte) and the array's varint length put the array's first byte at a multiple
/// of 4 from the file start (format version 2).
pub(crate) fn pad_for(pos: usize, len: usize) -> usize {
    let start = pos.wrapping_add(1).wrapping_add(varint_len(len as u32));
    (4 - start % 4) % 4
}

/// Position after a padded array of `len` bytes whose pad field starts at `pos` (saturating).
fn after_array(pos: usize, len: usize, version: u16) -> usize {
    let pad = if version >= 2 {
        1 + pad_for(pos, len)
    } else {
        0
    };
    pos.saturating_add(pad).saturating_add(bytes_len(len))
}

/// Exact byte length [`encode`] will write for `parts`.
#[must_use]
pub fn encoded_len(parts: &ModelParts<'_>, numeric: Numeric) -> usize {
    encoded_len_version(parts, numeric, FORMAT_VERSION)
}

pub(crate) fn encoded_len_version(parts: &ModelParts<'_>, numeric: Numeric, version: u16) -> usize {
    let params: usize = param_bits(parts, numeric)
        .iter()
        .map(|&b| varint_len(b))
        .sum();
    let pos = parts
        .layers
        .iter()
        .chain(parts.heads)
        .fold(HEADER_LEN + params + 2, |pos, l| {
            // Saturating: absurd shapes give a huge length (and `encode` rejects them) instead of a panic.
            let n = l.n_in.saturating_mul(l.n_out);
            let fixed = varint_len(l.n_in as u32) + varint_len(l.n_out as u32) + 2;
            let pos = after_array(pos.saturating_add(fixed), mu_bytes(numeric, n), version);
            let pos = pos.saturating_add(1);
            match l.var {
                Some(_) => after_array(pos, var_bytes(numeric, n), version),
                None => pos,
            }
        });
    pos.saturating_add(4)
}

fn validate(parts: &ModelParts<'_>) -> Result<(), EncodeError> {
    if !parts.params.is_valid() {
        return Err(EncodeError::InvalidParams);
    }
    if parts.layers.is_empty() || parts.heads.is_empty() {
        return Err(EncodeError::Empty);
    }
    if parts.layers.len() > MAX_LAYERS || parts.heads.len() > MAX_HEADS {
        return Err(EncodeError::TooManyLayers);
    }
    let mut width = parts.layers[0].n_in;
    for (k, l) in parts.layers.iter().chain(parts.heads).enumerate() {
        if k == parts.layers.len() {
            width = parts.layers[k - 1].n_out;
        }
        let too_big = l.n_in > super::MAX_WIDTH || l.n_out > super::MAX_WIDTH;
        if l.n_in != width || l.n_out == 0 || l.n_in == 0 || too_big {
            return Err(EncodeError::ShapeMismatch);
        }
        if k < parts.layers.len() {
            width = l.n_out;
        }
        let n = l.n_in.checked_mul(l.n_out).ok_or(EncodeError::BadLength)?;
        if l.mu.len() != n || l.var.is_some_and(|v| v.len() != n) {
            return Err(EncodeError::BadLength);
        }
        // The decoder's value checks (the numeric contract): |w| ≤ 2¹⁶, 0 ≤ σ² ≤ 2¹⁶.
        let bound = crate::params::MAX_MAGNITUDE;
        if !l.mu.iter().all(|w| w.abs() <= bound)
            || !l
                .var
                .is_none_or(|v| v.iter().all(|s| (0.0..=bound).contains(s)))
        {
            return Err(EncodeError::InvalidValue);
        }
    }
    Ok(())
}

struct Writer<'b> {
    buf: &'b mut [u8],
    pos: usize,
    version: u16,
}

impl Writer<'_> {
    fn byte(&mut self, b: u8) {
        if let Some(slot) = self.buf.get_mut(self.pos) {
            *slot = b;
        }
        self.pos += 1;
    }
    fn varint(&mut self, mut v: u32) {
        while v >= 0x80 {
            self.byte((v as u8) | 0x80);
            v >>= 7;
        }
        self.byte(v as u8);
    }
    /// The pad field (version 2) and the varint length of an array of `len` bytes that follows.
    fn array_head(&mut self, len: usize) {
        if self.version >= 2 {
            let pad = pad_for(self.pos, len);
            self.byte(pad as u8);
            (0..pad).for_each(|_| self.byte(0));
        }
        self.varint(len as u32);
    }
}

/// Largest `shift ≤ 24` with `max|w|·2^shift ≤ 127` (0 if even 2⁰ overflows: codes then saturate).
#[must_use]
pub fn weight_shift(mu: &[f32]) -> u8 {
    let max = mu.iter().fold(0.0f32, |m, w| m.max(w.abs()));
    (0..=MAX_SHIFT)
        .rev()
        .find(|&s| libm::ldexpf(max, i32::from(s)) <= 127.0)
        .unwrap_or(0)
}

/// Quantise one weight: `clamp(round(w·2^shift), −128, 127)`.
#[must_use]
pub fn weight_code(w: f32, shift: u8) -> i8 {
    libm::roundf(libm::ldexpf(w, i32::from(shift))).clamp(-128.0, 127.0) as i8
}

/// Half-octave exponent `E = −2·log₂σ²` rounded, or `None` for σ² = 0.
fn var_exponent(v: f32) -> Option<i32> {
    if v > 0.0 {
        Some(libm::roundf(-2.0 * libm::log2f(v)) as i32)
    } else {
        None
    }
}

/// Layer base exponent `e0`: the largest variance's half-octave exponent, clamped to `0..=240`
/// (variances above 1 saturate at 1).
#[must_use]
pub fn var_base_exponent(var: &[f32]) -> u8 {
    var.iter()
        .filter_map(|&v| var_exponent(v))
        .min()
        .map_or(0, |e| e.clamp(0, 240) as u8)
}

/// 4-bit code of one variance relative to `e0` (15 = zero / below the layer's 7-octave range).
#[must_use]
pub fn var_code(v: f32, e0: u8) -> u8 {
    match var_exponent(v) {
        None => 15,
        Some(e) => (e - i32::from(e0)).clamp(0, 15) as u8,
    }
}

fn write_layer(w: &mut Writer<'_>, l: &LayerParts<'_>, numeric: Numeric) {
    let n = l.n_in * l.n_out;
    w.varint(l.n_in as u32);
    w.varint(l.n_out as u32);
    match numeric {
        Numeric::F32 => {
            w.byte(0);
            w.byte(0);
            w.array_head(4 * n);
            l.mu.iter()
                .for_each(|x| x.to_le_bytes().iter().for_each(|&b| w.byte(b)));
            match l.var {
                None => w.byte(0),
                Some(v) => {
                    w.byte(1);
                    w.array_head(4 * n);
                    v.iter()
                        .for_each(|x| x.to_le_bytes().iter().for_each(|&b| w.byte(b)));
                }
            }
        }
        Numeric::Fixed => {
            let shift = weight_shift(l.mu);
            let e0 = l.var.map_or(0, var_base_exponent);
            w.byte(shift);
            w.byte(e0);
            w.array_head(n);
            l.mu.iter()
                .for_each(|&x| w.byte(weight_code(x, shift) as u8));
            match l.var {
                None => w.byte(0),
                Some(v) => {
                    w.byte(1);
                    w.array_head(n.div_ceil(2));
                    for pair in v.chunks(2) {
                        let lo = var_code(pair[0], e0);
                        let hi = pair.get(1).map_or(0, |&x| var_code(x, e0));
                        w.byte(lo | (hi << 4));
                    }
                }
            }
        }
    }
}

/// Encode `parts` into `out` in the current format version; returns the bytes written ([`encoded_len`]).
/// Quantises for [`Numeric::Fixed`].
pub fn encode(
    parts: &ModelParts<'_>,
    numeric: Numeric,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    encode_version(parts, numeric, FORMAT_VERSION, out)
}

/// [`encode`] in format `version` (1 or 2; tests write version-1 files to check that they still decode).
pub(crate) fn encode_version(
    parts: &ModelParts<'_>,
    numeric: Numeric,
    version: u16,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    validate(parts)?;
    let needed = encoded_len_version(parts, numeric, version);
    if out.len() < needed {
        return Err(EncodeError::BufferTooSmall { needed });
    }
    let mut w = Writer {
        buf: out,
        pos: 0,
        version,
    };
    MAGIC.iter().for_each(|&b| w.byte(b));
    version.to_le_bytes().iter().for_each(|&b| w.byte(b));
    w.byte(numeric.tag());
    w.byte(0);
    param_bits(parts, numeric).iter().for_each(|&b| w.varint(b));
    w.byte(parts.layers.len() as u8);
    w.byte(parts.heads.len() as u8);
    for l in parts.layers.iter().chain(parts.heads) {
        write_layer(&mut w, l, numeric);
    }
    let end = w.pos;
    let crc = crc32(w.buf.get(..end).unwrap_or(&[]));
    crc.to_le_bytes().iter().for_each(|&b| w.byte(b));
    debug_assert_eq!(w.pos, needed);
    Ok(w.pos)
}
