//! HSVI's two bound stores, kept per state class: the alpha vectors of the
//! lower bound and the sawtooth points of the upper bound (Smith, Simmons,
//! UAI 2004 and 2005), with their pruning.
//!
//! - **Layout** ([`Layout`]). Every belief after the first step lies in one
//!   class of [`StateClasses`] (the observed part of the state, as in
//!   MOMDPs: Ong, Png, Hsu, Lee, IJRR 2010), so each class has a block of
//!   vectors and of points over its own states only, indexed by position in
//!   the class. A last, "mixed" block spans all states: it holds the blind
//!   vectors and what is built at beliefs that straddle classes. A vector's
//!   value outside its class is the store's floor, below every plan's value,
//!   which keeps it a valid lower bound everywhere. Points of other classes
//!   cannot lower the sawtooth at a belief of class `c`, since their support
//!   is not inside the belief's, so a belief reads its own block only.
//! - **Growth only between prunes.** Both stores append; pruning removes
//!   entries and returns a [`Renumbering`], so that the tree can translate
//!   what each node has already seen.
//! - **Vector pruning** keeps the vectors the caller marks (the tree keeps
//!   those best at an expanded belief: SARSOP's pruning over sampled
//!   beliefs, Kurniawati, Hsu, Lee, RSS 2008, without its delta
//!   neighbourhoods), and the blind vectors always.
//! - **Point pruning** is HSVI2's: a new point removes the points it implies,
//!   checked against the newest point only, since a full pairwise pass would
//!   cost the square of the point count. Removed points stay as dead entries
//!   (gain zero) until enough of them make a compaction worth it.

use pomdp_core::{Belief, Pomdp};

use std::sync::atomic::{AtomicUsize, Ordering};

use super::kernels::{PointSlices, best_vector, sawtooth, with_scattered};
use super::schedule;
use super::tree::NodeId;
use crate::alpha::AlphaSet;
use crate::structure::StateClasses;

/// A block is pruned once it holds this many more vectors than it kept at
/// its last prune, and at least twice as many; points are compacted once
/// this many are dead and they are a quarter of the block.
const PRUNE_GROWTH: usize = 64;

/// Where each belief's vectors and points live: the block of its class, or
/// the mixed block.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    classes: StateClasses,
}

impl Layout {
    pub fn new(classes: StateClasses) -> Self {
        Self { classes }
    }

    pub fn num_classes(&self) -> usize {
        self.classes.num_classes()
    }

    /// The block that spans every state.
    pub fn mixed(&self) -> u32 {
        self.classes.num_classes() as u32
    }

    fn num_blocks(&self) -> usize {
        self.classes.num_classes() + 1
    }

    /// Number of states a block covers.
    pub fn width(&self, block: u32) -> usize {
        if block == self.mixed() {
            self.classes.num_states()
        } else {
            self.classes.members(block as usize).len()
        }
    }

    /// The block of a belief and the positions of its support there.
    pub fn place(&self, belief: &Belief) -> (u32, Vec<u32>) {
        match self.classes.class_of_belief(belief) {
            Some(c) => (
                c as u32,
                belief
                    .indices()
                    .iter()
                    .map(|&s| self.classes.local(s as usize) as u32)
                    .collect(),
            ),
            None => (self.mixed(), belief.indices().to_vec()),
        }
    }

    /// The states of a block, increasing.
    pub fn states(&self, block: u32) -> Vec<u32> {
        if block == self.mixed() {
            (0..self.classes.num_states() as u32).collect()
        } else {
            self.classes.members(block as usize).to_vec()
        }
    }

    /// The position of state `s` in a block, if the block covers it.
    #[inline]
    fn position(&self, block: u32, s: usize) -> Option<usize> {
        if block == self.mixed() {
            Some(s)
        } else if self.classes.class_of(s) == block as usize {
            Some(self.classes.local(s))
        } else {
            None
        }
    }
}

/// What a prune did to a block's indices.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Renumbering {
    /// The new index of each old one, `u32::MAX` for a removed one.
    index: Vec<u32>,
    /// How many kept entries precede each old index, and the kept total.
    before: Vec<u32>,
}

impl Renumbering {
    fn new(kept: impl ExactSizeIterator<Item = bool>) -> Self {
        let mut index = Vec::with_capacity(kept.len());
        let mut before = Vec::with_capacity(kept.len() + 1);
        let mut count = 0u32;
        for keep in kept {
            before.push(count);
            index.push(if keep { count } else { u32::MAX });
            count += u32::from(keep);
        }
        before.push(count);
        Self { index, before }
    }

