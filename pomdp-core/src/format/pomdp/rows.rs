//! The transition rows of a `.POMDP` file while it is read, and what each
//! costs in memory, so that the body can refuse a statement that would take
//! more than the budget before it allocates anything.
//!
//! A row is kept in the cheapest of three forms for what the statements
//! have set so far: a short sorted list, a B-tree once the list grows long
//! (inserting into a long sorted list costs a shift of the list per entry),
//! or a dense vector once more than a third of the columns are set. A
//! `reset` row is the start belief, known only at the end, with the cells
//! that later statements set.

use std::collections::BTreeMap;

/// The most entries a row keeps as a sorted list.
const SHORT_ROW: usize = 32;

/// Bytes of a list entry: a column index and a value, padded.
const LIST_ENTRY_BYTES: u64 = 16;

/// Bytes of a tree entry, by estimate: B-tree nodes of `(u32, f64)` pairs
/// are at least half full and carry their own bookkeeping.
const TREE_ENTRY_BYTES: u64 = 32;

/// A transition row as read so far.
#[derive(Clone, Debug)]
pub(super) enum Row {
    /// At most [`SHORT_ROW`] nonzero entries, sorted by column.
    Short(Vec<(u32, f64)>),
    /// More nonzero entries, but at most a third of the columns.
    Long(BTreeMap<u32, f64>),
    /// Every column.
    Dense(Vec<f64>),
    /// The start belief, except in the cells listed (zeros kept).
    Reset(BTreeMap<u32, f64>),
}

impl Default for Row {
    fn default() -> Self {
        Row::Short(Vec::new())
    }
}

/// The memory of rows: the reader's bytes, the entries the model's matrix
/// will hold at most (a dense row's columns, a `reset` row's cells), and
/// the number of `reset` rows, each of which adds the start belief's
/// entries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Size {
    pub bytes: u64,
    pub entries: u64,
    pub resets: u64,
}

impl Size {
    /// `self` with the rows of `old` replaced by those of `new`.
    pub fn replace(self, old: Size, new: Size) -> Size {
        Size {
            bytes: self.bytes.saturating_sub(old.bytes).saturating_add(new.bytes),
            entries: self.entries.saturating_sub(old.entries).saturating_add(new.entries),
            resets: self.resets.saturating_sub(old.resets).saturating_add(new.resets),
        }
    }
}

/// What a statement does to each row it covers.
#[derive(Clone, Copy, Debug)]
pub(super) enum RowOp<'v> {
    /// One cell.
    Set(u32, f64),
    /// Every cell the same value.
    Fill(f64),
    /// The whole row from a row or a matrix row of the file.
    Assign(&'v [f64]),
    /// All mass on this column.
    Identity(u32),
    /// The start belief.
    Reset,
}

/// The form a row of `len` entries over `n` columns takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Form {
    Short,
    Long,
    Dense,
}

fn form(len: usize, n: usize) -> Form {
    if len.saturating_mul(3) > n {
        Form::Dense
    } else if len > SHORT_ROW {
        Form::Long
    } else {
        Form::Short
    }
}

fn size_of(form: Form, len: usize, n: usize) -> Size {
    let (bytes, entries) = match form {
        Form::Short => (LIST_ENTRY_BYTES * len as u64, len as u64),
        Form::Long => (TREE_ENTRY_BYTES * len as u64, len as u64),
        Form::Dense => (8 * n as u64, n as u64),
    };
    Size {
        bytes,
        entries,
        resets: 0,
    }
}

fn reset_size(cells: usize) -> Size {
    Size {
        bytes: TREE_ENTRY_BYTES * cells as u64,
        entries: cells as u64,
        resets: 1,
    }
}

/// The size of a row assigned from `values`, whose nonzeros are `nnz`.
pub(super) fn assigned_size(nnz: usize, n: usize) -> Size {
    size_of(form(nnz, n), nnz, n)
}

fn nonzeros(values: &[f64]) -> usize {
    values.iter().filter(|&&v| v != 0.0).count()
}

