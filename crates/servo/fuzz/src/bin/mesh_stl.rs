//! AFL++ target: [`dancebot_fuzz::mesh_stl`].
fn main() {
    afl::fuzz!(|data: &[u8]| dancebot_fuzz::mesh_stl(data));
}
