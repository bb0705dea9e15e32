//! What the safety layer will cost: each robot action's duration beside the person, forecast
//! before it starts.
//!
//! The robot's planner knows its own motion (IK and the time law from its home pose, the parts
//! where the scene puts them), the rule its safety monitor follows, and the person's nominal
//! motion: the model fitted to the demonstrations (β nominal), with the body model of the
//! scene around the hand. A forecast plays the two side by side with no physics, every
//! [`STEP_S`]: the arm advances along its path at the override the monitor's rule settles at
//! for the predicted separations ([`SafetyMonitor::steady_override`]), no faster than the
//! override may fall (the arm's braking) or rise (the resume); capsules that touch are a
//! contact, which stops the arm until every region is `release_m` away, as the monitor's latch
//! does; an arm held at override 0 longer than the executor's limit gives the action up, and
//! the forecast says so (`None`).
//!
//! What is forecast, per robot action: how long it takes beside the person at rest, and how
//! fast it progresses (path seconds per second) while the person does action i at a tempo of
//! [`TEMPOS`] (β's time scale: 2 is twice as slow), both starting together. An action the arm
//! would give up beside i progresses at 0.
//!
//! At a plan, a robot action's duration is composed from those along the person's timeline as
//! the planner sees it ([`Forecast::factor`]): the rest of the current action, then every
//! other action of the horizon the person can do, in order (the person keeps working while the
//! robot works: the interference is counted whoever the plan gives those actions to, which is
//! conservative when the robots take several), then rest. The composition takes each rate as
//! the same wherever the arm is on its path.
//!
//! The forecast is a factor on the planned motion (forecast / planned), so that the robot's
//! learned correction ([`crate::timing`]) applies to what the forecast leaves out.

use std::sync::{Arc, OnceLock};
use tandem_human::model::{dwell_under, Beta, Stroke, DEFAULT_TOLERANCE_M};
use tandem_sim::body::Region;
use tandem_sim::capsule::Capsule;
use tandem_sim::clearance::sweep;
use tandem_sim::clearance::PathPoint;
use tandem_sim::drive::SphereMotion;
use tandem_sim::pick::{PickPlace, TimedPoint, HELD_PROGRESS_S, STOPPED_LIMIT};
use tandem_sim::world::{Vector3, World};

use tandem_task::ActionId;

use crate::monitor::SafetyMonitor;
use crate::safety::SafetyMode;
use crate::setup::{CosimError, Setup};

/// The forecast's time step, s.
pub const STEP_S: f64 = 1.0 / 60.0;
/// The person's tempos forecast (β's time scale).
pub const TEMPOS: [f64; 3] = [1.0, 2.0, 3.0];
/// How high the hand carries a part over where it took it, m, and how long it takes to set
/// it down, s.
const CARRY_CLEARANCE_M: f32 = 0.06;
const SET_DOWN_S: f64 = crate::belief::RELEASE_PRIOR_S;
/// No forecast plays longer than this, s (an action that would take longer is given up).
const LONGEST_S: f64 = 60.0;
/// The arm's velocity at full speed: its capsules' motion over this long at the peak joint
/// velocities of the present segment and of the next (the monitor's V_i), s.
const NUDGE_S: f32 = 0.01;

/// A stretch of the person's timeline beside a robot action: `action` (at `tempo`) or rest
/// (`None`), for `seconds`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stretch {
    pub action: Option<ActionId>,
    pub tempo: f64,
    pub seconds: f64,
}

/// What is forecast of one robot action.
#[derive(Debug, Clone)]
struct ActionForecast {
    planned_s: f64,
    /// Its duration beside the person at rest, s (`None`: it would give up).
    at_rest_s: Option<f64>,
    /// Per person's action, per tempo: path seconds per second.
    rates: Vec<[f64; TEMPOS.len()]>,
}

/// Where an arm starts an action: its home pose, or where its motion for an action ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmStart {
    Home,
    After(ActionId),
}

