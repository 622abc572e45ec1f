//! The figures of the choreographer's issue note, on every song in
//! `../shared/data/music` and every genre: BAS (official 4-s slices), PFC per 120-frame
//! slice and foot skate against the real clips in `../shared/data/motion`, and genre
//! separation in the official kinetic features.
//!
//! `cargo run --release -p dancebot-choreo --example measure [SEEDS]`

#[path = "../tests/metrics.rs"]
#[allow(dead_code)]
mod metrics;

use dancebot_choreo::{choreograph, Genre, GenreFamily};
use dancebot_motion::metrics::foot_skate;
use dancebot_music::Song;
use metrics::{
    bas_sliced, kinetic_sliced, pfc_sliced, skate_flagged_and_detected, slice_music_beats,
};
use std::path::{Path, PathBuf};

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.retain(|p| p.extension().is_some_and(|x| x == ext));
    v.sort();
    v
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n_seeds: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2);
    let sh = shared();

    println!("== real clips (same code: segment view, PFC per 120-frame slice, foot skate)");
    let mut real = vec![
        sh.join("data/motion/animated_drawings/jesse_dance.bvh"),
        sh.join("data/motion/isaacgymenvs/amp_humanoid_dance.npy"),
    ];
    real.extend(files(
        &sh.join("data/motion/animated_drawings_history"),
        "bvh",
    ));
    let (mut rp, mut rs) = (Vec::new(), Vec::new());
    for p in &real {
        let v = dancebot_motion::load_segments(p)?;
        let (pfc, sk) = (pfc_sliced(&v), foot_skate(&v).mean_mm_s);
        println!(
            "  {:<40} PFC {pfc:7.3}  skate {sk:6.1} mm/s",
            p.file_name().unwrap().to_string_lossy()
        );
        rp.push(pfc);
        rs.push(sk);
    }
    println!(
        "  mean PFC {:.3}, mean skate {:.1} mm/s",
        mean(&rp),
        mean(&rs)
    );

    let mut songs = vec![sh.join("data/music/madmom/audio/sample.wav")];
    songs.extend(files(&sh.join("data/music/librosa_data"), "ogg"));
    let (mut all_bas, mut all_pfc, mut all_skate, mut all_det) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut fam_bas: Vec<(GenreFamily, f64)> = Vec::new();
    for path in &songs {
        let song = Song::from_file(path)?;
        let music = slice_music_beats(&song);
        println!(
            "== {} ({:.1} s, {:.1} BPM, {} slices)",
            song.name,
            song.duration_s,
            song.tempo_bpm,
            music.len()
        );
        let mut feats: Vec<Vec<Vec<f64>>> = Vec::new();
        for g in Genre::ALL {
            let mut per_seed = Vec::new();
            let mut line = Vec::new();
            for seed in 0..n_seeds {
                let m = choreograph(&song, g, seed)?;
                let (bas, n) = bas_sliced(&music, &m);
                let pfc = pfc_sliced(&m.segment_view());
                let (flag, det) = skate_flagged_and_detected(&m);
                if n > 0 {
                    all_bas.push(bas);
                    fam_bas.push((g.family(), bas));
                }
                all_pfc.push(pfc);
                all_skate.push(flag.mean_mm_s);
                all_det.push(det.mean_mm_s);
                line.push(format!(
                    "BAS {bas:.3} PFC {pfc:.3} skate {:.1}/{:.1}",
                    flag.mean_mm_s, det.mean_mm_s
                ));
                per_seed.push(kinetic_sliced(&m));
            }
            println!("  {g:<13} {}", line.join(" | "));
            feats.push(per_seed);
        }
        if n_seeds >= 2 && feats[0][0].iter().any(|x| *x != 0.0) {
            let flat: Vec<&Vec<f64>> = feats.iter().flatten().collect();
            let d = flat[0].len();
            let mu: Vec<f64> = (0..d)
                .map(|k| mean(&flat.iter().map(|f| f[k]).collect::<Vec<_>>()))
                .collect();
            let sd: Vec<f64> = (0..d)
                .map(|k| {
                    (mean(
                        &flat
                            .iter()
                            .map(|f| (f[k] - mu[k]).powi(2))
                            .collect::<Vec<_>>(),
                    ))
                    .sqrt()
                        + 1e-10
                })
                .collect();
            let z = |f: &Vec<f64>| -> Vec<f64> { (0..d).map(|k| (f[k] - mu[k]) / sd[k]).collect() };
            let dist = |a: &[f64], b: &[f64]| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            let within = mean(
                &feats
                    .iter()
                    .map(|g| dist(&z(&g[0]), &z(&g[1])))
                    .collect::<Vec<_>>(),
            );
            let mut between = Vec::new();
            for a in 0..feats.len() {
                for b in a + 1..feats.len() {
                    between.push(dist(&z(&feats[a][0]), &z(&feats[b][0])));
                }
            }
            println!(
                "  kinetic separation: seeds {within:.2}, genres {:.2} (ratio {:.2})",
                mean(&between),
                mean(&between) / within
            );
        }
    }
    println!("== overall");
    println!(
        "  BAS mean {:.3} over {} dances (min {:.3})",
        mean(&all_bas),
        all_bas.len(),
        all_bas.iter().copied().fold(1.0, f64::min)
    );
    for f in [
        GenreFamily::Street,
        GenreFamily::ChineseClassical,
        GenreFamily::Folk,
    ] {
        let v: Vec<f64> = fam_bas
            .iter()
            .filter(|(g, _)| *g == f)
            .map(|(_, b)| *b)
            .collect();
        println!("    {f:?}: {:.3}", mean(&v));
    }
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "  PFC mean {:.4} max {:.4} (real mean {:.3})",
        mean(&all_pfc),
        max(&all_pfc),
        mean(&rp)
    );
    println!(
        "  skate mean {:.2} mm/s with own flags (max {:.2}), {:.1} mm/s detected (max {:.1}); real mean {:.1}",
        mean(&all_skate),
        max(&all_skate),
        mean(&all_det),
        max(&all_det),
        mean(&rs)
    );
    Ok(())
}
