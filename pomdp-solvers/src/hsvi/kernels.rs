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

/// Out of line and cold: the scratch vector grows a few times per run,
/// and a call on the hot path made the sawtooth keep its running bound on
/// the stack, which put a store and a load on its critical path.
#[cold]
#[inline(never)]
fn grow(dense: &mut Vec<f64>, width: usize) {
    dense.resize(width, 0.0);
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
            grow(dense, width);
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
#[inline]
pub(super) fn best_vector(set: &AlphaSet, from: usize, positions: &[u32], probs: &[f64]) -> Option<(u32, f64)> {
    let width = set.num_states();
    let count = set.len().saturating_sub(from);
    if count >= 4 && positions.len() * 3 > width {
        return with_scattered(width, positions, probs.iter().copied(), |dense| {
            let mut best: Option<(u32, f64)> = None;
            for k in from..set.len() {
                let value = dense_dot(set.dense_vector(k), &dense[..width]);
                if best.is_none_or(|(_, b)| value > b) {
                    best = Some((k as u32, value));
                }
            }
            best
        });
    }
    let mut best: Option<(u32, f64)> = None;
    for k in from..set.len() {
        let value = gather_dot(positions, probs, set.dense_vector(k));
        if best.is_none_or(|(_, b)| value > b) {
            best = Some((k as u32, value));
        }
    }
    best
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
#[inline]
pub(super) fn sawtooth(
    points: &PointSlices<'_>,
    from: usize,
    dense: &[f64],
    support: usize,
    corner_value: f64,
    mut upper: f64,
) -> f64 {
    // Iterators over the gains and offset pairs, not indices: with four
    // bounds-checked slices live, the compiler spilled them and reloaded
    // them inside the inner loop (cachegrind: 6 % more loads on Hallway).
    let starts = &points.offsets[from..];
    for (&gain, bounds) in points.gains[from..].iter().zip(starts.windows(2)).rev() {
        if gain >= 0.0 {
            continue;
        }
        // The point lowers the bound only if its ratio exceeds this.
        let needed = (upper - corner_value) / gain;
        let (start, end) = (bounds[0] as usize, bounds[1] as usize);
        if end - start > support {
            continue;
        }
        let mut ratio = f64::INFINITY;
        for (&p, &inv) in points.positions[start..end].iter().zip(&points.inverse[start..end]) {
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

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::hsvi::brute::{close, random_sparse_belief, textbook_sawtooth};

    #[test]
    fn dot_products_match_the_plain_sums() {
        // Hand-worked: 1*2 + 2*0 + 3*(-1) + 4*0.5 + 5*1 = 6 over the
        // gathered entries, including a remainder past the four lanes.
        let v = [2.0, 7.0, 0.0, -1.0, 0.5, 9.0, 1.0];
        assert_eq!(gather_dot(&[0, 2, 3, 4, 6], &[1.0, 2.0, 3.0, 4.0, 5.0], &v), 6.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for n in [0, 1, 7, 8, 9, 23] {
            let a: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!(close(dense_dot(&a, &b), plain), "n = {n}");
            let positions: Vec<u32> = (0..n as u32).rev().step_by(2).collect();
            let probs: Vec<f64> = positions.iter().map(|&p| a[p as usize]).collect();
            let plain: f64 = positions.iter().map(|&p| a[p as usize] * b[p as usize]).sum();
            assert!(close(gather_dot(&positions, &probs, &b), plain), "n = {n}");
        }
    }

    #[test]
    fn best_vector_is_the_argmax_on_both_paths() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let width = 12;
        let mut set = AlphaSet::new(width);
        for k in 0..20 {
            let v: Vec<f64> = (0..width).map(|_| rng.random_range(-5.0..5.0)).collect();
            set.push(k % 3, &v);
        }
        // A copy of vector 7 ties with it: the lower index must win.
        let copy = set.dense_vector(7).to_vec();
        set.push(0, &copy);
        // Supports of 2 (gathered) and 10 (dense) of the 12 positions.
        for support in [2, 10] {
            for trial in 0..30 {
                let mut positions: Vec<u32> = (0..width as u32).collect();
                positions.rotate_left(trial % width);
                positions.truncate(support);
                positions.sort_unstable();
                let raw: Vec<f64> = positions.iter().map(|_| rng.random_range(0.01..1.0)).collect();
                let total: f64 = raw.iter().sum();
                let probs: Vec<f64> = raw.iter().map(|p| p / total).collect();
                for from in [0, 5, 19] {
                    let (k, value) = best_vector(&set, from, &positions, &probs).expect("vectors from `from`");
                    let values: Vec<f64> = (from..set.len())
                        .map(|k| {
                            positions
                                .iter()
                                .zip(&probs)
                                .map(|(&p, q)| q * set.dense_vector(k)[p as usize])
                                .sum()
                        })
                        .collect();
                    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    assert!(close(value, max), "support {support}: {value} against {max}");
                    assert!(close(values[k as usize - from], max));
                    assert!(k as usize >= from);
                    if from <= 7 && close(values[7 - from], max) {
                        assert_eq!(k, 7, "ties go to the lowest index");
                    }
                }
                assert_eq!(best_vector(&set, set.len(), &positions, &probs), None);
            }
        }
    }

    #[test]
    fn the_scratch_vector_is_clean_after_use() {
        let seen = with_scattered(5, &[1, 3], [0.25, 0.75].into_iter(), |d| d[..5].to_vec());
        assert_eq!(seen, [0.0, 0.25, 0.0, 0.75, 0.0]);
        let after = with_scattered(5, &[], std::iter::empty(), |d| d[..5].to_vec());
        assert_eq!(after, [0.0; 5]);
    }

    #[test]
    fn sawtooth_matches_its_formula_in_any_reading_order() {
        // Four states, points with full and partial supports, some values
        // above the corners (gain clipped to zero, as the store does).
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let corners = [4.0, -1.0, 2.5, 0.5];
        for _ in 0..200 {
            let mut dense_points = Vec::new();
            let (mut offsets, mut positions, mut inverse, mut gains) = (vec![0u32], Vec::new(), Vec::new(), Vec::new());
            for _ in 0..rng.random_range(1..8) {
                let support: Vec<usize> = (0..4).filter(|_| rng.random_bool(0.7)).collect();
                if support.is_empty() {
                    continue;
                }
                let raw: Vec<f64> = support.iter().map(|_| rng.random_range(0.05..1.0)).collect();
                let total: f64 = raw.iter().sum();
                let mut bi = vec![0.0; 4];
                for (&s, r) in support.iter().zip(&raw) {
                    bi[s] = r / total;
                }
                let cbi: f64 = corners.iter().zip(&bi).map(|(c, x)| c * x).sum();
                let vi = cbi + rng.random_range(-3.0..0.5);
                let gain = (vi - cbi).min(0.0);
                for &s in &support {
                    positions.push(s as u32);
                    inverse.push(1.0 / bi[s]);
                }
                offsets.push(positions.len() as u32);
                gains.push(gain);
                dense_points.push((bi, cbi + gain));
            }
            let slices = PointSlices {
                offsets: &offsets,
                positions: &positions,
                inverse: &inverse,
                gains: &gains,
            };
            let Some(b) = random_sparse_belief(&mut rng, 4, 0.8, 0.0) else {
                continue;
            };
            let support = b.iter().filter(|&&x| x > 0.0).count();
            let cb: f64 = corners.iter().zip(&b).map(|(c, x)| c * x).sum();
            let expected = textbook_sawtooth(&corners, &dense_points, &b);
            let all_at_once = sawtooth(&slices, 0, &b, support, cb, cb);
            assert!(close(all_at_once, expected), "{all_at_once} against {expected}");
            // Reading the older points first and the rest later, from the
            // cached value, gives the same bound.
            let split = dense_points.len() / 2;
            let older = PointSlices {
                offsets: &offsets[..=split],
                gains: &gains[..split],
                ..slices
            };
            let cached = sawtooth(&older, 0, &b, support, cb, cb);
            assert!(close(sawtooth(&slices, split, &b, support, cb, cached), expected));
        }
    }
}
