//! Sparsity structure of a model that several solvers share.

use pomdp_core::capabilities::Observations;

/// The nonzero observation probabilities of every action, indexed both by
/// end state and by observation.
#[derive(Debug, Clone)]
pub struct ObservationSupport {
    /// `[a][s']` -> `(o, Pr(o | s', a))` with positive probability.
    by_state: Vec<Vec<Vec<(u32, f64)>>>,
    /// `[a][o]` -> `(s', Pr(o | s', a))` with positive probability.
    by_observation: Vec<Vec<Vec<(u32, f64)>>>,
}

impl ObservationSupport {
    pub fn new(model: &impl Observations) -> Self {
        let (ns, na, no) = (model.num_states(), model.num_actions(), model.num_observations());
        let mut by_state = vec![vec![Vec::new(); ns]; na];
        let mut by_observation = vec![vec![Vec::new(); no]; na];
        for (a, (states, observations)) in by_state.iter_mut().zip(by_observation.iter_mut()).enumerate() {
            let b = model.observation(a);
            for (o, column) in observations.iter_mut().enumerate() {
                for (s, &p) in b.column(o).iter().enumerate() {
                    if p > 0.0 {
                        states[s].push((o as u32, p));
                        column.push((s as u32, p));
                    }
                }
            }
        }
        Self {
            by_state,
            by_observation,
        }
    }

    /// Observations possible in end state `s` after action `a`.
    #[inline]
    pub fn by_state(&self, a: usize, s: usize) -> &[(u32, f64)] {
        &self.by_state[a][s]
    }

    /// End states in which observation `o` is possible after action `a`.
    #[inline]
    pub fn by_observation(&self, a: usize, o: usize) -> &[(u32, f64)] {
        &self.by_observation[a][o]
    }
}
