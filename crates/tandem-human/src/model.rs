//! Movements (strokes of one lognormal per axis, overlapping), actions (reach, grasp dwell,
//! carry) and the worker parameters β that rescale them.

use crate::lognormal::Lognormal;

/// The travel tolerance r: a stroke is complete when less than this is left to go on every
/// axis (metres). The design document (§4.1) makes the paper's "zero-crossing time" precise with it.
pub const DEFAULT_TOLERANCE_M: f64 = 0.002;

/// A worker's deviation from the nominal model along one axis (eq. 3 of the paper):
/// `t0' = S_t t0 + s_t`, `μ' = μ + ln S_t`, `D' = S_D D`. `S_t = 2` is twice as slow.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Beta {
    /// S_t: time scale.
    pub time_scale: f64,
    /// s_t: time shift, seconds.
    pub time_shift: f64,
    /// S_D: amplitude scale.
    pub amplitude_scale: f64,
}

impl Beta {
    /// The nominal worker: β = {1, 0, 1}.
    pub const NOMINAL: Beta = Beta {
        time_scale: 1.0,
        time_shift: 0.0,
        amplitude_scale: 1.0,
    };

    pub fn to_array(self) -> [f64; 3] {
        [self.time_scale, self.time_shift, self.amplitude_scale]
    }

    pub fn from_array(a: [f64; 3]) -> Beta {
        Beta {
            time_scale: a[0],
            time_shift: a[1],
            amplitude_scale: a[2],
        }
    }

    /// How many times slower than β alone a stroke whose nominal planar peak speed is
    /// `peak_over_bound` times the hand's speed bound must go to stay within it: the worker's
    /// β comes first (a slow worker's long reach may stay under the bound), the bound after.
    /// 1 when there is no bound or the stroke stays under it.
    pub fn bound_stretch(&self, peak_over_bound: Option<f64>) -> f64 {
        match peak_over_bound {
            Some(rho) if rho > 0.0 && self.time_scale > 0.0 => {
                let c = rho * self.amplitude_scale / self.time_scale;
                if c.is_finite() {
                    c.max(1.0)
                } else {
                    1.0
                }
            }
            _ => 1.0,
        }
    }

    /// β and then the speed bound, as one β: the bound's stretch `c` multiplies the time scale
    /// and the shift (the stroke is slowed about its clock's zero after β has moved it).
    pub fn within_bound(&self, peak_over_bound: Option<f64>) -> Beta {
        self.stretched(self.bound_stretch(peak_over_bound))
    }

    /// This β slowed `c` times more: time scale and shift times `c`.
    fn stretched(&self, c: f64) -> Beta {
        Beta {
            time_scale: self.time_scale * c,
            time_shift: self.time_shift * c,
            amplitude_scale: self.amplitude_scale,
        }
    }

    /// [`Beta::within_bound`] and its Jacobian `∂β'ᵢ/∂βⱼ` (rows: S_t', s_t', S_D'). At the
    /// bound the effective time scale is `ρ S_D` whatever S_t: a stroke at the hand's top speed
    /// says nothing of the worker's tempo (S_t reaches the adapter's gradient only through the
    /// stretched shift, `∂s_t'/∂S_t = −s_t c / S_t`).
    pub fn within_bound_jacobian(&self, peak_over_bound: Option<f64>) -> (Beta, [[f64; 3]; 3]) {
        let c = self.bound_stretch(peak_over_bound);
        let effective = self.stretched(c);
        let jacobian = match peak_over_bound {
            Some(rho) if c > 1.0 => {
                let (st, sh) = (self.time_scale, self.time_shift);
                [
                    [0.0, 0.0, rho],
                    [-sh * c / st, c, sh * rho / st],
                    [0.0, 0.0, 1.0],
                ]
            }
            _ => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        (effective, jacobian)
    }

    /// The stroke as this worker performs it (no speed bound: see [`Stroke`]).
    pub fn apply(&self, s: &Lognormal) -> Lognormal {
        Lognormal {
            d: self.amplitude_scale * s.d,
            t0: self.time_scale * s.t0 + self.time_shift,
            mu: s.mu + self.time_scale.ln(),
            sigma: s.sigma,
        }
    }
}

impl Default for Beta {
    fn default() -> Self {
        Beta::NOMINAL
    }
}

/// One movement on its own clock (t = 0 when the stroke's phase starts): a stroke of one
/// lognormal per axis, and the strokes that overlap it (`further`: a correction, a second push;
/// the kinematic theory's vector sum, per axis). The velocity is the sum of all of them, and
/// the movement is complete when every one is. A worker performs every stroke under the same
/// β and then, if that would be faster than the hand's bound, slower in time
/// ([`Beta::within_bound`], from how close the nominal movement comes to the bound); every
/// duration and velocity here is the bounded one.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stroke {
    pub axes: Vec<Lognormal>,
    /// Further strokes of the movement, each one lognormal per axis (as `axes`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub further: Vec<Vec<Lognormal>>,
    /// The nominal movement's planar peak speed over the hand's speed bound (`None`: no bound).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_over_bound: Option<f64>,
}

