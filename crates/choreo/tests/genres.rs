//! Genre separation: on the same song, two genres differ far more in the official
//! kinetic features than two seeds of one genre.

use crate::common::{dance, song};
use crate::metrics::kinetic_sliced;
use dancebot_choreo::Genre;

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn genres_differ_far_more_than_seeds() {
    let s = song("Choice");
    let seeds = [0u64, 1];
    let feats: Vec<Vec<Vec<f64>>> = Genre::ALL
        .iter()
        .map(|&g| {
            seeds
                .iter()
                .map(|&sd| kinetic_sliced(&dance(s, g, sd).motion))
                .collect()
        })
        .collect();
    // z-score every dimension over all dances, as FID_k/Div_k normalise.
    let all: Vec<&Vec<f64>> = feats.iter().flatten().collect();
    let dims = all[0].len();
    let mean: Vec<f64> = (0..dims)
        .map(|d| all.iter().map(|f| f[d]).sum::<f64>() / all.len() as f64)
        .collect();
    let std: Vec<f64> = (0..dims)
        .map(|d| {
            (all.iter().map(|f| (f[d] - mean[d]).powi(2)).sum::<f64>() / all.len() as f64).sqrt()
                + 1e-10
        })
        .collect();
    let z: Vec<Vec<Vec<f64>>> = feats
        .iter()
        .map(|g| {
            g.iter()
                .map(|f| (0..dims).map(|d| (f[d] - mean[d]) / std[d]).collect())
                .collect()
        })
        .collect();
    let n = Genre::ALL.len();
    let within: f64 = (0..n).map(|g| dist(&z[g][0], &z[g][1])).sum::<f64>() / n as f64;
    let mut between = Vec::new();
    let mut cross_family = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            let d = dist(&z[a][0], &z[b][0]);
            between.push(d);
            if Genre::ALL[a].family() != Genre::ALL[b].family() {
                cross_family.push(d);
            }
        }
    }
    let mean_between = between.iter().sum::<f64>() / between.len() as f64;
    let mean_cross = cross_family.iter().sum::<f64>() / cross_family.len() as f64;
    let min_between = between.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "kinetic distance (z-scored 66-d): seeds of one genre {within:.3}, two genres {mean_between:.3} \
         (min {min_between:.3}), two families {mean_cross:.3}; ratio {:.2}",
        mean_between / within
    );
    assert!(
        mean_between > 2.0 * within,
        "between {mean_between} within {within}"
    );
    assert!(
        mean_cross > 2.5 * within,
        "cross-family {mean_cross} within {within}"
    );
}

#[test]
fn a_genre_dances_mostly_its_own_family() {
    let s = song("Hungarian");
    for g in Genre::ALL {
        let c = dance(s, g, 2);
        let own = c.moves.iter().filter(|m| m.family == g.family()).count();
        assert!(
            own * 10 >= c.moves.len() * 6,
            "{g}: {own} of {} moves from its family",
            c.moves.len()
        );
    }
}
