//! Tag (Pineau, Gordon, Thrun, "Point-based value iteration: an anytime
//! algorithm for POMDPs", IJCAI 2003), in the encoding of the corpus's
//! `sarsop-TagAvoid.pomdp`.
//!
//! A robot and an opponent move on 29 cells: two rows of ten (`y` = 0 and
//! 1, `x` = 0..9, cells 0-9 and 10-19) and a 3 x 3 block above `x` = 5..7
//! (cells 20-28, row by row). The robot knows its own cell; the opponent's is
//! hidden.
//!
//! - **States**: robot cell `r` times opponent cell `o`, or "tagged"
//!   (`o` = 29): index `30 r + o`, 870 states.
//! - **Actions**: North, South, East, West, Catch. A move into a wall
//!   leaves the robot in place.
//! - **The opponent** moves after every move of the robot, away from where
//!   the robot was: with probability 0.4 along `x` (East if it is east of
//!   the robot, West if west, 0.2 each way if level), 0.4 along `y` the same
//!   way, and stays with 0.2. A step into a wall keeps it in place. Catch
//!   does not move it.
//! - **Catch** in the opponent's cell tags it (absorbing); elsewhere it does
//!   nothing.
//! - **Rewards**: -1 per move, +10 for a tag, -10 for a missed Catch, 0 for
//!   Catch once tagged.
//! - **Observations** (30): the robot's cell, or `yes` when a move ends in
//!   the opponent's cell.
//! - The start is uniform over the 841 untagged states; discount 0.95.

use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, SparseMatrix};

use pomdp_core::{Check, checked};

use crate::{Error, check_discount};

/// The 29 cells' `(x, y)`, in index order: `(0, 0)` to `(9, 0)`, `(0, 1)`
/// to `(9, 1)`, then the block `(5, 2)` to `(7, 4)` row by row.
///
/// # Examples
///
/// ```
/// let cells = pomdp_classic::tag::cells();
/// assert_eq!(cells.len(), 29);
/// assert_eq!((cells[9], cells[10], cells[20], cells[28]), ((9, 0), (0, 1), (5, 2), (7, 4)));
/// ```
pub fn cells() -> Vec<(i32, i32)> {
    let mut out: Vec<(i32, i32)> = (0..2).flat_map(|y| (0..10).map(move |x| (x, y))).collect();
    out.extend((2..5).flat_map(|y| (5..8).map(move |x| (x, y))));
    out
}

const CELLS: usize = 29;
const TAGGED: usize = 29;
const NORTH: usize = 0;
const SOUTH: usize = 1;
const EAST: usize = 2;
const WEST: usize = 3;
const CATCH: usize = 4;

/// Parameters of Tag: only the discount; the rest of the problem is fixed.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct TagParams {
    /// Discount, in (0, 1].
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TagParams::default().discount))]
    pub discount: f64,
    /// Tagging ends the episode: the tagged states give reward 0 under
    /// every action and are terminal ([`Pomdp::is_terminal`]), as in the
    /// original problem and the DESPOT authors' C++ code, instead of
    /// staying absorbing with -1 per move as in the TagAvoid encoding. The
    /// optimal values of both are the same, since Catch earns 0 there.
    #[cfg_attr(feature = "cli", arg(long))]
    pub tagging_ends: bool,
}

impl Default for TagParams {
    fn default() -> Self {
        Self {
            discount: 0.95,
            tagging_ends: false,
        }
    }
}

checked! {
    /// Checked [`TagParams`], ready to build.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Tag(TagParams);
}

impl Check for TagParams {
    type Checked = Tag;
    type Error = Error;

    fn check(self) -> Result<Tag, Error> {
        check_discount(self.discount)?;
        Ok(Tag::from_checked(self))
    }
}

impl TagParams {
    /// Checks the parameters and builds the model: `check()?.build()`.
    pub fn build(&self) -> Result<Pomdp, Error> {
        self.clone().check()?.build()
    }
}

