//! The dance page (index.html): its size and self-containment, and in headless Chromium
//! (installed the project's way when missing, see `cdp::chromium`): no console errors, the
//! robot drawn where it stands and posed per frame with the URDF's link frames, play moving
//! the song and the pose together, and a failed-check marker seeking to its frame.

use crate::cdp::{chromium, Browser, Screenshot};
use crate::common::planted;
use dancebot_motion::{Motion, MotionFormat};
use dancebot_retarget::{Robot, Trajectory};
use dancebot_sim::{
    check_builtin, trajectory_poses, write_page, PageAudio, PageInput, Recording, Report,
    Thresholds,
};
use std::path::{Path, PathBuf};

/// `secs` of op3 raising both arms (shoulder pitches ramp by 1.4 rad over the clip) with the
/// feet planted, at 30 fps.
fn arms(robot: &Robot, secs: f64) -> Trajectory {
    let n = (secs * 30.0) as usize;
    let angles = (0..n)
        .map(|k| {
            let a = 1.4 * k as f64 / n as f64;
            let mut q = robot.rest_pose.clone();
            for (i, j) in robot.joints.iter().enumerate() {
                if j.name.contains("sho_pitch") {
                    q[i] += if j.name.starts_with('l') { a } else { -a };
                }
            }
            q
        })
        .collect();
    planted(robot, angles, 30.0)
}

/// A human standing in the SMPL-X rest pose for `frames` frames at 30 fps.
fn still_human(frames: usize) -> dancebot_motion::SegmentView {
    Motion {
        fps: 30.0,
        poses: vec![[[0.0; 3]; 52]; frames],
        trans: vec![[0.0, 0.9, 0.0]; frames],
        contacts: Vec::new(),
        format: MotionFormat::Generated {
            generator: "page test".into(),
        },
    }
    .segment_view()
}

/// A check that fails on the COM margin (1 m asked for), so the page has a marker.
fn failing_check(traj: &Trajectory, robot: &Robot) -> Report {
    let t = Thresholds {
        com_margin_mm_min: 1000.0,
        ..Thresholds::default()
    };
    let r = check_builtin(traj, robot, &t).unwrap();
    assert!(
        !r.passed && r.failures[0].contains("centre of mass"),
        "{:?}",
        r.failures
    );
    r
}

