//! `index.html`: one self-contained page that plays the dance with its song — the robot in
//! 3D from its URDF's visual shapes, the human dance beside or over it, the MuJoCo run
//! ghosted over the plan, and strips on the same time axis with every failed check and
//! attenuated span marked. It opens from disk with no server and no network: three.js
//! (vendored, `vendor/three/`) and the data are inside the file, the song lies next to it.
//!
//! Modules: [`pack`] (16-bit quantised columns, base64), [`model`] (the URDF's visuals and
//! joint tree), [`timeline`] (strips and markers), [`audio`] (the song beside the page);
//! the page itself is `page.html` + `app.js`, included at build time.

mod audio;
mod model;
pub mod pack;
mod timeline;

pub use audio::PageAudio;

use std::path::{Path, PathBuf};

use dancebot_motion::SegmentView;
use dancebot_retarget::{RetargetReport, Robot, Trajectory};
use serde::Serialize;

use crate::{Pose, Recording, Report, SimError};
use pack::Packed;

/// three.js r170, the last release with a single-file minified module build (later ones
/// split it into `three.core` + `three.module`, and r183 on ship no minified builds);
/// vendor/three/README.md says where it came from.
const THREE_JS: &str = include_str!("../../vendor/three/three.module.min.js");
const THREE_VERSION: &str = "0.170.0";
const TEMPLATE: &str = include_str!("page.html");
const APP_JS: &str = include_str!("app.js");

/// Everything the page shows. Only `traj`, `robot` and `report` are required.
pub struct PageInput<'a> {
    pub title: String,
    pub traj: &'a Trajectory,
    pub robot: &'a Robot,
    /// The check that ran (its thresholds and events).
    pub report: &'a Report,
    /// The gate's failure lines (the check's plus the retargeter's hard constraints).
    pub failures: &'a [String],
    pub passed: bool,
    /// The retarget report, for the attenuated spans.
    pub retarget: Option<&'a RetargetReport>,
    /// The MuJoCo run's recorded state, ghosted over the plan.
    pub recording: Option<&'a Recording>,
    /// The human dance the robot's was retargeted from.
    pub human: Option<&'a SegmentView>,
    /// Beat and downbeat times (s); without beats the trajectory's beat frames are used.
    pub beats_s: &'a [f64],
    pub downbeats_s: &'a [f64],
    pub audio: PageAudio<'a>,
}

impl<'a> PageInput<'a> {
    /// A page of `traj` checked by `report` (its failures, no song, human or recording);
    /// set the other fields for more.
    pub fn new(title: String, traj: &'a Trajectory, robot: &'a Robot, report: &'a Report) -> Self {
        PageInput {
            title,
            traj,
            robot,
            report,
            failures: &report.failures,
            passed: report.passed,
            retarget: None,
            recording: None,
            human: None,
            beats_s: &[],
            downbeats_s: &[],
            audio: PageAudio::None,
        }
    }
}

#[derive(Serialize)]
struct Human {
    fps: f64,
    /// Per frame, the 15 key segments' start and end points (x, y, z), scaled to the
    /// robot's height (m).
    segments: Packed,
}

#[derive(Serialize)]
struct Motion {
    fps: f64,
    /// Per frame: base position (m), base orientation (x, y, z, w), joint angles (rad).
    poses: Packed,
}

#[derive(Serialize)]
struct PageData<'a> {
    title: &'a str,
    three_version: &'static str,
    backend: crate::Backend,
    passed: bool,
    failures: &'a [String],
    duration_s: f64,
    robot: model::PageRobot,
    planned: Motion,
    sim: Option<Motion>,
    human: Option<Human>,
    timeline: timeline::Timeline,
    /// The song's file name next to the page.
    audio: Option<String>,
}

