//! POMCP: Monte-Carlo tree search over action-observation histories
//! (Silver & Veness, "Monte-Carlo Planning in Large POMDPs", NIPS 2010).
//!
//! Each simulation draws a state from the belief at the root and descends
//! the search tree, choosing actions by UCB1 (Kocsis & Szepesvári, "Bandit
//! based Monte-Carlo planning", ECML 2006) and following the observation
//! that the simulator returns. When it leaves the tree it adds one node
//! and estimates the rest of the return with a rollout policy
//! ([`Rollout`]). The returns are backed up as running means of each
//! action's value.
//!
//! Departures from the paper:
//! - the belief is held by the agent's filter ([`PlanningAgent`](super::PlanningAgent)
//!   with a [`ParticleFilter`](pomdp_core::ParticleFilter) or the exact
//!   updater), not by particles stored in the tree, and the tree is rebuilt
//!   at every decision rather than reused from the previous one's
//!   subtree. The particle filter's reinvigoration hook takes the place of
//!   the paper's particle reinvigoration;
//! - the exploration constant defaults to the range of returns the
//!   rewards allow over the search depth; the paper takes the range of
//!   returns seen in preliminary runs. It can be set, and the best value
//!   depends on the domain. With random rollouts (200 episodes of Tiger,
//!   20 of RockSample[7,8], up to 90 steps):
//!
//!   | `c` | Tiger, 2 000 simulations | RockSample[7,8], 20 000 |
//!   |---|---|---|
//!   | 20 | -245.4 ± 9.2 | 9.7 ± 1.1 |
//!   | 110 (one step's range in both) | -63.1 ± 5.1 | 8.8 ± 0.9 |
//!   | 500 | -9.5 ± 0.4 | |
//!   | 2 178 (the default in both) | 10.3 ± 1.9 | 4.5 ± 0.9 |
//! - the search depth stops where `gamma^d` falls below
//!   [`PomcpParams::discount_epsilon`], capped at [`PomcpParams::max_depth`].
//!
//! Domain knowledge ([`Pomcp::with_knowledge`], an
//! [`ActionKnowledge`]) is the paper's section 5: at a new node only the
//! legal actions are tried, the preferred ones start with
//! [`PomcpParams::prior_visits`] visits of value
//! [`PomcpParams::prior_value`], and rollouts take a preferred action at
//! random (a legal one where none is preferred, the rollout policy's where
//! the knowledge gives neither). The knowledge's summary of the history
//! starts from states drawn from the root belief and follows each
//! simulation's actions and observations, in the tree and in rollouts.
//!
//! # Examples
//!
//! ```
//! use pomdp_classic::tiger::TigerParams;
//! use pomdp_core::{Belief, Check};
//! use pomdp_solvers::online::{Planner, Pomcp, PomcpParams, StepBudget};
//!
//! let model = TigerParams::default().build()?;
//! // New nodes valued at 0 rather than by random rollouts, which in Tiger
//! // open doors at random (-45 a step).
//! let config = PomcpParams {
//!     budget: StepBudget::simulations(5_000)?,
//!     rollout_depth: Some(0),
//!     ..PomcpParams::default()
//! }
//! .check()?;
//! let mut pomcp = Pomcp::new(&model, config);
//! let mut rng = pomdp_core::seeded::stream(0, 0, 0);
//! // At the uniform belief opening a door is worth -45 at once: listen.
//! let plan = pomcp.plan(&model.start_belief(), &mut rng)?;
//! assert_eq!(model.actions().name(plan.action), "listen");
//! assert_eq!(plan.simulations, 5_000);
//! // Once sure of the tiger's side, open the other door (10 now, then the
//! // value of a fresh start).
//! let sure_left = Belief::point(2, 0)?;
//! let plan = pomcp.plan(&sure_left, &mut rng)?;
//! assert_eq!(model.actions().name(plan.action), "open-right");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use pomdp_core::{ActionKnowledge, ActionSets, Check, GenerativePomdp, NoKnowledge, RngCore, SampleBelief, checked};
use rand::Rng;

