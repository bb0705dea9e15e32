//! Paired episodes: one worker and seed under several planners, simulated once for as long
//! as their planners decide alike.
//!
//! A comparison is paired: every planner meets the same worker with the same seed, so the
//! same world, worker and sensor noise. Until two planners decide differently their episodes
//! are one simulation, because the plant ([`Plant`]) sees of the decision side only what it
//! sends: its calls to the robots ([`RobotIo`]) and the plan shown to the person. So the
//! planners step side by side on one plant:
//!
//! - the first planner of a branch (its leader) steps on the plant, and the robot starts it
//!   asks for are recorded with their answers;
//! - each other planner is given the recorded answers while it asks for the same starts (a
//!   motion's planned length, which changes nothing, it is told from the plant as its own
//!   starts left it);
//! - one that asks for another start (or fewer, or more) gets a copy of the plant as it was
//!   before this step's starts, the starts it did share are made on the copy, and it goes on
//!   alone from there, on a branch of its own;
//! - so does one that asked for the same starts but shows the person a plan the person
//!   would act on otherwise (another first action, or rest), or whose camera memory (which
//!   the monitors are given) differs.
//!
//! Each planner's episode is the one [`crate::run_episode`] gives it (a test compares every
//! field but the planner's wall-clock times).

use tandem_task::ActionId;

use crate::decide::Decider;
use crate::episode::EpisodeConfig;
use crate::plant::Plant;
use crate::record::NoRecorder;
use crate::result::EpisodeResult;
use crate::robot_io::{Refusal, RobotIo};
use crate::seeds::Streams;
use crate::setup::{CosimError, Setup};

/// Runs the episodes of `cfgs`, those of the same worker, seed and time limit side by side
/// on one simulation while their planners decide alike: the results in the order of `cfgs`,
/// each the one [`crate::run_episode`] gives.
pub fn run_paired(setup: &Setup, cfgs: &[EpisodeConfig]) -> Result<Vec<EpisodeResult>, CosimError> {
    Ok(run_counting(setup, cfgs)?.0)
}

/// [`run_paired`], and how many plants were simulated (at least one per group; one more for
/// each planner that went on alone).
fn run_counting(
    setup: &Setup,
    cfgs: &[EpisodeConfig],
) -> Result<(Vec<EpisodeResult>, usize), CosimError> {
    let mut plants = 0;
    let mut results: Vec<Option<EpisodeResult>> = vec![None; cfgs.len()];
    let mut grouped = vec![false; cfgs.len()];
    for first in 0..cfgs.len() {
        if grouped[first] {
            continue;
        }
        let group: Vec<usize> = (first..cfgs.len())
            .filter(|&i| !grouped[i] && same_plant(&cfgs[first], &cfgs[i]))
            .collect();
        for &i in &group {
            grouped[i] = true;
        }
        let (done, simulated) = run_group(setup, cfgs, &group)?;
        plants += simulated;
        for (i, result) in done {
            results[i] = Some(result);
        }
    }
    Ok((results.into_iter().flatten().collect(), plants))
}

/// Episodes whose truth is the same until their decisions differ.
fn same_plant(a: &EpisodeConfig, b: &EpisodeConfig) -> bool {
    a.worker == b.worker && a.seed == b.seed && a.time_limit_s == b.time_limit_s
}

/// One planner of a group, by its index in the caller's list.
struct Member<'a> {
    index: usize,
    /// Boxed, as the plant is: branches and members move every step, their contents stay.
    decider: Box<Decider<'a>>,
}

/// Planners stepping on one plant; the first leads.
struct Branch<'a> {
    plant: Box<Plant<'a>>,
    members: Vec<Member<'a>>,
}

/// The group's results by index in `cfgs`, and the number of plants simulated.
fn run_group(
    setup: &Setup,
    cfgs: &[EpisodeConfig],
    group: &[usize],
) -> Result<(Vec<(usize, EpisodeResult)>, usize), CosimError> {
    let first = &cfgs[group[0]];
    let plant = Plant::new(setup, first)?;
    let max_steps = plant.max_steps(first);
    let members = group
        .iter()
        .map(|&index| {
            let cfg = &cfgs[index];
            let seed = Streams::new(cfg.seed).decision();
            let decider = Decider::new(setup, cfg.planner, cfg.replan_period_s, seed, &cfg.earlier);
            Member {
                index,
                decider: Box::new(decider),
            }
        })
        .collect();
    let mut branches = vec![Branch {
        plant: Box::new(plant),
        members,
    }];
    let mut done = Vec::with_capacity(group.len());
    let mut plants = 1;
    for _ in 0..max_steps {
        if branches.is_empty() {
            break;
        }
        let mut next = Vec::with_capacity(branches.len());
        for branch in branches {
            let went_on = branch.step(&mut done);
            // The first that goes on is the branch itself (when any member is left).
            plants += went_on.len().saturating_sub(1);
            next.extend(went_on);
        }
        branches = next;
    }
    for branch in branches {
        branch.finish_all(&mut done);
    }
    Ok((done, plants))
}