/// Tests: a forecast given by hand: the planned motion, its duration at rest, and the rates
/// beside each of the person's actions at each tempo.
#[cfg(test)]
pub(crate) type GivenForecast = (f64, Option<f64>, Vec<[f64; TEMPOS.len()]>);

/// The forecasts of a scene under its safety mode.
#[derive(Debug, Clone, Default)]
pub struct Forecast {
    /// Per robot, per start ([`ArmStart::Home`], then after each action), per action (none
    /// where the robot cannot do it, or the mode is off). Those from home are made with the
    /// forecast; the others on first use, from the forecast's own copy of the scene, so which
    /// thread of a sweep makes one first changes nothing.
    actions: Vec<Vec<Vec<OnceLock<Option<ActionForecast>>>>>,
    /// What forecasts are made from (absent with no safety layer).
    sources: Option<Arc<Sources>>,
}

/// What forecasts are made from: the scene as it was when the forecast was made, a world to
/// plan the arm's motions in, the person as forecast, and where each arm's motion for each
/// action ends (from home).
struct Sources {
    setup: Setup,
    world: World,
    person: Person,
    monitors: Vec<SafetyMonitor>,
    ends: Vec<Vec<Option<Vec<f32>>>>,
}

/// The person as forecast: at rest, and doing each action at each tempo.
struct Person {
    resting: PersonSamples,
    doing: Vec<Vec<PersonSamples>>,
}

impl std::fmt::Debug for Sources {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Sources { .. }")
    }
}

impl Forecast {
    /// No safety layer: every factor is 1.
    pub fn none() -> Forecast {
        Forecast::default()
    }

    /// Tests: one robot whose actions from home have the forecasts given, none elsewhere.
    #[cfg(test)]
    pub(crate) fn from_home(actions: Vec<Option<GivenForecast>>) -> Forecast {
        let cells = actions
            .into_iter()
            .map(|a| {
                let cell = OnceLock::new();
                let _ = cell.set(a.map(|(planned_s, at_rest_s, rates)| ActionForecast {
                    planned_s,
                    at_rest_s,
                    rates,
                }));
                cell
            })
            .collect();
        Forecast {
            actions: vec![vec![cells]],
            sources: None,
        }
    }

    /// Forecasts every robot action of `setup` from home at rest and beside each action at
    /// each tempo, under its safety mode.
    pub fn new(setup: &Setup) -> Result<Forecast, CosimError> {
        if setup.safety.mode == SafetyMode::Off {
            return Ok(Forecast::none());
        }
        let world = setup.world()?;
        let person = Person {
            resting: PersonPath::resting(setup).sampled(setup),
            doing: setup
                .tree
                .ids()
                .map(|a| {
                    Vec::from(TEMPOS.map(|tempo| PersonPath::doing(setup, a, tempo).sampled(setup)))
                })
                .collect(),
        };
        let robots = setup.robots.len();
        let monitors: Vec<SafetyMonitor> = (0..robots)
            .map(|r| setup.monitor(r, 1.0 / setup.scene.spec.physics.rate_hz))
            .collect();
        let n = setup.tree.len();
        let mut actions: Vec<Vec<Vec<OnceLock<Option<ActionForecast>>>>> = (0..robots)
            .map(|_| {
                (0..=n)
                    .map(|_| (0..n).map(|_| OnceLock::new()).collect())
                    .collect()
            })
            .collect();
        let mut ends = vec![vec![None; n]; robots];
        for (r, (cells, ends)) in actions.iter_mut().zip(&mut ends).enumerate() {
            for a in setup.tree.ids() {
                let path = ArmPath::plan(setup, &world, r, a, None);
                ends[a.0] = path.as_ref().and_then(|p| p.end_q.clone());
                let forecast = path.map(|p| p.forecast(&person, &monitors[r]));
                let _ = cells[0][a.0].set(forecast);
            }
        }
        let mut own = setup.clone();
        own.forecast = Arc::new(Forecast::none());
        Ok(Forecast {
            actions,
            sources: Some(Arc::new(Sources {
                setup: own,
                world,
                person,
                monitors,
                ends,
            })),
        })
    }