impl Stroke {
    /// A plausible human stroke of about a second on each of two axes, with unit amplitudes
    /// (move it with [`Stroke::toward`]): for examples, tests and benchmarks, not a fitted
    /// model.
    pub fn example() -> Stroke {
        let a = Lognormal {
            d: 1.0,
            t0: -0.05,
            mu: -0.6,
            sigma: 0.3,
        };
        Stroke::unbounded(vec![
            a,
            Lognormal {
                t0: -0.04,
                mu: -0.62,
                ..a
            },
        ])
    }

    /// A movement of two strokes on each of two axes with amplitudes summing to 1 (move it
    /// with [`Stroke::toward`]): a primary stroke over 80 % of the way and a correction over
    /// the rest, starting as the primary slows. For examples, tests and benchmarks.
    pub fn corrected_example() -> Stroke {
        let primary = Lognormal {
            d: 0.8,
            t0: -0.05,
            mu: -0.9,
            sigma: 0.3,
        };
        let correction = Lognormal {
            d: 0.2,
            t0: 0.45,
            mu: -1.5,
            sigma: 0.25,
        };
        Stroke {
            further: vec![vec![correction; 2]],
            ..Stroke::unbounded(vec![primary; 2])
        }
    }

    /// A single stroke the hand's speed bound does not limit.
    pub fn unbounded(axes: Vec<Lognormal>) -> Stroke {
        Stroke {
            axes,
            further: Vec::new(),
            peak_over_bound: None,
        }
    }

