//! Dynamixel Protocol 2.0 packets: pure bytes. The host side talks through `dynamixel2`; this
//! codec is the servo side (the emulator) and the byte-for-byte reference in tests.
//!
//! Frame: `FF FF FD 00 ID LEN_L LEN_H INSTR PARAMS... CRC_L CRC_H`, `LEN = stuffed params + 3`,
//! CRC-16 (poly 0x8005, as in the ROBOTIS e-Manual) over everything before it. Byte stuffing:
//! inside the body, `FF FF FD` is followed by an extra `FD`.

use crate::ServoError;

pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
pub const BROADCAST_ID: u8 = 0xFE;
/// Bytes of an instruction frame besides its parameters.
pub const INSTRUCTION_OVERHEAD: usize = 10;
/// Bytes of a status frame besides its parameters (adds the error byte).
pub const STATUS_OVERHEAD: usize = 11;

pub mod instruction {
    pub const PING: u8 = 0x01;
    pub const READ: u8 = 0x02;
    pub const WRITE: u8 = 0x03;
    pub const REG_WRITE: u8 = 0x04;
    pub const ACTION: u8 = 0x05;
    pub const REBOOT: u8 = 0x08;
    pub const STATUS: u8 = 0x55;
    pub const SYNC_READ: u8 = 0x82;
    pub const SYNC_WRITE: u8 = 0x83;
}

/// The status error byte's alert bit: a hardware error is latched in the servo.
pub const ALERT: u8 = 0x80;

const fn crc_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x8005
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

static CRC_TABLE: [u16; 256] = crc_table();

/// CRC-16/BUYPASS as used by Protocol 2.0.
pub fn crc16(bytes: &[u8]) -> u16 {
    bytes.iter().fold(0u16, |crc, b| {
        (crc << 8) ^ CRC_TABLE[usize::from(((crc >> 8) as u8) ^ b)]
    })
}

/// Insert an `FD` after every `FF FF FD` in the parameters.
pub fn stuff(params: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(params.len() + params.len() / 3);
    for &b in params {
        out.push(b);
        let n = out.len();
        if n >= 3 && out[n - 3..] == [0xFF, 0xFF, 0xFD] {
            out.push(0xFD);
        }
    }
    out
}

/// Remove the stuffing `FD`s.
pub fn unstuff(params: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(params.len());
    let mut i = 0;
    while i < params.len() {
        out.push(params[i]);
        let n = out.len();
        if n >= 3 && out[n - 3..] == [0xFF, 0xFF, 0xFD] && params.get(i + 1) == Some(&0xFD) {
            i += 1;
        }
        i += 1;
    }
    out
}

