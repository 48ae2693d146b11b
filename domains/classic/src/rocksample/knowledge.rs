//! RockSample's preferred actions for online search
//! ([`RockSample::knowledge`]).
//!
//! The rules are those Silver and Veness give POMCP on RockSample
//! ("Monte-Carlo Planning in Large POMDPs", NIPS 2010, section 5): never
//! move off the grid except east, sense only rocks not yet sampled, sample
//! only on an unsampled rock; prefer sampling a rock that looks good, else
//! moving towards the rocks that are not known to be bad, and checking the
//! rocks still uncertain (measured fewer than 5 times), or heading east
//! when every rock left looks bad.
//!
//! Departure from the paper: where it counts good readings minus bad ones
//! per rock, the summary holds each rock's log-odds of being good, from
//! the root belief's states and then each reading with its accuracy at its
//! distance (Bayes' rule), so that a far, weak reading weighs less than a
//! near one. A rock looks good above log-odds [`UNDECIDED`], is known bad
//! below `-UNDECIDED`, and is uncertain within `ln 9` of even (a
//! probability between 0.1 and 0.9).

use pomdp_core::{ActionKnowledge, ActionSets, GenerativePomdp};

use super::{EAST, NORTH, RockSample, RockSampleSim, SOUTH, WEST};

/// The log-odds within which a rock is neither good nor bad: the noise of
/// a probability estimated from [`ROOT_DRAWS`] states (standard deviation
/// 0.016 at one half, 0.06 in log-odds) with room to spare.
pub const UNDECIDED: f64 = 0.2;

/// States drawn from the root belief to estimate each rock's probability.
pub const ROOT_DRAWS: usize = 1000;

/// Log-odds are kept within this, so that a certain reading (accuracy 1)
/// stays finite.
const CERTAIN: f64 = 30.0;

/// The log-odds beyond which a rock is no longer worth checking: `ln 9`.
const UNCERTAIN: f64 = 2.197_224_577_336_219_4;

/// Checks of one rock after which the rules stop preferring another.
const MAX_CHECKS: u32 = 5;

/// RockSample's preferred actions (see the module docs), for the explicit
/// model [`RockSample::build`] gives and for the simulator
/// [`RockSample::simulator`]: both number states the same way.
#[derive(Debug, Clone)]
pub struct RockSampleKnowledge {
    n: usize,
    rocks: Vec<(usize, usize)>,
    sim: RockSampleSim,
}

/// What [`RockSampleKnowledge`] keeps of a history.
#[derive(Debug, Clone, PartialEq)]
pub struct RockSampleSummary {
    /// The rover's cell `x n + y`.
    cell: usize,
    /// Each rock's log-odds of being good.
    log_odds: Vec<f64>,
    /// Checks of each rock since the root.
    checks: Vec<u32>,
    /// Rocks sampled (so bad), or bad in every state drawn at the root.
    spent: Vec<bool>,
}

impl RockSampleSummary {
    /// Each rock's probability of being good.
    pub fn good_probabilities(&self) -> Vec<f64> {
        self.log_odds.iter().map(|lo| 1.0 / (1.0 + (-lo).exp())).collect()
    }
}

impl RockSample {
    /// The rules of RockSample's preferred actions for online search (see
    /// [`rocksample::knowledge`](crate::rocksample::knowledge)), for
    /// POMCP's `with_knowledge`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::rocksample::RockSampleParams;
    /// use pomdp_core::{ActionKnowledge, ActionSets, Check};
    ///
    /// let rs = RockSampleParams::new(4, 4).check()?;
    /// let model = rs.build()?;
    /// let rules = rs.knowledge();
    /// // At the start every rock is good with probability 1/2.
    /// let start = model.state_index("x0y2-BBBB")?;
    /// let mut mask = 0;
    /// let summary = rules.root(&model, &mut || {
    ///     mask = (mask + 1) % 16;
    ///     start + mask
    /// });
    /// let mut sets = ActionSets::default();
    /// rules.actions(&model, &summary, &start, &mut sets);
    /// let name = |a: &usize| model.actions().name(*a).to_string();
    /// // On the west edge, away from any rock: no west, no sample.
    /// assert_eq!(sets.legal.iter().map(name).collect::<Vec<_>>(),
    ///            ["north", "east", "south", "check-0", "check-1", "check-2", "check-3"]);
    /// // The rocks lie north, east and south; all four are uncertain.
    /// assert_eq!(sets.preferred.iter().map(name).collect::<Vec<_>>(),
    ///            ["north", "east", "south", "check-0", "check-1", "check-2", "check-3"]);
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn knowledge(&self) -> RockSampleKnowledge {
        RockSampleKnowledge {
            n: self.n,
            rocks: self.layout(),
            sim: self.simulator(),
        }
    }
}

