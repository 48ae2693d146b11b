//! The stores against brute force: the sawtooth against its formula and
//! against the linear program it approximates, point pruning against the
//! bound over every point ever added, and the per-class vector layout.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::hsvi::brute::{close, dot, random_sparse_belief, textbook_sawtooth as textbook};

fn det3(c: [[f64; 3]; 3]) -> f64 {
    c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1]) - c[1][0] * (c[0][1] * c[2][2] - c[0][2] * c[2][1])
        + c[2][0] * (c[0][1] * c[1][2] - c[0][2] * c[1][1])
}

/// The value the points and corners give `b` by linear interpolation over
/// their convex hull, `min { sum_j l_j v_j : sum_j l_j b_j = b, l >= 0 }`,
/// by enumerating the vertices of the LP: every basis of three columns
/// (the corners keep the problem feasible, so a basis always exists).
fn lp_value(corners: &[f64], points: &[(Vec<f64>, f64)], b: &[f64]) -> f64 {
    let mut columns: Vec<([f64; 3], f64)> = (0..3)
        .map(|s| {
            let mut e = [0.0; 3];
            e[s] = 1.0;
            (e, corners[s])
        })
        .collect();
    columns.extend(points.iter().map(|(bi, vi)| ([bi[0], bi[1], bi[2]], *vi)));
    let target = [b[0], b[1], b[2]];
    let mut best = f64::INFINITY;
    for i in 0..columns.len() {
        for j in i + 1..columns.len() {
            for k in j + 1..columns.len() {
                let basis = [columns[i].0, columns[j].0, columns[k].0];
                let det = det3(basis);
                if det.abs() < 1e-12 {
                    continue;
                }
                // Cramer's rule, one column replaced by `b` at a time.
                let weights: Vec<f64> = (0..3)
                    .map(|r| {
                        let mut m = basis;
                        m[r] = target;
                        det3(m) / det
                    })
                    .collect();
                if weights.iter().all(|&w| w >= -1e-12) {
                    let value = weights[0] * columns[i].1 + weights[1] * columns[j].1 + weights[2] * columns[k].1;
                    best = best.min(value);
                }
            }
        }
    }
    best
}

/// A random belief over three states with the given support.
fn belief_on(rng: &mut ChaCha8Rng, support: &[usize]) -> Vec<f64> {
    let raw: Vec<f64> = support.iter().map(|_| rng.random_range(0.05..1.0)).collect();
    let total: f64 = raw.iter().sum();
    let mut b = vec![0.0; 3];
    for (&s, r) in support.iter().zip(&raw) {
        b[s] = r / total;
    }
    b
}

fn random_support(rng: &mut ChaCha8Rng) -> Vec<usize> {
    const SUPPORTS: [&[usize]; 7] = [&[0], &[1], &[2], &[0, 1], &[1, 2], &[0, 2], &[0, 1, 2]];
    SUPPORTS[rng.random_range(0..SUPPORTS.len())].to_vec()
}

fn random_belief(rng: &mut ChaCha8Rng) -> Vec<f64> {
    let support = random_support(rng);
    belief_on(rng, &support)
}

fn sparse(b: &[f64]) -> (Vec<u32>, Vec<f64>) {
    (0..b.len()).filter(|&s| b[s] > 0.0).map(|s| (s as u32, b[s])).unzip()
}

/// A store for one class of three states.
fn three_states() -> PointStore {
    PointStore::new(&Layout::new(StateClasses::single(3)))
}

/// The store's sawtooth at `b`, read from scratch.
fn read(store: &PointStore, corners: &[f64], b: &[f64]) -> f64 {
    let (positions, probs) = sparse(b);
    let cb = dot(corners, b);
    store.sawtooth(0, 0, &positions, &probs, cb, cb)
}

#[test]
fn the_sawtooth_is_its_formula_and_an_upper_bound_of_the_lp_on_three_states() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut strictly_above = 0;
    for model in 0..40 {
        let corners: Vec<f64> = (0..3).map(|_| rng.random_range(-2.0..6.0)).collect();
        let mut store = three_states();
        let mut points = Vec::new();
        for i in 0..rng.random_range(1..9) {
            let b = random_belief(&mut rng);
            let gain = -rng.random_range(0.01..3.0);
            let (positions, probs) = sparse(&b);
            store.push(0, i, &NewPoint::new(&positions, &probs), gain);
            points.push((b.clone(), dot(&corners, &b) + gain));
        }
        for _ in 0..50 {
            let b = random_belief(&mut rng);
            let ours = read(&store, &corners, &b);
            let formula = textbook(&corners, &points, &b);
            assert!(
                close(ours, formula),
                "model {model}: {ours} against the formula's {formula}"
            );
            let lp = lp_value(&corners, &points, &b);
            assert!(ours >= lp - 1e-9, "model {model}: sawtooth {ours} below the LP's {lp}");
            if points.len() == 1 {
                // With one point the LP's best vertex is that point and two
                // corners, which is the sawtooth's one term.
                assert!((ours - lp).abs() <= 1e-9, "one point: {ours} against the LP's {lp}");
            }
            strictly_above += usize::from(ours > lp + 1e-6);
        }
    }
    // The approximation is not the LP: it must be above it somewhere.
    assert!(strictly_above > 0);
}

