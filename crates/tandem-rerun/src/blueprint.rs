//! The layout a recording opens with (rerun's blueprint): a large 3D view of the cell seen
//! from the worker's side, the schedule beside it, time-series views grouped by the question
//! they answer, and the text log below.
//!
//! The blueprint is written with rerun's blueprint archetypes directly (not its `Blueprint`
//! builder), for two reasons: the builder cannot set a 3D view's camera, and it names views
//! and containers by random ids, where ours are numbered, so a layout is the same every time.

use re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, EyeControls3D, PanelBlueprint, TimePanelBlueprint, ViewBlueprint,
    ViewContents, ViewportBlueprint,
};
use re_sdk_types::blueprint::components::{
    ActiveTab, AutoLayout, AutoViews, ColumnShare, ContainerKind, GridColumns, IncludedContent,
    PanelState, QueryExpression, RootContainer, RowShare, TimelineName, ViewClass,
};
use re_sdk_types::components::{Name, Position3D, Vector3D};
use re_sdk_types::datatypes::{Bool, Float32, UInt32};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::RecordError;

/// Where the 3D view's eye starts, and what it looks at (m, world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub eye: [f32; 3],
    pub target: [f32; 3],
}

/// A view or a container of the layout.
pub(crate) enum Node {
    View {
        class: &'static str,
        name: String,
        origin: String,
        contents: Vec<String>,
        camera: Option<Camera>,
    },
    Container {
        kind: ContainerKind,
        children: Vec<Node>,
        /// Column shares (horizontal, grid) or row shares (vertical); empty: equal.
        shares: Vec<f32>,
        grid_columns: Option<u32>,
    },
}

fn view(class: &'static str, name: &str, origin: &str, contents: &[&str]) -> Node {
    Node::View {
        class,
        name: name.into(),
        origin: origin.into(),
        contents: contents.iter().map(|c| c.to_string()).collect(),
        camera: None,
    }
}

fn series(name: &str, contents: &[&str]) -> Node {
    view("TimeSeries", name, "/", contents)
}

fn container(kind: ContainerKind, children: Vec<Node>, shares: &[f32]) -> Node {
    Node::Container {
        kind,
        children,
        shares: shares.to_vec(),
        grid_columns: None,
    }
}

/// The layout of a recording whose arms are drawn under `arms` (`world/robot`, or
/// `world/robot0`, …): their collision geometry is hidden (it stays in the recording).
pub(crate) fn layout(arms: &[String], camera: Camera) -> Node {
    let mut cell = vec!["+ /world/**".to_string()];
    cell.extend(arms.iter().map(|a| format!("- /{a}/collision/**")));
    let cell = Node::View {
        class: "3D",
        name: "Cell".into(),
        origin: "/world".into(),
        contents: cell,
        camera: Some(camera),
    };
    let questions = Node::Container {
        kind: ContainerKind::Grid,
        children: vec![
            series(
                "Is the belief right? Remaining time of the human's action, s",
                &[
                    "/plots/belief/t0",
                    "/plots/belief/t0_interval/**",
                    "/plots/belief/true_t0",
                ],
            ),
            container(
                ContainerKind::Vertical,
                vec![
                    series(
                        "What did safety cost? Separation and S_p (m), override, speed (m/s)",
                        &[
                            "/plots/separation_m",
                            "/plots/arm_separation_m",
                            "/plots/safety/monitor_separation_m",
                            "/plots/safety/protective_distance_m",
                            "/plots/safety/speed_override",
                            "/plots/safety/robot_speed_mps",
                        ],
                    ),
                    series("Contacts: force, N", &["/plots/safety/contact_force_n"]),
                ],
                &[0.65, 0.35],
            ),
            series(
                "How did the arm move? Joint positions",
                &["/plots/joints/**"],
            ),
            series(
                "What did the robot expect? Duration of each action, s",
                &["/plots/robot/**"],
            ),
        ],
        shares: Vec::new(),
        grid_columns: Some(2),
    };
    let side = container(
        ContainerKind::Vertical,
        vec![
            view(
                "2D",
                "Schedule: seconds from the latest plan",
                "/schedule",
                &["$origin/**"],
            ),
            questions,
        ],
        &[0.28, 0.72],
    );
    let below = container(
        ContainerKind::Tabs,
        vec![
            view("TextLog", "Log", "/log", &["$origin"]),
            view(
                "TextDocument",
                "Assignment",
                "/schedule/assignment",
                &["$origin"],
            ),
            series(
                "Plans: makespan, mean σ_h, σ₀ (s)",
                &["/plots/plan/**", "/plots/belief/beta/**"],
            ),
        ],
        &[],
    );
    container(
        ContainerKind::Vertical,
        vec![
            container(ContainerKind::Horizontal, vec![cell, side], &[0.56, 0.44]),
            below,
        ],
        &[0.86, 0.14],
    )
}

