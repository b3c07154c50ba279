//! The `.psnn` model file: decode (zero-copy, no heap, never panics) and encode (for the trainer's export).
//!
//! Byte layout (full spec in `psnn-core/FORMAT.md`):
//! `"PSNN"` · version `u16` LE · numeric tag `u8` (0 = f32, 1 = fixed) · reserved `0u8` · postcard body ·
//! CRC-32 LE of everything before it. The body is `params: [u32; 5]` (f32 bits or Q16.16 bits of τ, V_th,
//! λ, σ₀, σ_floor), `n_layers: u8`, `n_heads: u8`, then each trunk layer (input first) and each head as
//! `n_in: u32, n_out: u32, shift: u8, var_e0: u8, mu: bytes, var: Option<bytes>` (postcard varints);
//! from version 2 on, each of `mu` and `var` is preceded by a pad field (a byte string of 0–3 zeros) that
//! puts the array's first byte at a multiple of 4 from the file start, so that a 4-aligned file (e.g. an
//! aligned `include_bytes!`) gives the engine 4-aligned f32 arrays (`vldr`, not four byte loads).
//! Weights are presynaptic-major: `mu[j·n_out + i]` is the weight from input j to neuron i.

pub(crate) mod encode;
mod layer;

pub use encode::{encode, encoded_len, EncodeError};
pub use layer::{LayerView, MAX_WIDTH};

use crate::crc::crc32;
use crate::params::NeuronParams;
use fixed::types::I16F16;
use serde::Deserialize;

/// File magic, the first four bytes.
pub const MAGIC: [u8; 4] = *b"PSNN";
/// Current format version (2: arrays 4-aligned by padding). Decoders accept versions `1..=FORMAT_VERSION`;
/// version-1 files (no padding) decode to the same model and run through the byte-wise path.
pub const FORMAT_VERSION: u16 = 2;
/// Most trunk (hidden) layers a model may have.
pub const MAX_LAYERS: usize = 4;
/// Most task heads a model may have.
pub const MAX_HEADS: usize = 8;
/// Bytes before the postcard body.
pub const HEADER_LEN: usize = 8;

/// Numeric representation of a model file.
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Numeric {
    /// f32 weights and variances, little-endian IEEE-754.
    F32,
    /// `i8` weights with a per-layer power-of-two scale, 4-bit variance codes, Q16.16 parameters.
    Fixed,
}

impl Numeric {
    pub(crate) fn tag(self) -> u8 {
        match self {
            Numeric::F32 => 0,
            Numeric::Fixed => 1,
        }
    }
}

/// One layer as given to [`encode`] (f32, from the trainer). `mu[j * n_out + i]`: input j → neuron i.
#[derive(Debug, Clone, Copy)]
pub struct LayerParts<'a> {
    /// Inputs of the layer.
    pub n_in: usize,
    /// Neurons of the layer (class count for a head).
    pub n_out: usize,
    /// Posterior means (or point weights), presynaptic-major.
    pub mu: &'a [f32],
    /// Posterior variances σ², same layout; `None` for a point-estimate model.
    pub var: Option<&'a [f32]>,
}

/// A whole model as given to [`encode`].
#[derive(Debug, Clone, Copy)]
pub struct ModelParts<'a> {
    /// Neuron parameters shared by all layers.
    pub params: NeuronParams,
    /// Trunk layers, input first.
    pub layers: &'a [LayerParts<'a>],
    /// One head per task; `n_out` is the task's class count.
    pub heads: &'a [LayerParts<'a>],
}

