//! Pictures of a dance: a timeline plot (PNG and SVG) and a stick-figure animation (GIF).

use std::path::{Path, PathBuf};

use dancebot_retarget::external::nalgebra::{Isometry3, Point3};
use dancebot_retarget::{Robot, Trajectory};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::SimError;

fn perr(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Preview {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Per frame and joint: position within the limits (0 = lower, 1 = upper).
pub(crate) fn limit_fraction(traj: &Trajectory, robot: &Robot) -> Vec<Vec<f64>> {
    traj.angles
        .iter()
        .map(|row| {
            row.iter()
                .zip(&robot.joints)
                .map(|(q, j)| (q - j.limits_rad.0) / (j.limits_rad.1 - j.limits_rad.0))
                .collect()
        })
        .collect()
}

/// Per frame and joint: speed over the servo's no-load speed at the supply voltage.
pub(crate) fn speed_fraction(traj: &Trajectory, robot: &Robot) -> Vec<Vec<f64>> {
    let n = traj.frames();
    (0..n)
        .map(|i| {
            let (a, b) = if i + 1 < n {
                (i, i + 1)
            } else {
                (i.saturating_sub(1), i)
            };
            (0..robot.joints.len())
                .map(|j| {
                    (traj.angles[b][j] - traj.angles[a][j]).abs() * traj.fps
                        / robot.no_load_speed_rad_s(j)
                })
                .collect()
        })
        .collect()
}

fn draw_timeline<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    traj: &Trajectory,
    robot: &Robot,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let t_end = traj.duration_s().max(1e-3);
    let times: Vec<f64> = (0..traj.frames()).map(|i| i as f64 / traj.fps).collect();
    let beats: Vec<f64> = traj.beats.iter().map(|&b| b as f64 / traj.fps).collect();
    let panels = root.split_evenly((4, 1));
    let colour = |j: usize| Palette99::pick(j).to_rgba();
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();

    let series = |area: &DrawingArea<DB, Shift>,
                  title: &str,
                  y: (f64, f64),
                  data: &[Vec<f64>],
                  limits: &[f64],
                  legend: bool|
     -> Result<(), String> {
        let mut c = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 16))
            .margin(6)
            .x_label_area_size(24)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..t_end, y.0..y.1)
            .map_err(e)?;
        c.configure_mesh()
            .disable_mesh()
            .x_desc("t (s)")
            .draw()
            .map_err(e)?;
        for &b in &beats {
            c.draw_series(LineSeries::new(
                [(b, y.0), (b, y.1)],
                RGBColor(200, 200, 200),
            ))
            .map_err(e)?;
        }
        for &l in limits {
            c.draw_series(LineSeries::new([(0.0, l), (t_end, l)], RED.stroke_width(2)))
                .map_err(e)?;
        }
        let nj = data.first().map_or(0, |r| r.len());
        for j in 0..nj {
            let pts = times
                .iter()
                .zip(data)
                .map(|(t, r)| (*t, r[j].clamp(y.0, y.1)));
            c.draw_series(LineSeries::new(pts, colour(j)))
                .map_err(e)?
                .label(robot.joints[j].name.clone())
                .legend(move |(x, yy)| PathElement::new([(x, yy), (x + 12, yy)], colour(j)));
        }
        if legend {
            c.configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .label_font(("sans-serif", 10))
                .draw()
                .map_err(e)?;
        }
        Ok(())
    };

    series(
        &panels[0],
        "joint angle within limits (0 = lower, 1 = upper; beats grey)",
        (-0.1, 1.1),
        &limit_fraction(traj, robot),
        &[0.0, 1.0],
        true,
    )?;
    let speed = speed_fraction(traj, robot);
    let smax = speed.iter().flatten().cloned().fold(1.1, f64::max).min(3.0);
    series(
        &panels[1],
        "joint speed / servo no-load speed",
        (0.0, smax),
        &speed,
        &[1.0],
        false,
    )?;
    draw_com_margin(&panels[2], traj, &times, &beats, t_end)?;
    draw_stance(&panels[3], traj, &beats, t_end)?;
    root.present().map_err(|x| x.to_string())?;
    Ok(())
}

fn err<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