    /// Robot `r`'s forecast for `a` from `start`, made now if it is the first time; from
    /// home where the motion from `start` cannot be planned.
    fn action(&self, r: usize, start: ArmStart, a: ActionId) -> Option<&ActionForecast> {
        let cells = self.actions.get(r)?;
        let home = || cells.first()?.get(a.0)?.get()?.as_ref();
        let ArmStart::After(b) = start else {
            return home();
        };
        let sources = self.sources.as_ref()?;
        let after = cells.get(b.0 + 1)?.get(a.0)?.get_or_init(|| {
            let from = sources.ends.get(r)?.get(b.0)?.as_deref()?;
            let path = ArmPath::plan(&sources.setup, &sources.world, r, a, Some(from))?;
            Some(path.forecast(&sources.person, &sources.monitors[r]))
        });
        after.as_ref().or_else(home)
    }

    /// The factor on robot `r`'s planned motion for action `a` started now from `start`
    /// beside the person's `timeline` (then rest): 1 where nothing is forecast, `None` where
    /// the arm would give the action up.
    pub fn factor(
        &self,
        r: usize,
        start: ArmStart,
        a: ActionId,
        timeline: &[Stretch],
    ) -> Option<f64> {
        match self.action(r, start, a) {
            Some(f) => f.factor(timeline),
            None => Some(1.0),
        }
    }
}

impl ActionForecast {
    /// The factor on the planned motion beside the person's `timeline` (then rest); `None`
    /// where the arm would give the action up.
    fn factor(&self, timeline: &[Stretch]) -> Option<f64> {
        let f = self;
        let (mut t, mut done, mut held_s) = (0.0, 0.0, 0.0);
        for s in timeline {
            let rate = match s.action {
                Some(i) => f.rates.get(i.0).map_or(1.0, |r| rate_at(r, s.tempo)),
                None => f.at_rest_s.map_or(0.0, |d| f.planned_s / d),
            };
            // Held back across stretches one after another (slower on average than the
            // executor's progress rule allows), the arm gives up as one held so long.
            let held_back = rate * (STOPPED_LIMIT as f64) < HELD_PROGRESS_S as f64;
            held_s = if held_back { held_s + s.seconds } else { 0.0 };
            if held_s > STOPPED_LIMIT as f64 {
                return None;
            }
            if done + rate * s.seconds >= f.planned_s {
                return Some((t + (f.planned_s - done) / rate) / f.planned_s);
            }
            done += rate * s.seconds;
            t += s.seconds;
        }
        let rest_s = f.at_rest_s?;
        Some((t + (f.planned_s - done) * rest_s / f.planned_s) / f.planned_s)
    }
}

/// A rate at `tempo`, linear between the grid's tempos, the edge's beyond.
fn rate_at(rates: &[f64; TEMPOS.len()], tempo: f64) -> f64 {
    let last = TEMPOS.len() - 1;
    if tempo <= TEMPOS[0] {
        return rates[0];
    }
    if tempo >= TEMPOS[last] {
        return rates[last];
    }
    let i = TEMPOS.iter().rposition(|t| *t <= tempo).unwrap_or(0);
    let u = (tempo - TEMPOS[i]) / (TEMPOS[i + 1] - TEMPOS[i]);
    rates[i] * (1.0 - u) + rates[i + 1] * u
}

/// A planned robot motion at full speed, sampled every [`STEP_S`] of its clock.
struct ArmPath {
    /// The joints where it ends.
    end_q: Option<Vec<f32>>,
    planned_s: f64,
    /// Each sample's time on the motion's clock, s.
    times: Vec<f64>,
    /// Per sample: the capsules (the arm's, then the part it carries), and spheres at each
    /// capsule end moving as the present segment's peak and the next's would move them.
    capsules: Vec<Vec<Capsule>>,
    motions: Vec<Vec<SphereMotion>>,
    payload_kg: Vec<f64>,
}