fn tone(secs: f64, rate: u32) -> Vec<f32> {
    (0..(secs * rate as f64) as usize)
        .map(|i| 0.2 * (2.0 * std::f32::consts::PI * 440.0 * i as f32 / rate as f32).sin())
        .collect()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dancebot-page-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

struct Fixture {
    robot: Robot,
    traj: Trajectory,
    report: Report,
    page: PathBuf,
}

/// A 7-s page with the song beside it, a human and a failing check.
fn fixture(name: &str) -> Fixture {
    let robot = Robot::load("op3").unwrap();
    let traj = arms(&robot, 7.0);
    let report = failing_check(&traj, &robot);
    let human = still_human(traj.frames());
    let samples = tone(8.0, 22050);
    let dir = temp_dir(name);
    let files = write_page(
        &dir,
        &PageInput {
            human: Some(&human),
            beats_s: &[0.5, 1.0, 1.5, 2.0],
            downbeats_s: &[0.5],
            audio: PageAudio::Samples {
                samples: &samples,
                rate: 22050,
            },
            ..PageInput::new("page test".into(), &traj, &robot, &report)
        },
    )
    .unwrap();
    assert_eq!(files, [dir.join("index.html"), dir.join("song.wav")]);
    Fixture {
        robot,
        traj,
        report,
        page: dir.join("index.html"),
    }
}

fn url(page: &Path, query: &str) -> String {
    format!("file://{}{query}", page.display())
}

/// Pixels in the robot's blue inside `b` (x0, y0, x1, y1) — the planned robot is
/// #3050d0, lit; the human is red-brown and the floor grey.
fn robot_pixels(s: &Screenshot, b: [f64; 4]) -> Vec<bool> {
    let (x0, y0) = (b[0].max(0.0) as usize, b[1].max(0.0) as usize);
    let (x1, y1) = (
        (b[2] as usize).min(s.width - 1),
        (b[3] as usize).min(s.height - 1),
    );
    let mut out = Vec::new();
    for y in y0..=y1 {
        for x in x0..=x1 {
            let [r, g, bl] = s.rgb(x, y);
            out.push(bl as i32 > r as i32 + 60 && bl as i32 > g as i32 + 30 && bl > 110);
        }
    }
    out
}

fn bbox(v: &serde_json::Value) -> [f64; 4] {
    ["x0", "y0", "x1", "y1"].map(|k| v[k].as_f64().unwrap())
}

#[test]
fn a_three_minute_page_is_under_five_megabytes_and_loads_nothing_from_the_network() {
    let robot = Robot::load("op3").unwrap();
    // 3 minutes at 50 fps (the retargeter's rate), with a simulated run and a human.
    let n = 180 * 50;
    let angles: Vec<Vec<f64>> = (0..n)
        .map(|k| {
            let t = k as f64 / 50.0;
            (robot.rest_pose.iter().enumerate())
                .map(|(j, q)| q + 0.2 * (t * (1.0 + j as f64 * 0.37)).sin())
                .collect()
        })
        .collect();
    let traj = planted(&robot, angles, 50.0);
    let report = check_builtin(&traj, &robot, &Thresholds::default()).unwrap();
    let rec = Recording {
        fps: 30.0,
        qpos: Vec::new(),
        poses: trajectory_poses(&traj)
            .into_iter()
            .step_by(5)
            .cycle()
            .take(180 * 30)
            .collect(),
        xml: String::new(),
        trace: Vec::new(),
    };
    let human = still_human(180 * 30);
    let dir = temp_dir("size");
    write_page(
        &dir,
        &PageInput {
            recording: Some(&rec),
            human: Some(&human),
            ..PageInput::new("three minutes".into(), &traj, &robot, &report)
        },
    )
    .unwrap();
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    eprintln!("3-minute page: {} bytes", html.len());
    assert!(html.len() <= 5_000_000, "{} bytes", html.len());
    // Nothing is fetched: no external script, stylesheet or image, and three.js is inline.
    for bad in ["<script src", "<link rel=\"stylesheet\"", "<img src=\"http"] {
        assert!(!html.contains(bad), "the page loads {bad}");
    }
    assert!(html.contains("Copyright 2010-2024 Three.js Authors"));
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["index.html"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn in_chromium_the_robot_is_drawn_where_it_stands_with_the_urdf_link_frames() {
    let Some(bin) = chromium() else { return };
    let f = fixture("seek");
    let mut b = Browser::launch(&bin);
    b.open(&url(&f.page, "?t=5"));
    b.pause(0.3);
    assert_eq!(b.eval("__dancebot.t").as_f64(), Some(5.0));
    let at5 = b.screenshot();
    let box5 = bbox(&b.eval("__dancebot.robotBox()"));
    assert!(box5[3] - box5[1] > 100.0, "robot drawn too small: {box5:?}");
    let blue5 = robot_pixels(&at5, box5);
    let share = blue5.iter().filter(|&&p| p).count() as f64 / blue5.len() as f64;
    eprintln!("robot-coloured share in {box5:?}: {:.1} %", 100.0 * share);
    assert!(
        share > 0.08,
        "only {:.1} % robot-coloured pixels in {box5:?}",
        100.0 * share
    );
    // The link frames are the URDF's: the page's link origins match the Rust FK at frame 150.
    let k = 150;
    let links = b.eval("__dancebot.linkPositions()");
    let poses = f.robot.fk(&f.traj.base_pose(k), &f.traj.angles[k]);
    for (l, link) in f.robot.model.links.iter().enumerate() {
        let p = &links[&link.name];
        let js = [0, 1, 2].map(|i| p[i].as_f64().unwrap());
        let rs = poses[l].translation.vector;
        let err = ((js[0] - rs.x).powi(2) + (js[1] - rs.y).powi(2) + (js[2] - rs.z).powi(2)).sqrt();
        assert!(err < 1e-3, "{}: page {js:?}, FK {rs:?}", link.name);
    }
    // The same view at t = 0 shows another pose (arms down) in the same place.
    b.eval("__dancebot.seek(0)");
    b.pause(0.3);
    let at0 = b.screenshot();
    let blue0 = robot_pixels(&at0, box5);
    let changed = blue0.iter().zip(&blue5).filter(|(a, b)| a != b).count();
    eprintln!("{changed} pixels changed between t = 0 and t = 5");
    assert!(
        changed > 300,
        "only {changed} pixels changed between t = 0 and t = 5"
    );
    assert!(b.errors.is_empty(), "console: {:?}", b.errors);
    std::fs::remove_dir_all(f.page.parent().unwrap()).unwrap();
}

#[test]
fn in_chromium_play_moves_song_and_pose_together_and_a_failed_check_marker_seeks() {
    let Some(bin) = chromium() else { return };
    let f = fixture("play");
    let mut b = Browser::launch(&bin);
    b.open(&url(&f.page, ""));
    b.wait_for("__dancebot.audioReady()", 10.0);
    b.eval("__dancebot.seek(1)");
    let before = b.eval("__dancebot.linkPositions()");
    b.eval("document.getElementById('play').click()");
    b.pause(1.2);
    // One snapshot, taken in one animation frame: the page's time, the song's, the pose's.
    let s = b.eval("[__dancebot.t, __dancebot.audioTime, __dancebot.frame, __dancebot.playing]");
    let (t, audio, frame, playing) = (
        s[0].as_f64().unwrap(),
        s[1].as_f64().unwrap(),
        s[2].as_u64().unwrap() as usize,
        s[3].clone(),
    );
    assert_eq!(playing, serde_json::json!(true));
    assert!(audio > 1.6, "the song did not advance: currentTime {audio}");
    assert!(
        (t - audio).abs() < 0.05,
        "dance at {t} s, song at {audio} s"
    );
    assert_eq!(
        frame,
        (t * 30.0 + 1e-6).floor() as usize,
        "frame {frame} at {t} s"
    );
    let after = b.eval("__dancebot.linkPositions()");
    assert_ne!(
        before["l_el_link"], after["l_el_link"],
        "the arm did not move"
    );
    b.eval("document.getElementById('play').click()");

    // A loop of 1.0–1.5 s at double speed keeps the song and the dance inside it.
    b.eval("__dancebot.setLoop(1.0, 1.5); document.getElementById('speed').value = '2'; \
            document.getElementById('speed').dispatchEvent(new Event('change')); __dancebot.seek(1.0)");
    b.eval("document.getElementById('play').click()");
    for _ in 0..8 {
        b.pause(0.15);
        let s = b.eval("[__dancebot.t, __dancebot.audioTime]");
        let (t, audio) = (s[0].as_f64().unwrap(), s[1].as_f64().unwrap());
        assert!((0.99..=1.55).contains(&t), "looped dance at {t} s");
        assert!((0.99..=1.6).contains(&audio), "looped song at {audio} s");
    }
    b.eval("document.getElementById('play').click()");

    // The COM failure is marked at its worst frame; clicking the marker goes there.
    let fig = dancebot_retarget::check(
        &f.traj,
        &f.robot,
        &dancebot_retarget::RetargetOptions {
            speed_fraction: 1.0,
            accel_fraction: 1.0,
            min_link_distance_m: 0.0,
            ..Default::default()
        },
    );
    let worst = (0..f.traj.frames())
        .min_by(|&a, &b| fig.com_margin_per_frame[a].total_cmp(&fig.com_margin_per_frame[b]))
        .unwrap();
    assert!(
        worst > 0,
        "the fixture's worst frame must not be where the page starts"
    );
    let r = b.eval(
        "(() => { const m = document.querySelector('.marker[data-kind=check]'); \
         const r = m.getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2, m.title]; })()",
    );
    assert_eq!(r[2], serde_json::json!(f.report.failures[0]));
    b.click(r[0].as_f64().unwrap(), r[1].as_f64().unwrap());
    b.pause(0.2);
    assert_eq!(b.eval("__dancebot.frame"), serde_json::json!(worst));
    assert_eq!(b.eval("__dancebot.playing"), serde_json::json!(false));
    assert!(b.errors.is_empty(), "console: {:?}", b.errors);
    std::fs::remove_dir_all(f.page.parent().unwrap()).unwrap();
}

/// The page's data, as the page itself reads it.
fn page_data(html: &str) -> serde_json::Value {
    let start = html.find(r#"id="dancebot-data">"#).unwrap() + r#"id="dancebot-data">"#.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

#[test]
fn a_simulated_fall_slip_and_self_contact_are_marked_at_their_moments() {
    let robot = Robot::load("op3").unwrap();
    let traj = arms(&robot, 6.0);
    let mut report = check_builtin(&traj, &robot, &Thresholds::default()).unwrap();
    report.fell = Some(true);
    report.fell_at_s = Some(3.0);
    report.self_collision_contacts = 1;
    report.self_collision_events = vec!["l_el_link / body_link at 4.50 s".into()];
    report.judge();
    // The simulated robot slides 1.5 mm per frame along x from frame 60 on: both planted
    // soles pass the 5-mm slip threshold at frame 63 (6 mm).
    let mut poses = trajectory_poses(&traj);
    for (k, p) in poses.iter_mut().enumerate().skip(60) {
        p.0.translation.vector.x += 0.0015 * (k - 59) as f64;
    }
    let rec = Recording {
        fps: 30.0,
        qpos: Vec::new(),
        poses,
        xml: String::new(),
        trace: Vec::new(),
    };
    let html = dancebot_sim::page_html(
        &PageInput {
            recording: Some(&rec),
            ..PageInput::new("sim".into(), &traj, &robot, &report)
        },
        None,
    )
    .unwrap();
    let d = page_data(&html);
    let markers = d["timeline"]["markers"].as_array().unwrap();
    let at = |kind: &str, label: &str| -> f64 {
        let m = markers
            .iter()
            .find(|m| m["kind"] == kind && m["label"].as_str().unwrap().contains(label))
            .unwrap_or_else(|| panic!("no {kind} marker {label:?} in {markers:?}"));
        m["t_s"].as_f64().unwrap()
    };
    assert_eq!(at("check", "fell at 3.00 s"), 3.0);
    assert_eq!(at("check", "self-collision contacts"), 4.5);
    assert_eq!(at("sim", "fell"), 3.0);
    assert_eq!(at("sim", "self-contact"), 4.5);
    for foot in ["left foot slips", "right foot slips"] {
        let t = at("sim", foot);
        assert!((t - 63.0 / 30.0).abs() < 1e-9, "{foot} at {t} s");
    }
    // The ghost is there: the simulated poses ride along, one row per recorded frame.
    assert_eq!(d["sim"]["poses"]["rows"], 180);
    assert_eq!(d["audio"], serde_json::Value::Null);
}
