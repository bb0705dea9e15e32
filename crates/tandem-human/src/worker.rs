//! Simulated workers: the true hand motion the simulator plays. Nothing here is visible to the
//! planner's side, which sees the hand only through noisy observations.
//!
//! Every worker moves like the *reference person* ([`reference_motor`]), rescaled by its own β
//! for each action: `efficient` stays near the reference tempo, `lazy` is 2–3× slower on every
//! action, `slacking` is efficient but stops for several seconds in the middle of one stroke
//! early in the task, `tiring` is efficient for two actions and then, without warning, 2–2.6×
//! slower for the rest. `natural` is not a sigma-lognormal mover at all: minimum-jerk reaches
//! that undershoot and end with a corrective sub-movement, with physiological tremor. The
//! planner's nominal model is fitted to demonstrations, never read from here. A custom worker
//! is the same description with other numbers (see [`WorkerProfile`]). Every draw comes from
//! the worker's seeded generator.

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};

use crate::lognormal::Lognormal;
use crate::model::{planar_peak_speed, stretch_in_time, Beta, Stroke};
use crate::path::{HandPath, Pause, Segment, SubMove, Tremor, Vec2};
use crate::rng::ForkableRng;

/// How the reference person moves: strokes of about 0.8 s whatever their length (lognormal
/// timing describes the motor response; amplitudes come from the scene), and a quarter-second
/// grasp. This is the simulator's person, from whom the desktop scene's demonstrations were
/// recorded; the planner never reads it.
pub fn reference_motor() -> (Stroke, f64) {
    let axis = Lognormal {
        d: 1.0,
        t0: -0.05,
        mu: -0.9,
        sigma: 0.3,
    };
    let stroke = Stroke::unbounded(vec![
        axis,
        Lognormal {
            t0: -0.04,
            mu: -0.92,
            ..axis
        },
    ]);
    (stroke, 0.25)
}

/// How a worker's hand moves from one point to the next.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Motion {
    /// Sigma-lognormal strokes of the reference person, rescaled by the worker's β.
    Lognormal,
    /// A minimum-jerk primary movement that stops short by a fraction drawn from
    /// `undershoot`, then a corrective minimum-jerk sub-movement; tremor of `tremor_m` at a
    /// frequency drawn from `tremor_hz`. The primary movement takes as long as the reference
    /// person's stroke over the same distance, times the worker's tempo.
    MinimumJerk {
        undershoot: [f64; 2],
        tremor_m: f64,
        tremor_hz: [f64; 2],
    },
}

fn lognormal_motion() -> Motion {
    Motion::Lognormal
}

/// An idle stretch: during the `action`-th action the worker performs (0-based), the hand
/// stops mid-stroke for a duration drawn from `duration_s`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdleSpec {
    /// Which of the worker's actions (0-based, in the order it does them); a range to draw from.
    pub action: [usize; 2],
    pub duration_s: [f64; 2],
}

/// A change of pace without warning: from the `after`-th action on (0-based, in the order the
/// worker does them), S_t is drawn from `tempo` instead.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaceChange {
    pub after: usize,
    pub tempo: [f64; 2],
}

/// How a worker deviates from the nominal model. Ranges are `[low, high]`, drawn uniformly
/// per action.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkerProfile {
    /// S_t for each action (2.0 = twice as slow as nominal).
    pub tempo: [f64; 2],
    /// Standard deviation of S_t between the two axes of one action.
    #[serde(default)]
    pub jitter: f64,
    /// s_t, the delay before each stroke, seconds.
    #[serde(default)]
    pub delay_s: [f64; 2],
    #[serde(default)]
    pub idle: Option<IdleSpec>,
    #[serde(default)]
    pub pace_change: Option<PaceChange>,
    /// Standard deviation of the observation noise on the hand position, metres.
    #[serde(default = "default_noise")]
    pub noise_m: f64,
    #[serde(default = "lognormal_motion")]
    pub motion: Motion,
}

fn default_noise() -> f64 {
    0.001
}

/// A problem with a worker description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("worker profile: {0}")]
pub struct ProfileError(String);

