//! HSVI's belief tree: the beliefs a search has reached, their posteriors,
//! and each belief's cached bounds, kept up to date incrementally against
//! the stores of [`super::stores`]; and the backup that adds to the stores
//! (Smith, Simmons, UAI 2004 and 2005).
//!
//! Why it is built this way:
//! - **Nodes cache their bounds.** Both stores only grow between prunes,
//!   and every node remembers how many vectors and points of its block it
//!   has already seen, so bringing a node up to date costs only the entries
//!   added since. The upper bound can only fall and the lower bound only
//!   rise, so a cached value stays valid. A prune renumbers what the nodes
//!   have seen; a leaf whose best vector went starts its lower bound over.
//! - **Posteriors are computed once.** A node keeps, per action, its
//!   expected reward and its children with their probabilities; beliefs
//!   equal within 1e-9, reached by different paths, share a node.
//! - **Refreshes are batched.** Nodes wait, stale, until a batch brings
//!   many up to date at once, in parallel when there is enough work. Each
//!   node's new bound depends only on the stores and its own cache, and
//!   results are applied in order, so the outcome does not depend on the
//!   thread count.
//! - **A new node is refreshed before it enters the tree.** An expansion
//!   computes the bounds of the posteriors the tree does not hold yet,
//!   from every point and vector of their blocks, one task each, the
//!   largest first from one queue (see [`super::schedule`]): the bulk of
//!   an expansion's work, in one parallel step with few waits, instead of
//!   the step's later batches. The stores do not change before those
//!   batches, so the upper bounds are the ones they gave, bit for bit; a
//!   lower bound is read before the deferred refresh would have read it,
//!   and the next refresh reads the rest. Those refreshes read only the
//!   stores, shared through `Arc`s, and the posteriors, while the entry
//!   of the nodes (the index, the node list) reads neither store: the two
//!   run side by side, and the new nodes' beliefs and bounds are moved in
//!   after both, in order.
//! - **Deferred refreshes fill the serial parts.** A trial's step needs
//!   the lower bounds under its action only; those under the other
//!   actions, which the backup on the way back reads, are deferred and
//!   computed beside the serial work of later steps: a small expansion,
//!   a refresh batch too small to split, a backup's vector. The
//!   share taken each time is sized by counted work, never by timing, and
//!   a refresh made early reads the stores' first entries and leaves the
//!   rest to the next (both stores only grow between renumberings, which
//!   happen in the backups, after every share is applied), so the outcome
//!   is the same on any number of threads.
//! - **A backup's point search runs beside the next backup.** The points
//!   a new point implies are only removed to keep the store small: they
//!   lower no bound (the new point's term is at most theirs at every
//!   belief). So the search, which reads every point of the block, runs
//!   beside the next backup's reads, which do not change the point store,
//!   and its removals are applied before that backup adds its own point.
//!   The search is cut into chunks of points that the threads take in
//!   turn, and the reads' thread takes part once its reads are done. The
//!   removals happen at the same place in the sequence on any number of
//!   threads.
//! - **Expansions are parallel over actions.** Each action's posteriors,
//!   with their keys, places and corner values, are computed on rayon's
//!   threads, each with its own belief updater; they are then entered into
//!   the tree in action and observation order, so node ids do not depend on
//!   the thread count either.

use std::hash::{Hash, Hasher};
use std::sync::{Arc, Mutex, PoisonError};

use pomdp_core::{Belief, BeliefUpdater, Pomdp};
use rayon::prelude::*;
use rustc_hash::{FxHashMap, FxHasher};

use super::schedule;
use super::stores::{AlphaRef, AlphaStore, ImpliedSearch, Layout, NewPoint, PointStore};
use crate::alpha::AlphaSet;
use crate::structure::{ObservationSupport, StateClasses};

/// Index of a node in the tree.
pub(super) type NodeId = u32;

/// Multiply-adds below which a batch of refreshes stays on one thread.
const PARALLEL_WORK: usize = 40_000;

/// Beliefs whose entries differ by less than this are one node.
const SAME_BELIEF: f64 = 1e-9;

/// Belief entries times actions below which an expansion stays on one
/// thread.
const PARALLEL_EXPANSION: usize = 256;

/// About the multiply-adds of a refresh that an expansion takes per entry
/// of its belief and action, to size the deferred refreshes computed
/// beside it.
const EXPANSION_WORK: usize = 400;

/// A posterior with what entering it into the tree needs, computed apart
/// from the tree so that an expansion's actions can be computed in
/// parallel.
struct Prepared {
    belief: Belief,
    key: u64,
    block: u32,
    positions: Vec<u32>,
    corner_value: f64,
}

/// A new sawtooth point whose implied points are still to be found and
/// removed: its block, index and gain (see [`PointStore::implied`]).
struct PointSearch {
    block: u32,
    index: u32,
    point: NewPoint,
    gain: f64,
}

/// What a backup reads before it changes the stores (see
/// [`SearchTree::backup_reads`]).
struct BackupReads {
    /// The node's upper Bellman value.
    upper: f64,
    /// The node's new point, where that value lowers its bound enough.
    point: Option<NewPoint>,
    /// The new vector and its action, where it raises the lower bound.
    vector: Option<(usize, Vec<f64>)>,
}

/// One action's part of an expansion: `b . R(., a)` and, per observation
/// of positive probability, the observation, its probability and the
/// posterior.
type ActionOutcomes = (f64, Vec<(u32, f64, Prepared)>);

/// A node's new bounds, either `None` where it has seen every entry.
type Update = (Option<UpperUpdate>, Option<LowerUpdate>);

/// A node's new upper bound and the count of points it has seen.
struct UpperUpdate {
    upper: f64,
    seen: u32,
}

/// A node's new best vector and the counts of vectors it has seen.
struct LowerUpdate {
    best: AlphaRef,
    lower: f64,
    own_seen: u32,
    mixed_seen: u32,
}

/// A node's outcomes under every action, each field in one allocation
/// (a vector per action cost a header and an allocation per action).
#[derive(Debug, Clone)]
struct Branches {
    /// `b . R(., a)` per action.
    rewards: Box<[f64]>,
    /// Action `a`'s outcomes are `outcomes[starts[a]..starts[a + 1]]`.
    starts: Box<[u32]>,
    /// `(o, Pr(o | b, a), child)` for the observations that can occur.
    outcomes: Box<[(u32, f64, NodeId)]>,
}

