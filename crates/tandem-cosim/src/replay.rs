//! Percept logs and replay.
//!
//! A percept log holds, step by step, everything that crossed into the decision side: the
//! sensors' percepts, the robots' verdicts on their own actions, and the robots' answers to
//! what it asked of them (planned durations, starts). [`replay`] runs the decision side
//! ([`Decider`]: belief, timing, planner, dispatch) on a log with no simulator behind it; on
//! an episode's own log it makes the episode's decisions again, in the same order, from the
//! same seed.
//!
//! The format is JSON Lines: a header, then one line per step in time order.
//!
//! ```text
//! {"format":"tandem-percepts","version":4,"scene":"/path/scene.toml","planner":"robust","safety":"pfl","replan_period_s":0.5,
//!  "decision_seed":123,"robots":1,"answers":true,
//!  "calibration":{"person":[[{"finished":0,"paused":false},2.7],...],
//!    "ahead":[[{"finished":0,"paused":false},1.3],...],"budgets":[[{"finished":0,"paused":false},1.6],...],
//!    "robots":[[-1.4,...]]}}
//! {"t":0.004167,"hand":[0.41,-0.25,0.12],
//!  "objects":[{"object":"fan","position":[0.52,0.1,0.016]},...],
//!  "body":{"t":0.0,"keypoints":[[x,y,z],... six: hand, elbow, shoulder, neck, head, pelvis]},
//!  "robots":[{"robot":0,"vacuum_kpa":0.3,"status":"moving","phase":"approach"}],
//!  "events":[{"robot":0,"action":"fan","outcome":"placed","duration_s":2.1,"planned_s":1.9}],
//!  "answers":[{"query":"planned","robot":0,"action":"fan","planned_s":1.9},
//!             {"query":"dispatch","robot":0,"action":"fan","planned_s":1.9}]}
//! ```
//!
//! `hand` is the tracker's sample (x, y in the table plane, height), `objects` a camera frame
//! (absent between frames), `body` a skeleton frame that arrived this step, `robots` each
//! working robot's vacuum sensor and executor, `events` the robots' verdicts, `answers` what the
//! robots answered in this step. Every field but `t` and `hand` may be left out. A log of a
//! real cell may have no answers (`"answers":false`): the replay then asks the scene's own
//! robot model, planned from its home pose, and every start succeeds.

use std::io::BufRead;

use serde::{Deserialize, Serialize};
use tandem_sim::pick::{Phase, PickPlace};
use tandem_sim::world::{Vector3, World};
use tandem_task::ActionId;

use crate::calibrate::CalibrationSet;
use crate::controller::{RobotEvent, RobotOutcome};
use crate::decide::Decider;
use crate::perception::RobotReading;
use crate::perception::{BodyFrame, ExecutorStatus, HandSample, ObjectSighting, Percepts};
use crate::plan::Planner;
use crate::record::NoRecorder;
use crate::result::Dispatched;
use crate::robot_io::{Refusal, RobotIo};
use crate::safety::SafetyMode;
use crate::seeds::DecisionSeed;
use crate::setup::Setup;

/// The format's name and version, in every header.
pub const FORMAT: &str = "tandem-percepts";
/// Version 2 added the safety mode to the header, version 3 the earlier cycles' calibration
/// scores, version 4 the scores of the actions ahead and the plans' budgets, with the
/// person's scores in tenths of a second (version 3's were in units of their predictions'
/// spread, and are refused). Older logs without scores still replay.
pub const VERSION: u32 = 4;

/// The first line of a percept log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogHeader {
    pub format: String,
    pub version: u32,
    /// The scene file the log is of (relative paths: to the log's folder), and a digest of
    /// its bytes and of the human-model data it names (`tandem compare`'s `scene_fnv64`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene_fnv64: Option<String>,
    /// `robust`, `baseline`, `adaptive` or `human`.
    pub planner: String,
    /// The safety mode the decisions were made under (`ssm`, `pfl`, `off`): the planner's
    /// forecasts depend on it. Absent in logs of a real cell and of older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safety: Option<String>,
    pub replan_period_s: f64,
    /// The decision side's seed (its own stream: see `seeds`).
    pub decision_seed: u64,
    pub robots: usize,
    /// Whether the steps hold the robots' answers.
    pub answers: bool,
    /// The calibration scores of the line's earlier cycles the decision side started from
    /// (`None`: none, the first cycle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationSet>,
}