/// The centre-of-mass margin panel (mm, zero line red, beats grey).
fn draw_com_margin<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    traj: &Trajectory,
    times: &[f64],
    beats: &[f64],
    t_end: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let margin: Vec<Vec<f64>> = traj.com_margin_m.iter().map(|m| vec![m * 1000.0]).collect();
    let (mlo, mhi) = margin
        .iter()
        .flatten()
        .fold((0.0f64, 1.0f64), |(a, b), v| (a.min(*v), b.max(*v)));
    let mut c = ChartBuilder::on(area)
        .caption(
            "centre-of-mass margin inside the support polygon (mm)",
            ("sans-serif", 16),
        )
        .margin(6)
        .x_label_area_size(24)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..t_end, (mlo - 2.0)..(mhi + 2.0))
        .map_err(err)?;
    c.configure_mesh().disable_mesh().draw().map_err(err)?;
    for &b in beats {
        c.draw_series(LineSeries::new(
            [(b, mlo - 2.0), (b, mhi + 2.0)],
            RGBColor(200, 200, 200),
        ))
        .map_err(err)?;
    }
    c.draw_series(LineSeries::new(
        [(0.0, 0.0), (t_end, 0.0)],
        RED.stroke_width(2),
    ))
    .map_err(err)?;
    c.draw_series(LineSeries::new(
        times.iter().zip(&margin).map(|(t, m)| (*t, m[0])),
        BLUE.stroke_width(2),
    ))
    .map_err(err)?;
    Ok(())
}

/// The stance panel (left foot lower row, right foot upper row) with the beats.
fn draw_stance<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    traj: &Trajectory,
    beats: &[f64],
    t_end: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let mut c = ChartBuilder::on(area)
        .caption(
            "stance (left lower row, right upper row) and beats",
            ("sans-serif", 16),
        )
        .margin(6)
        .x_label_area_size(24)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..t_end, 0.0..2.0)
        .map_err(err)?;
    c.configure_mesh()
        .disable_mesh()
        .y_labels(0)
        .x_desc("t (s)")
        .draw()
        .map_err(err)?;
    let dt = 1.0 / traj.fps;
    for s in 0..2 {
        let col = if s == 0 {
            RGBColor(60, 120, 200)
        } else {
            RGBColor(220, 120, 40)
        };
        let y0 = s as f64 + 0.1;
        c.draw_series(
            traj.stance
                .iter()
                .enumerate()
                .filter(|(_, st)| st[s])
                .map(|(i, _)| {
                    let t = i as f64 * dt;
                    Rectangle::new([(t, y0), (t + dt, y0 + 0.8)], col.filled())
                }),
        )
        .map_err(err)?;
    }
    for &b in beats {
        c.draw_series(LineSeries::new([(b, 0.0), (b, 2.0)], BLACK.stroke_width(2)))
            .map_err(err)?;
    }
    Ok(())
}

/// Write `<dir>/timeline.png` and `<dir>/timeline.svg`; returns their paths.
pub fn write_timeline(
    dir: &Path,
    traj: &Trajectory,
    robot: &Robot,
) -> Result<Vec<PathBuf>, SimError> {
    std::fs::create_dir_all(dir).map_err(|e| perr(dir, e))?;
    let png = dir.join("timeline.png");
    let svg = dir.join("timeline.svg");
    let size = (1400, 1000);
    draw_timeline(
        &BitMapBackend::new(&png, size).into_drawing_area(),
        traj,
        robot,
    )
    .map_err(|e| perr(&png, e))?;
    draw_timeline(
        &SVGBackend::new(&svg, size).into_drawing_area(),
        traj,
        robot,
    )
    .map_err(|e| perr(&svg, e))?;
    Ok(vec![png, svg])
}

/// One animation frame: a base pose and joint angles (profile order).
pub type Pose = (Isometry3<f64>, Vec<f64>);

/// The trajectory's own poses (kinematic: what the retargeter planned).
pub fn trajectory_poses(traj: &Trajectory) -> Vec<Pose> {
    (0..traj.frames())
        .map(|i| (traj.base_pose(i), traj.angles[i].clone()))
        .collect()
}

/// A stick-figure GIF (links as lines from each link to its parent, soles as outlines) in an
/// oblique orthographic view; `fps` is the rate of `poses`, frames are dropped to ≤ 20 fps.
pub fn write_stick_gif(
    path: &Path,
    robot: &Robot,
    poses: &[Pose],
    fps: f64,
) -> Result<(), SimError> {
    write_gif(path, robot, poses, fps, None)
}

/// The robot's stick figure (right) beside the human motion it was retargeted from (left,
/// the key segments as bones, at the same time), as a GIF at about 20 frames/s.
pub fn write_side_by_side_gif(
    path: &Path,
    robot: &Robot,
    poses: &[Pose],
    fps: f64,
    human: &dancebot_motion::SegmentView,
) -> Result<(), SimError> {
    if human.frames.is_empty() || human.fps.is_nan() || human.fps <= 0.0 {
        return Err(perr(path, "the human motion has no frames"));
    }
    write_gif(path, robot, poses, fps, Some(human))
}

