//! A small, safe pickle reader for the numpy data dance files carry.
//!
//! serde-pickle cannot rebuild numpy arrays, so this is a stack machine limited to the
//! opcodes Python writes for dicts, lists, numbers, strings and numpy arrays (protocols
//! 0-5). It never imports or calls anything: a GLOBAL must be one of an allow-list
//! (numpy's array/dtype/scalar reconstructors, `collections.OrderedDict`), and each of
//! those is interpreted here by hand. Any other global, or any opcode that would build an
//! arbitrary object (INST, OBJ, NEWOBJ, PERSID, EXT), is an error: a hostile pickle
//! cannot execute code, it just fails to load.

use std::collections::HashMap;

/// A decoded pickle value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    List(Vec<Value>),
    Tuple(Vec<Value>),
    /// Insertion-ordered (dict and OrderedDict alike).
    Dict(Vec<(Value, Value)>),
    Array(NdArray),
    Dtype(Dtype),
    /// An allow-listed callable, before it is applied.
    Global(Allowed),
}

/// The only globals a pickle may name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Allowed {
    Reconstruct,
    Ndarray,
    Dtype,
    Scalar,
    FromBuffer,
    OrderedDict,
    /// `_codecs.encode(text, 'latin1')`: how protocol 2 writes bytes.
    CodecsEncode,
}

fn allowed(module: &str, name: &str) -> Option<Allowed> {
    let numpy_core = matches!(module, "numpy.core.multiarray" | "numpy._core.multiarray");
    Some(match (module, name) {
        (_, "_reconstruct") if numpy_core => Allowed::Reconstruct,
        (_, "scalar") if numpy_core => Allowed::Scalar,
        ("numpy", "ndarray") => Allowed::Ndarray,
        ("numpy", "dtype") => Allowed::Dtype,
        ("numpy.core.numeric" | "numpy._core.numeric", "_frombuffer") => Allowed::FromBuffer,
        ("collections", "OrderedDict") => Allowed::OrderedDict,
        ("_codecs", "encode") => Allowed::CodecsEncode,
        _ => return None,
    })
}

/// A numpy dtype the reader understands.
#[derive(Debug, Clone, PartialEq)]
pub struct Dtype {
    /// 'f', 'i', 'u', 'b' or 'O'.
    pub kind: char,
    pub size: usize,
    pub big_endian: bool,
}

/// A numpy array: numeric data as f64, or objects (for `np.save` of pickled objects).
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    pub shape: Vec<usize>,
    pub data: ArrayData,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ArrayData {
    Numbers(Vec<f64>),
    Objects(Vec<Value>),
}

impl NdArray {
    pub fn numbers(&self) -> Option<&[f64]> {
        match &self.data {
            ArrayData::Numbers(v) => Some(v),
            ArrayData::Objects(_) => None,
        }
    }
}

impl Value {
    /// Looks a string key up in a dict.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Dict(items) => items
                .iter()
                .find(|(k, _)| matches!(k, Value::Str(s) if s == key))
                .map(|(_, v)| v),
            _ => None,
        }
    }

    pub fn keys(&self) -> Vec<String> {
        match self {
            Value::Dict(items) => items
                .iter()
                .filter_map(|(k, _)| match k {
                    Value::Str(s) => Some(s.clone()),
                    _ => None,
                })
                .collect(),
            _ => Vec::new(),
        }
    }

    pub fn as_array(&self) -> Option<&NdArray> {
        match self {
            Value::Array(a) => Some(a),
            _ => None,
        }
    }

    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            Value::Array(a) if a.shape.iter().product::<usize>() == 1 => {
                a.numbers()?.first().copied()
            }
            _ => None,
        }
    }

    fn type_name(&self) -> &'static str {
        match self {
            Value::None => "None",
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::Bytes(_) => "bytes",
            Value::List(_) => "list",
            Value::Tuple(_) => "tuple",
            Value::Dict(_) => "dict",
            Value::Array(_) => "ndarray",
            Value::Dtype(_) => "dtype",
            Value::Global(_) => "global",
        }
    }
}

/// Stack entry: a value or a MARK.
enum Slot {
    Mark,
    V(Value),
}

