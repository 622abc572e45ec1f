//! The official evaluation figures (GCDance `eval/`, spec §7) on choreographer output:
//! BAS on 4-s slices, PFC per slice, foot skate, and the FID_k kinetic features for
//! genre separation. Kinematic beats, PFC and foot skate are the motion crate's, BAS and
//! the music beats the music crate's; only the kinetic features (which no lower crate
//! has) are implemented here, checked against the golden files in `golden.rs`.

use dancebot_motion::metrics::{
    foot_skate, kinematic_beats, pfc, pfc_points_from_view, resample_points, FootSkate,
};
use dancebot_motion::{Motion, SegmentView};
use dancebot_music::{bas_music_beats, beat_alignment_score, Song, MODEL_SR};

/// Slice length and stride of the official test set (120 frames, 60-frame stride).
pub const SLICE: usize = 120;
pub const STRIDE: usize = 60;

/// Music beats of the official 4-s slices (2-s stride) of a song, through the GCDance
/// path (percussive onset envelope, beat tracker, frames < 119).
pub fn slice_music_beats(song: &Song) -> Vec<Vec<usize>> {
    let win = 4 * MODEL_SR as usize;
    let hop = 2 * MODEL_SR as usize;
    (0..)
        .map(|k| k * hop)
        .take_while(|a| a + win <= song.samples.len())
        .map(|a| bas_music_beats(&song.samples[a..a + win], SLICE - 1))
        .collect()
}

/// BAS of a dance over those slices: motion beats from each slice's FK joints. Returns
/// the mean over slices that have music beats, and their count.
pub fn bas_sliced(music_beats: &[Vec<usize>], motion: &Motion) -> (f64, usize) {
    let joints = motion.joints();
    let scores: Vec<f64> = music_beats
        .iter()
        .enumerate()
        .take_while(|(k, _)| k * STRIDE + SLICE <= joints.len())
        .filter_map(|(k, mb)| {
            beat_alignment_score(
                mb,
                &kinematic_beats(&joints[k * STRIDE..k * STRIDE + SLICE]),
            )
        })
        .collect();
    let n = scores.len();
    (scores.iter().sum::<f64>() / n.max(1) as f64, n)
}

/// PFC the way the official evaluation reports it, on any source through the same code:
/// the key-segment view (z-up, so the up axis is right for every source), resampled to
/// 30 fps, cut into the 120-frame slices of the test set, PFC per slice, mean.
pub fn pfc_sliced(view: &SegmentView) -> f64 {
    let pts = resample_points(&pfc_points_from_view(view), view.fps);
    let clips: Vec<f64> = (0..)
        .map(|k| k * STRIDE)
        .take_while(|s| s + SLICE <= pts.len())
        .map(|s| pfc(&pts[s..s + SLICE], 2))
        .collect();
    if clips.is_empty() {
        return pfc(&pts, 2);
    }
    clips.iter().sum::<f64>() / clips.len() as f64
}

/// Foot skate of a motion with its own contact flags and with contacts detected the way
/// they are for sources without flags (BVH), so both compare with real clips.
pub fn skate_flagged_and_detected(m: &Motion) -> (FootSkate, FootSkate) {
    let flagged = foot_skate(&m.segment_view());
    let mut bare = m.clone();
    bare.contacts.clear();
    (flagged, foot_skate(&bare.segment_view()))
}

/// Bailando/AIST++ kinetic features (the motion crate's, golden-checked there) of body
/// joints 0..21 relative to the root at frame 0, as GC's FID_k feeds them: 66-d.
pub fn kinetic_features(joints: &[[[f64; 3]; 55]]) -> Vec<f64> {
    let root0 = joints[0][0];
    let pos: Vec<Vec<nalgebra::Vector3<f64>>> = joints
        .iter()
        .map(|f| {
            f[..22]
                .iter()
                .map(|p| nalgebra::Vector3::new(p[0] - root0[0], p[1] - root0[1], p[2] - root0[2]))
                .collect()
        })
        .collect();
    dancebot_motion::metrics::kinetic_features(&pos)
}

/// Mean kinetic feature vector over the 120-frame slices of a motion.
pub fn kinetic_sliced(motion: &Motion) -> Vec<f64> {
    let j = motion.joints();
    let starts: Vec<usize> = (0..)
        .map(|k| k * STRIDE)
        .take_while(|s| s + SLICE <= j.len())
        .collect();
    let mut mean = vec![0.0; 66];
    for &s in &starts {
        for (m, f) in mean.iter_mut().zip(kinetic_features(&j[s..s + SLICE])) {
            *m += f / starts.len() as f64;
        }
    }
    mean
}
