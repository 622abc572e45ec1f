//! The song starts in step with the dance: the player's music t = 0, the latency offset and
//! the sink's own output latency, on the virtual clock over the emulator.
use crate::common::*;
use dancebot_servo::audio::{self, MusicSink};
use dancebot_servo::player::{sample, StopCause};
use dancebot_servo::ServoError;
use dancebot_servo::{Clock, PlayOptions, VirtualClock};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// A sound card that records when it was started and where in the song.
struct Recorder {
    clock: Arc<VirtualClock>,
    output_latency_s: f64,
    started: Option<(f64, f64)>,
}

impl MusicSink for Recorder {
    fn output_latency_s(&self) -> f64 {
        self.output_latency_s
    }
    fn play_from(&mut self, offset_s: f64) -> Result<(), ServoError> {
        assert!(self.started.is_none(), "started twice");
        self.started = Some((self.clock.now().as_secs_f64(), offset_s));
        Ok(())
    }
}

/// Play a 5-s dance with the sink started from the player's cue; return the music t = 0,
/// the sink's (start time, song offset), and check that every dance goal equals the
/// trajectory at the song position then leaving the device, shifted by the latency.
fn in_step(latency_s: f64, start_delay_s: f64, output_latency_s: f64) -> (f64, f64, f64) {
    let mut rig = Rig::virtual_time("sts18", &[]);
    let robot = rig.robot.clone();
    let traj = dance(&robot, 5.0);
    let opts = PlayOptions {
        latency_s,
        start_delay_s,
        ..Default::default()
    };
    let clock = rig.clock.clone();
    let mut sink = Recorder {
        clock: clock.clone(),
        output_latency_s,
        started: None,
    };
    let run = rig.play_as(&robot, &traj, opts, &AtomicBool::new(false), &mut |t0| {
        let c = audio::cue(t0, clock.now(), latency_s, sink.output_latency_s());
        audio::start_at(&mut sink, clock.as_ref(), c, &mut || false).unwrap();
    });
    let report = run.report.unwrap();
    assert_eq!(report.stop, StopCause::Finished, "{:?}", report.events);
    let t0 = run.music_t0.unwrap().as_secs_f64();
    let (start, offset) = sink.started.expect("the song never started");
    let mut checked = 0;
    for (i, j) in robot.joints.iter().enumerate() {
        let col = traj.joint_index(&j.name).unwrap();
        for (t, ticks) in rig.goals_of(j.motor_id) {
            if t < t0 - 1e-9 || t >= report.stop_at_s - 1e-9 {
                continue;
            }
            let heard = t - start - output_latency_s + offset;
            // The user's trim on top of the servos' own lag (arms and head).
            let want = j.rad_to_ticks(sample(
                &traj,
                col,
                heard + latency_s + robot.command_lead_s(i),
            ));
            assert!(
                (ticks - want).abs() <= 1,
                "servo {} at {t:.3}: {ticks}, want {want} (song at {heard:.3})",
                j.motor_id
            );
            checked += 1;
        }
    }
    assert!(
        checked > 4 * 50 * robot.joints.len(),
        "{checked} goals checked"
    );
    (t0, start, offset)
}

#[test]
fn servo_latency_starts_the_song_at_t0_less_the_device_buffer() {
    let (t0, start, offset) = in_step(0.04, 0.3, 0.05);
    assert!((start - (t0 - 0.05)).abs() < 1e-6, "{start} vs t0 {t0}");
    assert_eq!(offset, 0.0);
}

#[test]
fn audio_latency_starts_the_song_early() {
    let (t0, start, offset) = in_step(-0.12, 0.3, 0.02);
    assert!((start - (t0 - 0.14)).abs() < 1e-6, "{start} vs t0 {t0}");
    assert_eq!(offset, 0.0);
}

#[test]
fn a_start_delay_too_short_for_the_latency_skips_into_the_song() {
    // The song should start 200 ms before t0 but the cue comes only 50 ms before it.
    let (t0, start, offset) = in_step(-0.2, 0.05, 0.0);
    assert!((start - (t0 - 0.05)).abs() < 1e-6, "{start} vs t0 {t0}");
    assert!((offset - 0.15).abs() < 1e-6, "{offset}");
}
