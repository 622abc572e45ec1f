use crate::common::*;
use dancebot_servo::RealClock;
use std::sync::Arc;

fn scan_finds_every_servo(name: &str) {
    let robot = robot(name);
    let emu = emulator(&robot, &[], Arc::new(RealClock::new()));
    let mut bus = open(&robot, &emu);
    let found = bus.scan(0..=252).unwrap();
    let mut want: Vec<(u8, u16)> = robot
        .joints
        .iter()
        .map(|j| (j.motor_id, j.servo.model_number))
        .collect();
    want.sort();
    let got: Vec<(u8, u16)> = found.iter().map(|f| (f.motor_id, f.model_number)).collect();
    assert_eq!(got, want);
    assert!(found.iter().all(|f| f.model.is_some()));
}

#[test]
fn scan_finds_every_op3_servo() {
    scan_finds_every_servo("op3");
}

#[test]
fn scan_finds_every_sts18_servo() {
    scan_finds_every_servo("sts18");
}

#[test]
fn register_write_read_round_trip_both_protocols() {
    for name in ["op3", "sts18"] {
        let robot = robot(name);
        let emu = emulator(&robot, &[], Arc::new(RealClock::new()));
        let mut bus = open(&robot, &emu);
        let j = &robot.joints[3];
        let table = dancebot_servo::player::table_of(&robot, j).unwrap();
        bus.set_torque(&table, &[j.motor_id], true).unwrap();
        let r = bus.read(j.motor_id, table.torque_enable.addr, 1).unwrap();
        assert_eq!(r.data, vec![1], "{name}");
        if let Some(lock) = table.lock {
            assert_eq!(bus.read(j.motor_id, lock.addr, 1).unwrap().data, vec![1]);
        }
        bus.write_goals(&table, &[(j.motor_id, 2100)]).unwrap();
        let g = bus
            .read(
                j.motor_id,
                table.goal_position.addr,
                u16::from(table.goal_position.size),
            )
            .unwrap();
        assert_eq!(table.decode(table.goal_position, &g.data), 2100, "{name}");
        let states = bus
            .read_states(&table, &[robot.joints[0].motor_id, j.motor_id])
            .unwrap();
        assert!(states.iter().all(|s| s.is_ok()), "{name}: {states:?}");
        let v = states[1].as_ref().unwrap().voltage_v;
        assert!(v > 7.0, "{name}: voltage {v}");
    }
}
