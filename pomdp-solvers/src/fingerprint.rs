//! Model fingerprints: what a policy file records of the model it was
//! computed for, so that loading it for another model of the same sizes is
//! an error instead of a silently wrong policy.
//!
//! A [`ModelFingerprint`] is the model's sizes and two 64-bit hashes, one
//! of its names and one of its numbers. Both hashes are FNV-1a 64 (Fowler,
//! Noll, Vo: offset basis `0xcbf29ce484222325`, prime `0x100000001b3`, one
//! byte at a time, the `fnv` crate's `FnvHasher`) over little-endian bytes,
//! so that they are the same on every platform and every Rust release
//! (unlike `std`'s `DefaultHasher`). The bytes, in order:
//!
//! - **names**: for the states, the actions and the observations in turn,
//!   the number of names as a `u64`, then each name as its length in bytes
//!   (a `u64`) and its UTF-8 bytes;
//! - **numbers**: the discount; the start belief, state by state; for each
//!   action and start state, the number of stored end states (a `u64`) and
//!   each one's index (a `u64`) and probability; for each action and
//!   observation, `Pr(o | s', a)` for every end state `s'`; for each action,
//!   `R(s, a)` for every state `s`. Every real number is the 8 bytes of its
//!   `f64` (`-0.0` as `0.0`).
//!
//! Transition rows are stored sorted and without zeros
//! ([`pomdp_core::SparseMatrix`]), so equal models hash alike however they
//! were built or read; writing a model to `.POMDP` or `.ron` and reading it
//! back keeps every number bit for bit, and so its fingerprint. Terminal
//! marks are left out: solvers see only the matrices, and the `.POMDP` form
//! does not keep them.

use std::fmt;
use std::hash::Hasher;

use fnv::FnvHasher;
use pomdp_core::Pomdp;
use serde::{Deserialize, Serialize};

use crate::alpha::AlphaSet;

/// What a policy records of the model it was computed for: the sizes, a
/// hash of the names and a hash of the numbers (see the
/// [module documentation](self) for the hash).
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::fingerprint::{ModelDifference, ModelFingerprint};
///
/// let tiger = TigerParams::default().build()?;
/// let fingerprint = ModelFingerprint::of(&tiger);
/// assert_eq!((fingerprint.states, fingerprint.actions, fingerprint.observations), (2, 3, 2));
/// assert_eq!(fingerprint.difference(&ModelFingerprint::of(&tiger)), None);
/// // A sharper ear is another model of the same sizes and names.
/// let keen = TigerParams { listen_accuracy: 0.9, ..TigerParams::default() }.build()?;
/// assert_eq!(fingerprint.difference(&ModelFingerprint::of(&keen)), Some(ModelDifference::Numbers));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFingerprint {
    /// Number of states.
    pub states: usize,
    /// Number of actions.
    pub actions: usize,
    /// Number of observations.
    pub observations: usize,
    /// FNV-1a 64 of the state, action and observation names; 16 hexadecimal
    /// digits in files.
    #[serde(with = "hex_hash")]
    pub names: u64,
    /// FNV-1a 64 of the discount, start belief, transitions, observations
    /// and rewards; 16 hexadecimal digits in files.
    #[serde(with = "hex_hash")]
    pub numbers: u64,
}

/// Which part of two fingerprints differs first, in the order the parts
/// are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelDifference {
    /// The numbers of states, actions or observations.
    Sizes,
    /// The names of states, actions or observations (same sizes).
    Names,
    /// The discount, start belief, transitions, observations or rewards
    /// (same sizes and names).
    Numbers,
}

impl ModelFingerprint {
    /// The fingerprint of `model`, in time linear in its stored entries.
    pub fn of(model: &Pomdp) -> Self {
        let mut names = FnvHasher::default();
        for space in [model.states(), model.actions(), model.observations()] {
            write_count(&mut names, space.len());
            for name in space.as_slice() {
                write_count(&mut names, name.len());
                names.write(name.as_bytes());
            }
        }
        let mut numbers = FnvHasher::default();
        write_real(&mut numbers, model.discount());
        for &p in model.start() {
            write_real(&mut numbers, p);
        }
        for a in 0..model.num_actions() {
            for (cols, vals) in model.transition(a).rows() {
                write_count(&mut numbers, cols.len());
                for (&s2, &p) in cols.iter().zip(vals) {
                    write_count(&mut numbers, s2 as usize);
                    write_real(&mut numbers, p);
                }
            }
        }
        for a in 0..model.num_actions() {
            let b = model.observation(a);
            for o in 0..b.observations() {
                for &p in b.column(o) {
                    write_real(&mut numbers, p);
                }
            }
        }
        for a in 0..model.num_actions() {
            for &r in model.reward_column(a) {
                write_real(&mut numbers, r);
            }
        }
        Self {
            states: model.num_states(),
            actions: model.num_actions(),
            observations: model.num_observations(),
            names: names.finish(),
            numbers: numbers.finish(),
        }
    }