impl<'a> Branch<'a> {
    /// One step of every member; the branches that go on (this one, if any member is left,
    /// and those split off it). Members whose episode ended are put in `done`.
    fn step(mut self, done: &mut Vec<(usize, EpisodeResult)>) -> Vec<Branch<'a>> {
        if self.plant.ended() {
            self.finish_all(done);
            return Vec::new();
        }
        self.finish_stopped(done);
        if self.members.is_empty() {
            return Vec::new();
        }
        // Split off before this step, so they take it on their own plants.
        let mut out = Vec::new();
        for branch in self.split_on_camera_memory() {
            out.extend(branch.step(done));
        }
        out.extend(self.decide());
        out
    }

    /// The decision sides' step: the leader's on the plant, each other member's on the
    /// answers of a branch it asks the same starts as (this one, or one split off it in this
    /// step), or alone; then the person is shown each branch's plan. This branch and those
    /// split off it.
    fn decide(mut self) -> Vec<Branch<'a>> {
        let mut leader = self.members.remove(0);
        let (percepts, events) = self
            .plant
            .sense(leader.decider.objects_seen(), &mut NoRecorder);
        let mut lead = Lead {
            plant: &mut self.plant,
            before: None,
            copy_before: !self.members.is_empty(),
            starts: Vec::new(),
        };
        leader
            .decider
            .step(&percepts, &events, &mut lead, &mut NoRecorder);
        let (before, leader_starts) = (lead.before, lead.starts);
        let base = before.as_ref().unwrap_or(&self.plant);
        // The branches of this step (0: this one) and the starts each took from `base`.
        let mut stay = vec![leader];
        let mut split: Vec<(Vec<Start>, Branch<'a>)> = Vec::new();
        for mut member in std::mem::take(&mut self.members) {
            let mut paths = vec![(leader_starts.as_slice(), &*self.plant)];
            paths.extend(split.iter().map(|(s, b)| (s.as_slice(), &*b.plant)));
            let mut follow = Follow::new(base, paths);
            member
                .decider
                .step(&percepts, &events, &mut follow, &mut NoRecorder);
            let (shared, own, alone) = follow.end();
            let view = member.decider.view();
            let joined = match shared {
                Some(0) if self.plant.same_to_worker(view, stay[0].decider.view()) => {
                    stay.push(member);
                    continue;
                }
                Some(0) => self.plant.clone(),
                Some(k) => {
                    let (_, branch) = &mut split[k - 1];
                    if branch
                        .plant
                        .same_to_worker(view, branch.members[0].decider.view())
                    {
                        branch.members.push(member);
                        continue;
                    }
                    branch.plant.clone()
                }
                None => Box::new(alone.unwrap_or_else(|| replayed(base, &own))),
            };
            let branch = Branch {
                plant: joined,
                members: vec![member],
            };
            split.push((own, branch));
        }
        self.members = stay;
        self.plant.show(self.members[0].decider.view());
        let mut out = vec![self];
        for (_, mut branch) in split {
            branch.plant.show(branch.members[0].decider.view());
            out.push(branch);
        }
        out
    }

    /// Members whose camera memory differs from the leader's would give the monitors other
    /// parts: each goes on alone, from the plant as it is (none has stepped yet).
    fn split_on_camera_memory(&mut self) -> Vec<Branch<'a>> {
        let mut out = Vec::new();
        let mut k = 1;
        while k < self.members.len() {
            if self.members[k].decider.objects_seen() == self.members[0].decider.objects_seen() {
                k += 1;
                continue;
            }
            let member = self.members.remove(k);
            out.push(Branch {
                plant: self.plant.clone(),
                members: vec![member],
            });
        }
        out
    }

    /// Members whose decision side ended the episode: each one's result, from a copy of the
    /// plant (rare: a policy's stop).
    fn finish_stopped(&mut self, done: &mut Vec<(usize, EpisodeResult)>) {
        let mut k = 0;
        while k < self.members.len() {
            if !self.members[k].decider.stopped() {
                k += 1;
                continue;
            }
            let member = self.members.remove(k);
            done.push((member.index, self.plant.clone().finish(*member.decider)));
        }
    }

    fn finish_all(mut self, done: &mut Vec<(usize, EpisodeResult)>) {
        let last = self.members.pop();
        for member in self.members {
            done.push((member.index, self.plant.clone().finish(*member.decider)));
        }
        if let Some(member) = last {
            done.push((member.index, self.plant.finish(*member.decider)));
        }
    }
}

