//! Wire codecs: bytes in, bytes out, no I/O. The buses and the emulator share them.

pub mod dynamixel;
pub mod feetech;

/// A malformed packet.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ProtocolError {
    #[error("packet too short: {got} bytes, need {need}")]
    Truncated { got: usize, need: usize },
    #[error("packet does not start with the header")]
    BadHeader,
    #[error("packet length field {length} is out of range")]
    BadLength { length: usize },
    #[error("checksum mismatch: packet says {got:#06x}, computed {computed:#06x}")]
    Checksum { got: u16, computed: u16 },
    #[error("{params} parameters do not fit one packet (max {max})")]
    TooLong { params: usize, max: usize },
    #[error("servo {motor_id}: record has {got} bytes, expected {expected}")]
    RecordLength {
        motor_id: u8,
        got: usize,
        expected: usize,
    },
}
