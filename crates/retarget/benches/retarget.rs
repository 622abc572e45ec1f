//! Retarget throughput on one core with every constraint on (frames/s of output).
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dancebot_retarget::{retarget, RetargetOptions, Robot};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let clip = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/motion/animated_drawings/jesse_dance.bvh");
    let view = dancebot_motion::load_segments(&clip).expect("shared clip");
    let mut g = c.benchmark_group("retarget");
    g.sample_size(10);
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let o = RetargetOptions::default();
        let frames = retarget(&view, &robot, &o).unwrap().trajectory.frames();
        g.throughput(Throughput::Elements(frames as u64));
        g.bench_function(format!("{name}/jesse_dance"), |b| {
            b.iter(|| retarget(&view, &robot, &o).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
