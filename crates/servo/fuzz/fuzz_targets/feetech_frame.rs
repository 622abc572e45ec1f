//! Garbage on a Feetech line: the frame finder and decoder never panic and always progress.
#![no_main]
use dancebot_servo::protocol::feetech::{decode_frame, find_frame, Found};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = decode_frame(data);
    let mut buf = data.to_vec();
    loop {
        match find_frame(&buf) {
            Found::Frame { end, .. } => drop(buf.drain(..end)),
            Found::Corrupt { start, .. } => drop(buf.drain(..=start)),
            Found::NeedMore { garbage } => {
                buf.drain(..garbage);
                break;
            }
        }
    }
    assert!(buf.len() <= data.len());
});