impl ArmPath {
    /// Robot `r`'s motion for `a` from joints `from` (its home pose if `None`) with every part
    /// where the scene puts it; `None` where it cannot do `a` or cannot plan it.
    fn plan(
        setup: &Setup,
        world: &World,
        r: usize,
        a: ActionId,
        from: Option<&[f32]>,
    ) -> Option<ArmPath> {
        if !setup.tree.action(a).capability.robot {
            return None;
        }
        let l = &setup.layout;
        // The parts where the scene puts them: the planner's model, not a world's state.
        let seen: Vec<Vector3> = setup
            .objects_at_start()
            .iter()
            .map(|p| Vector3::new(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect();
        let pick = match from {
            None => PickPlace::plan(world, r, l.object[a.0], &l.area[a.0], &seen),
            Some(q) => PickPlace::plan_from(world, r, q, l.object[a.0], &l.area[a.0], &seen),
        }
        .ok()?;
        let timed = pick.timed_path(STEP_S as f32);
        let at = |q: Vec<f32>, p: &PathPoint| {
            (
                0,
                PathPoint {
                    q,
                    carrying: p.carrying,
                },
            )
        };
        let points: Vec<_> = timed
            .iter()
            .map(|p| at(p.point.q.clone(), &p.point))
            .collect();
        let swept = sweep(world, r, &points);
        let capsules: Vec<Vec<Capsule>> = (0..swept.len()).map(|i| swept.capsules(i)).collect();
        // The capsules moved a little along the segment's peak joint velocities, and the next
        // segment's: each capsule end's velocity at full speed, as the monitor takes it.
        let nudged = |peak: &dyn Fn(&TimedPoint) -> Option<Vec<f32>>| -> Vec<Vec<Capsule>> {
            let moved: Vec<_> = timed
                .iter()
                .map(|p| {
                    let v = peak(p).unwrap_or_else(|| vec![0.0; p.point.q.len()]);
                    let q = p
                        .point
                        .q
                        .iter()
                        .zip(&v)
                        .map(|(q, v)| q + v * NUDGE_S)
                        .collect();
                    at(q, &p.point)
                })
                .collect();
            let s = sweep(world, r, &moved);
            (0..s.len()).map(|i| s.capsules(i)).collect()
        };
        let this = nudged(&|p| Some(p.peak_velocity.clone()));
        let next = nudged(&|p| p.next_peak_velocity.clone());
        let motions = capsules
            .iter()
            .zip(this.iter().zip(&next))
            .map(|(now, (a, b))| {
                sphere_motions(now, a)
                    .chain(sphere_motions(now, b))
                    .collect()
            })
            .collect();
        let mass = setup.scene.spec.objects[l.object[a.0]].mass;
        let payload_kg = timed
            .iter()
            .map(|p| {
                if p.point.carrying.is_some() {
                    mass
                } else {
                    0.0
                }
            })
            .collect();
        Some(ArmPath {
            end_q: timed.last().map(|p| p.point.q.clone()),
            planned_s: pick.planned_s() as f64,
            times: timed.iter().map(|p| p.t as f64).collect(),
            capsules,
            motions,
            payload_kg,
        })
    }

    /// The motion at rest beside the person, and its rates beside each of their actions at
    /// each tempo.
    fn forecast(&self, person: &Person, monitor: &SafetyMonitor) -> ActionForecast {
        let rate = |p: &PersonSamples| {
            let (tau, t) = self.beside(p, monitor);
            if t > 0.0 {
                tau / t
            } else {
                0.0
            }
        };
        let rates = person
            .doing
            .iter()
            .map(|paths| {
                let mut out = [0.0; TEMPOS.len()];
                for (o, p) in out.iter_mut().zip(paths) {
                    *o = rate(p);
                }
                out
            })
            .collect();
        let (tau, t) = self.beside(&person.resting, monitor);
        ActionForecast {
            planned_s: self.planned_s,
            at_rest_s: (tau >= self.planned_s).then_some(t),
            rates,
        }
    }

    /// Plays the motion beside `person` under the monitor's rule until it ends, the person's
    /// action ends (never, at rest), or the arm gives up (held back past the executor's limit,
    /// or [`LONGEST_S`]): how far along its path it got and when, s.
    fn beside(&self, person: &PersonSamples, monitor: &SafetyMonitor) -> (f64, f64) {
        let (fall, rise, release) = monitor.rates();
        let (mut tau, mut k, mut latched) = (0.0, 0.0, false);
        // When the motion last made the executor's progress, and how far it was then.
        let mut mark = (0.0, 0.0);
        let last = self.capsules.len().saturating_sub(1);
        let until = person.end_s.min(LONGEST_S);
        let mut step = 0;
        let mut t = 0.0;
        while tau < self.planned_s && t < until {
            let i = self
                .times
                .partition_point(|t| *t <= tau)
                .saturating_sub(1)
                .min(last);
            let mut want: f64 = 1.0;
            let (mut touching, mut all_clear) = (false, true);
            for &(region, capsule, speed) in person.at(step) {
                let separation = self.capsules[i]
                    .iter()
                    .map(|c| c.distance(&capsule) as f64)
                    .fold(f64::INFINITY, f64::min);
                touching |= separation <= 0.0;
                all_clear &= separation >= release;
                let v_full = self.motions[i]
                    .iter()
                    .map(|m| m.speed_toward(&capsule) as f64)
                    .fold(0.0, f64::max);
                let payload = self.payload_kg[i];
                let k_i =
                    monitor.steady_override(region, &capsule, speed, separation, v_full, payload);
                want = want.min(k_i);
            }
            // A contact stops the arm until the person is clear, as the monitor's latch does.
            latched = touching || (latched && !all_clear);
            if latched {
                want = 0.0;
            }
            // A standing arm needs no braking to start at what the rule allows, and its
            // override has risen to it while it waited; from then on (held at its start too)
            // it follows the rule at the monitor's rates.
            k = if step == 0 {
                want
            } else {
                want.clamp(k - fall * STEP_S, k + rise * STEP_S)
            }
            .clamp(0.0, 1.0);
            // The executor's rule: too little progress in the last STOPPED_LIMIT seconds.
            if tau - mark.1 >= HELD_PROGRESS_S as f64 {
                mark = (t, tau);
            }
            if t - mark.0 > STOPPED_LIMIT as f64 {
                return (0.0, t);
            }
            tau += k * STEP_S;
            step += 1;
            t = step as f64 * STEP_S;
        }
        (tau.min(self.planned_s), t)
    }
}

/// Spheres at each end of the capsules `now`, moving as far as to `moved` in [`NUDGE_S`].
fn sphere_motions<'a>(
    now: &'a [Capsule],
    moved: &'a [Capsule],
) -> impl Iterator<Item = SphereMotion> + 'a {
    now.iter().zip(moved).flat_map(|(c, m)| {
        [(c.a, m.a), (c.b, m.b)].map(|(p, q)| SphereMotion {
            center: p,
            velocity: (q - p) / NUDGE_S,
            angular_speed: 0.0,
            radius: c.radius,
        })
    })
}