/// Why bytes are not a usable model. Every malformed input maps to one of these; decoding never panics.
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// Fewer bytes than a header and a CRC.
    Truncated,
    /// The first four bytes are not `"PSNN"`: not a model file.
    BadMagic,
    /// Format version 0 or newer than this decoder knows.
    UnsupportedVersion(u16),
    /// The CRC-32 does not match: the bytes are corrupted.
    BadCrc,
    /// Unknown numeric tag in the header.
    UnknownNumeric(u8),
    /// The header's reserved byte (offset 7) is not 0: a file of a layout this decoder does not know.
    ReservedByte(u8),
    /// The postcard body does not parse (cut short or garbled).
    Malformed,
    /// A version-2 pad field is longer than 3 bytes, not zero, or does not align its array.
    BadPadding,
    /// Bytes left over between the body and the CRC.
    TrailingBytes,
    /// Zero trunk layers or zero heads.
    Empty,
    /// More than [`MAX_LAYERS`] trunk layers or [`MAX_HEADS`] heads.
    TooManyLayers,
    /// A layer's `n_in` is not the previous layer's `n_out` (or a width is zero).
    ShapeMismatch,
    /// A weight or variance array has the wrong byte length for its shape.
    BadLength,
    /// Neuron parameters outside the numeric contract ([`NeuronParams::is_valid`]; fixed models: τ
    /// outside `[0, 1]`, σ₀ or σ_floor negative).
    InvalidParams,
    /// A weight or variance outside the numeric contract (f32 models: NaN, ±∞, `|w| > 2¹⁶`, `σ² < 0` or
    /// `σ² > 2¹⁶`), or a fixed shift out of range.
    InvalidValue,
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DecodeError::Truncated => f.write_str("model bytes truncated"),
            DecodeError::BadMagic => f.write_str("not a psnn model (bad magic)"),
            DecodeError::UnsupportedVersion(v) => {
                write!(
                    f,
                    "model format version {v} is not supported (this build reads 1..={FORMAT_VERSION})"
                )
            }
            DecodeError::BadCrc => f.write_str("model CRC-32 mismatch (corrupted bytes)"),
            DecodeError::UnknownNumeric(t) => write!(f, "unknown numeric tag {t}"),
            DecodeError::ReservedByte(b) => {
                write!(
                    f,
                    "reserved header byte is {b}, not 0 (unknown file layout)"
                )
            }
            DecodeError::Malformed => f.write_str("model body malformed"),
            DecodeError::BadPadding => f.write_str("model array padding invalid"),
            DecodeError::TrailingBytes => f.write_str("trailing bytes after model body"),
            DecodeError::Empty => f.write_str("model has no layers or no heads"),
            DecodeError::TooManyLayers => {
                f.write_str("model has more layers or heads than supported")
            }
            DecodeError::ShapeMismatch => f.write_str("layer shapes do not chain"),
            DecodeError::BadLength => f.write_str("weight array length does not match its shape"),
            DecodeError::InvalidParams => f.write_str("invalid neuron parameters"),
            DecodeError::InvalidValue => {
                f.write_str("weight or variance outside the numeric contract, or bad scale")
            }
        }
    }
}

impl core::error::Error for DecodeError {}

/// Neuron parameters in Q16.16 (the fixed path's view of [`NeuronParams`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FixedParams {
    /// τ.
    pub tau: I16F16,
    /// V_th.
    pub v_th: I16F16,
    /// λ.
    pub lambda: I16F16,
    /// σ₀.
    pub base_sigma: I16F16,
    /// σ_floor.
    pub sigma_floor: I16F16,
}

#[derive(Deserialize)]
struct BodyHead {
    params: [u32; 5],
    n_layers: u8,
    n_heads: u8,
}

/// A layer record of format version 1.
#[derive(Deserialize)]
struct LayerWireV1<'a> {
    n_in: u32,
    n_out: u32,
    shift: u8,
    var_e0: u8,
    mu: &'a [u8],
    #[serde(borrow)]
    var: Option<&'a [u8]>,
}

/// An array of format version 2: zero padding, then the array, starting 4-aligned in the file.
#[derive(Deserialize)]
struct PaddedWire<'a> {
    pad: &'a [u8],
    data: &'a [u8],
}

/// A layer record of format version 2.
#[derive(Deserialize)]
struct LayerWireV2<'a> {
    n_in: u32,
    n_out: u32,
    shift: u8,
    var_e0: u8,
    #[serde(borrow)]
    mu: PaddedWire<'a>,
    #[serde(borrow)]
    var: Option<PaddedWire<'a>>,
}