    /// Every lognormal of the movement with its axis: the first stroke's, then the further ones'.
    pub fn components(&self) -> impl Iterator<Item = (usize, &Lognormal)> + '_ {
        std::iter::once(&self.axes)
            .chain(&self.further)
            .flat_map(|stroke| stroke.iter().enumerate())
    }

    /// The lognormals of one axis, first stroke first.
    pub fn axis(&self, axis: usize) -> Vec<Lognormal> {
        self.components()
            .filter(|(a, _)| *a == axis)
            .map(|(_, l)| *l)
            .collect()
    }

    /// The components as a worker under `beta` (one per axis) performs them, within the
    /// bound, with their axes. Each axis is stretched by its own β's factor: exact when the
    /// axes share their tempo, as the simulated hand's nearly do (2 % jitter); the hand itself
    /// slows both by one factor, from its planar peak.
    pub fn performed<'a>(
        &'a self,
        beta: &'a [Beta],
    ) -> impl Iterator<Item = (usize, Lognormal)> + 'a {
        let bound = self.peak_over_bound;
        self.components()
            .filter_map(move |(axis, a)| beta.get(axis).map(|b| (axis, b, a)))
            .map(move |(axis, b, a)| (axis, b.within_bound(bound).apply(a)))
    }

    /// The nominal timing of `timing` moved to a new displacement: the lognormal timing
    /// parameters describe the worker's motor response, the amplitude comes from the scene.
    /// Each axis's displacement is shared among its strokes as the timing's amplitudes share
    /// their sum (a single stroke takes all of it; so does the first where they sum to 0).
    pub fn toward(timing: &Stroke, displacement: &[f64]) -> Stroke {
        let total: Vec<f64> = (0..timing.axes.len())
            .map(|axis| timing.axis(axis).iter().map(|a| a.d).sum())
            .collect();
        let moved = |stroke: &[Lognormal], first: bool| -> Vec<Lognormal> {
            stroke
                .iter()
                .zip(displacement)
                .zip(&total)
                .map(|((a, d), sum)| {
                    let share = match (*sum != 0.0, first) {
                        (true, _) => a.d / sum,
                        (false, true) => 1.0,
                        (false, false) => 0.0,
                    };
                    Lognormal { d: share * d, ..*a }
                })
                .collect()
        };
        Stroke {
            axes: moved(&timing.axes, true),
            further: timing.further.iter().map(|s| moved(s, false)).collect(),
            peak_over_bound: None,
        }
    }

    /// Completion time under β (one per axis): the latest stroke of any axis to get within
    /// `tolerance` of its end; axes with nothing to travel do not count. Never before the
    /// stroke's start.
    pub fn completion_time(&self, beta: &[Beta], tolerance: f64) -> f64 {
        self.performed(beta)
            .filter_map(|(_, a)| a.completion_time(tolerance))
            .fold(0.0, f64::max)
    }

    /// The fastest the nominal stroke moves in the plane, m/s, before any bound. The planar speed² is a
    /// sum of unimodal terms, so it peaks between the axes' own peaks (between the strokes'
    /// peaks when an axis's strokes move the same way; with a stroke back against another, 400
    /// samples over the whole movement): 64 samples there
    /// (the planner asks this of every stroke it plans, so it is kept cheap; the simulated
    /// worker samples its whole stroke, [`planar_peak_speed`]).
    pub fn planar_peak_speed(&self) -> f64 {
        let moving = || {
            self.components()
                .filter(|(_, a)| a.d != 0.0)
                .map(|(_, a)| a.peak_time())
        };
        let from = moving().fold(f64::INFINITY, f64::min);
        let to = moving().fold(f64::NEG_INFINITY, f64::max);
        if !(from.is_finite() && to.is_finite()) {
            return 0.0;
        }
        let components: Vec<(usize, Lognormal)> =
            self.components().map(|(axis, a)| (axis, *a)).collect();
        if self.against_each_other() {
            // A stroke back against another: the sum may peak outside their peaks.
            return whole_peak(&components);
        }
        sampled_peak(&components, from, to, 64)
    }

    /// Whether some axis has strokes moving opposite ways.
    fn against_each_other(&self) -> bool {
        !self.further.is_empty()
            && (0..self.axes.len()).any(|axis| {
                let signs = self
                    .axis(axis)
                    .iter()
                    .filter(|a| a.d != 0.0)
                    .map(|a| a.d > 0.0)
                    .collect::<Vec<_>>();
                signs.windows(2).any(|w| w[0] != w[1])
            })
    }

    /// This stroke under the hand's speed bound `bound_mps` (ignored unless positive):
    /// a worker slows it in time, after their own β, as far as needed to stay within it.
    pub fn within_speed(&self, bound_mps: f64) -> Stroke {
        let rho = self.planar_peak_speed() / bound_mps;
        Stroke {
            peak_over_bound: (bound_mps > 0.0 && rho.is_finite()).then_some(rho),
            ..self.clone()
        }
    }

    /// Velocity on every axis at stroke time `t` under β.
    pub fn velocity(&self, beta: &[Beta], t: f64, out: &mut Vec<f64>) {
        self.per_axis(beta, out, |a| a.velocity(t));
    }

    /// Travel on every axis from the movement's start to stroke time `t` under β.
    pub fn travel(&self, beta: &[Beta], t: f64, out: &mut Vec<f64>) {
        self.per_axis(beta, out, |a| a.travel(t));
    }

    /// `f` of every performed component, summed per axis into `out`.
    fn per_axis(&self, beta: &[Beta], out: &mut Vec<f64>, f: impl Fn(&Lognormal) -> f64) {
        out.clear();
        let axes = self
            .components()
            .map(|(axis, _)| axis + 1)
            .max()
            .unwrap_or(0);
        out.resize(axes.min(beta.len()), 0.0);
        for (axis, a) in self.performed(beta) {
            out[axis] += f(&a);
        }
    }
}

