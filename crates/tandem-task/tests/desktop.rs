//! The paper's desktop-assembly task and the errors a scene author can make.

use tandem_task::{ActionState, Agent, Location, Progress, TaskErrorKind, TaskTree};

const DESKTOP: &str = include_str!("../../../scenes/desktop_assembly.toml");

fn names(tree: &TaskTree, ids: &[tandem_task::ActionId]) -> Vec<String> {
    ids.iter().map(|a| tree.action(*a).name.clone()).collect()
}

fn id(tree: &TaskTree, name: &str) -> tandem_task::ActionId {
    tree.find(name).expect("action of the desktop task")
}

#[test]
fn desktop_task_loads_with_its_relations() {
    let tree = TaskTree::from_toml(DESKTOP).unwrap();
    assert_eq!(tree.len(), 5);
    let hood = id(&tree, "hood");
    assert_eq!(
        names(&tree, tree.predecessors(hood)),
        ["fan", "memory", "tape"]
    );
    assert!(tree.predecessors(id(&tree, "label")).is_empty());
    // The label is applied to the hood: labelling conflicts with closing it, not with the rest.
    assert!(tree.conflict(id(&tree, "label"), hood));
    assert!(tree.conflict(hood, id(&tree, "label")));
    assert!(!tree.conflict(id(&tree, "label"), id(&tree, "memory")));
    assert!(!tree.conflict(id(&tree, "fan"), id(&tree, "memory")));
    assert!(!tree.action(hood).capability.robot);
}

#[test]
fn horizon_follows_the_task_as_it_proceeds() {
    let tree = TaskTree::from_toml(DESKTOP).unwrap();
    let mut p = Progress::new(&tree);
    assert_eq!(
        names(&tree, &p.enabled(&tree)),
        ["fan", "memory", "tape", "label"]
    );

    // The human starts the fan: the horizon is what can run alongside it.
    let fan = id(&tree, "fan");
    p.start(&tree, fan, Agent::Human).unwrap();
    assert_eq!(
        names(&tree, &p.horizon(&tree, Some(fan))),
        ["memory", "tape", "label"]
    );
    assert_eq!(
        names(&tree, &p.horizon_robot(&tree, Some(fan))),
        ["memory", "tape", "label"]
    );

    for name in ["memory", "tape"] {
        p.start(&tree, id(&tree, name), Agent::Robot(0)).unwrap();
        p.finish(&tree, id(&tree, name)).unwrap();
    }
    // The hood waits for the fan.
    assert_eq!(names(&tree, &p.horizon(&tree, Some(fan))), ["label"]);
    p.finish(&tree, fan).unwrap();
    assert_eq!(names(&tree, &p.enabled(&tree)), ["label", "hood"]);

    // Labelling in progress blocks the hood; the hood as the human's action blocks the label.
    let label = id(&tree, "label");
    let hood = id(&tree, "hood");
    assert!(p.horizon(&tree, Some(hood)).is_empty());
    assert_eq!(
        names(&tree, &p.horizon_human(&tree, None)),
        ["label", "hood"]
    );
    p.start(&tree, label, Agent::Robot(0)).unwrap();
    let err = p.start(&tree, hood, Agent::Human).unwrap_err();
    assert!(err.to_string().contains("conflicts with `label`"), "{err}");
    p.finish(&tree, label).unwrap();
    assert_eq!(p.state(label), ActionState::Done(Agent::Robot(0)));
    p.start(&tree, hood, Agent::Human).unwrap();
    p.finish(&tree, hood).unwrap();
    assert!(p.all_done());
}

#[test]
fn progress_refuses_what_the_task_forbids() {
    let tree = TaskTree::from_toml(DESKTOP).unwrap();
    let mut p = Progress::new(&tree);
    let hood = id(&tree, "hood");
    let e = p.start(&tree, hood, Agent::Robot(0)).unwrap_err();
    assert_eq!(e.to_string(), "action `hood` cannot be done by robot0");
    let e = p.start(&tree, hood, Agent::Human).unwrap_err();
    assert!(e.to_string().contains("`fan` must be done first"), "{e}");
    let e = p.finish(&tree, hood).unwrap_err();
    assert_eq!(e.to_string(), "action `hood` is not in progress");
    assert_eq!(p, Progress::new(&tree), "a refused update changes nothing");
}

/// The desktop scene with one substitution, loaded; returns the error.
fn broken(from: &str, to: &str) -> tandem_task::TaskError {
    assert!(
        DESKTOP.contains(from),
        "test setup: `{from}` not in the scene"
    );
    TaskTree::from_toml(&DESKTOP.replacen(from, to, 1)).unwrap_err()
}

