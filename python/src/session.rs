//! An episode stepped from Python, one decision point at a time (what the Gymnasium
//! environment is built on).
//!
//! The episode runs in a thread of its own with a [`Policy`] that hands each decision point to
//! Python and waits for the answer, so the loop stays the one every episode runs
//! (`tandem_cosim::run_with_policy`). The two sides take turns through rendezvous channels:
//! only one of them computes at a time, and the episode is the same for the same seed and
//! answers. Dropping the session (or a new `reset`) answers `Stop`, and the thread ends.
//! The session is a mutable Python object: a second Python thread that touches it while
//! `choose` waits gets pyo3's "already borrowed" error, not a deadlock.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tandem_cosim::{BeliefState, Choice, DecisionPoint, EpisodeConfig, NoRecorder, Policy, Setup};
use tandem_task::{ActionId, ActionState, Agent};

use crate::{Episode, TandemError};

/// What the episode's thread tells Python.
enum Event {
    Point(DecisionPoint),
    /// The episode ended at `t`, the decision side knowing `state` then.
    Ended(f64, BeliefState),
    Done(Result<Episode, String>),
}

/// The policy on the episode's side: each point goes to Python, the answer comes back.
struct Relay {
    events: SyncSender<Event>,
    answers: Receiver<Choice>,
}

impl Policy for Relay {
    fn choose(&mut self, point: &DecisionPoint) -> Choice {
        if self.events.send(Event::Point(point.clone())).is_err() {
            return Choice::Stop;
        }
        self.answers.recv().unwrap_or(Choice::Stop)
    }

    fn ended(&mut self, t: f64, state: &BeliefState) {
        let _ = self.events.send(Event::Ended(t, state.clone()));
    }
}

struct Channels {
    events: Receiver<Event>,
    answers: SyncSender<Choice>,
    /// The point waiting for an answer; at the end, what the decision side knew then, and the
    /// episode.
    point: Option<DecisionPoint>,
    last: Option<(f64, BeliefState)>,
    done: Option<Episode>,
}

/// One episode stepped decision point by decision point: `point` is the one waiting for an
/// answer (None once the episode is over), `choose` answers it.
#[pyclass(module = "tandem")]
pub struct Session {
    // A mutex only so that the class is `Sync`, as pyo3 asks; pyo3's borrow flag is what
    // keeps two Python threads apart.
    channels: Mutex<Channels>,
}

impl Session {
    /// Starts the episode in its thread and waits for its first decision point.
    pub fn start(py: Python<'_>, setup: Arc<Setup>, cfg: EpisodeConfig) -> PyResult<Session> {
        let (event_tx, events) = sync_channel(0);
        let (answers, answer_rx) = sync_channel(0);
        std::thread::spawn(move || {
            let mut relay = Relay {
                events: event_tx.clone(),
                answers: answer_rx,
            };
            let run = catch_unwind(AssertUnwindSafe(|| {
                tandem_cosim::run_with_policy(&setup, &cfg, &mut relay, &mut NoRecorder)
            }));
            let r = match run {
                Ok(r) => r
                    .map_err(|e| e.to_string())
                    .and_then(|r| Episode::of(&r, &setup).map_err(|e| e.to_string())),
                Err(panic) => Err(format!(
                    "the episode failed: {}",
                    panic
                        .downcast_ref::<String>()
                        .map(String::as_str)
                        .or_else(|| panic.downcast_ref::<&str>().copied())
                        .unwrap_or("a panic")
                )),
            };
            let _ = event_tx.send(Event::Done(r));
        });
        let mut channels = Channels {
            events,
            answers,
            point: None,
            last: None,
            done: None,
        };
        py.detach(|| next(&mut channels))?;
        Ok(Session {
            channels: Mutex::new(channels),
        })
    }
}

