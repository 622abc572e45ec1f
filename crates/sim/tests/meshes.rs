//! A CAD-exported URDF in MuJoCo (issue 23 item 4): the sts18_meshes fixture's mesh
//! collisions are MuJoCo mesh geoms (their vertices inline, MuJoCo colliding the convex
//! hulls) that touch where the primitive sts18's shapes touch.

use crate::common::mujoco;
use dancebot_retarget::{LoadOptions, Robot};
use dancebot_sim::mujoco::{Contact, Simulation};
use dancebot_sim::{robot_mjcf, MjcfOptions, RobotMjcf};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn mesh_robot() -> Robot {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let toml = repo.join("tests/fixtures/sts18_meshes/sts18_meshes.toml");
    let opts = LoadOptions {
        package_paths: vec![repo.join("tests/fixtures")],
        ignore_ros_package_path: true,
    };
    let r = Robot::load_with(toml.to_str().unwrap(), &opts).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    r
}

/// Self-contacts (body pairs, with the deepest penetration in m) in pose `q` (profile
/// order), the robot held a metre above the floor.
fn self_contacts(
    sim: &mut Simulation,
    m: &RobotMjcf,
    q: &[f64],
    buf: &mut Vec<Contact>,
) -> BTreeMap<(String, String), f64> {
    let body: BTreeMap<usize, &str> = m
        .geoms
        .iter()
        .map(|(g, b)| (sim.geom_id(g).unwrap(), b.as_str()))
        .collect();
    let mut qpos = vec![0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0];
    qpos.extend(m.hinge_order.iter().map(|&d| q[d]));
    sim.set_qpos(&qpos);
    sim.forward();
    sim.contacts(buf);
    let mut out = BTreeMap::new();
    for c in buf.iter() {
        let (Some(a), Some(b)) = (
            body.get(&(c.geom[0] as usize)),
            body.get(&(c.geom[1] as usize)),
        ) else {
            continue;
        };
        let key = if a < b {
            (a.to_string(), b.to_string())
        } else {
            (b.to_string(), a.to_string())
        };
        let d = out.entry(key).or_insert(0.0f64);
        *d = d.min(c.dist);
    }
    out
}

#[test]
fn mesh_collisions_are_mujoco_mesh_geoms_that_touch_where_the_primitives_touch() {
    let mj = mujoco();
    let meshy = mesh_robot();
    let plain = Robot::load("sts18").unwrap();
    let opts = MjcfOptions::default();
    let (mm, pm) = (
        robot_mjcf(&meshy, &opts).unwrap(),
        robot_mjcf(&plain, &opts).unwrap(),
    );
    // Torso, upper arms, forearms, thighs, shanks (the feet collide as their soles).
    assert_eq!(mm.xml.matches(r#"type="mesh""#).count(), 9, "{}", mm.xml);
    assert!(mm
        .xml
        .contains(r#"<mesh name="left_thigh_col0_mesh" vertex=""#));
    // No file reaches MuJoCo: the vertices are inline.
    assert!(!mm.xml.contains("package://") && !mm.xml.contains("file="));
    let names = |m: &RobotMjcf| m.geoms.iter().cloned().collect::<BTreeSet<_>>();
    assert_eq!(names(&mm), names(&pm));
    let mut ms = Simulation::from_xml(&mj, &mm.xml, Path::new(""), "sts18_meshes")
        .unwrap_or_else(|e| panic!("{e}\n{}", mm.xml));
    let mut ps = Simulation::from_xml(&mj, &pm.xml, Path::new(""), "sts18").unwrap();

    // Poses spread over the soft limits (a fixed LCG, so the figures below are stable).
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut unit = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut buf, n) = (Vec::new(), 300);
    let (mut touching, mut agree, mut depth_diff_mm) = (0, 0, Vec::new());
    for _ in 0..n {
        let q: Vec<f64> = plain
            .joints
            .iter()
            .map(|j| j.limits_rad.0 + unit() * (j.limits_rad.1 - j.limits_rad.0))
            .collect();
        let p = self_contacts(&mut ps, &pm, &q, &mut buf);
        let m = self_contacts(&mut ms, &mm, &q, &mut buf);
        touching += usize::from(!p.is_empty());
        if p.keys().eq(m.keys()) {
            agree += 1;
            for (k, d) in &p {
                depth_diff_mm.push(((d - m[k]).abs() * 1e3, d * 1e3));
            }
        }
    }
    depth_diff_mm.sort_by(|a, b| a.0.total_cmp(&b.0));
    let close = depth_diff_mm.iter().filter(|(d, _)| *d < 0.5).count();
    eprintln!(
        "{touching} of {n} poses self-touching; mesh and primitive agree on {agree}; {close} of {} touching pairs' depths within 0.5 mm (worst {:?} mm: difference, depth)",
        depth_diff_mm.len(),
        depth_diff_mm.last()
    );
    assert!(
        touching >= n / 10,
        "{touching} of {n} poses touch: too few to compare"
    );
    assert!(
        agree >= n * 95 / 100,
        "contacts agree in {agree} of {n} poses"
    );
}

/// The page draws the mesh visuals (their triangles ride in the page data), and names the
/// ones it cannot draw.
#[test]
fn the_dance_page_draws_mesh_visuals_and_names_missing_ones() {
    let data = |robot: &Robot| {
        let traj = crate::common::rest(robot, 1.0);
        let report = dancebot_sim::check_builtin(&traj, robot, &Default::default()).unwrap();
        let html = dancebot_sim::page_html(
            &dancebot_sim::PageInput::new("mesh".into(), &traj, robot, &report),
            None,
        )
        .unwrap();
        let start = html.find(r#"id="dancebot-data">"#).unwrap() + r#"id="dancebot-data">"#.len();
        let end = start + html[start..].find("</script>").unwrap();
        serde_json::from_str::<serde_json::Value>(&html[start..end]).unwrap()["robot"].clone()
    };
    let d = data(&mesh_robot());
    assert_eq!(d["meshes_skipped"], serde_json::json!([]));
    let torso = &d["links"][0];
    assert_eq!(torso["name"], "torso");
    let v = &torso["visuals"][0];
    assert_eq!(v["kind"], "mesh");
    // The OBJ box: 8 corners, 12 triangles.
    assert_eq!(v["vertices"].as_array().unwrap().len(), 24);
    assert_eq!(v["triangles"].as_array().unwrap().len(), 36);
    // Without the files: the page says which it could not draw.
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let toml = repo.join("tests/fixtures/sts18_meshes/sts18_meshes.toml");
    let none = LoadOptions {
        package_paths: vec![],
        ignore_ros_package_path: true,
    };
    let missing = Robot::load_with(toml.to_str().unwrap(), &none).unwrap();
    let skipped = data(&missing)["meshes_skipped"].clone();
    assert_eq!(skipped.as_array().unwrap().len(), 19, "{skipped}");
    assert_eq!(
        skipped[0],
        "torso: package://sts18_meshes/meshes/torso.obj (not found)"
    );
}
