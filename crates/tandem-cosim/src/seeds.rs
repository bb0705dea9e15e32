//! The episode's random streams, split from its seed.
//!
//! Every random draw of an episode comes from one of these streams. Stream `k` of episode seed
//! `s` is seeded with the first 64-bit word of ChaCha8 keyed by `s` on stream `k`
//! ([`derive`]): a pseudo-random function of `s`, so that knowing one stream's seed tells
//! nothing of another's (recovering `s` from it means breaking ChaCha), and adding a stream
//! changes no other.
//!
//! | stream | side | what draws from it |
//! |---|---|---|
//! | 0 | truth | the simulated worker (its tempo, its strokes) |
//! | 1 | truth | the hand tracker and the camera (their noise) |
//! | 2 | truth | the skeleton tracker (its noise) |
//! | 3 | truth | the vacuum sensor (its noise) |
//! | 4 | decision | the belief's duration sampler |
//! | 5 | decision | the scoring of the belief's predictions |
//! | 6 | decision | recorders' samples of the belief |
//!
//! The decision side gets a [`DecisionSeed`]: its three streams, derived again from stream
//! 4's seed, never the episode seed or a truth stream (its fields are private to this module).

use rand::rngs::ChaCha8Rng;
use rand::{Rng, SeedableRng};

/// The seed of stream `stream` of `seed`.
pub fn derive(seed: u64, stream: u64) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng.next_u64()
}

/// An episode's streams.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Streams {
    seed: u64,
}

impl Streams {
    pub(crate) fn new(seed: u64) -> Streams {
        Streams { seed }
    }
    pub(crate) fn worker(&self) -> u64 {
        derive(self.seed, 0)
    }
    pub(crate) fn sensors(&self) -> u64 {
        derive(self.seed, 1)
    }
    pub(crate) fn tracker(&self) -> u64 {
        derive(self.seed, 2)
    }
    pub(crate) fn vacuum(&self) -> u64 {
        derive(self.seed, 3)
    }
    /// What the decision side may draw from.
    pub(crate) fn decision(&self) -> DecisionSeed {
        DecisionSeed(derive(self.seed, 4))
    }
}

/// The decision side's randomness: the only seed it holds (it is written to percept logs, so
/// that a replay draws what the run drew).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecisionSeed(u64);

impl DecisionSeed {
    /// The seed as a percept log stores it.
    pub fn value(self) -> u64 {
        self.0
    }
    /// A seed read from a percept log's header (crate-private: nothing outside builds one
    /// from a number of its choosing, the worker's seed say).
    pub(crate) fn from_log(value: u64) -> DecisionSeed {
        DecisionSeed(value)
    }
    pub(crate) fn belief(self) -> u64 {
        derive(self.0, 0)
    }
    pub(crate) fn scoring(self) -> u64 {
        derive(self.0, 1)
    }
    pub(crate) fn recorder(self) -> u64 {
        derive(self.0, 2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The streams differ from each other and from the seed, the decision side's among
    /// them; and nothing the decision side holds is a truth stream's seed or the episode's.
    #[test]
    fn the_decision_side_cannot_reach_the_truths_seeds() {
        for seed in [0u64, 1, 2, 42, u64::MAX] {
            let s = Streams::new(seed);
            let d = s.decision();
            let truth = [seed, s.worker(), s.sensors(), s.tracker(), s.vacuum()];
            let decision = [d.value(), d.belief(), d.scoring(), d.recorder()];
            let mut all: Vec<u64> = truth.iter().chain(&decision).copied().collect();
            all.sort_unstable();
            all.dedup();
            assert_eq!(all.len(), truth.len() + decision.len(), "seed {seed}");
            // Neighbouring seeds give unrelated streams (an offset scheme would not).
            assert_ne!(Streams::new(seed.wrapping_add(1)).worker(), s.sensors());
        }
    }
}