impl Branches {
    fn outcomes(&self, a: usize) -> &[(u32, f64, NodeId)] {
        &self.outcomes[self.starts[a] as usize..self.starts[a + 1] as usize]
    }

    /// `(b . R(., a), outcomes under a)` for every action, in order.
    fn iter(&self) -> impl Iterator<Item = (f64, &[(u32, f64, NodeId)])> + '_ {
        (0..self.rewards.len()).map(|a| (self.rewards[a], self.outcomes(a)))
    }
}

/// A node's belief and the positions of its support in its block.
#[derive(Debug, Clone)]
struct Local {
    belief: Belief,
    positions: Vec<u32>,
}

/// Where a node was first reached: its parent, the action and the
/// observation. The root has none.
#[derive(Debug, Clone, Copy)]
struct Origin {
    parent: NodeId,
    action: u32,
    observation: u32,
}

#[derive(Debug, Clone)]
struct Node {
    /// `None` once dropped to save memory (only an unexpanded node's);
    /// [`SearchTree::restore`] computes it again from `origin`, bit for bit.
    local: Option<Box<Local>>,
    origin: Option<Origin>,
    /// Entries of the belief, kept when the belief is dropped.
    nnz: u32,
    /// The next older node whose belief has the same key, if any.
    same_key: Option<NodeId>,
    /// The node's block: its class, or the mixed block.
    block: u32,
    /// `b . corners`.
    corner_value: f64,
    upper: f64,
    points_seen: u32,
    /// This node's own sawtooth point, if it has one.
    point: Option<u32>,
    lower: f64,
    best: AlphaRef,
    own_seen: u32,
    mixed_seen: u32,
    branches: Option<Box<Branches>>,
}

/// The belief tree with both bounds.
pub(super) struct SearchTree<'m> {
    model: &'m Pomdp,
    support: Arc<ObservationSupport>,
    /// One belief updater per rayon thread (the scratch of an update), the
    /// first also for the calling thread; an updater holds no state between
    /// updates, so which one serves an update does not change its result.
    updaters: Vec<Mutex<BeliefUpdater<'m>>>,
    discount: f64,
    corners: Vec<f64>,
    /// Shared, as the point store is, with the first refreshes that run
    /// beside the entry of an expansion's nodes (see
    /// [`Self::enter_posteriors`]).
    alphas: Arc<AlphaStore>,
    /// Shared with the search for the points a new point implies, which
    /// runs beside the next backup (see [`Self::backup`]), and with the
    /// first refreshes that run beside the entry of new nodes (see
    /// [`Self::enter_posteriors`]); changed only when neither runs,
    /// through [`Arc::make_mut`], which then holds the only reference and
    /// copies nothing.
    points: Arc<PointStore>,
    /// The search for the points that the last backup's new point
    /// implies, made beside the next backup.
    due_search: Option<PointSearch>,
    nodes: Vec<Node>,
    nodes_of_block: Vec<Vec<NodeId>>,
    /// The newest node of each belief key; older nodes of the same key
    /// follow through [`Node::same_key`].
    index: FxHashMap<u64, NodeId>,
    /// An estimate of the nodes' memory, in bytes.
    node_bytes: usize,
    /// Number of nodes with their posteriors.
    expanded: usize,
    /// Times the beliefs of unexpanded nodes were dropped.
    evictions: usize,
    /// Bytes of the stored beliefs of unexpanded nodes.
    droppable_bytes: usize,
    /// Bytes of every stored belief but the root's.
    stored_bytes: usize,
    /// Evictions that dropped the expanded nodes' beliefs too.
    deep_evictions: usize,
}

impl<'m> SearchTree<'m> {
    /// A tree holding only `root`, with the FIB values as corners and the
    /// blind vectors as the first lower bound.
    pub fn new(
        model: &'m Pomdp,
        support: Arc<ObservationSupport>,
        classes: StateClasses,
        corners: Vec<f64>,
        blind: &AlphaSet,
        root: Belief,
    ) -> Self {
        let blocks = classes.num_classes() + 1;
        let layout = Layout::new(classes);
        let mut tree = Self {
            model,
            support,
            updaters: (0..rayon::current_num_threads().max(1))
                .map(|_| Mutex::new(BeliefUpdater::new(model)))
                .collect(),
            discount: model.discount(),
            corners,
            points: Arc::new(PointStore::new(&layout)),
            due_search: None,
            alphas: Arc::new(AlphaStore::new(model, layout, blind)),
            nodes: Vec::new(),
            nodes_of_block: vec![Vec::new(); blocks],
            index: FxHashMap::default(),
            node_bytes: 0,
            expanded: 0,
            evictions: 0,
            droppable_bytes: 0,
            stored_bytes: 0,
            deep_evictions: 0,
        };
        let root = tree.intern(root, None);
        tree.refresh(root);
        tree
    }

    pub fn num_classes(&self) -> usize {
        self.alphas.layout().num_classes()
    }

    /// The node's cached upper bound (refresh it first to have it current).
    pub fn upper(&self, id: NodeId) -> f64 {
        self.nodes[id as usize].upper
    }

    /// The node's cached lower bound (refresh it first to have it current).
    pub fn lower(&self, id: NodeId) -> f64 {
        self.nodes[id as usize].lower
    }

    /// `(o, Pr(o | b, a), child)` of an expanded node under action `a`.
    pub fn outcomes(&self, id: NodeId, a: usize) -> Option<&[(u32, f64, NodeId)]> {
        let branches = self.nodes[id as usize].branches.as_ref()?;
        Some(branches.outcomes(a))
    }

    fn key(belief: &Belief) -> u64 {
        let mut h = FxHasher::default();
        belief.indices().hash(&mut h);
        for p in belief.probs() {
            ((p * 1e9).round() as i64).hash(&mut h);
        }
        h.finish()
    }

    /// Bytes of a stored belief of `nnz` entries and its positions: the
    /// entries and the three allocations.
    fn local_bytes(nnz: usize) -> usize {
        nnz * 16 + std::mem::size_of::<Local>() + 48
    }

    /// A posterior with its key, place and corner value.
    fn prepare(layout: &Layout, corners: &[f64], belief: Belief) -> Prepared {
        let (block, positions) = layout.place(&belief);
        Prepared {
            key: Self::key(&belief),
            corner_value: belief.dot(corners),
            block,
            positions,
            belief,
        }
    }

