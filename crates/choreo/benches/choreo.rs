//! Choreographer throughput: frames per second of `choreograph` (plan, render, leg IK)
//! on the synthesized 120-BPM demo song, one genre per family.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dancebot_choreo::{choreograph, plan, Genre};
use dancebot_music::{demo::demo_song, Song};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let d = demo_song(120.0, 16);
    let song = Song::from_samples(&d.samples, d.sample_rate, "demo").expect("demo song analyses");
    let mut g = c.benchmark_group("choreograph");
    g.sample_size(10);
    g.throughput(Throughput::Elements(song.n_frames as u64));
    for genre in [Genre::Hiphop, Genre::ShenYun, Genre::Miao] {
        g.bench_function(genre.name(), |b| {
            b.iter(|| choreograph(black_box(&song), genre, 0).expect("dance"))
        });
    }
    g.bench_function("plan_only", |b| {
        b.iter(|| plan(black_box(&song), Genre::Jazz, 0).expect("plan"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
