//! A hand path in the table plane: strokes that follow lognormal profiles, strokes made of
//! minimum-jerk sub-movements with tremor, pauses, holds.

use crate::lognormal::Lognormal;

/// A point or vector in the table plane (x, y), metres.
pub type Vec2 = [f64; 2];

/// A stop in the middle of a stroke: the hand freezes, then carries on where it stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pause {
    /// Stroke clock at which the hand stops, seconds.
    pub at_s: f64,
    pub duration_s: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Segment {
    /// The hand moves from `from` along one lognormal per axis, on a clock that starts at
    /// `start_s`; `offset` is the travel the profiles had already made at clock 0, removed so
    /// the path is continuous.
    Stroke {
        start_s: f64,
        end_s: f64,
        from: Vec2,
        axes: [Lognormal; 2],
        offset: Vec2,
        pause: Option<Pause>,
    },
    /// The hand moves from `from` by a sum of minimum-jerk sub-movements (on a clock that
    /// starts at `start_s`), with tremor on top: motion the sigma-lognormal model cannot
    /// express exactly.
    Submovements {
        start_s: f64,
        end_s: f64,
        from: Vec2,
        parts: Vec<SubMove>,
        tremor: Option<Tremor>,
        pause: Option<Pause>,
    },
    /// The hand stays at `at`.
    Hold { start_s: f64, end_s: f64, at: Vec2 },
}

/// One minimum-jerk sub-movement (Flash & Hogan 1985): `displacement` covered between clock
/// `start_s` and `start_s + duration_s` along `10τ³ − 15τ⁴ + 6τ⁵`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubMove {
    pub start_s: f64,
    pub duration_s: f64,
    pub displacement: Vec2,
}

impl SubMove {
    fn state(&self, clock: f64) -> (Vec2, Vec2) {
        let tau = ((clock - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / self.duration_s;
        (
            self.displacement.map(|d| d * s),
            self.displacement.map(|d| d * ds),
        )
    }
}

/// Physiological tremor: a sinusoid per axis, faded in and out over the stroke (`sin²`), so
/// the stroke still starts and ends where it should.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tremor {
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub phase: Vec2,
}

impl Tremor {
    fn state(&self, clock: f64, length_s: f64) -> (Vec2, Vec2) {
        use std::f64::consts::PI;
        let w = 2.0 * PI * self.frequency_hz;
        let k = PI / length_s;
        let (env, denv) = ((k * clock).sin().powi(2), k * (2.0 * k * clock).sin());
        let pos = self
            .phase
            .map(|p| self.amplitude_m * env * (w * clock + p).sin());
        let vel = self.phase.map(|p| {
            self.amplitude_m * (denv * (w * clock + p).sin() + env * w * (w * clock + p).cos())
        });
        (pos, vel)
    }
}

/// A stroke's clock at absolute time t, with a pause taken out; and whether the hand moves.
fn stroke_clock(t: f64, start_s: f64, end_s: f64, pause: Option<&Pause>) -> (f64, bool) {
    let mut clock = t.clamp(start_s, end_s) - start_s;
    let mut moving = t < end_s;
    if let Some(p) = pause {
        if clock >= p.at_s + p.duration_s {
            clock -= p.duration_s;
        } else if clock >= p.at_s {
            clock = p.at_s;
            moving = false;
        }
    }
    (clock, moving)
}

impl Segment {
    pub fn start_s(&self) -> f64 {
        match self {
            Segment::Stroke { start_s, .. }
            | Segment::Submovements { start_s, .. }
            | Segment::Hold { start_s, .. } => *start_s,
        }
    }

    pub fn end_s(&self) -> f64 {
        match self {
            Segment::Stroke { end_s, .. }
            | Segment::Submovements { end_s, .. }
            | Segment::Hold { end_s, .. } => *end_s,
        }
    }

    /// Position and velocity at absolute time t (clamped to the segment).
    pub fn state(&self, t: f64) -> (Vec2, Vec2) {
        match self {
            Segment::Hold { at, .. } => (*at, [0.0; 2]),
            Segment::Stroke {
                start_s,
                end_s,
                from,
                axes,
                offset,
                pause,
            } => {
                let (clock, moving) = stroke_clock(t, *start_s, *end_s, pause.as_ref());
                let pos = std::array::from_fn(|i| from[i] + axes[i].travel(clock) - offset[i]);
                let vel =
                    std::array::from_fn(|i| if moving { axes[i].velocity(clock) } else { 0.0 });
                (pos, vel)
            }
            Segment::Submovements {
                start_s,
                end_s,
                from,
                parts,
                tremor,
                pause,
            } => {
                let (clock, moving) = stroke_clock(t, *start_s, *end_s, pause.as_ref());
                let (mut pos, mut vel) = (*from, [0.0; 2]);
                let length = end_s - start_s - pause.map_or(0.0, |p| p.duration_s);
                let tremor = tremor.map(|tr| tr.state(clock, length.max(1e-9)));
                for (p, v) in parts.iter().map(|m| m.state(clock)).chain(tremor) {
                    for i in 0..2 {
                        pos[i] += p[i];
                        vel[i] += v[i];
                    }
                }
                (pos, if moving { vel } else { [0.0; 2] })
            }
        }
    }
}

/// Consecutive segments; before the first the hand is at its start, after the last at its end.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HandPath {
    segments: Vec<Segment>,
}

impl HandPath {
    pub fn new() -> HandPath {
        HandPath::default()
    }

    /// Appends a segment; it should start where the path ends.
    pub fn push(&mut self, segment: Segment) {
        self.segments.push(segment);
    }

    pub fn extend(&mut self, other: HandPath) {
        self.segments.extend(other.segments);
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    pub fn start_s(&self) -> f64 {
        self.segments.first().map_or(0.0, Segment::start_s)
    }

    pub fn end_s(&self) -> f64 {
        self.segments.last().map_or(0.0, Segment::end_s)
    }

    /// Position and velocity at time t.
    pub fn state(&self, t: f64) -> (Vec2, Vec2) {
        let Some(first) = self.segments.first() else {
            return ([0.0; 2], [0.0; 2]);
        };
        if t < first.start_s() {
            return (first.state(first.start_s()).0, [0.0; 2]);
        }
        // The last segment that has started.
        let i = self
            .segments
            .partition_point(|s| s.start_s() <= t)
            .saturating_sub(1);
        let (pos, vel) = self.segments[i].state(t);
        if t >= self.segments[i].end_s() {
            (pos, [0.0; 2])
        } else {
            (pos, vel)
        }
    }

    pub fn position(&self, t: f64) -> Vec2 {
        self.state(t).0
    }
}
