//! A seeded generator that can be copied, for a simulation forked in two.
//!
//! rand's ChaCha generators do not implement `Clone` (a copy that draws the same numbers
//! is easy to make by accident). A simulation that forks on purpose (paired episodes that
//! share their world while their planners decide alike, and part when they do not) needs a
//! copy that draws exactly what the original would have drawn next: the same key, stream and
//! position in the stream.

use std::ops::{Deref, DerefMut};

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;

#[derive(Debug)]
pub struct ForkableRng(ChaCha8Rng);

impl ForkableRng {
    pub fn seed_from_u64(seed: u64) -> ForkableRng {
        ForkableRng(ChaCha8Rng::seed_from_u64(seed))
    }
}

impl Clone for ForkableRng {
    fn clone(&self) -> ForkableRng {
        ForkableRng(ChaCha8Rng::deserialize_state(&self.0.serialize_state()))
    }
}

impl Deref for ForkableRng {
    type Target = ChaCha8Rng;
    fn deref(&self) -> &ChaCha8Rng {
        &self.0
    }
}

impl DerefMut for ForkableRng {
    fn deref_mut(&mut self) -> &mut ChaCha8Rng {
        &mut self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn a_copy_draws_what_the_original_draws_next() {
        // Copied fresh, inside a block and a word pair (three words drawn), and at the
        // generator's buffer boundary (64 words drawn).
        for words in [0, 3, 64] {
            let mut a = ForkableRng::seed_from_u64(7);
            for _ in 0..words {
                let _: u32 = a.random();
            }
            let mut b = a.clone();
            let from_a: Vec<u64> = (0..300).map(|_| a.random()).collect();
            let from_b: Vec<u64> = (0..300).map(|_| b.random()).collect();
            assert_eq!(from_a, from_b, "copied after {words} words");
        }
        // And a copy is not a restart from the seed.
        let mut a = ForkableRng::seed_from_u64(7);
        let _: u32 = a.random();
        let mut b = a.clone();
        let mut fresh = ForkableRng::seed_from_u64(7);
        assert_ne!(b.random::<u64>(), fresh.random::<u64>());
    }
}