/// Sends `root` as the recording's blueprint, active when the recording is opened.
pub(crate) fn send(rec: &RecordingStream, root: &Node) -> Result<(), RecordError> {
    let err = |e: &dyn std::fmt::Display| RecordError(format!("blueprint: {e}"));
    let (bp, storage) = RecordingStreamBuilder::new("tandem")
        .blueprint()
        .memory()
        .map_err(|e| err(&e))?;
    // The viewer recognises blueprint data on this timeline.
    bp.set_time_sequence("blueprint", 0);
    let mut next = 0u128;
    let root_id = log_node(&bp, root, &mut next).map_err(|e| err(&e))?;
    let viewport = ViewportBlueprint::new()
        .with_root_container(RootContainer(uuid(root_id).into()))
        .with_auto_layout(AutoLayout(Bool(false)))
        .with_auto_views(AutoViews(Bool(false)));
    bp.log("viewport", &viewport).map_err(|e| err(&e))?;
    // The views get the room: the blueprint and selection panels start folded away (a click
    // opens them), the time panel shows only its controls, on simulated time.
    for panel in ["blueprint_panel", "selection_panel"] {
        let folded = PanelBlueprint::new().with_state(PanelState::Collapsed);
        bp.log(panel, &folded).map_err(|e| err(&e))?;
    }
    let time = TimePanelBlueprint::new()
        .with_state(PanelState::Collapsed)
        .with_timeline(TimelineName("sim_time".into()));
    bp.log("time_panel", &time).map_err(|e| err(&e))?;
    bp.flush_blocking().map_err(|e| err(&e))?;
    let store = bp
        .store_info()
        .ok_or_else(|| err(&"no store info"))?
        .store_id
        .clone();
    rec.send_blueprint(
        storage.take(),
        re_log_types::BlueprintActivationCommand {
            blueprint_id: store,
            make_active: true,
            make_default: true,
        },
    );
    Ok(())
}

/// Views and containers are numbered in the order they are met (depth first).
fn uuid(n: u128) -> uuid::Uuid {
    // A fixed prefix keeps our ids apart from any the viewer makes.
    uuid::Uuid::from_u128(0x7a4d_0000_0000_4000_8000_0000_0000_0000 | n)
}

fn path(node: &Node, n: u128) -> String {
    match node {
        Node::View { .. } => format!("view/{}", uuid(n)),
        Node::Container { .. } => format!("container/{}", uuid(n)),
    }
}

/// Logs `node` and what it holds; returns its number.
fn log_node(
    bp: &RecordingStream,
    node: &Node,
    next: &mut u128,
) -> rerun::RecordingStreamResult<u128> {
    *next += 1;
    let me = *next;
    let at = path(node, me);
    match node {
        Node::View {
            class,
            name,
            origin,
            contents,
            camera,
        } => {
            let queries = contents.iter().map(|q| QueryExpression(q.clone().into()));
            bp.log(format!("{at}/ViewContents"), &ViewContents::new(queries))?;
            bp.log(
                at.as_str(),
                &ViewBlueprint::new(ViewClass((*class).into()))
                    .with_display_name(Name(name.clone().into()))
                    .with_space_origin(origin.as_str()),
            )?;
            if let Some(c) = camera {
                bp.log(
                    format!("{at}/EyeControls3D"),
                    &EyeControls3D::new()
                        .with_position(Position3D::from(c.eye))
                        .with_look_target(Position3D::from(c.target))
                        .with_eye_up(Vector3D::from([0.0, 0.0, 1.0])),
                )?;
            }
        }
        Node::Container {
            kind,
            children,
            shares,
            grid_columns,
        } => {
            let mut paths = Vec::new();
            for child in children {
                let n = log_node(bp, child, next)?;
                paths.push(path(child, n));
            }
            let mut arch = ContainerBlueprint::new(*kind)
                .with_contents(paths.iter().map(|p| IncludedContent(p.as_str().into())));
            if !shares.is_empty() {
                let share = |s: &f32| Float32(*s);
                arch = match kind {
                    ContainerKind::Vertical => {
                        arch.with_row_shares(shares.iter().map(|s| RowShare(share(s))))
                    }
                    _ => arch.with_col_shares(shares.iter().map(|s| ColumnShare(share(s)))),
                };
            }
            if let Some(c) = grid_columns {
                arch = arch.with_grid_columns(GridColumns(UInt32(*c)));
            }
            if *kind == ContainerKind::Tabs {
                if let Some(first) = paths.first() {
                    arch = arch.with_active_tab(ActiveTab(first.as_str().into()));
                }
            }
            bp.log(at.as_str(), &arch)?;
        }
    }
    Ok(me)
}
