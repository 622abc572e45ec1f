//! Feetech STS/SMS (protocol 0) and SCS (protocol 1) packets: pure bytes in and out.
//!
//! Frame layout (both directions): `FF FF ID LEN INSTR|ERROR PARAMS... CHECKSUM`, where
//! `LEN = params + 2` and `CHECKSUM = !(ID + LEN + INSTR + sum(params))` (low byte).
//! Multi-byte values are little-endian on STS/SMS and big-endian on SCS; see [`Endian`].

use crate::ServoError;

/// Every frame starts with these two bytes.
pub const HEADER: [u8; 2] = [0xFF, 0xFF];
/// Broadcast id: every servo executes, none answers (except to sync read).
pub const BROADCAST_ID: u8 = 0xFE;
/// Bytes of a frame besides its parameters: header (2), id, length, instruction, checksum.
pub const OVERHEAD: usize = 6;

/// Instruction codes (Feetech SCServo SDK `INST_*`).
pub mod instruction {
    pub const PING: u8 = 0x01;
    pub const READ: u8 = 0x02;
    pub const WRITE: u8 = 0x03;
    pub const REG_WRITE: u8 = 0x04;
    pub const ACTION: u8 = 0x05;
    pub const SYNC_READ: u8 = 0x82;
    pub const SYNC_WRITE: u8 = 0x83;
}

/// Bits of the status packet's error byte (SCServo SDK `ERRBIT_*`).
pub mod error_bit {
    pub const VOLTAGE: u8 = 0x01;
    pub const ANGLE_SENSOR: u8 = 0x02;
    pub const OVERHEAT: u8 = 0x04;
    pub const OVERCURRENT: u8 = 0x08;
    pub const OVERLOAD: u8 = 0x20;
}

/// Byte order of multi-byte registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Endian {
    /// STS/SMS (protocol 0).
    Little,
    /// SCS (protocol 1).
    Big,
}

impl Endian {
    /// Encode the low `size` bytes (1, 2 or 4) of `value`.
    pub fn encode(self, value: u32, size: usize) -> Vec<u8> {
        let le = value.to_le_bytes();
        let mut out = le[..size.min(4)].to_vec();
        if self == Endian::Big {
            out.reverse();
        }
        out
    }

    /// Decode up to 4 bytes into an unsigned value.
    pub fn decode(self, bytes: &[u8]) -> u32 {
        let mut v: u32 = 0;
        let n = bytes.len().min(4);
        for i in 0..n {
            let b = match self {
                Endian::Little => bytes[n - 1 - i],
                Endian::Big => bytes[i],
            };
            v = (v << 8) | u32::from(b);
        }
        v
    }
}

/// Checksum over id, length, instruction/error and parameters.
pub fn checksum(body: &[u8]) -> u8 {
    !body.iter().fold(0u8, |acc, b| acc.wrapping_add(*b))
}

/// Encode one frame (instruction or status: the layout is the same).
pub fn encode_frame(id: u8, code: u8, params: &[u8]) -> Result<Vec<u8>, ServoError> {
    let len = params.len() + 2;
    let len = u8::try_from(len).map_err(|_| ServoError::TooLong {
        params: params.len(),
        max: 253,
    })?;
    let mut out = Vec::with_capacity(params.len() + OVERHEAD);
    out.extend_from_slice(&HEADER);
    out.push(id);
    out.push(len);
    out.push(code);
    out.extend_from_slice(params);
    out.push(checksum(&out[2..]));
    Ok(out)
}

pub fn encode_ping(id: u8) -> Vec<u8> {
    encode_frame(id, instruction::PING, &[]).expect("empty params fit")
}

pub fn encode_read(id: u8, addr: u8, len: u8) -> Vec<u8> {
    encode_frame(id, instruction::READ, &[addr, len]).expect("two params fit")
}

pub fn encode_write(id: u8, addr: u8, data: &[u8]) -> Result<Vec<u8>, ServoError> {
    let mut p = Vec::with_capacity(data.len() + 1);
    p.push(addr);
    p.extend_from_slice(data);
    encode_frame(id, instruction::WRITE, &p)
}

/// Registered write: stored by the servo, executed on [`encode_action`].
pub fn encode_reg_write(id: u8, addr: u8, data: &[u8]) -> Result<Vec<u8>, ServoError> {
    let mut p = Vec::with_capacity(data.len() + 1);
    p.push(addr);
    p.extend_from_slice(data);
    encode_frame(id, instruction::REG_WRITE, &p)
}

pub fn encode_action(id: u8) -> Vec<u8> {
    encode_frame(id, instruction::ACTION, &[]).expect("empty params fit")
}

