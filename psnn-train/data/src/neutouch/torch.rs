//! Reading a float32 tensor saved by `torch.save`, in both container formats:
//! - the zip format (torch ≥ 1.6): `<name>/data.pkl` plus one stored entry `<name>/data/<key>` per storage;
//! - the legacy format (torch < 1.6, or `_use_new_zipfile_serialization=False`): five concatenated
//!   pickles (magic number, protocol version, system info, the object, the storage keys) followed by
//!   each storage as an i64 element count and the raw little-endian elements.
//!
//! In both, the object is `torch._utils._rebuild_tensor_v2(<persistent id ('storage', type, key,
//! location, numel, ...)>, offset, size, stride, ...)`.

use std::io::Read;

use super::pickle::{self, Value};

/// Magic number at the start of a legacy torch file (0x1950a86a20f9469cfc6c, little-endian).
const LEGACY_MAGIC: [u8; 10] = [0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19];

/// A dense tensor read from a torch file, in C order.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// What the pickle says about the tensor.
struct TensorRef {
    storage_type: String,
    key: String,
    offset: usize,
    size: Vec<usize>,
    stride: Vec<usize>,
}

/// Read a float32 tensor from the bytes of a `.pt` file (either format). Errors are plain
/// descriptions (a wrong element type starts with `dtype: `); the caller adds the file name.
pub fn read_tensor(bytes: &[u8]) -> Result<Tensor, String> {
    if bytes.starts_with(b"PK\x03\x04") {
        read_zip(bytes)
    } else if bytes.starts_with(b"\x80") {
        read_legacy(bytes)
    } else {
        Err("neither a torch zip archive nor a legacy torch pickle".into())
    }
}

type Archive<'a> = zip::ZipArchive<std::io::Cursor<&'a [u8]>>;

fn read_zip(bytes: &[u8]) -> Result<Tensor, String> {
    let mut zip =
        Archive::new(std::io::Cursor::new(bytes)).map_err(|e| format!("bad zip archive: {e}"))?;
    let pkl_name = zip
        .file_names()
        .filter_map(|n| n.ok().map(|n| n.into_owned()))
        .find(|n| n.ends_with("/data.pkl") || n == "data.pkl")
        .ok_or("zip archive without data.pkl (not written by torch.save?)")?;
    let prefix = pkl_name.trim_end_matches("data.pkl").to_string();
    let pkl = read_entry(&mut zip, &pkl_name)?;
    let mut pos = 0;
    let obj = pickle::read(&pkl, &mut pos).map_err(|e| format!("{pkl_name}: {e}"))?;
    let t = tensor_ref(&obj)?;
    check_dtype(&t)?;
    let raw = read_entry(&mut zip, &format!("{prefix}data/{}", t.key))?;
    gather(&t, &raw)
}

fn read_entry(zip: &mut Archive<'_>, name: &str) -> Result<Vec<u8>, String> {
    let mut f = zip
        .by_name(name)
        .map_err(|e| format!("zip entry {name}: {e}"))?;
    let mut out = Vec::with_capacity(f.size() as usize);
    f.read_to_end(&mut out)
        .map_err(|e| format!("zip entry {name}: {e}"))?;
    Ok(out)
}

fn read_legacy(bytes: &[u8]) -> Result<Tensor, String> {
    let mut pos = 0;
    let magic = pickle::read(bytes, &mut pos).map_err(|e| format!("legacy header: {e}"))?;
    if magic != Value::BigInt(LEGACY_MAGIC.to_vec()) {
        return Err("not a torch file (wrong magic number)".into());
    }
    let version = pickle::read(bytes, &mut pos).map_err(|e| format!("legacy header: {e}"))?;
    if version != Value::Int(1001) {
        return Err(format!(
            "unsupported legacy torch protocol {version:?} (expected 1001)"
        ));
    }
    let sys_info = pickle::read(bytes, &mut pos).map_err(|e| format!("legacy sys_info: {e}"))?;
    if let Value::Dict(items) = &sys_info {
        let big_endian = items
            .iter()
            .any(|(k, v)| *k == Value::Str("little_endian".into()) && *v == Value::Bool(false));
        if big_endian {
            return Err("big-endian torch files are not supported".into());
        }
    }
    let obj = pickle::read(bytes, &mut pos).map_err(|e| format!("legacy object: {e}"))?;
    let t = tensor_ref(&obj)?;
    check_dtype(&t)?;
    let keys =
        match pickle::read(bytes, &mut pos).map_err(|e| format!("legacy storage keys: {e}"))? {
            Value::List(k) => k,
            other => return Err(format!("storage key list expected, found {other:?}")),
        };
    // Storages follow in key order, each as i64 numel + raw data. Only float storages can be
    // skipped safely here (the element size of the others is not needed: one tensor, one storage).
    for k in keys {
        let key = match k {
            Value::Str(s) => s,
            other => return Err(format!("storage key must be a string, found {other:?}")),
        };
        let head = bytes.get(pos..pos + 8).ok_or("truncated storage header")?;
        let numel = i64::from_le_bytes(head.try_into().map_err(|_| "bad storage header")?);
        let numel = usize::try_from(numel).map_err(|_| "negative storage size")?;
        pos += 8;
        let len = numel.checked_mul(4).ok_or("storage size overflow")?;
        let raw = bytes.get(pos..pos + len).ok_or_else(|| {
            format!(
                "truncated storage {key}: {numel} elements announced, {} bytes left",
                bytes.len() - pos
            )
        })?;
        if key == t.key {
            return gather(&t, raw);
        }
        pos += len;
    }
    Err(format!("storage {} of the tensor is missing", t.key))
}

