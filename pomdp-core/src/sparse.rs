//! Compressed sparse row storage for the transition matrices.
//!
//! [`SparseMatrix`] gives the rows as slices, which the belief update and
//! the simulator read on their hot paths, and the three CSR arrays whole
//! ([`SparseMatrix::row_offsets`], [`SparseMatrix::column_indices`],
//! [`SparseMatrix::values`]) for a caller's own sparse kernels.

use faer::sparse::{SparseRowMat, SymbolicSparseRowMat};

use crate::error::InvalidParameter;
use crate::error::{Error, Result};

/// A real sparse matrix in CSR form with `u32` column indices, sorted within
/// each row and free of explicit zeros.
#[derive(Debug, Clone)]
pub struct SparseMatrix {
    inner: SparseRowMat<u32, f64>,
}

impl SparseMatrix {
    /// Builds a matrix from its rows, each a list of `(column, value)` pairs.
    ///
    /// Rows may come in any column order; the values of a column given
    /// more than once in a row are summed (a move that can end in the same
    /// state two ways gives it both probabilities), and zero sums dropped. Columns must be below
    /// `ncols` ([`Error::SizeMismatch`] otherwise), and values finite
    /// ([`Error::NotFinite`]). The number of rows is the number of rows
    /// given.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::SparseMatrix;
    ///
    /// let m = SparseMatrix::from_rows(3, [vec![(2, 0.5), (0, 0.5)], vec![(1, 0.25), (1, 0.75)]])?;
    /// assert_eq!((m.nrows(), m.ncols(), m.nnz()), (2, 3, 3));
    /// // Sorted by column; the two entries of column 1 in row 1 are summed.
    /// assert_eq!(m.row(0), (&[0u32, 2][..], &[0.5, 0.5][..]));
    /// assert_eq!((m.get(1, 1), m.get(1, 0)), (1.0, 0.0));
    /// assert!(SparseMatrix::from_rows(3, [vec![(3, 1.0)]]).is_err());
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn from_rows<R, I>(ncols: usize, rows: R) -> Result<Self>
    where
        R: IntoIterator<Item = I>,
        I: IntoIterator<Item = (u32, f64)>,
    {
        Self::from_rows_reserving(ncols, 0, rows)
    }

    /// [`SparseMatrix::from_rows`] with room for `nnz` entries reserved,
    /// for a caller that has counted them: the arrays are then allocated
    /// once, not grown. A wrong count costs only memory or a regrowth.
    pub fn from_rows_reserving<R, I>(ncols: usize, nnz: usize, rows: R) -> Result<Self>
    where
        R: IntoIterator<Item = I>,
        I: IntoIterator<Item = (u32, f64)>,
    {
        let mut row_ptr = vec![0u32];
        let mut col_idx = Vec::with_capacity(nnz);
        let mut val = Vec::with_capacity(nnz);
        let mut scratch: Vec<(u32, f64)> = Vec::new();
        for row in rows {
            scratch.clear();
            scratch.extend(row);
            scratch.sort_by_key(|&(c, _)| c);
            let row_index = row_ptr.len() - 1;
            if let Some(&(c, _)) = scratch.last()
                && c as usize >= ncols
            {
                return Err(Error::SizeMismatch {
                    what: format!("column index {c} in row {row_index}"),
                    expected: ncols,
                    found: c as usize + 1,
                });
            }
            if let Some(&(c, v)) = scratch.iter().find(|(_, v)| !v.is_finite()) {
                return Err(Error::NotFinite {
                    what: format!("entry ({row_index}, {c})"),
                    value: v,
                });
            }
            for group in scratch.chunk_by(|a, b| a.0 == b.0) {
                let v: f64 = group.iter().map(|e| e.1).sum();
                if v != 0.0 {
                    col_idx.push(group[0].0);
                    val.push(v);
                }
            }
            let nnz = u32::try_from(col_idx.len()).map_err(|_| {
                Error::InvalidParameter(InvalidParameter {
                    name: "sparse matrix",
                    message: "more than 2^32 nonzeros".into(),
                })
            })?;
            row_ptr.push(nnz);
        }
        let nrows = row_ptr.len() - 1;
        let symbolic = SymbolicSparseRowMat::new_checked(nrows, ncols, row_ptr, None, col_idx);
        Ok(Self {
            inner: SparseRowMat::new(symbolic, val),
        })
    }