    /// The node of `belief`, created if new, with where it was reached.
    fn intern(&mut self, belief: Belief, origin: Option<Origin>) -> NodeId {
        let prepared = Self::prepare(self.alphas.layout(), &self.corners, belief);
        self.intern_prepared(prepared, origin)
    }

    /// [`Self::intern`] of a prepared posterior.
    fn intern_prepared(&mut self, prepared: Prepared, origin: Option<Origin>) -> NodeId {
        let made_from = self.nodes.len() as NodeId;
        if let Some(id) = self.find(&prepared, made_from, &[]) {
            return id;
        }
        let id = self.make_node(&prepared, origin);
        let Prepared { belief, positions, .. } = prepared;
        self.nodes[id as usize].local = Some(Box::new(Local { belief, positions }));
        id
    }

    /// The node of the prepared belief, if the tree has one: the oldest
    /// of its key whose belief is equal within [`SAME_BELIEF`], restoring
    /// dropped beliefs to compare them. Nodes from `made_from` on are being
    /// entered and hold no belief yet: theirs is `made[id - made_from]`.
    fn find(&mut self, prepared: &Prepared, made_from: NodeId, made: &[&Prepared]) -> Option<NodeId> {
        // Oldest first, so that the first node made wins a near tie.
        let mut candidates = Vec::new();
        let mut next = self.index.get(&prepared.key).copied();
        while let Some(id) = next {
            candidates.push(id);
            next = self.nodes[id as usize].same_key;
        }
        for &id in candidates.iter().rev() {
            let other = if id >= made_from {
                &made[(id - made_from) as usize].belief
            } else {
                self.restore(id);
                let Some(local) = self.nodes[id as usize].local.as_ref() else {
                    continue;
                };
                &local.belief
            };
            if Self::same_belief(other, &prepared.belief) {
                return Some(id);
            }
        }
        None
    }

    /// A new node of the prepared belief, in the index, without its belief
    /// yet (the caller moves it in): the memory it will take is counted.
    /// Its bounds stay stale (upper at the corners, no lower bound) until a
    /// refresh.
    fn make_node(&mut self, prepared: &Prepared, origin: Option<Origin>) -> NodeId {
        let id = self.nodes.len() as NodeId;
        let nnz = prepared.belief.nnz();
        // The belief, its positions, the node and its index entry (a key
        // and an id, in a table at most 7/8 full).
        self.node_bytes += Self::local_bytes(nnz) + std::mem::size_of::<Node>() + 24;
        if origin.is_some() {
            self.droppable_bytes += Self::local_bytes(nnz);
            self.stored_bytes += Self::local_bytes(nnz);
        }
        self.nodes.push(Node {
            local: None,
            origin,
            nnz: nnz as u32,
            same_key: self.index.get(&prepared.key).copied(),
            block: prepared.block,
            corner_value: prepared.corner_value,
            upper: prepared.corner_value,
            points_seen: 0,
            point: None,
            lower: f64::NEG_INFINITY,
            best: AlphaRef { block: 0, index: 0 },
            own_seen: 0,
            mixed_seen: 0,
            branches: None,
        });
        self.nodes_of_block[prepared.block as usize].push(id);
        self.index.insert(prepared.key, id);
        id
    }

    /// Whether two beliefs are one node: the same support, and entries
    /// within [`SAME_BELIEF`].
    fn same_belief(a: &Belief, b: &Belief) -> bool {
        a.indices() == b.indices()
            && a.probs()
                .iter()
                .zip(b.probs())
                .all(|(p, q)| (p - q).abs() <= SAME_BELIEF)
    }

    /// Whether the tree may hold a node of the prepared belief: one of the
    /// same key whose belief is equal within [`SAME_BELIEF`] or dropped.
    fn may_hold(&self, prepared: &Prepared) -> bool {
        let mut next = self.index.get(&prepared.key).copied();
        while let Some(id) = next {
            let node = &self.nodes[id as usize];
            let Some(local) = node.local.as_ref() else {
                return true;
            };
            if Self::same_belief(&local.belief, &prepared.belief) {
                return true;
            }
            next = node.same_key;
        }
        false
    }

    /// The first refresh of a new node of the prepared belief: what
    /// [`Self::refresh`] computes for a node that has seen nothing.
    fn first_refresh(points: &PointStore, alphas: &AlphaStore, prepared: &Prepared) -> Update {
        let (positions, probs) = (&prepared.positions, prepared.belief.probs());
        (
            Self::upper_from(
                points,
                prepared.block,
                0,
                positions,
                probs,
                prepared.corner_value,
                prepared.corner_value,
            ),
            Self::lower_from(
                alphas,
                prepared.block,
                (0, 0),
                (AlphaRef { block: 0, index: 0 }, f64::NEG_INFINITY),
                positions,
                prepared.belief.indices(),
                probs,
            ),
        )
    }

    /// Whether a node has its posteriors already.
    pub fn is_expanded(&self, id: NodeId) -> bool {
        self.nodes[id as usize].branches.is_some()
    }

    /// An estimate of the memory the nodes take, in bytes.
    pub fn node_bytes(&self) -> usize {
        self.node_bytes
    }

    /// Number of nodes, and of those expanded.
    pub fn node_counts(&self) -> (usize, usize) {
        (self.nodes.len(), self.expanded)
    }

    /// Bytes of the stored beliefs of unexpanded nodes, which
    /// [`Self::evict`] drops first.
    pub fn droppable_bytes(&self) -> usize {
        self.droppable_bytes
    }

    /// Bytes of every stored belief but the root's.
    pub fn stored_bytes(&self) -> usize {
        self.stored_bytes
    }

    /// Times beliefs were dropped ([`Self::evict`]).
    pub fn evictions(&self) -> usize {
        self.evictions
    }

    /// Times the expanded nodes' beliefs were dropped too.
    pub fn deep_evictions(&self) -> usize {
        self.deep_evictions
    }