/// One object sighting, by the object's name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SightingLine {
    pub object: String,
    pub position: [f64; 3],
}

/// A skeleton frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyLine {
    pub t: f64,
    pub keypoints: [[f64; 3]; tandem_sim::body::Keypoints::COUNT],
}

/// A working robot's own sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReadingLine {
    pub robot: usize,
    pub vacuum_kpa: f64,
    /// `moving` (with `phase`: `approach`, `carry` or `retreat`), `at_grasp`, `done`,
    /// `halted`, `timed_out`, `effort_limited` (with `joint`).
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<String>,
}

/// A robot's verdict on its action.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventLine {
    pub robot: usize,
    pub action: String,
    /// `placed`, `missed`, `conflict`, `no_seal`, `dropped`, `timed_out`, `effort_limited`.
    pub outcome: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<String>,
    pub duration_s: f64,
    pub planned_s: f64,
}

/// A robot's answer to the decision side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "query", rename_all = "snake_case", deny_unknown_fields)]
pub enum AnswerLine {
    /// The planned length of an action (`null`: it cannot plan it).
    Planned {
        robot: usize,
        action: String,
        planned_s: Option<f64>,
    },
    /// A start: its planned length, or why it did not start.
    Dispatch {
        robot: usize,
        action: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        planned_s: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        refused: Option<Refusal>,
    },
}

/// One step of a percept log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogStep {
    pub t: f64,
    pub hand: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<Vec<SightingLine>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<BodyLine>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub robots: Vec<ReadingLine>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<EventLine>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub answers: Vec<AnswerLine>,
}

/// A whole log, as an episode writes it.
#[derive(Debug, Clone, PartialEq)]
pub struct PerceptLog {
    pub header: LogHeader,
    pub steps: Vec<LogStep>,
}

impl PerceptLog {
    /// The log as JSON Lines.
    pub fn to_json_lines(&self) -> String {
        let mut out = json(&self.header);
        out.push('\n');
        for s in &self.steps {
            out.push_str(&json(s));
            out.push('\n');
        }
        out
    }
}

/// A line of the log (plain data: serialising cannot fail).
fn json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}

/// What is wrong with a percept log, and on which line (1-based).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("percept log: {0}")]
    Io(#[from] std::io::Error),
    #[error("percept log line {line}: {message}")]
    Line { line: usize, message: String },
    #[error("percept log: empty (no header line)")]
    Empty,
}

fn bad(line: usize, message: impl Into<String>) -> ReplayError {
    ReplayError::Line {
        line,
        message: message.into(),
    }
}

/// Names to indices, for one scene.
struct Names<'a> {
    setup: &'a Setup,
}

impl Names<'_> {
    fn action(&self, name: &str, line: usize) -> Result<ActionId, ReplayError> {
        self.setup
            .tree
            .find(name)
            .ok_or_else(|| bad(line, format!("unknown action '{name}'")))
    }
    fn action_name(&self, a: ActionId) -> String {
        self.setup.tree.action(a).name.clone()
    }
    fn object(&self, name: &str, line: usize) -> Result<usize, ReplayError> {
        self.setup
            .scene
            .spec
            .objects
            .iter()
            .position(|o| o.name == name)
            .ok_or_else(|| bad(line, format!("unknown object '{name}'")))
    }
    fn robot(&self, r: usize, line: usize) -> Result<usize, ReplayError> {
        if r < self.setup.robots.len() {
            Ok(r)
        } else {
            Err(bad(
                line,
                format!("robot {r}: the scene has {}", self.setup.robots.len()),
            ))
        }
    }
}