impl<'a> PaddedWire<'a> {
    /// The array, if its padding is valid: ≤ 3 zero bytes that put it 4-aligned relative to `file`.
    fn data(&self, file: &[u8]) -> Result<&'a [u8], DecodeError> {
        // Offsets inside `file` by address difference (the body is borrowed from it); no unsafe.
        let offset = (self.data.as_ptr() as usize).wrapping_sub(file.as_ptr() as usize);
        if self.pad.len() > 3 || self.pad.iter().any(|&b| b != 0) || !offset.is_multiple_of(4) {
            return Err(DecodeError::BadPadding);
        }
        Ok(self.data)
    }
}

/// A decoded model borrowing its weights from the byte slice (e.g. `include_bytes!` in flash).
#[derive(Debug, Clone)]
pub struct Model<'a> {
    numeric: Numeric,
    params: [u32; 5],
    layers: [LayerView<'a>; MAX_LAYERS],
    n_layers: usize,
    heads: [LayerView<'a>; MAX_HEADS],
    n_heads: usize,
}

/// The model with no layers and no heads (what an unloaded engine points at).
pub(crate) static EMPTY_MODEL: Model<'static> = Model::empty();

impl<'a> Model<'a> {
    /// Decode and validate a model. Checks, in order: length, magic, version, CRC-32, body, shapes, values.
    pub fn decode(bytes: &'a [u8]) -> Result<Model<'a>, DecodeError> {
        let mut model = Model::empty();
        model.decode_in_place(bytes)?;
        Ok(model)
    }

    /// A model with no layers and no heads: storage for [`Model::decode_in_place`].
    #[must_use]
    pub const fn empty() -> Model<'static> {
        Model {
            numeric: Numeric::F32,
            params: [0; 5],
            layers: [LayerView::EMPTY; MAX_LAYERS],
            n_layers: 0,
            heads: [LayerView::EMPTY; MAX_HEADS],
            n_heads: 0,
        }
    }

    /// [`Model::decode`] into `self`, so that the model (≈ 370 bytes of layer views) is written where it
    /// stays instead of being built in a temporary and moved (it matters on a microcontroller's stack).
    /// On error `self` is left empty (no layers, no heads), never half-decoded.
    /// Not inlined: postcard's temporaries stay in this frame instead of the caller's.
    #[inline(never)]
    pub fn decode_in_place(&mut self, bytes: &'a [u8]) -> Result<(), DecodeError> {
        // Counts first: views beyond them are never read, so resetting two fields empties the model.
        self.n_layers = 0;
        self.n_heads = 0;
        let r = self.decode_body(bytes);
        if r.is_err() {
            self.n_layers = 0;
            self.n_heads = 0;
        }
        r
    }

    fn decode_body(&mut self, bytes: &'a [u8]) -> Result<(), DecodeError> {
        if bytes.len() < HEADER_LEN + 4 {
            return Err(DecodeError::Truncated);
        }
        let (head, rest) = bytes.split_at(HEADER_LEN);
        if head.get(..4) != Some(&MAGIC[..]) {
            return Err(DecodeError::BadMagic);
        }
        let version = u16::from_le_bytes([head[4], head[5]]);
        if version == 0 || version > FORMAT_VERSION {
            return Err(DecodeError::UnsupportedVersion(version));
        }
        let (body, crc_bytes) = rest.split_at(rest.len() - 4);
        let stored = u32::from_le_bytes([crc_bytes[0], crc_bytes[1], crc_bytes[2], crc_bytes[3]]);
        if crc32(&bytes[..bytes.len() - 4]) != stored {
            return Err(DecodeError::BadCrc);
        }
        let numeric = match head[6] {
            0 => Numeric::F32,
            1 => Numeric::Fixed,
            t => return Err(DecodeError::UnknownNumeric(t)),
        };
        if head[7] != 0 {
            return Err(DecodeError::ReservedByte(head[7]));
        }
        let (bh, mut body): (BodyHead, &[u8]) =
            postcard::take_from_bytes(body).map_err(|_| DecodeError::Malformed)?;
        let n_layers = usize::from(bh.n_layers);
        let n_heads = usize::from(bh.n_heads);
        if n_layers == 0 || n_heads == 0 {
            return Err(DecodeError::Empty);
        }
        if n_layers > MAX_LAYERS || n_heads > MAX_HEADS {
            return Err(DecodeError::TooManyLayers);
        }
        self.numeric = numeric;
        self.params = bh.params;
        self.check_params()?;
        for k in 0..n_layers + n_heads {
            let view = if version == 1 {
                let (w, rest): (LayerWireV1<'a>, &'a [u8]) =
                    postcard::take_from_bytes(body).map_err(|_| DecodeError::Malformed)?;
                body = rest;
                LayerView::from_wire(numeric, w.n_in, w.n_out, w.shift, w.var_e0, w.mu, w.var)?
            } else {
                let (w, rest): (LayerWireV2<'a>, &'a [u8]) =
                    postcard::take_from_bytes(body).map_err(|_| DecodeError::Malformed)?;
                body = rest;
                let var = w.var.map(|v| v.data(bytes)).transpose()?;
                let mu = w.mu.data(bytes)?;
                LayerView::from_wire(numeric, w.n_in, w.n_out, w.shift, w.var_e0, mu, var)?
            };
            let slot = if k < n_layers {
                self.layers.get_mut(k)
            } else {
                self.heads.get_mut(k - n_layers)
            };
            *slot.ok_or(DecodeError::TooManyLayers)? = view;
        }
        if !body.is_empty() {
            return Err(DecodeError::TrailingBytes);
        }
        self.n_layers = n_layers;
        self.n_heads = n_heads;
        self.check_shapes()
    }

    fn check_params(&self) -> Result<(), DecodeError> {
        let ok = match self.numeric {
            Numeric::F32 => self.params().is_valid(),
            Numeric::Fixed => {
                let q = self.fixed_params();
                (0..=1 << 16).contains(&q.tau.to_bits()) && q.base_sigma >= 0 && q.sigma_floor >= 0
            }
        };
        if ok {
            Ok(())
        } else {
            Err(DecodeError::InvalidParams)
        }
    }

    fn check_shapes(&self) -> Result<(), DecodeError> {
        let mut width = self.n_inputs();
        for l in self.layers() {
            if l.n_in() != width {
                return Err(DecodeError::ShapeMismatch);
            }
            width = l.n_out();
        }
        if self.heads().iter().any(|h| h.n_in() != width) {
            return Err(DecodeError::ShapeMismatch);
        }
        Ok(())
    }

    /// The file's numeric representation.
    #[must_use]
    pub fn numeric(&self) -> Numeric {
        self.numeric
    }

    /// Neuron parameters as f32 (converted from Q16.16 for a fixed model).
    #[must_use]
    pub fn params(&self) -> NeuronParams {
        let p = self.params;
        let f = |b: u32| match self.numeric {
            Numeric::F32 => f32::from_bits(b),
            Numeric::Fixed => I16F16::from_bits(b as i32).to_num::<f32>(),
        };
        NeuronParams {
            tau: f(p[0]),
            v_th: f(p[1]),
            lambda: f(p[2]),
            base_sigma: f(p[3]),
            sigma_floor: f(p[4]),
        }
    }

    /// Neuron parameters in Q16.16 (meaningful for a [`Numeric::Fixed`] model; zero-cost, no float).
    #[must_use]
    pub fn fixed_params(&self) -> FixedParams {
        let q = |b: u32| I16F16::from_bits(b as i32);
        FixedParams {
            tau: q(self.params[0]),
            v_th: q(self.params[1]),
            lambda: q(self.params[2]),
            base_sigma: q(self.params[3]),
            sigma_floor: q(self.params[4]),
        }
    }

    /// Trunk layers, input first.
    #[must_use]
    pub fn layers(&self) -> &[LayerView<'a>] {
        self.layers.get(..self.n_layers).unwrap_or(&[])
    }

    /// Task heads, in task order.
    #[must_use]
    pub fn heads(&self) -> &[LayerView<'a>] {
        self.heads.get(..self.n_heads).unwrap_or(&[])
    }

    /// Number of inputs of the network (channels).
    #[must_use]
    pub fn n_inputs(&self) -> usize {
        self.layers().first().map_or(0, LayerView::n_in)
    }
}

#[cfg(test)]
mod tests;
