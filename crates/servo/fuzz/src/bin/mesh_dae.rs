//! AFL++ target: [`dancebot_fuzz::mesh_dae`].
fn main() {
    afl::fuzz!(|data: &[u8]| dancebot_fuzz::mesh_dae(data));
}
