//! The validated task tree and the relations the planner needs: precedence and conflicts.

use std::collections::{HashMap, HashSet};

use toml::Spanned;

use crate::error::{Location, TaskError, TaskErrorKind};
use crate::spec::{AgentName, NodeKind, TaskFile, TaskSpec};

/// Index of an action in [`TaskTree::actions`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ActionId(pub usize);

/// Which kinds of agent can do an action (every robot shares the robot capability).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capability {
    pub human: bool,
    pub robot: bool,
}

/// A pick-and-place action: move `object` into `area`.
#[derive(Debug, Clone, PartialEq)]
pub struct Action {
    pub name: String,
    pub title: Option<String>,
    pub object: String,
    pub touches: Vec<String>,
    pub area: String,
    pub capability: Capability,
}

impl Action {
    /// The object moved and every object worked upon.
    pub fn objects(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.object.as_str()).chain(self.touches.iter().map(String::as_str))
    }
}

#[derive(Debug, Clone)]
enum Node {
    Action(ActionId),
    Group {
        kind: NodeKind,
        children: Vec<usize>,
    },
}

/// A validated task: its actions and, precomputed from the tree, which actions must precede
/// which and which may not run at the same time.
#[derive(Debug, Clone)]
pub struct TaskTree {
    actions: Vec<Action>,
    /// `precedes[b]` lists the actions that must be done before `b` starts.
    precedes: Vec<Vec<ActionId>>,
    /// `conflicts[a][b]`: `a` and `b` may not be in progress at the same time.
    conflicts: Vec<Vec<bool>>,
}

impl TaskTree {
    /// Reads the `[task]` table and the `[[objects]]` names of a scene file.
    pub fn from_toml(source: &str) -> Result<TaskTree, TaskError> {
        let file: TaskFile = toml::from_str(source).map_err(|e| {
            let at = e.span().map(|s| Location::from_offset(source, s.start));
            TaskError::new(TaskErrorKind::Syntax(e.message().to_string()), at)
        })?;
        let objects: Vec<&str> = file
            .objects
            .iter()
            .map(|o| o.name.get_ref().as_str())
            .collect();
        let mut seen = HashSet::new();
        for object in &file.objects {
            if !seen.insert(object.name.get_ref().as_str()) {
                return Err(at(
                    source,
                    &object.name,
                    TaskErrorKind::DuplicateName {
                        what: "object",
                        name: object.name.get_ref().clone(),
                    },
                ));
            }
        }
        TaskTree::from_spec(&file.task, &objects, source)
    }

    /// Validates a task against the scene's object names. `source` is the text the spec was
    /// read from, used to turn spans into line and column (pass `""` when there is none).
    pub fn from_spec(
        spec: &TaskSpec,
        objects: &[&str],
        source: &str,
    ) -> Result<TaskTree, TaskError> {
        let err = |span: &dyn HasSpan, kind| TaskError::new(kind, span.location(source));
        if spec.actions.is_empty() {
            return Err(TaskError::new(TaskErrorKind::NoActions, None));
        }

        // Names: actions and nodes share one namespace, since children name either.
        let mut index: HashMap<&str, Node> = HashMap::new();
        let mut actions = Vec::with_capacity(spec.actions.len());
        for (i, a) in spec.actions.iter().enumerate() {
            let name = a.name.get_ref();
            if index.insert(name, Node::Action(ActionId(i))).is_some() {
                return Err(err(
                    &a.name,
                    TaskErrorKind::DuplicateName {
                        what: "action",
                        name: name.clone(),
                    },
                ));
            }
            for object in std::iter::once(&a.object).chain(&a.touches) {
                if !objects.contains(&object.get_ref().as_str()) {
                    return Err(err(
                        object,
                        TaskErrorKind::UnknownObject {
                            action: name.clone(),
                            object: object.get_ref().clone(),
                        },
                    ));
                }
            }
            let agents = a.agents.get_ref();
            let capability = Capability {
                human: agents.contains(&AgentName::Human),
                robot: agents.contains(&AgentName::Robot),
            };
            if !capability.human && !capability.robot {
                return Err(err(&a.agents, TaskErrorKind::NoAgent(name.clone())));
            }
            if let Some(d) = &a.human_s {
                return Err(err(d, TaskErrorKind::DurationGiven(name.clone())));
            }
            actions.push(Action {
                name: name.clone(),
                title: a.title.clone(),
                object: a.object.get_ref().clone(),
                touches: a.touches.iter().map(|t| t.get_ref().clone()).collect(),
                area: a.area.clone(),
                capability,
            });
        }

        // Nodes are stored after the actions; a group node's children are resolved in a second
        // pass, since a node may name a node declared after it.
        let mut nodes: Vec<Node> = (0..actions.len())
            .map(|i| Node::Action(ActionId(i)))
            .collect();
        let mut node_names: Vec<&str> = actions.iter().map(|a| a.name.as_str()).collect();
        for n in &spec.nodes {
            let name = n.name.get_ref();
            if index.contains_key(name.as_str()) {
                return Err(err(
                    &n.name,
                    TaskErrorKind::DuplicateName {
                        what: "node or action",
                        name: name.clone(),
                    },
                ));
            }
            if n.children.get_ref().is_empty() {
                return Err(err(&n.children, TaskErrorKind::EmptyNode(name.clone())));
            }
            index.insert(
                name,
                Node::Group {
                    kind: n.kind,
                    children: Vec::new(),
                },
            );
            nodes.push(Node::Group {
                kind: n.kind,
                children: Vec::new(),
            });
            node_names.push(name);
        }
        let id_of: HashMap<&str, usize> = node_names
            .iter()
            .enumerate()
            .map(|(i, n)| (*n, i))
            .collect();
        let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
        for (j, n) in spec.nodes.iter().enumerate() {
            let me = actions.len() + j;
            let mut children = Vec::with_capacity(n.children.get_ref().len());
            for child in n.children.get_ref() {
                let Some(&c) = id_of.get(child.get_ref().as_str()) else {
                    return Err(err(
                        child,
                        TaskErrorKind::UnknownChild {
                            node: n.name.get_ref().clone(),
                            child: child.get_ref().clone(),
                        },
                    ));
                };
                if c == me {
                    return Err(err(child, TaskErrorKind::Cycle(n.name.get_ref().clone())));
                }
                if parent[c].is_some() {
                    return Err(err(
                        child,
                        TaskErrorKind::SharedChild(child.get_ref().clone()),
                    ));
                }
                parent[c] = Some(me);
                children.push(c);
            }
            if let Node::Group { children: slot, .. } = &mut nodes[me] {
                *slot = children;
            }
        }
        let root_name = spec.root.get_ref();
        let Some(&root) = id_of.get(root_name.as_str()) else {
            return Err(err(
                &spec.root,
                TaskErrorKind::UnknownRoot(root_name.clone()),
            ));
        };
        // With one parent per node, a node that cannot reach the root (following parents) is
        // either unreachable or on a cycle; the root itself must have no parent.
        if let Some(p) = parent[root] {
            let parent = node_names[p].to_string();
            return Err(err(
                &spec.root,
                TaskErrorKind::RootHasParent {
                    root: root_name.clone(),
                    parent,
                },
            ));
        }
        // Where each node is declared, for errors about the node as a whole.
        let declared = |n: usize| match n.checked_sub(actions.len()) {
            None => spec.actions[n].name.location(source),
            Some(j) => spec.nodes[j].name.location(source),
        };
        for (start, name) in node_names.iter().enumerate() {
            let mut at = start;
            let mut steps = 0;
            while at != root {
                match parent[at] {
                    Some(p) if steps <= nodes.len() => {
                        at = p;
                        steps += 1;
                    }
                    Some(_) => {
                        return Err(TaskError::new(
                            TaskErrorKind::Cycle(name.to_string()),
                            declared(start),
                        ))
                    }
                    None => {
                        return Err(TaskError::new(
                            TaskErrorKind::Unreachable(name.to_string()),
                            declared(start),
                        ))
                    }
                }
            }
        }

        let (precedes, conflicts) = relations(&nodes, root, &actions);
        Ok(TaskTree {
            actions,
            precedes,
            conflicts,
        })
    }

