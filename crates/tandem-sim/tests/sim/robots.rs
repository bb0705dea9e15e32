//! Loading robot descriptions: the shipped arms, the broken files, and sloppy mesh references.

use std::path::{Path, PathBuf};

use tandem_sim::resolve::{Rule, SearchPath};
use tandem_sim::robot::{RobotError, RobotModel, Role, VisualGeometry};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn ur5() -> PathBuf {
    workspace().join("robots/ur5/ur_description/urdf/ur5_robot.urdf")
}

fn panda() -> PathBuf {
    workspace().join("robots/panda/moveit_resources_panda_description/urdf/panda.urdf")
}

/// Real files with real defects, shipped under `robots/broken/`.
fn broken(rest: &str) -> PathBuf {
    workspace().join("robots/broken").join(rest)
}

#[test]
fn the_ur5_loads_with_every_collision_mesh() {
    let r = RobotModel::load(&ur5(), &SearchPath::default()).unwrap();
    assert_eq!(
        (
            r.name.as_str(),
            r.dof(),
            r.urdf.links.len(),
            r.meshes_loaded()
        ),
        ("ur5", 6, 11, 7)
    );
    assert_eq!(
        r.joints
            .iter()
            .find(|j| j.name == "shoulder_pan_joint")
            .unwrap()
            .velocity,
        3.15
    );
    assert!(r.end_effector_candidates().contains(&"tool0".to_string()));
    assert!(r
        .meshes
        .iter()
        .filter(|m| m.role == Role::Collision)
        .all(|m| m.resolved.as_ref().unwrap().rule == Rule::Package));
    // Every link with a body has its visual mesh (COLLADA), in the file's light grey.
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    let drawn: Vec<&str> = r
        .visuals
        .iter()
        .zip(&r.urdf.links)
        .filter(|(v, _)| !v.is_empty())
        .map(|(_, l)| l.name.as_str())
        .collect();
    assert_eq!(drawn.len(), 7, "{drawn:?}");
    for v in r.visuals.iter().flatten() {
        assert!(
            matches!(&v.geometry, VisualGeometry::Mesh { file, .. } if file.extension().unwrap() == "dae")
        );
        assert_eq!(v.rgba, Some([0.7, 0.7, 0.7, 1.0]));
    }
    // Seven hulls and the box the file gives `ee_link`.
    assert_eq!(r.shapes.iter().map(Vec::len).sum::<usize>(), 8);
}

#[test]
fn the_panda_loads_with_its_mimic_finger() {
    let r = RobotModel::load(&panda(), &SearchPath::default()).unwrap();
    assert_eq!(
        r.dof(),
        9,
        "7 revolute + 2 prismatic, the mimic one included"
    );
    let mimic = r
        .joints
        .iter()
        .find(|j| j.name == "panda_finger_joint2")
        .unwrap();
    assert_eq!(mimic.mimic.as_deref(), Some("panda_finger_joint1"));
    assert_eq!(r.end_effector_candidates()[0], "panda_hand");
    // Missing visual meshes, if any, make one warning line, not one per link.
    assert!(r.warnings.len() <= 1, "{:?}", r.warnings);
    assert_eq!(
        r.without_inertial.len(),
        12,
        "no link of this file has <inertial>"
    );
}

#[test]
fn broken_files_fail_naming_the_defect() {
    let e = RobotModel::load(
        &broken("kinova_gen3_lite/kortex_description/arms/gen3_lite/6dof/urdf/GEN3-LITE.urdf"),
        &SearchPath::default(),
    )
    .unwrap_err();
    match &e {
        RobotError::MissingMesh { link, uri, .. } => {
            assert_eq!(link, "BASE");
            assert!(uri.ends_with("BASE.STL"), "{uri}");
        }
        other => panic!("expected a missing mesh, got {other}"),
    }
    let e = RobotModel::load(
        &broken("k_sample_dual_arm/sample.urdf"),
        &SearchPath::default(),
    )
    .unwrap_err();
    assert!(
        matches!(&e, RobotError::UndeclaredLink { role: "parent", link, .. } if link == "root"),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("names parent link `root`, which is not declared"),
        "{e}"
    );
    let e = RobotModel::load(Path::new("/no/such/robot.urdf"), &SearchPath::default()).unwrap_err();
    assert!(matches!(e, RobotError::Read { .. }));
}

