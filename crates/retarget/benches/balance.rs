//! The balance stabilizer's compute per control cycle (one core; goal ≤ 0.2 ms for 20
//! joints) and the ZMP preview planner's speed in frames/s.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dancebot_retarget::balance::{ImuSample, Reference, Stabilizer};
use dancebot_retarget::external::nalgebra::{Isometry3, Translation3, UnitQuaternion};
use dancebot_retarget::preview::PreviewControl;
use dancebot_retarget::Robot;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("stabilizer_cycle");
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let mut stab = Stabilizer::new(&robot, 125.0).unwrap();
        let reference = Reference {
            base: Isometry3::from_parts(
                Translation3::new(0.0, 0.0, 0.25),
                UnitQuaternion::identity(),
            ),
            stance: [true, false],
        };
        let imu = ImuSample {
            gyro: [0.05, -0.1, 0.0],
            accel: [0.3, -0.2, 9.8],
            orientation: Some([0.999, 0.02, -0.03, 0.0]),
        };
        let plan = robot.rest_pose.clone();
        let mut goals = plan.clone();
        g.throughput(Throughput::Elements(1));
        g.bench_function(format!("{name}_{}_joints", robot.joints.len()), |b| {
            b.iter(|| {
                goals.copy_from_slice(&plan);
                black_box(stab.update(Some(black_box(&imu)), &reference, &mut goals))
            })
        });
    }
    g.finish();

    // A 3-minute clip at 50 fps with a step every second.
    let pc = PreviewControl::new(0.02, 0.2, 1.6, 1.0, 1e-6);
    let zmp: Vec<f64> = (0..9000)
        .map(|i| if (i / 50) % 2 == 0 { 0.04 } else { -0.04 })
        .collect();
    let mut g = c.benchmark_group("preview_plan");
    g.sample_size(20);
    g.throughput(Throughput::Elements(zmp.len() as u64));
    g.bench_function("3min_50fps", |b| {
        b.iter(|| black_box(pc.plan(black_box(&zmp))))
    });
    g.bench_function("gains_riccati", |b| {
        b.iter(|| black_box(PreviewControl::new(0.02, 0.2, 1.6, 1.0, 1e-6)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