use super::{Plan, Planner, RandomRollout, Rollout, StepBudget, bad, horizon_depth};
use crate::error::{Error, Result};

/// POMCP's parameters, before checking.
#[derive(Debug, Clone, PartialEq)]
pub struct PomcpParams {
    /// Simulations or time per decision. Default: 1 s.
    pub budget: StepBudget,
    /// UCB1's exploration constant `c` in `Q + c sqrt(ln N / n)`; `None`
    /// (the default) takes the range of discounted returns the model's
    /// rewards allow over the search depth, `(R_max - R_min)(1 -
    /// gamma^D) / (1 - gamma)`, or 1 when the model gives no reward range.
    /// Finite and non-negative.
    pub exploration: Option<f64>,
    /// The deepest step a simulation reaches, tree and rollout together:
    /// at least 1. Default 90.
    pub max_depth: usize,
    /// Simulations stop where `gamma^depth` falls below this, in (0, 1).
    /// Default 0.01.
    pub discount_epsilon: f64,
    /// The most steps a rollout takes below the tree (within the search
    /// depth); 0 values every new node at 0. Default: unlimited. A rollout
    /// policy far worse than the planner's (random actions where they are
    /// costly) makes delaying the rollout look good; shorter rollouts
    /// weaken that bias.
    pub rollout_depth: Option<usize>,
    /// With domain knowledge, the visits a preferred action starts with
    /// (the paper's `n_init`), at most 1 000 000. Default 0: preferred
    /// actions guide rollouts only. A prior value below what the action
    /// earns starves it: on RockSample[7,8] with the exploration constant
    /// 10, 10 visits of value 1 (the DESPOT authors' defaults) kept the
    /// rover checking rocks for 90 steps in each of 10 episodes (return
    /// 0), where no prior visits returned 22.3 (docs/benchmarks.md).
    pub prior_visits: u32,
    /// With domain knowledge, the value a preferred action starts with
    /// (the paper's `V_init`): finite. Default 0.
    pub prior_value: f64,
}

impl Default for PomcpParams {
    fn default() -> Self {
        Self {
            budget: StepBudget::Time(std::time::Duration::from_secs(1)),
            exploration: None,
            max_depth: 90,
            discount_epsilon: 0.01,
            rollout_depth: None,
            prior_visits: 0,
            prior_value: 0.0,
        }
    }
}

checked! {
    /// Checked [`PomcpParams`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct PomcpConfig(PomcpParams);
}

impl Check for PomcpParams {
    type Checked = PomcpConfig;
    type Error = Error;

    fn check(self) -> Result<PomcpConfig> {
        if let Some(c) = self.exploration
            && !(c.is_finite() && c >= 0.0)
        {
            return Err(bad("exploration", format!("{c} is not a finite non-negative constant")));
        }
        if self.max_depth == 0 || self.max_depth > 100_000 {
            return Err(bad("max_depth", format!("{} is not in [1, 100000]", self.max_depth)));
        }
        let e = self.discount_epsilon;
        if !(e > 0.0 && e < 1.0) {
            return Err(bad("discount_epsilon", format!("{e} is not in (0, 1)")));
        }
        if self.prior_visits > 1_000_000 {
            return Err(bad(
                "prior_visits",
                format!("{} is not in [0, 1000000]", self.prior_visits),
            ));
        }
        if !self.prior_value.is_finite() {
            return Err(bad("prior_value", format!("{} is not finite", self.prior_value)));
        }
        match self.budget {
            StepBudget::Simulations(0) => return Err(bad("budget", "needs at least one simulation".into())),
            StepBudget::Time(t) | StepBudget::CpuTime(t) if t.is_zero() => {
                return Err(bad("budget", "needs a positive time".into()));
            }
            _ => {}
        }
        Ok(PomcpConfig::from_checked(self))
    }
}

/// Marks "no node" in the arenas' links.
const NONE: u32 = u32::MAX;

/// The visit count that marks an action the knowledge rules out at a node.
const ILLEGAL: u32 = u32::MAX;

