//! The numeric kernels under HSVI's two bounds: dot products of a belief
//! with stored vectors (gathered for sparse beliefs, dense with SIMD-friendly
//! lanes for full ones), the best vector of a block, and the sawtooth
//! upper bound of Smith and Simmons (HSVI, UAI 2004, section 4; HSVI2,
//! UAI 2005) read over a point set.
//!
//! Everything here works on slices in a class's positions (see
//! [`super::stores::Layout`]), so that the stores decide the layout and the
//! kernels only the order of the arithmetic. That order is part of the
//! solver's results: it must not change without a reason, since bounds are
//! compared bit for bit across thread counts.

use std::cell::RefCell;

use crate::alpha::AlphaSet;

/// `sum_i probs[i] v[positions[i]]`, with four running sums so that the
/// additions do not wait on each other.
#[inline]
pub(super) fn gather_dot(positions: &[u32], probs: &[f64], v: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let mut pc = positions.chunks_exact(4);
    let mut qc = probs.chunks_exact(4);
    for (p, q) in (&mut pc).zip(&mut qc) {
        acc[0] += q[0] * v[p[0] as usize];
        acc[1] += q[1] * v[p[1] as usize];
        acc[2] += q[2] * v[p[2] as usize];
        acc[3] += q[3] * v[p[3] as usize];
    }
    for (&p, &q) in pc.remainder().iter().zip(qc.remainder()) {
        acc[0] += q * v[p as usize];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `sum_i a[i] b[i]` in eight lanes, which the compiler turns into SIMD.
#[inline]
pub(super) fn dense_dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ac.remainder().iter().zip(bc.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ac.zip(bc) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    acc.iter().sum::<f64>() + tail
}

thread_local! {
    /// A dense copy of the belief being read, all zeros between uses, so
    /// that a scan does not allocate.
    static DENSE: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` on a dense vector of at least `width` entries that holds
/// `values` at `positions` and zeros elsewhere.
#[inline]
pub(super) fn with_scattered<R>(
    width: usize,
    positions: &[u32],
    values: impl Iterator<Item = f64>,
    f: impl FnOnce(&[f64]) -> R,
) -> R {
    DENSE.with_borrow_mut(|dense| {
        if dense.len() < width {
            dense.resize(width, 0.0);
        }
        for (&p, v) in positions.iter().zip(values) {
            dense[p as usize] = v;
        }
        let result = f(dense);
        for &p in positions {
            dense[p as usize] = 0.0;
        }
        result
    })
}

/// The best vector of `set` from index `from` on at a belief given by its
/// positions in the set's states and its probabilities, with its value;
/// the lowest index wins ties. A belief that fills more than a third of
/// the set's width is scattered once and read with dense dot products,
/// which beats gathering at that density; a sparser one is gathered.
pub(super) fn best_vector(set: &AlphaSet, from: usize, positions: &[u32], probs: &[f64]) -> Option<(u32, f64)> {
    let width = set.num_states();
    let count = set.len().saturating_sub(from);
    let pick = |best: Option<(u32, f64)>, (k, value): (usize, f64)| {
        if best.is_none_or(|(_, b)| value > b) {
            Some((k as u32, value))
        } else {
            best
        }
    };
    if count >= 4 && positions.len() * 3 > width {
        return with_scattered(width, positions, probs.iter().copied(), |dense| {
            (from..set.len())
                .map(|k| (k, dense_dot(set.vector(k), &dense[..width])))
                .fold(None, pick)
        });
    }
    (from..set.len())
        .map(|k| (k, gather_dot(positions, probs, set.vector(k))))
        .fold(None, pick)
}

/// Sawtooth points laid out flat: point `i` has its support at
/// `positions[offsets[i]..offsets[i + 1]]`, `1 / b_i(s)` at the same
/// places of `inverse`, and `gains[i] = v_i - c . b_i`, where `c` are the
/// corner values. A gain of zero or more marks a point that cannot lower
/// the bound (a dead one).
#[derive(Debug, Clone, Copy)]
pub(super) struct PointSlices<'a> {
    pub offsets: &'a [u32],
    pub positions: &'a [u32],
    pub inverse: &'a [f64],
    pub gains: &'a [f64],
}

impl<'a> PointSlices<'a> {
    pub fn len(&self) -> usize {
        self.gains.len()
    }

    /// Support positions and inverse probabilities of point `i`.
    #[inline]
    pub fn point(&self, i: usize) -> (&'a [u32], &'a [f64]) {
        let (start, end) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
        (&self.positions[start..end], &self.inverse[start..end])
    }
}

/// The sawtooth bound `min(upper, min_i c . b + gain_i min_{s in b_i} b(s) / b_i(s))`
/// over the points `from..` at a belief given densely (`dense`, with
/// `support` nonzero entries) and its corner value `c . b`.
///
/// `upper` is what the belief's bound already is (at most `c . b`), so an
/// incremental read passes its cached bound and only the new points. Points
/// are read newest first, because later points tend to be lower and a low
/// running bound rejects the older ones sooner; a point's scan stops once
/// its ratio can no longer lower the running bound, and a point whose
/// support is larger than the belief's is skipped at once, since its
/// support cannot lie inside the belief's.
pub(super) fn sawtooth(
    points: PointSlices<'_>,
    from: usize,
    dense: &[f64],
    support: usize,
    corner_value: f64,
    mut upper: f64,
) -> f64 {
    for i in (from..points.len()).rev() {
        let gain = points.gains[i];
        if gain >= 0.0 {
            continue;
        }
        // The point lowers the bound only if its ratio exceeds this.
        let needed = (upper - corner_value) / gain;
        let (positions, inverse) = points.point(i);
        if positions.len() > support {
            continue;
        }
        let mut ratio = f64::INFINITY;
        for (&p, &inv) in positions.iter().zip(inverse) {
            ratio = ratio.min(dense[p as usize] * inv);
            if ratio <= needed {
                break;
            }
        }
        if ratio > needed {
            upper = corner_value + gain * ratio;
        }
    }
    upper
}
