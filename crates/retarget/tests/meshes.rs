//! CAD-exported URDFs (issue 23 item 4): the sts18_meshes fixture (sts18 with every box and
//! cylinder a mesh file, tests/fixtures/sts18_meshes/generate.py) loads through package
//! paths, its capsules match the primitive robot's, missing files fall back to the
//! inertial box with a warning, bad files are named errors, xacro is refused.

use dancebot_retarget::model::{Capsule, Geometry};
use dancebot_retarget::{LoadOptions, RetargetError, Robot};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture() -> PathBuf {
    repo().join("tests/fixtures/sts18_meshes")
}

fn opts(dir: &Path) -> LoadOptions {
    LoadOptions {
        package_paths: vec![dir.to_path_buf()],
        // The tests' results must not depend on the machine's ROS setup.
        ignore_ros_package_path: true,
    }
}

/// A scratch copy of the fixture package under `<tmp>/<name>/sts18_meshes`, to break.
fn copy_fixture(name: &str) -> PathBuf {
    let root = std::env::temp_dir().join(format!("dancebot-meshes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let pkg = root.join("sts18_meshes");
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    for entry in std::fs::read_dir(fixture()).unwrap() {
        let p = entry.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, pkg.join(p.file_name().unwrap())).unwrap();
        }
    }
    for entry in std::fs::read_dir(fixture().join("meshes")).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, pkg.join("meshes").join(p.file_name().unwrap())).unwrap();
    }
    pkg
}

fn close(a: &Capsule, b: &Capsule, tol: f64) -> bool {
    let same = (a.a - b.a).norm() < tol && (a.b - b.b).norm() < tol;
    let swapped = (a.a - b.b).norm() < tol && (a.b - b.a).norm() < tol;
    (same || swapped) && (a.radius - b.radius).abs() < tol
}

#[test]
fn the_mesh_robot_loads_from_its_package_path_with_the_primitive_robots_capsules() {
    let toml = fixture().join("sts18_meshes.toml");
    let toml = toml.to_str().unwrap();
    // The folder holding the package, and the package folder itself, both work.
    for dir in [repo().join("tests/fixtures"), fixture()] {
        let r = Robot::load_with(toml, &opts(&dir)).unwrap();
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        let plain = Robot::load("sts18").unwrap();
        let mut meshes = 0;
        for (m, p) in r.model.links.iter().zip(&plain.model.links) {
            assert_eq!(m.name, p.name);
            for c in &m.collisions {
                if let Geometry::Mesh { mesh, .. } = &c.geometry {
                    assert!(
                        mesh.as_ref().is_some_and(|d| !d.triangles.is_empty()),
                        "{}",
                        m.name
                    );
                    meshes += 1;
                }
            }
            assert_eq!(m.capsules.len(), p.capsules.len(), "{}", m.name);
            // 0.1 mm: STL stores f32, and the DAE's millimetres go through a node transform.
            for (a, b) in m.capsules.iter().zip(&p.capsules) {
                assert!(close(a, b, 1e-4), "{}: {a:?} vs {b:?}", m.name);
            }
        }
        // torso (OBJ), arms (ASCII STL), thighs (DAE), shanks (STL in mm, scaled), feet.
        assert_eq!(meshes, 11);
        assert_eq!(r.proportions.height_m, plain.proportions.height_m);
    }
}

#[test]
fn without_a_package_path_every_mesh_is_missing_and_collisions_fall_back_to_inertial_boxes() {
    let toml = fixture().join("sts18_meshes.toml");
    let r = Robot::load_with(toml.to_str().unwrap(), &opts(&repo().join("nowhere"))).unwrap();
    let arm = r
        .warnings
        .iter()
        .find(|w| w.starts_with("link left_upper_arm:"))
        .unwrap();
    assert!(
        arm.contains("package://sts18_meshes/meshes/left_upper_arm.stl")
            && arm.contains("none of the package paths")
            && arm.contains("collides as the box of its inertial, 28 × 28 × 75 mm"),
        "{arm}"
    );
    let shoulder = r
        .warnings
        .iter()
        .find(|w| w.starts_with("link left_shoulder:"))
        .unwrap();
    assert!(shoulder.ends_with("its visual is not drawn"), "{shoulder}");
    // Links whose only shapes are primitives (the head's sphere) load without a word.
    assert!(!r.warnings.iter().any(|w| w.starts_with("link head:")));
}

#[test]
fn a_missing_collision_mesh_becomes_the_box_with_the_links_mass_and_moments() {
    let pkg = copy_fixture("missing");
    std::fs::remove_file(pkg.join("meshes/left_upper_arm.stl")).unwrap();
    let r = Robot::load_with(
        pkg.join("sts18_meshes.toml").to_str().unwrap(),
        &opts(pkg.parent().unwrap()),
    )
    .unwrap();
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(
        r.warnings[0].contains("left_upper_arm.stl"),
        "{}",
        r.warnings[0]
    );
    let l = &r.model.links[r.model.link("left_upper_arm").unwrap()];
    let [col] = &l.collisions[..] else {
        panic!("{:?}", l.collisions)
    };
    let Geometry::Box { size } = col.geometry else {
        panic!("{:?}", col.geometry)
    };
    // The box's own inertia is the link's: m (b² + c²) / 12 about each axis.
    let m = l.inertial.mass_kg;
    let ib = |a: f64, b: f64| m * (a * a + b * b) / 12.0;
    let mut want: Vec<f64> = l
        .inertial
        .inertia
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .collect();
    let mut got = vec![
        ib(size[1], size[2]),
        ib(size[0], size[2]),
        ib(size[0], size[1]),
    ];
    want.sort_by(f64::total_cmp);
    got.sort_by(f64::total_cmp);
    for (g, w) in got.iter().zip(&want) {
        assert!(
            (g - w).abs() < 1e-9 * w.max(1e-9) + 1e-12,
            "{got:?} vs {want:?}"
        );
    }
    assert!((col.origin.xyz[2] - l.inertial.origin.xyz[2]).abs() < 1e-12);
    // It still collides: capsules along the box's 75 mm.
    let len = l
        .capsules
        .iter()
        .map(|c| (c.b - c.a).norm() + 2.0 * c.radius)
        .fold(0.0, f64::max);
    assert!((len - 0.075).abs() < 1e-6, "{len}");
    std::fs::remove_dir_all(pkg.parent().unwrap()).unwrap();
}