/// The person's body regions as forecast, every [`STEP_S`] from the robot's start.
struct PersonSamples {
    samples: Vec<Vec<(Region, Capsule, f64)>>,
    /// When the person's action ends, s (never, at rest).
    end_s: f64,
}

impl PersonSamples {
    /// The regions at step `i` (the last ones past the end).
    fn at(&self, i: usize) -> &[(Region, Capsule, f64)] {
        &self.samples[i.min(self.samples.len() - 1)]
    }
}

/// The person's hand as the nominal model predicts it, from the moment the robot starts.
struct PersonPath {
    /// The hand's way: strokes (with their start times), the dwell at the object, the part
    /// carried (its index and half extents) between the grasp and the place.
    plan: Option<HandPlan>,
    rest: Vector3,
}

struct HandPlan {
    beta: Beta,
    from: [f64; 2],
    object: [f64; 2],
    reach: Stroke,
    grasp_s: f64,
    carry: Stroke,
    carry_s: f64,
    end_s: f64,
    part_half: Vector3,
    /// The hand's height on the part's top, and its radius, m.
    on_top_z: f32,
    radius: f32,
}

impl PersonPath {
    fn resting(setup: &Setup) -> PersonPath {
        PersonPath {
            plan: None,
            rest: rest_of(setup),
        }
    }

