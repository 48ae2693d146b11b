//! The point-based backup shared by PBVI and Perseus.
//!
//! At a belief `b` and for a value function `Gamma`, the backup is
//! `alpha_a = R(., a) + gamma T(a) sum_o diag(O(a, ., o)) alpha_{a,o}` with
//! `alpha_{a,o} = argmax_{alpha in Gamma} tau(b, a, o) . alpha`, and it keeps the
//! action with the largest `b . alpha_a`. That value is known from the
//! posteriors alone, so the vector is built for the best action only.

use pomdp_core::{Belief, BeliefUpdater, Pomdp};

use crate::alpha::AlphaSet;
use crate::error::{Error, Result};
use crate::structure::{ObservationColumns, ObservationSupport};

/// A backed-up vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Backed {
    /// The action the vector's plan starts with: the one whose backed-up
    /// value at the belief is largest (the lowest index on ties).
    pub action: usize,
    /// The new alpha vector, one entry per state.
    pub vector: Vec<f64>,
    /// `b . vector`.
    pub value: f64,
}

/// The model data a backup reads: the model and its observation support
/// by observation (see [`ObservationSupport`]), indexed once for every
/// backup.
pub struct PointBackup<'m> {
    model: &'m Pomdp,
    support: ObservationColumns,
    discount: f64,
}

/// Per-thread scratch for backups: a belief updater and buffers sized for
/// the model, so that a backup does not allocate them.
pub struct BackupScratch<'m> {
    updater: BeliefUpdater<'m>,
    h: Vec<f64>,
    chosen: Vec<usize>,
    best_chosen: Vec<usize>,
}

impl<'m> PointBackup<'m> {
    /// The backup for `model`, with its observation support indexed
    /// (an error only where [`ObservationSupport::new`] has one).
    pub fn new(model: &'m Pomdp) -> Result<Self> {
        Ok(Self {
            model,
            support: ObservationSupport::new(model)?.by_observation()?,
            discount: model.discount(),
        })
    }