/// A history node: its visit count and its actions, `actions` consecutive
/// entries from `first_action` (unset until expanded).
#[derive(Debug, Clone, Copy)]
struct HistoryNode {
    visits: u32,
    first_action: u32,
}

/// An action below a history: its visit count, the running mean of the
/// returns that followed it, and the head of its observation children.
#[derive(Debug, Clone, Copy)]
struct ActionEntry {
    visits: u32,
    value: f64,
    first_child: u32,
}

/// One observation child of an action: a link in the action's list.
#[derive(Debug, Clone, Copy)]
struct ChildLink {
    observation: usize,
    node: u32,
    next: u32,
}

/// The POMCP planner (see the module docs), for model `M` with rollout
/// policy `R` and domain knowledge `K`.
pub struct Pomcp<'m, M: GenerativePomdp + ?Sized, R = RandomRollout, K: ActionKnowledge<M> = NoKnowledge> {
    model: &'m M,
    config: PomcpConfig,
    rollout: R,
    knowledge: K,
    exploration: f64,
    depth: usize,
    nodes: Vec<HistoryNode>,
    actions: Vec<ActionEntry>,
    children: Vec<ChildLink>,
    /// The knowledge's summary of the history at each depth of the
    /// current simulation, the root's first.
    path: Vec<K::Summary>,
    /// Scratch for the knowledge's action sets.
    sets: ActionSets,
}

impl<'m, M: GenerativePomdp + ?Sized> Pomcp<'m, M> {
    /// A planner for `model` with random rollouts.
    pub fn new(model: &'m M, config: PomcpConfig) -> Self {
        Self::with_rollout(model, config, RandomRollout)
    }
}

impl<'m, M: GenerativePomdp + ?Sized, R: Rollout<M>> Pomcp<'m, M, R> {
    /// A planner for `model` whose rollouts follow `rollout`.
    pub fn with_rollout(model: &'m M, config: PomcpConfig, rollout: R) -> Self {
        let depth = horizon_depth(model.discount(), config.discount_epsilon, config.max_depth);
        let gamma = model.discount();
        let returns = if gamma < 1.0 {
            (1.0 - gamma.powi(depth as i32)) / (1.0 - gamma)
        } else {
            depth as f64
        };
        let exploration = config.exploration.unwrap_or_else(|| match model.reward_range() {
            Some((lo, hi)) if (hi - lo).is_finite() && hi > lo => (hi - lo) * returns,
            _ => 1.0,
        });
        Self {
            model,
            config,
            rollout,
            knowledge: NoKnowledge,
            exploration,
            depth,
            nodes: Vec::new(),
            actions: Vec::new(),
            children: Vec::new(),
            path: Vec::new(),
            sets: ActionSets::default(),
        }
    }

    /// The planner with domain `knowledge` (see the module docs): legal
    /// actions only, prior visits for the preferred ones, and rollouts
    /// among them.
    pub fn with_knowledge<K: ActionKnowledge<M>>(self, knowledge: K) -> Pomcp<'m, M, R, K> {
        Pomcp {
            model: self.model,
            config: self.config,
            rollout: self.rollout,
            knowledge,
            exploration: self.exploration,
            depth: self.depth,
            nodes: self.nodes,
            actions: self.actions,
            children: self.children,
            path: Vec::new(),
            sets: self.sets,
        }
    }
}

impl<'m, M: GenerativePomdp + ?Sized, R: Rollout<M>, K: ActionKnowledge<M>> Pomcp<'m, M, R, K> {
    /// The exploration constant in use.
    pub fn exploration(&self) -> f64 {
        self.exploration
    }

    /// The root's actions after the last decision: each action's visit
    /// count and mean return (prior visits and value included); an action
    /// the knowledge ruled out shows 0 visits and the value minus
    /// infinity.
    pub fn root_values(&self) -> Vec<(u32, f64)> {
        match self.nodes.first() {
            Some(root) if root.first_action != NONE => {
                let first = root.first_action as usize;
                (0..self.model.num_actions())
                    .map(|a| match self.actions[first + a] {
                        e if e.visits == ILLEGAL => (0, f64::NEG_INFINITY),
                        e => (e.visits, e.value),
                    })
                    .collect()
            }
            _ => Vec::new(),
        }
    }