impl RockSampleKnowledge {
    fn log_likelihood_ratio(&self, cell: usize, rock: usize) -> f64 {
        let right = self.sim.accuracy[cell * self.sim.k + rock].clamp(0.5, 1.0);
        let ratio = (right / (1.0 - right)).ln();
        if ratio.is_finite() { ratio } else { CERTAIN }
    }
}

impl<M: GenerativePomdp<State = usize> + ?Sized> ActionKnowledge<M> for RockSampleKnowledge {
    type Summary = RockSampleSummary;

    fn name(&self) -> Option<String> {
        Some("rocksample".into())
    }

    fn root(&self, _model: &M, draw: &mut dyn FnMut() -> usize) -> RockSampleSummary {
        let k = self.sim.k;
        let mut good = vec![0usize; k];
        let mut live = 0usize;
        let mut cell = self.sim.start_cell;
        for _ in 0..ROOT_DRAWS {
            let s = draw();
            if s >= self.sim.terminal {
                continue;
            }
            let (c, mask) = self.sim.decode(s);
            cell = c;
            live += 1;
            for (i, g) in good.iter_mut().enumerate() {
                *g += mask >> i & 1;
            }
        }
        // Laplace's rule keeps a rock never drawn good at a finite
        // log-odds.
        let log_odds = good
            .iter()
            .map(|&g| (((g as f64) + 0.5) / ((live - g) as f64 + 0.5)).ln())
            .collect();
        RockSampleSummary {
            cell,
            log_odds,
            checks: vec![0; k],
            spent: good.iter().map(|&g| live > 0 && g == 0).collect(),
        }
    }

    fn advance(&self, _model: &M, summary: &mut RockSampleSummary, action: usize, observation: usize) {
        let k = self.sim.k;
        let cell = summary.cell;
        match action {
            NORTH..=WEST => {
                if let Some(to) = self.sim.moves.get(cell * 4 + action).copied().flatten() {
                    summary.cell = to;
                }
            }
            a if a >= 4 && a < 4 + k => {
                let i = a - 4;
                summary.checks[i] = summary.checks[i].saturating_add(1);
                let ratio = self.log_likelihood_ratio(cell, i);
                let lo = summary.log_odds[i] + if observation == 1 { ratio } else { -ratio };
                summary.log_odds[i] = lo.clamp(-CERTAIN, CERTAIN);
            }
            _ => {
                if let Some(Some(i)) = self.sim.rock_at.get(cell) {
                    summary.spent[*i] = true;
                    summary.log_odds[*i] = -CERTAIN;
                }
            }
        }
    }

