//! `tandem robot` on the shipped arms and on the broken files.

use crate::common::{json_of, tandem};

#[test]
fn describes_the_ur5_as_json() {
    let out = tandem(&[
        "robot",
        "robots/ur5/ur_description/urdf/ur5_robot.urdf",
        "--json",
    ]);
    let v = json_of(&out);
    assert_eq!(v["name"], "ur5");
    assert_eq!(v["dof"], 6);
    assert_eq!(v["links"], 11);
    assert_eq!(v["meshes_loaded"], 7);
    let first = &v["joints"][0];
    assert_eq!(first["name"], "shoulder_pan_joint");
    assert_eq!(first["type"], "revolute");
    assert_eq!(first["velocity"], 3.15);
    // The file writes 2π to eight digits.
    assert!((first["upper"].as_f64().unwrap() - std::f64::consts::TAU).abs() < 1e-6);
    assert!(
        v["end_effector_candidates"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "tool0"),
        "{v}"
    );
    // Every mesh found: seven collision STLs and seven visual COLLADA files.
    let meshes = v["meshes"].as_array().unwrap();
    for role in ["collision", "visual"] {
        let found = meshes
            .iter()
            .filter(|m| m["role"] == role && m["rule"].as_str().is_some())
            .count();
        assert_eq!(found, 7, "{role}: {v}");
    }
    assert_eq!(meshes.len(), 14);
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(0), "{v}");
}

#[test]
fn broken_robots_exit_2_with_the_defect() {
    for (file, message) in [
        (
            "robots/broken/kinova_gen3_lite/kortex_description/arms/gen3_lite/6dof/urdf/GEN3-LITE.urdf",
            "link `BASE`: collision mesh `package://kortex_description/gen3_lite/meshes/BASE.STL` not found",
        ),
        ("robots/broken/k_sample_dual_arm/sample.urdf", "names parent link `root`, which is not declared"),
    ] {
        let out = tandem(&["robot", file, "--json"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{file}: {stderr}");
        assert!(out.stdout.is_empty());
        assert!(stderr.contains(message), "{file}: {stderr}");
    }
}

/// A continuous joint with a `<limit>` that gives only effort and velocity (Kinova's Gen3 has
/// four) has no range: `null` in JSON, "unbounded" in the text, not `[0, 0]`.
#[test]
fn a_continuous_joint_is_unbounded() {
    let dir = std::env::temp_dir().join(format!("tandem-continuous-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="turner">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="spin" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit effort="39" velocity="1.39"/></joint>
  <joint name="bend" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" effort="39" velocity="1.39"/></joint>
</robot>"#,
    )
    .unwrap();
    let path = urdf.to_str().unwrap();
    let v = json_of(&tandem(&["robot", path, "--json"]));
    let joint = |name: &str| {
        v["joints"]
            .as_array()
            .unwrap()
            .iter()
            .find(|j| j["name"] == name)
            .unwrap()
            .clone()
    };
    assert!(
        joint("spin")["lower"].is_null() && joint("spin")["upper"].is_null(),
        "{v}"
    );
    assert_eq!(joint("bend")["lower"], -2.2);
    let text = String::from_utf8_lossy(&tandem(&["robot", path]).stdout).to_string();
    let spin = text
        .lines()
        .find(|l| l.contains("spin "))
        .unwrap_or_default();
    assert!(spin.contains("unbounded"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Limits that cannot hold a joint (lower above upper, or not a number) are a clear error, not a
/// panic somewhere in the IK.
#[test]
fn inverted_limits_are_an_error_naming_the_joint() {
    let dir = std::env::temp_dir().join(format!("tandem-inverted-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, limits) in [
        ("inverted", r#"lower="1.0" upper="-1.0""#),
        ("nan", r#"lower="nan" upper="1.0""#),
    ] {
        let urdf = dir.join(format!("{name}.urdf"));
        std::fs::write(
            &urdf,
            format!(
                r#"<robot name="bent">
  <link name="base"/><link name="l1"/>
  <joint name="bend" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/><limit {limits} effort="39" velocity="1.39"/></joint>
</robot>"#
            ),
        )
        .unwrap();
        let out = tandem(&["robot", urdf.to_str().unwrap(), "--ik", "10"]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("joint `bend` has limits") && err.lines().count() == 1,
            "{name}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The IK benchmark on the four arms shipped: every target is reachable (none is reported
/// out of reach), the count solved is a property of the seed (the same on a second run), the
/// report has the documented fields, and the IK solves at least 99.5 % (the design's promise;
/// rapier's damped least squares with 24 random restarts solved 47.8 % of the UR5's).
#[test]
fn the_ik_benchmark_is_reproducible_and_solves_what_is_reachable() {
    for urdf in [
        "robots/ur5/ur_description/urdf/ur5_robot.urdf",
        "robots/panda/moveit_resources_panda_description/urdf/panda.urdf",
        "robots/iiwa/kuka_lbr_iiwa_support/urdf/lbr_iiwa_14_r820.urdf",
        "robots/gen3/kortex_description/urdf/gen3_7dof.urdf",
    ] {
        let run = || {
            json_of(&tandem(&[
                "robot", urdf, "--ik", "200", "--seed", "3", "--json",
            ]))
        };
        let (a, b) = (run(), run());
        let ik = &a["ik"];
        assert_eq!(ik["targets"], 200, "{a}");
        assert_eq!(ik["out_of_reach"], 0, "{a}");
        assert_eq!(ik["solved"], b["ik"]["solved"], "{a} vs {b}");
        let solved = ik["solved"].as_f64().unwrap();
        assert_eq!(ik["success"].as_f64().unwrap(), solved / 200.0);
        for key in ["median_ms", "p95_ms", "max_ms"] {
            assert!(ik[key].as_f64().unwrap() >= 0.0, "{key} in {a}");
        }
        assert!(solved >= 199.0, "{urdf}: {a}");
    }
    let out = tandem(&[
        "robot",
        "robots/ur5/ur_description/urdf/ur5_robot.urdf",
        "--ik",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--ik takes 1 to 100000 targets, got 0"));
}