/// A robot start the decision side asked for, and its answer.
#[derive(Debug, Clone, PartialEq)]
struct Start {
    robot: usize,
    action: ActionId,
    seen: Vec<[f64; 3]>,
    answer: Result<f64, Refusal>,
}

impl Start {
    /// The same start, whatever its answer.
    fn asks(&self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> bool {
        self.robot == r && self.action == a && self.seen == seen
    }

    /// Makes it on `plant`; its answer.
    fn make(&self, plant: &mut Plant) -> Result<f64, Refusal> {
        plant.dispatch(self.robot, self.action, &self.seen)
    }
}

/// A copy of `base` with `starts` made on it again. The plant is deterministic, so the
/// answers are the recorded ones; were they not, the planner given them would have decided
/// on answers its own plant did not give, so that is checked.
fn replayed<'a>(base: &Plant<'a>, starts: &[Start]) -> Plant<'a> {
    let mut plant = base.clone();
    for start in starts {
        assert_eq!(
            start.make(&mut plant),
            start.answer,
            "a copied plant answered a start differently"
        );
    }
    plant
}

/// The leader's robots: the plant itself, each start recorded, and the plant copied before
/// the step's first start if others follow.
struct Lead<'p, 'a> {
    plant: &'p mut Plant<'a>,
    before: Option<Plant<'a>>,
    copy_before: bool,
    starts: Vec<Start>,
}