struct Machine<'a> {
    data: &'a [u8],
    pos: usize,
    stack: Vec<Slot>,
    memo: HashMap<u32, Value>,
}

/// Memo and container limits: a dance file needs a few hundred entries.
const MAX_MEMO: usize = 1 << 20;
const MAX_STACK: usize = 1 << 20;

/// Parses a pickle into a [`Value`]. Errors say which opcode or global was refused.
pub fn parse(data: &[u8]) -> Result<Value, String> {
    let mut m = Machine {
        data,
        pos: 0,
        stack: Vec::new(),
        memo: HashMap::new(),
    };
    m.run()
}

impl<'a> Machine<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if n > self.data.len() - self.pos {
            return Err(format!("truncated: needs {n} bytes at offset {}", self.pos));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<u32, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self) -> Result<u64, String> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().map_err(|_| "truncated")?))
    }

    fn line(&mut self) -> Result<&'a str, String> {
        let rest = &self.data[self.pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or("truncated: unterminated text line")?;
        self.pos += end + 1;
        std::str::from_utf8(&rest[..end])
            .map_err(|_| "text opcode argument is not UTF-8".to_string())
    }

    fn push(&mut self, v: Value) -> Result<(), String> {
        if self.stack.len() >= MAX_STACK {
            return Err("stack too deep".into());
        }
        self.stack.push(Slot::V(v));
        Ok(())
    }

    fn pop(&mut self) -> Result<Value, String> {
        match self.stack.pop() {
            Some(Slot::V(v)) => Ok(v),
            Some(Slot::Mark) => Err("unexpected MARK on the stack".into()),
            None => Err("stack underflow".into()),
        }
    }

    fn top_mut(&mut self) -> Result<&mut Value, String> {
        match self.stack.last_mut() {
            Some(Slot::V(v)) => Ok(v),
            _ => Err("stack underflow".into()),
        }
    }

    fn pop_mark(&mut self) -> Result<Vec<Value>, String> {
        let mut items = Vec::new();
        loop {
            match self.stack.pop() {
                Some(Slot::Mark) => break,
                Some(Slot::V(v)) => items.push(v),
                None => return Err("missing MARK".into()),
            }
        }
        items.reverse();
        Ok(items)
    }

    fn memo_put(&mut self, idx: u32) -> Result<(), String> {
        if self.memo.len() >= MAX_MEMO {
            return Err("memo too large".into());
        }
        let v = match self.stack.last() {
            Some(Slot::V(v)) => v.clone(),
            _ => return Err("PUT with an empty stack".into()),
        };
        self.memo.insert(idx, v);
        Ok(())
    }

    fn memo_get(&mut self, idx: u32) -> Result<(), String> {
        let v = self
            .memo
            .get(&idx)
            .cloned()
            .ok_or_else(|| format!("GET of unknown memo entry {idx}"))?;
        self.push(v)
    }

    fn global(&mut self, module: &str, name: &str) -> Result<(), String> {
        match allowed(module, name) {
            Some(g) => self.push(Value::Global(g)),
            None => Err(format!(
                "refused global {module}.{name} (only numpy arrays, dtypes, scalars and OrderedDict are allowed)"
            )),
        }
    }

    fn run(&mut self) -> Result<Value, String> {
        loop {
            let op = self.u8()?;
            // STOP is the only opcode that ends the loop, so it stays here; every other
            // opcode is dispatched by group.
            if op == b'.' {
                return self.pop();
            }
            self.step(op)?;
        }
    }

    /// Dispatches one opcode (other than STOP) to the method for its group. Opcodes
    /// that would build arbitrary objects, and unknown ones, are refused here.
    fn step(&mut self, op: u8) -> Result<(), String> {
        match op {
            0x80 | 0x95 | b'(' | b'0' | b'1' | b'2' => self.framing_op(op),
            b'N' | 0x88 | 0x89 | b'J' | b'K' | b'M' | 0x8a | 0x8b | b'I' | b'L' | b'G' | b'F' => {
                self.number_op(op)
            }
            0x8c | b'X' | 0x8d | b'V' | b'C' | b'B' | 0x8e | 0x96 | b'U' | b'T' => self.text_op(op),
            b'}' | b']' | b')' | b't' | b'l' | b'd' | 0x85..=0x87 => self.container_op(op),
            b'a' | b'e' | b's' | b'u' => self.append_op(op),
            b'q' | b'r' | b'p' | 0x94 | b'h' | b'j' | b'g' => self.memo_op(op),
            b'c' | 0x93 | b'R' | b'b' => self.object_op(op),
            0x81 | 0x92 | b'i' | b'o' | b'P' | b'Q' | 0x82..=0x84 => Err(format!(
                "refused opcode 0x{op:02x} (builds arbitrary objects)"
            )),
            _ => Err(format!(
                "unknown or unsupported opcode 0x{op:02x} at offset {}",
                self.pos - 1
            )),
        }
    }

    /// Protocol header, frame and stack-manipulation opcodes (MARK, POP, POP_MARK, DUP).
    fn framing_op(&mut self, op: u8) -> Result<(), String> {
        match op {
            0x80 => {
                let proto = self.u8()?;
                if proto > 5 {
                    return Err(format!("unsupported pickle protocol {proto}"));
                }
            }
            0x95 => {
                self.u64()?;
            }
            b'(' => self.stack.push(Slot::Mark),
            b'0' => {
                self.stack.pop().ok_or("stack underflow")?;
            }
            b'1' => {
                self.pop_mark()?;
            }
            b'2' => {
                let v = match self.stack.last() {
                    Some(Slot::V(v)) => v.clone(),
                    _ => return Err("DUP with an empty stack".into()),
                };
                self.push(v)?;
            }
            _ => unreachable!("opcode 0x{op:02x} is not a framing opcode"),
        }
        Ok(())
    }

    /// Opcodes that push None, a bool, an integer or a float.
    fn number_op(&mut self, op: u8) -> Result<(), String> {
        match op {
            b'N' => self.push(Value::None)?,
            0x88 => self.push(Value::Bool(true))?,
            0x89 => self.push(Value::Bool(false))?,
            b'J' => {
                let v = self.u32()? as i32;
                self.push(Value::Int(i64::from(v)))?
            }
            b'K' => {
                let v = self.u8()?;
                self.push(Value::Int(i64::from(v)))?
            }
            b'M' => {
                let b = self.take(2)?;
                self.push(Value::Int(i64::from(u16::from_le_bytes([b[0], b[1]]))))?
            }
            0x8a | 0x8b => {
                let n = if op == 0x8a {
                    usize::from(self.u8()?)
                } else {
                    self.u32()? as usize
                };
                if n > 8 {
                    return Err(format!("integer of {n} bytes is too large"));
                }
                let b = self.take(n)?;
                let mut buf = if b.last().is_some_and(|&x| x & 0x80 != 0) {
                    [0xffu8; 8]
                } else {
                    [0u8; 8]
                };
                buf[..n].copy_from_slice(b);
                self.push(Value::Int(i64::from_le_bytes(buf)))?
            }
            b'I' | b'L' => {
                let s = self.line()?.trim_end_matches('L');
                let v = match s {
                    "00" => Value::Bool(false),
                    "01" => Value::Bool(true),
                    _ => Value::Int(s.parse().map_err(|_| format!("bad integer {s:?}"))?),
                };
                self.push(v)?
            }
            b'G' => {
                let b = self.take(8)?;
                self.push(Value::Float(f64::from_be_bytes(
                    b.try_into().map_err(|_| "truncated")?,
                )))?
            }
            b'F' => {
                let s = self.line()?;
                self.push(Value::Float(
                    s.parse().map_err(|_| format!("bad float {s:?}"))?,
                ))?
            }
            _ => unreachable!("opcode 0x{op:02x} is not a number opcode"),
        }
        Ok(())
    }

    /// Opcodes that push a string or a byte string.
    fn text_op(&mut self, op: u8) -> Result<(), String> {
        match op {
            0x8c | b'X' | 0x8d => {
                let n = match op {
                    0x8c => usize::from(self.u8()?),
                    b'X' => self.u32()? as usize,
                    _ => usize::try_from(self.u64()?).map_err(|_| "string too long")?,
                };
                let b = self.take(n)?;
                let s = std::str::from_utf8(b).map_err(|_| "string is not UTF-8")?;
                self.push(Value::Str(s.to_string()))?
            }
            b'V' => {
                let s = self.line()?.to_string();
                self.push(Value::Str(s))?
            }
            b'C' | b'B' | 0x8e | 0x96 | b'U' | b'T' => {
                let n = match op {
                    b'C' | b'U' => usize::from(self.u8()?),
                    b'B' | b'T' => self.u32()? as usize,
                    _ => usize::try_from(self.u64()?).map_err(|_| "bytes too long")?,
                };
                let b = self.take(n)?.to_vec();
                // Python 2 str (U/T): numpy array payloads; keep bytes, decode if text.
                let v = if matches!(op, b'U' | b'T') {
                    match String::from_utf8(b.clone()) {
                        Ok(s) if s.chars().all(|c| !c.is_control()) => Value::Str(s),
                        _ => Value::Bytes(b),
                    }
                } else {
                    Value::Bytes(b)
                };
                self.push(v)?
            }
            _ => unreachable!("opcode 0x{op:02x} is not a text opcode"),
        }
        Ok(())
    }

    /// Opcodes that push a new dict, list or tuple (empty, from a MARK, or of 1-3 items).
    fn container_op(&mut self, op: u8) -> Result<(), String> {
        match op {
            b'}' => self.push(Value::Dict(Vec::new()))?,
            b']' => self.push(Value::List(Vec::new()))?,
            b')' => self.push(Value::Tuple(Vec::new()))?,
            b't' => {
                let items = self.pop_mark()?;
                self.push(Value::Tuple(items))?
            }
            b'l' => {
                let items = self.pop_mark()?;
                self.push(Value::List(items))?
            }
            b'd' => {
                let items = self.pop_mark()?;
                self.push(pairs_to_dict(items)?)?
            }
            0x85..=0x87 => {
                let n = usize::from(op - 0x84);
                let mut items = Vec::with_capacity(n);
                for _ in 0..n {
                    items.push(self.pop()?);
                }
                items.reverse();
                self.push(Value::Tuple(items))?
            }
            _ => unreachable!("opcode 0x{op:02x} is not a container opcode"),
        }
        Ok(())
    }

    /// Opcodes that add items to the list or dict on top of the stack.
    fn append_op(&mut self, op: u8) -> Result<(), String> {
        match op {
            b'a' => {
                let v = self.pop()?;
                match self.top_mut()? {
                    Value::List(l) => l.push(v),
                    other => return Err(format!("APPEND to a {}", other.type_name())),
                }
            }
            b'e' => {
                let items = self.pop_mark()?;
                match self.top_mut()? {
                    Value::List(l) => l.extend(items),
                    other => return Err(format!("APPENDS to a {}", other.type_name())),
                }
            }
            b's' => {
                let v = self.pop()?;
                let k = self.pop()?;
                match self.top_mut()? {
                    Value::Dict(d) => d.push((k, v)),
                    other => return Err(format!("SETITEM on a {}", other.type_name())),
                }
            }
            b'u' => {
                let items = self.pop_mark()?;
                let Value::Dict(new) = pairs_to_dict(items)? else {
                    return Err("SETITEMS".into());
                };
                match self.top_mut()? {
                    Value::Dict(d) => d.extend(new),
                    other => return Err(format!("SETITEMS on a {}", other.type_name())),
                }
            }
            _ => unreachable!("opcode 0x{op:02x} is not an append opcode"),
        }
        Ok(())
    }

    /// Memo PUT and GET opcodes, in their text, 1-byte, 4-byte and MEMOIZE forms.
    fn memo_op(&mut self, op: u8) -> Result<(), String> {
        match op {
            b'q' => {
                let i = u32::from(self.u8()?);
                self.memo_put(i)?
            }
            b'r' => {
                let i = self.u32()?;
                self.memo_put(i)?
            }
            b'p' => {
                let s = self.line()?;
                let i = s.parse().map_err(|_| format!("bad PUT index {s:?}"))?;
                self.memo_put(i)?
            }
            0x94 => {
                let i = u32::try_from(self.memo.len()).map_err(|_| "memo too large")?;
                self.memo_put(i)?
            }
            b'h' => {
                let i = u32::from(self.u8()?);
                self.memo_get(i)?
            }
            b'j' => {
                let i = self.u32()?;
                self.memo_get(i)?
            }
            b'g' => {
                let s = self.line()?;
                let i = s.parse().map_err(|_| format!("bad GET index {s:?}"))?;
                self.memo_get(i)?
            }
            _ => unreachable!("opcode 0x{op:02x} is not a memo opcode"),
        }
        Ok(())
    }

    /// GLOBAL, STACK_GLOBAL, REDUCE and BUILD: only allow-listed globals get here.
    fn object_op(&mut self, op: u8) -> Result<(), String> {
        match op {
            b'c' => {
                let module = self.line()?.to_string();
                let name = self.line()?.to_string();
                self.global(&module, &name)?
            }
            0x93 => {
                let name = self.pop()?;
                let module = self.pop()?;
                match (module, name) {
                    (Value::Str(m), Value::Str(n)) => self.global(&m, &n)?,
                    _ => return Err("STACK_GLOBAL needs two strings".into()),
                }
            }
            b'R' => {
                let args = self.pop()?;
                let f = self.pop()?;
                let v = reduce(f, args)?;
                self.push(v)?
            }
            b'b' => {
                let state = self.pop()?;
                let obj = self.pop()?;
                let v = build(obj, state)?;
                self.push(v)?
            }
            _ => unreachable!("opcode 0x{op:02x} is not an object opcode"),
        }
        Ok(())
    }
}

