//! Shared fixtures: the songs under `../shared/data/music`, analysed once, and dances.

use dancebot_choreo::{choreograph_detailed, Choreography, Genre};
use dancebot_music::Song;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

/// Every song in the shared music folder that is long enough to dance a phrase to.
pub fn song_files() -> Vec<PathBuf> {
    let dir = shared().join("data/music");
    let mut out = vec![dir.join("madmom/audio/sample.wav")];
    let lib = dir.join("librosa_data");
    let mut oggs: Vec<PathBuf> = std::fs::read_dir(&lib)
        .unwrap_or_else(|e| panic!("{}: {e}", lib.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ogg"))
        .collect();
    oggs.sort();
    out.extend(oggs);
    out
}

/// All songs, analysed once per test binary.
pub fn songs() -> &'static [Song] {
    static SONGS: OnceLock<Vec<Song>> = OnceLock::new();
    SONGS.get_or_init(|| {
        song_files()
            .iter()
            .map(|p| Song::from_file(p).unwrap_or_else(|e| panic!("{e}")))
            .collect()
    })
}

/// A song by a fragment of its file name.
pub fn song(name_part: &str) -> &'static Song {
    songs()
        .iter()
        .find(|s| s.name.contains(name_part))
        .unwrap_or_else(|| panic!("no song matching {name_part}"))
}

pub fn dance(song: &Song, genre: Genre, seed: u64) -> Choreography {
    choreograph_detailed(song, genre, seed).unwrap_or_else(|e| panic!("{e}"))
}