impl WorkerProfile {
    pub fn efficient() -> WorkerProfile {
        WorkerProfile {
            tempo: [0.95, 1.05],
            jitter: 0.02,
            delay_s: [0.0, 0.05],
            idle: None,
            pace_change: None,
            noise_m: 0.001,
            motion: Motion::Lognormal,
        }
    }

    /// Efficient in tempo, but moving as people do rather than as the model says.
    pub fn natural() -> WorkerProfile {
        WorkerProfile {
            tempo: [0.9, 1.2],
            motion: Motion::MinimumJerk {
                undershoot: [0.03, 0.12],
                tremor_m: 0.0015,
                tremor_hz: [8.0, 12.0],
            },
            ..WorkerProfile::efficient()
        }
    }

    pub fn lazy() -> WorkerProfile {
        WorkerProfile {
            tempo: [2.0, 3.0],
            ..WorkerProfile::efficient()
        }
    }

    pub fn slacking() -> WorkerProfile {
        WorkerProfile {
            idle: Some(IdleSpec {
                action: [1, 2],
                duration_s: [4.0, 9.0],
            }),
            ..WorkerProfile::efficient()
        }
    }

    /// Efficient for two actions, then 2–2.6× slower for the rest, without warning: the
    /// model cannot foresee it, the adapter has to notice it.
    pub fn tiring() -> WorkerProfile {
        WorkerProfile {
            pace_change: Some(PaceChange {
                after: 2,
                tempo: [2.0, 2.6],
            }),
            ..WorkerProfile::efficient()
        }
    }

    /// The presets' names.
    pub const PRESETS: [&'static str; 5] = ["efficient", "lazy", "slacking", "natural", "tiring"];

    /// A preset by name: `efficient`, `lazy`, `slacking`, `natural` or `tiring`.
    pub fn named(name: &str) -> Option<WorkerProfile> {
        match name {
            "efficient" => Some(WorkerProfile::efficient()),
            "lazy" => Some(WorkerProfile::lazy()),
            "slacking" => Some(WorkerProfile::slacking()),
            "natural" => Some(WorkerProfile::natural()),
            "tiring" => Some(WorkerProfile::tiring()),
            _ => None,
        }
    }

    /// Checks the numbers: positive tempo, ordered ranges, finite values.
    pub fn validate(&self) -> Result<(), ProfileError> {
        let range = |name: &str, r: [f64; 2], min: f64| {
            if r.iter().all(|x| x.is_finite() && *x >= min) && r[0] <= r[1] {
                Ok(())
            } else {
                Err(ProfileError(format!(
                    "{name} must be [low, high] with {min} <= low <= high, got {r:?}"
                )))
            }
        };
        range("tempo", self.tempo, 0.1)?;
        if let Some(p) = &self.pace_change {
            range("pace_change.tempo", p.tempo, 0.1)?;
        }
        range("delay_s", self.delay_s, 0.0)?;
        for (name, v) in [("jitter", self.jitter), ("noise_m", self.noise_m)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ProfileError(format!(
                    "{name} must be a finite number >= 0, got {v}"
                )));
            }
        }
        if let Motion::MinimumJerk {
            undershoot,
            tremor_m,
            tremor_hz,
        } = self.motion
        {
            range("motion.undershoot", undershoot, 0.0)?;
            range("motion.tremor_hz", tremor_hz, 0.0)?;
            if undershoot[1] >= 0.5 {
                return Err(ProfileError(format!(
                    "motion.undershoot must stay below 0.5, got {undershoot:?}"
                )));
            }
            if !(tremor_m.is_finite() && (0.0..0.02).contains(&tremor_m)) {
                return Err(ProfileError(format!(
                    "motion.tremor_m must be in [0, 0.02) m, got {tremor_m}"
                )));
            }
        }
        if let Some(idle) = &self.idle {
            range("idle.duration_s", idle.duration_s, 0.0)?;
            if idle.action[0] > idle.action[1] {
                return Err(ProfileError(format!(
                    "idle.action must be [low, high], got {:?}",
                    idle.action
                )));
            }
        }
        Ok(())
    }
}