fn pairs_to_dict(items: Vec<Value>) -> Result<Value, String> {
    if !items.len().is_multiple_of(2) {
        return Err("odd number of dict items".into());
    }
    let mut d = Vec::with_capacity(items.len() / 2);
    let mut it = items.into_iter();
    while let (Some(k), Some(v)) = (it.next(), it.next()) {
        d.push((k, v));
    }
    Ok(Value::Dict(d))
}

fn parse_dtype_str(s: &str) -> Result<Dtype, String> {
    let (order, rest) = match s.chars().next() {
        Some(c @ ('<' | '>' | '|' | '=')) => (c, &s[1..]),
        _ => ('=', s),
    };
    let mut chars = rest.chars();
    let kind = chars.next().ok_or("empty dtype")?;
    let size: usize = if kind == 'O' {
        8
    } else {
        chars
            .as_str()
            .parse()
            .map_err(|_| format!("unsupported dtype {s:?}"))?
    };
    let ok = match kind {
        'f' => matches!(size, 2 | 4 | 8),
        'i' | 'u' => matches!(size, 1 | 2 | 4 | 8),
        'b' => size == 1,
        'O' => true,
        _ => false,
    };
    if !ok {
        return Err(format!("unsupported dtype {s:?}"));
    }
    Ok(Dtype {
        kind,
        size,
        big_endian: order == '>',
    })
}