#[test]
fn the_sawtooth_misses_a_mix_of_two_points_by_hand() {
    // Corners worth 1, points (1/2, 1/2, 0) and (0, 1/2, 1/2) worth 0. At
    // b = (1/4, 1/2, 1/4), the half-half mix of the points gives the LP 0;
    // each sawtooth term is 1 + (0 - 1) min(1/2, 1) = 1/2.
    let corners = [1.0; 3];
    let mut store = three_states();
    store.push(0, 0, &NewPoint::new(&[0, 1], &[0.5, 0.5]), -1.0);
    store.push(0, 1, &NewPoint::new(&[1, 2], &[0.5, 0.5]), -1.0);
    let b = [0.25, 0.5, 0.25];
    assert_eq!(read(&store, &corners, &b), 0.5);
    let points = [(vec![0.5, 0.5, 0.0], 0.0), (vec![0.0, 0.5, 0.5], 0.0)];
    assert!(lp_value(&corners, &points, &b).abs() < 1e-12);
    // At a corner not in either support the corners alone count.
    assert_eq!(read(&store, &corners, &[0.0, 0.0, 1.0]), 1.0);
}

#[test]
fn implied_points_go_without_changing_the_bound_anywhere() {
    // HSVI's pattern: the same beliefs get points again and again, lower
    // each time. Every point ever added is kept aside for the brute force.
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let corners = [5.0, 1.0, 3.0];
    let beliefs: Vec<Vec<f64>> = (0..14).map(|_| random_belief(&mut rng)).collect();
    let mut values: Vec<f64> = beliefs.iter().map(|b| dot(&corners, b)).collect();
    let mut store = three_states();
    let mut all = Vec::new();
    let (mut killed, mut compactions) = (0, 0);
    for _round in 0..30 {
        for (owner, b) in beliefs.iter().enumerate() {
            values[owner] -= rng.random_range(0.0..0.2);
            let gain = values[owner] - dot(&corners, b);
            let (positions, probs) = sparse(b);
            for j in store.implied(0, None, &NewPoint::new(&positions, &probs), gain).run() {
                killed += usize::from(store.kill(0, j).is_some());
            }
            store.push(0, owner as NodeId, &NewPoint::new(&positions, &probs), gain);
            all.push((b.clone(), values[owner]));
            compactions += usize::from(store.compact_if_due(0).is_some());
            for b in beliefs.iter().cloned().chain((0..20).map(|_| random_belief(&mut rng))) {
                let (ours, everything) = (read(&store, &corners, &b), textbook(&corners, &all, &b));
                assert!(close(ours, everything), "at {b:?}: {ours} against {everything}");
            }
        }
    }
    assert!(
        killed > 100 && compactions > 0,
        "{killed} killed, {compactions} compactions"
    );
    assert!(store.len(0) < all.len() && store.live() < all.len());
    // After compaction each point still sits at its owner's belief.
    let block = &store.blocks[0];
    for (i, &owner) in block.owners.iter().enumerate() {
        let (positions, inverse) = block.slices().point(i);
        let b = &beliefs[owner as usize];
        assert_eq!(positions.len(), b.iter().filter(|&&x| x > 0.0).count());
        for (&p, &inv) in positions.iter().zip(inverse) {
            assert!(close(inv, 1.0 / b[p as usize]));
        }
    }
}

#[test]
fn the_implied_points_are_their_definition_on_one_thread_and_on_two() {
    // Enough points in one block for the search to go parallel: point `j`
    // is implied when the new belief's support lies in `b_j`'s and
    // `gain * min_s b_j(s) / b(s) <= gain_j`, by brute force over every
    // point, in index order.
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let n = 6;
    let mut store = PointStore::new(&Layout::new(StateClasses::single(n)));
    let random = |rng: &mut ChaCha8Rng| -> Vec<f64> {
        random_sparse_belief(rng, n, 0.6, 0.05).unwrap_or_else(|| (0..n).map(|s| f64::from(u8::from(s == 0))).collect())
    };
    let mut points = Vec::new();
    // A last chunk of the search that is not full.
    for owner in 0..4 * PARALLEL_IMPLIED + IMPLIED_CHUNK / 2 + 3 {
        let b = random(&mut rng);
        let gain = -rng.random_range(0.5..3.0);
        let (positions, probs) = sparse(&b);
        store.push(0, owner as NodeId, &NewPoint::new(&positions, &probs), gain);
        points.push((b, gain));
    }
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap())
        .collect();
    let mut found = 0;
    for _ in 0..40 {
        let b = random(&mut rng);
        let gain = -rng.random_range(0.5..4.0);
        let (positions, probs) = sparse(&b);
        let want: Vec<u32> = (0..points.len() as u32)
            .filter(|&j| {
                let (bj, gj) = &points[j as usize];
                let inside = positions.iter().all(|&s| bj[s as usize] > 0.0);
                let ratio = positions
                    .iter()
                    .zip(&probs)
                    .map(|(&s, &q)| bj[s as usize] / q)
                    .fold(f64::INFINITY, f64::min);
                inside && gain * ratio <= *gj
            })
            .collect();
        for pool in &pools {
            let got = pool.install(|| store.implied(0, None, &NewPoint::new(&positions, &probs), gain).run());
            assert_eq!(got, want, "{} threads", pool.current_num_threads());
        }
        found += want.len();
    }
    assert!(found > 0, "no point was implied: the test shows nothing");
}

