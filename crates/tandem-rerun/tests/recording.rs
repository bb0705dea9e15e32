//! Recordings read back: the robot as its URDF (a named frame per link, a transform per joint,
//! every joint's position over the episode), the planner's mind as series, the schedule.

use std::collections::BTreeMap;
use std::path::Path;

use re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, EyeControls3D, ViewBlueprint, ViewContents, ViewportBlueprint,
};
use re_sdk_types::blueprint::components::{
    IncludedContent, QueryExpression, RootContainer, ViewClass, ViewOrigin,
};
use re_sdk_types::components::Position3D;
use rerun::log::{Chunk, LogMsg};
use rerun::StoreKind;
use tandem_cosim::{run_recorded, EpisodeConfig, EpisodeResult, Planner, Setup};
use tandem_human::worker::WorkerProfile;
use tandem_rerun::{RerunRecorder, FRAME_RATE_HZ};

/// Each entity of a recording and the sim_time range it was logged over (static: none).
type Entities = BTreeMap<String, Option<(f64, f64)>>;

/// Records one episode of `scene` and reads the recording back.
fn record(scene: &str) -> (Setup, EpisodeResult, Entities) {
    let (setup, r, msgs) = record_messages(scene);
    (setup, r, entities(&msgs, StoreKind::Recording))
}