fn reduce(f: Value, args: Value) -> Result<Value, String> {
    let Value::Global(g) = f else {
        return Err(format!(
            "REDUCE on a {}, not an allowed global",
            f.type_name()
        ));
    };
    let args = match args {
        Value::Tuple(a) => a,
        other => return Err(format!("REDUCE arguments are a {}", other.type_name())),
    };
    match g {
        Allowed::Reconstruct => match args.first() {
            Some(Value::Global(Allowed::Ndarray)) => Ok(Value::Array(NdArray {
                shape: vec![0],
                data: ArrayData::Numbers(Vec::new()),
            })),
            _ => Err("_reconstruct may only rebuild numpy.ndarray".into()),
        },
        Allowed::CodecsEncode => match (args.first(), args.get(1)) {
            (Some(Value::Str(s)), Some(Value::Str(enc))) if enc == "latin1" || enc == "latin-1" => {
                let mut out = Vec::with_capacity(s.len());
                for c in s.chars() {
                    out.push(u8::try_from(u32::from(c)).map_err(|_| "non-latin1 text in bytes")?);
                }
                Ok(Value::Bytes(out))
            }
            _ => Err("_codecs.encode is only allowed as (text, 'latin1')".into()),
        },
        Allowed::Dtype => match args.first() {
            Some(Value::Str(s)) => Ok(Value::Dtype(parse_dtype_str(s)?)),
            _ => Err("numpy.dtype needs a type string".into()),
        },
        Allowed::Scalar => match (args.first(), args.get(1)) {
            (Some(Value::Dtype(d)), Some(Value::Bytes(b))) => {
                let v = decode_numbers(d, b, 1)?;
                Ok(match d.kind {
                    'f' => Value::Float(v[0]),
                    'b' => Value::Bool(v[0] != 0.0),
                    _ => Value::Int(v[0] as i64),
                })
            }
            _ => Err("numpy scalar needs (dtype, bytes)".into()),
        },
        Allowed::FromBuffer => match (args.first(), args.get(1), args.get(2), args.get(3)) {
            (Some(Value::Bytes(b)), Some(Value::Dtype(d)), Some(Value::Tuple(shape)), order) => {
                let shape = shape_of(shape)?;
                let fortran = matches!(order, Some(Value::Str(s)) if s == "F");
                array_from_bytes(d, &shape, fortran, b)
            }
            _ => Err("_frombuffer needs (bytes, dtype, shape, order)".into()),
        },
        Allowed::OrderedDict => match args.first() {
            None => Ok(Value::Dict(Vec::new())),
            Some(Value::List(items)) => {
                let mut d = Vec::new();
                for it in items {
                    match it {
                        Value::List(kv) | Value::Tuple(kv) if kv.len() == 2 => {
                            d.push((kv[0].clone(), kv[1].clone()))
                        }
                        _ => return Err("OrderedDict items must be pairs".into()),
                    }
                }
                Ok(Value::Dict(d))
            }
            Some(other) => Err(format!("OrderedDict from a {}", other.type_name())),
        },
        Allowed::Ndarray => Err("numpy.ndarray may only appear inside _reconstruct".into()),
    }
}