fn encode(id: u8, instr: u8, head: &[u8], params: &[u8]) -> Vec<u8> {
    let mut body = head.to_vec();
    body.extend_from_slice(params);
    let stuffed = stuff(&body);
    // Length counts the instruction byte, the (stuffed) body and the CRC.
    let len = (stuffed.len() + 3) as u16;
    let mut out = Vec::with_capacity(stuffed.len() + 10);
    out.extend_from_slice(&HEADER);
    out.push(id);
    out.extend_from_slice(&len.to_le_bytes());
    out.push(instr);
    out.extend_from_slice(&stuffed);
    let crc = crc16(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// An instruction packet (host → servo).
pub fn encode_instruction(id: u8, instr: u8, params: &[u8]) -> Vec<u8> {
    encode(id, instr, &[], params)
}

/// A status packet (servo → host). The error byte is stuffed together with the parameters.
pub fn encode_status(id: u8, error: u8, params: &[u8]) -> Vec<u8> {
    encode(id, instruction::STATUS, &[error], params)
}

/// A decoded packet. For a status packet `params[0]` is the error byte.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    pub id: u8,
    pub instruction: u8,
    pub params: Vec<u8>,
}

/// What [`find_packet`] found at the front of a receive buffer.
#[derive(Debug, Clone, PartialEq)]
pub enum Found {
    Packet {
        start: usize,
        end: usize,
        packet: Packet,
    },
    /// Bad length or CRC at `start`; drop `..start + 1` and retry.
    Corrupt {
        start: usize,
        error: ServoError,
    },
    NeedMore {
        garbage: usize,
    },
}

/// Largest packet accepted; longer length fields are treated as corruption.
pub const MAX_PACKET: usize = 1024;

/// Scan a receive buffer for the next packet, skipping garbage. Never panics.
pub fn find_packet(buf: &[u8]) -> Found {
    let mut i = 0;
    while i < buf.len() {
        let rest = &buf[i..];
        let n = rest.len().min(4);
        if rest[..n] != HEADER[..n] {
            i += 1;
            continue;
        }
        if rest.len() < 7 {
            return Found::NeedMore { garbage: i };
        }
        let len = usize::from(u16::from_le_bytes([rest[5], rest[6]]));
        if !(3..=MAX_PACKET).contains(&len) {
            return Found::Corrupt {
                start: i,
                error: ServoError::BadLength { length: len },
            };
        }
        let total = 7 + len;
        if rest.len() < total {
            return Found::NeedMore { garbage: i };
        }
        let got = u16::from_le_bytes([rest[total - 2], rest[total - 1]]);
        let computed = crc16(&rest[..total - 2]);
        if got != computed {
            return Found::Corrupt {
                start: i,
                error: ServoError::Checksum { got, computed },
            };
        }
        let packet = Packet {
            id: rest[4],
            instruction: rest[7],
            params: unstuff(&rest[8..total - 2]),
        };
        return Found::Packet {
            start: i,
            end: i + total,
            packet,
        };
    }
    Found::NeedMore { garbage: buf.len() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn ping_matches_emanual() {
        // e-Manual Protocol 2.0 ping example: id 1 -> FF FF FD 00 01 03 00 01 19 4E.
        assert_eq!(
            encode_instruction(1, instruction::PING, &[]),
            vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
        );
    }

    #[test]
    fn ping_status_matches_emanual() {
        // e-Manual: XM430 (model 1030 = 0x0406) fw 0x26 -> ... 55 00 06 04 26 65 5D.
        let s = encode_status(1, 0, &[0x06, 0x04, 0x26]);
        assert_eq!(
            s,
            vec![
                0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D
            ]
        );
    }

    #[test]
    fn stuffing_round_trip() {
        let p = [0xFF, 0xFF, 0xFD, 0x01, 0xFF, 0xFF, 0xFD];
        let s = stuff(&p);
        assert_eq!(
            s,
            vec![0xFF, 0xFF, 0xFD, 0xFD, 0x01, 0xFF, 0xFF, 0xFD, 0xFD]
        );
        assert_eq!(unstuff(&s), p.to_vec());
        let f = encode_instruction(3, instruction::WRITE, &p);
        match find_packet(&f) {
            Found::Packet { packet, .. } => assert_eq!(packet.params, p.to_vec()),
            other => panic!("{other:?}"),
        }
    }

    proptest! {
        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let mut buf = bytes;
            for _ in 0..1000 {
                match find_packet(&buf) {
                    Found::Packet { end, .. } => { buf.drain(..end); }
                    Found::Corrupt { start, .. } => { buf.drain(..=start); }
                    Found::NeedMore { garbage } => { buf.drain(..garbage); break; }
                }
            }
            prop_assert!(buf.len() < 400);
        }

        #[test]
        fn packet_round_trip(id in 0u8..0xFE, instr: u8, params in proptest::collection::vec(any::<u8>(), 0..300)) {
            let f = encode_instruction(id, instr, &params);
            let mut buf = vec![0x00, 0xFF, 0x12];
            buf.extend_from_slice(&f);
            match find_packet(&buf) {
                Found::Packet { packet, end, .. } => {
                    prop_assert_eq!(end, buf.len());
                    prop_assert_eq!(packet, Packet { id, instruction: instr, params });
                }
                other => prop_assert!(false, "{:?}", other),
            }
        }
    }
}
