//! Phrase-level sequencing: one move per 8-count, drawn from the genre's mix, matched to
//! the phrase's loudness, never the same move twice in a row.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::rhythm::Rhythm;
use crate::style::Style;
use crate::vocab::{move_id, Move};

/// How strictly a move's intensity must match the phrase energy (Gaussian width).
const ENERGY_MATCH_WIDTH: f64 = 0.3;

/// A move placed on the beat clock.
#[derive(Debug, Clone, PartialEq)]
pub struct Placed {
    /// Index into the vocabulary.
    pub move_id: usize,
    pub mirrored: bool,
    pub start_beat: f64,
    pub n_beats: f64,
    /// Relative loudness of the segment, 0..=1.
    pub energy: f64,
    /// Upper-body size multiplier for this phrase.
    pub size: f64,
}

/// Chooses a move for every segment of the rhythm.
pub fn plan(rhythm: &Rhythm, vocab: &[Move], style: &Style, rng: &mut ChaCha8Rng) -> Vec<Placed> {
    let mix: Vec<(usize, f64)> = style
        .mix
        .iter()
        .filter_map(|(name, w)| move_id(vocab, name).map(|id| (id, *w)))
        .collect();
    assert!(
        mix.len() >= 2,
        "a style mix needs two moves to avoid repeats"
    );
    let mut out: Vec<Placed> = Vec::with_capacity(rhythm.segments.len());
    // Sides alternate phrase by phrase (the seed picks the first), so every dance uses
    // both sides about equally; the seed's variety is in the choice of moves.
    let first_side = rng.random_bool(0.5);
    for (i, seg) in rhythm.segments.iter().enumerate() {
        let prev = out.last().map(|p| p.move_id);
        let weights: Vec<(usize, f64)> = mix
            .iter()
            .filter(|(id, _)| Some(*id) != prev)
            .map(|&(id, w)| {
                let d = vocab[id].intensity - seg.energy;
                (id, w * (-d * d / (2.0 * ENERGY_MATCH_WIDTH.powi(2))).exp())
            })
            .collect();
        let total: f64 = weights.iter().map(|(_, w)| w).sum();
        let mut x = rng.random::<f64>() * total;
        let mut pick = weights[weights.len() - 1].0;
        for &(id, w) in &weights {
            if x < w {
                pick = id;
                break;
            }
            x -= w;
        }
        out.push(Placed {
            move_id: pick,
            mirrored: first_side ^ (i % 2 == 1),
            start_beat: seg.start_beat,
            n_beats: seg.n_beats,
            energy: seg.energy,
            size: style.size * (0.8 + 0.3 * seg.energy) * rng.random_range(0.95..1.05),
        });
    }
    out
}