#[test]
fn a_renumbering_counts_what_was_kept() {
    let r = Renumbering::new([true, false, false, true, true].into_iter());
    assert_eq!(
        (0..5).map(|k| r.index(k)).collect::<Vec<_>>(),
        [Some(0), None, None, Some(1), Some(2)]
    );
    assert_eq!((0..=5).map(|k| r.seen(k)).collect::<Vec<_>>(), [0, 1, 1, 1, 2, 3]);
    assert_eq!(r.kept(), 3);
}

#[test]
fn vectors_outside_their_class_are_worth_the_floor() {
    // RockSample[3,2]: the rover's cell is observed, 9 cells of 4 rock
    // states and the terminal state.
    let model = pomdp_classic::rocksample::RockSampleParams::new(3, 2).build().unwrap();
    let classes = StateClasses::detect(&model);
    assert_eq!(classes.num_classes(), 10);
    let n = model.num_states();
    let blind = AlphaSet::from_vectors(n, [(0, vec![-1.0; n]), (1, (0..n).map(|s| s as f64).collect())]).unwrap();
    let mut store = AlphaStore::new(&model, Layout::new(classes.clone()), &blind);
    // The floor is below every reward sum, min R / (1 - gamma).
    let min_reward = (0..model.num_actions())
        .flat_map(|a| model.reward_column(a).to_vec())
        .fold(f64::INFINITY, f64::min);
    assert!(store.floor < min_reward.min(0.0) / (1.0 - model.discount()));
    let c = classes.class_of(5);
    let members = classes.members(c).to_vec();
    let vector: Vec<f64> = (0..members.len()).map(|i| 100.0 + i as f64).collect();
    store.push(c as u32, 2, &vector);
    let mixed = store.layout().mixed();
    let full = store.full_set();
    assert_eq!(full.len(), 3);
    for s in 0..n {
        let inside = members.iter().position(|&m| m as usize == s);
        let expected = inside.map_or(store.floor, |i| vector[i]);
        assert_eq!(
            store.value(
                AlphaRef {
                    block: c as u32,
                    index: 0
                },
                s
            ),
            expected
        );
        assert_eq!(store.value(AlphaRef { block: mixed, index: 1 }, s), s as f64);
        // The policy's vectors: the classes' blocks first, the mixed last.
        assert_eq!(full.vector(0)[s], expected);
        assert_eq!(full.vector(2)[s], s as f64);
    }
    assert_eq!(full.action(0), 2);
}

#[test]
fn retaining_keeps_the_marked_vectors_in_order_and_the_blind_ones_always() {
    let model = pomdp_classic::tiger::TigerParams::default().build().unwrap();
    let blind = AlphaSet::from_vectors(2, [(0, vec![-20.0, -20.0])]).unwrap();
    let mut store = AlphaStore::new(&model, Layout::new(StateClasses::single(2)), &blind);
    for k in 0..4 {
        store.push(1, k, &[k as f64, -(k as f64)]);
    }
    store.push(0, 0, &[1.0, 2.0]);
    // Block 1 is the mixed one here (one class, block 0).
    let r = store
        .retain(1, &[false, false, true, false, true])
        .expect("vectors went");
    assert_eq!(store.len(1), 3);
    let kept: Vec<f64> = (0..3)
        .map(|k| store.value(AlphaRef { block: 1, index: k }, 0))
        .collect();
    assert_eq!(kept, [-20.0, 1.0, 3.0]);
    assert_eq!(
        (r.index(0), r.index(1), r.index(3), r.index(4)),
        (Some(0), None, None, Some(2))
    );
    assert_eq!(store.retain(1, &[true; 3]), None);
    assert_eq!(store.len(0), 1);
    // The next prune of block 1 is due at max(2 * 3, 3 + 64) vectors.
    let due = (0..64).map(|k| store.push(1, 0, &[k as f64, 0.0])).position(|due| due);
    assert_eq!(due, Some(63));
}