    /// The new index of entry `old`, or `None` if it went.
    pub fn index(&self, old: u32) -> Option<u32> {
        Some(self.index[old as usize]).filter(|&i| i != u32::MAX)
    }

    /// What a node that had seen the first `seen` old entries has seen now.
    pub fn seen(&self, seen: u32) -> u32 {
        self.before[seen as usize]
    }

    fn kept(&self) -> usize {
        self.before.last().map_or(0, |&k| k as usize)
    }
}

/// A reference to a vector: its block and its index there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct AlphaRef {
    pub block: u32,
    pub index: u32,
}

/// The vectors of one block, contiguous, indexed by position in the block.
#[derive(Debug, Clone)]
struct AlphaBlock {
    set: AlphaSet,
    /// The first vectors (the blind ones) are never pruned.
    permanent: usize,
    /// Length after the last prune, to decide when to prune again.
    kept_at_prune: usize,
}

/// The lower bound: alpha vectors per block.
#[derive(Debug, Clone)]
pub(super) struct AlphaStore {
    layout: Layout,
    blocks: Vec<AlphaBlock>,
    /// A value below every plan's value in every state.
    floor: f64,
}

impl AlphaStore {
    /// The blind vectors `blind` (over all states) in the mixed block.
    pub fn new(model: &Pomdp, layout: Layout, blind: &AlphaSet) -> Self {
        let min_reward = (0..model.num_actions())
            .flat_map(|a| model.reward_column(a).iter().copied())
            .fold(f64::INFINITY, f64::min);
        let floor = min_reward.min(0.0) / (1.0 - model.discount()) - 1.0;
        let mut blocks: Vec<AlphaBlock> = (0..layout.num_blocks() as u32)
            .map(|b| AlphaBlock {
                set: AlphaSet::new(layout.width(b)),
                permanent: 0,
                kept_at_prune: 0,
            })
            .collect();
        let mixed = &mut blocks[layout.mixed() as usize];
        mixed.set.extend(blind);
        mixed.permanent = blind.len();
        Self { layout, blocks, floor }
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Number of vectors in a block.
    pub fn len(&self, block: u32) -> usize {
        self.blocks[block as usize].set.len()
    }

    /// The memory the vectors take, in bytes.
    pub fn bytes(&self) -> usize {
        self.blocks
            .iter()
            .map(|b| b.set.len() * (b.set.num_states() * 8 + 8))
            .sum()
    }

    pub fn total(&self) -> usize {
        self.blocks.iter().map(|b| b.set.len()).sum()
    }

    /// The best vector of a block from index `from` on at a belief with the
    /// given positions in the block, and its value.
    pub fn best(&self, block: u32, from: usize, positions: &[u32], probs: &[f64]) -> Option<(u32, f64)> {
        best_vector(&self.blocks[block as usize].set, from, positions, probs)
    }

    /// The value of vector `r` in state `s`.
    #[inline]
    pub fn value(&self, r: AlphaRef, s: usize) -> f64 {
        self.layout.position(r.block, s).map_or(self.floor, |p| {
            self.blocks[r.block as usize].set.dense_vector(r.index as usize)[p]
        })
    }

    /// Appends a vector over the block's states; true when the block is due
    /// for a prune.
    pub fn push(&mut self, block: u32, action: usize, vector: &[f64]) -> bool {
        let b = &mut self.blocks[block as usize];
        b.set.push(action, vector);
        b.set.len() >= (2 * b.kept_at_prune).max(b.kept_at_prune + PRUNE_GROWTH)
    }

    /// Keeps the vectors of a block with `keep[k]` set and the permanent
    /// ones, in order; `None` if nothing went.
    pub fn retain(&mut self, block: u32, keep: &[bool]) -> Option<Renumbering> {
        let b = &mut self.blocks[block as usize];
        let renumbering = Renumbering::new((0..b.set.len()).map(|k| k < b.permanent || keep[k]));
        b.set.retain_indices(|k| renumbering.index(k as u32).is_some());
        b.kept_at_prune = renumbering.kept();
        (renumbering.kept() < renumbering.index.len()).then_some(renumbering)
    }

    /// The lower bound for the policy: each class's vectors restricted to
    /// the class (the floor elsewhere, as [`AlphaStore::value`] reads
    /// them), the mixed block's over every state. A model of one class
    /// gets full vectors.
    pub fn full_set(&self) -> AlphaSet {
        let n = self.layout.classes.num_states();
        let mixed = self.layout.mixed() as usize;
        let classes = self.layout.num_classes();
        let mut set = if classes > 1 {
            AlphaSet::with_floor(n, self.floor)
        } else {
            AlphaSet::new(n)
        };
        let mut full = vec![self.floor; n];
        for (c, block) in self.blocks.iter().enumerate() {
            if c == mixed {
                for k in 0..block.set.len() {
                    set.push(block.set.action(k), block.set.dense_vector(k));
                }
                continue;
            }
            let members = self.layout.classes.members(c);
            // A class's members are increasing states, and its vectors
            // list one finite entry per member in that order, so a
            // restricted set takes them as they are.
            let support = if classes > 1 && !block.set.is_empty() {
                set.add_support(members).ok()
            } else {
                None
            };
            for k in 0..block.set.len() {
                let (a, v) = (block.set.action(k), block.set.dense_vector(k));
                if support.is_some_and(|i| set.push_restricted(a, i, v).is_ok()) {
                    continue;
                }
                full.fill(self.floor);
                for (&s, &x) in members.iter().zip(v) {
                    full[s as usize] = x;
                }
                set.push(a, &full);
            }
        }
        set
    }
}

/// The sawtooth points of one block, with supports in block positions.
#[derive(Debug, Clone)]
struct PointBlock {
    width: usize,
    /// Point `i`'s support is `positions[offsets[i]..offsets[i + 1]]`.
    offsets: Vec<u32>,
    /// Most likely state first: those give the smallest ratios, so the scan
    /// of a point that cannot lower a bound ends early.
    positions: Vec<u32>,
    /// `1 / b_i(s)` over the support.
    inverse: Vec<f64>,
    /// `v_i - c . b_i`, negative: how far the point lies below the corners.
    gains: Vec<f64>,
    /// The node each point was made at.
    owners: Vec<NodeId>,
    /// Points implied by a newer one; their gain is zero, so they no longer
    /// matter, until compaction removes them.
    dead: usize,
}

impl PointBlock {
    fn slices(&self) -> PointSlices<'_> {
        PointSlices {
            offsets: &self.offsets,
            positions: &self.positions,
            inverse: &self.inverse,
            gains: &self.gains,
        }
    }
}