impl RobotIo for Lead<'_, '_> {
    fn planned(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64> {
        self.plant.planned(r, a, seen)
    }
    fn dispatch(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Result<f64, Refusal> {
        if self.copy_before && self.before.is_none() {
            self.before = Some(self.plant.clone());
        }
        let answer = self.plant.dispatch(r, a, seen);
        self.starts.push(Start {
            robot: r,
            action: a,
            seen: seen.to_vec(),
            answer: answer.clone(),
        });
        answer
    }
}

/// A follower's robots: the answers of the branches (`paths`: each one's starts from `base`
/// and its plant after them) whose starts it asks for, in order, while any does; from its
/// first start that none took (or a question between starts that only a branch further on
/// can answer), a plant of its own (`alone`). A motion's planned length changes nothing, so
/// it is answered on a plant as the follower's own starts so far left it: `base` before any,
/// and a branch's plant once it has asked for all of that branch's starts.
struct Follow<'p, 'a> {
    base: &'p Plant<'a>,
    paths: Vec<(&'p [Start], &'p Plant<'a>)>,
    /// The paths whose starts it has asked for so far.
    live: Vec<usize>,
    own: Vec<Start>,
    alone: Option<Plant<'a>>,
}

impl<'p, 'a> Follow<'p, 'a> {
    fn new(base: &'p Plant<'a>, paths: Vec<(&'p [Start], &'p Plant<'a>)>) -> Follow<'p, 'a> {
        Follow {
            base,
            live: (0..paths.len()).collect(),
            paths,
            own: Vec::new(),
            alone: None,
        }
    }

    /// The branch whose starts it asked for, all of them and nothing else (if none, the
    /// starts it asked for); and its own plant, if it went alone.
    fn end(self) -> (Option<usize>, Vec<Start>, Option<Plant<'a>>) {
        let n = self.own.len();
        let shared = match self.alone {
            Some(_) => None,
            None => self
                .live
                .iter()
                .copied()
                .find(|&i| self.paths[i].0.len() == n),
        };
        (shared, self.own, self.alone)
    }

    fn go_alone(&mut self) -> &mut Plant<'a> {
        self.live.clear();
        let (base, own) = (self.base, &self.own);
        self.alone.get_or_insert_with(|| replayed(base, own))
    }
}

impl RobotIo for Follow<'_, '_> {
    fn planned(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64> {
        if let Some(own) = &mut self.alone {
            return own.planned(r, a, seen);
        }
        let n = self.own.len();
        if n == 0 {
            return self.base.plan_length(r, a, seen);
        }
        match self.live.iter().find(|&&i| self.paths[i].0.len() == n) {
            Some(&i) => self.paths[i].1.plan_length(r, a, seen),
            None => self.go_alone().planned(r, a, seen),
        }
    }
    fn dispatch(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Result<f64, Refusal> {
        let n = self.own.len();
        let paths = &self.paths;
        self.live
            .retain(|&i| paths[i].0.get(n).is_some_and(|s| s.asks(r, a, seen)));
        let answer = match self.live.first() {
            Some(&i) => self.paths[i].0[n].answer.clone(),
            None => self.go_alone().dispatch(r, a, seen),
        };
        self.own.push(Start {
            robot: r,
            action: a,
            seen: seen.to_vec(),
            answer: answer.clone(),
        });
        answer
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use tandem_human::worker::WorkerProfile;

    use super::*;
    use crate::episode::{run_episode, warm_up};
    use crate::plan::Planner;

    fn without_wall_clock(mut r: EpisodeResult) -> EpisodeResult {
        r.planner_time_s = 0.0;
        r.plan_times_s.clear();
        r
    }

    /// Every planner's episode run side by side with the others is the episode it gives run
    /// alone, field by field, on one arm and on two; and the sweep did share (fewer plants
    /// than episodes) and did split (more plants than groups), so neither path is untested.
    #[test]
    fn paired_episodes_are_the_episodes_run_alone() {
        let mut episodes = 0;
        let (mut plants, mut groups) = (0, 0);
        for (scene, workers, seeds) in [
            (
                "desktop_assembly.toml",
                WorkerProfile::PRESETS.as_slice(),
                0..2,
            ),
            (
                "desktop_two_arms.toml",
                ["lazy", "slacking"].as_slice(),
                0..1,
            ),
        ] {
            let setup = crate::setup::scene(scene);
            for worker in workers {
                let profile = WorkerProfile::named(worker).unwrap();
                let first = EpisodeConfig::new(profile.clone(), Planner::Robust, 1 << 40);
                // A few earlier cycles, so that the robust planner's intervals are calibrated
                // and it decides otherwise than the others on some seeds.
                let earlier: Arc<_> = warm_up(&setup, &first, 3).unwrap();
                for seed in seeds.clone() {
                    let cfgs: Vec<_> = Planner::ALL
                        .iter()
                        .map(|&p| {
                            EpisodeConfig::new(profile.clone(), p, seed).after(earlier.clone())
                        })
                        .collect();
                    let (together, simulated) = run_counting(&setup, &cfgs).unwrap();
                    assert_eq!(together.len(), cfgs.len());
                    for (cfg, shared) in cfgs.iter().zip(together) {
                        let alone = run_episode(&setup, cfg).unwrap();
                        assert_eq!(
                            without_wall_clock(shared),
                            without_wall_clock(alone),
                            "{scene} {worker} {} seed {seed}",
                            cfg.planner.name()
                        );
                    }
                    episodes += cfgs.len();
                    plants += simulated;
                    groups += 1;
                }
            }
        }
        assert!(plants < episodes, "{plants} plants for {episodes} episodes");
        assert!(
            plants > groups,
            "{plants} plants for {groups} groups: nothing split"
        );
    }

    /// Episodes of different workers or seeds share nothing: each is its own group.
    #[test]
    fn episodes_of_other_workers_or_seeds_are_not_paired() {
        let setup = crate::setup::scene("desktop_assembly.toml");
        let cfgs = [
            EpisodeConfig::new(WorkerProfile::efficient(), Planner::Baseline, 0),
            EpisodeConfig::new(WorkerProfile::efficient(), Planner::Baseline, 1),
            EpisodeConfig::new(WorkerProfile::lazy(), Planner::Baseline, 0),
        ];
        let (together, simulated) = run_counting(&setup, &cfgs).unwrap();
        assert_eq!(simulated, 3);
        for (cfg, shared) in cfgs.iter().zip(together) {
            let alone = run_episode(&setup, cfg).unwrap();
            assert_eq!(without_wall_clock(shared), without_wall_clock(alone));
        }
    }
}