/// A tetrahedron as ASCII STL and as OBJ.
const STL: &str = "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0.1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 0 0.1\nvertex 0.1 0 0\nendloop\nendfacet\nendsolid t\n";
const OBJ: &str = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n";

fn urdf_with(meshes: &[&str]) -> String {
    let mut s = String::from("<robot name=\"sloppy\">\n  <link name=\"base\"/>\n");
    for (i, m) in meshes.iter().enumerate() {
        s += &format!(
            "  <link name=\"l{i}\"><collision><geometry><mesh filename=\"{m}\"/></geometry></collision></link>\n  <joint name=\"j{i}\" type=\"revolute\"><parent link=\"{}\"/><child link=\"l{i}\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
            if i == 0 { "base".to_string() } else { format!("l{}", i - 1) }
        );
    }
    s + "</robot>\n"
}

#[test]
fn sloppy_mesh_references_are_resolved_and_the_rule_reported() {
    let dir = std::env::temp_dir().join(format!("tandem-sloppy-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // A package whose folder is not its name (package.xml says it), a package found only on the
    // search path, meshes beside the URDF, an upper-case extension.
    let files = [
        (
            "ws/src/renamed_pkg/package.xml",
            "<package><name>arm_pkg</name></package>",
        ),
        ("ws/src/renamed_pkg/meshes/a.stl", STL),
        ("ws/src/renamed_pkg/urdf/arm.urdf", ""),
        ("ws/src/renamed_pkg/meshes/c.obj", OBJ),
        ("ws/src/renamed_pkg/meshes/D.STL", STL),
        ("elsewhere/tools_pkg/meshes/b.stl", STL),
    ];
    for (path, text) in files {
        let p = dir.join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, text).unwrap();
    }
    let urdf = dir.join("ws/src/renamed_pkg/urdf/arm.urdf");
    let text = urdf_with(&[
        "package://arm_pkg/meshes/a.stl",
        "package://tools_pkg/meshes/b.stl",
        "package://gone_pkg/meshes/c.obj",
        "../meshes/d.stl",
    ]);
    std::fs::write(&urdf, text).unwrap();
    let search = SearchPath {
        roots: vec![dir.join("elsewhere")],
    };
    let r = RobotModel::load(&urdf, &search).unwrap();
    let rules: Vec<(Rule, bool)> = r
        .meshes
        .iter()
        .map(|m| {
            let res = m.resolved.as_ref().unwrap();
            (res.rule.clone(), res.case_insensitive)
        })
        .collect();
    assert_eq!(
        rules,
        [
            (Rule::Package, false),
            (Rule::Package, false),
            (Rule::StrippedPackage, false),
            (Rule::Relative, true)
        ]
    );
    assert_eq!(r.meshes_loaded(), 4);
    assert!(
        r.shapes.iter().skip(1).all(|s| s.len() == 1),
        "every link has its hull"
    );

    // Without the search path the second package is not found: an error naming link and file.
    let e = RobotModel::load(&urdf, &SearchPath::default()).unwrap_err();
    assert_eq!(e.to_string(), format!("{}: link `l1`: collision mesh `package://tools_pkg/meshes/b.stl` not found (searched the package path and the usual fallbacks)", urdf.display()));

    // A file that is there but is not a mesh.
    std::fs::write(
        dir.join("ws/src/renamed_pkg/meshes/a.stl"),
        "this is not an STL",
    )
    .unwrap();
    let e = RobotModel::load(&urdf, &search).unwrap_err();
    assert!(
        matches!(&e, RobotError::BadMesh { link, .. } if link == "l0"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A visual mesh that is not there is a warning, and its link is drawn from its collision
/// shapes; a visual naming the robot's material takes that material's colour.
#[test]
fn a_missing_visual_mesh_is_a_warning_and_materials_resolve_by_name() {
    let dir = std::env::temp_dir().join(format!("tandem-visuals-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("a.stl"), STL).unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="looks">
  <material name="blue"><color rgba="0 0 0.8 1"/></material>
  <link name="base"><visual><geometry><box size="0.1 0.1 0.1"/></geometry><material name="blue"/></visual></link>
  <link name="l0">
    <visual><geometry><mesh filename="gone.dae"/></geometry></visual>
    <collision><geometry><mesh filename="a.stl"/></geometry></collision>
  </link>
  <joint name="j0" type="revolute"><parent link="base"/><child link="l0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#,
    )
    .unwrap();
    let r = RobotModel::load(&urdf, &SearchPath::default()).unwrap();
    assert_eq!(
        r.warnings,
        ["visual meshes not found for 1 link (l0); showing their collision geometry instead"]
    );
    assert!(r.visuals[1].is_empty(), "l0 falls back to its collision");
    assert_eq!(r.visuals[0].len(), 1);
    assert!(matches!(r.visuals[0][0].geometry, VisualGeometry::Shape(_)));
    assert_eq!(r.visuals[0][0].rgba, Some([0.0, 0.0, 0.8, 1.0]));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_scenes_are_errors_naming_the_field() {
    use tandem_sim::scene::Scene;
    let text = std::fs::read_to_string(workspace().join("scenes/desktop_assembly.toml")).unwrap();
    let dir = workspace().join("scenes");
    assert!(Scene::from_toml(&text, &dir).is_ok());
    for (from, to, message) in [
        (
            "start = [-0.28, -0.08]",
            "start = [-2.28, -0.08]",
            "object `fan`: start [-2.28, -0.08] is off the table",
        ),
        (
            "mass = 0.15",
            "mass = -0.15",
            "object `fan`: mass must be > 0",
        ),
        (
            "base_yaw = -1.5708",
            "base_yaw = nan",
            "robot.base_yaw must be finite",
        ),
        ("radius = 0.04", "radius = 0", "hand.radius must be > 0"),
        (
            "rate_hz = 240",
            "rate_hz = 0",
            "physics.rate_hz must be > 0",
        ),
        (
            "area = \"tape_area\"",
            "area = \"tap_area\"",
            "action `tape` names area `tap_area`, which is not declared",
        ),
        ("end_effector = \"tool0\"", "end_effector = 7", "line "),
    ] {
        assert!(text.contains(from), "test setup: {from}");
        let e = Scene::from_toml(&text.replacen(from, to, 1), &dir).unwrap_err();
        assert!(e.to_string().contains(message), "{from} -> {to}: {e}");
    }
    // A scene whose robot file is broken fails when the world is built, naming the defect.
    let broken = text.replacen(
        "urdf = \"../robots/ur5/ur_description/urdf/ur5_robot.urdf\"",
        "urdf = \"../robots/broken/k_sample_dual_arm/sample.urdf\"",
        1,
    );
    let scene = Scene::from_toml(&broken, &dir).unwrap();
    let e = tandem_sim::world::World::new(&scene)
        .err()
        .expect("a broken robot");
    assert!(e.to_string().contains("names parent link `root`"), "{e}");
    let mut wrong = Scene::from_toml(&text, &dir).unwrap();
    wrong.spec.robots[0].end_effector = "no_such_link".into();
    let e = tandem_sim::world::World::new(&wrong)
        .err()
        .expect("an unknown link");
    assert!(
        e.to_string().contains("link `no_such_link` not found"),
        "{e}"
    );
}