/// Points of a block, live or dead, from which the search for the points a
/// new one implies is spread over rayon's threads.
const PARALLEL_IMPLIED: usize = 256;

/// A sawtooth point at a belief, ready to be added to a block: its support
/// in the block's positions, most likely state first, and `1 / b(s)` there.
/// It is made apart from the store, so that it can be made beside other
/// work.
#[derive(Debug, Clone)]
pub(super) struct NewPoint {
    positions: Vec<u32>,
    inverse: Vec<f64>,
}

impl NewPoint {
    /// The point at the belief given by its positions and probabilities.
    pub fn new(positions: &[u32], probs: &[f64]) -> Self {
        // The order only speeds the scans up (see the block's positions):
        // every scan takes the minimum over the whole support or stops at
        // a bound, which does not depend on the order.
        let mut entries: Vec<(u32, f64)> = positions.iter().copied().zip(probs.iter().copied()).collect();
        entries.sort_by(|x, y| y.1.total_cmp(&x.1));
        Self {
            positions: entries.iter().map(|e| e.0).collect(),
            inverse: entries.iter().map(|e| 1.0 / e.1).collect(),
        }
    }
}

/// Points of a block a thread tests at a time in an [`ImpliedSearch`].
const IMPLIED_CHUNK: usize = 32;

/// A search for the points of a block that a new point implies (see
/// [`PointStore::implied`]), split into chunks of [`IMPLIED_CHUNK`] points
/// that the threads taking part take in turn from one counter.
pub(super) struct ImpliedSearch<'a> {
    points: PointSlices<'a>,
    /// `1 / b(s)` of the new point's belief at its positions, zero elsewhere.
    inverse: Vec<f64>,
    new_len: usize,
    except: Option<u32>,
    new_gain: f64,
    chunks: usize,
    next: AtomicUsize,
}