    /// Drops the stored beliefs of every unexpanded node, the bulk of the
    /// tree, and with `expanded_too` those of the expanded nodes as well
    /// (all but the root's), keeping every cached bound;
    /// [`Self::restore`] computes a belief again when it is needed.
    pub fn evict(&mut self, expanded_too: bool) {
        let mut freed = 0;
        let mut dropped = Vec::new();
        for node in &mut self.nodes {
            if (expanded_too || node.branches.is_none()) && node.origin.is_some() {
                if let Some(local) = node.local.take() {
                    freed += Self::local_bytes(node.nnz as usize);
                    dropped.push(local);
                }
            }
        }
        // Freeing hundreds of thousands of beliefs is most of the pass: it
        // is left to a worker of the pool, off the trial's path.
        if !dropped.is_empty() {
            rayon::spawn(move || drop(dropped));
        }
        self.node_bytes -= freed;
        self.stored_bytes -= freed;
        self.droppable_bytes = 0;
        self.evictions += 1;
        self.deep_evictions += usize::from(expanded_too);
    }

    /// Computes a dropped belief again, and first those of its ancestors
    /// that were dropped too.
    fn restore(&mut self, id: NodeId) {
        if self.nodes[id as usize].local.is_some() {
            return;
        }
        let mut chain = vec![id];
        while let Some(&last) = chain.last() {
            let node = &self.nodes[last as usize];
            match node.origin {
                Some(origin) if node.local.is_none() => chain.push(origin.parent),
                _ => break,
            }
        }
        // The last of the chain holds its belief (the root always does).
        for &id in chain.iter().rev().skip(1) {
            self.restore_from_parent(id);
        }
    }

    /// Computes a dropped belief from its parent's, which is stored, with
    /// the other dropped beliefs under the same parent and action: the
    /// posteriors of the parent's belief as [`Self::expand`] computed
    /// them, so the same bits.
    fn restore_from_parent(&mut self, id: NodeId) {
        let node = &self.nodes[id as usize];
        let (true, Some(origin)) = (node.local.is_none(), node.origin) else {
            return;
        };
        let a = origin.action as usize;
        let Some(parent) = self.nodes[origin.parent as usize].local.as_ref() else {
            return;
        };
        let posts = self.updater().update_all(&parent.belief, a);
        let siblings: Vec<(u32, NodeId)> = self.nodes[origin.parent as usize]
            .branches
            .as_ref()
            .map(|b| b.outcomes(a).iter().map(|&(o, _, c)| (o, c)).collect())
            .unwrap_or_default();
        let mut posts: Vec<Option<Belief>> = posts.into_iter().map(|p| p.map(|p| p.belief)).collect();
        for (o, child) in siblings {
            let node = &self.nodes[child as usize];
            // Only the children first reached here: a child shared with
            // another path holds the belief of its own origin.
            let first_here = node
                .origin
                .is_some_and(|c| c.parent == origin.parent && c.action == origin.action && c.observation == o);
            if node.local.is_some() || !first_here {
                continue;
            }
            let Some(belief) = posts.get_mut(o as usize).and_then(Option::take) else {
                continue;
            };
            let (_, positions) = self.alphas.layout().place(&belief);
            let bytes = Self::local_bytes(belief.nnz());
            self.node_bytes += bytes;
            self.stored_bytes += bytes;
            if node.branches.is_none() {
                self.droppable_bytes += bytes;
            }
            self.nodes[child as usize].local = Some(Box::new(Local { belief, positions }));
        }
    }