    /// The `n x n` identity matrix.
    ///
    /// # Panics
    ///
    /// If `n` is 2^32 or more: column indices are 32-bit (the reader and
    /// [`SparseMatrix::from_rows`] never build such a matrix either).
    pub fn identity(n: usize) -> Self {
        let Ok(last) = u32::try_from(n) else {
            panic!("SparseMatrix::identity({n}): a matrix has fewer than 2^32 columns");
        };
        let symbolic = SymbolicSparseRowMat::new_checked(n, n, (0..=last).collect(), None, (0..last).collect());
        Self {
            inner: SparseRowMat::new(symbolic, vec![1.0; n]),
        }
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.inner.nrows()
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.inner.ncols()
    }

    /// Number of stored (nonzero) entries.
    pub fn nnz(&self) -> usize {
        self.inner.val().len()
    }

    /// Column indices (increasing) and values of row `i`, the stored entries
    /// only.
    ///
    /// # Panics
    ///
    /// If `i` is not below [`SparseMatrix::nrows`].
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let ptr = self.inner.symbolic().row_ptr();
        let (start, end) = (ptr[i] as usize, ptr[i + 1] as usize);
        (
            &self.inner.symbolic().col_idx()[start..end],
            &self.inner.val()[start..end],
        )
    }

    /// Entry `(i, j)`, zero where nothing is stored.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (cols, vals) = self.row(i);
        match cols.binary_search(&(j as u32)) {
            Ok(k) => vals[k],
            Err(_) => 0.0,
        }
    }

    /// Iterates over the rows in order, each as [`SparseMatrix::row`] gives
    /// it.
    pub fn rows(&self) -> impl Iterator<Item = (&[u32], &[f64])> + '_ {
        (0..self.nrows()).map(move |i| self.row(i))
    }

    /// The transpose, `ncols x nrows`, its rows sorted as every
    /// [`SparseMatrix`]'s: row `j` lists the rows `i` with a stored entry in
    /// column `j`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::SparseMatrix;
    ///
    /// let m = SparseMatrix::from_rows(3, [vec![(2, 0.5), (0, 0.5)], vec![(2, 1.0)]])?;
    /// let t = m.transpose()?;
    /// assert_eq!((t.nrows(), t.ncols(), t.nnz()), (3, 2, 3));
    /// assert_eq!(t.row(2), (&[0u32, 1][..], &[0.5, 1.0][..]));
    /// assert_eq!(t.row(1).0.len(), 0);
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn transpose(&self) -> Result<Self> {
        let inner = self.inner.as_ref().transpose().to_row_major().map_err(|e| {
            Error::InvalidParameter(InvalidParameter {
                name: "sparse matrix",
                message: format!(
                    "no room for the transpose of a {} x {} matrix: {e:?}",
                    self.nrows(),
                    self.ncols()
                ),
            })
        })?;
        Ok(Self { inner })
    }

    /// The CSR row offsets, `nrows + 1` of them: row `i`'s entries are
    /// those at positions `row_offsets()[i]..row_offsets()[i + 1]` of
    /// [`SparseMatrix::column_indices`] and [`SparseMatrix::values`].
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::SparseMatrix;
    ///
    /// let m = SparseMatrix::from_rows(3, [vec![(2, 0.5), (0, 0.5)], vec![], vec![(1, 1.0)]])?;
    /// assert_eq!(m.row_offsets(), &[0, 2, 2, 3]);
    /// assert_eq!(m.column_indices(), &[0, 2, 1]);
    /// assert_eq!(m.values(), &[0.5, 0.5, 1.0]);
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn row_offsets(&self) -> &[u32] {
        self.inner.symbolic().row_ptr()
    }

    /// The column index of every stored entry, row after row, increasing
    /// within each row (see [`SparseMatrix::row_offsets`]).
    pub fn column_indices(&self) -> &[u32] {
        self.inner.symbolic().col_idx()
    }

    /// The value of every stored entry, in the order of
    /// [`SparseMatrix::column_indices`].
    pub fn values(&self) -> &[f64] {
        self.inner.val()
    }
}