/// Side view (35° yaw, 12° pitch) onto a panel `w` × `h` pixels, `scale` pixels per metre,
/// centred on `centre` (x, y).
fn projector(w: u32, h: u32, scale: f64) -> impl Fn(&Point3<f64>, (f64, f64)) -> (i32, i32) {
    let (yaw, pitch) = (35f64.to_radians(), 12f64.to_radians());
    move |p: &Point3<f64>, centre: (f64, f64)| {
        let (x, y) = (p.x - centre.0, p.y - centre.1);
        let u = -x * yaw.sin() + y * yaw.cos();
        let depth = x * yaw.cos() + y * yaw.sin();
        let v = p.z * pitch.cos() - depth * pitch.sin();
        (
            (w as f64 / 2.0 - u * scale) as i32,
            (h as f64 * 0.9 - v * scale) as i32,
        )
    }
}

/// World point and view centre (x, y) to pixel coordinates.
type Project = dyn Fn(&Point3<f64>, (f64, f64)) -> (i32, i32);

fn draw_floor<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    project: &Project,
    centre: (f64, f64),
    half: f64,
    path: &Path,
) -> Result<(), SimError> {
    for k in -4..=4 {
        let s = k as f64 * half / 4.0;
        let g = RGBColor(215, 215, 215);
        let a = project(&Point3::new(centre.0 + s, centre.1 - half, 0.0), centre);
        let b = project(&Point3::new(centre.0 + s, centre.1 + half, 0.0), centre);
        let c = project(&Point3::new(centre.0 - half, centre.1 + s, 0.0), centre);
        let d = project(&Point3::new(centre.0 + half, centre.1 + s, 0.0), centre);
        area.draw(&PathElement::new([a, b], g))
            .map_err(|e| perr(path, e))?;
        area.draw(&PathElement::new([c, d], g))
            .map_err(|e| perr(path, e))?;
    }
    Ok(())
}

fn write_gif(
    path: &Path,
    robot: &Robot,
    poses: &[Pose],
    fps: f64,
    human: Option<&dancebot_motion::SegmentView>,
) -> Result<(), SimError> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| perr(d, e))?;
    }
    let stride = (fps / 20.0).ceil().max(1.0) as usize;
    let delay_ms = (1000.0 * stride as f64 / fps).round() as u32;
    let (w, h) = (480u32, 480u32);
    let names = robot.link_names();
    let tree = robot_tree(robot);
    let height = robot.proportions.height_m.max(0.2);
    let project = projector(w, h, 0.8 * h as f64 / height);
    // The human is drawn at its own scale (the tallest pose over the clip fills the panel).
    let human_project = human.map(|v| {
        let tall = v
            .frames
            .iter()
            .flat_map(|f| f.segments.iter().flat_map(|s| [s.start.z, s.end.z]))
            .fold(0.5f64, f64::max);
        projector(w, h, 0.8 * h as f64 / tall)
    });
    let width = if human.is_some() { 2 * w } else { w };
    // Frames are drawn into an RGB buffer and mapped onto a fixed colour cube: a stick
    // figure needs no per-frame palette search (plotters' own GIF backend spent ~30 ms a
    // frame quantizing, most of the main command's run time).
    let file = std::fs::File::create(path).map_err(|e| perr(path, e))?;
    let mut enc = gif::Encoder::new(
        std::io::BufWriter::new(file),
        width as u16,
        h as u16,
        &CUBE_PALETTE,
    )
    .map_err(|e| perr(path, e))?;
    enc.set_repeat(gif::Repeat::Infinite)
        .map_err(|e| perr(path, e))?;
    let mut rgb = vec![0u8; (width * h * 3) as usize];
    let mut indices = vec![0u8; (width * h) as usize];
    for (k, (base, q)) in poses.iter().enumerate().step_by(stride) {
        // The drawing areas borrow the buffer until the end of this block.
        {
            let canvas = BitMapBackend::with_buffer(&mut rgb, (width, h)).into_drawing_area();
            canvas.fill(&WHITE).map_err(|e| perr(path, e))?;
            let (left, right) = canvas.split_horizontally(w);
            let root = if human.is_some() { &right } else { &left };
            if let (Some(v), Some(hp)) = (human, &human_project) {
                let i = ((k as f64 / fps * v.fps).round() as usize).min(v.frames.len() - 1);
                let f = &v.frames[i];
                let pelvis = f.segments[0].start;
                let centre = (pelvis.x, pelvis.y);
                draw_floor(&left, hp, centre, 1.2, path)?;
                for seg in &f.segments {
                    let a = hp(&seg.start, centre);
                    let b = hp(&seg.end, centre);
                    left.draw(&PathElement::new(
                        [a, b],
                        RGBColor(170, 70, 40).stroke_width(4),
                    ))
                    .map_err(|e| perr(path, e))?;
                }
            }
            let centre = (base.translation.x, base.translation.y);
            let world: Vec<Option<Isometry3<f64>>> =
                names.iter().map(|n| robot.link_pose(base, q, n)).collect();
            draw_floor(root, &project, centre, 0.4, path)?;
            for (child, parent) in &tree {
                if let (Some(a), Some(b)) = (world[*child], world[*parent]) {
                    let pa = project(&(a * Point3::origin()), centre);
                    let pb = project(&(b * Point3::origin()), centre);
                    root.draw(&PathElement::new(
                        [pa, pb],
                        RGBColor(40, 60, 140).stroke_width(4),
                    ))
                    .map_err(|e| perr(path, e))?;
                }
            }
            for s in 0..2 {
                if let Some(Some(fp)) = names
                    .iter()
                    .position(|n| *n == robot.feet[s].link)
                    .map(|i| world[i])
                {
                    let c = robot.sole_corners(&fp, s);
                    let mut pts: Vec<(i32, i32)> = c.iter().map(|p| project(p, centre)).collect();
                    pts.push(pts[0]);
                    root.draw(&PathElement::new(
                        pts,
                        RGBColor(200, 80, 40).stroke_width(2),
                    ))
                    .map_err(|e| perr(path, e))?;
                }
            }
            canvas.present().map_err(|e| perr(path, e))?;
        }
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            indices[i] = cube_index(px);
        }
        let frame = gif::Frame {
            width: width as u16,
            height: h as u16,
            delay: (delay_ms / 10).max(1) as u16,
            buffer: std::borrow::Cow::Borrowed(&indices),
            ..gif::Frame::default()
        };
        enc.write_frame(&frame).map_err(|e| perr(path, e))?;
    }
    Ok(())
}

