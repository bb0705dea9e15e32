//! A recording read back: the expected entities, and the sim_time range of the episode.

use std::collections::BTreeSet;
use std::path::Path;

use rerun::log::{Chunk, LogMsg};
use tandem_cosim::{run_recorded, EpisodeConfig, Planner, Setup};
use tandem_human::worker::WorkerProfile;
use tandem_rerun::RerunRecorder;

#[test]
fn a_recording_holds_the_scene_the_plan_and_the_time_range() {
    let setup = Setup::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml"),
    )
    .unwrap();
    let (mut recorder, storage) = RerunRecorder::in_memory().unwrap();
    let r = run_recorded(
        &setup,
        &EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 1),
        &mut recorder,
    )
    .unwrap();
    recorder.finish().unwrap();
    assert!(r.completed);

    let mut entities = BTreeSet::new();
    let (mut first, mut last) = (i64::MAX, i64::MIN);
    let timeline = rerun::TimelineName::from("sim_time");
    for msg in storage.take() {
        let LogMsg::ArrowMsg(_, arrow) = msg else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        entities.insert(chunk.entity_path().to_string());
        if let Some(column) = chunk.timelines().get(&timeline) {
            let range = column.time_range();
            first = first.min(range.min().as_i64());
            last = last.max(range.max().as_i64());
        }
    }
    let has = |e: &str| {
        entities.iter().any(|x| {
            x.trim_start_matches('/') == e
                || x.trim_start_matches('/').starts_with(&format!("{e}/"))
        })
    };
    for e in [
        "world/table",
        "world/areas/fan_area",
        "world/objects/fan",
        "world/objects/hood",
        "world/arm/shoulder_link",
        "world/arm/wrist_3_link",
        "world/hand",
        "world/hand/trail",
        "world/plan",
        "plots/t0",
        "plots/sigma0",
        "plots/time_scale",
        "plots/sigma_h",
        "plots/makespan",
        "log",
    ] {
        assert!(has(e), "{e} missing from {entities:?}");
    }
    // sim_time runs from the start to (at least) the end of the episode, in nanoseconds.
    assert_eq!(first, 0);
    assert!(
        last as f64 / 1e9 >= r.completion_s - 1.0 / tandem_rerun::FRAME_RATE_HZ,
        "{last} ns vs {} s",
        r.completion_s
    );
}