impl PartialEq for SparseMatrix {
    fn eq(&self, other: &Self) -> bool {
        self.nrows() == other.nrows()
            && self.ncols() == other.ncols()
            && self.inner.symbolic().row_ptr() == other.inner.symbolic().row_ptr()
            && self.inner.symbolic().col_idx() == other.inner.symbolic().col_idx()
            && self.inner.val() == other.inner.val()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_sorted_with_repeats_summed_and_zero_free() {
        let m = SparseMatrix::from_rows(3, vec![vec![(2, 0.5), (0, 0.25), (2, 0.25)], vec![(1, 0.0)], vec![]]).unwrap();
        assert_eq!(m.nrows(), 3);
        assert_eq!(m.row(0), (&[0u32, 2][..], &[0.25, 0.75][..]));
        assert_eq!(m.row(1).0.len(), 0);
        assert_eq!(m.nnz(), 2);
        assert_eq!(m.get(0, 2), 0.75);
        assert_eq!(m.get(0, 1), 0.0);
        // The CSR arrays hold the same rows.
        assert_eq!(m.row_offsets(), &[0, 2, 2, 2]);
        assert_eq!((m.column_indices(), m.values()), (&[0u32, 2][..], &[0.25, 0.75][..]));
        let identity = SparseMatrix::identity(3);
        assert_eq!(identity.row_offsets(), &[0, 1, 2, 3]);
        assert_eq!(identity.column_indices(), &[0, 1, 2]);
    }

    #[test]
    fn transposing_twice_gives_the_matrix_back() {
        let m = SparseMatrix::from_rows(
            4,
            vec![
                vec![(3, 0.5), (1, 0.5)],
                vec![],
                vec![(0, 1.0)],
                vec![(3, 0.2), (0, 0.8)],
            ],
        )
        .unwrap();
        let t = m.transpose().unwrap();
        for i in 0..4 {
            for j in 0..4 {
                assert_eq!(t.get(j, i), m.get(i, j), "({i}, {j})");
            }
        }
        assert_eq!(t.row(3), (&[0u32, 3][..], &[0.5, 0.2][..]));
        assert_eq!(t.transpose().unwrap(), m);
    }

    #[test]
    fn out_of_range_columns_are_errors() {
        assert!(SparseMatrix::from_rows(2, vec![vec![(2, 1.0)]]).is_err());
        assert!(SparseMatrix::from_rows(2, vec![vec![(0, f64::NAN)]]).is_err());
        // A non-finite value is an error even where a later entry repeats its column.
        assert!(SparseMatrix::from_rows(2, vec![vec![(0, f64::NAN), (0, 1.0)]]).is_err());
    }

    #[test]
    #[should_panic(expected = "SparseMatrix::identity(4294967296): a matrix has fewer than 2^32 columns")]
    fn identity_of_2_to_the_32_states_is_refused_not_truncated() {
        // `n as u32` made this the 0 x 0 matrix's indices for 2^32 rows.
        let _ = SparseMatrix::identity(1 << 32);
    }

    #[test]
    fn identity_has_unit_diagonal() {
        let m = SparseMatrix::identity(4);
        for i in 0..4 {
            for j in 0..4 {
                assert_eq!(m.get(i, j), if i == j { 1.0 } else { 0.0 });
            }
        }
    }
}