/// The entities of one store of a recording.
fn entities(msgs: &[LogMsg], kind: StoreKind) -> Entities {
    let timeline = rerun::TimelineName::from("sim_time");
    let mut entities = Entities::new();
    for (_, chunk) in chunks(msgs, kind) {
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
    entities
}

/// The chunks of the stores of `kind`, with their store.
fn chunks(msgs: &[LogMsg], kind: StoreKind) -> Vec<(rerun::StoreId, Chunk)> {
    msgs.iter()
        .filter_map(|msg| match msg {
            LogMsg::ArrowMsg(store, arrow) if store.kind() == kind => {
                Some((store.clone(), Chunk::from_arrow_msg(arrow).unwrap()))
            }
            _ => None,
        })
        .collect()
}

/// Records one episode of `scene`: the setup, the result, the recording's messages.
fn record_messages(scene: &str) -> (Setup, EpisodeResult, Vec<LogMsg>) {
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
    (plain.plan_times_s, r.plan_times_s) = (Vec::new(), Vec::new());
    assert_eq!(plain, r);
    (setup, r, storage.take())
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
        "world/worker",
        "world/robot/collision/upper_arm_link/0",
        "world/plan",
        "plots/belief/t0",
        "plots/belief/t0_interval/upper",
        "plots/belief/t0_interval/lower",
        "plots/belief/true_t0",
        "plots/belief/beta/time_scale",
        "plots/belief/beta/time_shift",
        "plots/plan/makespan",
        "plots/plan/sigma_h",
        "plots/robot/estimate_s",
        "plots/robot/executed_s",
        "plots/separation_m",
        "plots/robot/half_width_s",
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
    for e in ["world/hand", "world/worker"] {
        let (lo, hi) = entities[e].unwrap();
        assert!(
            lo == 0.0 && hi >= r.completion_s - 1.0 / FRAME_RATE_HZ,
            "{e}"
        );
    }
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

/// The blueprint a recording carries, read back: its views (class, origin, contents), its
/// containers, the root, the 3D view's eye.
#[derive(Default, Debug)]
struct Layout {
    views: BTreeMap<String, (String, String, Vec<String>)>,
    containers: BTreeMap<String, Vec<String>>,
    root: Option<String>,
    eyes: BTreeMap<String, [f32; 3]>,
}

impl Layout {
    fn read(msgs: &[LogMsg]) -> Layout {
        let mut l = Layout::default();
        for (_, chunk) in chunks(msgs, StoreKind::Blueprint) {
            let path = chunk.entity_path().to_string();
            let path = path.trim_start_matches('/').to_string();
            let strings = |c: rerun::ComponentDescriptor| -> Vec<String> {
                let mut out = Vec::new();
                for item in chunk.iter_component::<QueryExpression>(c.component) {
                    out.extend(item.as_slice().iter().map(|q| q.0.as_str().to_string()));
                }
                out
            };
            if let Some(view) = path.strip_suffix("/ViewContents") {
                let queries = strings(ViewContents::descriptor_query());
                l.views.entry(view.to_string()).or_default().2 = queries;
            } else if let Some(view) = path.strip_suffix("/EyeControls3D") {
                let c = EyeControls3D::descriptor_position().component;
                if let Some(p) = chunk.iter_component::<Position3D>(c).next() {
                    l.eyes.insert(view.to_string(), p.as_slice()[0].0.into());
                }
            } else if path.starts_with("view/") {
                let class = ViewBlueprint::descriptor_class_identifier().component;
                let origin = ViewBlueprint::descriptor_space_origin().component;
                let v = l.views.entry(path.clone()).or_default();
                for item in chunk.iter_component::<ViewClass>(class) {
                    v.0 = item.as_slice()[0].0.as_str().to_string();
                }
                for item in chunk.iter_component::<ViewOrigin>(origin) {
                    v.1 = item.as_slice()[0].0.as_str().to_string();
                }
            } else if path.starts_with("container/") {
                let c = ContainerBlueprint::descriptor_contents().component;
                let mut contents = Vec::new();
                for item in chunk.iter_component::<IncludedContent>(c) {
                    contents.extend(item.as_slice().iter().map(|i| i.0.as_str().to_string()));
                }
                l.containers.insert(path.clone(), contents);
            } else if path == "viewport" {
                let c = ViewportBlueprint::descriptor_root_container().component;
                for item in chunk.iter_component::<RootContainer>(c) {
                    let id: uuid::Uuid = item.as_slice()[0].0.into();
                    l.root = Some(format!("container/{id}"));
                }
            }
        }
        l
    }

    /// The views the root reaches, through its containers.
    fn reachable(&self) -> Vec<&str> {
        let mut stack: Vec<&str> = self.root.iter().map(|r| r.as_str()).collect();
        let mut views = Vec::new();
        while let Some(at) = stack.pop() {
            match self.containers.get(at) {
                Some(children) => stack.extend(children.iter().map(|c| c.as_str())),
                None => views.push(at),
            }
        }
        views
    }

    /// The view of `class` whose contents hold every one of `queries`.
    fn view_with(&self, class: &str, queries: &[&str]) -> Option<&str> {
        self.reachable().into_iter().find(|v| {
            self.views.get(*v).is_some_and(|(c, _, contents)| {
                c == class
                    && queries
                        .iter()
                        .all(|q| contents.iter().any(|have| have == q))
            })
        })
    }
}

/// Every recording opens with its layout: the blueprint store is in the file, made active,
/// and holds a 3D view of the cell (the collision geometry hidden, the eye on the worker's
/// side), the schedule, the series grouped by question, and the log, all reachable from the
/// root; and every entity a view asks for is one the recording has.
#[test]
fn a_recording_opens_with_its_layout() {
    let (setup, _, msgs) = record_messages("desktop_assembly.toml");
    let recorded = entities(&msgs, StoreKind::Recording);
    let activation = msgs.iter().find_map(|m| match m {
        LogMsg::BlueprintActivationCommand(c) => Some(c),
        _ => None,
    });
    let activation = activation.expect("a blueprint activation");
    assert!(activation.make_active && activation.make_default);
    assert_eq!(activation.blueprint_id.kind(), StoreKind::Blueprint);

    let layout = Layout::read(&msgs);
    let cell = layout
        .view_with("3D", &["+ /world/**", "- /world/robot/collision/**"])
        .expect("a 3D view of the cell without the collision geometry");
    assert_eq!(layout.views[cell].1, "/world");
    // The eye: above the table, on the worker's side of it (the worker sits at -y).
    let eye = layout.eyes.get(cell).expect("the 3D view's eye");
    let shoulder = setup
        .scene
        .spec
        .body
        .rest_shoulder(setup.scene.spec.hand.start);
    assert!(eye[2] > 0.5 && eye[1] < shoulder.y, "{eye:?}");
    let schedule = layout
        .view_with("2D", &["$origin/**"])
        .expect("the schedule");
    assert_eq!(layout.views[schedule].1, "/schedule");
    for (question, series) in [
        (
            "belief",
            &[
                "/plots/belief/t0",
                "/plots/belief/true_t0",
                "/plots/belief/t0_interval/**",
            ][..],
        ),
        (
            "safety",
            &[
                "/plots/separation_m",
                "/plots/safety/protective_distance_m",
                "/plots/safety/speed_override",
            ],
        ),
        ("contacts", &["/plots/safety/contact_force_n"]),
        ("joints", &["/plots/joints/**"]),
        ("robot", &["/plots/robot/**"]),
    ] {
        assert!(
            layout.view_with("TimeSeries", series).is_some(),
            "no view for the {question}"
        );
    }
    assert!(layout.view_with("TextLog", &["$origin"]).is_some());
    // What the views show has data over time (a series' style is static: it does not count;
    // a renamed entity would leave a view empty).
    for (_, _, contents) in layout.views.values() {
        for q in contents {
            if q.starts_with('-') || q.starts_with('$') {
                continue; // exclusions; the view's origin
            }
            let path = q.trim_start_matches(['+', ' ']).trim_start_matches('/');
            let path = path.trim_end_matches("/**");
            // Only with several arms; only in an episode with a contact.
            if path.ends_with("arm_separation_m") || path.ends_with("contact_force_n") {
                continue;
            }
            assert!(
                recorded.iter().any(|(e, range)| range.is_some()
                    && (e == path || e.starts_with(&format!("{path}/")))),
                "a view asks for `{q}`, which the recording has no data for"
            );
        }
    }
}

/// Series are drawn as what they are: values that hold until the next plan as steps, events
/// as points, the belief as a line that breaks between the human's actions.
#[test]
fn series_are_drawn_as_what_they_are() {
    use re_sdk_types::archetypes::{SeriesLines, SeriesPoints};
    use re_sdk_types::components::{ClearIsRecursive, InterpolationMode, MarkerShape};
    let (_, r, msgs) = record_messages("desktop_assembly.toml");
    let recorded = chunks(&msgs, StoreKind::Recording);
    let at = |path: &str| -> Vec<&Chunk> {
        recorded
            .iter()
            .filter(|(_, c)| c.entity_path().to_string().trim_start_matches('/') == path)
            .map(|(_, c)| c)
            .collect()
    };
    let interpolation = |path: &str| -> Vec<InterpolationMode> {
        let c = SeriesLines::descriptor_interpolation_mode().component;
        at(path)
            .into_iter()
            .filter(|c| c.is_static())
            .flat_map(|ch| {
                ch.iter_component::<InterpolationMode>(c)
                    .map(|i| i.as_slice().to_vec())
            })
            .flatten()
            .collect()
    };
    assert_eq!(
        interpolation("plots/plan/makespan"),
        [InterpolationMode::StepAfter]
    );
    assert_eq!(
        interpolation("plots/plan/sigma_h"),
        [InterpolationMode::StepAfter]
    );
    for path in [
        "plots/robot/executed_s",
        "plots/robot/estimate_s",
        "plots/safety/contact_force_n",
    ] {
        let c = SeriesPoints::descriptor_markers().component;
        let markers: Vec<MarkerShape> = at(path)
            .into_iter()
            .filter(|c| c.is_static())
            .flat_map(|ch| {
                ch.iter_component::<MarkerShape>(c)
                    .map(|i| i.as_slice().to_vec())
            })
            .flatten()
            .collect();
        assert_eq!(markers.len(), 1, "{path} is drawn as points");
    }
    // The belief's line breaks at least once between each two of the human's actions.
    let c = re_sdk_types::archetypes::Clear::descriptor_is_recursive().component;
    let breaks: usize = at("plots/belief/t0")
        .into_iter()
        .map(|ch| ch.iter_component::<ClearIsRecursive>(c).count())
        .sum();
    let human = r
        .actions
        .iter()
        .filter(|a| a.agent == tandem_cosim::Agent::Human)
        .count();
    // ... and only about there (a pause or two within an action besides).
    assert!(
        human >= 2 && breaks + 1 >= human && breaks <= 3 * human,
        "{breaks} breaks, {human} actions"
    );
}
