//! A small reader for the subset of Python's pickle format that `torch.save` writes for a tensor
//! (protocol 2; the few protocol-4 opcodes are accepted too). `serde-pickle` cannot be used here: it
//! does not support persistent ids (`BINPERSID`), which is how torch refers to tensor storages.
//!
//! Globals and `REDUCE` calls are not executed; they are returned as values for the caller to
//! recognise (`torch._utils._rebuild_tensor_v2(...)`).

/// A decoded pickle value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    /// An integer too large for i64 (little-endian two's complement bytes), e.g. torch's magic number.
    BigInt(Vec<u8>),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    Tuple(Vec<Value>),
    List(Vec<Value>),
    Dict(Vec<(Value, Value)>),
    /// `module.name`, not resolved.
    Global(String, String),
    /// `callable(*args)` (REDUCE / NEWOBJ), not executed.
    Call(Box<Value>, Box<Value>),
    /// `obj.__setstate__(state)` (BUILD), not executed.
    Build(Box<Value>, Box<Value>),
    /// A persistent id (torch: a storage reference).
    PersistentId(Box<Value>),
}

/// Decode one pickle starting at `data[*pos]`; on success `*pos` is just past its STOP opcode.
pub fn read(data: &[u8], pos: &mut usize) -> Result<Value, String> {
    let mut stack: Vec<Value> = Vec::new();
    let mut marks: Vec<usize> = Vec::new();
    let mut memo: Vec<Option<Value>> = Vec::new();
    let take = |pos: &mut usize, n: usize| -> Result<&[u8], String> {
        let end = pos
            .checked_add(n)
            .filter(|&e| e <= data.len())
            .ok_or("truncated pickle")?;
        let s = &data[*pos..end];
        *pos = end;
        Ok(s)
    };
    loop {
        let op = *take(pos, 1)?.first().ok_or("truncated pickle")?;
        match op {
            0x80 => {
                take(pos, 1)?; // PROTO
            }
            0x95 => {
                take(pos, 8)?; // FRAME (length only)
            }
            b'.' => {
                return stack
                    .pop()
                    .ok_or_else(|| "STOP with an empty stack".to_string())
            }
            b'N' => stack.push(Value::None),
            0x88 => stack.push(Value::Bool(true)),
            0x89 => stack.push(Value::Bool(false)),
            b'K' => stack.push(Value::Int(take(pos, 1)?[0] as i64)),
            b'M' => {
                let b = take(pos, 2)?;
                stack.push(Value::Int(u16::from_le_bytes([b[0], b[1]]) as i64))
            }
            b'J' => {
                let b = take(pos, 4)?;
                stack.push(Value::Int(
                    i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64
                ))
            }
            0x8a => {
                let n = take(pos, 1)?[0] as usize;
                let b = take(pos, n)?.to_vec();
                stack.push(long_value(b));
            }
            b'G' => {
                let b = take(pos, 8)?;
                stack.push(Value::Float(f64::from_be_bytes(
                    b.try_into().map_err(|_| "bad float")?,
                )))
            }
            b'X' | 0x8c | b'T' | b'U' | b'B' | b'C' => {
                let n = match op {
                    0x8c | b'U' | b'C' => take(pos, 1)?[0] as usize,
                    _ => {
                        let b = take(pos, 4)?;
                        u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize
                    }
                };
                let b = take(pos, n)?.to_vec();
                stack.push(match op {
                    b'B' | b'C' => Value::Bytes(b),
                    _ => Value::Str(String::from_utf8(b).map_err(|_| "string is not UTF-8")?),
                });
            }
            b'c' => {
                let module = read_line(data, pos)?;
                let name = read_line(data, pos)?;
                stack.push(Value::Global(module, name));
            }
            0x93 => {
                let name = stack.pop();
                let module = stack.pop();
                match (module, name) {
                    (Some(Value::Str(m)), Some(Value::Str(n))) => stack.push(Value::Global(m, n)),
                    _ => return Err("STACK_GLOBAL needs two strings".into()),
                }
            }
            b'(' => marks.push(stack.len()),
            b')' => stack.push(Value::Tuple(Vec::new())),
            b']' => stack.push(Value::List(Vec::new())),
            b'}' => stack.push(Value::Dict(Vec::new())),
            b't' => {
                let items = pop_mark(&mut stack, &mut marks)?;
                stack.push(Value::Tuple(items));
            }
            0x85..=0x87 => {
                let n = (op - 0x84) as usize;
                if stack.len() < n {
                    return Err("TUPLEn on a short stack".into());
                }
                let items = stack.split_off(stack.len() - n);
                stack.push(Value::Tuple(items));
            }
            b'a' | b'e' => {
                let items = if op == b'a' {
                    vec![stack.pop().ok_or("APPEND on an empty stack")?]
                } else {
                    pop_mark(&mut stack, &mut marks)?
                };
                match stack.last_mut() {
                    Some(Value::List(l)) => l.extend(items),
                    _ => return Err("APPEND(S) to something that is not a list".into()),
                }
            }
            b's' | b'u' => {
                let items = if op == b's' {
                    let v = stack.pop().ok_or("SETITEM on an empty stack")?;
                    let k = stack.pop().ok_or("SETITEM on an empty stack")?;
                    vec![k, v]
                } else {
                    pop_mark(&mut stack, &mut marks)?
                };
                if items.len() % 2 != 0 {
                    return Err("SETITEMS with an odd number of items".into());
                }
                let mut it = items.into_iter();
                let mut pairs = Vec::new();
                while let (Some(k), Some(v)) = (it.next(), it.next()) {
                    pairs.push((k, v));
                }
                match stack.last_mut() {
                    // A REDUCE'd OrderedDict() is also a mapping.
                    Some(Value::Dict(d)) => d.extend(pairs),
                    Some(Value::Call(_, _)) => {}
                    _ => return Err("SETITEM(S) on something that is not a dict".into()),
                }
            }
            b'R' | 0x81 => {
                let args = stack.pop().ok_or("REDUCE on an empty stack")?;
                let f = stack.pop().ok_or("REDUCE on a short stack")?;
                stack.push(Value::Call(Box::new(f), Box::new(args)));
            }
            b'b' => {
                let state = stack.pop().ok_or("BUILD on an empty stack")?;
                let obj = stack.pop().ok_or("BUILD on a short stack")?;
                stack.push(Value::Build(Box::new(obj), Box::new(state)));
            }
            b'Q' => {
                let id = stack.pop().ok_or("BINPERSID on an empty stack")?;
                stack.push(Value::PersistentId(Box::new(id)));
            }
            b'q' | b'r' | 0x94 => {
                let idx = match op {
                    b'q' => take(pos, 1)?[0] as usize,
                    b'r' => {
                        let b = take(pos, 4)?;
                        u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize
                    }
                    _ => memo.len(),
                };
                let top = stack.last().ok_or("PUT on an empty stack")?.clone();
                if memo.len() <= idx {
                    memo.resize(idx + 1, None);
                }
                memo[idx] = Some(top);
            }
            b'h' | b'j' => {
                let idx = if op == b'h' {
                    take(pos, 1)?[0] as usize
                } else {
                    let b = take(pos, 4)?;
                    u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize
                };
                let v = memo
                    .get(idx)
                    .cloned()
                    .flatten()
                    .ok_or("GET of an unknown memo entry")?;
                stack.push(v);
            }
            b'0' => {
                stack.pop().ok_or("POP on an empty stack")?;
            }
            b'2' => {
                let v = stack.last().ok_or("DUP on an empty stack")?.clone();
                stack.push(v);
            }
            other => {
                return Err(format!(
                    "unsupported pickle opcode 0x{other:02x} at byte {}",
                    *pos - 1
                ))
            }
        }
    }
}

