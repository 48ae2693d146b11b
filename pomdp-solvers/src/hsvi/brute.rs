//! Brute-force references shared by the unit tests of the kernels and the
//! stores: the textbook formulas, computed the plain way.

/// Equal up to rounding: the kernels reorder sums and multiply by stored
/// inverses where the formulas divide.
pub fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// The sawtooth of Smith and Simmons (UAI 2004) straight from its formula
/// over dense points `(b_i, v_i)` and corner values `c`:
/// `min(c . b, min_i c . b + (v_i - c . b_i) min_{s in b_i} b(s) / b_i(s))`.
pub fn textbook_sawtooth(corners: &[f64], points: &[(Vec<f64>, f64)], b: &[f64]) -> f64 {
    let cb = dot(corners, b);
    points.iter().fold(cb, |v, (bi, vi)| {
        let ratio = (0..b.len())
            .filter(|&s| bi[s] > 0.0)
            .map(|s| b[s] / bi[s])
            .fold(f64::INFINITY, f64::min);
        v.min(cb + (vi - dot(corners, bi)) * ratio)
    })
}

/// A random belief over `n` states, each in its support with probability
/// `density` (entries from `low` to 1 before normalising); `None` if the
/// draw left the support empty.
pub fn random_sparse_belief(rng: &mut impl rand::Rng, n: usize, density: f64, low: f64) -> Option<Vec<f64>> {
    let raw: Vec<f64> = (0..n)
        .map(|_| {
            if rng.random_bool(density) {
                rng.random_range(low..1.0)
            } else {
                0.0
            }
        })
        .collect();
    let total: f64 = raw.iter().sum();
    (total > 0.0).then(|| raw.iter().map(|x| x / total).collect())
}