impl Row {
    /// This row's memory over `n` columns.
    pub fn size(&self, n: usize) -> Size {
        match self {
            Row::Short(e) => size_of(Form::Short, e.len(), n),
            Row::Long(m) => size_of(Form::Long, m.len(), n),
            Row::Dense(_) => size_of(Form::Dense, n, n),
            Row::Reset(cells) => reset_size(cells.len()),
        }
    }

    /// The memory this row would take after `op`. `assigned` is the size
    /// of `op`'s row when it is [`RowOp::Assign`] (counted once per row
    /// of the file, not once per row it is copied to).
    pub fn size_after(&self, op: RowOp<'_>, assigned: Size, n: usize) -> Size {
        match op {
            RowOp::Fill(0.0) => Size::default(),
            RowOp::Fill(_) => size_of(Form::Dense, n, n),
            RowOp::Assign(_) => assigned,
            RowOp::Identity(_) => size_of(Form::Short, 1, n),
            RowOp::Reset => reset_size(0),
            RowOp::Set(j, p) => {
                let (has, len) = match self {
                    Row::Dense(_) => return self.size(n),
                    Row::Reset(cells) => return reset_size(cells.len() + usize::from(!cells.contains_key(&j))),
                    Row::Short(e) => (e.binary_search_by_key(&j, |&(c, _)| c).is_ok(), e.len()),
                    Row::Long(m) => (m.contains_key(&j), m.len()),
                };
                let len = match (has, p == 0.0) {
                    (true, true) => len - 1,
                    (false, false) => len + 1,
                    _ => len,
                };
                size_of(form(len, n), len, n)
            }
        }
    }

    /// Applies `op` over `n` columns.
    pub fn apply(&mut self, op: RowOp<'_>, n: usize) {
        match op {
            RowOp::Set(j, p) => self.set(j, p, n),
            RowOp::Fill(0.0) => *self = Row::default(),
            RowOp::Fill(p) => *self = Row::Dense(vec![p; n]),
            RowOp::Assign(values) => *self = Self::from_values(values, n),
            RowOp::Identity(s) => *self = Row::Short(vec![(s, 1.0)]),
            RowOp::Reset => *self = Row::Reset(BTreeMap::new()),
        }
    }

