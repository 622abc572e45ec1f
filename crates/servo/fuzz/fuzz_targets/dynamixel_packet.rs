//! Garbage on a Dynamixel 2.0 line: the packet finder and unstuffing never panic.
#![no_main]
use dancebot_servo::protocol::dynamixel::{find_packet, unstuff, Found};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = unstuff(data);
    let mut buf = data.to_vec();
    loop {
        match find_packet(&buf) {
            Found::Packet { end, .. } => drop(buf.drain(..end)),
            Found::Corrupt { start, .. } => drop(buf.drain(..=start)),
            Found::NeedMore { garbage } => {
                buf.drain(..garbage);
                break;
            }
        }
    }
});