fn shape_of(items: &[Value]) -> Result<Vec<usize>, String> {
    items
        .iter()
        .map(|v| match v {
            Value::Int(i) if *i >= 0 => {
                usize::try_from(*i).map_err(|_| "bad dimension".to_string())
            }
            _ => Err("array shape must be non-negative integers".into()),
        })
        .collect()
}

fn decode_numbers(d: &Dtype, b: &[u8], count: usize) -> Result<Vec<f64>, String> {
    let need = count.checked_mul(d.size).ok_or("array too large")?;
    if b.len() != need {
        return Err(format!("array data has {} bytes, expected {need}", b.len()));
    }
    let mut out = Vec::with_capacity(count);
    for c in b.chunks_exact(d.size) {
        let mut buf = [0u8; 8];
        buf[..d.size].copy_from_slice(c);
        if d.big_endian {
            buf[..d.size].reverse();
        }
        let v = match (d.kind, d.size) {
            ('f', 2) => f16_to_f64(u16::from_le_bytes([buf[0], buf[1]])),
            ('f', 4) => f64::from(f32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]])),
            ('f', 8) => f64::from_le_bytes(buf),
            ('i', n) => {
                let shift = 64 - 8 * n as u32;
                ((i64::from_le_bytes(buf) << shift) >> shift) as f64
            }
            ('u', _) | ('b', _) => u64::from_le_bytes(buf) as f64,
            _ => return Err("unsupported dtype".into()),
        };
        out.push(v);
    }
    Ok(out)
}

