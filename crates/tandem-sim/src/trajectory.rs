//! Joint trajectories: point-to-point segments on one trapezoidal time scaling, as short as
//! every joint's velocity and acceleration limits allow.
//!
//! All joints follow `q(t) = q0 + Δ s(t/T)`, where s accelerates for the first quarter of the
//! time, cruises, and decelerates for the last quarter. Joint j then peaks at `|Δ_j| / (0.75 T)`
//! in velocity and `|Δ_j| / (0.1875 T²)` in acceleration, so the shortest admissible T is the
//! largest over the joints of the two bounds. rapier's motors know nothing of URDF velocity
//! limits; this is where they are honoured.

/// Fraction of the time spent accelerating (and, again, decelerating).
const RAMP: f32 = 0.25;

/// One segment between two joint configurations.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub from: Vec<f32>,
    pub to: Vec<f32>,
    pub duration: f32,
}

impl Segment {
    /// The fastest segment from `from` to `to` within `max_velocity` and `max_acceleration`
    /// (per joint; a joint with a zero or non-finite limit does not constrain the time).
    pub fn fastest(
        from: &[f32],
        to: &[f32],
        max_velocity: &[f32],
        max_acceleration: &[f32],
    ) -> Segment {
        let mut duration: f32 = 0.0;
        for j in 0..from.len() {
            let d = (to[j] - from[j]).abs();
            if d == 0.0 {
                continue;
            }
            if max_velocity[j].is_finite() && max_velocity[j] > 0.0 {
                duration = duration.max(d / (max_velocity[j] * (1.0 - RAMP)));
            }
            if max_acceleration[j].is_finite() && max_acceleration[j] > 0.0 {
                duration = duration.max((d / (max_acceleration[j] * RAMP * (1.0 - RAMP))).sqrt());
            }
        }
        Segment {
            from: from.to_vec(),
            to: to.to_vec(),
            duration,
        }
    }

    /// Each joint's velocity at the middle of the segment (its peak, signed).
    pub fn peak_velocity(&self) -> Vec<f32> {
        let cruise = 1.0 / ((1.0 - RAMP) * self.duration.max(f32::EPSILON));
        self.from
            .iter()
            .zip(&self.to)
            .map(|(a, b)| (b - a) * cruise)
            .collect()
    }

    /// Position and velocity of every joint at time t into the segment (clamped).
    pub fn sample(&self, t: f32, position: &mut Vec<f32>, velocity: &mut Vec<f32>) {
        let (s, ds) = if self.duration <= 0.0 {
            (1.0, 0.0)
        } else {
            let tau = (t / self.duration).clamp(0.0, 1.0);
            let k = 1.0 / (RAMP * (1.0 - RAMP));
            let (s, ds) = if tau < RAMP {
                (0.5 * k * tau * tau, k * tau)
            } else if tau <= 1.0 - RAMP {
                ((tau - RAMP / 2.0) / (1.0 - RAMP), 1.0 / (1.0 - RAMP))
            } else {
                let r = 1.0 - tau;
                (1.0 - 0.5 * k * r * r, k * r)
            };
            (s, ds / self.duration)
        };
        position.clear();
        velocity.clear();
        for (a, b) in self.from.iter().zip(&self.to) {
            position.push(a + (b - a) * s);
            velocity.push((b - a) * ds);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_respect_the_limits_and_arrive() {
        let seg = Segment::fastest(&[0.0, 1.0], &[2.0, 0.5], &[1.0, 0.2], &[4.0, 4.0]);
        // Joint 1 binds: 0.5 / (0.2 × 0.75) = 3.33 s.
        assert!((seg.duration - 0.5 / 0.15).abs() < 1e-4, "{}", seg.duration);
        let (mut p, mut v) = (Vec::new(), Vec::new());
        let (mut peak_v, mut peak_a, mut last) = ([0.0f32; 2], [0.0f32; 2], vec![0.0, 0.0]);
        let dt = seg.duration / 2000.0;
        for k in 0..=2000 {
            seg.sample(k as f32 * dt, &mut p, &mut v);
            for j in 0..2 {
                peak_v[j] = peak_v[j].max(v[j].abs());
                if k > 0 {
                    peak_a[j] = peak_a[j].max(((v[j] - last[j]) / dt).abs());
                }
            }
            last = v.clone();
        }
        assert!(
            peak_v[0] <= 1.0 + 1e-3 && peak_v[1] <= 0.2 + 1e-3,
            "{peak_v:?}"
        );
        assert!(
            peak_a[0] <= 4.0 + 1e-2 && peak_a[1] <= 4.0 + 1e-2,
            "{peak_a:?}"
        );
        seg.sample(seg.duration, &mut p, &mut v);
        assert_eq!(p, [2.0, 0.5]);
        assert_eq!(v, [0.0, 0.0]);
        // Faster limits, shorter segment.
        assert!(
            Segment::fastest(&[0.0], &[1.0], &[2.0], &[8.0]).duration
                < Segment::fastest(&[0.0], &[1.0], &[1.0], &[4.0]).duration
        );
    }
}