fn read_line(data: &[u8], pos: &mut usize) -> Result<String, String> {
    let rest = &data[*pos..];
    let n = rest
        .iter()
        .position(|&b| b == b'\n')
        .ok_or("unterminated GLOBAL")?;
    let s = String::from_utf8(rest[..n].to_vec()).map_err(|_| "GLOBAL name is not UTF-8")?;
    *pos += n + 1;
    Ok(s)
}

fn pop_mark(stack: &mut Vec<Value>, marks: &mut Vec<usize>) -> Result<Vec<Value>, String> {
    let m = marks.pop().ok_or("no MARK on the stack")?;
    if m > stack.len() {
        return Err("MARK beyond the stack".into());
    }
    Ok(stack.split_off(m))
}

fn long_value(b: Vec<u8>) -> Value {
    if b.is_empty() {
        return Value::Int(0);
    }
    if b.len() <= 8 {
        let neg = b[b.len() - 1] & 0x80 != 0;
        let mut buf = [if neg { 0xff } else { 0 }; 8];
        buf[..b.len()].copy_from_slice(&b);
        return Value::Int(i64::from_le_bytes(buf));
    }
    Value::BigInt(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_a_protocol_2_tuple_with_memo_and_long() {
        // pickle.dumps((1, 'ab', [True, None], 'ab', 2**40, -3), protocol=2); the second 'ab' is memoised
        let data = b"\x80\x02(K\x01X\x02\x00\x00\x00abq\x00]q\x01(\x88Neh\x00\x8a\x06\x00\x00\x00\x00\x00\x01J\xfd\xff\xff\xfftq\x02.";
        let mut pos = 0;
        let v = read(data, &mut pos).unwrap();
        assert_eq!(pos, data.len());
        assert_eq!(
            v,
            Value::Tuple(vec![
                Value::Int(1),
                Value::Str("ab".into()),
                Value::List(vec![Value::Bool(true), Value::None]),
                Value::Str("ab".into()),
                Value::Int(1 << 40),
                Value::Int(-3),
            ])
        );
    }

    #[test]
    fn truncated_and_unknown_input_is_an_error_not_a_panic() {
        let mut pos = 0;
        assert!(read(b"\x80\x02(K", &mut pos).is_err());
        let mut pos = 0;
        assert!(read(b"\x80\x02\xff", &mut pos)
            .unwrap_err()
            .contains("0xff"));
    }
}
