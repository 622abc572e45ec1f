use dancebot_choreo::{choreograph_detailed, Genre};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let song = dancebot_music::Song::from_file(&a[1]).unwrap();
    let g: Genre = a[2].parse().unwrap();
    let seed: u64 = a[3].parse().unwrap();
    let f: usize = a[4].parse().unwrap();
    let c = choreograph_detailed(&song, g, seed).unwrap();
    let t = f as f64 / 30.0;
    for m in &c.moves { if m.start_s <= t && t < m.end_s { println!("{m:?}"); } }
    let j = c.motion.joints();
    for k in f.saturating_sub(3)..f + 3 {
        let p = c.motion.poses[k];
        let ang = |v: [f64; 3]| (v[0]*v[0]+v[1]*v[1]+v[2]*v[2]).sqrt();
        println!("{k}: ankleL {:.3} ankleR {:.3} kneeL {:.3} contacts {:?} ankleLy {:.3} toeLy {:.3} ankleRy {:.3} pelvis {:?}", ang(p[7]), ang(p[8]), p[4][0], c.motion.contacts[k], j[k][7][1], j[k][10][1], j[k][8][1], c.motion.trans[k]);
    }
}