    /// The belief updater of the calling thread.
    fn updater(&self) -> std::sync::MutexGuard<'_, BeliefUpdater<'m>> {
        let i = rayon::current_thread_index().unwrap_or(0) % self.updaters.len();
        self.updaters[i].lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Computes the node's posteriors, once, and meanwhile brings a share
    /// of `pending` up to date as [`Self::refresh_many`] would (about the
    /// expansion's work, taken from its front), on another thread when
    /// there is one: a small belief's expansion is serial, and the
    /// refreshes a trial defers (see [`Self::defer_other_children`]) fill
    /// the other thread. The posteriors' actions are computed in parallel
    /// when the belief is large enough to pay for it (see the module doc).
    pub fn expand(&mut self, id: NodeId, pending: &mut Vec<(NodeId, bool)>) {
        if self.nodes[id as usize].branches.is_some() {
            return;
        }
        self.restore(id);
        let nnz = self.nodes[id as usize].nnz as usize;
        let budget = nnz
            .saturating_mul(self.model.num_actions())
            .saturating_mul(EXPANSION_WORK);
        let share = self.share_of(pending, budget);
        let (per_action, updates) =
            schedule::join_if_work(!share.is_empty(), || self.posteriors(id), || self.updates(&share));
        self.apply(&share, updates);
        if let Some(per_action) = per_action {
            self.enter_posteriors(id, per_action);
        }
    }

    /// Every action's outcomes at a node whose belief is stored.
    fn posteriors(&self, id: NodeId) -> Option<Vec<ActionOutcomes>> {
        let belief = &self.nodes[id as usize].local.as_ref()?.belief;
        let (model, layout, corners) = (self.model, self.alphas.layout(), &self.corners);
        let na = model.num_actions();
        let action_outcomes = |a: usize| -> ActionOutcomes {
            let posts = self.updater().update_all(belief, a);
            let prepared = posts
                .into_iter()
                .enumerate()
                .filter_map(|(o, post)| {
                    post.map(|p| (o as u32, p.probability, Self::prepare(layout, corners, p.belief)))
                })
                .collect();
            (belief.dot(model.reward_column(a)), prepared)
        };
        Some(
            if belief.nnz() * na >= PARALLEL_EXPANSION && self.updaters.len() > 1 && rayon::current_num_threads() > 1 {
                (0..na).into_par_iter().map(action_outcomes).collect()
            } else {
                (0..na).map(action_outcomes).collect()
            },
        )
    }

    /// The first refreshes of the posteriors new to the tree, or `None`
    /// for the others, from the stores alone: they read every point and
    /// vector of their blocks, and are most of an expansion's work. One
    /// task each when there is enough work, the largest first: the tasks
    /// left when a thread runs out are the small ones.
    fn first_refreshes(
        points: &PointStore,
        alphas: &AlphaStore,
        per_action: &[ActionOutcomes],
        new: &[bool],
    ) -> Vec<Option<Update>> {
        let posts = per_action.iter().flat_map(|(_, posts)| posts.iter().map(|(_, _, p)| p));
        let fresh: Vec<&Prepared> = posts.zip(new).filter(|(_, new)| **new).map(|(p, _)| p).collect();
        let work: Vec<usize> = fresh
            .iter()
            .map(|p| (points.len(p.block) + alphas.len(p.block)).saturating_mul(p.belief.nnz()))
            .collect();
        let first = |k: usize| Self::first_refresh(points, alphas, fresh[k]);
        let total = work.iter().fold(0, |sum: usize, &w| sum.saturating_add(w));
        let mut updates = if total >= PARALLEL_WORK && rayon::current_num_threads() > 1 {
            schedule::map_largest_first(&work, first)
        } else {
            (0..fresh.len()).map(first).collect()
        }
        .into_iter();
        new.iter().map(|&new| if new { updates.next() } else { None }).collect()
    }

    /// Enters a node's posteriors into the tree, in action and observation
    /// order. The first refreshes of those new to it (see
    /// [`Self::first_refreshes`]) read only the stores and the posteriors,
    /// and entering reads and changes only the nodes and the index; so
    /// they run side by side, on another thread when there is one, and the
    /// entry, serial, waits for no one. The new nodes' beliefs and bounds
    /// are moved in after both.
    fn enter_posteriors(&mut self, id: NodeId, per_action: Vec<ActionOutcomes>) {
        let new: Vec<bool> = per_action
            .iter()
            .flat_map(|(_, posts)| posts.iter().map(|(_, _, prepared)| !self.may_hold(prepared)))
            .collect();
        let (points, alphas) = (Arc::clone(&self.points), Arc::clone(&self.alphas));
        let (children, firsts) = schedule::join_if_work(
            new.contains(&true),
            || self.place_posteriors(id, &per_action),
            || Self::first_refreshes(&points, &alphas, &per_action, &new),
        );
        drop((points, alphas));
        let na = per_action.len();
        let (mut rewards, mut starts) = (Vec::with_capacity(na), Vec::with_capacity(na + 1));
        let mut outcomes = Vec::with_capacity(children.len());
        starts.push(0);
        let mut placed = children.into_iter().zip(firsts);
        for (reward, posts) in per_action {
            rewards.push(reward);
            for ((o, probability, prepared), ((child, made), first)) in posts.into_iter().zip(&mut placed) {
                self.node_bytes += 16;
                if made {
                    let Prepared { belief, positions, .. } = prepared;
                    self.nodes[child as usize].local = Some(Box::new(Local { belief, positions }));
                    if let Some(update) = first {
                        self.apply_update(child, update);
                    }
                }
                outcomes.push((o, probability, child));
            }
            starts.push(outcomes.len() as u32);
        }
        // The three allocations and their entries (16 bytes an outcome,
        // counted above).
        self.node_bytes += std::mem::size_of::<Branches>() + na * 12 + 4 + 48;
        self.nodes[id as usize].branches = Some(Box::new(Branches {
            rewards: rewards.into_boxed_slice(),
            starts: starts.into_boxed_slice(),
            outcomes: outcomes.into_boxed_slice(),
        }));
        self.expanded += 1;
        if self.nodes[id as usize].origin.is_some() {
            // An expanded node keeps its belief: its children come from it.
            let nnz = self.nodes[id as usize].nnz as usize;
            self.droppable_bytes = self.droppable_bytes.saturating_sub(Self::local_bytes(nnz));
        }
    }

    /// The node of each of a node's posteriors, in action and observation
    /// order, and whether it was made here: found as
    /// [`Self::intern_prepared`] finds it, else made without its belief.
    fn place_posteriors(&mut self, id: NodeId, per_action: &[ActionOutcomes]) -> Vec<(NodeId, bool)> {
        let made_from = self.nodes.len() as NodeId;
        let mut made: Vec<&Prepared> = Vec::new();
        let mut placed = Vec::new();
        for (a, (_, posts)) in per_action.iter().enumerate() {
            for (o, _, prepared) in posts {
                if let Some(child) = self.find(prepared, made_from, &made) {
                    placed.push((child, false));
                    continue;
                }
                let origin = Origin {
                    parent: id,
                    action: a as u32,
                    observation: *o,
                };
                placed.push((self.make_node(prepared, Some(origin)), true));
                made.push(prepared);
            }
        }
        placed
    }

    /// Brings both cached bounds of a node up to date.
    pub fn refresh(&mut self, id: NodeId) {
        self.restore(id);
        if let Some(u) = self.upper_update(id) {
            self.apply_upper(id, u);
        }
        if let Some(l) = self.lower_update(id) {
            self.apply_lower(id, l);
        }
    }

    /// The node's upper bound over the points it has not seen, or `None`
    /// if it has seen them all. Reads only, so children can be brought up
    /// to date in parallel.
    fn upper_update(&self, id: NodeId) -> Option<UpperUpdate> {
        let node = &self.nodes[id as usize];
        // A dropped belief keeps its cached bound, which stays valid.
        let local = node.local.as_ref()?;
        Self::upper_from(
            &self.points,
            node.block,
            node.points_seen as usize,
            &local.positions,
            local.belief.probs(),
            node.corner_value,
            node.upper,
        )
    }

    /// [`Self::upper_update`] of a belief in `block` that has seen `seen`
    /// points and has the bound `upper`.
    fn upper_from(
        points: &PointStore,
        block: u32,
        seen: usize,
        positions: &[u32],
        probs: &[f64],
        corner_value: f64,
        upper: f64,
    ) -> Option<UpperUpdate> {
        let len = points.len(block);
        if seen == len {
            return None;
        }
        let upper = points.sawtooth(block, seen, positions, probs, corner_value, upper);
        Some(UpperUpdate {
            upper,
            seen: len as u32,
        })
    }

    fn apply_upper(&mut self, id: NodeId, update: UpperUpdate) {
        let node = &mut self.nodes[id as usize];
        node.upper = update.upper;
        node.points_seen = update.seen;
    }

    /// The node's best vector over those it has not seen, or `None` if it
    /// has seen them all. The mixed block's vectors count at every belief.
    fn lower_update(&self, id: NodeId) -> Option<LowerUpdate> {
        let node = &self.nodes[id as usize];
        let local = node.local.as_ref()?;
        Self::lower_from(
            &self.alphas,
            node.block,
            (node.own_seen, node.mixed_seen),
            (node.best, node.lower),
            &local.positions,
            local.belief.indices(),
            local.belief.probs(),
        )
    }

    /// [`Self::lower_update`] of a belief in `block` that has seen `seen`
    /// vectors of its block and of the mixed one, and has the best vector
    /// `best` with its value.
    fn lower_from(
        alphas: &AlphaStore,
        block: u32,
        seen: (u32, u32),
        best: (AlphaRef, f64),
        positions: &[u32],
        indices: &[u32],
        probs: &[f64],
    ) -> Option<LowerUpdate> {
        let mixed = alphas.layout().mixed();
        let own_seen = alphas.len(block) as u32;
        let mixed_seen = alphas.len(mixed) as u32;
        if seen.0 == own_seen && (block == mixed || seen.1 == mixed_seen) {
            return None;
        }
        let mut best = best;
        if let Some((k, v)) = alphas.best(block, seen.0 as usize, positions, probs)
            && v > best.1
        {
            best = (AlphaRef { block, index: k }, v);
        }
        if block != mixed
            && let Some((k, v)) = alphas.best(mixed, seen.1 as usize, indices, probs)
            && v > best.1
        {
            best = (AlphaRef { block: mixed, index: k }, v);
        }
        Some(LowerUpdate {
            best: best.0,
            lower: best.1,
            own_seen,
            mixed_seen,
        })
    }

    fn apply_lower(&mut self, id: NodeId, update: LowerUpdate) {
        let node = &mut self.nodes[id as usize];
        node.own_seen = update.own_seen;
        node.mixed_seen = update.mixed_seen;
        node.best = update.best;
        node.lower = update.lower;
    }

    /// Brings many nodes up to date: the upper bound of each, and the lower
    /// bound of those with `lower` set. The work is spread over rayon's
    /// threads when there is enough of it; each node's new value depends
    /// only on the stores and its own cache, and the results are applied
    /// in order, so the outcome is the same on any number of threads.
    fn refresh_many(&mut self, ids: &mut Vec<(NodeId, bool)>) {
        self.gather(ids);
        let updates = self.updates(ids);
        self.apply(ids, updates);
    }

    /// Sorts a batch, merges its repeats and restores the dropped beliefs
    /// in it, so that [`Self::updates`] can read it without writing.
    fn gather(&mut self, ids: &mut Vec<(NodeId, bool)>) {
        ids.sort_unstable();
        ids.dedup_by(|b, a| {
            if a.0 == b.0 {
                a.1 |= b.1;
                true
            } else {
                false
            }
        });
        for &(id, _) in ids.iter() {
            self.restore(id);
        }
    }

    /// The multiply-adds a refresh of the node would take.
    fn node_work(&self, id: NodeId, lower: bool) -> usize {
        let node = &self.nodes[id as usize];
        let points = self.points.len(node.block) - node.points_seen as usize;
        let alphas = if lower {
            self.alphas.len(node.block) - node.own_seen as usize
        } else {
            0
        };
        (points + alphas) * node.nnz as usize
    }

    /// The multiply-adds a refresh of the batch would take.
    fn work(&self, ids: &[(NodeId, bool)]) -> usize {
        ids.iter().map(|&(id, lower)| self.node_work(id, lower)).sum()
    }

    /// Takes from the front of the deferred refreshes about `budget`
    /// multiply-adds of them, to be computed beside a serial task of that
    /// size; the split depends on the data only, never on timing.
    fn share_of(&mut self, pending: &mut Vec<(NodeId, bool)>, budget: usize) -> Vec<(NodeId, bool)> {
        let (mut total, mut k) = (0, 0);
        while k < pending.len() && total < budget {
            total = total.saturating_add(self.node_work(pending[k].0, pending[k].1));
            k += 1;
        }
        let mut share: Vec<_> = pending.drain(..k).collect();
        self.gather(&mut share);
        share
    }

    /// The new bounds of a gathered batch, in its order, computed in
    /// parallel when there is enough work.
    fn updates(&self, ids: &[(NodeId, bool)]) -> Vec<Update> {
        let work = self.work(ids);
        let compute =
            |&(id, lower): &(NodeId, bool)| (self.upper_update(id), if lower { self.lower_update(id) } else { None });
        if work >= PARALLEL_WORK && rayon::current_num_threads() > 1 {
            ids.par_iter().with_min_len(4).map(compute).collect()
        } else {
            ids.iter().map(compute).collect()
        }
    }

    /// Applies [`Self::updates`] of a batch. Between the two the stores
    /// may have grown, not been renumbered: an update then stands for a
    /// refresh made before they grew, and the next refresh reads the rest.
    fn apply(&mut self, ids: &[(NodeId, bool)], updates: Vec<Update>) {
        for (&(id, _), update) in ids.iter().zip(updates) {
            self.apply_update(id, update);
        }
    }

    /// Applies one node's new bounds.
    fn apply_update(&mut self, id: NodeId, (upper, lower): Update) {
        if let Some(u) = upper {
            self.apply_upper(id, u);
        }
        if let Some(l) = lower {
            self.apply_lower(id, l);
        }
    }

    /// The lower bounds of a node's children under every action but `a`,
    /// appended to `pending`: a trial's step reads the lower bounds under
    /// its action only, and the backup on its way back reads the rest.
    pub fn defer_other_children(&self, id: NodeId, a: usize, pending: &mut Vec<(NodeId, bool)>) {
        if let Some(branches) = &self.nodes[id as usize].branches {
            for (b, (_, outcomes)) in branches.iter().enumerate() {
                if b != a {
                    pending.extend(outcomes.iter().map(|&(_, _, c)| (c, true)));
                }
            }
        }
    }

    /// Refreshes every child of an expanded node.
    fn refresh_children(&mut self, id: NodeId) {
        let mut ids = self.children(id, None, true);
        self.refresh_many(&mut ids);
    }

    /// Refreshes the upper bounds of every child (a trial's step needs the
    /// lower bounds under one action only, see [`Self::refresh_branch`]),
    /// and beside them a share of `pending` of about the same work: two
    /// batches too small to split each still fill a thread.
    pub fn refresh_children_upper(&mut self, id: NodeId, pending: &mut Vec<(NodeId, bool)>) {
        let mut ids = self.children(id, None, false);
        self.gather(&mut ids);
        let share = self.share_of(pending, self.work(&ids));
        let (updates, deferred) =
            schedule::join_if_work(!share.is_empty(), || self.updates(&ids), || self.updates(&share));
        self.apply(&share, deferred);
        self.apply(&ids, updates);
    }

    /// Refreshes the children under one action.
    pub fn refresh_branch(&mut self, id: NodeId, a: usize) {
        let mut ids = self.children(id, Some(a), true);
        self.refresh_many(&mut ids);
    }

    /// The children of a node, under one action or all, tagged with
    /// whether their lower bound is wanted.
    fn children(&self, id: NodeId, action: Option<usize>, lower: bool) -> Vec<(NodeId, bool)> {
        let Some(branches) = &self.nodes[id as usize].branches else {
            return Vec::new();
        };
        branches
            .iter()
            .enumerate()
            .filter(|(a, _)| action.is_none_or(|x| x == *a))
            .flat_map(|(_, (_, outcomes))| outcomes.iter().map(move |&(_, _, c)| (c, lower)))
            .collect()
    }

    /// `Q_U(b, a)` of every action from the children's cached upper bounds.
    pub fn upper_q_values(&self, id: NodeId) -> Vec<f64> {
        let Some(branches) = &self.nodes[id as usize].branches else {
            return Vec::new();
        };
        branches
            .iter()
            .map(|(reward, outcomes)| {
                reward
                    + self.discount
                        * outcomes
                            .iter()
                            .map(|&(_, p, c)| p * self.nodes[c as usize].upper)
                            .sum::<f64>()
            })
            .collect()
    }

    /// `Q_U(b, a)` and `Q_L(b, a)` of every action from the children's
    /// cached bounds (refresh them first).
    fn q_values(&self, id: NodeId) -> Vec<(f64, f64)> {
        let Some(branches) = &self.nodes[id as usize].branches else {
            return Vec::new();
        };
        branches
            .iter()
            .map(|(reward, outcomes)| {
                let (mut u, mut l) = (0.0, 0.0);
                for &(_, p, c) in outcomes {
                    let child = &self.nodes[c as usize];
                    u += p * child.upper;
                    l += p * child.lower;
                }
                (reward + self.discount * u, reward + self.discount * l)
            })
            .collect()
    }

    /// Backs up both bounds at an expanded node: a sawtooth point with the
    /// upper Bellman value where it lowers the bound, and a vector for the
    /// best lower action where it raises it. The vector and a refresh of
    /// `next`'s children (the node backed up next, whose backup reads them)
    /// with a share of `pending` are computed side by side, on other
    /// threads when there are some, and beside all of the backup's reads,
    /// the search for the points that the last backup's new point implies.
    /// The search's removals are applied first, then the point and the
    /// vector, so the outcome is that of one after the other. The search,
    /// the longest part of a backup, is shared: the thread of the reads
    /// takes the chunks of points left when its reads are done.
    ///
    /// A trial's backups end with [`Self::finish_backups`].
    pub fn backup(&mut self, id: NodeId, next: Option<NodeId>, pending: &mut Vec<(NodeId, bool)>) {
        // The last backup's point search reads only the point store, which
        // nothing changes before this backup's new point (see the module
        // doc).
        let due = self.due_search.take();
        let points = Arc::clone(&self.points);
        let search = due
            .as_ref()
            .map(|s| points.implied(s.block, Some(s.index), &s.point, s.gain));
        let take_part = || search.as_ref().map(ImpliedSearch::take_part);
        // The thread of the reads takes part in the search once they are done.
        let ((reads, mine), theirs) = schedule::join_if_work(
            search.is_some(),
            || (self.backup_reads(id, next, pending), take_part()),
            take_part,
        );
        drop(search);
        drop(points);
        if let (Some(s), Some(mine), Some(theirs)) = (due, mine, theirs) {
            self.kill_points(s.block, ImpliedSearch::merge(vec![mine, theirs]));
        }
        let Some(BackupReads { upper, point, vector }) = reads else {
            return;
        };
        let block = self.nodes[id as usize].block;
        if let Some(point) = point {
            self.add_point(id, upper, point);
        }
        if let Some((a, vector)) = vector {
            if Arc::make_mut(&mut self.alphas).push(block, a, &vector) {
                self.prune_block(block);
            }
        }
        self.refresh(id);
    }

    /// Finds and removes the points the last backup's new point implies;
    /// a trial's backups end with it, so that the stores are complete
    /// between trials.
    pub fn finish_backups(&mut self) {
        if let Some(s) = self.due_search.take() {
            let implied = self.points.implied(s.block, Some(s.index), &s.point, s.gain).run();
            self.kill_points(s.block, implied);
        }
    }

    /// What a backup reads before it changes the stores: the node's new
    /// upper value, its new point where that value lowers its bound (the
    /// belief sorted for the store, so that adding it later only copies),
    /// and its new vector with its action; `None` if the node has no
    /// posteriors. The refreshes the next backup reads (the children of
    /// `next`, whose backup reads them) with a share of `pending` are
    /// computed beside the vector and the point, on another thread when
    /// there is one, and applied.
    fn backup_reads(
        &mut self,
        id: NodeId,
        next: Option<NodeId>,
        pending: &mut Vec<(NodeId, bool)>,
    ) -> Option<BackupReads> {
        self.refresh(id);
        self.refresh_children(id);
        let q = self.q_values(id);
        if q.is_empty() {
            return None;
        }
        let upper = q.iter().map(|x| x.0).fold(f64::NEG_INFINITY, f64::max);
        let node = &self.nodes[id as usize];
        let wants_point = upper < node.upper - 1e-12 * (1.0 + upper.abs());
        let (a, lower) = q.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |best, (a, x)| if x.1 > best.1 { (a, x.1) } else { best },
        );
        let wants_vector = lower > node.lower + 1e-12 * (1.0 + lower.abs());
        let mut ahead = next.map_or_else(Vec::new, |next| self.children(next, None, true));
        // The vector takes a few entries per state of the block, the point
        // a sort of the belief.
        let serial = usize::from(wants_vector) * 4 * self.alphas.layout().width(node.block)
            + usize::from(wants_point) * 8 * node.nnz as usize;
        ahead.append(&mut self.share_of(pending, serial));
        self.gather(&mut ahead);
        let new_point = || {
            let local = self.nodes[id as usize].local.as_ref()?;
            Some(NewPoint::new(&local.positions, local.belief.probs()))
        };
        let ((vector, point), updates) = schedule::join_if_work(
            !ahead.is_empty(),
            || {
                (
                    wants_vector.then(|| self.backed_up_vector(id, a)).flatten(),
                    wants_point.then(new_point).flatten(),
                )
            },
            || self.updates(&ahead),
        );
        self.apply(&ahead, updates);
        Some(BackupReads {
            upper,
            point,
            vector: vector.map(|v| (a, v)),
        })
    }

