use crate::common::*;

fn scan_finds_every_servo(name: &str) {
    let mut rig = Rig::real_time(name);
    let found = rig.bus.scan(0..=252).unwrap();
    let mut want: Vec<(u8, u16)> = rig
        .robot
        .joints
        .iter()
        .map(|j| (j.motor_id, j.servo.model_number))
        .collect();
    // The profile's IMU board answers too (the OP3's OpenCR at id 200).
    if let Some(dancebot_retarget::balance::ImuBoard::OpenCr { id }) =
        rig.robot.imu.as_ref().map(|i| i.board)
    {
        want.push((id, dancebot_servo::imu::OPENCR_MODEL_NUMBER));
    }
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
        let Rig {
            robot,
            emu: _emu,
            mut bus,
            ..
        } = Rig::real_time(name);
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

#[test]
fn scs_without_sync_read_falls_back_to_reads_big_endian() {
    use dancebot_servo::emulator::VirtualServo;
    let scs = dancebot_servo::table::by_name("SCS0009").unwrap();
    let servos = (1..=3)
        .map(|id| VirtualServo::new(id, scs.clone(), 300 + i32::from(id)))
        .collect();
    let (_emu, mut bus) = bus_of(dancebot_servo::Protocol::FeetechScs, servos);
    let found = bus.scan(0..=10).unwrap();
    assert_eq!(
        found
            .iter()
            .map(|f| (f.motor_id, f.model_number))
            .collect::<Vec<_>>(),
        vec![(1, 1284), (2, 1284), (3, 1284)]
    );
    let states = bus.read_states(&scs, &[1, 2, 3]).unwrap();
    let pos: Vec<i32> = states
        .iter()
        .map(|s| s.as_ref().unwrap().position_ticks)
        .collect();
    assert_eq!(pos, vec![301, 302, 303]);
}

#[test]
fn xl320_and_xm430_report_hardware_errors() {
    use dancebot_servo::emulator::VirtualServo;
    use dancebot_servo::HwFault;
    for (name, fault) in [
        ("XL-320", HwFault::Overload),
        ("XL-320", HwFault::Voltage),
        ("XM430-W350", HwFault::Overheat),
        ("XL430-W250", HwFault::Overload),
    ] {
        let t = dancebot_servo::table::by_name(name).unwrap();
        let mut faulty = VirtualServo::new(2, t.clone(), 500);
        faulty.inject(fault);
        let servos = vec![VirtualServo::new(1, t.clone(), 500), faulty];
        let (_emu, mut bus) = bus_of(dancebot_servo::Protocol::Dynamixel, servos);
        let states = bus.read_states(&t, &[1, 2]).unwrap();
        let s1 = states[0].as_ref().unwrap();
        let s2 = states[1].as_ref().unwrap();
        assert_eq!((s1.position_ticks, s1.fault_bits), (500, 0), "{name}");
        assert_eq!(t.faults(s2.fault_bits), vec![fault], "{name}");
    }
}
