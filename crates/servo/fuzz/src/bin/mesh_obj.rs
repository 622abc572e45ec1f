//! AFL++ target: [`dancebot_fuzz::mesh_obj`].
fn main() {
    afl::fuzz!(|data: &[u8]| dancebot_fuzz::mesh_obj(data));
}