    /// Nodes in the tree of the last decision.
    pub fn tree_size(&self) -> usize {
        self.nodes.len()
    }

    fn new_node(&mut self) -> u32 {
        self.nodes.push(HistoryNode {
            visits: 0,
            first_action: NONE,
        });
        (self.nodes.len() - 1) as u32
    }

    /// Gives `node`, reached in `state` at `depth`, its actions, set up by
    /// the knowledge.
    fn expand(&mut self, node: u32, state: &M::State, depth: usize) {
        let first = self.actions.len();
        let num_actions = self.model.num_actions();
        let entry = ActionEntry {
            visits: 0,
            value: 0.0,
            first_child: NONE,
        };
        self.actions.extend(std::iter::repeat_n(entry, num_actions));
        self.nodes[node as usize].first_action = first as u32;
        self.sets.clear();
        self.knowledge
            .actions(self.model, &self.path[depth], state, &mut self.sets);
        let entries = &mut self.actions[first..];
        if self.sets.legal.iter().any(|&a| a < num_actions) {
            for e in entries.iter_mut() {
                e.visits = ILLEGAL;
            }
            for &a in self.sets.legal.iter().filter(|&&a| a < num_actions) {
                entries[a].visits = 0;
            }
        }
        for &a in self.sets.preferred.iter().filter(|&&a| a < num_actions) {
            if entries[a].visits != ILLEGAL {
                entries[a].visits = self.config.prior_visits;
                entries[a].value = self.config.prior_value;
            }
        }
    }

    /// Writes the summary of depth `depth + 1`: depth `depth`'s, advanced
    /// past `action` and `observation`.
    fn advance_path(&mut self, depth: usize, action: usize, observation: usize) {
        let (done, next) = self.path.split_at_mut(depth + 1);
        next[0].clone_from(&done[depth]);
        self.knowledge.advance(self.model, &mut next[0], action, observation);
    }

    /// UCB1 over the node's legal actions; untried actions first, in
    /// order.
    fn select(&self, node: u32) -> usize {
        let h = self.nodes[node as usize];
        let first = h.first_action as usize;
        let log_n = f64::from(h.visits.max(1)).ln();
        let mut best = 0;
        let mut best_score = f64::NEG_INFINITY;
        for a in 0..self.model.num_actions() {
            let e = self.actions[first + a];
            if e.visits == ILLEGAL {
                continue;
            }
            if e.visits == 0 {
                return a;
            }
            let score = e.value + self.exploration * (log_n / f64::from(e.visits)).sqrt();
            if score > best_score {
                best_score = score;
                best = a;
            }
        }
        best
    }

    /// The child of `entry` for `observation`, created if new.
    fn child(&mut self, entry: usize, observation: usize) -> u32 {
        let mut link = self.actions[entry].first_child;
        while link != NONE {
            let c = self.children[link as usize];
            if c.observation == observation {
                return c.node;
            }
            link = c.next;
        }
        let node = self.new_node();
        self.children.push(ChildLink {
            observation,
            node,
            next: self.actions[entry].first_child,
        });
        self.actions[entry].first_child = (self.children.len() - 1) as u32;
        node
    }

    /// The discounted return of the default policy from `state`, `depth`
    /// steps below the root.
    fn rollout(&mut self, state: &M::State, depth: usize, rng: &mut dyn RngCore) -> f64 {
        let gamma = self.model.discount();
        let mut s = state.clone();
        let mut total = 0.0;
        let mut weight = 1.0;
        let end = match self.config.rollout_depth {
            Some(r) => self.depth.min(depth.saturating_add(r)),
            None => self.depth,
        };
        for d in depth..end {
            if self.model.is_terminal(&s) {
                break;
            }
            let a = self.rollout_action(&s, d, rng);
            let step = self.model.step(&s, a, rng);
            total += weight * step.reward;
            weight *= gamma;
            if d + 1 < end {
                self.advance_path(d, a, step.observation);
            }
            s = step.next_state;
        }
        total
    }