/// The log line of one step.
pub(crate) fn step_line(
    setup: &Setup,
    percepts: &Percepts,
    events: &[RobotEvent],
    answers: Vec<AnswerLine>,
) -> LogStep {
    let names = Names { setup };
    let objects = &setup.scene.spec.objects;
    LogStep {
        t: percepts.hand.t,
        hand: [
            percepts.hand.position[0],
            percepts.hand.position[1],
            percepts.hand.height,
        ],
        objects: percepts.objects.as_ref().map(|s| {
            s.iter()
                .map(|x| SightingLine {
                    object: objects[x.object].name.clone(),
                    position: x.position,
                })
                .collect()
        }),
        body: percepts.body.map(|b| BodyLine {
            t: b.t,
            keypoints: b.keypoints,
        }),
        robots: percepts.robots.iter().map(reading_line).collect(),
        events: events
            .iter()
            .map(|e| EventLine {
                robot: e.robot,
                action: names.action_name(e.action),
                outcome: e.outcome.name().into(),
                joint: match &e.outcome {
                    RobotOutcome::EffortLimited { joint } => Some(joint.clone()),
                    _ => None,
                },
                duration_s: e.duration_s,
                planned_s: e.planned_s,
            })
            .collect(),
        answers,
    }
}

fn reading_line(r: &RobotReading) -> ReadingLine {
    let (status, phase, joint) = match &r.status {
        ExecutorStatus::Moving(p) => ("moving", Some(phase_name(*p).to_string()), None),
        ExecutorStatus::AtGrasp => ("at_grasp", None, None),
        ExecutorStatus::Done => ("done", None, None),
        ExecutorStatus::Halted => ("halted", None, None),
        ExecutorStatus::TimedOut => ("timed_out", None, None),
        ExecutorStatus::EffortLimited { joint } => ("effort_limited", None, Some(joint.clone())),
    };
    ReadingLine {
        robot: r.robot,
        vacuum_kpa: r.vacuum_kpa,
        status: status.into(),
        phase,
        joint,
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Approach => "approach",
        Phase::Carry => "carry",
        Phase::Retreat => "retreat",
    }
}

/// The joint an `effort_limited` names.
fn joint(joint: &Option<String>, line: usize) -> Result<String, ReplayError> {
    joint
        .clone()
        .ok_or_else(|| bad(line, "'effort_limited' without 'joint'"))
}

fn outcome(e: &EventLine, line: usize) -> Result<RobotOutcome, ReplayError> {
    if !(e.duration_s.is_finite() && e.duration_s >= 0.0 && e.planned_s.is_finite()) {
        return Err(bad(
            line,
            format!(
                "event of '{}': duration_s {} and planned_s {} must be finite, the duration \
                 not negative",
                e.action, e.duration_s, e.planned_s
            ),
        ));
    }
    Ok(match e.outcome.as_str() {
        "placed" => RobotOutcome::Placed,
        "missed" => RobotOutcome::Missed,
        "conflict" => RobotOutcome::Conflict,
        "no_seal" => RobotOutcome::NoSeal,
        "dropped" => RobotOutcome::Dropped,
        "timed_out" => RobotOutcome::TimedOut,
        "effort_limited" => RobotOutcome::EffortLimited {
            joint: joint(&e.joint, line)?,
        },
        other => return Err(bad(line, format!("unknown outcome '{other}'"))),
    })
}

fn status(r: &ReadingLine, line: usize) -> Result<ExecutorStatus, ReplayError> {
    Ok(match r.status.as_str() {
        "moving" => {
            let name = r
                .phase
                .as_deref()
                .ok_or_else(|| bad(line, "status 'moving' without 'phase'"))?;
            let phase = [Phase::Approach, Phase::Carry, Phase::Retreat]
                .into_iter()
                .find(|p| phase_name(*p) == name)
                .ok_or_else(|| bad(line, format!("unknown phase '{name}'")))?;
            ExecutorStatus::Moving(phase)
        }
        "at_grasp" => ExecutorStatus::AtGrasp,
        "done" => ExecutorStatus::Done,
        "halted" => ExecutorStatus::Halted,
        "timed_out" => ExecutorStatus::TimedOut,
        "effort_limited" => ExecutorStatus::EffortLimited {
            joint: joint(&r.joint, line)?,
        },
        other => return Err(bad(line, format!("unknown status '{other}'"))),
    })
}

