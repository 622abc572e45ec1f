//! URDF frames made what the solver assumes, before the model is built: the tree rooted at
//! the pelvis (where the legs part), and the root link's axes the body's (x forward, y
//! left, z up at the zero pose). Both are rigid re-expressions: every link keeps its place
//! and shape for every joint angle, and every joint angle keeps its meaning, so profiles,
//! servo calibration and trajectories are unaffected; only the frames that the trajectory's
//! base pose and the MJCF's bodies refer to change (see robots/README.md).

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

fn iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

fn pose(t: &Isometry3<f64>) -> urdf_rs::Pose {
    let (r, p, y) = t.rotation.euler_angles();
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3(t.translation.vector.into()),
        rpy: urdf_rs::Vec3([r, p, y]),
    }
}

/// Re-expresses everything written in link `link`'s frame (its inertial, visual and
/// collision origins, and the origins of the joints it is the parent of, but `except`) in a
/// new frame `new_from_old` away: `X' = new_from_old · X`.
fn reframe_link(
    urdf: &mut urdf_rs::Robot,
    link: &str,
    new_from_old: &Isometry3<f64>,
    except: &[usize],
) {
    if let Some(l) = urdf.links.iter_mut().find(|l| l.name == link) {
        l.inertial.origin = pose(&(new_from_old * iso(&l.inertial.origin)));
        for v in &mut l.visual {
            v.origin = pose(&(new_from_old * iso(&v.origin)));
        }
        for c in &mut l.collision {
            c.origin = pose(&(new_from_old * iso(&c.origin)));
        }
    }
    for (i, j) in urdf.joints.iter_mut().enumerate() {
        if j.parent.link == link && !except.contains(&i) {
            j.origin = pose(&(new_from_old * iso(&j.origin)));
        }
    }
}

/// The joints (indices) from the root to `link`, root first; `None` if `link` is not in
/// the tree.
fn path_to(urdf: &urdf_rs::Robot, link: &str) -> Option<Vec<usize>> {
    let mut path = Vec::new();
    let mut at = link.to_string();
    let mut guard = 0;
    while let Some(i) = urdf.joints.iter().position(|j| j.child.link == at) {
        path.push(i);
        at = urdf.joints[i].parent.link.clone();
        guard += 1;
        if guard > urdf.joints.len() {
            return None;
        }
    }
    urdf.links.iter().any(|l| l.name == link).then(|| {
        path.reverse();
        path
    })
}

/// Makes `new_root` the root of the tree by reversing the joints on the path to it. A
/// reversed joint J (parent P, child C, origin O, axis a) turns the old parent by the same
/// angle the other way: with P's frame moved to O's (the joint's own frame, which C shares
/// at angle 0), C → P is `O_next⁻¹ · R(−a, q)`, where `O_next` is the origin of the path's
/// next joint (the identity at the new root). So each link on the path has its contents
/// re-expressed by its outgoing path joint's `O⁻¹`, each reversed joint gets the next one's
/// `O⁻¹` as its origin and its axis negated, and joint angles keep their meaning.
pub(crate) fn reroot(urdf: &mut urdf_rs::Robot, new_root: &str) -> Result<Vec<String>, String> {
    let path =
        path_to(urdf, new_root).ok_or_else(|| format!("link {new_root:?} is not in the tree"))?;
    if path.is_empty() {
        return Ok(Vec::new());
    }
    let origins: Vec<Isometry3<f64>> = path.iter().map(|&i| iso(&urdf.joints[i].origin)).collect();
    for (k, &i) in path.iter().enumerate() {
        let parent = urdf.joints[i].parent.link.clone();
        reframe_link(urdf, &parent, &origins[k].inverse(), &path);
    }
    let mut reversed = Vec::new();
    for (k, &i) in path.iter().enumerate() {
        let next = origins
            .get(k + 1)
            .map(|o| o.inverse())
            .unwrap_or_else(Isometry3::identity);
        let j = &mut urdf.joints[i];
        std::mem::swap(&mut j.parent.link, &mut j.child.link);
        j.origin = pose(&next);
        let [x, y, z] = j.axis.xyz.0;
        j.axis.xyz = urdf_rs::Vec3([-x, -y, -z]);
        reversed.push(j.name.clone());
    }
    Ok(reversed)
}

/// Turns the root link's frame by `new_from_old` (a rotation): its contents and its child
/// joints' origins re-expressed, so the root's new axes are `old · new_from_old⁻¹`.
pub(crate) fn turn_root(urdf: &mut urdf_rs::Robot, root: &str, new_from_old: &UnitQuaternion<f64>) {
    let turn = Isometry3::from_parts(Translation3::identity(), *new_from_old);
    reframe_link(urdf, root, &turn, &[]);
}