/// The fastest planar speed of a stroke's axes together, sampled 400 times from its start to
/// where every axis is within 0.1 mm of its end, m/s.
pub fn planar_peak_speed(axes: &[Lognormal]) -> f64 {
    let components: Vec<(usize, Lognormal)> = axes.iter().copied().enumerate().collect();
    whole_peak(&components)
}

/// The fastest planar speed of `components` (summed per axis), sampled 400 times from the
/// earliest start to where every one is within 0.1 mm of its end, m/s.
fn whole_peak(components: &[(usize, Lognormal)]) -> f64 {
    let start = components
        .iter()
        .map(|c| c.1.t0)
        .fold(f64::INFINITY, f64::min);
    let end = components
        .iter()
        .filter_map(|c| c.1.completion_time(1e-4))
        .fold(start, f64::max);
    sampled_peak(components, start, end, 400)
}

/// The largest planar speed of `components` (axis, lognormal; summed per axis) at
/// `samples + 1` evenly spaced times from `from` to `to`.
fn sampled_peak(components: &[(usize, Lognormal)], from: f64, to: f64, samples: usize) -> f64 {
    let axes = components.iter().map(|c| c.0 + 1).max().unwrap_or(0);
    let mut v = vec![0.0; axes];
    (0..=samples)
        .map(|i| {
            let t = from + (to - from) * i as f64 / samples as f64;
            v.iter_mut().for_each(|x| *x = 0.0);
            for (axis, a) in components {
                v[*axis] += a.velocity(t);
            }
            v.iter().map(|x| x * x).sum::<f64>().sqrt()
        })
        .fold(0.0, f64::max)
}

/// Stretches a stroke's axes `c` times in time about the clock's zero (the same path, `c`
/// times slower).
pub fn stretch_in_time(axes: &mut [Lognormal], c: f64) {
    for a in axes.iter_mut() {
        a.t0 *= c;
        a.mu += c.ln();
    }
}

/// An action as the human does it: reach for the object, hold while grasping, carry it to its
/// area.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActionModel {
    pub reach: Stroke,
    pub dwell_s: f64,
    pub carry: Stroke,
}

/// Which part of an action the hand is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Reach,
    Dwell,
    Carry,
}

/// The grasp dwell under β: the nominal dwell times the mean time scale of the axes (a slow
/// worker is slow to grasp too).
pub fn dwell_under(dwell_s: f64, beta: &[Beta]) -> f64 {
    if beta.is_empty() {
        return dwell_s;
    }
    dwell_s * beta.iter().map(|b| b.time_scale).sum::<f64>() / beta.len() as f64
}

impl ActionModel {
    /// The whole action's duration under β.
    pub fn duration(&self, beta: &[Beta], tolerance: f64) -> f64 {
        self.reach.completion_time(beta, tolerance)
            + dwell_under(self.dwell_s, beta)
            + self.carry.completion_time(beta, tolerance)
    }