fn perr(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Preview {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn motion(poses: &[Pose], fps: f64) -> Motion {
    let rows: Vec<Vec<f64>> = poses
        .iter()
        .map(|(base, q)| {
            let t = base.translation.vector;
            let r = base.rotation;
            let mut row = vec![t.x, t.y, t.z, r.i, r.j, r.k, r.w];
            row.extend(q);
            row
        })
        .collect();
    let cols = poses.first().map_or(7, |p| 7 + p.1.len());
    Motion {
        fps,
        poses: Packed::new(&rows, cols),
    }
}

/// The human scaled so its tallest pose over the clip is the robot's height, feet on the
/// same floor (z = 0 in both).
fn human(view: &SegmentView, robot_height_m: f64) -> Option<Human> {
    if view.frames.is_empty() || view.fps.is_nan() || view.fps <= 0.0 {
        return None;
    }
    let tall = view
        .frames
        .iter()
        .flat_map(|f| f.segments.iter().flat_map(|s| [s.start.z, s.end.z]))
        .fold(0.5f64, f64::max);
    let k = robot_height_m.max(0.1) / tall;
    let rows: Vec<Vec<f64>> = view
        .frames
        .iter()
        .map(|f| {
            f.segments
                .iter()
                .flat_map(|s| [s.start, s.end])
                .flat_map(|p| [p.x * k, p.y * k, p.z * k])
                .collect()
        })
        .collect();
    Some(Human {
        fps: view.fps,
        segments: Packed::new(&rows, 90),
    })
}

/// The page's HTML for `input` (the song's file name given as `audio`).
pub fn page_html(input: &PageInput, audio: Option<String>) -> Result<String, SimError> {
    let robot = model::page_robot(input.robot);
    let planned = motion(&crate::trajectory_poses(input.traj), input.traj.fps);
    let sim = input
        .recording
        .filter(|r| !r.poses.is_empty())
        .map(|r| motion(&r.poses, r.fps));
    let data = PageData {
        title: &input.title,
        three_version: THREE_VERSION,
        backend: input.report.backend,
        passed: input.passed,
        failures: input.failures,
        duration_s: input.traj.duration_s(),
        human: input.human.and_then(|h| human(h, robot.height_m)),
        robot,
        planned,
        sim,
        timeline: timeline::timeline(
            input.traj,
            input.robot,
            input.report,
            input.failures,
            input.retarget,
            input.recording,
            (input.beats_s, input.downbeats_s),
        ),
        audio,
    };
    let json = serde_json::to_string(&data).map_err(|e| perr(Path::new("index.html"), e))?;
    // Inside <script> only "</" can end the element early; "<\/" means the same in JSON.
    let json = json.replace("</", "<\\/");
    let title = html_escape(&input.title);
    fill(
        TEMPLATE,
        &[
            ("{{TITLE}}", &title),
            ("{{THREE}}", THREE_JS),
            ("{{DATA}}", &json),
            ("{{APP}}", APP_JS),
        ],
    )
    .ok_or_else(|| perr(Path::new("page.html"), "the template lacks a placeholder"))
}

/// Replaces each placeholder in order, searching only the template text after the previous
/// one, so nothing inserted (three.js, the data) is ever searched for a placeholder.
fn fill(template: &str, parts: &[(&str, &str)]) -> Option<String> {
    let mut out =
        String::with_capacity(template.len() + parts.iter().map(|p| p.1.len()).sum::<usize>());
    let mut rest = template;
    for (key, value) in parts {
        let i = rest.find(key)?;
        out.push_str(&rest[..i]);
        out.push_str(value);
        rest = &rest[i + key.len()..];
    }
    out.push_str(rest);
    Some(out)
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Writes `<dir>/index.html` and the song beside it (`song.<ext>`); returns the files
/// written. Each file goes through a temporary name and a rename, so a failed write leaves
/// no half-written page.
pub fn write_page(dir: &Path, input: &PageInput) -> Result<Vec<PathBuf>, SimError> {
    std::fs::create_dir_all(dir).map_err(|e| perr(dir, e))?;
    let mut files = Vec::new();
    let song = audio::write_audio(dir, &input.audio)?;
    let name = song
        .as_ref()
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned());
    let page = dir.join("index.html");
    write_atomic(&page, page_html(input, name)?.as_bytes())?;
    files.push(page);
    files.extend(song);
    Ok(files)
}

pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| perr(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        perr(path, e)
    })
}
