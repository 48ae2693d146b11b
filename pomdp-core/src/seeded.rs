//! Seeded random streams that do not depend on how work is spread over
//! threads: every unit of work (an episode, a scene, a belief expansion)
//! draws from its own ChaCha stream, keyed by the run's seed, the kind of
//! work and the unit's index, so a seed gives the same results on any
//! number of threads.
//!
//! ```
//! use pomdp_core::seeded::stream;
//! use rand::Rng;
//!
//! // The same key gives the same numbers; another index, other numbers.
//! let a: u64 = stream(7, 0, 3).random();
//! assert_eq!(a, stream(7, 0, 3).random::<u64>());
//! assert_ne!(a, stream(7, 0, 4).random::<u64>());
//! ```

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The stream of unit `index` of the work called `domain` (a constant that
/// tells kinds of work apart, 0 where a run has one kind) under `seed`.
///
/// The ChaCha8 generator is seeded with `seed ^ domain` and set to stream
/// `index`; keys with the same `seed ^ domain` therefore share their streams.
pub fn stream(seed: u64, domain: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ domain);
    rng.set_stream(index);
    rng
}
