//! FK frames/s and BVH parsing MB/s, single-threaded. Run: `cargo bench -p dancebot-motion`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dancebot_motion::bvh::{Bvh, NonRootTranslation};
use dancebot_motion::fk::fk_positions;
use std::hint::black_box;
use std::path::Path;

fn shared() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

fn bench_fk(c: &mut Criterion) {
    // A fixed non-trivial pose for every joint (FK cost does not depend on the values).
    let pose: [[f64; 3]; 52] = std::array::from_fn(|j| {
        let x = j as f64 * 0.37;
        [0.3 * x.sin(), 0.2 * x.cos(), 0.1 * (2.0 * x).sin()]
    });
    let frames = 1000;
    let mut g = c.benchmark_group("fk");
    g.throughput(Throughput::Elements(frames));
    g.bench_function("smplx_skeleton_frames", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for t in 0..frames {
                let j = fk_positions(black_box(&pose), &[t as f64 * 1e-3, 0.0, 0.0]);
                acc += j[54][0];
            }
            acc
        })
    });
    g.finish();
}

fn bench_bvh(c: &mut Criterion) {
    let path = shared().join("data/motion/animated_drawings/jesse_dance.bvh");
    let text = std::fs::read_to_string(&path).expect("shared/ data is beside the repository");
    let mut g = c.benchmark_group("bvh");
    g.throughput(Throughput::Bytes(text.len() as u64));
    g.sample_size(20);
    g.bench_function("parse_jesse_dance", |b| {
        b.iter(|| Bvh::parse(black_box(&text)).unwrap())
    });
    let bvh = Bvh::parse(&text).unwrap();
    g.bench_function("parse_and_pose_jesse_dance", |b| {
        b.iter(|| {
            Bvh::parse(black_box(&text))
                .unwrap()
                .rig_clip(NonRootTranslation::Auto)
        })
    });
    g.throughput(Throughput::Elements(bvh.frames() as u64));
    g.bench_function("segment_view_frames_jesse_dance", |b| {
        let clip = bvh.rig_clip(NonRootTranslation::Auto);
        b.iter(|| {
            dancebot_motion::rig::rig_segment_view(black_box(&clip), &Default::default()).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_fk, bench_bvh);
criterion_main!(benches);