    /// Action `a` from rest at `tempo`.
    fn doing(setup: &Setup, a: ActionId, tempo: f64) -> PersonPath {
        let rest = rest_of(setup);
        let from = [rest.x as f64, rest.y as f64];
        let o = setup.layout.object[a.0];
        let spec = &setup.scene.spec.objects[o];
        let object = [spec.start[0], spec.start[1]];
        let model = setup
            .nominal
            .action(from, object, setup.layout.area_center(a));
        let beta = [Beta {
            time_scale: tempo,
            ..Beta::NOMINAL
        }; 2];
        let r = DEFAULT_TOLERANCE_M;
        let grasp_s = model.reach.completion_time(&beta, r);
        let carry_s = grasp_s + dwell_under(model.dwell_s, &beta);
        let end_s = carry_s + model.carry.completion_time(&beta, r);
        let half = spec.size.map(|s| s as f32 / 2.0);
        let radius = setup.scene.spec.hand.radius as f32;
        PersonPath {
            plan: Some(HandPlan {
                from,
                object,
                beta: beta[0],
                reach: model.reach,
                grasp_s,
                carry: model.carry,
                carry_s,
                end_s,
                part_half: Vector3::new(half[0], half[1], half[2]),
                on_top_z: 2.0 * half[2] + radius,
                radius,
            }),
            rest,
        }
    }

    /// The body's regions every [`STEP_S`] from the robot's start to the action's end (at rest,
    /// once), each with its speed, m/s (a carried part counts as the hand): posed once, for
    /// every robot action played beside it.
    fn sampled(&self, setup: &Setup) -> PersonSamples {
        let body = &setup.scene.spec.body;
        let radius = setup.scene.spec.hand.radius as f32;
        let shoulder = body.rest_shoulder(setup.scene.spec.hand.start);
        let end_s = self.plan.as_ref().map_or(f64::INFINITY, |p| p.end_s);
        let n = if end_s.is_finite() {
            (end_s / STEP_S).ceil() as usize + 1
        } else {
            1
        };
        let mut before: Option<(Vector3, [(Region, Capsule); 5])> = None;
        let mut samples = Vec::with_capacity(n);
        for i in 0..n {
            let (hand, part) = self.hand(i as f64 * STEP_S);
            let now = body.pose_settled(shoulder, hand).capsules(body, radius);
            let (then_hand, then) = before.unwrap_or((hand, now));
            let mut regions: Vec<(Region, Capsule, f64)> = now
                .iter()
                .zip(&then)
                .map(|((region, c), (_, b))| {
                    let moved = (c.a - b.a).length().max((c.b - b.b).length());
                    (*region, *c, moved as f64 / STEP_S)
                })
                .collect();
            if let Some(part) = part {
                let speed = (hand - then_hand).length() as f64 / STEP_S;
                regions.push((Region::Hand, part, speed));
            }
            samples.push(regions);
            before = Some((hand, now));
        }
        PersonSamples { samples, end_s }
    }