fn f16_to_f64(h: u16) -> f64 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let frac = f64::from(h & 0x3ff);
    match exp {
        0 => sign * frac * 2f64.powi(-24),
        31 => {
            if frac == 0.0 {
                sign * f64::INFINITY
            } else {
                f64::NAN
            }
        }
        e => sign * (1.0 + frac / 1024.0) * 2f64.powi(e - 15),
    }
}

/// C-order data from raw bytes (Fortran order is transposed into C order).
fn array_from_bytes(d: &Dtype, shape: &[usize], fortran: bool, b: &[u8]) -> Result<Value, String> {
    if d.kind == 'O' {
        return Err("object array given as raw bytes".into());
    }
    let count = shape
        .iter()
        .try_fold(1usize, |a, &s| a.checked_mul(s))
        .ok_or("array too large")?;
    let v = decode_numbers(d, b, count)?;
    let v = if fortran && shape.len() > 1 {
        fortran_to_c(&v, shape)
    } else {
        v
    };
    Ok(Value::Array(NdArray {
        shape: shape.to_vec(),
        data: ArrayData::Numbers(v),
    }))
}

fn fortran_to_c(v: &[f64], shape: &[usize]) -> Vec<f64> {
    let n = v.len();
    let mut out = vec![0.0; n];
    let mut idx = vec![0usize; shape.len()];
    for (c_pos, slot) in out.iter_mut().enumerate() {
        // Decompose c_pos into indices (C order), then compose the Fortran offset.
        let mut rem = c_pos;
        for k in (0..shape.len()).rev() {
            idx[k] = rem % shape[k];
            rem /= shape[k];
        }
        let mut f = 0;
        for k in (0..shape.len()).rev() {
            f = f * shape[k] + idx[k];
        }
        *slot = v[f];
    }
    out
}