fn load_err(pkg: &Path) -> String {
    let e = Robot::load_with(
        pkg.join("sts18_meshes.toml").to_str().unwrap(),
        &opts(pkg.parent().unwrap()),
    )
    .unwrap_err();
    assert!(matches!(e, RetargetError::Field { .. }), "{e:?}");
    e.to_string()
}

#[test]
fn malformed_stl_obj_and_dae_files_are_errors_naming_the_file_and_the_problem() {
    let pkg = copy_fixture("malformed");
    // A binary STL cut short: its count promises more triangles than the file holds.
    let thigh_stl = pkg.join("meshes/left_foot.STL");
    let bytes = std::fs::read(&thigh_stl).unwrap();
    std::fs::write(&thigh_stl, &bytes[..bytes.len() - 30]).unwrap();
    let e = load_err(&pkg);
    assert!(
        e.contains("link left_foot: mesh package://sts18_meshes/meshes/left_foot.STL")
            && e.contains("meshes/left_foot.STL: binary STL declares 12 triangles (684 bytes with the header), but the file has 654 bytes (its header says \"solid\", but it is not text)"),
        "{e}"
    );
    std::fs::write(&thigh_stl, &bytes).unwrap();

    let obj = pkg.join("meshes/torso.obj");
    let text = std::fs::read_to_string(&obj).unwrap();
    std::fs::write(&obj, text.replace("f 1 3 7", "f 1 3 70")).unwrap();
    let e = load_err(&pkg);
    assert!(
        e.contains("meshes/torso.obj: not a valid OBJ")
            && e.contains("face index 70, with 8 vertices before it"),
        "{e}"
    );
    std::fs::write(&obj, text).unwrap();

    let dae = pkg.join("meshes/left_thigh.dae");
    let text = std::fs::read_to_string(&dae).unwrap();
    std::fs::write(
        &dae,
        text.replace(r#"count="50" stride="3""#, r#"count="5000" stride="3""#),
    )
    .unwrap();
    let e = load_err(&pkg);
    assert!(
        e.contains("meshes/left_thigh.dae") && e.contains("accessor count 5000"),
        "{e}"
    );
    std::fs::write(&dae, "<COLLADA><unclosed>").unwrap();
    let e = load_err(&pkg);
    assert!(e.contains("meshes/left_thigh.dae: not valid XML"), "{e}");
    std::fs::write(&dae, text).unwrap();

    // Put back, it loads again (the edits above were the only problems).
    assert!(Robot::load_with(
        pkg.join("sts18_meshes.toml").to_str().unwrap(),
        &opts(pkg.parent().unwrap())
    )
    .is_ok());
    std::fs::remove_dir_all(pkg.parent().unwrap()).unwrap();
}

#[test]
fn a_xacro_file_is_refused_with_the_command_that_expands_it() {
    let pkg = copy_fixture("xacro");
    let urdf = std::fs::read_to_string(pkg.join("sts18_meshes.urdf")).unwrap();
    std::fs::write(pkg.join("robot.urdf.xacro"), &urdf).unwrap();
    let profile = std::fs::read_to_string(pkg.join("sts18_meshes.toml")).unwrap();
    std::fs::write(
        pkg.join("x.toml"),
        profile.replace(
            "urdf = \"sts18_meshes.urdf\"",
            "urdf = \"robot.urdf.xacro\"",
        ),
    )
    .unwrap();
    let e = Robot::load_with(pkg.join("x.toml").to_str().unwrap(), &opts(&pkg))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("robot.urdf.xacro: a xacro file, not a URDF")
            && e.contains("pip install xacro")
            && e.contains("xacro robot.urdf.xacro > robot.urdf"),
        "{e}"
    );
    // By its content too, whatever its name.
    let with_ns = urdf.replace(
        "<robot name=\"sts18_meshes\">",
        "<robot name=\"sts18_meshes\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
    );
    assert_ne!(with_ns, urdf);
    std::fs::write(pkg.join("sts18_meshes.urdf"), with_ns).unwrap();
    let e = Robot::load_with(pkg.join("sts18_meshes.toml").to_str().unwrap(), &opts(&pkg))
        .unwrap_err()
        .to_string();
    assert!(e.contains("a xacro file, not a URDF"), "{e}");
    std::fs::remove_dir_all(pkg.parent().unwrap()).unwrap();
}

#[test]
fn a_robot_built_from_texts_reads_no_mesh_file() {
    let r = Robot::from_texts(
        &std::fs::read_to_string(fixture().join("sts18_meshes.toml")).unwrap(),
        &std::fs::read_to_string(fixture().join("sts18_meshes.urdf")).unwrap(),
    )
    .unwrap();
    assert!(r
        .warnings
        .iter()
        .all(|w| w.contains("no mesh file is read")));
    assert_eq!(r.warnings.len(), 19, "{:?}", r.warnings);
}