    /// Removes points of a block found implied by a newer one.
    fn kill_points(&mut self, block: u32, implied: Vec<u32>) {
        let points = Arc::make_mut(&mut self.points);
        for j in implied {
            if let Some(owner) = points.kill(block, j) {
                let owner = &mut self.nodes[owner as usize];
                if owner.point == Some(j) {
                    owner.point = None;
                }
            }
        }
    }

    /// Adds the sawtooth point of value `value` at a node's belief, in
    /// place of its earlier point, compacts the block when enough are
    /// dead, and leaves the search for the points the new one implies to
    /// the next backup.
    fn add_point(&mut self, id: NodeId, value: f64, point: NewPoint) {
        let node = &self.nodes[id as usize];
        let block = node.block;
        let new_gain = (value - node.corner_value).min(0.0);
        // The node's earlier point is implied by the new one.
        let old = self.nodes[id as usize].point.take();
        self.kill_points(block, old.into_iter().collect());
        let node = &mut self.nodes[id as usize];
        let points = Arc::make_mut(&mut self.points);
        node.point = Some(points.push(block, id, &point, new_gain));
        node.upper = node.upper.min(value);
        if let Some(renumbering) = points.compact_if_due(block) {
            let owners = points.owners(block);
            for (i, &owner) in owners.iter().enumerate() {
                self.nodes[owner as usize].point = Some(i as u32);
            }
            for &id in &self.nodes_of_block[block as usize] {
                let node = &mut self.nodes[id as usize];
                if node.point.is_some_and(|p| owners.get(p as usize) != Some(&id)) {
                    node.point = None;
                }
                node.points_seen = renumbering.seen(node.points_seen);
            }
        }
        if let Some(index) = self.nodes[id as usize].point {
            self.due_search = Some(PointSearch {
                block,
                index,
                point,
                gain: new_gain,
            });
        }
    }

