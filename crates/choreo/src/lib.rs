//! dancebot-choreo: the built-in beat-synced choreographer.
//!
//! Owns the move vocabulary (keyframed in beats, grouped by genre family) and the
//! phrase-level sequencer that turns a `Song` and a genre into a `Motion`.
//!
//! [`choreograph`] is the whole stage: it reads the song's beats, 8-count phrases and
//! loudness, picks one move per phrase from the genre's mix (energy-matched, never the
//! same move twice in a row, sides alternating), keys every move on the tracked beats
//! with zero-velocity accents on them (beats the tracker doubts, confidence under 0.2, are
//! moved onto the even grid between their confident neighbours: a steady groove rather
//! than a hit on a beat that may not be there), plans the feet so a standing foot never moves
//! (place and heading) and a stepping foot rises straight up, travels quickly, and comes
//! straight down flat on the beat (it never creeps low and slow, so contacts detected
//! from the feet alone, as `dancebot motion info` does for a pickle, agree with the
//! flags), and solves the legs with SMPL-X inverse kinematics so the pelvis height always
//! matches them. Same song, genre and seed give the same dance; seeds vary the moves.
//!
//! Output: [`Motion`] at 30 fps, one frame per song feature frame, 52 GCDance joints
//! (axis-angle), `trans` y-up metres with the floor at the SMPL-X rest feet (a standing
//! rest pose has `trans` = 0), contacts (0/1) for joints 7, 8, 10, 11 set exactly while
//! the foot is planted.
//!
//! Modules: `rhythm` (beat clock, segments), `vocab` (25 moves: 11 street, 7 Chinese
//! classical, 7 folk), `style` (each genre's mix and feel), `plan` (sequencer), `render`
//! (key timeline, foot planner, speed governor), `swing` (a stepping foot's path),
//! `ik` (analytic leg IK), `pose`.
//!
//! ```no_run
//! use dancebot_choreo::{choreograph, Genre};
//! let song = dancebot_music::Song::from_file("song.ogg")?;
//! let genre: Genre = "hip-hop".parse()?;
//! let dance = choreograph(&song, genre, 7)?;
//! assert_eq!(dance.len(), song.n_frames);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod ik;
mod plan;
mod pose;
mod render;
mod rhythm;
mod style;
mod swing;
mod vocab;

pub use dancebot_motion::genre::{Genre, GenreFamily};
pub use error::ChoreoError;
pub use rhythm::{steady_through_doubt, DOUBTFUL_BEAT_CONFIDENCE};

use dancebot_motion::Motion;
use dancebot_music::Song;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// One move of the finished dance, for reports and tests.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlannedMove {
    pub name: &'static str,
    pub family: GenreFamily,
    pub mirrored: bool,
    /// Start and end on the song's clock, seconds.
    pub start_s: f64,
    pub end_s: f64,
    /// Relative loudness of the phrase, 0..=1, and the intensity of the chosen move.
    pub energy: f64,
    pub intensity: f64,
}

/// A dance and the plan it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct Choreography {
    pub motion: Motion,
    pub moves: Vec<PlannedMove>,
}

/// Name and family of every move in the vocabulary, and the genres that use it.
pub fn vocabulary() -> Vec<(&'static str, GenreFamily, Vec<Genre>)> {
    vocab::vocabulary()
        .iter()
        .map(|m| {
            let genres = Genre::ALL
                .into_iter()
                .filter(|g| style::style(*g).mix.iter().any(|(n, _)| *n == m.name))
                .collect();
            (m.name, m.family, genres)
        })
        .collect()
}

/// Dances `song` in `genre`: SMPL-X 52-joint axis-angle at 30 fps, one frame per song
/// feature frame, with foot contacts for joints 7, 8, 10, 11.
pub fn choreograph(song: &Song, genre: Genre, seed: u64) -> Result<Motion, ChoreoError> {
    choreograph_detailed(song, genre, seed).map(|c| c.motion)
}

/// [`choreograph`], also returning the move plan.
pub fn choreograph_detailed(
    song: &Song,
    genre: Genre,
    seed: u64,
) -> Result<Choreography, ChoreoError> {
    let p = Prepared::new(song, genre, seed)?;
    let keys = render::timeline(&p.rhythm, &p.vocab, &p.placed, &p.style, p.tempo_bpm);
    let generator = format!("dancebot-choreo (genre {genre}, seed {seed})");
    let n_frames = if song.n_frames > 0 {
        song.n_frames
    } else {
        (song.duration_s * dancebot_motion::GCDANCE_FPS).ceil() as usize
    };
    let motion = render::render(&p.rhythm, &keys, &p.style, n_frames, &generator);
    motion
        .validate("dancebot-choreo")
        .map_err(|e| ChoreoError::Internal(e.to_string()))?;
    Ok(Choreography {
        motion,
        moves: p.moves(),
    })
}

/// Only the move plan of [`choreograph`] (same moves for the same arguments), without
/// rendering frames: cheap, for `--dry-run` style reports.
pub fn plan(song: &Song, genre: Genre, seed: u64) -> Result<Vec<PlannedMove>, ChoreoError> {
    Prepared::new(song, genre, seed).map(|p| p.moves())
}

/// Everything decided before rendering.
struct Prepared {
    rhythm: rhythm::Rhythm,
    vocab: Vec<vocab::Move>,
    style: style::Style,
    placed: Vec<plan::Placed>,
    tempo_bpm: f64,
}

impl Prepared {
    fn new(song: &Song, genre: Genre, seed: u64) -> Result<Prepared, ChoreoError> {
        let rhythm = rhythm::Rhythm::from_song(song)?;
        let tempo_bpm = if song.tempo_bpm.is_finite() && song.tempo_bpm > 0.0 {
            song.tempo_bpm
        } else {
            60.0 / rhythm.period_s()
        };
        let vocab = vocab::vocabulary();
        let style = style::style(genre);
        // Mix the genre into the seed so seed N of two genres are unrelated streams.
        let stream = (genre.index() as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ stream);
        let placed = plan::plan(&rhythm, &vocab, &style, &mut rng);
        Ok(Prepared {
            rhythm,
            vocab,
            style,
            placed,
            tempo_bpm,
        })
    }

    fn moves(&self) -> Vec<PlannedMove> {
        self.placed
            .iter()
            .map(|p| {
                let m = &self.vocab[p.move_id];
                PlannedMove {
                    name: m.name,
                    family: m.family,
                    mirrored: p.mirrored,
                    start_s: self.rhythm.time_at(p.start_beat),
                    end_s: self.rhythm.time_at(p.start_beat + p.n_beats),
                    energy: p.energy,
                    intensity: m.intensity,
                }
            })
            .collect()
    }
}
