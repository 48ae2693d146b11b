//! Property tests of the belief update against a dense reference, on random
//! models generated in code.

use pomdp_core::strategies::{self, ModelSizes, sparse_distribution};
use pomdp_core::{Belief, BeliefUpdater, Pomdp, parse_ron, write_ron};
use proptest::prelude::*;

fn random_model() -> impl Strategy<Value = Pomdp> {
    strategies::random_model(ModelSizes::default())
}

/// `p Q(a) B(a, o)` computed densely.
fn dense_unnormalised(m: &Pomdp, p: &[f64], a: usize, o: usize) -> Vec<f64> {
    let n = m.num_states();
    (0..n)
        .map(|j| (0..n).map(|i| p[i] * m.transition(a).get(i, j)).sum::<f64>() * m.observation(a).get(j, o))
        .collect()
}

proptest! {
    #[test]
    fn update_agrees_with_dense_reference(m in random_model(), raw in prop::collection::vec(0.0f64..1.0, 6)) {
        let n = m.num_states();
        let b = Belief::from_dense(&sparse_distribution(&raw[..n])).unwrap();
        let dense = b.to_dense();
        let mut u = BeliefUpdater::new(&m);
        for a in 0..m.num_actions() {
            let mut total = 0.0;
            for o in 0..m.num_observations() {
                let reference = dense_unnormalised(&m, &dense, a, o);
                let norm: f64 = reference.iter().sum();
                total += norm;
                match u.update(&b, a, o) {
                    Ok(r) => {
                        prop_assert!((r.probability - norm).abs() < 1e-12);
                        let sum: f64 = r.belief.probs().iter().sum();
                        prop_assert!((sum - 1.0).abs() < 1e-12);
                        prop_assert!(r.belief.probs().iter().all(|&p| p > 0.0));
                        for (j, want) in reference.iter().enumerate() {
                            prop_assert!((r.belief.get(j) - want / norm).abs() < 1e-12);
                        }
                    }
                    Err(e) => {
                        prop_assert!(norm == 0.0, "error {} but N = {}", e, norm);
                    }
                }
            }
            // Pr(o | b, a) sums to one over observations.
            prop_assert!((total - 1.0).abs() < 1e-12);
            let probs = u.observation_probabilities(&b, a);
            for (o, p) in probs.iter().enumerate() {
                let norm: f64 = dense_unnormalised(&m, &dense, a, o).iter().sum();
                prop_assert!((p - norm).abs() < 1e-12);
            }
            let all = u.update_all(&b, a);
            for (o, r) in all.iter().enumerate() {
                match r {
                    Some(r) => prop_assert_eq!(&r.belief, &u.update(&b, a, o).unwrap().belief),
                    None => prop_assert!(u.update(&b, a, o).is_err()),
                }
            }
        }
    }

    #[test]
    fn ron_and_pomdp_text_round_trip(m in random_model()) {
        let ron = write_ron(&m).unwrap();
        prop_assert_eq!(&parse_ron(&ron, "m.ron").unwrap().model, &m);
        let text = pomdp_core::write_pomdp(&m);
        prop_assert_eq!(&pomdp_core::parse_pomdp(&text, "m.pomdp").unwrap().model, &m);
    }
}