    /// A rollout's action in `state` at `depth`: a preferred action at
    /// random, else a legal one, else the rollout policy's.
    fn rollout_action(&mut self, state: &M::State, depth: usize, rng: &mut dyn RngCore) -> usize {
        let num_actions = self.model.num_actions();
        self.sets.clear();
        self.knowledge
            .actions(self.model, &self.path[depth], state, &mut self.sets);
        self.sets.preferred.retain(|&a| a < num_actions);
        if !self.sets.preferred.is_empty() {
            return self.sets.preferred[rng.random_range(0..self.sets.preferred.len())];
        }
        self.sets.legal.retain(|&a| a < num_actions);
        if !self.sets.legal.is_empty() {
            return self.sets.legal[rng.random_range(0..self.sets.legal.len())];
        }
        self.rollout.action(self.model, state, depth, rng) % num_actions
    }

    /// One simulation from `state` at `node`, `depth` steps below the root:
    /// its discounted return from there.
    fn simulate(&mut self, state: &M::State, node: u32, depth: usize, rng: &mut dyn RngCore) -> f64 {
        if depth >= self.depth || self.model.is_terminal(state) {
            return 0.0;
        }
        if self.nodes[node as usize].first_action == NONE {
            self.expand(node, state, depth);
            self.nodes[node as usize].visits += 1;
            return self.rollout(state, depth, rng);
        }
        let a = self.select(node);
        let entry = self.nodes[node as usize].first_action as usize + a;
        let step = self.model.step(state, a, rng);
        self.advance_path(depth, a, step.observation);
        let child = self.child(entry, step.observation);
        let future = self.simulate(&step.next_state, child, depth + 1, rng);
        let ret = step.reward + self.model.discount() * future;
        self.nodes[node as usize].visits += 1;
        let e = &mut self.actions[entry];
        e.visits += 1;
        e.value += (ret - e.value) / f64::from(e.visits);
        ret
    }
}

impl<M, R, K, B> Planner<B> for Pomcp<'_, M, R, K>
where
    M: GenerativePomdp + ?Sized,
    R: Rollout<M>,
    K: ActionKnowledge<M>,
    B: SampleBelief<M::State>,
{
    /// `pomcp`, or `pomcp+NAME` with knowledge that names itself.
    fn name(&self) -> String {
        match self.knowledge.name() {
            Some(k) => format!("pomcp+{k}"),
            None => "pomcp".into(),
        }
    }

    fn plan(&mut self, belief: &B, rng: &mut dyn RngCore) -> pomdp_core::Result<Plan> {
        let deadline = self.config.budget.start();
        self.nodes.clear();
        self.actions.clear();
        self.children.clear();
        let root = self.new_node();
        let draw = belief.sampler();
        let summary = self.knowledge.root(self.model, &mut || draw(rng));
        self.path.clear();
        self.path.resize(self.depth + 1, summary);
        let mut done = 0;
        while !deadline.exhausted(done) && self.nodes.len() < (NONE - 1) as usize {
            let s = draw(rng);
            if done == 0 {
                // The root's actions are set before its first simulation,
                // so that it steps rather than rolls out.
                self.expand(root, &s, 0);
            }
            self.simulate(&s, root, 0, rng);
            done += 1;
        }
        let first = self.nodes[root as usize].first_action as usize;
        let mut action = 0;
        let mut value = f64::NEG_INFINITY;
        for a in (0..self.model.num_actions()).filter(|_| first != NONE as usize) {
            let e = self.actions[first + a];
            if e.visits > 0 && e.visits != ILLEGAL && e.value > value {
                value = e.value;
                action = a;
            }
        }
        Ok(Plan {
            action,
            simulations: done,
            elapsed: deadline.elapsed(),
            value,
        })
    }
}