/// A step line back as percepts and verdicts (names checked against the scene).
fn percepts_of(
    s: &LogStep,
    names: &Names,
    line: usize,
) -> Result<(Percepts, Vec<RobotEvent>), ReplayError> {
    let objects = match &s.objects {
        None => None,
        Some(list) => {
            let frame = list
                .iter()
                .map(|x| {
                    Ok(ObjectSighting {
                        object: names.object(&x.object, line)?,
                        position: x.position,
                    })
                })
                .collect::<Result<Vec<_>, ReplayError>>()?;
            if let Some(twice) = frame
                .iter()
                .enumerate()
                .find(|(i, x)| frame[..*i].iter().any(|y| y.object == x.object))
            {
                let name = &list[twice.0].object;
                return Err(bad(
                    line,
                    format!("object '{name}' seen twice in one frame"),
                ));
            }
            Some(frame)
        }
    };
    if let Some(b) = &s.body {
        if b.t > s.t {
            return Err(bad(
                line,
                format!(
                    "body frame captured at {} after the step's time {}",
                    b.t, s.t
                ),
            ));
        }
    }
    for a in &s.answers {
        if let AnswerLine::Dispatch {
            planned_s, refused, ..
        } = a
        {
            if planned_s.is_some() == refused.is_some() {
                return Err(bad(
                    line,
                    "a dispatch answer needs exactly one of 'planned_s' and 'refused'",
                ));
            }
        }
    }
    let robots = s
        .robots
        .iter()
        .map(|r| {
            Ok(RobotReading {
                robot: names.robot(r.robot, line)?,
                vacuum_kpa: r.vacuum_kpa,
                status: status(r, line)?,
            })
        })
        .collect::<Result<Vec<_>, ReplayError>>()?;
    let events = s
        .events
        .iter()
        .map(|e| {
            Ok(RobotEvent {
                t: s.t,
                robot: names.robot(e.robot, line)?,
                action: names.action(&e.action, line)?,
                outcome: outcome(e, line)?,
                duration_s: e.duration_s,
                planned_s: e.planned_s,
            })
        })
        .collect::<Result<Vec<_>, ReplayError>>()?;
    let percepts = Percepts {
        hand: HandSample {
            t: s.t,
            position: [s.hand[0], s.hand[1]],
            height: s.hand[2],
        },
        objects,
        robots,
        body: s.body.as_ref().map(|b| BodyFrame {
            t: b.t,
            keypoints: b.keypoints,
        }),
        contact_sensed: vec![false; names.setup.robots.len()],
    };
    Ok((percepts, events))
}

/// A [`RobotIo`] that records what the robots answered, for the log.
pub(crate) struct Recording<'x> {
    pub inner: &'x mut dyn RobotIo,
    pub setup: &'x Setup,
    pub answers: Vec<AnswerLine>,
}

impl RobotIo for Recording<'_> {
    fn planned(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64> {
        let planned_s = self.inner.planned(r, a, seen);
        self.answers.push(AnswerLine::Planned {
            robot: r,
            action: self.setup.tree.action(a).name.clone(),
            planned_s,
        });
        planned_s
    }
    fn dispatch(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Result<f64, Refusal> {
        let result = self.inner.dispatch(r, a, seen);
        self.answers.push(AnswerLine::Dispatch {
            robot: r,
            action: self.setup.tree.action(a).name.clone(),
            planned_s: result.as_ref().ok().copied(),
            refused: result.as_ref().err().cloned(),
        });
        result
    }
}

/// The logged answers of one step, handed out in the order they were asked; a question the
/// log did not answer is a divergence.
struct Logged<'x> {
    names: &'x Names<'x>,
    answers: std::collections::VecDeque<AnswerLine>,
    line: usize,
    diverged: Option<ReplayError>,
}

impl Logged<'_> {
    fn next(&mut self, query: &str, r: usize, a: ActionId) -> Option<AnswerLine> {
        let action = self.names.action_name(a);
        let answer = self.answers.pop_front();
        let matches = match &answer {
            Some(AnswerLine::Planned {
                robot, action: x, ..
            }) => query == "planned" && *robot == r && *x == action,
            Some(AnswerLine::Dispatch {
                robot, action: x, ..
            }) => query == "dispatch" && *robot == r && *x == action,
            None => false,
        };
        if !matches && self.diverged.is_none() {
            self.diverged = Some(bad(
                self.line,
                format!(
                    "the decisions diverge from the log: asked '{query}' of robot {r} for \
                     '{action}', the log answers {answer:?}"
                ),
            ));
        }
        answer.filter(|_| matches)
    }
}

