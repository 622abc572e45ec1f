//! Any bytes as a status packet's state block, for every servo model: decoding never panics.
#![no_main]
use dancebot_servo::table;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let status = data.first().copied().unwrap_or(0);
    for t in table::all() {
        if let Some(s) = t.decode_state(1, data, status) {
            let _ = t.faults(s.fault_bits);
        }
    }
});