fn build(obj: Value, state: Value) -> Result<Value, String> {
    match obj {
        Value::Dtype(mut d) => {
            // dtype state: (version, byteorder, subarray, names, fields, elsize, alignment, flags)
            if let Value::Tuple(s) = &state {
                if let Some(Value::Str(o)) = s.get(1) {
                    d.big_endian = o == ">";
                }
                if s.get(3).is_some_and(|v| *v != Value::None) {
                    return Err("structured dtypes are not supported".into());
                }
            }
            Ok(Value::Dtype(d))
        }
        Value::Array(_) => {
            // ndarray state: (version, shape, dtype, is_fortran, data)
            let Value::Tuple(s) = state else {
                return Err("ndarray state is not a tuple".into());
            };
            let (shape, dtype, fortran, data) = match s.len() {
                5 => (&s[1], &s[2], &s[3], &s[4]),
                4 => (&s[0], &s[1], &s[2], &s[3]),
                _ => return Err("ndarray state has the wrong length".into()),
            };
            let Value::Tuple(shape) = shape else {
                return Err("ndarray shape is not a tuple".into());
            };
            let shape = shape_of(shape)?;
            let Value::Dtype(d) = dtype else {
                return Err("ndarray dtype missing".into());
            };
            let fortran = matches!(fortran, Value::Bool(true) | Value::Int(1));
            match data {
                Value::Bytes(b) => array_from_bytes(d, &shape, fortran, b),
                Value::Str(s) => array_from_bytes(d, &shape, fortran, s.as_bytes()),
                Value::List(items) if d.kind == 'O' => {
                    let count: usize = shape.iter().product();
                    if items.len() != count {
                        return Err("object array length does not match its shape".into());
                    }
                    Ok(Value::Array(NdArray {
                        shape,
                        data: ArrayData::Objects(items.clone()),
                    }))
                }
                other => Err(format!("ndarray data is a {}", other.type_name())),
            }
        }
        // OrderedDict.__setstate__ style BUILD with a dict: merge.
        Value::Dict(mut items) => match state {
            Value::Dict(more) => {
                items.extend(more);
                Ok(Value::Dict(items))
            }
            Value::None => Ok(Value::Dict(items)),
            _ => Err("BUILD on a dict with a non-dict state".into()),
        },
        other => Err(format!("BUILD on a {} is not allowed", other.type_name())),
    }
}

/// Reads a `.npy` file holding a pickled object (`np.save(..., allow_pickle=True)`):
/// returns the object (`.item()` of a 0-d object array) or the array itself.
pub fn parse_object_npy(bytes: &[u8]) -> Result<Value, String> {
    if !bytes.starts_with(b"\x93NUMPY") || bytes.len() < 10 {
        return Err("not an .npy file".into());
    }
    let major = bytes[6];
    let (hlen, start): (usize, usize) = match major {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err("truncated .npy header".into());
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(format!(".npy version {v} is not supported")),
    };
    let end = start
        .checked_add(hlen)
        .filter(|&e| e <= bytes.len())
        .ok_or("truncated .npy header")?;
    let header = String::from_utf8_lossy(&bytes[start..end]);
    if !header.contains("'|O'") {
        return Err("the .npy does not hold pickled objects".into());
    }
    let v = parse(&bytes[end..])?;
    match v {
        Value::Array(NdArray {
            shape,
            data: ArrayData::Objects(mut items),
        }) if shape.iter().product::<usize>() == 1 => Ok(items.remove(0)),
        other => Ok(other),
    }
}

