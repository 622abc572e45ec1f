//! Helpers shared by the binary's end-to-end tests (e2e.rs, train.rs).

use std::path::{Path, PathBuf};
use std::process::Output;

/// The shared data folder beside the repository (`<repo>/../shared`).
pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

/// A fresh, empty scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dancebot-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A finished command's exit code and output, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A 16-bit PCM WAV file made of `src`'s samples `times` over: a long song from a short
/// real one. Only the plain `RIFF/WAVE` layout with one `fmt ` and one `data` chunk.
pub fn loop_wav(src: &Path, times: usize, dst: &Path) {
    let b = std::fs::read(src).unwrap();
    assert!(
        &b[0..4] == b"RIFF" && &b[8..12] == b"WAVE",
        "{}",
        src.display()
    );
    let (mut at, mut fmt, mut data) = (12, None, None);
    while at + 8 <= b.len() {
        let len = u32::from_le_bytes(b[at + 4..at + 8].try_into().unwrap()) as usize;
        let body = &b[at + 8..(at + 8 + len).min(b.len())];
        match &b[at..at + 4] {
            b"fmt " => fmt = Some(body),
            b"data" => data = Some(body),
            _ => {}
        }
        at += 8 + len + len % 2;
    }
    let (fmt, data) = (fmt.unwrap(), data.unwrap());
    let n = data.len() * times;
    let mut out = Vec::with_capacity(44 + n);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&((4 + 8 + fmt.len() + 8 + n) as u32).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&(fmt.len() as u32).to_le_bytes());
    out.extend_from_slice(fmt);
    out.extend_from_slice(b"data");
    out.extend_from_slice(&(n as u32).to_le_bytes());
    for _ in 0..times {
        out.extend_from_slice(data);
    }
    std::fs::write(dst, out).unwrap();
}