impl Tag {
    /// Builds the model. State `30 r + o` (robot in cell `r`, opponent in
    /// cell `o`, or `o` = 29 once tagged) is named `s{30 r + o}`; actions
    /// `North`, `South`, `East`, `West`, `Catch`; observations `o0` ...
    /// `o28` (the robot's cell) and `yes`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tag::TagParams;
    ///
    /// let model = TagParams::default().build()?;
    /// let catch = model.action_index("Catch")?;
    /// // Robot and opponent both in cell 1 (state 31): Catch tags (state 59).
    /// assert_eq!(model.transition(catch).row(31).0, &[59]);
    /// assert_eq!(model.reward(31, catch), 10.0);
    /// assert_eq!(model.start_belief().nnz(), 29 * 29);
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn build(&self) -> Result<Pomdp, Error> {
        let cells = cells();
        let at = |x: i32, y: i32| cells.iter().position(|&c| c == (x, y));
        // The cell one step in a direction, or the same cell at a wall.
        let step = |c: usize, dir: usize| {
            let (x, y) = cells[c];
            let (x2, y2) = match dir {
                NORTH => (x, y + 1),
                SOUTH => (x, y - 1),
                EAST => (x + 1, y),
                _ => (x - 1, y),
            };
            at(x2, y2).unwrap_or(c)
        };
        let ns = CELLS * 30;
        let index = |r: usize, o: usize| 30 * r + o;
        // The opponent's next cell, away from the robot's cell `r`.
        let flee = |r: usize, o: usize| -> Vec<(usize, f64)> {
            let (rx, ry) = cells[r];
            let (ox, oy) = cells[o];
            let mut out = vec![(o, 0.2)];
            let axis = |toward_plus: usize, toward_minus: usize, mine: i32, theirs: i32| match theirs.cmp(&mine) {
                std::cmp::Ordering::Greater => vec![(toward_plus, 0.4)],
                std::cmp::Ordering::Less => vec![(toward_minus, 0.4)],
                std::cmp::Ordering::Equal => vec![(toward_plus, 0.2), (toward_minus, 0.2)],
            };
            for (dir, p) in axis(EAST, WEST, rx, ox).into_iter().chain(axis(NORTH, SOUTH, ry, oy)) {
                out.push((step(o, dir), p));
            }
            out
        };
        let mut transitions = Vec::with_capacity(5);
        for a in 0..5 {
            let rows: Vec<Vec<(u32, f64)>> = (0..ns)
                .map(|s| {
                    let (r, o) = (s / 30, s % 30);
                    if o == TAGGED {
                        return vec![(s as u32, 1.0)];
                    }
                    if a == CATCH {
                        let to = if r == o { index(r, TAGGED) } else { s };
                        return vec![(to as u32, 1.0)];
                    }
                    let r2 = step(r, a);
                    let mut row: Vec<(u32, f64)> = Vec::new();
                    for (o2, p) in flee(r, o) {
                        let s2 = index(r2, o2) as u32;
                        match row.iter_mut().find(|(c, _)| *c == s2) {
                            Some(entry) => entry.1 += p,
                            None => row.push((s2, p)),
                        }
                    }
                    row.sort_unstable_by_key(|e| e.0);
                    row
                })
                .collect();
            transitions.push(SparseMatrix::from_rows(ns, rows)?);
        }
        let yes = CELLS;
        let observation_probs = (0..5)
            .map(|a| {
                ObservationMatrix::from_fn(ns, CELLS + 1, |s, obs| {
                    let (r, o) = (s / 30, s % 30);
                    let seen = if a != CATCH && r == o { yes } else { r };
                    if obs == seen { 1.0 } else { 0.0 }
                })
            })
            .collect();
        let rewards = (0..5)
            .map(|a| {
                (0..ns)
                    .map(|s| {
                        let (r, o) = (s / 30, s % 30);
                        match (a, o) {
                            (CATCH, TAGGED) => 0.0,
                            (_, TAGGED) if self.tagging_ends => 0.0,
                            (CATCH, _) if r == o => 10.0,
                            (CATCH, _) => -10.0,
                            _ => -1.0,
                        }
                    })
                    .collect()
            })
            .collect();
        let untagged = (CELLS * CELLS) as f64;
        let start = (0..ns)
            .map(|s| if s % 30 == TAGGED { 0.0 } else { 1.0 / untagged })
            .collect();
        let mut observations: Vec<String> = (0..CELLS).map(|c| format!("o{c}")).collect();
        observations.push("yes".into());
        let model = Pomdp::new(ModelParts {
            states: (0..ns).map(|s| format!("s{s}")).collect(),
            actions: ["North", "South", "East", "West", "Catch"].map(String::from).to_vec(),
            observations,
            discount: self.discount,
            start,
            transitions,
            observation_probs,
            rewards,
        })?;
        if !self.tagging_ends {
            return Ok(model);
        }
        let tagged: Vec<usize> = (0..CELLS).map(|r| index(r, TAGGED)).collect();
        Ok(model.with_terminal_states(&tagged)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_hand_checked_rows() {
        let m = TagParams::default().build().unwrap();
        assert_eq!((m.num_states(), m.num_actions(), m.num_observations()), (870, 5, 30));
        // Robot and opponent both in cell 0, robot moves North to cell 10:
        // the opponent stays with 0.2, plus 0.2 for each of the two walls
        // (West, South); East to 1 and North to 10 take 0.2 each.
        let row = m.transition(NORTH).row(0);
        let got: Vec<(u32, f64)> = row.0.iter().copied().zip(row.1.iter().copied()).collect();
        let close = |a: &[(u32, f64)], b: &[(u32, f64)]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.0 == y.0 && (x.1 - y.1).abs() < 1e-12)
        };
        assert!(close(&got, &[(300, 0.6), (301, 0.2), (310, 0.2)]), "{got:?}");
        // Opponent at (5, 1), robot at (1, 0): away is East (to 16) and
        // North (into the block, cell 20).
        let row = m.transition(NORTH).row(45);
        let got: Vec<(u32, f64)> = row.0.iter().copied().zip(row.1.iter().copied()).collect();
        assert!(close(&got, &[(345, 0.2), (346, 0.4), (350, 0.4)]), "{got:?}");
        // Catch tags in the same cell, else nothing moves.
        assert_eq!(m.transition(CATCH).row(31).0, &[59]);
        assert_eq!(m.transition(CATCH).row(32).0, &[32]);
        assert_eq!(
            (m.reward(31, CATCH), m.reward(32, CATCH), m.reward(59, CATCH)),
            (10.0, -10.0, 0.0)
        );
        // A move into the opponent's cell is seen; Catch never reports yes.
        assert_eq!(m.observation(NORTH).get(31, 29), 1.0);
        assert_eq!(m.observation(CATCH).get(31, 1), 1.0);
        assert_eq!(m.start_belief().nnz(), 841);
    }