    fn from_values(values: &[f64], n: usize) -> Row {
        let sparse = || {
            values
                .iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(i, &v)| (i as u32, v))
        };
        match form(nonzeros(values), n) {
            Form::Dense => Row::Dense(values.to_vec()),
            Form::Long => Row::Long(sparse().collect()),
            Form::Short => Row::Short(sparse().collect()),
        }
    }

    fn set(&mut self, j: u32, p: f64, n: usize) {
        let len = match self {
            Row::Dense(v) => {
                v[j as usize] = p;
                return;
            }
            Row::Reset(cells) => {
                cells.insert(j, p);
                return;
            }
            Row::Long(m) => {
                if p == 0.0 {
                    m.remove(&j);
                } else {
                    m.insert(j, p);
                }
                m.len()
            }
            Row::Short(e) => {
                match e.binary_search_by_key(&j, |&(c, _)| c) {
                    Ok(k) if p == 0.0 => {
                        e.remove(k);
                    }
                    Ok(k) => e[k].1 = p,
                    Err(_) if p == 0.0 => {}
                    Err(k) => e.insert(k, (j, p)),
                }
                e.len()
            }
        };
        let wanted = form(len, n);
        let now = match self {
            Row::Short(_) => Form::Short,
            Row::Long(_) => Form::Long,
            _ => Form::Dense,
        };
        if wanted != now {
            let entries = std::mem::take(self).into_entries(&[]);
            *self = match wanted {
                Form::Short => Row::Short(entries),
                Form::Long => Row::Long(entries.into_iter().collect()),
                Form::Dense => {
                    let mut d = vec![0.0; n];
                    for (c, v) in entries {
                        d[c as usize] = v;
                    }
                    Row::Dense(d)
                }
            };
        }
    }

    /// The sum of the row's probabilities; a `reset` row's with `start`,
    /// whose sum is `start_sum`.
    pub fn sum(&self, start: &[f64], start_sum: f64) -> f64 {
        let sum = |values: &mut dyn Iterator<Item = f64>| crate::model::row_sum(values);
        match self {
            Row::Short(e) => sum(&mut e.iter().map(|e| e.1)),
            Row::Long(m) => sum(&mut m.values().copied()),
            Row::Dense(d) => sum(&mut d.iter().copied()),
            Row::Reset(cells) => {
                let replaced = sum(&mut cells.keys().map(|&j| start[j as usize]));
                start_sum - replaced + sum(&mut cells.values().copied())
            }
        }
    }

    /// The number of nonzero entries the row gives the model.
    pub fn nonzeros(&self, start_nonzeros: usize, start: &[f64]) -> usize {
        match self {
            Row::Short(e) => e.len(),
            Row::Long(m) => m.len(),
            Row::Dense(d) => nonzeros(d),
            Row::Reset(cells) => {
                let set = cells.values().filter(|&&p| p != 0.0).count();
                let unset = cells.keys().filter(|&&j| start[j as usize] != 0.0).count();
                start_nonzeros + set - unset
            }
        }
    }

    /// The row's nonzero entries in column order; a `reset` row's are
    /// those of `start` with its cells set.
    pub fn into_entries(self, start: &[f64]) -> Vec<(u32, f64)> {
        let dense = |d: &[f64]| {
            d.iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(i, &v)| (i as u32, v))
                .collect()
        };
        match self {
            Row::Short(e) => e,
            Row::Long(m) => m.into_iter().collect(),
            Row::Dense(d) => dense(&d),
            Row::Reset(cells) => {
                let mut row = start.to_vec();
                for (j, p) in cells {
                    row[j as usize] = p;
                }
                dense(&row)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Applies `op` after checking that `size_after` predicts its size.
    fn apply(row: &mut Row, op: RowOp<'_>, n: usize) {
        let assigned = match op {
            RowOp::Assign(v) => assigned_size(nonzeros(v), n),
            _ => Size::default(),
        };
        let predicted = row.size_after(op, assigned, n);
        row.apply(op, n);
        assert_eq!(row.size(n), predicted, "{op:?} gave {row:?}");
    }

    #[test]
    fn a_row_grows_from_a_list_to_a_tree_to_a_dense_vector() {
        let n = 300;
        let mut row = Row::default();
        // Set from the last column down, the worst order for a list.
        for j in (0..n as u32).rev() {
            apply(&mut row, RowOp::Set(j, 0.5), n);
            let len = n - j as usize;
            let expected = if len > 100 {
                "Dense"
            } else if len > 32 {
                "Long"
            } else {
                "Short"
            };
            assert!(format!("{row:?}").starts_with(expected), "{len} entries: {row:?}");
        }
        // Zeros shrink a long row back to a list.
        let mut row = Row::Long((0..40).map(|j| (j, 0.025)).collect());
        for j in 0..10 {
            apply(&mut row, RowOp::Set(j, 0.0), n);
        }
        assert!(matches!(&row, Row::Short(e) if e.len() == 30), "{row:?}");
        assert_eq!(row.clone().into_entries(&[])[0], (10, 0.025));
        assert!((row.sum(&[], 0.0) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn whole_row_operations_predict_their_size() {
        let n = 4;
        let mut row = Row::default();
        apply(&mut row, RowOp::Fill(0.25), n);
        assert_eq!(
            row.size(n),
            Size {
                bytes: 32,
                entries: 4,
                resets: 0
            }
        );
        apply(&mut row, RowOp::Assign(&[0.0, 0.0, 0.0, 1.0]), n);
        assert!(matches!(&row, Row::Short(e) if e == &[(3, 1.0)]));
        apply(&mut row, RowOp::Identity(1), n);
        apply(&mut row, RowOp::Fill(0.0), n);
        assert_eq!(row.size(n), Size::default());
        apply(&mut row, RowOp::Reset, n);
        apply(&mut row, RowOp::Set(0, 0.0), n);
        apply(&mut row, RowOp::Set(2, 0.5), n);
        let start = [0.5, 0.25, 0.25, 0.0];
        assert_eq!(row.sum(&start, 1.0), 0.75);
        assert_eq!(row.nonzeros(3, &start), 2);
        assert_eq!(row.into_entries(&start), [(1, 0.25), (2, 0.5)]);
    }
}
