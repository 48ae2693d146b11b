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
//! // Another kind of work under the same seed: other numbers.
//! assert_ne!(a, stream(7, 1, 3).random::<u64>());
//! ```

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The stream of unit `index` of the work called `domain` (a constant that
/// tells kinds of work apart, 0 where a run has one kind) under `seed`.
///
/// The ChaCha8 generator is keyed by `seed` and `domain` and set to stream
/// `index`. Domain 0 keys it as `rand`'s `seed_from_u64(seed)` does, the
/// streams every seeded figure of the toolkit has come from; another
/// domain's key holds `seed` and `domain` side by side (bytes 0-7 and 8-15,
/// little-endian) and a fixed tag (bytes 16-31). So two keys of other
/// domains never coincide, and a domain-0 key meets one of them only if
/// `rand`'s expansion of some seed ended in the tag, a chance of about
/// 2^-64 over all seeds. A key gives the same numbers on every platform
/// and run.
pub fn stream(seed: u64, domain: u64, index: u64) -> ChaCha8Rng {
    let mut rng = if domain == 0 {
        ChaCha8Rng::seed_from_u64(seed)
    } else {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(&domain.to_le_bytes());
        key[16..].copy_from_slice(DOMAIN_TAG);
        ChaCha8Rng::from_seed(key)
    };
    rng.set_stream(index);
    rng
}

/// The last 16 bytes of the key of a stream whose domain is not 0.
const DOMAIN_TAG: &[u8; 16] = b"pomdp-core seeds";

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn different_seeds_and_domains_give_different_streams() {
        // Combining seed and domain by XOR made (1, 0) and (0, 1), and
        // every other pair with equal `seed ^ domain`, share their streams.
        // Domain 0 keeps the streams that seeded figures came from.
        assert_eq!(stream(9, 0, 2).next_u64(), {
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            rng.set_stream(2);
            rng.next_u64()
        });
        let first = |seed, domain| stream(seed, domain, 0).next_u64();
        assert_ne!(first(1, 0), first(0, 1));
        let mut seen = std::collections::HashMap::new();
        for seed in 0..64 {
            for domain in 0..64 {
                if let Some(other) = seen.insert(first(seed, domain), (seed, domain)) {
                    panic!("({seed}, {domain}) gives the stream of {other:?}");
                }
            }
        }
        // The index selects the stream within a key.
        assert_ne!(stream(3, 5, 0).next_u64(), stream(3, 5, 1).next_u64());
    }
}