    /// The backup for action `a` at a node: over the states of the
    /// node's block, `R(s, a) + gamma sum_s' T(s, a, s') sum_o O(a, s', o)
    /// alpha_o(s')`, with `alpha_o` the best vector of the child under `o`;
    /// `None` if the node's belief is not stored.
    fn backed_up_vector(&self, id: NodeId, a: usize) -> Option<Vec<f64>> {
        let model = self.model;
        let mixed = self.alphas.layout().mixed();
        let node = &self.nodes[id as usize];
        let block = node.block;
        let local = node.local.as_ref()?;
        // An observation that cannot follow this belief may still follow
        // other states of the class; the best mixed vector here is valid
        // for it.
        let fallback = self
            .alphas
            .best(mixed, 0, local.belief.indices(), local.belief.probs())
            .map_or(AlphaRef { block: mixed, index: 0 }, |(k, _)| AlphaRef {
                block: mixed,
                index: k,
            });
        let mut chosen = vec![fallback; model.num_observations()];
        if let Some(branches) = &node.branches {
            for &(o, _, child) in branches.outcomes(a) {
                chosen[o as usize] = self.nodes[child as usize].best;
            }
        }
        let t = model.transition(a);
        let rewards = model.reward_column(a);
        let states = self.alphas.layout().states(block);
        let mut vector = Vec::with_capacity(states.len());
        for &s in &states {
            let (cols, vals) = t.row(s as usize);
            let mut future = 0.0;
            for (&s2, &p) in cols.iter().zip(vals) {
                let mut h = 0.0;
                let (obs, probs) = self.support.by_state(a, s2 as usize);
                for (&o, &q) in obs.iter().zip(probs) {
                    h += q * self.alphas.value(chosen[o as usize], s2 as usize);
                }
                future += p * h;
            }
            vector.push(rewards[s as usize] + self.discount * future);
        }
        Some(vector)
    }