fn check_dtype(t: &TensorRef) -> Result<(), String> {
    if t.storage_type == "FloatStorage" {
        Ok(())
    } else {
        Err(format!(
            "dtype: expected float32 (torch.FloatStorage), found torch.{}",
            t.storage_type
        ))
    }
}

fn as_usizes(v: &Value, what: &str) -> Result<Vec<usize>, String> {
    match v {
        Value::Tuple(items) | Value::List(items) => items
            .iter()
            .map(|x| match x {
                Value::Int(i) if *i >= 0 => Ok(*i as usize),
                other => Err(format!(
                    "{what}: expected a non-negative int, found {other:?}"
                )),
            })
            .collect(),
        other => Err(format!("{what}: expected a tuple, found {other:?}")),
    }
}

fn tensor_ref(obj: &Value) -> Result<TensorRef, String> {
    let (f, args) = match obj {
        Value::Call(f, args) => (f.as_ref(), args.as_ref()),
        other => {
            return Err(format!(
                "the file does not hold a single tensor (found {})",
                describe(other)
            ))
        }
    };
    match f {
        Value::Global(m, n) if m == "torch._utils" && n == "_rebuild_tensor_v2" => {}
        Value::Global(m, n) => {
            return Err(format!(
                "the file holds a {m}.{n}(...) object, not a plain tensor"
            ))
        }
        other => return Err(format!("unexpected pickle object {}", describe(other))),
    }
    let args = match args {
        Value::Tuple(a) if a.len() >= 4 => a,
        _ => return Err("_rebuild_tensor_v2 with too few arguments".into()),
    };
    let pid = match &args[0] {
        Value::PersistentId(p) => match p.as_ref() {
            Value::Tuple(t) if t.len() >= 3 => t,
            _ => return Err("malformed storage persistent id".into()),
        },
        _ => return Err("tensor storage is not a persistent reference".into()),
    };
    let storage_type = match &pid[1] {
        Value::Global(_, n) => n.clone(),
        other => return Err(format!("storage type expected, found {other:?}")),
    };
    let key = match &pid[2] {
        Value::Str(s) => s.clone(),
        other => return Err(format!("storage key expected, found {other:?}")),
    };
    let offset = match &args[1] {
        Value::Int(i) if *i >= 0 => *i as usize,
        other => return Err(format!("storage offset expected, found {other:?}")),
    };
    Ok(TensorRef {
        storage_type,
        key,
        offset,
        size: as_usizes(&args[2], "tensor size")?,
        stride: as_usizes(&args[3], "tensor stride")?,
    })
}

fn describe(v: &Value) -> String {
    match v {
        Value::Dict(_) => "a dict".into(),
        Value::List(_) => "a list".into(),
        Value::Tuple(_) => "a tuple".into(),
        Value::Build(o, _) => format!("an object built from {}", describe(o)),
        Value::Call(f, _) => format!("a call of {}", describe(f)),
        Value::Global(m, n) => format!("{m}.{n}"),
        other => format!("{other:?}"),
    }
}

/// Copy the (possibly strided) tensor out of its f32 storage bytes into a C-order vector.
fn gather(t: &TensorRef, raw: &[u8]) -> Result<Tensor, String> {
    if t.size.len() != t.stride.len() {
        return Err("size and stride have different lengths".into());
    }
    let n_storage = raw.len() / 4;
    let numel: usize = t.size.iter().product();
    if numel > 0 {
        let last = t.offset
            + t.size
                .iter()
                .zip(&t.stride)
                .map(|(s, st)| (s - 1) * st)
                .sum::<usize>();
        if last >= n_storage {
            return Err(format!(
                "tensor reaches element {last} of a {n_storage}-element storage"
            ));
        }
    }
    let at =
        |i: usize| f32::from_le_bytes([raw[4 * i], raw[4 * i + 1], raw[4 * i + 2], raw[4 * i + 3]]);
    let mut data = Vec::with_capacity(numel);
    let mut idx = vec![0usize; t.size.len()];
    for _ in 0..numel {
        let off = t.offset + idx.iter().zip(&t.stride).map(|(i, s)| i * s).sum::<usize>();
        data.push(at(off));
        for d in (0..idx.len()).rev() {
            idx[d] += 1;
            if idx[d] < t.size[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    Ok(Tensor {
        shape: t.size.clone(),
        data,
    })
}