    /// What remains of the action when `clock` seconds have passed in `phase`, under β.
    /// A phase that has overrun its prediction counts as about to end (nothing negative).
    pub fn remaining(&self, beta: &[Beta], tolerance: f64, phase: Phase, clock: f64) -> f64 {
        let carry = self.carry.completion_time(beta, tolerance);
        let dwell = dwell_under(self.dwell_s, beta);
        match phase {
            Phase::Reach => {
                (self.reach.completion_time(beta, tolerance) - clock).max(0.0) + dwell + carry
            }
            Phase::Dwell => (dwell - clock).max(0.0) + carry,
            Phase::Carry => (carry - clock).max(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound's Jacobian is the derivative of the effective β, under the bound and at it.
    #[test]
    fn the_bounds_jacobian_matches_finite_differences() {
        let rho = Some(1.4);
        for b in [
            [2.0, 0.1, 1.0],  // slow: under the bound
            [1.0, 0.08, 1.1], // at the reference tempo: at the bound
        ] {
            let (_, jacobian) = Beta::from_array(b).within_bound_jacobian(rho);
            for j in 0..3 {
                let h = 1e-6;
                let (mut up, mut down) = (b, b);
                up[j] += h;
                down[j] -= h;
                let at = |x: [f64; 3]| Beta::from_array(x).within_bound(rho).to_array();
                let (u, d) = (at(up), at(down));
                for k in 0..3 {
                    let numeric = (u[k] - d[k]) / (2.0 * h);
                    assert!(
                        (jacobian[k][j] - numeric).abs() < 1e-6,
                        "{b:?} d{k}/d{j}: {} vs {numeric}",
                        jacobian[k][j]
                    );
                }
            }
        }
        // At the bound the effective tempo does not depend on the worker's.
        let at_bound = |st: f64| {
            Beta::from_array([st, 0.0, 1.0])
                .within_bound(rho)
                .time_scale
        };
        assert!((at_bound(0.9) - at_bound(1.2)).abs() < 1e-12);
        assert_eq!(Beta::NOMINAL.within_bound(None), Beta::NOMINAL);
    }

    /// A movement of two strokes moved to a displacement: each stroke keeps its share of
    /// each axis's travel, either way; amplitudes summing to 0 give the first stroke all of
    /// it; velocity and travel are the strokes' sums and the movement ends with its last.
    #[test]
    fn a_movement_keeps_its_strokes_shares() {
        // The correction a little later, so that it ends last at this displacement.
        let mut timing = Stroke::corrected_example();
        for c in &mut timing.further[0] {
            c.t0 = 0.6;
        }
        let (primary, correction) = (timing.axes[0], timing.further[0][0]);
        let m = Stroke::toward(&timing, &[0.5, -0.3]);
        assert!((m.axes[0].d - 0.4).abs() < 1e-12 && (m.further[0][0].d - 0.1).abs() < 1e-12);
        assert!((m.axes[1].d + 0.24).abs() < 1e-12 && (m.further[0][1].d + 0.06).abs() < 1e-12);
        let nominal = [Beta::NOMINAL; 2];
        let (mut v, mut x) = (Vec::new(), Vec::new());
        m.velocity(&nominal, 0.6, &mut v);
        m.travel(&nominal, 10.0, &mut x);
        let sum = m.axes[0].velocity(0.6) + m.further[0][0].velocity(0.6);
        assert!((v[0] - sum).abs() < 1e-12);
        assert!(
            (x[0] - 0.5).abs() < 1e-9 && (x[1] + 0.3).abs() < 1e-9,
            "{x:?}"
        );
        let r = DEFAULT_TOLERANCE_M;
        let last = m.further[0][0].completion_time(r).unwrap();
        assert!(last > m.axes[0].completion_time(r).unwrap());
        assert!((m.completion_time(&nominal, r) - last).abs() < 1e-12);
        // Amplitudes that cancel: the first stroke takes the displacement, the other none.
        let cancelling = Stroke {
            further: vec![vec![
                Lognormal {
                    d: -0.8,
                    ..correction
                };
                2
            ]],
            ..Stroke::unbounded(vec![primary; 2])
        };
        let c = Stroke::toward(&cancelling, &[0.5, 0.0]);
        assert_eq!((c.axes[0].d, c.further[0][0].d), (0.5, 0.0));
        // The further strokes survive a scene's JSON; a single stroke writes none.
        let back: Stroke = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        let single = serde_json::to_string(&Stroke::example()).unwrap();
        assert!(!single.contains("further"), "{single}");
    }

    #[test]
    fn a_slow_worker_is_slow_to_grasp_too() {
        let m = ActionModel {
            reach: Stroke::example(),
            dwell_s: 0.3,
            carry: Stroke::example(),
        };
        let r = DEFAULT_TOLERANCE_M;
        let slow = [Beta {
            time_scale: 2.0,
            ..Beta::NOMINAL
        }; 2];
        let strokes = |b: &[Beta]| m.reach.completion_time(b, r) + m.carry.completion_time(b, r);
        // The dwell doubles with the tempo, in the whole duration and in what remains of it.
        assert!((m.duration(&slow, r) - strokes(&slow) - 0.6).abs() < 1e-12);
        let nominal = [Beta::NOMINAL; 2];
        assert!((m.duration(&nominal, r) - strokes(&nominal) - 0.3).abs() < 1e-12);
        let carry = m.carry.completion_time(&slow, r);
        assert!((m.remaining(&slow, r, Phase::Dwell, 0.1) - (0.5 + carry)).abs() < 1e-12);
    }
}
