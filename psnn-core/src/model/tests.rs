use super::*;
use crate::testutil::OwnedModel;
use proptest::prelude::*;

fn small(vcl: bool) -> OwnedModel {
    OwnedModel::random(3, &[6, 5, 4], &[3, 2], 1.5, vcl)
}

/// Recompute the trailing CRC after editing a file (to reach the checks behind the CRC).
fn fix_crc(bytes: &mut [u8]) {
    let n = bytes.len() - 4;
    let c = crc32(&bytes[..n]).to_le_bytes();
    bytes[n..].copy_from_slice(&c);
}

#[test]
fn f32_round_trip_is_exact() {
    for vcl in [false, true] {
        let m = small(vcl);
        let bytes = m.encode(Numeric::F32);
        let d = Model::decode(&bytes).unwrap();
        assert_eq!(d.numeric(), Numeric::F32);
        assert_eq!(d.params(), m.params);
        assert_eq!(d.layers().len(), 2);
        assert_eq!(d.heads().len(), 2);
        assert_eq!(d.n_inputs(), 6);
        for (v, o) in d
            .layers()
            .iter()
            .chain(d.heads())
            .zip(m.layers.iter().chain(&m.heads))
        {
            assert_eq!(
                (v.n_in(), v.n_out(), v.has_variance()),
                (o.n_in, o.n_out, vcl)
            );
            let mut mu = std::vec![0.0; o.mu.len()];
            assert_eq!(v.copy_mu_f32(&mut mu), o.mu.len());
            assert_eq!(mu, o.mu);
            if let Some(var) = &o.var {
                let mut got = std::vec![0.0; var.len()];
                v.copy_var_f32(&mut got);
                assert_eq!(&got, var);
            }
        }
    }
}

#[test]
fn fixed_round_trip_within_quantisation() {
    let m = small(true);
    let bytes = m.encode(Numeric::Fixed);
    let d = Model::decode(&bytes).unwrap();
    assert_eq!(d.numeric(), Numeric::Fixed);
    let p = d.params();
    assert!((p.tau - 0.5).abs() < 1e-4 && (p.sigma_floor - 0.01).abs() < 2e-5);
    for (v, o) in d
        .layers()
        .iter()
        .chain(d.heads())
        .zip(m.layers.iter().chain(&m.heads))
    {
        let step = libm::ldexpf(1.0, -i32::from(v.shift()));
        let max = o.mu.iter().fold(0.0f32, |a, w| a.max(w.abs()));
        // The scale uses the 8-bit range: the largest weight needs more than 6 bits.
        assert!(max / step > 63.0 && max / step <= 127.0);
        for (k, &w) in o.mu.iter().enumerate() {
            assert!((v.mu_f32(k) - w).abs() <= step / 2.0 + 1e-7, "weight {k}");
        }
        let var = o.var.as_ref().unwrap();
        let top = var.iter().fold(0.0f32, |a, &s| a.max(s));
        for (k, &s) in var.iter().enumerate() {
            let got = v.var_f32(k);
            if s > top * libm::exp2f(-7.25) {
                // Half-octave codes: within a factor 2^(1/4) (plus float slack).
                let r = got / s;
                assert!(r > 0.8408 && r < 1.1893, "var {k}: {s} -> {got}");
            } else {
                assert!(got <= top * libm::exp2f(-6.9), "small var {k}");
            }
        }
    }
}

#[test]
fn fixed_file_is_compact() {
    // 156->128->128->{20,36,2}: 43,776 weights -> 1 byte each + half a byte of variance code.
    let m = OwnedModel::random(1, &[156, 128, 128], &[20, 36, 2], 2.0, true);
    let bytes = m.encode(Numeric::Fixed);
    assert!(bytes.len() < 43_776 * 3 / 2 + 200, "{} bytes", bytes.len());
    assert!(Model::decode(&bytes).is_ok());
    let pe =
        OwnedModel::random(1, &[156, 128, 128], &[20, 36, 2], 2.0, false).encode(Numeric::Fixed);
    assert!(pe.len() < 43_776 + 200);
}