/// Levels per channel of the fixed GIF palette (a 6 × 6 × 6 colour cube, the "web-safe"
/// colours, padded to the 256 entries a GIF colour table holds).
const CUBE_LEVELS: usize = 6;

const CUBE_PALETTE: [u8; 768] = {
    let mut p = [0u8; 768];
    let mut i = 0;
    while i < CUBE_LEVELS * CUBE_LEVELS * CUBE_LEVELS {
        let (r, g, b) = (
            i / (CUBE_LEVELS * CUBE_LEVELS),
            (i / CUBE_LEVELS) % CUBE_LEVELS,
            i % CUBE_LEVELS,
        );
        p[3 * i] = (r * 255 / (CUBE_LEVELS - 1)) as u8;
        p[3 * i + 1] = (g * 255 / (CUBE_LEVELS - 1)) as u8;
        p[3 * i + 2] = (b * 255 / (CUBE_LEVELS - 1)) as u8;
        i += 1;
    }
    p
};

/// The palette index of the cube colour nearest to an RGB pixel (per channel).
fn cube_index(px: &[u8]) -> u8 {
    let level = |c: u8| (c as usize * (CUBE_LEVELS - 1) + 127) / 255;
    (level(px[0]) * CUBE_LEVELS * CUBE_LEVELS + level(px[1]) * CUBE_LEVELS + level(px[2])) as u8
}

/// (child link, parent link) index pairs in URDF joint order, for drawing bones.
fn robot_tree(robot: &Robot) -> Vec<(usize, usize)> {
    let m = &robot.model;
    let mut joints: Vec<_> = m.joints.iter().collect();
    joints.sort_by_key(|j| j.urdf_index);
    joints
        .iter()
        .map(|j| (j.child_link, j.parent_link))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_colour_maps_to_a_palette_entry_within_half_a_level() {
        for r in (0..=255u8).step_by(5) {
            for g in (0..=255u8).step_by(17) {
                for b in [0u8, 1, 50, 51, 128, 200, 254, 255] {
                    let i = cube_index(&[r, g, b]) as usize;
                    assert!(i < CUBE_LEVELS.pow(3));
                    let p = &CUBE_PALETTE[3 * i..3 * i + 3];
                    for (c, q) in [r, g, b].iter().zip(p) {
                        assert!((*c as i32 - *q as i32).abs() <= 26, "{r} {g} {b} -> {p:?}");
                    }
                }
            }
        }
        // White and black are exact: the background must not shift colour.
        assert_eq!(
            &CUBE_PALETTE[3 * cube_index(&[255; 3]) as usize..][..3],
            &[255; 3]
        );
        assert_eq!(cube_index(&[0; 3]), 0);
    }
}
