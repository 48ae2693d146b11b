//! How much memory reading a model takes at its peak, estimated from the
//! model's sizes before the memory is allocated, so that a reader can
//! refuse a model that would not fit ([`crate::ReadOptions`]) with an error
//! instead of aborting the process.
//!
//! The estimate is a sum of parts, each a count times a constant measured
//! on this implementation (peak resident memory of `pomdp info` on models
//! that stress one part at a time, less the same for a one-state model):
//! what a [`crate::Pomdp`] holds, and what the reader holds beside it while
//! it builds the model.

/// Bytes per name of a namespace: the `String` and its heap block, and its
/// entry (a second `String`) in the name-to-index map; the name's own
/// characters come on top, twice.
const PER_NAME: u64 = 136;

/// Bytes per action beyond its rows: the action's transition matrix,
/// observation matrix and reward vector as structures and heap blocks.
const PER_ACTION: u64 = 400;

/// Bytes per (action, state) pair of the model: a row pointer of `T`, the
/// reward `R(s, a)` (stored twice while the model is built).
const PER_ROW: u64 = 20;

/// Bytes per stored transition probability of the model: a column index
/// and a value, and the growth of the arrays while they are filled.
const PER_ENTRY: u64 = 12;

/// Bytes per observation probability `O(a, s', o)`: the dense matrices
/// hold every cell, one matrix per action until equal ones are shared.
const PER_CELL: u64 = 8;

/// Bytes per state beyond its rows: the start belief, held twice.
const PER_STATE: u64 = 16;

/// The sizes that decide a read's memory, and the reader's own storage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Footprint {
    /// The text being read, which the caller holds throughout.
    pub text: u64,
    /// The names of all three namespaces, and their characters.
    pub names: u64,
    pub name_chars: u64,
    pub states: u64,
    pub actions: u64,
    pub observations: u64,
    /// Stored transition probabilities of the model: at least one per
    /// (action, state) row, since every row sums to one.
    pub entries: u64,
    /// What the reader holds beside the model at the peak (the statements
    /// as read, the parsed data of a RON file), in bytes.
    pub reader: u64,
}

impl Footprint {
    /// The three sizes for a message: `1000 states, 1 action, 2 observations`.
    pub fn sizes(&self) -> String {
        format!(
            "{}, {}, {}",
            count(self.states, "state", "states"),
            count(self.actions, "action", "actions"),
            count(self.observations, "observation", "observations")
        )
    }

    /// The estimated peak, in bytes; saturating, so that absurd sizes give
    /// `u64::MAX` rather than overflow.
    pub fn bytes(&self) -> u64 {
        let times = |n: u64, each: u64| n.saturating_mul(each);
        let rows = times(self.actions, self.states);
        [
            self.text,
            times(self.names, PER_NAME),
            times(self.name_chars, 2),
            times(self.actions, PER_ACTION),
            times(self.states, PER_STATE),
            times(rows, PER_ROW),
            times(self.entries.max(rows), PER_ENTRY),
            times(times(rows, self.observations), PER_CELL),
            self.reader,
        ]
        .into_iter()
        .fold(0, u64::saturating_add)
    }
}

/// The memory of `n` numbered names (`0` to `n - 1`): each name and its
/// digits, as [`Footprint::bytes`] counts names.
pub(crate) fn numbered_names(n: u64) -> Footprint {
    Footprint {
        names: n,
        name_chars: digits_below(n),
        ..Footprint::default()
    }
}

/// The number of decimal digits in `0, 1, ..., n - 1` together.
pub(crate) fn digits_below(n: u64) -> u64 {
    let mut total = 0u64;
    let mut low = 0u64;
    let mut high = 10u64;
    let mut digits = 1u64;
    while low < n {
        let count = n.min(high) - low;
        total = total.saturating_add(count.saturating_mul(digits));
        low = high;
        high = high.saturating_mul(10);
        digits += 1;
    }
    total
}

/// `n` things for a message, `one` or `many` of them: `1 state`, `2 states`.
pub(crate) fn count(n: u64, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// A number of bytes for a message: in the largest binary unit that keeps
/// it at least 1, and exactly.
pub(crate) fn show_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut value = bytes as f64;
    let mut unit = None;
    for name in UNITS {
        if value < 1024.0 {
            break;
        }
        value /= 1024.0;
        unit = Some(name);
    }
    match unit {
        None => format!("{bytes} bytes"),
        Some(unit) => format!("{value:.1} {unit} ({bytes} bytes)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_of_the_numbered_names() {
        assert_eq!(digits_below(0), 0);
        assert_eq!(digits_below(1), 1);
        assert_eq!(digits_below(10), 10);
        assert_eq!(digits_below(11), 12);
        assert_eq!(digits_below(1000), 10 + 90 * 2 + 900 * 3);
        assert_eq!(digits_below(u64::MAX), u64::MAX);
    }

    #[test]
    fn bytes_are_shown_in_units_and_exactly() {
        assert_eq!(show_bytes(1000), "1000 bytes");
        assert_eq!(show_bytes(1536), "1.5 KiB (1536 bytes)");
        assert_eq!(show_bytes(8 << 30), "8.0 GiB (8589934592 bytes)");
    }

    #[test]
    fn absurd_sizes_saturate() {
        let f = Footprint {
            states: u64::MAX,
            actions: u64::MAX,
            observations: u64::MAX,
            ..Footprint::default()
        };
        assert_eq!(f.bytes(), u64::MAX);
    }
}