    /// Drops the vectors of a block that are the best one at none of the
    /// expanded nodes that read it (after bringing them up to date), and
    /// renumbers what every node has seen.
    fn prune_block(&mut self, block: u32) {
        // The expanded nodes are the ones backed up (SARSOP's pruning by
        // the sampled beliefs, without its delta neighbourhoods). Every node
        // reads the mixed block; a class block only its own nodes.
        let mixed = self.alphas.layout().mixed();
        let candidates: Vec<NodeId> = if block == mixed {
            (0..self.nodes.len() as NodeId).collect()
        } else {
            self.nodes_of_block[block as usize].clone()
        };
        let mut ids: Vec<(NodeId, bool)> = candidates
            .iter()
            .filter(|&&id| self.nodes[id as usize].branches.is_some())
            .map(|&id| (id, true))
            .collect();
        self.refresh_many(&mut ids);
        let mut keep = vec![false; self.alphas.len(block)];
        for &(id, _) in &ids {
            let best = self.nodes[id as usize].best;
            if best.block == block {
                keep[best.index as usize] = true;
            }
        }
        let Some(renumbering) = Arc::make_mut(&mut self.alphas).retain(block, &keep) else {
            return;
        };
        for id in candidates {
            let node = &mut self.nodes[id as usize];
            if node.block == block {
                node.own_seen = renumbering.seen(node.own_seen);
            }
            if block == mixed {
                node.mixed_seen = renumbering.seen(node.mixed_seen);
            }
            if node.best.block == block && node.lower > f64::NEG_INFINITY {
                match renumbering.index(node.best.index) {
                    Some(k) => node.best.index = k,
                    None => {
                        // A leaf whose best vector went: it starts over.
                        node.lower = f64::NEG_INFINITY;
                        node.own_seen = 0;
                        node.mixed_seen = 0;
                    }
                }
            }
        }
    }

    /// The memory of the bound stores, vectors and points, in bytes.
    pub fn store_bytes(&self) -> usize {
        self.alphas.bytes() + self.points.bytes()
    }

    pub fn num_vectors(&self) -> usize {
        self.alphas.total()
    }

    pub fn num_points(&self) -> usize {
        self.points.live()
    }

    /// The lower bound as full vectors over all states, for the policy.
    pub fn alpha_set(&self) -> AlphaSet {
        self.alphas.full_set()
    }
}

#[cfg(test)]
mod tests;
