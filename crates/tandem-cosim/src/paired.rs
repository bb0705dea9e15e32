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
//! - each other planner is given the recorded answers while it asks for the same starts, in
//!   order. Planned lengths are answered from the plant as it was before the step's starts;
//!   asking one changes nothing. The decision side asks all its lengths before any start
//!   (`Decider::step` plans, then starts); one asked after a start would send the planner
//!   alone, which is always exact;
//! - one that asks for another start (or fewer, or more) gets a copy of the plant as it was
//!   before this step's starts, the starts it did share are made on the copy, and it goes on
//!   alone from there, on a branch of its own;
//! - so does one that asked for the same starts but shows the person a plan the person
//!   would act on otherwise (another first action, or rest);
//! - planners that leave a branch in the same step with the same starts, and a plan the
//!   person would act on alike, go on together.
//!
//! Each planner's episode is the one [`crate::run_episode`] gives it (a test compares every
//! field but the planner's wall-clock times).

use tandem_task::ActionId;

use crate::config::EpisodeConfig;
use crate::decide::Decider;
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

/// How the episodes shared their plants.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Tally {
    /// Plants simulated: one per group, one more for each split.
    plants: usize,
    /// Planners that went alone: other, fewer or more starts than any branch of their step,
    /// or a length asked after a start.
    other_starts: usize,
    /// Planners that asked for a branch's starts but showed the person a plan acted on
    /// otherwise, and took a copy of that branch's plant.
    other_choice: usize,
    /// Planners that joined a branch split off in the same step.
    joined_split: usize,
}

/// [`run_paired`], and how the episodes shared their plants.
fn run_counting(
    setup: &Setup,
    cfgs: &[EpisodeConfig],
) -> Result<(Vec<EpisodeResult>, Tally), CosimError> {
    let mut tally = Tally::default();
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
        for (i, result) in run_group(setup, cfgs, &group, &mut tally)? {
            results[i] = Some(result);
        }
    }
    let results = results
        .into_iter()
        .map(|r| r.expect("every member of a group finishes"))
        .collect();
    Ok((results, tally))
}

/// Episodes whose truth is the same until their decisions differ: the fields the plant is
/// built from agree (written out, so that a new field must be placed on one side or the
/// other).
fn same_plant(a: &EpisodeConfig, b: &EpisodeConfig) -> bool {
    let EpisodeConfig {
        worker,
        seed,
        time_limit_s,
        planner: _,
        replan_period_s: _,
        earlier: _,
    } = a;
    *worker == b.worker && *seed == b.seed && *time_limit_s == b.time_limit_s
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

/// The group's results by index in `cfgs`.
fn run_group(
    setup: &Setup,
    cfgs: &[EpisodeConfig],
    group: &[usize],
    tally: &mut Tally,
) -> Result<Vec<(usize, EpisodeResult)>, CosimError> {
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
    tally.plants += 1;
    let mut done = Vec::with_capacity(group.len());
    for _ in 0..max_steps {
        let mut next = Vec::with_capacity(branches.len());
        for branch in branches {
            if branch.plant.ended() {
                branch.finish(&mut done);
                continue;
            }
            next.extend(branch.step(tally));
        }
        branches = next;
        if branches.is_empty() {
            break;
        }
    }
    for branch in branches {
        branch.finish(&mut done);
    }
    Ok(done)
}

impl<'a> Branch<'a> {
    /// One step: the plant steps and senses; the leader decides on it, each other member on
    /// the answers of a branch of this step it asks the same starts as (this one, or one split
    /// off it), or alone; then the person is shown each branch's plan. This branch and those
    /// split off it.
    fn step(mut self, tally: &mut Tally) -> Vec<Branch<'a>> {
        // Only a policy stops a decision side early, and paired episodes take none; the
        // belief's memory of the objects, which the monitors are given, follows from the
        // percepts alone, which the members share.
        let seen = self.members[0].decider.objects_seen();
        for m in &self.members {
            assert!(!m.decider.stopped(), "a paired episode's planner stopped");
            assert!(
                m.decider.objects_seen() == seen,
                "planners on one plant remember the objects differently"
            );
        }
        let followers = self.members.split_off(1);
        let leader = &mut self.members[0].decider;
        let (percepts, events) = self.plant.sense(leader.objects_seen(), &mut NoRecorder);
        let mut lead = Lead {
            plant: &mut self.plant,
            before: None,
            copy_before: !followers.is_empty(),
            starts: Vec::new(),
        };
        leader.step(&percepts, &events, &mut lead, &mut NoRecorder);
        let (before, starts) = (lead.before, lead.starts);
        // This step's branches (0: this one) with the starts each took.
        let mut here = vec![(starts, self)];
        for mut member in followers {
            let outcome = {
                // Borrowed anew for each follower, since `here` grows between them.
                let base = before.as_ref().unwrap_or(&here[0].1.plant);
                let paths = here
                    .iter()
                    .map(|(s, b)| (s.as_slice(), &*b.plant))
                    .collect();
                let mut follow = Follow::new(base, paths);
                member
                    .decider
                    .step(&percepts, &events, &mut follow, &mut NoRecorder);
                follow.end()
            };
            match outcome {
                Outcome::Shares(paths) => join(&mut here, paths, member, tally),
                Outcome::Alone(plant, own) => {
                    tally.other_starts += 1;
                    tally.plants += 1;
                    let branch = Branch {
                        plant,
                        members: vec![member],
                    };
                    here.push((own, branch));
                }
            }
        }
        here.into_iter()
            .map(|(_, mut branch)| {
                branch.plant.show(branch.members[0].decider.view());
                branch
            })
            .collect()
    }

    /// Every member's result, each from the plant as it is.
    fn finish(mut self, done: &mut Vec<(usize, EpisodeResult)>) {
        let last = self.members.pop();
        for member in self.members {
            done.push((member.index, self.plant.clone().finish(*member.decider)));
        }
        if let Some(member) = last {
            done.push((member.index, self.plant.finish(*member.decider)));
        }
    }
}

