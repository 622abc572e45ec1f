//! `dancebot`: the one binary. Thin: argument parsing and printing; all work is in the crates.
fn main() {
    println!("dancebot");
}
