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

/// A binary STL of `tris` (f32 corners).
fn stl(tris: &[[[f64; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![b' '; 80];
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for c in t.iter().flatten() {
            b.extend((*c as f32).to_le_bytes());
        }
        b.extend([0u8; 2]);
    }
    b
}

/// A CAD-sized part (a finely tessellated thigh, 6000 vertices) goes to MuJoCo as its
/// hull's extreme points, and a flat one (a sheet) as a thin box; both compile and keep
/// their place.
#[test]
fn a_huge_mesh_is_thinned_to_its_hull_and_a_flat_one_becomes_a_box() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let root = std::env::temp_dir().join(format!("dancebot-sim-meshes-{}", std::process::id()));
    let pkg = root.join("sts18_meshes");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    let src = repo.join("tests/fixtures/sts18_meshes");
    std::fs::copy(src.join("sts18_meshes.toml"), pkg.join("sts18_meshes.toml")).unwrap();
    let urdf = std::fs::read_to_string(src.join("sts18_meshes.urdf")).unwrap();
    let urdf = urdf.replace("meshes/left_thigh.dae", "meshes/left_thigh_fine.stl");
    std::fs::write(pkg.join("sts18_meshes.urdf"), urdf).unwrap();
    for e in std::fs::read_dir(src.join("meshes")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, pkg.join("meshes").join(p.file_name().unwrap())).unwrap();
    }
    // The left thigh: a 3000-sided cylinder (r 20 mm, 90 mm), as sts18's.
    let (r, l, n) = (0.02, 0.09, 3000);
    let at = |k: usize, z: f64| {
        let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        [r * a.cos(), r * a.sin(), z]
    };
    let side: Vec<[[f64; 3]; 3]> = (0..n)
        .flat_map(|k| {
            let (a0, a1, b0, b1) = (
                at(k, -l / 2.0),
                at(k, l / 2.0),
                at(k + 1, -l / 2.0),
                at(k + 1, l / 2.0),
            );
            [[a0, b0, b1], [a0, b1, a1]]
        })
        .collect();
    std::fs::write(pkg.join("meshes/left_thigh_fine.stl"), stl(&side)).unwrap();
    // The right forearm: a sheet 1 µm thick where the cylinder was.
    let sheet = [
        [
            [-0.013, 0.0, -0.085],
            [0.013, 0.0, -0.085],
            [0.013, 1e-6, 0.0],
        ],
        [
            [-0.013, 0.0, -0.085],
            [0.013, 1e-6, 0.0],
            [-0.013, 0.0, 0.0],
        ],
    ];
    std::fs::write(pkg.join("meshes/right_forearm.stl"), stl(&sheet)).unwrap();
    let opts = LoadOptions {
        package_paths: vec![root.clone()],
        ignore_ros_package_path: true,
    };
    let robot = Robot::load_with(pkg.join("sts18_meshes.toml").to_str().unwrap(), &opts).unwrap();
    let m = robot_mjcf(&robot, &MjcfOptions::default()).unwrap();
    let asset = m
        .xml
        .find(r#"<mesh name="left_thigh_col0_mesh" vertex=""#)
        .unwrap();
    let end = asset + m.xml[asset..].find("/>").unwrap();
    let numbers = m.xml[asset..end]
        .split('"')
        .nth(3)
        .unwrap()
        .split_whitespace()
        .count();
    assert!(
        numbers.is_multiple_of(3) && numbers / 3 <= 1024 && numbers / 3 > 500,
        "{} vertices",
        numbers / 3
    );
    assert!(
        m.xml
            .contains(r#"<geom name="right_forearm_col0" type="box""#),
        "{}",
        m.xml
    );
    let mj = mujoco();
    let mut sim =
        Simulation::from_xml(&mj, &m.xml, Path::new(""), "huge").unwrap_or_else(|e| panic!("{e}"));
    // The thinned hull touches where sts18's cylinder does: the same contacts of the left
    // thigh over poses spread over the soft limits.
    let plain = Robot::load("sts18").unwrap();
    let pm = robot_mjcf(&plain, &MjcfOptions::default()).unwrap();
    let mut ps = Simulation::from_xml(&mj, &pm.xml, Path::new(""), "sts18").unwrap();
    let mut buf = Vec::new();
    let (mut same, mut touching, n) = (0, 0, 300);
    let mut seed = 0x5851_f42d_4c95_7f2du64;
    let mut unit = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..n {
        let q: Vec<f64> = plain
            .joints
            .iter()
            .map(|j| j.limits_rad.0 + unit() * (j.limits_rad.1 - j.limits_rad.0))
            .collect();
        let arm = |c: &BTreeMap<(String, String), f64>| {
            c.keys()
                .filter(|(a, b)| a == "left_thigh" || b == "left_thigh")
                .cloned()
                .collect::<Vec<_>>()
        };
        let a = arm(&self_contacts(&mut sim, &m, &q, &mut buf));
        let b = arm(&self_contacts(&mut ps, &pm, &q, &mut buf));
        touching += usize::from(!b.is_empty());
        same += usize::from(a == b);
    }
    eprintln!("left thigh: {touching} of {n} poses touching, the thinned hull agrees in {same}");
    assert!(
        touching >= n / 20,
        "{touching} of {n} poses touch: too few to compare"
    );
    assert!(same * 100 >= n * 95, "{same} of {n}");
    std::fs::remove_dir_all(&root).unwrap();
}