/// Writes a pickle (protocol 3, what `pickle.dump` of numpy arrays writes) of a dict from
/// names to float32 C-order arrays. Python reads it with `pickle.load` when numpy is
/// installed; `numpy.core.multiarray` is the module name both numpy 1.x and 2.x accept.
pub fn write_f32_arrays(items: &[(&str, Vec<usize>, Vec<f32>)]) -> Vec<u8> {
    fn short_str(out: &mut Vec<u8>, s: &str) {
        out.push(b'X');
        out.extend((s.len() as u32).to_le_bytes());
        out.extend(s.as_bytes());
    }
    fn int(out: &mut Vec<u8>, v: usize) {
        if v < 256 {
            out.extend([b'K', v as u8]);
        } else {
            out.push(b'J');
            out.extend((v as i32).to_le_bytes());
        }
    }
    let mut out = vec![0x80, 3, b'}', b'('];
    for (name, shape, data) in items {
        short_str(&mut out, name);
        out.extend(b"cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\n");
        // (0,), b'b'
        out.extend([b'K', 0, 0x85, b'C', 1, b'b', 0x87, b'R']);
        // state: (1, shape, dtype('<f4'), False, bytes)
        out.push(b'(');
        int(&mut out, 1);
        out.push(b'(');
        for &d in shape {
            int(&mut out, d);
        }
        out.push(b't');
        out.extend(b"cnumpy\ndtype\n");
        short_str(&mut out, "f4");
        out.extend([0x89, 0x88, 0x87, b'R']);
        out.push(b'(');
        int(&mut out, 3);
        short_str(&mut out, "<");
        out.extend([b'N', b'N', b'N']);
        out.push(b'J');
        out.extend((-1i32).to_le_bytes());
        out.push(b'J');
        out.extend((-1i32).to_le_bytes());
        int(&mut out, 0);
        out.extend([b't', b'b']);
        out.push(0x89);
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        out.push(b'B');
        out.extend((bytes.len() as u32).to_le_bytes());
        out.extend(bytes);
        out.extend([b't', b'b']);
    }
    out.extend([b'u', b'.']);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_os_system() {
        // pickle.dumps of a class whose __reduce__ returns (os.system, ('echo pwned',)), protocol 0.
        let evil = b"cposix\nsystem\np0\n(Vecho pwned\np1\ntp2\nRp3\n.";
        let err = parse(evil).unwrap_err();
        assert!(err.contains("refused global posix.system"), "{err}");
        let evil2 = b"\x80\x04\x95\x1d\x00\x00\x00\x00\x00\x00\x00\x8c\x08builtins\x94\x8c\x04eval\x94\x93\x94\x8c\x011\x94\x85\x94R\x94.";
        assert!(parse(evil2).unwrap_err().contains("builtins.eval"));
    }

    #[test]
    fn reads_dicts_lists_numbers() {
        // pickle.dumps({'a': [1, 2.5, 'x'], 'b': (True, None)}, protocol=2)
        let p = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01]q\x02(K\x01G@\x04\x00\x00\x00\x00\x00\x00X\x01\x00\x00\x00xq\x03eX\x01\x00\x00\x00bq\x04\x88N\x86q\x05u.";
        let v = parse(p).unwrap();
        assert_eq!(
            v.get("a"),
            Some(&Value::List(vec![
                Value::Int(1),
                Value::Float(2.5),
                Value::Str("x".into())
            ]))
        );
        assert_eq!(
            v.get("b"),
            Some(&Value::Tuple(vec![Value::Bool(true), Value::None]))
        );
    }

    #[test]
    fn truncation_is_an_error() {
        let p = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01]q\x02(K\x01G@\x04\x00";
        assert!(parse(p).unwrap_err().contains("truncated"));
    }
}