    /// The first part in which `other` differs from this fingerprint
    /// (sizes, then names, then numbers), or `None` if they are equal.
    pub fn difference(&self, other: &Self) -> Option<ModelDifference> {
        if (self.states, self.actions, self.observations) != (other.states, other.actions, other.observations) {
            Some(ModelDifference::Sizes)
        } else if self.names != other.names {
            Some(ModelDifference::Names)
        } else if self.numbers != other.numbers {
            Some(ModelDifference::Numbers)
        } else {
            None
        }
    }

    /// Whether vectors fit the recorded sizes: one entry per state, and
    /// actions the model has. `None` if they do; else what is wrong, for a
    /// reader's message.
    pub(crate) fn misfit(&self, alphas: &AlphaSet) -> Option<String> {
        if alphas.num_states() != self.states {
            return Some(format!(
                "the vectors have {} entries, but the recorded model has {} states",
                alphas.num_states(),
                self.states
            ));
        }
        alphas
            .iter()
            .enumerate()
            .find(|(_, (a, _))| *a >= self.actions)
            .map(|(k, (a, _))| {
                format!(
                    "vector {k} has action {a}, but the recorded model has {} actions",
                    self.actions
                )
            })
    }

    /// The sizes in words: `2 states, 3 actions and 2 observations`.
    pub(crate) fn sizes(&self) -> String {
        format!(
            "{} states, {} actions and {} observations",
            self.states, self.actions, self.observations
        )
    }
}

impl fmt::Display for ModelFingerprint {
    /// `2 states, 3 actions and 2 observations, names 0123456789abcdef,
    /// numbers fedcba9876543210`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}, names {}, numbers {}",
            self.sizes(),
            hex_hash::format(self.names),
            hex_hash::format(self.numbers)
        )
    }
}

/// A count (a size, a length, an index) as the 8 little-endian bytes of a
/// `u64`.
fn write_count(hasher: &mut FnvHasher, n: usize) {
    hasher.write(&u64::try_from(n).unwrap_or(u64::MAX).to_le_bytes());
}

/// A real number as the 8 little-endian bytes of its `f64`, `-0.0` as
/// `0.0` (they are equal numbers).
fn write_real(hasher: &mut FnvHasher, x: f64) {
    let x = if x == 0.0 { 0.0 } else { x };
    hasher.write(&x.to_bits().to_le_bytes());
}

/// Hashes as 16 lowercase hexadecimal digits, in files and messages.
pub(crate) mod hex_hash {
    use serde::{Deserialize, Deserializer, Serializer, de::Error as _};

    use crate::error::echo;

    /// `hash` as 16 hexadecimal digits.
    pub(crate) fn format(hash: u64) -> String {
        format!("{hash:016x}")
    }

    /// The hash that `text` writes as exactly 16 hexadecimal digits.
    pub(crate) fn parse(text: &str) -> Result<u64, String> {
        if text.len() == 16 && text.bytes().all(|b| b.is_ascii_hexdigit()) {
            u64::from_str_radix(text, 16).map_err(|e| e.to_string())
        } else {
            Err(format!("`{}` is not a hash of 16 hexadecimal digits", echo(text)))
        }
    }

    pub(crate) fn serialize<S: Serializer>(hash: &u64, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&format(*hash))
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<u64, D::Error> {
        let text = String::deserialize(deserializer)?;
        parse(&text).map_err(D::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// FNV-1a 64 of `bytes` through the hasher the fingerprints use.
    fn fnv1a(bytes: &[u8]) -> u64 {
        let mut h = FnvHasher::default();
        h.write(bytes);
        h.finish()
    }

    #[test]
    fn the_hash_is_the_published_fnv_1a_64() {
        // Test vectors of the FNV reference implementation (Landon Curt
        // Noll's `test_fnv.c`, FNV-1a 64).
        assert_eq!(fnv1a(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn hashes_read_back_from_their_hexadecimal_form() {
        for hash in [0, 1, 0xaf63dc4c8601ec8c, u64::MAX] {
            assert_eq!(hex_hash::parse(&hex_hash::format(hash)), Ok(hash));
        }
        assert_eq!(hex_hash::format(1), "0000000000000001");
        for bad in [
            "",
            "1",
            "+000000000000001",
            "0x0000000000000001",
            "g000000000000000",
            "00000000000000001",
        ] {
            assert!(hex_hash::parse(bad).is_err(), "{bad}");
        }
    }
}