/// A member that asked for the starts of the branches `paths` (of this step's `here`) joins
/// the first whose leader shows the person a plan acted on alike; if none does, it takes a
/// copy of the first one's plant, a new branch of this step (which later members may join).
fn join<'a>(
    here: &mut Vec<(Vec<Start>, Branch<'a>)>,
    paths: Vec<usize>,
    member: Member<'a>,
    tally: &mut Tally,
) {
    let view = member.decider.view();
    let alike = paths.iter().copied().find(|&k| {
        let branch = &here[k].1;
        branch
            .plant
            .same_to_worker(view, branch.members[0].decider.view())
    });
    match alike {
        Some(k) => {
            tally.joined_split += usize::from(k > 0);
            here[k].1.members.push(member);
        }
        None => {
            tally.other_choice += 1;
            tally.plants += 1;
            let (starts, branch) = &here[paths[0]];
            let copy = Branch {
                plant: branch.plant.clone(),
                members: vec![member],
            };
            here.push((starts.clone(), copy));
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
}

/// A copy of `base` with `starts` made on it again. The plant is deterministic, so the
/// answers are the recorded ones; were they not, the planner given them would have decided
/// on answers its own plant did not give, so that is checked.
fn replayed<'a>(base: &Plant<'a>, starts: &[Start]) -> Plant<'a> {
    let mut plant = base.clone();
    for start in starts {
        assert_eq!(
            plant.dispatch(start.robot, start.action, &start.seen),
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

/// Where a follower's step left it.
enum Outcome<'a> {
    /// It asked for exactly these branches' starts (indices into the step's branches).
    Shares(Vec<usize>),
    /// Its own plant, after the starts it asked for.
    Alone(Box<Plant<'a>>, Vec<Start>),
}

/// A follower's robots: the answers of the branches (`paths`: each one's starts from `base`
/// and its plant after them) whose starts it asks for, in order, while any does; from its
/// first start that none took, or a length asked after a start, a plant of its own (`alone`).
/// A length asked before any start is answered on `base`, the plant before the step's
/// starts, which a length does not change.
struct Follow<'p, 'a> {
    base: &'p Plant<'a>,
    paths: Vec<(&'p [Start], &'p Plant<'a>)>,
    /// The paths whose starts it has asked for so far.
    live: Vec<usize>,
    own: Vec<Start>,
    alone: Option<Box<Plant<'a>>>,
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

    /// The branches whose starts it asked for, all of them and nothing else; or, if there
    /// are none (it asked for fewer than any), its own plant.
    fn end(mut self) -> Outcome<'a> {
        if self.alone.is_none() {
            let n = self.own.len();
            let paths = &self.paths;
            let shared: Vec<usize> = self
                .live
                .iter()
                .copied()
                .filter(|&i| paths[i].0.len() == n)
                .collect();
            if !shared.is_empty() {
                return Outcome::Shares(shared);
            }
            self.go_alone();
        }
        let plant = self.alone.expect("a follower that went alone has a plant");
        Outcome::Alone(plant, self.own)
    }

    fn go_alone(&mut self) -> &mut Plant<'a> {
        self.live.clear();
        let (base, own) = (self.base, &self.own);
        self.alone
            .get_or_insert_with(|| Box::new(replayed(base, own)))
    }
}

impl RobotIo for Follow<'_, '_> {
    fn planned(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64> {
        if self.alone.is_none() && self.own.is_empty() {
            return self.base.plan_length(r, a, seen);
        }
        // Not reached by today's `Decider::step`, which asks its lengths before it starts
        // anything; exact either way.
        self.go_alone().planned(r, a, seen)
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
    /// alone, field by field, on one arm and on two (the desk under PFL and with no safety
    /// layer, the bench under SSM), with the planners in either order (so
    /// followers ask for fewer starts than their leader, and more); and every way of sharing
    /// and parting happened: fewer plants than episodes, planners gone alone on other starts,
    /// on the same starts with a plan the person acts on otherwise, and together with one that
    /// left in the same step.
    #[test]
    fn paired_episodes_are_the_episodes_run_alone() {
        let mut episodes = 0;
        let mut tally = Tally::default();
        // With no safety layer the desk's robot takes more, and beside the slacking worker the
        // planners' plans differ in what they show the person with the same starts.
        use crate::safety::SafetyMode::{Off, Pfl, Ssm};
        for (scene, mode, workers, seeds) in [
            (
                "desktop_assembly.toml",
                Pfl,
                WorkerProfile::PRESETS.as_slice(),
                0..2,
            ),
            (
                "desktop_two_arms.toml",
                Pfl,
                ["lazy", "slacking"].as_slice(),
                0..1,
            ),
            ("desktop_assembly.toml", Off, ["slacking"].as_slice(), 0..2),
            ("bench_two_stations.toml", Ssm, ["tiring"].as_slice(), 0..1),
        ] {
            let mut setup = crate::setup::scene(scene);
            setup.set_safety_mode(mode).unwrap();
            for worker in workers {
                let profile = WorkerProfile::named(worker).unwrap();
                let first = EpisodeConfig::new(profile.clone(), Planner::Robust, 0);
                // A few earlier cycles, so that the robust planner's intervals are calibrated
                // and it decides otherwise than the others on some seeds.
                let earlier: Arc<_> = warm_up(&setup, &first, 3).unwrap();
                for seed in seeds.clone() {
                    let mut planners = Planner::ALL.to_vec();
                    if seed % 2 == 1 {
                        planners.reverse();
                    }
                    let cfgs: Vec<_> = planners
                        .iter()
                        .map(|&p| {
                            EpisodeConfig::new(profile.clone(), p, seed).after(earlier.clone())
                        })
                        .collect();
                    let (together, t) = run_counting(&setup, &cfgs).unwrap();
                    assert_eq!(together.len(), cfgs.len());
                    for (cfg, shared) in cfgs.iter().zip(together) {
                        let alone = run_episode(&setup, cfg).unwrap();
                        assert!(
                            without_wall_clock(shared) == without_wall_clock(alone),
                            "{scene} {worker} {} seed {seed}: the paired episode differs",
                            cfg.planner.name()
                        );
                    }
                    episodes += cfgs.len();
                    tally.plants += t.plants;
                    tally.other_starts += t.other_starts;
                    tally.other_choice += t.other_choice;
                    tally.joined_split += t.joined_split;
                }
            }
        }
        assert!(tally.plants < episodes, "{tally:?} for {episodes} episodes");
        assert!(tally.other_starts > 0, "{tally:?}");
        assert!(tally.other_choice > 0, "{tally:?}");
        assert!(tally.joined_split > 0, "{tally:?}");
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
        let (together, tally) = run_counting(&setup, &cfgs).unwrap();
        assert_eq!(tally.plants, 3);
        for (cfg, shared) in cfgs.iter().zip(together) {
            let alone = run_episode(&setup, cfg).unwrap();
            assert_eq!(without_wall_clock(shared), without_wall_clock(alone));
        }
    }
}