impl ImpliedSearch<'_> {
    /// The implied points, in increasing order; spread over rayon's
    /// threads from [`PARALLEL_IMPLIED`] points.
    pub fn run(&self) -> Vec<u32> {
        if self.points.len() >= PARALLEL_IMPLIED && rayon::current_num_threads() > 1 {
            Self::merge(schedule::on_each_thread(self.chunks, || self.take_part()))
        } else {
            self.take_part()
        }
    }

    /// Tests the chunks no thread has taken yet, one at a time, and returns
    /// the implied points among them, in increasing order.
    pub fn take_part(&self) -> Vec<u32> {
        let mut found = Vec::new();
        loop {
            let chunk = self.next.fetch_add(1, Ordering::Relaxed);
            if chunk >= self.chunks {
                return found;
            }
            let end = ((chunk + 1) * IMPLIED_CHUNK).min(self.points.len());
            found.extend(
                (chunk * IMPLIED_CHUNK..end)
                    .filter(|&j| self.is_implied(j))
                    .map(|j| j as u32),
            );
        }
    }

    /// The points the parts found, in increasing order.
    pub fn merge(parts: Vec<Vec<u32>>) -> Vec<u32> {
        let mut all: Vec<u32> = parts.into_iter().flatten().collect();
        all.sort_unstable();
        all
    }

    fn is_implied(&self, j: usize) -> bool {
        if self.except == Some(j as u32) {
            return false;
        }
        let gain_j = self.points.gains[j];
        let (support, inverse) = self.points.point(j);
        if gain_j >= 0.0 || support.len() < self.new_len {
            return false;
        }
        let (mut found, mut ratio) = (0, f64::INFINITY);
        for (&p, &inv) in support.iter().zip(inverse) {
            let d = self.inverse[p as usize];
            if d > 0.0 {
                found += 1;
                ratio = ratio.min(d / inv);
                // The ratio only falls, so once the new point implies
                // less than `v_j` it never will.
                if self.new_gain * ratio > gain_j {
                    return false;
                }
            }
        }
        found == self.new_len && self.new_gain * ratio <= gain_j
    }
}

/// The upper bound's points per block; the corners (the FIB values) are
/// the caller's, passed as each belief's corner value `c . b`.
#[derive(Debug, Clone)]
pub(super) struct PointStore {
    blocks: Vec<PointBlock>,
}

impl PointStore {
    /// The memory the points take, in bytes, by their buffers' capacity.
    pub fn bytes(&self) -> usize {
        self.blocks
            .iter()
            .map(|b| {
                b.offsets.capacity() * 4
                    + b.positions.capacity() * 4
                    + b.inverse.capacity() * 8
                    + b.gains.capacity() * 8
                    + b.owners.capacity() * 4
            })
            .sum()
    }

    pub fn new(layout: &Layout) -> Self {
        let blocks = (0..layout.num_blocks() as u32)
            .map(|b| PointBlock {
                width: layout.width(b),
                offsets: vec![0],
                positions: Vec::new(),
                inverse: Vec::new(),
                gains: Vec::new(),
                owners: Vec::new(),
                dead: 0,
            })
            .collect();
        Self { blocks }
    }

    /// Number of points in a block, dead ones included: the count a
    /// node's "seen" refers to.
    pub fn len(&self, block: u32) -> usize {
        self.blocks[block as usize].gains.len()
    }

    /// Number of points that still count, over all blocks.
    pub fn live(&self) -> usize {
        self.blocks.iter().map(|b| b.gains.len() - b.dead).sum()
    }

    /// The sawtooth bound at a belief of the block, given by its positions
    /// and probabilities and its corner value, over the points from `from`
    /// on, starting from the bound `upper` it already has.
    pub fn sawtooth(
        &self,
        block: u32,
        from: usize,
        positions: &[u32],
        probs: &[f64],
        corner_value: f64,
        upper: f64,
    ) -> f64 {
        let b = &self.blocks[block as usize];
        with_scattered(b.width, positions, probs.iter().copied(), |dense| {
            sawtooth(&b.slices(), from, dense, positions.len(), corner_value, upper)
        })
    }