    /// The hand at time `t` into the action, and the part it carries then. It reaches at the
    /// height it rests at, comes down onto the part's top over the grasp, lifts it
    /// [`CARRY_CLEARANCE_M`] over the table and sets it down at the end of the carry.
    fn hand(&self, t: f64) -> (Vector3, Option<Capsule>) {
        let Some(p) = &self.plan else {
            return (self.rest, None);
        };
        let along = |from: [f64; 2], s: &Stroke, t: f64| {
            let mut d = Vec::with_capacity(2);
            s.travel(&[p.beta; 2], t, &mut d);
            [from[0] + d[0], from[1] + d[1]]
        };
        let ramp = |x: f64, from: f64, to: f64| {
            let s = ((x - from) / (to - from).max(1e-9)).clamp(0.0, 1.0);
            (s * s * (3.0 - 2.0 * s)) as f32
        };
        let at = |xy: [f64; 2], z: f32| Vector3::new(xy[0] as f32, xy[1] as f32, z);
        let hover = self.rest.z;
        let t = t.max(0.0);
        if t < p.grasp_s {
            return (at(along(p.from, &p.reach, t), hover), None);
        }
        if t < p.carry_s {
            let down = p.grasp_s + 0.8 * (p.carry_s - p.grasp_s);
            let z = hover + (p.on_top_z - hover) * ramp(t, p.grasp_s, down);
            return (at(p.object, z), None);
        }
        let t = t.min(p.end_s);
        let carry_z = p.on_top_z + CARRY_CLEARANCE_M;
        let lifted = p.carry_s + 0.3 * (p.end_s - p.carry_s);
        let set_down = p.end_s - SET_DOWN_S.min(0.5 * (p.end_s - p.carry_s));
        let z = p.on_top_z
            + (carry_z - p.on_top_z) * ramp(t, p.carry_s, lifted)
            + (p.on_top_z - carry_z) * ramp(t, set_down, p.end_s);
        let hand = at(along(p.object, &p.carry, t - p.carry_s), z);
        let centre = hand - Vector3::Z * (p.part_half.z + p.radius);
        let part = Capsule {
            a: centre,
            b: centre,
            radius: p.part_half.length(),
        };
        (hand, Some(part))
    }
}