/// Waits for the episode's next decision point, or its end.
fn next(c: &mut Channels) -> PyResult<()> {
    c.point = None;
    let gone = || TandemError::new_err("the episode's thread ended unexpectedly");
    loop {
        match c.events.recv().map_err(|_| gone())? {
            Event::Point(p) => {
                c.point = Some(p);
                return Ok(());
            }
            Event::Ended(t, state) => c.last = Some((t, state)),
            Event::Done(Ok(e)) => {
                c.done = Some(e);
                return Ok(());
            }
            Event::Done(Err(e)) => return Err(TandemError::new_err(e)),
        }
    }
}

#[pymethods]
impl Session {
    /// The decision point waiting for an answer, as a dict (None once the episode is over):
    /// `t`, `robot`, `options` and `planned` (action indices), and the belief's `state`:
    /// each action's `actions` state (`"pending"`, `"human"`, `"robot0"`…, `"done"`), whether
    /// it is `enabled`, the person's believed action and remaining seconds (`human`), and each
    /// robot's action under way and remaining seconds (`robots`).
    #[getter]
    fn point<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let c = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        c.point.as_ref().map(|p| point_dict(py, p)).transpose()
    }

    /// Answers the waiting point: start action `action` (an index; one of the options, else
    /// the robot waits), or wait (None), or end the episode (`stop=True`); then waits for the
    /// next point.
    #[pyo3(signature = (action, stop = false))]
    fn choose(&mut self, py: Python<'_>, action: Option<usize>, stop: bool) -> PyResult<()> {
        let c = self.channels.get_mut().unwrap_or_else(|p| p.into_inner());
        if c.point.is_none() {
            return Err(TandemError::new_err(
                "the episode is over: nothing to choose",
            ));
        }
        let choice = match (stop, action) {
            (true, _) => Choice::Stop,
            (false, Some(a)) => Choice::Start(ActionId(a)),
            (false, None) => Choice::Wait,
        };
        c.point = None;
        py.detach(|| {
            c.answers
                .send(choice)
                .map_err(|_| TandemError::new_err("the episode's thread ended unexpectedly"))?;
            next(c)
        })
    }

    /// Once the episode is over: when it ended and what the decision side knew then (the
    /// `state` of a point: the last thing the robot's side saw); None before.
    #[getter]
    fn end<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let c = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        let Some((t, state)) = &c.last else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("t", *t)?;
        d.set_item("state", state_dict(py, state)?)?;
        Ok(Some(d))
    }

    /// The episode, once it is over (None before).
    #[getter]
    fn episode(&self) -> Option<Episode> {
        let c = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        c.done.clone()
    }
}

fn state_name(s: ActionState) -> String {
    match s {
        ActionState::Pending => "pending".into(),
        ActionState::InProgress(Agent::Human) => "human".into(),
        ActionState::InProgress(robot) => robot.to_string(),
        ActionState::Done(_) => "done".into(),
    }
}

fn point_dict<'py>(py: Python<'py>, p: &DecisionPoint) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", p.t)?;
    d.set_item("robot", p.robot)?;
    d.set_item("options", p.options.iter().map(|a| a.0).collect::<Vec<_>>())?;
    d.set_item("planned", p.planned.map(|a| a.0))?;
    d.set_item("state", state_dict(py, &p.state)?)?;
    Ok(d)
}

fn state_dict<'py>(py: Python<'py>, s: &BeliefState) -> PyResult<Bound<'py, PyDict>> {
    let state = PyDict::new(py);
    state.set_item(
        "actions",
        s.actions.iter().map(|a| state_name(*a)).collect::<Vec<_>>(),
    )?;
    state.set_item("enabled", s.enabled.clone())?;
    state.set_item("human", s.human.map(|(a, r)| (a.0, r)))?;
    state.set_item(
        "robots",
        s.robots
            .iter()
            .map(|b| b.map(|(a, r)| (a.0, r)))
            .collect::<Vec<_>>(),
    )?;
    Ok(state)
}