    /// The underlying MDP's optimal values by value iteration.
    fn mdp_values(m: &Pomdp) -> Vec<f64> {
        let mut v = vec![0.0; m.num_states()];
        for _ in 0..400 {
            v = (0..m.num_states())
                .map(|s| {
                    (0..m.num_actions())
                        .map(|a| {
                            let (to, p) = m.transition(a).row(s);
                            let next: f64 = to.iter().zip(p).map(|(&t, &p)| p * v[t as usize]).sum();
                            m.reward(s, a) + m.discount() * next
                        })
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .collect();
        }
        v
    }

    #[test]
    fn tagging_ends_marks_the_tagged_states_terminal_and_keeps_the_optimal_values() {
        let avoid = TagParams::default().build().unwrap();
        let ends = TagParams {
            tagging_ends: true,
            ..TagParams::default()
        }
        .build()
        .unwrap();
        let tagged: Vec<usize> = (0..CELLS).map(|r| 30 * r + TAGGED).collect();
        assert_eq!(ends.terminal_states(), tagged);
        assert!(avoid.terminal_states().is_empty());
        for a in 0..5 {
            for s in 0..avoid.num_states() {
                assert_eq!(avoid.transition(a).row(s), ends.transition(a).row(s));
                let want = if s % 30 == TAGGED { 0.0 } else { avoid.reward(s, a) };
                assert_eq!(ends.reward(s, a), want, "state {s} action {a}");
            }
        }
        assert_eq!(avoid.reward(59, NORTH), -1.0);
        // Catch earns 0 in a tagged state, so the optimum there is 0 in
        // both encodings and every value agrees.
        let (va, ve) = (mdp_values(&avoid), mdp_values(&ends));
        assert!(va.iter().zip(&ve).all(|(a, e)| (a - e).abs() < 1e-9));
        assert!(va[31] > 9.0 && va[59] == 0.0);
    }
}
