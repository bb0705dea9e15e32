//! Recordings read back: the robot as its URDF (a named frame per link, a transform per joint,
//! every joint's position over the episode), the planner's mind as series, the schedule.

use std::collections::BTreeMap;
use std::path::Path;

use rerun::log::{Chunk, LogMsg};
use tandem_cosim::{run_recorded, EpisodeConfig, EpisodeResult, Planner, Setup};
use tandem_human::worker::WorkerProfile;
use tandem_rerun::{RerunRecorder, FRAME_RATE_HZ};

/// Each entity of a recording and the sim_time range it was logged over (static: none).
type Entities = BTreeMap<String, Option<(f64, f64)>>;

/// Records one episode of `scene` and reads the recording back.
fn record(scene: &str) -> (Setup, EpisodeResult, Entities) {
    let setup = Setup::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenes")
            .join(scene),
    )
    .unwrap();
    let (mut recorder, storage) = RerunRecorder::in_memory().unwrap();
    let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 1);
    let mut r = run_recorded(&setup, &cfg, &mut recorder).unwrap();
    recorder.finish().unwrap();
    assert!(r.completed, "{r:?}");
    // Watching an episode does not change it.
    let mut plain = tandem_cosim::run_episode(&setup, &cfg).unwrap();
    (plain.planner_time_s, r.planner_time_s) = (0.0, 0.0);
    assert_eq!(plain, r);
    let timeline = rerun::TimelineName::from("sim_time");
    let mut entities = Entities::new();
    for msg in storage.take() {
        let LogMsg::ArrowMsg(_, arrow) = msg else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        let path = chunk.entity_path().to_string();
        let path = path.trim_start_matches('/').to_string();
        let range = chunk.timelines().get(&timeline).map(|c| {
            let r = c.time_range();
            (r.min().as_i64() as f64 / 1e9, r.max().as_i64() as f64 / 1e9)
        });
        let e = entities.entry(path).or_insert(None);
        if let Some((lo, hi)) = range {
            *e = Some(e.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        }
    }
    (setup, r, entities)
}

fn check_robot(scene: &str) {
    let (setup, r, entities) = record(scene);
    let urdf = &setup.robots[0].urdf;
    let end = r.completion_s - 1.0 / FRAME_RATE_HZ;
    // One frame per URDF link, named after it; one transform per joint.
    let links: Vec<&str> = entities
        .keys()
        .filter_map(|e| e.strip_prefix("world/robot/links/"))
        .filter(|e| !e.contains('/'))
        .collect();
    let mut expected: Vec<&str> = urdf.links.iter().map(|l| l.name.as_str()).collect();
    expected.sort();
    assert_eq!(links, expected, "{scene}: one frame per link");
    for j in &urdf.joints {
        let e = format!("world/robot/joints/{}", j.name);
        let range = entities.get(&e);
        assert!(range.is_some(), "{scene}: {e} missing");
        if !matches!(j.joint_type, urdf_rs::JointType::Fixed) {
            let (lo, hi) = range.unwrap().expect("moving joints are logged over time");
            assert!(lo == 0.0 && hi >= end, "{scene}: {e} over [{lo}, {hi}]");
        }
    }
    // Every movable joint's position over the whole episode.
    let movable = urdf
        .joints
        .iter()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .count();
    let series: Vec<_> = entities
        .iter()
        .filter(|(e, _)| e.starts_with("plots/joints/"))
        .collect();
    assert_eq!(series.len(), movable, "{scene}: {series:?}");
    for (e, range) in series {
        let (lo, hi) = range.expect("a series over time");
        assert!(lo == 0.0 && hi >= end, "{scene}: {e} over [{lo}, {hi}]");
    }
}

#[test]
fn the_ur5_and_the_panda_are_recorded_as_their_urdf() {
    check_robot("desktop_assembly.toml");
    check_robot("desktop_panda.toml");
}

#[test]
fn a_recording_holds_the_scene_the_planners_mind_and_the_schedule() {
    let (_, r, entities) = record("desktop_assembly.toml");
    for e in [
        "world",
        "world/table",
        "world/areas/fan_area",
        "world/objects/fan",
        "world/objects/hood",
        "world/hand",
        "world/hand/trail",
        "world/plan",
        "plots/belief/t0",
        "plots/belief/sigma0",
        "plots/belief/true_t0",
        "plots/belief/beta/time_scale",
        "plots/belief/beta/time_shift",
        "plots/plan/makespan",
        "plots/plan/sigma_h",
        "plots/robot/estimate_s",
        "plots/robot/executed_s",
        "plots/separation_m",
        "plots/robot/sigma_s",
        "plots/safety/protective_distance_m",
        "plots/safety/speed_override",
        "plots/safety/robot_speed_mps",
        "schedule/human",
        "schedule/robot0",
        "schedule/assignment",
        "log",
    ] {
        assert!(entities.contains_key(e), "{e} missing from {entities:?}");
    }
    // The belief is a series, not a handful of points: it spans the human's actions.
    let (lo, hi) = entities["plots/belief/t0"].unwrap();
    assert!(lo < 1.0 && hi > r.completion_s - 2.0, "[{lo}, {hi}]");
    let (lo, hi) = entities["world/hand"].unwrap();
    assert!(lo == 0.0 && hi >= r.completion_s - 1.0 / FRAME_RATE_HZ);
    // The safety monitor's override is a series over the whole episode too.
    let (lo, hi) = entities["plots/safety/speed_override"].unwrap();
    assert!(
        lo < 0.1 && hi >= r.completion_s - 2.0 / FRAME_RATE_HZ,
        "[{lo}, {hi}]"
    );
}

/// Two arms: each under its own entity, with its own links, joints and joint series, and the
/// arms' clearance as a series.
#[test]
fn two_arms_are_recorded_each_under_its_own_name() {
    let (setup, _, entities) = record("desktop_two_arms.toml");
    for (i, robot) in setup.robots.iter().enumerate() {
        let links: Vec<&str> = entities
            .keys()
            .filter_map(|e| e.strip_prefix(&format!("world/robot{i}/links/")))
            .filter(|e| !e.contains('/'))
            .collect();
        assert_eq!(links.len(), robot.urdf.links.len(), "robot{i}: {links:?}");
        for j in &robot.urdf.joints {
            let e = format!("world/robot{i}/joints/{}", j.name);
            assert!(entities.contains_key(&e), "{e} missing");
        }
        let series = entities
            .keys()
            .filter(|e| e.starts_with(&format!("plots/joints/robot{i}/")))
            .count();
        assert_eq!(
            series,
            setup.robots[i]
                .joints
                .iter()
                .filter(|j| j.is_movable())
                .count()
        );
    }
    assert!(!entities.contains_key("world/robot"), "no unnamed arm");
    assert!(entities.contains_key("plots/arm_separation_m"));
}