    /// The model the backups read.
    pub fn model(&self) -> &'m Pomdp {
        self.model
    }

    /// Fresh scratch for one thread's backups.
    pub fn scratch(&self) -> BackupScratch<'m> {
        BackupScratch {
            updater: BeliefUpdater::new(self.model),
            h: vec![0.0; self.model.num_states()],
            chosen: vec![0; self.model.num_observations()],
            best_chosen: vec![0; self.model.num_observations()],
        }
    }

    /// That `belief`, `gamma_set` and `scratch` fit the model and that
    /// `gamma_set` has a vector: what [`PointBackup::backup`] checks.
    pub fn check(&self, belief: &Belief, gamma_set: &AlphaSet, scratch: &BackupScratch<'m>) -> Result<()> {
        let (ns, no) = (self.model.num_states(), self.model.num_observations());
        for (what, found, expected) in [
            ("belief", belief.dim(), ns),
            ("alpha vectors", gamma_set.num_states(), ns),
            ("backup scratch (states)", scratch.h.len(), ns),
            ("backup scratch (observations)", scratch.chosen.len(), no),
        ] {
            if found != expected {
                return Err(Error::Core(pomdp_core::Error::SizeMismatch {
                    what: what.into(),
                    expected,
                    found,
                }));
            }
        }
        if gamma_set.is_empty() {
            return Err(Error::InvalidParameter(pomdp_core::InvalidParameter {
                name: "alpha vectors",
                message: "a backup needs at least one vector to continue with".into(),
            }));
        }
        Ok(())
    }

    /// The backup of `gamma_set` at `belief`: the vector of the best action,
    /// each observation's continuation being the vector of `gamma_set`
    /// best at the posterior.
    ///
    /// An error if the belief's, the vectors' or the scratch's sizes are
    /// not the model's, or if `gamma_set` is empty ([`PointBackup::check`]).
    pub fn backup(&self, belief: &Belief, gamma_set: &AlphaSet, scratch: &mut BackupScratch<'m>) -> Result<Backed> {
        self.check(belief, gamma_set, scratch)?;
        Ok(self.backup_checked(belief, gamma_set, scratch))
    }

    /// [`PointBackup::backup`] once [`PointBackup::check`] has passed.
    fn backup_checked(&self, belief: &Belief, gamma_set: &AlphaSet, scratch: &mut BackupScratch<'m>) -> Backed {
        let m = self.model;
        // Observations that cannot occur from `belief` take the vector that
        // is best at `belief` itself: any choice keeps the bound valid.
        let fallback = gamma_set.best(belief).map_or(0, |(k, _)| k);
        let mut best_value = f64::NEG_INFINITY;
        let mut best_action = 0;
        for a in 0..m.num_actions() {
            let mut value = belief.dot(m.reward_column(a));
            for (o, post) in scratch.updater.update_all(belief, a).into_iter().enumerate() {
                scratch.chosen[o] = match post {
                    Some(u) => {
                        let (k, v) = gamma_set.best(&u.belief).unwrap_or((fallback, 0.0));
                        value += self.discount * u.probability * v;
                        k
                    }
                    None => fallback,
                };
            }
            if value > best_value {
                best_value = value;
                best_action = a;
                std::mem::swap(&mut scratch.chosen, &mut scratch.best_chosen);
            }
        }
        let a = best_action;
        scratch.h.fill(0.0);
        for (o, &k) in scratch.best_chosen.iter().enumerate() {
            let alpha = gamma_set.vector(k);
            let (states, probs) = self.support.states(a, o);
            for (&s2, &p) in states.iter().zip(probs) {
                scratch.h[s2 as usize] += p * alpha[s2 as usize];
            }
        }
        let t = m.transition(a);
        let vector: Vec<f64> = m
            .reward_column(a)
            .iter()
            .enumerate()
            .map(|(s, r)| {
                let (cols, vals) = t.row(s);
                r + self.discount
                    * cols
                        .iter()
                        .zip(vals)
                        .map(|(&c, &p)| p * scratch.h[c as usize])
                        .sum::<f64>()
            })
            .collect();
        // The value from the posteriors and the dot product agree up to
        // rounding; the dot product is what later comparisons see.
        debug_assert!((belief.dot(&vector) - best_value).abs() <= 1e-6 * (1.0 + best_value.abs()));
        Backed {
            action: a,
            value: belief.dot(&vector),
            vector,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pomdp_classic::tiger::TigerParams;

    #[test]
    fn a_backup_against_zero_continuations_earns_the_best_immediate_reward() {
        let model = TigerParams::default().build().unwrap();
        let backup = PointBackup::new(&model).unwrap();
        let mut scratch = backup.scratch();
        let mut zero = AlphaSet::new(2);
        zero.push(0, &[0.0, 0.0]);
        // At the uniform belief listening (-1) beats opening a door
        // (0.5 x -100 + 0.5 x 10 = -45).
        let backed = backup.backup(&Belief::uniform(2), &zero, &mut scratch).unwrap();
        let listen = model.action_index("listen").unwrap();
        assert_eq!(backed.action, listen);
        assert!((backed.value + 1.0).abs() < 1e-12);
        assert_eq!(backed.vector, vec![-1.0, -1.0]);
    }

    /// HSVI's policy on RockSample[3,2] keeps its vectors restricted to
    /// the rover's cells; backed up against them or against the same
    /// vectors spelled out, every belief gets the same action and vector.
    #[test]
    fn restricted_vectors_back_up_as_their_spelled_out_form() {
        use crate::{Budget, Check, Horizon, Hsvi, HsviParams, Solver};
        let model = pomdp_classic::rocksample::RockSampleParams::new(3, 2).build().unwrap();
        let mut hsvi = Hsvi::new(&model, HsviParams::default().check().unwrap(), Horizon::Infinite).unwrap();
        hsvi.init(&Budget::unlimited()).unwrap();
        for _ in 0..30 {
            hsvi.step(&Budget::unlimited()).unwrap();
        }
        let restricted = hsvi.policy().alphas;
        assert!(restricted.is_restricted());
        let full = AlphaSet::from_vectors(
            restricted.num_states(),
            restricted.iter().map(|(a, v)| (a, v.into_owned())),
        )
        .unwrap();
        let backup = PointBackup::new(&model).unwrap();
        let mut scratch = backup.scratch();
        let mut updater = BeliefUpdater::new(&model);
        let b0 = model.start_belief();
        let mut beliefs = vec![b0.clone()];
        for a in 0..model.num_actions() {
            beliefs.extend(updater.update_all(&b0, a).into_iter().flatten().map(|u| u.belief));
        }
        for b in &beliefs {
            let x = backup.backup(b, &restricted, &mut scratch).unwrap();
            let y = backup.backup(b, &full, &mut scratch).unwrap();
            assert_eq!(x.action, y.action);
            assert!((x.value - y.value).abs() < 1e-9, "{} against {}", x.value, y.value);
            assert!(x.vector.iter().zip(&y.vector).all(|(p, q)| (p - q).abs() < 1e-9));
        }
    }

    #[test]
    fn sizes_that_are_not_the_models_and_an_empty_set_are_errors_not_panics() {
        let model = TigerParams::default().build().unwrap();
        let backup = PointBackup::new(&model).unwrap();
        let mut scratch = backup.scratch();
        let mut wide = AlphaSet::new(3);
        wide.push(0, &[0.0, 0.0, 0.0]);
        let e = backup.backup(&Belief::uniform(2), &wide, &mut scratch).unwrap_err();
        assert!(e.to_string().contains("alpha vectors"), "{e}");
        let mut fits = AlphaSet::new(2);
        fits.push(0, &[0.0, 0.0]);
        let e = backup.backup(&Belief::uniform(3), &fits, &mut scratch).unwrap_err();
        assert!(e.to_string().contains("belief"), "{e}");
        let e = backup
            .backup(&Belief::uniform(2), &AlphaSet::new(2), &mut scratch)
            .unwrap_err();
        assert!(e.to_string().contains("at least one vector"), "{e}");
    }
}