#[test]
fn header_errors() {
    let bytes = small(false).encode(Numeric::F32);
    assert_eq!(Model::decode(&[]).unwrap_err(), DecodeError::Truncated);
    assert_eq!(
        Model::decode(&bytes[..11]).unwrap_err(),
        DecodeError::Truncated
    );
    let mut b = bytes.clone();
    b[0] = b'X';
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::BadMagic);
    let mut b = bytes.clone();
    b[4] = 3;
    fix_crc(&mut b);
    assert_eq!(
        Model::decode(&b).unwrap_err(),
        DecodeError::UnsupportedVersion(3)
    );
    b[4] = 0;
    fix_crc(&mut b);
    assert_eq!(
        Model::decode(&b).unwrap_err(),
        DecodeError::UnsupportedVersion(0)
    );
    let mut b = bytes.clone();
    b[6] = 7;
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::BadCrc);
    fix_crc(&mut b);
    assert_eq!(
        Model::decode(&b).unwrap_err(),
        DecodeError::UnknownNumeric(7)
    );
    // The reserved byte: 0 in every file (the golden files too); anything else is refused.
    let mut b = bytes.clone();
    b[7] = 1;
    fix_crc(&mut b);
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::ReservedByte(1));
    assert_eq!(GOLDEN_V1[7], 0);
    assert_eq!(GOLDEN_V2[7], 0);
    // A body cut short behind a valid CRC.
    let mut b = bytes[..bytes.len() - 10].to_vec();
    fix_crc(&mut b);
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::Malformed);
    // Extra bytes between body and CRC.
    let mut b = bytes[..bytes.len() - 4].to_vec();
    b.extend_from_slice(&[0, 0, 0, 0, 0]);
    fix_crc(&mut b);
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::TrailingBytes);
    for e in [
        DecodeError::BadCrc,
        DecodeError::UnsupportedVersion(9),
        DecodeError::Malformed,
        DecodeError::ReservedByte(1),
    ] {
        assert!(!std::format!("{e}").is_empty());
    }
}

#[test]
fn every_truncation_is_rejected() {
    for numeric in [Numeric::F32, Numeric::Fixed] {
        let bytes = small(true).encode(numeric);
        for n in 0..bytes.len() {
            assert!(Model::decode(&bytes[..n]).is_err(), "prefix {n}");
        }
    }
}

/// Every single-byte corruption (each position, several patterns) is caught.
#[test]
fn every_single_byte_flip_is_rejected() {
    for numeric in [Numeric::F32, Numeric::Fixed] {
        let bytes = small(true).encode(numeric);
        for pos in 0..bytes.len() {
            for x in [0x01u8, 0x80, 0xFF, 0x5A] {
                let mut b = bytes.clone();
                b[pos] ^= x;
                assert!(Model::decode(&b).is_err(), "pos {pos} xor {x:#x}");
            }
        }
    }
}

#[test]
fn encode_errors() {
    let m = small(false);
    m.with_parts(|p| {
        let mut buf = [0u8; 16];
        let need = encoded_len(p, Numeric::F32);
        assert_eq!(
            encode(p, Numeric::F32, &mut buf),
            Err(EncodeError::BufferTooSmall { needed: need })
        );
        let mut bad = *p;
        bad.heads = &[];
        assert_eq!(
            encode(&bad, Numeric::F32, &mut buf),
            Err(EncodeError::Empty)
        );
        let mut bad = *p;
        bad.params.tau = f32::NAN;
        assert_eq!(
            encode(&bad, Numeric::F32, &mut buf),
            Err(EncodeError::InvalidParams)
        );
        let mut bad = *p;
        let swapped = [p.layers[1], p.layers[0]];
        bad.layers = &swapped;
        assert_eq!(
            encode(&bad, Numeric::F32, &mut buf),
            Err(EncodeError::ShapeMismatch)
        );
        let mut bad = *p;
        let short = [
            LayerParts {
                mu: &p.layers[0].mu[1..],
                ..p.layers[0]
            },
            p.layers[1],
        ];
        bad.layers = &short;
        assert_eq!(
            encode(&bad, Numeric::F32, &mut buf),
            Err(EncodeError::BadLength)
        );
        let nan = [f32::NAN; 30];
        let mut bad = *p;
        let l0 = [
            LayerParts {
                mu: &nan,
                ..p.layers[0]
            },
            p.layers[1],
        ];
        bad.layers = &l0;
        assert_eq!(
            encode(&bad, Numeric::F32, &mut buf),
            Err(EncodeError::InvalidValue)
        );
    });
}