/// The link where the legs part (the deepest link both feet hang below), if both feet are
/// in the model.
pub(crate) fn pelvis_of(model: &crate::model::Model, feet: [&str; 2]) -> Option<usize> {
    let [l, r] = feet.map(|f| model.link(f));
    let (pl, pr) = (model.path_to(l?), model.path_to(r?));
    let common = pl.iter().zip(&pr).take_while(|(a, b)| a == b).count();
    Some(if common == 0 {
        model.root
    } else {
        model.joints[pl[common - 1]].child_link
    })
}

/// How far the root link's axes are turned from the body's, as the rotation taking
/// root-frame vectors to body-frame ones; `None` when they are the body's. The body's axes
/// at the zero pose: up from between the feet to the torso, left from the right foot to
/// the left one, forward their cross product, snapped to the nearest quarter-turn frame (a
/// CAD exporter turns frames by quarter turns; a robot whose chest is a little ahead of
/// its feet is not turned). Errors where no quarter-turn frame is within 25°.
pub(crate) fn body_turn(
    model: &crate::model::Model,
    feet: [&str; 2],
    torso: &str,
) -> Result<Option<UnitQuaternion<f64>>, String> {
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let (Some(l), Some(r), Some(t)) = (model.link(feet[0]), model.link(feet[1]), model.link(torso))
    else {
        return Ok(None);
    };
    let dofs = model
        .joints
        .iter()
        .filter_map(|j| j.dof)
        .max()
        .map_or(0, |d| d + 1);
    let poses = model.fk(&Isometry3::identity(), &vec![0.0; dofs]);
    let at = |i: usize| poses[i].translation.vector;
    let up = at(t) - (at(l) + at(r)) / 2.0;
    let left = at(l) - at(r);
    let Some(up) = up.try_normalize(1e-6) else {
        return Ok(None);
    };
    let Some(left) = (left - up * left.dot(&up)).try_normalize(1e-6) else {
        return Ok(None);
    };
    let forward = left.cross(&up);
    // Columns: the body's axes in the root frame.
    let root_from_body =
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[forward, left, up]));
    let mut best: Option<(f64, Rotation3<f64>)> = None;
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    for fx in 0..3 {
        for fy in 0..3 {
            if fy == fx {
                continue;
            }
            for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let (x, y) = (axes[fx] * sx, axes[fy] * sy);
                let s =
                    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, x.cross(&y)]));
                let angle = s.angle_to(&root_from_body);
                if best.is_none_or(|(a, _)| angle < a) {
                    best = Some((angle, s));
                }
            }
        }
    }
    let (angle, snapped) = best.expect("24 frames");
    if angle > 25f64.to_radians() {
        return Err(format!(
            "the URDF root link's axes are {:.0}° from any quarter-turn frame of the body (at the zero pose, up from the feet to {torso:?}, left from the right foot to the left): the zero pose must stand upright with the feet side by side",
            angle.to_degrees()
        ));
    }
    if snapped.angle() < 1e-9 {
        return Ok(None);
    }
    Ok(Some(UnitQuaternion::from_rotation_matrix(
        &snapped.inverse(),
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use nalgebra::{Point3, Vector3};
    use std::path::Path;

    /// Pelvis ← waist_pitch ← chest, rooted at the chest, with turned frames, a fixed link
    /// and a leg off the pelvis.
    const CHEST_ROOTED: &str = r#"<robot name="r">
      <link name="chest"><inertial><origin xyz="0 0 0.05" rpy="0.1 0 0"/><mass value="1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
        <collision><origin xyz="0 0 0.05" rpy="0 0.2 0"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
      <link name="arm"><inertial><origin xyz="0 0.05 0"/><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
      <link name="waist"><inertial><origin xyz="0.01 0 -0.02" rpy="0 0 0.3"/><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
      <link name="pelvis"><inertial><origin xyz="0 0 -0.03"/><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
        <visual><origin xyz="0.02 0 -0.01" rpy="0.3 0 0"/><geometry><sphere radius="0.02"/></geometry></visual></link>
      <link name="thigh"><inertial><origin xyz="0 0 -0.05"/><mass value="0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
      <joint name="shoulder" type="revolute"><origin xyz="0 0.08 0.1" rpy="0.3 0 0"/><parent link="chest"/><child link="arm"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="waist_yaw" type="revolute"><origin xyz="0 0 -0.02" rpy="0 0.4 0.2"/><parent link="chest"/><child link="waist"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="waist_fixed" type="fixed"><origin xyz="0.01 0 -0.03" rpy="0 0 0.5"/><parent link="waist"/><child link="pelvis"/></joint>
      <joint name="hip" type="revolute"><origin xyz="0 0.05 -0.04" rpy="0.1 0.2 0.3"/><parent link="pelvis"/><child link="thigh"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
    </robot>"#;

    fn model(urdf: &urdf_rs::Robot, names: &[&str]) -> Model {
        let xml = urdf_rs::write_to_string(urdf).unwrap();
        Model::from_urdf(&xml, Path::new("r.urdf"), &|n| {
            names.iter().position(|m| *m == n)
        })
        .unwrap()
    }

    /// World points that belong to the links, whatever their frames: each link's centre of
    /// mass, its collision and visual shape origins.
    fn points(
        m: &Model,
        q: &[f64],
        world_from_pelvis: &Isometry3<f64>,
    ) -> Vec<(String, Point3<f64>)> {
        let mut poses = m.fk(&Isometry3::identity(), q);
        // Express in the pelvis frame so both models are compared in one frame.
        let pelvis = m.link("pelvis").unwrap();
        let to_pelvis = world_from_pelvis * poses[pelvis].inverse();
        for p in poses.iter_mut() {
            *p = to_pelvis * *p;
        }
        let mut out = Vec::new();
        for (l, p) in m.links.iter().zip(&poses) {
            out.push((format!("{} com", l.name), p * l.com_in_link));
            for s in l.collisions.iter().chain(&l.visuals) {
                out.push((
                    format!("{} shape", l.name),
                    p * s.origin.iso() * Point3::origin(),
                ));
                out.push((
                    format!("{} shape x", l.name),
                    p * s.origin.iso() * Point3::new(0.01, 0.0, 0.0),
                ));
            }
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }

    #[test]
    fn rerooting_keeps_every_link_where_it_was_for_every_angle() {
        let names = ["shoulder", "waist_yaw", "hip"];
        let original: urdf_rs::Robot = urdf_rs::read_from_string(CHEST_ROOTED).unwrap();
        let mut rerooted = original.clone();
        let reversed = reroot(&mut rerooted, "pelvis").unwrap();
        assert_eq!(reversed, vec!["waist_yaw", "waist_fixed"]);
        let (a, b) = (model(&original, &names), model(&rerooted, &names));
        assert_eq!(b.links[b.root].name, "pelvis");
        for q in [[0.0, 0.0, 0.0], [0.5, -0.7, 0.3], [-0.9, 0.8, -0.4]] {
            let (pa, pb) = (
                points(&a, &q, &Isometry3::identity()),
                points(&b, &q, &Isometry3::identity()),
            );
            assert_eq!(pa.len(), pb.len());
            for ((na, xa), (nb, xb)) in pa.iter().zip(&pb) {
                assert_eq!(na, nb);
                assert!((xa - xb).norm() < 1e-9, "{na} at q {q:?}: {xa} vs {xb}");
            }
        }
        // The masses and inertias moved with their links.
        assert!((a.total_mass_kg - b.total_mass_kg).abs() < 1e-12);
        // Rooting at the root changes nothing.
        let mut same = original.clone();
        assert!(reroot(&mut same, "chest").unwrap().is_empty());
        assert!(reroot(&mut same, "nowhere").is_err());
    }

    /// sts22 as a URDF rooted at the chest, and with its pelvis frame turned a quarter turn
    /// (written out and read back, as a user's file would be), loads as sts22 does: the
    /// same chains, proportions, link geometry for any angles, and the same dance.
    #[test]
    fn a_chest_rooted_or_turned_urdf_loads_as_the_pelvis_rooted_one() {
        use crate::{retarget, RetargetOptions, Robot};
        use dancebot_motion::{Motion, MotionFormat};
        let profile = include_str!("../../../robots/sts22.toml");
        let text = include_str!("../../../urdf/sts22.urdf");
        let original = Robot::from_texts(profile, text).unwrap();
        assert!(original.warnings.is_empty(), "{:?}", original.warnings);
        let mut chest_rooted: urdf_rs::Robot = urdf_rs::read_from_string(text).unwrap();
        assert_eq!(
            reroot(&mut chest_rooted, "chest").unwrap(),
            vec!["waist_yaw", "waist_pitch"]
        );
        let mut turned: urdf_rs::Robot = urdf_rs::read_from_string(text).unwrap();
        let quarter = UnitQuaternion::from_euler_angles(
            std::f64::consts::FRAC_PI_2,
            0.0,
            std::f64::consts::PI,
        );
        turn_root(&mut turned, "pelvis", &quarter);
        let motion = Motion {
            fps: 30.0,
            poses: (0..45)
                .map(|t| {
                    let mut pose = [[0.0; 3]; 52];
                    // Bend the spine (SMPL-X spine1..3) and lift an arm.
                    for j in [3, 6, 9] {
                        pose[j] = [0.15 * (t as f64 / 7.0).sin(), 0.0, 0.1];
                    }
                    pose[16] = [0.0, 0.0, -0.6 * (t as f64 / 9.0).sin()];
                    pose
                })
                .collect(),
            trans: vec![[0.0, 0.9, 0.0]; 45],
            contacts: Vec::new(),
            format: MotionFormat::Generated {
                generator: "reframe test".into(),
            },
        };
        let view = motion.segment_view();
        let want = retarget(&view, &original, &RetargetOptions::default())
            .unwrap()
            .trajectory;
        for (what, urdf, note) in [
            ("chest-rooted", chest_rooted, "rooted at \"pelvis\""),
            ("turned", turned, "frame is turned"),
        ] {
            let xml = urdf_rs::write_to_string(&urdf).unwrap();
            let robot = Robot::from_texts(profile, &xml).unwrap();
            assert!(
                robot.warnings.iter().any(|w| w.contains(note)),
                "{what}: {:?}",
                robot.warnings
            );
            assert_eq!(robot.body(), original.body(), "{what}");
            assert_eq!(robot.base_link(), "pelvis", "{what}");
            let (p, o) = (&robot.proportions, &original.proportions);
            for (a, b) in [
                (p.leg_length_m, o.leg_length_m),
                (p.height_m, o.height_m),
                (p.torso_height_m, o.torso_height_m),
                (p.shoulder_width_m, o.shoulder_width_m),
            ] {
                assert!((a - b).abs() < 1e-9, "{what}: {a} vs {b}");
            }
            let q: Vec<f64> = (0..original.joints.len())
                .map(|i| 0.3 * ((i * 7) as f64).sin())
                .collect();
            // Compared in the left foot's frame, which neither change moves (the root's
            // may: re-rooted, the pelvis keeps the frame the chest-rooted file gave it).
            let in_foot = |r: &Robot| {
                let poses = r.fk(&Isometry3::identity(), &q);
                let foot = poses[r.model.link("left_foot").unwrap()].inverse();
                poses.iter().map(|p| foot * p).collect::<Vec<_>>()
            };
            let (pa, pb) = (in_foot(&original), in_foot(&robot));
            for (l, link) in original.model.links.iter().enumerate() {
                let k = robot.model.link(&link.name).unwrap();
                let (ca, cb) = (
                    pa[l] * link.com_in_link,
                    pb[k] * robot.model.links[k].com_in_link,
                );
                assert!(
                    (ca - cb).norm() < 1e-9,
                    "{what}: {} COM {ca} vs {cb}",
                    link.name
                );
            }
            let got = retarget(&view, &robot, &RetargetOptions::default())
                .unwrap()
                .trajectory;
            // The same dance. The turned root is the same frame, read back through text
            // rounded at 1e-12: the solve's discrete choices (which IK pass, bisection
            // steps) make that up to 1.7e-6 rad on the legs and 2.9e-4 on the arms. The
            // re-rooted pelvis has its frame 40 mm higher (at the waist joint, as the
            // chest-rooted file gives it) and the base tilts about that point: the legs
            // differ by up to 0.036 rad, the upper body by 3.5e-4.
            let worst = |legs: bool| {
                (0..original.joints.len())
                    .filter(|&d| original.is_leg_joint(d) == legs)
                    .flat_map(|d| {
                        want.angles
                            .iter()
                            .zip(&got.angles)
                            .map(move |(a, b)| (a[d] - b[d]).abs())
                    })
                    .fold(0.0, f64::max)
            };
            let (legs, upper) = (worst(true), worst(false));
            eprintln!("{what}: legs within {legs:.2e} rad, upper body {upper:.2e}");
            let (leg_bound, upper_bound) = if what == "turned" {
                (1e-5, 1e-3)
            } else {
                (0.05, 1e-3)
            };
            assert!(
                upper < upper_bound && legs < leg_bound,
                "{what}: legs {legs:.2e}, upper {upper:.2e} rad apart"
            );
        }
    }

    #[test]
    fn turning_the_root_turns_only_its_frame() {
        let names = ["shoulder", "waist_yaw", "hip"];
        let original: urdf_rs::Robot = urdf_rs::read_from_string(CHEST_ROOTED).unwrap();
        let mut turned = original.clone();
        let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        turn_root(&mut turned, "chest", &turn);
        let (a, b) = (model(&original, &names), model(&turned, &names));
        let q = [0.4, -0.3, 0.6];
        let (pa, pb) = (
            a.fk(&Isometry3::identity(), &q),
            b.fk(&Isometry3::identity(), &q),
        );
        // With the turned root placed at old · turn⁻¹, every link is where it was.
        let base = Isometry3::from_parts(Translation3::identity(), turn.inverse());
        let pb: Vec<_> = pb.iter().map(|p| base * p).collect();
        for (l, (x, y)) in a.links.iter().zip(pa.iter().zip(&pb)) {
            let (ca, cb) = (
                x * l.com_in_link,
                y * b.links[b.link(&l.name).unwrap()].com_in_link,
            );
            assert!((ca - cb).norm() < 1e-9, "{}: {ca} vs {cb}", l.name);
        }
    }
}
