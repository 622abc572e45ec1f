use crate::common::*;
use dancebot_servo::player::StopCause;
use dancebot_servo::{Clock, HwFault, PlayOptions, PlayReport, VirtualClock};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Run a 10-s dance with one fault and return the report and the fault's onset time.
fn run_with(name: &str, fault: &str) -> (PlayReport, f64, f64) {
    let mut rig = Rig::virtual_time(name, &[fault]);
    let traj = dance(&rig.robot, 10.0);
    let opts = PlayOptions::default();
    let period = 1.0 / opts.rate_hz;
    let report = rig.play(&traj, opts).report.unwrap();
    let onset = rig.emu.state().onsets[0]
        .unwrap_or_else(|| panic!("{name} {fault}: fault never fired; {:?}", report.stop))
        .as_secs_f64();
    (report, onset, period)
}

fn assert_prompt(name: &str, fault: &str, r: &PlayReport, onset: f64, period: f64) {
    let lag = r.stop_at_s - onset;
    assert!(
        lag >= -1e-9 && lag <= 2.0 * period + 1e-9,
        "{name} {fault}: stop {:.3} s after onset ({:?})",
        lag,
        r.stop
    );
    assert!(
        r.events.iter().any(|e| e.text.starts_with("stop: ")),
        "stop is logged"
    );
}

#[test]
fn dropped_servo_stops_within_two_cycles() {
    for name in ["op3", "sts18"] {
        let (r, onset, period) = run_with(name, "drop:5@1");
        assert!(
            matches!(r.stop, StopCause::NoResponse { motor_id: 5, .. }),
            "{name}: {:?}",
            r.stop
        );
        assert!(r.retries > 0);
        assert_prompt(name, "drop", &r, onset, period);
    }
}

#[test]
fn corrupt_status_stops_within_two_cycles() {
    for name in ["op3", "sts18"] {
        let (r, onset, period) = run_with(name, "corrupt:4@1");
        assert!(
            matches!(r.stop, StopCause::CorruptStatus { motor_id: 4, .. }),
            "{name}: {:?}",
            r.stop
        );
        assert_prompt(name, "corrupt", &r, onset, period);
    }
}

#[test]
fn late_replies_stop_within_two_cycles() {
    for name in ["op3", "sts18"] {
        let (r, onset, period) = run_with(name, "delay=400:2@1");
        assert!(
            matches!(r.stop, StopCause::NoResponse { .. }),
            "{name}: {:?}",
            r.stop
        );
        assert_prompt(name, "delay", &r, onset, period);
    }
}

#[test]
fn hardware_error_bits_stop_within_two_cycles() {
    for (name, fault, want) in [
        ("op3", "error=overload:7@1", HwFault::Overload),
        ("sts18", "error=overheat:7@1", HwFault::Overheat),
        ("sts18", "error=voltage:2@0.5", HwFault::Voltage),
    ] {
        let (r, onset, period) = run_with(name, fault);
        match &r.stop {
            StopCause::HardwareError { faults, .. } => assert_eq!(faults, &vec![want], "{name}"),
            other => panic!("{name} {fault}: {other:?}"),
        }
        assert_prompt(name, fault, &r, onset, period);
    }
}

#[test]
fn over_temperature_stops_within_two_cycles() {
    for name in ["op3", "sts18"] {
        let (r, onset, period) = run_with(name, "overheat=85:3@2");
        match r.stop {
            StopCause::OverTemperature {
                motor_id,
                temperature_c,
                ..
            } => {
                assert_eq!(motor_id, 3);
                assert_eq!(temperature_c, 85.0);
            }
            ref other => panic!("{name}: {other:?}"),
        }
        assert_prompt(name, "overheat", &r, onset, period);
    }
}

#[test]
fn unplugged_adapter_stops_within_two_cycles() {
    for name in ["op3", "sts18"] {
        let (r, onset, period) = run_with(name, "unplug@1");
        assert!(
            matches!(
                r.stop,
                StopCause::PortLost { .. } | StopCause::NoResponse { .. }
            ),
            "{name}: {:?}",
            r.stop
        );
        assert_prompt(name, "unplug", &r, onset, period);
    }
}

/// Ctrl-C is a flag the signal handler sets; here a clock that sets it at t = 4 s.
struct InterruptAt {
    inner: VirtualClock,
    at: Duration,
    flag: Arc<AtomicBool>,
}

impl Clock for InterruptAt {
    fn now(&self) -> Duration {
        self.inner.now()
    }
    fn sleep_until(&self, t: Duration) {
        self.inner.sleep_until(t);
        if t >= self.at {
            self.flag.store(true, Ordering::SeqCst);
        }
    }
}

#[test]
fn ctrl_c_ramps_to_rest_and_switches_torque_off() {
    let flag = Arc::new(AtomicBool::new(false));
    let clock = Arc::new(InterruptAt {
        inner: VirtualClock::new(),
        at: Duration::from_secs(4),
        flag: flag.clone(),
    });
    let mut rig = Rig::with_clock(robot("op3"), &[], clock);
    let robot = rig.robot.clone();
    let traj = dance(&robot, 10.0);
    let r = rig
        .play_as(&robot, &traj, PlayOptions::default(), &flag, &mut |_| {})
        .report
        .unwrap();
    assert_eq!(r.stop, StopCause::Interrupted);
    assert!(
        r.stop_at_s - 4.0 <= 2.0 / 50.0 + 1e-9,
        "stopped at {}",
        r.stop_at_s
    );
    let st = rig.emu.state();
    assert!(st.servos.iter().all(|s| !s.torque_on()));
    // The last goals are the rest pose.
    for (i, j) in robot.joints.iter().enumerate() {
        let last = st
            .goals
            .iter()
            .rev()
            .find(|g| g.motor_id == j.motor_id)
            .unwrap();
        assert!(
            (last.ticks - j.rad_to_ticks(robot.rest_pose[i])).abs() <= 1,
            "{}",
            j.name
        );
    }
}