/// Reads the custom workers of a scene file: every table under `[workers]`, by name.
///
/// ```toml
/// [workers.hesitant]
/// tempo = [1.3, 1.6]          # S_t per action, drawn uniformly
/// jitter = 0.03               # S_t spread between the axes
/// delay_s = [0.1, 0.3]        # s_t before each stroke
/// idle = { action = [2, 3], duration_s = [3.0, 6.0] }
/// pace_change = { after = 2, tempo = [2.0, 2.6] }   # from the third action on
/// noise_m = 0.002             # observation noise
/// ```
pub fn workers_from_toml(
    source: &str,
) -> Result<std::collections::BTreeMap<String, WorkerProfile>, ProfileError> {
    #[derive(serde::Deserialize)]
    struct File {
        #[serde(default)]
        workers: std::collections::BTreeMap<String, WorkerProfile>,
    }
    let file: File = toml::from_str(source).map_err(|e| {
        let at = e.span().map(|s| {
            let before = &source[..s.start.min(source.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("line {line}, column {column}: ")
        });
        ProfileError(format!("{}{}", at.unwrap_or_default(), e.message()))
    })?;
    for (name, profile) in &file.workers {
        profile
            .validate()
            .map_err(|e| ProfileError(format!("workers.{name}: {}", e.0)))?;
    }
    Ok(file.workers)
}

/// Where an action takes the hand: from `start` to the object, then to its area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionGeometry {
    pub start: Vec2,
    pub object: Vec2,
    pub area: Vec2,
}

/// One action as the worker did it.
#[derive(Debug, Clone, PartialEq)]
pub struct Performance {
    pub path: HandPath,
    /// When the hand arrives at the object, when it closes on it (half-way through the grasp
    /// dwell, after reaching down) and when the carry starts (absolute seconds).
    pub arrive_s: f64,
    pub grasp_s: f64,
    pub carry_s: f64,
    /// When the hand arrives at the area and lets go.
    pub release_s: f64,
    pub end_s: f64,
    /// The worker's true β for this action, per axis.
    pub beta: [Beta; 2],
}

/// A seeded simulated worker.
#[derive(Debug, Clone)]
pub struct Worker {
    profile: WorkerProfile,
    rng: ForkableRng,
    tolerance: f64,
    done: usize,
    idle_at: Option<(usize, f64)>,
    timing: Stroke,
    dwell_s: f64,
}

impl Worker {
    pub fn new(profile: WorkerProfile, seed: u64) -> Result<Worker, ProfileError> {
        profile.validate()?;
        let mut rng = ForkableRng::seed_from_u64(seed);
        let idle_at = profile.idle.map(|i| {
            (
                rng.random_range(i.action[0]..=i.action[1]),
                uniform(&mut rng, i.duration_s),
            )
        });
        let (timing, dwell_s) = reference_motor();
        Ok(Worker {
            profile,
            rng,
            tolerance: crate::model::DEFAULT_TOLERANCE_M,
            done: 0,
            idle_at,
            timing,
            dwell_s,
        })
    }

    /// A worker who moves with another motor timing than the reference person's (the unit
    /// tests of the adapter use one of their own): one stroke per axis (the simulated hand
    /// plays one).
    pub fn with_motor(
        profile: WorkerProfile,
        seed: u64,
        timing: Stroke,
        dwell_s: f64,
    ) -> Result<Worker, ProfileError> {
        if !timing.further.is_empty() {
            return Err(ProfileError(
                "a simulated worker's motor timing has one stroke per axis".into(),
            ));
        }
        let mut w = Worker::new(profile, seed)?;
        w.timing = timing;
        w.dwell_s = dwell_s;
        Ok(w)
    }

    pub fn profile(&self) -> &WorkerProfile {
        &self.profile
    }

    /// Performs the next action, starting at `start_s`.
    pub fn perform(&mut self, at: &ActionGeometry, start_s: f64) -> Performance {
        let tempo = match self.profile.pace_change {
            Some(p) if self.done >= p.after => p.tempo,
            _ => self.profile.tempo,
        };
        let tempo = uniform(&mut self.rng, tempo);
        let jitter = Normal::new(0.0, self.profile.jitter.max(1e-12)).expect("validated jitter");
        let beta: [Beta; 2] = std::array::from_fn(|_| Beta {
            time_scale: (tempo + jitter.sample(&mut self.rng)).max(0.05),
            time_shift: uniform(&mut self.rng, self.profile.delay_s),
            amplitude_scale: 1.0,
        });
        // An idle stretch, if this is its action: in the reach or the carry, partway through.
        let idle = match self.idle_at {
            Some((action, duration)) if action == self.done => Some((
                self.rng.random_bool(0.5),
                self.rng.random_range(0.3..0.7),
                duration,
            )),
            _ => None,
        };
        self.done += 1;

        let mut path = HandPath::new();
        let reach_pause = idle.filter(|i| i.0).map(|i| (i.1, i.2));
        let arrive_s = self.stroke(&mut path, &beta, at.start, at.object, start_s, reach_pause);
        let dwell = self.dwell_s * tempo;
        path.push(Segment::Hold {
            start_s: arrive_s,
            end_s: arrive_s + dwell,
            at: at.object,
        });
        let carry_s = arrive_s + dwell;
        let carry_pause = idle.filter(|i| !i.0).map(|i| (i.1, i.2));
        let release_s = self.stroke(&mut path, &beta, at.object, at.area, carry_s, carry_pause);
        Performance {
            path,
            arrive_s,
            grasp_s: arrive_s + 0.5 * dwell,
            carry_s,
            release_s,
            end_s: release_s,
            beta,
        }
    }

    /// Appends one stroke from `from` to `to` starting at `start_s`; returns when it ends.
    /// `pause` is (fraction of the stroke, duration).
    fn stroke(
        &mut self,
        path: &mut HandPath,
        beta: &[Beta; 2],
        from: Vec2,
        to: Vec2,
        start_s: f64,
        pause: Option<(f64, f64)>,
    ) -> f64 {
        let displacement = [to[0] - from[0], to[1] - from[1]];
        let nominal = Stroke::toward(&self.timing, &displacement);
        let mut axes: [Lognormal; 2] = std::array::from_fn(|i| beta[i].apply(&nominal.axes[i]));
        slow_to_hand_speed_bound(&mut axes);
        // Profiles that started before the clock's zero would leave part of the way behind:
        // stretch them so the hand ends at the target.
        let mut offset = [0.0; 2];
        for (a, o) in axes.iter_mut().zip(&mut offset) {
            let done = a.z(0.0).map_or(0.0, crate::lognormal::normal_cdf);
            a.d /= 1.0 - done;
            *o = a.travel(0.0);
        }
        let duration = axes
            .iter()
            .filter_map(|a| a.completion_time(self.tolerance))
            .fold(0.0, f64::max);
        match self.profile.motion {
            Motion::Lognormal => {
                let pause = pause_at(pause, duration);
                let end_s = start_s + duration + pause.map_or(0.0, |p| p.duration_s);
                path.push(Segment::Stroke {
                    start_s,
                    end_s,
                    from,
                    axes,
                    offset,
                    pause,
                });
                end_s
            }
            Motion::MinimumJerk {
                undershoot,
                tremor_m,
                tremor_hz,
            } => {
                let motion = (undershoot, tremor_m, tremor_hz);
                let segment =
                    self.submovements(motion, from, displacement, (start_s, duration), pause);
                let end_s = segment.end_s();
                path.push(segment);
                end_s
            }
        }
    }

    /// The same time budget as a lognormal stroke of `duration`, spent differently: a primary
    /// minimum-jerk movement that stops short, then a correction overlapping its end, with
    /// tremor.
    fn submovements(
        &mut self,
        (undershoot, tremor_m, tremor_hz): ([f64; 2], f64, [f64; 2]),
        from: Vec2,
        displacement: Vec2,
        (start_s, duration): (f64, f64),
        pause: Option<(f64, f64)>,
    ) -> Segment {
        let short = uniform(&mut self.rng, undershoot);
        let primary = duration.max(0.05);
        let correction = (0.3 * primary).max(0.15);
        let parts = vec![
            SubMove {
                start_s: 0.0,
                duration_s: primary,
                displacement: displacement.map(|d| d * (1.0 - short)),
            },
            SubMove {
                start_s: 0.8 * primary,
                duration_s: correction,
                displacement: displacement.map(|d| d * short),
            },
        ];
        let length = 0.8 * primary + correction;
        let tremor = (tremor_m > 0.0).then(|| Tremor {
            amplitude_m: tremor_m,
            frequency_hz: uniform(&mut self.rng, tremor_hz),
            phase: [
                self.rng.random_range(0.0..std::f64::consts::TAU),
                self.rng.random_range(0.0..std::f64::consts::TAU),
            ],
        });
        let pause = pause_at(pause, length);
        Segment::Submovements {
            start_s,
            end_s: start_s + length + pause.map_or(0.0, |p| p.duration_s),
            from,
            parts,
            tremor,
            pause,
        }
    }
}

/// Records demonstrations of `profile`: one trial per geometry (the hand still for 0.2 s, the
/// action, still for 0.2 s), sampled at `rate_hz` with Gaussian noise of `noise_m` on each
/// coordinate, as a motion-capture system would give them.
pub fn demonstrate(
    profile: &WorkerProfile,
    geometries: &[ActionGeometry],
    rate_hz: f64,
    noise_m: f64,
    seed: u64,
) -> Result<Vec<crate::trajectory::Trial>, ProfileError> {
    let mut worker = Worker::new(profile.clone(), seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(1));
    let noise =
        Normal::new(0.0, noise_m.max(0.0)).map_err(|e| ProfileError(format!("noise_m: {e}")))?;
    let mut trials = Vec::with_capacity(geometries.len());
    for (i, g) in geometries.iter().enumerate() {
        let p = worker.perform(g, 0.2);
        let samples = ((p.end_s + 0.2) * rate_hz).ceil() as usize + 1;
        let mut trial = crate::trajectory::Trial {
            name: format!("{:03}", i + 1),
            first_line: 0,
            t: Vec::with_capacity(samples),
            x: Vec::with_capacity(samples),
            y: Vec::with_capacity(samples),
        };
        for k in 0..samples {
            let t = k as f64 / rate_hz;
            let [x, y] = p.path.position(t);
            trial.t.push(t);
            trial.x.push(x + noise.sample(&mut rng));
            trial.y.push(y + noise.sample(&mut rng));
        }
        trials.push(trial);
    }
    Ok(trials)
}

/// A pause at `fraction` of a stroke of `length_s`, for `duration_s`.
fn pause_at(pause: Option<(f64, f64)>, length_s: f64) -> Option<Pause> {
    pause.map(|(fraction, duration_s)| Pause {
        at_s: fraction * length_s,
        duration_s,
    })
}

fn uniform(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    if range[1] > range[0] {
        rng.random_range(range[0]..range[1])
    } else {
        range[0]
    }
}

/// The fastest a simulated hand moves in the table plane, m/s: ISO 13855's approach speed of
/// the hands near a hazard (2.0 m/s), less 0.1 m/s for the hand's rise and descent. The
/// reference person's strokes last about 0.8 s whatever their length, so a long reach would
/// otherwise be faster than any bound a safety layer may assume.
pub const MAX_PLANAR_HAND_SPEED_MPS: f64 = 1.9;

/// Stretches a stroke in time (about the clock's zero) so that its planar speed stays within
/// [`MAX_PLANAR_HAND_SPEED_MPS`]: a person makes a long reach a little slower.
fn slow_to_hand_speed_bound(axes: &mut [Lognormal; 2]) {
    // A little under the bound: the sampled peak may miss the true one by a hair.
    let c = planar_peak_speed(axes) / (0.995 * MAX_PLANAR_HAND_SPEED_MPS);
    if c > 1.0 {
        stretch_in_time(axes, c);
    }
}