/// Sync write of `data_len` bytes at `addr` to several servos: `addr, len, (id, data)*`.
pub fn encode_sync_write(
    addr: u8,
    data_len: u8,
    records: &[(u8, Vec<u8>)],
) -> Result<Vec<u8>, ServoError> {
    let mut p = Vec::with_capacity(2 + records.len() * (1 + usize::from(data_len)));
    p.push(addr);
    p.push(data_len);
    for (id, data) in records {
        if data.len() != usize::from(data_len) {
            return Err(ServoError::RecordLength {
                motor_id: *id,
                got: data.len(),
                expected: data_len.into(),
            });
        }
        p.push(*id);
        p.extend_from_slice(data);
    }
    encode_frame(BROADCAST_ID, instruction::SYNC_WRITE, &p)
}

/// Sync read (STS/SMS only): `addr, len, id*`; each listed servo answers with its own status.
pub fn encode_sync_read(addr: u8, data_len: u8, ids: &[u8]) -> Result<Vec<u8>, ServoError> {
    let mut p = Vec::with_capacity(2 + ids.len());
    p.push(addr);
    p.push(data_len);
    p.extend_from_slice(ids);
    encode_frame(BROADCAST_ID, instruction::SYNC_READ, &p)
}

/// One decoded frame: `code` is the instruction (to a servo) or the error byte (from it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    pub id: u8,
    pub code: u8,
    pub params: Vec<u8>,
}

/// Decode exactly one frame.
pub fn decode_frame(bytes: &[u8]) -> Result<Frame, ServoError> {
    if bytes.len() < OVERHEAD {
        return Err(ServoError::Truncated {
            got: bytes.len(),
            need: OVERHEAD,
        });
    }
    if bytes[..2] != HEADER {
        return Err(ServoError::BadHeader);
    }
    let len = usize::from(bytes[3]);
    if len < 2 {
        return Err(ServoError::BadLength { length: len });
    }
    let total = len + 4;
    if bytes.len() != total {
        return Err(ServoError::Truncated {
            got: bytes.len(),
            need: total,
        });
    }
    let got = bytes[total - 1];
    let want = checksum(&bytes[2..total - 1]);
    if got != want {
        return Err(ServoError::Checksum {
            got: got.into(),
            computed: want.into(),
        });
    }
    Ok(Frame {
        id: bytes[2],
        code: bytes[4],
        params: bytes[5..total - 1].to_vec(),
    })
}

/// What [`find_frame`] found at the front of a receive buffer.
#[derive(Debug, Clone, PartialEq)]
pub enum Found {
    /// A valid frame occupying `buf[start..end]`; drop `..end` afterwards.
    Frame {
        start: usize,
        end: usize,
        frame: Frame,
    },
    /// A header whose checksum or length is wrong at `start`; drop `..start + 1` and retry.
    Corrupt { start: usize, error: ServoError },
    /// No complete frame yet; `garbage` leading bytes can be dropped.
    NeedMore { garbage: usize },
}

/// Scan a receive buffer for the next frame, skipping leading garbage. Never panics.
pub fn find_frame(buf: &[u8]) -> Found {
    let mut i = 0;
    while i + 1 < buf.len() {
        if buf[i] == 0xFF && buf[i + 1] == 0xFF {
            // `FF FF FF ...`: the id cannot be 0xFF, so the header starts one byte later.
            if buf.get(i + 2) == Some(&0xFF) {
                i += 1;
                continue;
            }
            let Some(&len) = buf.get(i + 3) else {
                return Found::NeedMore { garbage: i };
            };
            let len = usize::from(len);
            if len < 2 {
                return Found::Corrupt {
                    start: i,
                    error: ServoError::BadLength { length: len },
                };
            }
            let end = i + 4 + len;
            if buf.len() < end {
                return Found::NeedMore { garbage: i };
            }
            return match decode_frame(&buf[i..end]) {
                Ok(frame) => Found::Frame {
                    start: i,
                    end,
                    frame,
                },
                Err(error) => Found::Corrupt { start: i, error },
            };
        }
        i += 1;
    }
    // Keep a trailing 0xFF: it may be the first half of a header.
    let garbage = if buf.last() == Some(&0xFF) {
        buf.len() - 1
    } else {
        buf.len()
    };
    Found::NeedMore { garbage }
}

/// Sign-magnitude encoding used by STS registers: bit `sign_bit` is the sign.
pub fn encode_sign_magnitude(value: i32, sign_bit: u8) -> u32 {
    let max = (1u32 << sign_bit) - 1;
    let mag = value.unsigned_abs().min(max);
    if value < 0 {
        mag | (1 << sign_bit)
    } else {
        mag
    }
}