    pub fn actions(&self) -> &[Action] {
        &self.actions
    }

    pub fn action(&self, id: ActionId) -> &Action {
        &self.actions[id.0]
    }

    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    pub fn ids(&self) -> impl Iterator<Item = ActionId> {
        (0..self.actions.len()).map(ActionId)
    }

    pub fn find(&self, name: &str) -> Option<ActionId> {
        self.actions
            .iter()
            .position(|a| a.name == name)
            .map(ActionId)
    }

    /// The actions that must be done before `action` starts.
    pub fn predecessors(&self, action: ActionId) -> &[ActionId] {
        &self.precedes[action.0]
    }

    /// Whether `a` and `b` may not be in progress at the same time.
    pub fn conflict(&self, a: ActionId, b: ActionId) -> bool {
        self.conflicts[a.0][b.0]
    }
}

/// Precedence and conflict between every pair of actions, read off their lowest common
/// ancestor: a sequential ancestor orders them, an independent one makes them conflict when they
/// share an object, a parallel one lets them overlap.
fn relations(
    nodes: &[Node],
    root: usize,
    actions: &[Action],
) -> (Vec<Vec<ActionId>>, Vec<Vec<bool>>) {
    let n = actions.len();
    // Path from the root to each action: (group node, index of the child taken) pairs.
    let mut paths: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    let mut stack = vec![(root, Vec::new())];
    while let Some((node, path)) = stack.pop() {
        match &nodes[node] {
            Node::Action(id) => paths[id.0] = path,
            Node::Group { children, .. } => {
                for (i, &c) in children.iter().enumerate() {
                    let mut p = path.clone();
                    p.push((node, i));
                    stack.push((c, p));
                }
            }
        }
    }
    let mut precedes = vec![Vec::new(); n];
    let mut conflicts = vec![vec![false; n]; n];
    for a in 0..n {
        for b in 0..n {
            if a == b {
                continue;
            }
            let split = paths[a].iter().zip(&paths[b]).find(|(pa, pb)| pa.1 != pb.1);
            let Some((&(lca, ia), &(_, ib))) = split else {
                continue;
            };
            let Node::Group { kind, .. } = &nodes[lca] else {
                continue;
            };
            match kind {
                NodeKind::Sequential if ia < ib => precedes[b].push(ActionId(a)),
                NodeKind::Independent => {
                    conflicts[a][b] = actions[a]
                        .objects()
                        .any(|o| actions[b].objects().any(|p| p == o));
                }
                _ => {}
            }
        }
    }
    (precedes, conflicts)
}

/// Something with a span in the source text.
trait HasSpan {
    fn location(&self, source: &str) -> Option<Location>;
}

impl<T> HasSpan for Spanned<T> {
    fn location(&self, source: &str) -> Option<Location> {
        (!source.is_empty()).then(|| Location::from_offset(source, self.span().start))
    }
}

fn at<T>(source: &str, span: &Spanned<T>, kind: TaskErrorKind) -> TaskError {
    TaskError::new(kind, span.location(source))
}