fn rest_of(setup: &Setup) -> Vector3 {
    let r = setup.scene.spec.hand.start;
    Vector3::new(r[0] as f32, r[1] as f32, r[2] as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desk(mode: SafetyMode) -> Setup {
        let mut s = crate::setup::scene("desktop_assembly.toml");
        s.set_safety_mode(mode).unwrap();
        s
    }

    fn robot_actions(s: &Setup) -> Vec<ActionId> {
        s.tree
            .ids()
            .filter(|a| s.tree.action(*a).capability.robot)
            .collect()
    }

    fn working(s: &Setup, tempo: f64, seconds: f64) -> Vec<Stretch> {
        s.tree
            .ids()
            .filter(|a| s.tree.action(*a).capability.human)
            .map(|a| Stretch {
                action: Some(a),
                tempo,
                seconds,
            })
            .collect()
    }

    /// Under SSM the UR5's home pose lies inside the protective distance of the seated person
    /// (docs/DESIGN.md §12.2): no robot action can start beside them, at rest or working. Off,
    /// nothing is forecast.
    #[test]
    fn under_ssm_the_arm_gives_up_beside_the_seated_person_and_off_nothing_is_forecast() {
        let ssm = desk(SafetyMode::Ssm);
        let off = desk(SafetyMode::Off);
        for a in robot_actions(&ssm) {
            assert_eq!(
                ssm.forecast.factor(0, ArmStart::Home, a, &[]),
                None,
                "{a:?}"
            );
            assert_eq!(
                ssm.forecast
                    .factor(0, ArmStart::Home, a, &working(&ssm, 1.0, 2.0)),
                None
            );
            assert_eq!(
                off.forecast
                    .factor(0, ArmStart::Home, a, &working(&off, 1.0, 2.0)),
                Some(1.0)
            );
        }
    }

    /// Under PFL the arm works beside the person, slower than planned, and slower beside a
    /// person working than beside one at rest. (Not necessarily slower beside a slower person:
    /// PFL's permissible speed counts the person's own speed against the arm's.)
    #[test]
    fn under_pfl_a_working_person_costs_the_arm_more_than_a_resting_one() {
        let s = desk(SafetyMode::Pfl);
        let mut most: f64 = 0.0;
        for a in robot_actions(&s) {
            let rest = s.forecast.factor(0, ArmStart::Home, a, &[]).unwrap();
            let working = s
                .forecast
                .factor(0, ArmStart::Home, a, &working(&s, 1.0, 2.0))
                .unwrap();
            assert!(rest >= 1.0, "{a:?}: {rest}");
            assert!(working >= rest - 1e-9, "{a:?}: {working} vs {rest}");
            most = most.max(working - rest);
        }
        assert!(most > 0.3, "{most}");
    }

    /// A faster arm is forecast again, and is held back differently (`tandem tune`).
    #[test]
    fn the_forecast_follows_the_arms_speed() {
        let slow = desk(SafetyMode::Pfl);
        let mut fast = slow.clone();
        for r in &mut fast.scene.spec.robots {
            r.speed_scale = 2.0;
        }
        let factors = |s: &Setup| -> Vec<Option<f64>> {
            robot_actions(s)
                .iter()
                .map(|a| {
                    s.forecast
                        .factor(0, ArmStart::Home, *a, &working(s, 1.0, 2.0))
                })
                .collect()
        };
        let stale = factors(&fast);
        fast.refresh_forecast().unwrap();
        let fresh = factors(&fast);
        assert_ne!(stale, fresh);
        // At twice the speed the arm spends more of its motion held back: a larger factor.
        assert!(
            fresh
                .iter()
                .zip(&stale)
                .any(|(f, s)| f.unwrap() > s.unwrap() + 0.05),
            "{fresh:?} vs {stale:?}"
        );
    }

    /// The composition: rates along the timeline, rest after it; an arm held at 0 longer than
    /// the executor's limit gives up.
    #[test]
    fn a_duration_is_composed_from_the_rates_along_the_timeline() {
        let a = ActionId(0);
        let f = ActionForecast {
            planned_s: 4.0,
            at_rest_s: Some(5.0),
            rates: vec![[0.5, 0.25, 0.0]],
        };
        let doing = |tempo: f64, seconds: f64| Stretch {
            action: Some(a),
            tempo,
            seconds,
        };
        // At rest: 5 s for 4 s of path.
        assert!((f.factor(&[]).unwrap() - 1.25).abs() < 1e-12);
        // 2 s at half speed (1 s of path), then 3 s of path at rest's 0.8: 2 + 3.75.
        let d = f.factor(&[doing(1.0, 2.0)]).unwrap() * 4.0;
        assert!((d - 5.75).abs() < 1e-12, "{d}");
        // Long enough at half speed to finish: 8 s.
        assert!((f.factor(&[doing(1.0, 20.0)]).unwrap() * 4.0 - 8.0).abs() < 1e-12);
        // Tempo 1.5: a rate between the grid's, 0.375.
        let d = f.factor(&[doing(1.5, 4.0)]).unwrap() * 4.0;
        assert!((d - (4.0 + (4.0 - 1.5) / 0.8)).abs() < 1e-12, "{d}");
        // Held at 0 (tempo 3) for 9 s waits, for 11 s gives up, and so for 6 s and 6 s.
        assert!(f.factor(&[doing(3.0, 9.0)]).is_some());
        assert_eq!(f.factor(&[doing(3.0, 11.0)]), None);
        assert_eq!(f.factor(&[doing(3.0, 6.0), doing(3.0, 6.0)]), None);
        assert!(f
            .factor(&[doing(3.0, 6.0), doing(1.0, 1.0), doing(3.0, 6.0)])
            .is_some());
    }

    /// Where the arm starts matters: the tape from where the label's motion ends is another
    /// path beside the person than the tape from home (on the desk 3.68 s of motion against
    /// 3.26 s, held back longer), and an action with no forecast costs nothing more.
    #[test]
    fn the_forecast_depends_on_where_the_arm_starts() {
        let s = desk(SafetyMode::Pfl);
        let id = |name: &str| s.tree.find(name).unwrap();
        let beside = working(&s, 2.0, 3.0);
        let factor = |start| s.forecast.factor(0, start, id("tape"), &beside).unwrap();
        let (home, after_label) = (factor(ArmStart::Home), factor(ArmStart::After(id("label"))));
        assert!((home - after_label).abs() > 0.1, "{home} vs {after_label}");
        let hood = id("hood");
        assert!(!s.tree.action(hood).capability.robot);
        assert_eq!(
            s.forecast.factor(0, ArmStart::Home, hood, &beside),
            Some(1.0)
        );
    }
}