/// Inverse of [`encode_sign_magnitude`]; bits above the sign bit are ignored.
pub fn decode_sign_magnitude(raw: u32, sign_bit: u8) -> i32 {
    let mag = (raw & ((1u32 << sign_bit) - 1)) as i32;
    if raw & (1 << sign_bit) != 0 {
        -mag
    } else {
        mag
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn ping_matches_manual() {
        // SCServo manual example: ping id 1 -> FF FF 01 02 01 FB.
        assert_eq!(encode_ping(1), vec![0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB]);
    }

    #[test]
    fn read_position_matches_manual() {
        // Read 2 bytes at 0x38 (Present_Position) of id 1: checksum !(1+4+2+0x38+2) = 0xBE.
        assert_eq!(
            encode_read(1, 0x38, 2),
            vec![0xFF, 0xFF, 0x01, 0x04, 0x02, 0x38, 0x02, 0xBE]
        );
    }

    #[test]
    fn sync_write_layout() {
        let f = encode_sync_write(42, 2, &[(1, vec![0x00, 0x08]), (2, vec![0xFF, 0x07])]).unwrap();
        assert_eq!(&f[..5], &[0xFF, 0xFF, 0xFE, 10, instruction::SYNC_WRITE]);
        assert_eq!(&f[5..13], &[42, 2, 1, 0x00, 0x08, 2, 0xFF, 0x07]);
        assert_eq!(decode_frame(&f).unwrap().params.len(), 8);
        assert!(encode_sync_write(42, 2, &[(1, vec![1])]).is_err());
    }

    #[test]
    fn sign_magnitude_register_values() {
        assert_eq!(encode_sign_magnitude(-100, 15), 0x8064);
        assert_eq!(decode_sign_magnitude(0x8064, 15), -100);
        assert_eq!(decode_sign_magnitude(0x0400 | 5, 10), -5);
        assert_eq!(encode_sign_magnitude(5000, 10), 1023);
    }

    #[test]
    fn endian_round_trip() {
        assert_eq!(Endian::Little.encode(0x0309, 2), vec![0x09, 0x03]);
        assert_eq!(Endian::Big.encode(0x0309, 2), vec![0x03, 0x09]);
        assert_eq!(Endian::Big.decode(&[0x03, 0x09]), 0x0309);
        assert_eq!(Endian::Little.decode(&[0x09, 0x03]), 0x0309);
    }

    #[test]
    fn finds_frame_after_garbage_and_rejects_corrupt() {
        let mut buf = vec![0x00, 0x13, 0xFF];
        let status = encode_frame(7, 0, &[1, 2]).unwrap();
        buf.extend_from_slice(&status);
        match find_frame(&buf) {
            Found::Frame { start, end, frame } => {
                assert_eq!((start, end), (3, 3 + status.len()));
                assert_eq!(
                    frame,
                    Frame {
                        id: 7,
                        code: 0,
                        params: vec![1, 2]
                    }
                );
            }
            other => panic!("{other:?}"),
        }
        let mut bad = status.clone();
        *bad.last_mut().unwrap() ^= 0x55;
        assert!(matches!(find_frame(&bad), Found::Corrupt { start: 0, .. }));
        assert_eq!(find_frame(&status[..4]), Found::NeedMore { garbage: 0 });
    }

    proptest! {
        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = decode_frame(&bytes);
            // Drain the buffer the way a reader does; it must always make progress.
            let mut buf = bytes.clone();
            for _ in 0..1000 {
                match find_frame(&buf) {
                    Found::Frame { end, .. } => { buf.drain(..end); }
                    Found::Corrupt { start, .. } => { buf.drain(..=start); }
                    Found::NeedMore { garbage } => { buf.drain(..garbage); break; }
                }
            }
            prop_assert!(buf.len() < 300);
        }

        #[test]
        fn frame_round_trip(id in 0u8..0xFE, code: u8, params in proptest::collection::vec(any::<u8>(), 0..200),
                            junk in proptest::collection::vec(0u8..0xFF, 0..20)) {
            let f = encode_frame(id, code, &params).unwrap();
            let mut buf = junk.clone();
            buf.extend_from_slice(&f);
            match find_frame(&buf) {
                Found::Frame { frame, end, .. } => {
                    prop_assert_eq!(end, buf.len());
                    prop_assert_eq!(frame, Frame { id, code, params });
                }
                other => prop_assert!(false, "{:?}", other),
            }
        }

        #[test]
        fn sign_magnitude_round_trip(v in -32767i32..=32767) {
            prop_assert_eq!(decode_sign_magnitude(encode_sign_magnitude(v, 15), 15), v);
        }
    }
}