    /// The search for the live points of a block that a new point,
    /// `new_gain` below the corners, implies:
    /// point `j` goes when `c . b_j + new_gain min_s b_j(s) / b(s) <= v_j`.
    /// Then the new point's sawtooth term is at most `j`'s at every
    /// belief, so removing `j` changes the bound nowhere. Run it whole with
    /// [`ImpliedSearch::run`], or share it between threads that each call
    /// [`ImpliedSearch::take_part`]: a thread that is free joins a search
    /// another has started, and the points found are the same whoever
    /// tests which.
    ///
    /// `except` is a point not to test: the new point itself, when it is
    /// in the block already.
    pub fn implied(&self, block: u32, except: Option<u32>, point: &NewPoint, new_gain: f64) -> ImpliedSearch<'_> {
        let b = &self.blocks[block as usize];
        // A point with a gain of zero or more implies nothing.
        let len = if new_gain < 0.0 { b.gains.len() } else { 0 };
        let mut inverse = vec![0.0; if len > 0 { b.width } else { 0 }];
        if len > 0 {
            for (&p, &inv) in point.positions.iter().zip(&point.inverse) {
                inverse[p as usize] = inv;
            }
        }
        ImpliedSearch {
            points: b.slices(),
            inverse,
            new_len: point.positions.len(),
            except,
            new_gain,
            chunks: len.div_ceil(IMPLIED_CHUNK),
            next: AtomicUsize::new(0),
        }
    }

    /// Marks point `j` of a block dead; its owner, if it was live.
    pub fn kill(&mut self, block: u32, j: u32) -> Option<NodeId> {
        let b = &mut self.blocks[block as usize];
        if b.gains[j as usize] < 0.0 {
            b.gains[j as usize] = 0.0;
            b.dead += 1;
            Some(b.owners[j as usize])
        } else {
            None
        }
    }

    /// Appends a point of node `owner`, `gain` below the corners; its index.
    pub fn push(&mut self, block: u32, owner: NodeId, point: &NewPoint, gain: f64) -> u32 {
        let b = &mut self.blocks[block as usize];
        let index = b.gains.len() as u32;
        reserve_a_quarter(&mut b.positions, point.positions.len());
        reserve_a_quarter(&mut b.inverse, point.inverse.len());
        b.positions.extend_from_slice(&point.positions);
        b.inverse.extend_from_slice(&point.inverse);
        b.offsets.push(b.positions.len() as u32);
        b.gains.push(gain);
        b.owners.push(owner);
        index
    }

    /// Removes a block's dead points once they are many and at least a
    /// quarter of the block (they hold memory, not time: a scan skips them); how the indices moved, if it did.
    pub fn compact_if_due(&mut self, block: u32) -> Option<Renumbering> {
        let b = &mut self.blocks[block as usize];
        if !(b.dead > PRUNE_GROWTH && b.dead * 4 > b.gains.len()) {
            return None;
        }
        let renumbering = Renumbering::new(b.gains.iter().map(|&g| g != 0.0));
        let mut write = 0usize;
        let mut offsets = vec![0u32];
        for i in 0..b.gains.len() {
            let Some(k) = renumbering.index(i as u32) else {
                continue;
            };
            let (start, end) = (b.offsets[i] as usize, b.offsets[i + 1] as usize);
            b.positions.copy_within(start..end, write);
            b.inverse.copy_within(start..end, write);
            write += end - start;
            offsets.push(write as u32);
            b.gains[k as usize] = b.gains[i];
            b.owners[k as usize] = b.owners[i];
        }
        let kept = renumbering.kept();
        b.positions.truncate(write);
        b.inverse.truncate(write);
        b.offsets = offsets;
        b.gains.truncate(kept);
        b.owners.truncate(kept);
        b.dead = 0;
        Some(renumbering)
    }

    /// The owner of each point of a block, in order.
    pub fn owners(&self, block: u32) -> &[NodeId] {
        &self.blocks[block as usize].owners
    }

    /// Point `j`'s gain below the corners, zero once it is dead.
    #[cfg(test)]
    pub fn gain(&self, block: u32, j: u32) -> f64 {
        self.blocks[block as usize].gains[j as usize]
    }
}

/// Room for `extra` more entries, growing by a quarter at a time: the
/// point buffers are the bulk of the stores, and doubling would leave up
/// to half of them unused.
fn reserve_a_quarter<T>(v: &mut Vec<T>, extra: usize) {
    if v.len() + extra > v.capacity() {
        v.reserve_exact(extra.max(v.capacity() / 4));
    }
}

#[cfg(test)]
mod tests;