#[test]
fn absurd_shapes_are_errors_not_panics() {
    let huge = [LayerParts {
        n_in: usize::MAX,
        n_out: 3,
        mu: &[],
        var: Some(&[]),
    }];
    let heads = [LayerParts {
        n_in: 3,
        n_out: 1,
        mu: &[0.0; 3],
        var: None,
    }];
    let p = ModelParts {
        params: crate::testutil::PARAMS,
        layers: &huge,
        heads: &heads,
    };
    assert_eq!(encoded_len(&p, Numeric::F32), usize::MAX);
    let mut buf = [0u8; 64];
    assert!(encode(&p, Numeric::Fixed, &mut buf).is_err());
}

#[test]
fn encoding_is_deterministic_and_versioned() {
    let a = small(true).encode(Numeric::Fixed);
    let b = small(true).encode(Numeric::Fixed);
    assert_eq!(a, b);
    assert_eq!(&a[..4], b"PSNN");
    assert_eq!(u16::from_le_bytes([a[4], a[5]]), FORMAT_VERSION);
    assert_eq!(a[6], 1);
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = Model::decode(&bytes);
        let mut b = bytes.clone();
        if b.len() >= 12 {
            // Behind a valid header and CRC, in both format versions (v2 adds the pad fields).
            for version in [1, 2] {
                b[..4].copy_from_slice(b"PSNN");
                b[4] = version;
                b[5] = 0;
                fix_crc(&mut b);
                let _ = Model::decode(&b);
            }
        }
    }

    /// Mutations behind a valid CRC reach the body parser and the shape checks: never a panic,
    /// and whatever decodes runs an engine step without panicking either.
    #[test]
    fn mutated_models_never_panic(pos in 8usize..400, val in any::<u8>(), cut in 0usize..64) {
        let bytes = small(true).encode(Numeric::Fixed);
        let mut b = bytes.clone();
        let p = pos % (b.len() - 4);
        b[p] = val;
        let keep = b.len() - 4 - cut.min(b.len() - 12);
        let mut b = b[..keep].to_vec();
        b.extend_from_slice(&[0; 4]);
        fix_crc(&mut b);
        if let Ok(m) = Model::decode(&b) {
            if let Ok(mut e) = crate::Engine::<fixed::types::I16F16, 4, 64, 64>::new(&m, 0, crate::Mode::Stochastic, 1) {
                let _ = e.step(&[0, 1, 2]);
                let _ = e.prediction();
            }
        }
    }
}