#[test]
fn bad_scenes_name_the_problem_and_its_place() {
    let e = broken(
        "children = [\"fan\", \"memory\", \"tape\"]",
        "children = [\"fan\", \"memroy\", \"tape\"]",
    );
    assert_eq!(
        e.kind,
        TaskErrorKind::UnknownChild {
            node: "motherboard".into(),
            child: "memroy".into()
        }
    );
    let line = DESKTOP
        .lines()
        .position(|l| l.contains("\"fan\", \"memory\""))
        .unwrap()
        + 1;
    assert_eq!(e.at.map(|l| l.line), Some(line));
    assert!(
        e.to_string().starts_with(&format!("line {line}, column ")),
        "{e}"
    );

    let e = broken("object = \"tape\"", "object = \"tapes\"");
    assert_eq!(
        e.kind,
        TaskErrorKind::UnknownObject {
            action: "tape".into(),
            object: "tapes".into()
        }
    );

    let e = broken("name = \"tape\"\ntitle", "name = \"fan\"\ntitle");
    assert_eq!(
        e.kind,
        TaskErrorKind::DuplicateName {
            what: "action",
            name: "fan".into()
        }
    );

    let e = broken("children = [\"label\", \"main_body\"]", "children = []");
    assert_eq!(e.kind, TaskErrorKind::EmptyNode("desktop".into()));

    let e = broken("agents = [\"human\"]", "agents = []");
    assert_eq!(e.kind, TaskErrorKind::NoAgent("hood".into()));

    // Nominal human durations come from the human model, not from the task file.
    let e = broken(
        "agents = [\"human\"]",
        "agents = [\"human\"]\nhuman_s = 1.8",
    );
    assert_eq!(e.kind, TaskErrorKind::DurationGiven("hood".into()));
    assert!(e.to_string().contains("demonstrations"), "{e}");

    let e = broken("root = \"desktop\"", "root = \"main_body\"");
    assert_eq!(
        e.kind,
        TaskErrorKind::RootHasParent {
            root: "main_body".into(),
            parent: "desktop".into()
        }
    );
    let e = broken(
        "children = [\"label\", \"main_body\"]",
        "children = [\"main_body\"]",
    );
    assert_eq!(e.kind, TaskErrorKind::Unreachable("label".into()));
    let e = broken(
        "children = [\"motherboard\", \"hood\"]",
        "children = [\"motherboard\", \"hood\", \"fan\"]",
    );
    assert_eq!(e.kind, TaskErrorKind::SharedChild("fan".into()));
    let e = broken(
        "children = [\"fan\", \"memory\", \"tape\"]",
        "children = [\"fan\", \"memory\", \"tape\", \"main_body\"]",
    );
    assert!(
        matches!(
            e.kind,
            TaskErrorKind::Cycle(_) | TaskErrorKind::SharedChild(_)
        ),
        "{e}"
    );
    let e = broken("agents = [\"human\"]", "agents = [\"humans\"]");
    assert!(matches!(e.kind, TaskErrorKind::Syntax(_)), "{e}");
    let e = broken("title = \"close hood\"", "titel = \"close hood\"");
    assert!(e.to_string().contains("titel"), "{e}");
}

#[test]
fn toml_syntax_errors_give_line_and_column() {
    let e = broken("kind = \"parallel\"", "kind = \"parallel");
    assert!(matches!(e.kind, TaskErrorKind::Syntax(_)));
    let line = DESKTOP
        .lines()
        .position(|l| l.contains("kind = \"parallel\""))
        .unwrap()
        + 1;
    assert_eq!(e.at.map(|l| l.line), Some(line), "{e}");
    let e = TaskTree::from_toml("[task]\nroot = 3\n").unwrap_err();
    assert_eq!(e.at, Some(Location { line: 2, column: 8 }), "{e}");
}

#[test]
fn sequential_order_is_transitive_through_nested_nodes() {
    let scene = r#"
        objects = [{ name = "a" }, { name = "b" }, { name = "c" }]
        [task]
        root = "seq"
        nodes = [
          { name = "seq", kind = "sequential", children = ["first", "inner"] },
          { name = "inner", kind = "sequential", children = ["b", "c"] },
        ]
        actions = [
          { name = "first", object = "a", area = "x", agents = ["robot"] },
          { name = "b", object = "b", area = "x", agents = ["human"] },
          { name = "c", object = "c", area = "x", agents = ["human", "robot"] },
        ]
    "#;
    let tree = TaskTree::from_toml(scene).unwrap();
    assert_eq!(
        names(&tree, tree.predecessors(id(&tree, "c"))),
        ["first", "b"]
    );
    let p = Progress::new(&tree);
    assert_eq!(names(&tree, &p.enabled(&tree)), ["first"]);
}