    fn actions(&self, _model: &M, summary: &RockSampleSummary, state: &usize, sets: &mut ActionSets) {
        if *state >= self.sim.terminal {
            return;
        }
        let k = self.sim.k;
        let (cell, _) = self.sim.decode(*state);
        let (x, y) = (cell / self.n, cell % self.n);
        for a in [NORTH, EAST, SOUTH, WEST] {
            if a == EAST || self.sim.moves[cell * 4 + a].is_some() {
                sets.legal.push(a);
            }
        }
        let live = |i: usize| !summary.spent[i];
        sets.legal.extend((0..k).filter(|&i| live(i)).map(|i| 4 + i));
        if let Some(i) = self.sim.rock_at[cell].filter(|&i| live(i)) {
            sets.legal.push(4 + k);
            if summary.log_odds[i] > UNDECIDED {
                sets.preferred.push(4 + k);
                return;
            }
        }
        let wanted: Vec<(usize, usize)> = (0..k)
            .filter(|&i| live(i) && summary.log_odds[i] >= -UNDECIDED)
            .map(|i| self.rocks[i])
            .collect();
        if wanted.is_empty() {
            sets.preferred.push(EAST);
            return;
        }
        let towards = [
            (NORTH, wanted.iter().any(|r| r.1 > y)),
            (EAST, wanted.iter().any(|r| r.0 > x)),
            (SOUTH, wanted.iter().any(|r| r.1 < y)),
            (WEST, wanted.iter().any(|r| r.0 < x)),
        ];
        sets.preferred.extend(towards.iter().filter(|t| t.1).map(|t| t.0));
        sets.preferred.extend(
            (0..k)
                .filter(|&i| live(i) && summary.log_odds[i].abs() < UNCERTAIN && summary.checks[i] < MAX_CHECKS)
                .map(|i| 4 + i),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rocksample::RockSampleParams;
    use pomdp_core::{Check, Pomdp};

    fn names(model: &Pomdp, actions: &[usize]) -> Vec<String> {
        actions.iter().map(|&a| model.actions().name(a).to_string()).collect()
    }

    /// RockSample[4,4] (sensor e^-d), its rules, and the start state with
    /// every rock bad, `x0y2-BBBB`.
    fn rocksample_4_4() -> (Pomdp, RockSampleKnowledge, usize) {
        let rs = RockSampleParams::new(4, 4).check().unwrap();
        let model = rs.build().unwrap();
        let start = model.state_index("x0y2-BBBB").unwrap();
        (model, rs.knowledge(), start)
    }

    #[test]
    fn readings_move_the_odds_by_bayes_rule_and_sampling_spends_a_rock() {
        // Rock 0 at (3, 1), the rover at (0, 2).
        let (model, rules, start) = rocksample_4_4();
        let mut mask = 0;
        let mut summary = rules.root(&model, &mut || {
            mask = (mask + 1) % 16;
            start + mask
        });
        // Rock 0 is good in 500 of the 1 000 draws: even odds.
        assert!((summary.good_probabilities()[0] - 0.5).abs() < 1e-12);
        // From even odds a good reading leaves the reading's accuracy,
        // (1 + e^-d) / 2 at d = sqrt(10).
        let accuracy = (1.0 + (-(10f64).sqrt()).exp()) / 2.0;
        let a = |name: &str| model.action_index(name).unwrap();
        ActionKnowledge::<Pomdp>::advance(&rules, &model, &mut summary, a("check-0"), 1);
        assert!((summary.good_probabilities()[0] - accuracy).abs() < 1e-12);
        // On the rock (three east, one south) a check reads it right.
        for m in ["east", "east", "east", "south"] {
            ActionKnowledge::<Pomdp>::advance(&rules, &model, &mut summary, a(m), 0);
        }
        ActionKnowledge::<Pomdp>::advance(&rules, &model, &mut summary, a("check-0"), 1);
        assert!(summary.good_probabilities()[0] > 1.0 - 1e-12);
        let on_rock = model.state_index("x3y1-GBBB").unwrap();
        let mut sets = ActionSets::default();
        rules.actions(&model, &summary, &on_rock, &mut sets);
        assert_eq!(names(&model, &sets.preferred), ["sample"]);
        // Sampled, the rock is spent: no check, no sample; the rover
        // moves on towards the others (north, south and west of it), or
        // checks them.
        ActionKnowledge::<Pomdp>::advance(&rules, &model, &mut summary, a("sample"), 0);
        sets.clear();
        rules.actions(&model, &summary, &on_rock, &mut sets);
        assert_eq!(
            names(&model, &sets.legal),
            ["north", "east", "south", "west", "check-1", "check-2", "check-3"]
        );
        assert_eq!(
            names(&model, &sets.preferred),
            ["north", "south", "west", "check-1", "check-2", "check-3"]
        );
    }

    #[test]
    fn with_every_rock_bad_the_rover_heads_east() {
        let (model, rules, start) = rocksample_4_4();
        let summary = rules.root(&model, &mut || start);
        let mut sets = ActionSets::default();
        rules.actions(&model, &summary, &start, &mut sets);
        assert_eq!(names(&model, &sets.legal), ["north", "east", "south"]);
        assert_eq!(names(&model, &sets.preferred), ["east"]);
        // The terminal state has no rules.
        sets.clear();
        rules.actions(&model, &summary, &(model.num_states() - 1), &mut sets);
        assert_eq!(sets, ActionSets::default());
    }
}