/// A tiny fixed VCL model written by format version 1, byte for byte: a format change that would stop
/// old files from decoding (or change what they mean) fails here.
fn golden_parts<R>(f: impl FnOnce(&ModelParts<'_>) -> R) -> R {
    let mu1 = [0.5f32, -0.25, 0.125, 1.0];
    let var1 = [0.25f32, 0.0, 0.0625, 0.0001];
    let mu2 = [0.75f32, -0.75];
    let layers = [LayerParts {
        n_in: 2,
        n_out: 2,
        mu: &mu1,
        var: Some(&var1),
    }];
    let heads = [LayerParts {
        n_in: 2,
        n_out: 1,
        mu: &mu2,
        var: None,
    }];
    f(&ModelParts {
        params: crate::testutil::PARAMS,
        layers: &layers,
        heads: &heads,
    })
}

#[test]
fn golden_v1_file() {
    let bytes = golden_parts(|p| {
        let mut buf = std::vec![0u8; encode::encoded_len_version(p, Numeric::Fixed, 1)];
        encode::encode_version(p, Numeric::Fixed, 1, &mut buf).unwrap();
        buf
    });
    let golden: &[u8] = &GOLDEN_V1;
    assert_eq!(bytes, golden);
    check_golden_model(golden);
    // Version 2 holds the same model.
    assert_eq!(
        Model::decode(&GOLDEN_V2).unwrap().layers(),
        Model::decode(golden).unwrap().layers()
    );
}

#[test]
fn golden_v2_file() {
    let bytes = golden_parts(|p| {
        let mut buf = std::vec![0u8; encoded_len(p, Numeric::Fixed)];
        assert_eq!(encode(p, Numeric::Fixed, &mut buf), Ok(GOLDEN_V2.len()));
        buf
    });
    let golden: &[u8] = &GOLDEN_V2;
    assert_eq!(bytes, golden);
    check_golden_model(golden);
}

fn check_golden_model(golden: &[u8]) {
    let m = Model::decode(golden).unwrap();
    let l = &m.layers()[0];
    assert_eq!((l.shift(), l.var_e0()), (6, 4));
    assert_eq!(
        [l.mu_f32(0), l.mu_f32(1), l.mu_f32(2), l.mu_f32(3)],
        [0.5, -0.25, 0.125, 1.0]
    );
    // 1e-4 lies more than 7 octaves below the largest variance: code 15 (zero).
    assert_eq!(
        [l.var_f32(0), l.var_f32(1), l.var_f32(2), l.var_f32(3)],
        [0.25, 0.0, 0.0625, 0.0]
    );
    assert_eq!(m.heads()[0].mu_f32(1), -0.75);
}

/// Hand-checked against FORMAT.md: "PSNN", v1, fixed; params τ 0.5 = 32768 (80 80 02), V_th 65536
/// (80 80 04), λ 13107 (b3 66), σ₀ 16384 (80 80 01), floor 655 (8f 05); 1 layer, 1 head; layer 2×2,
/// shift 6, e0 4, μ codes 32 −16 8 64, σ² nibbles (0,15) (4,15); head 2×1, shift 7, μ 96 −96, no σ²; CRC.
const GOLDEN_V1: [u8; 48] = [
    0x50, 0x53, 0x4e, 0x4e, 0x01, 0x00, 0x01, 0x00, 0x80, 0x80, 0x02, 0x80, 0x80, 0x04, 0xb3, 0x66,
    0x80, 0x80, 0x01, 0x8f, 0x05, 0x01, 0x01, 0x02, 0x02, 0x06, 0x04, 0x04, 0x20, 0xf0, 0x08, 0x40,
    0x01, 0x02, 0xf0, 0xf4, 0x02, 0x01, 0x07, 0x00, 0x02, 0x60, 0xa0, 0x00, 0x04, 0xec, 0x07, 0x88,
];

/// Version 2 (FORMAT.md): the v1 bytes with a pad field before each array so that the array starts at
/// a multiple of 4: layer μ pad 3 (data at 32), σ² pad 1 (data at 40), head μ pad 0 (data at 48).
const GOLDEN_V2: [u8; 55] = [
    0x50, 0x53, 0x4e, 0x4e, 0x02, 0x00, 0x01, 0x00, 0x80, 0x80, 0x02, 0x80, 0x80, 0x04, 0xb3, 0x66,
    0x80, 0x80, 0x01, 0x8f, 0x05, 0x01, 0x01, 0x02, 0x02, 0x06, 0x04, 0x03, 0x00, 0x00, 0x00, 0x04,
    0x20, 0xf0, 0x08, 0x40, 0x01, 0x01, 0x00, 0x02, 0xf0, 0xf4, 0x02, 0x01, 0x07, 0x00, 0x00, 0x02,
    0x60, 0xa0, 0x00, 0x88, 0xd2, 0x23, 0x24,
];

/// `decode_in_place` gives the same model as `decode`, and on any error leaves the model empty.
#[test]
fn decode_in_place_matches_decode_and_empties_on_error() {
    let bytes = small(true).encode(Numeric::Fixed);
    let want = Model::decode(&bytes).unwrap();
    let mut m = Model::empty();
    m.decode_in_place(&bytes).unwrap();
    assert_eq!(m.layers(), want.layers());
    assert_eq!(m.heads(), want.heads());
    assert_eq!(m.fixed_params(), want.fixed_params());
    let mut bad = bytes.clone();
    bad[bytes.len() / 2] ^= 1;
    assert_eq!(m.decode_in_place(&bad), Err(DecodeError::BadCrc));
    assert!(m.layers().is_empty() && m.heads().is_empty() && m.n_inputs() == 0);
}

/// Versions 1 and 2 of the same parts decode to the same model (shapes, scales, every value).
#[test]
fn v1_and_v2_hold_the_same_model() {
    for numeric in [Numeric::F32, Numeric::Fixed] {
        for vcl in [false, true] {
            let m = OwnedModel::random(4, &[13, 7, 5], &[3, 1, 6], 1.5, vcl);
            let v1 = m.with_parts(|p| {
                let mut b = std::vec![0u8; encode::encoded_len_version(p, numeric, 1)];
                encode::encode_version(p, numeric, 1, &mut b).unwrap();
                b
            });
            let v2 = m.encode(numeric);
            assert_eq!(u16::from_le_bytes([v1[4], v1[5]]), 1);
            assert_eq!(u16::from_le_bytes([v2[4], v2[5]]), 2);
            let (a, b) = (Model::decode(&v1).unwrap(), Model::decode(&v2).unwrap());
            assert_eq!(a.layers(), b.layers());
            assert_eq!(a.heads(), b.heads());
            assert_eq!(a.fixed_params(), b.fixed_params());
        }
    }
}

/// In a version-2 file every weight and variance array starts at a multiple of 4 from the file start.
#[test]
fn v2_arrays_start_4_aligned() {
    for (k, dims) in [
        [3usize, 1, 1],
        [5, 3, 2],
        [7, 9, 4],
        [33, 17, 3],
        [2, 130, 1],
    ]
    .iter()
    .enumerate()
    {
        for numeric in [Numeric::F32, Numeric::Fixed] {
            let m = OwnedModel::random(k as u64, &dims[..2], &dims[2..], 1.0, k % 2 == 0);
            let bytes = m.encode(numeric);
            let d = Model::decode(&bytes).unwrap();
            for l in d.layers().iter().chain(d.heads()) {
                let (mu, var) = l.raw();
                for a in core::iter::once(mu).chain(var) {
                    let off = a.as_ptr() as usize - bytes.as_ptr() as usize;
                    assert_eq!(off % 4, 0, "{dims:?} {numeric:?}");
                }
            }
        }
    }
}

/// A pad field that is non-zero, too long, or leaves its array misaligned is rejected (behind a valid CRC).
#[test]
fn bad_padding_is_rejected() {
    assert!(Model::decode(&GOLDEN_V2).is_ok());
    // Byte 28 is the first of the layer's three μ pad bytes.
    let mut b = GOLDEN_V2.to_vec();
    b[28] = 1;
    fix_crc(&mut b);
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::BadPadding);
    // Two pad bytes: the μ array moves to offset 31.
    let mut b = GOLDEN_V2.to_vec();
    b[27] = 2;
    b.remove(28);
    fix_crc(&mut b);
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::BadPadding);
    // Seven pad bytes keep the array aligned but exceed the 0..=3 a pad field may hold.
    let mut b = GOLDEN_V2.to_vec();
    b[27] = 7;
    for _ in 0..4 {
        b.insert(28, 0);
    }
    fix_crc(&mut b);
    assert_eq!(Model::decode(&b).unwrap_err(), DecodeError::BadPadding);
    assert!(!std::format!("{}", DecodeError::BadPadding).is_empty());
}