impl RobotIo for Logged<'_> {
    fn planned(&mut self, r: usize, a: ActionId, _seen: &[[f64; 3]]) -> Option<f64> {
        match self.next("planned", r, a) {
            Some(AnswerLine::Planned { planned_s, .. }) => planned_s,
            _ => None,
        }
    }
    fn dispatch(&mut self, r: usize, a: ActionId, _seen: &[[f64; 3]]) -> Result<f64, Refusal> {
        match self.next("dispatch", r, a) {
            Some(AnswerLine::Dispatch {
                planned_s: Some(s), ..
            }) => Ok(s),
            Some(AnswerLine::Dispatch {
                refused: Some(r), ..
            }) => Err(r),
            _ => Err(Refusal::Unplannable),
        }
    }
}

/// For a log without answers: the scene's own robot model, planned from its home pose; every
/// start succeeds (what the real robot did is in the log's events).
struct Model<'x> {
    setup: &'x Setup,
    world: World,
}

impl RobotIo for Model<'_> {
    fn planned(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64> {
        let l = &self.setup.layout;
        let seen: Vec<Vector3> = seen
            .iter()
            .map(|p| Vector3::new(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect();
        let home = self.world.arms[r].joint_positions(&self.world.multibody_joints);
        PickPlace::plan_from(&self.world, r, &home, l.object[a.0], &l.area[a.0], &seen)
            .ok()
            .map(|p| p.planned_s() as f64)
    }
    fn dispatch(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Result<f64, Refusal> {
        self.planned(r, a, seen).ok_or(Refusal::Unplannable)
    }
}

/// What a replay decided, and what its belief predicted of the human against what the log
/// then showed.
#[derive(Debug, Clone, PartialEq)]
pub struct Replayed {
    pub header: LogHeader,
    pub steps: usize,
    pub dispatched: Vec<Dispatched>,
    pub predictions: Vec<Predicted>,
}

/// One prediction of when the human's current action ends, and when the log shows it ended
/// (the belief saw it finished; `None`: it never did).
#[derive(Debug, Clone, PartialEq)]
pub struct Predicted {
    pub t: f64,
    pub action: ActionId,
    pub end_s: f64,
    pub sigma_s: f64,
    pub seen_end_s: Option<f64>,
}

fn scored(d: &Decider) -> Vec<Predicted> {
    d.predictions()
        .iter()
        .map(|&(t, action, remaining_s, sigma_s, _)| Predicted {
            t,
            action,
            end_s: t + remaining_s,
            sigma_s,
            seen_end_s: d
                .human_finished()
                .iter()
                .find(|(e, a)| *a == action && *e >= t)
                .map(|(e, _)| *e),
        })
        .collect()
}

/// The header of a percept log (its first line).
pub fn read_header(log: impl BufRead) -> Result<LogHeader, ReplayError> {
    let Some(line) = log.lines().next() else {
        return Err(ReplayError::Empty);
    };
    serde_json::from_str(&line?).map_err(|e| bad(1, format!("header: {e}")))
}

/// Runs the decision side on a percept log of a scene.
pub fn replay(setup: &Setup, log: impl BufRead) -> Result<Replayed, ReplayError> {
    replay_recorded(setup, log, &mut NoRecorder)
}

/// [`replay`], showing the decision side's plans and log lines to `recorder`.
pub fn replay_recorded(
    setup: &Setup,
    log: impl BufRead,
    recorder: &mut dyn crate::record::Recorder,
) -> Result<Replayed, ReplayError> {
    let names = Names { setup };
    let mut lines = log.lines().enumerate();
    let header = match lines.next() {
        None => return Err(ReplayError::Empty),
        Some((_, line)) => parse_header(&line?, setup)?,
    };
    let planner = Planner::named(&header.planner)
        .ok_or_else(|| bad(1, format!("unknown planner '{}'", header.planner)))?;
    let seed = DecisionSeed::from_log(header.decision_seed);
    let earlier = header.calibration.clone().unwrap_or_default();
    let mut decider = Decider::new(setup, planner, header.replan_period_s, seed, &earlier);
    let mut model = if header.answers {
        None
    } else {
        let world = setup
            .world()
            .map_err(|e| bad(1, format!("the scene's world: {e}")))?;
        Some(Model { setup, world })
    };
    let mut last_t = f64::NEG_INFINITY;
    let mut steps = 0;
    for (i, line) in lines {
        let n = i + 1;
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let step: LogStep = serde_json::from_str(&line).map_err(|e| bad(n, e.to_string()))?;
        if step.t.is_nan() || step.t < 0.0 {
            return Err(bad(n, format!("time {} is negative", step.t)));
        }
        if !step.t.is_finite() || step.t <= last_t {
            return Err(bad(
                n,
                format!(
                    "time {} does not follow {} (steps in time order)",
                    step.t, last_t
                ),
            ));
        }
        last_t = step.t;
        let (percepts, events) = percepts_of(&step, &names, n)?;
        match model.as_mut() {
            Some(_) if !step.answers.is_empty() => {
                return Err(bad(n, "answers in a log whose header says it has none"));
            }
            Some(m) => decider.step(&percepts, &events, m, recorder),
            None => {
                let mut io = Logged {
                    names: &names,
                    answers: step.answers.iter().cloned().collect(),
                    line: n,
                    diverged: None,
                };
                decider.step(&percepts, &events, &mut io, recorder);
                if let Some(e) = io.diverged {
                    return Err(e);
                }
                if let Some(left) = io.answers.front() {
                    return Err(bad(
                        n,
                        format!("the decisions diverge from the log: unasked answer {left:?}"),
                    ));
                }
            }
        }
        steps += 1;
    }
    Ok(Replayed {
        header,
        steps,
        dispatched: decider.dispatched().to_vec(),
        predictions: scored(&decider),
    })
}

fn parse_header(line: &str, setup: &Setup) -> Result<LogHeader, ReplayError> {
    let header: LogHeader =
        serde_json::from_str(line).map_err(|e| bad(1, format!("header: {e}")))?;
    if header.format != FORMAT || !(1..=VERSION).contains(&header.version) {
        return Err(bad(
            1,
            format!(
                "header: format '{}' version {}, expected '{FORMAT}' version 1 to {VERSION}",
                header.format, header.version
            ),
        ));
    }
    if header.robots != setup.robots.len() {
        return Err(bad(
            1,
            format!(
                "header: {} robots, the scene has {}",
                header.robots,
                setup.robots.len()
            ),
        ));
    }
    if header.replan_period_s.is_nan() || header.replan_period_s <= 0.0 {
        return Err(bad(1, "header: replan_period_s must be positive"));
    }
    if let Some(c) = header.calibration.as_ref() {
        if header.version < 4 && !c.person.is_empty() {
            return Err(bad(
                1,
                format!(
                    "header: version {}'s calibration scores of the person are in units of \
                     their spread, version {VERSION} scores in tenths of a second; record the \
                     log again",
                    header.version
                ),
            ));
        }
        if c.robots.len() > header.robots {
            return Err(bad(
                1,
                format!(
                    "header: calibration scores for {} robots, the log has {}",
                    c.robots.len(),
                    header.robots
                ),
            ));
        }
    }
    if let Some(mode) = &header.safety {
        let Some(m) = SafetyMode::named(mode) else {
            return Err(bad(1, format!("header: unknown safety mode '{mode}'")));
        };
        if m != setup.safety.mode {
            return Err(bad(
                1,
                format!(
                    "header: the log was made under safety '{mode}', the scene runs '{}' \
                     (replay it under '{mode}')",
                    setup.safety.mode.name()
                ),
            ));
        }
    }
    Ok(header)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::ChaCha8Rng;
    use rand::{Rng, SeedableRng};

    /// A log's floats come back bit for bit (the replay's decisions depend on them): the
    /// shortest representation serde_json writes, parsed with `float_roundtrip`.
    #[test]
    fn a_logs_floats_parse_back_to_the_same_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            // Uniform in [−10, 10) with every mantissa bit random.
            let mut v = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0;
            let step = LogStep {
                t: v(),
                hand: [v(), -v(), v() * 1e-3],
                objects: None,
                body: None,
                robots: Vec::new(),
                events: Vec::new(),
                answers: vec![AnswerLine::Planned {
                    robot: 0,
                    action: "fan".into(),
                    planned_s: Some(v()),
                }],
            };
            let back: LogStep = serde_json::from_str(&json(&step)).unwrap();
            assert_eq!(back, step);
            let bits = |s: &LogStep| s.hand.map(f64::to_bits);
            assert_eq!(bits(&back), bits(&step));
        }
    }
}
