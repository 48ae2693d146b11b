//! The tree against brute force: cached bounds against a recomputation
//! from scratch, vector pruning against the best vector at every expanded
//! belief, and the backup against the Bellman update of the children.

use pomdp_classic::random::RandomParams;

use super::super::ROOT;
use super::*;
use crate::{Budget, Check, Horizon, Hsvi, HsviParams, Solver, StepOutcome};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

/// Small models: flat random ones (one class) and RockSample[3,2], whose
/// rover cell is observed (nine cell classes, the terminal state, and the
/// mixed block for b0).
fn models() -> Vec<(String, Pomdp)> {
    let mut models: Vec<(String, Pomdp)> = (0..3)
        .map(|seed| {
            let params = RandomParams {
                states: 6,
                actions: 3,
                observations: 3,
                successors: 3,
                observations_per_state: 2,
                discount: 0.9,
                seed,
            };
            (format!("random seed {seed}"), params.build().unwrap())
        })
        .collect();
    let rocksample = pomdp_classic::rocksample::RockSampleParams::new(3, 2).build().unwrap();
    models.push(("RockSample[3,2]".into(), rocksample));
    models
}

/// A solver that keeps going past the usual target, so that its stores
/// grow, prune and compact.
fn solver(model: &Pomdp) -> Hsvi<'_> {
    let params = HsviParams {
        precision: 1e-9,
        max_depth: 40,
        ..HsviParams::default()
    };
    let mut s = Hsvi::new(model, params.check().unwrap(), Horizon::Infinite).unwrap();
    s.init(&Budget::unlimited()).unwrap();
    s
}

/// [`solver`] after `trials` steps.
fn solved(model: &Pomdp, trials: usize) -> Hsvi<'_> {
    let mut s = solver(model);
    for _ in 0..trials {
        s.step(&Budget::unlimited()).unwrap();
    }
    s
}

/// `max_k b . alpha_k` over the policy's full vectors, which is the lower
/// bound read without the per-class layout.
/// A node's belief, which a refreshed or expanded node has.
fn belief_of(node: &Node) -> &Belief {
    &node
        .local
        .as_ref()
        .expect("a refreshed or expanded node holds its belief")
        .belief
}

fn brute_lower(tree: &SearchTree, belief: &Belief) -> f64 {
    tree.alpha_set().value(belief)
}

/// The node's bounds from an empty cache, as a new node would get them.
fn from_scratch(tree: &mut SearchTree, id: NodeId) -> (f64, f64) {
    let mut fresh = tree.nodes[id as usize].clone();
    fresh.upper = fresh.corner_value;
    fresh.points_seen = 0;
    fresh.lower = f64::NEG_INFINITY;
    fresh.own_seen = 0;
    fresh.mixed_seen = 0;
    let cached = std::mem::replace(&mut tree.nodes[id as usize], fresh);
    tree.refresh(id);
    let fresh = std::mem::replace(&mut tree.nodes[id as usize], cached);
    (fresh.lower, fresh.upper)
}

#[test]
fn incremental_refreshes_equal_a_recomputation_from_scratch() {
    let (mut compactions, mut prunes) = (0, 0);
    for (name, model) in models() {
        let mut solver = solver(&model);
        let (mut points, mut vectors) = (0, 0);
        for step in 0..150 {
            let outcome = solver.step(&Budget::unlimited()).unwrap();
            let tree = &mut solver.tree;
            let stored: usize = (0..tree.nodes_of_block.len() as u32).map(|b| tree.points.len(b)).sum();
            compactions += usize::from(stored < points);
            prunes += usize::from(tree.num_vectors() < vectors);
            (points, vectors) = (stored, tree.num_vectors());
            if step % 10 != 9 && outcome == StepOutcome::Continue {
                continue;
            }
            for id in 0..tree.nodes.len() as NodeId {
                tree.refresh(id);
                let node = &tree.nodes[id as usize];
                let (lower, upper) = (node.lower, node.upper);
                let belief = belief_of(node).clone();
                let (scratch_lower, scratch_upper) = from_scratch(tree, id);
                assert!(
                    close(upper, scratch_upper),
                    "{name}, node {id}: upper {upper} against {scratch_upper}"
                );
                assert!(
                    close(lower, scratch_lower),
                    "{name}, node {id}: lower {lower} against {scratch_lower}"
                );
                let brute = brute_lower(tree, &belief);
                assert!(close(lower, brute), "{name}, node {id}: lower {lower} against {brute}");
                // Both are valid bounds, so they are ordered at every belief.
                assert!(
                    lower <= upper + 1e-9 * (1.0 + upper.abs()),
                    "{name}, node {id}: [{lower}, {upper}]"
                );
            }
            if outcome == StepOutcome::Converged {
                break;
            }
        }
    }
    // The comparison has to cover caches across prunes and compactions.
    assert!(
        compactions > 0 && prunes > 0,
        "{compactions} compactions, {prunes} prunes"
    );
}

#[test]
fn pruning_keeps_the_best_vector_of_every_expanded_belief() {
    let mut removed = 0;
    for (name, model) in models() {
        let mut solver = solver(&model);
        let mixed = solver.tree.alphas.layout().mixed();
        let blind: Vec<Vec<f64>> = (0..solver.tree.alphas.len(mixed) as u32)
            .map(|k| {
                (0..model.num_states())
                    .map(|s| solver.tree.alphas.value(AlphaRef { block: mixed, index: k }, s))
                    .collect()
            })
            .collect();
        for _ in 0..60 {
            if solver.step(&Budget::unlimited()).unwrap() == StepOutcome::Converged {
                break;
            }
        }
        let tree = &mut solver.tree;
        let expanded: Vec<NodeId> = (0..tree.nodes.len() as NodeId)
            .filter(|&id| tree.is_expanded(id))
            .collect();
        for block in 0..tree.nodes_of_block.len() as u32 {
            let before: Vec<f64> = expanded
                .iter()
                .map(|&id| brute_lower(tree, belief_of(&tree.nodes[id as usize])))
                .collect();
            let count = tree.num_vectors();
            tree.prune_block(block);
            removed += count - tree.num_vectors();
            // The blind vectors stay first in the mixed block.
            for (k, v) in blind.iter().enumerate() {
                let r = AlphaRef {
                    block: mixed,
                    index: k as u32,
                };
                assert!(
                    (0..v.len()).all(|s| tree.alphas.value(r, s) == v[s]),
                    "{name}: blind vector {k}"
                );
            }
            for (&id, &best) in expanded.iter().zip(&before) {
                let node = &tree.nodes[id as usize];
                let after = brute_lower(tree, belief_of(node));
                assert!(
                    close(after, best),
                    "{name}, block {block}, node {id}: {after} after, {best} before"
                );
                // The node's cached best vector survived and is renumbered.
                let r = node.best;
                let cached: f64 = belief_of(node).iter().map(|(s, p)| p * tree.alphas.value(r, s)).sum();
                assert!(
                    close(cached, node.lower),
                    "{name}, node {id}: {cached} against {}",
                    node.lower
                );
            }
        }
    }
    assert!(removed > 0, "pruning removed nothing, so it was not tested");
}

#[test]
fn a_backup_is_the_bellman_update_of_the_children_bounds() {
    for (name, model) in models() {
        let mut solver = solved(&model, 20);
        let tree = &mut solver.tree;
        let expanded: Vec<NodeId> = (0..tree.nodes.len() as NodeId)
            .filter(|&id| tree.is_expanded(id))
            .collect();
        let mut updater = BeliefUpdater::new(&model);
        for id in expanded {
            tree.refresh(id);
            tree.refresh_children(id);
            // Q(b, a) = b . R(., a) + gamma sum_o P(o | b, a) V(tau(b, a, o)),
            // with the posteriors computed anew and the children's bounds
            // read from the tree.
            let belief = belief_of(&tree.nodes[id as usize]).clone();
            let (mut q_lower, mut q_upper) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
            for a in 0..model.num_actions() {
                let (mut lower, mut upper) = (0.0, 0.0);
                for post in updater.update_all(&belief, a).into_iter().flatten() {
                    let child = tree.intern(post.belief, None);
                    let child = &tree.nodes[child as usize];
                    lower += post.probability * child.lower;
                    upper += post.probability * child.upper;
                }
                let reward = belief.dot(model.reward_column(a));
                q_lower = q_lower.max(reward + model.discount() * lower);
                q_upper = q_upper.max(reward + model.discount() * upper);
            }
            let (old_lower, old_upper) = (tree.lower(id), tree.upper(id));
            tree.backup(id, None, &mut Vec::new());
            let (lower, upper) = (tree.lower(id), tree.upper(id));
            let (want_lower, want_upper) = (old_lower.max(q_lower), old_upper.min(q_upper));
            assert!(
                close(lower, want_lower),
                "{name}, node {id}: lower {lower} against {want_lower}"
            );
            assert!(
                close(upper, want_upper),
                "{name}, node {id}: upper {upper} against {want_upper}"
            );
        }
    }
}

/// Dropping stored beliefs changes nothing but memory: solvers whose tree
/// is held to a third of what its beliefs take elsewhere, or to little
/// more than its nodes' bounds and links, drop them several times, the
/// second the expanded nodes' too, and end with the same bounds, bit for
/// bit, and the same stores as one that keeps every belief.
#[test]
fn dropped_beliefs_come_back_bit_for_bit() {
    let model = pomdp_classic::rocksample::RockSampleParams::new(5, 5).build().unwrap();
    let run = |tree_memory_mib: usize| {
        let params = HsviParams {
            tree_memory_mib,
            ..HsviParams::default()
        };
        let mut s = Hsvi::new(&model, params.check().unwrap(), Horizon::Infinite).unwrap();
        s.init(&Budget::unlimited()).unwrap();
        for _ in 0..400 {
            if s.step(&Budget::unlimited()).unwrap() == StepOutcome::Converged {
                break;
            }
        }
        s
    };
    let kept = run(4096);
    assert_eq!(kept.tree.evictions(), 0);
    let grown = kept.tree.node_bytes();
    let (droppable, stored) = (kept.tree.droppable_bytes(), kept.tree.stored_bytes());
    let links = grown - stored;
    let mib = |bytes: usize| bytes.div_ceil(1 << 20);
    for (cap, deep) in [
        (mib(grown - droppable + droppable / 3), false),
        (mib(links + (stored - droppable) / 2), true),
    ] {
        assert!(
            cap << 20 < grown,
            "the tree grew to {grown} bytes only, {stored} of beliefs"
        );
        let held = run(cap);
        assert!(
            held.tree.evictions() >= 2,
            "cap {cap} MiB: {} evictions",
            held.tree.evictions()
        );
        assert!(held.tree.node_bytes() < grown, "{} bytes", held.tree.node_bytes());
        assert_eq!(held.tree.deep_evictions() > 0, deep, "cap {cap} MiB");
        assert_eq!(held.trials, kept.trials);
        let (a, b) = (&held, &kept);
        assert_eq!(
            a.tree.lower(ROOT).to_bits(),
            b.tree.lower(ROOT).to_bits(),
            "cap {cap} MiB"
        );
        assert_eq!(
            a.tree.upper(ROOT).to_bits(),
            b.tree.upper(ROOT).to_bits(),
            "cap {cap} MiB"
        );
        assert_eq!(a.tree.num_vectors(), b.tree.num_vectors());
        assert_eq!(a.tree.num_points(), b.tree.num_points());
        assert_eq!(a.tree.node_counts(), b.tree.node_counts());
        assert_eq!(held.tree.alpha_set(), kept.tree.alpha_set());
    }
}

/// An expansion refreshes the children it creates as it computes their
/// beliefs: each new child has seen every point and vector of its blocks,
/// and holds the bounds that a refresh from an empty cache gives, bit for
/// bit.
#[test]
fn an_expansion_gives_its_new_children_their_first_refresh() {
    let mut checked = 0;
    for (name, model) in models() {
        let mut solver = solved(&model, 30);
        let tree = &mut solver.tree;
        let leaves: Vec<NodeId> = (0..tree.nodes.len() as NodeId)
            .filter(|&id| !tree.is_expanded(id) && tree.nodes[id as usize].local.is_some())
            .take(20)
            .collect();
        for id in leaves {
            let before = tree.nodes.len() as NodeId;
            tree.expand(id, &mut Vec::new());
            for child in before..tree.nodes.len() as NodeId {
                let node = &tree.nodes[child as usize];
                let (lower, upper) = (node.lower, node.upper);
                assert_eq!(
                    node.points_seen as usize,
                    tree.points.len(node.block),
                    "{name}, node {child}: points seen"
                );
                assert_eq!(
                    node.own_seen as usize,
                    tree.alphas.len(node.block),
                    "{name}, node {child}: vectors seen"
                );
                let (scratch_lower, scratch_upper) = from_scratch(tree, child);
                assert_eq!(
                    upper.to_bits(),
                    scratch_upper.to_bits(),
                    "{name}, node {child}: upper {upper} against {scratch_upper}"
                );
                assert_eq!(
                    lower.to_bits(),
                    scratch_lower.to_bits(),
                    "{name}, node {child}: lower {lower} against {scratch_lower}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 20, "{checked} new children checked");
}

/// The points a new point implies are removed a backup later (see the
/// module doc), and by the end of the trial: then no live point of a block
/// is implied by a newer live one.
#[test]
fn no_point_outlives_a_newer_point_that_implies_it() {
    let mut checked = 0;
    for (name, model) in models() {
        let solver = solved(&model, 30);
        let tree = &solver.tree;
        for block in 0..=tree.alphas.layout().mixed() {
            for (p, &owner) in tree.points.owners(block).iter().enumerate() {
                let p = p as u32;
                let gain = tree.points.gain(block, p);
                let Some(local) = tree.nodes[owner as usize].local.as_ref() else {
                    continue;
                };
                if gain >= 0.0 {
                    continue;
                }
                let implied = tree
                    .points
                    .implied(
                        block,
                        Some(p),
                        &NewPoint::new(&local.positions, local.belief.probs()),
                        gain,
                    )
                    .run();
                assert!(
                    implied.iter().all(|&j| j > p),
                    "{name}, block {block}: live point {p} implies older live points {implied:?}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 50, "{checked} points checked");
}

/// Beliefs equal within `SAME_BELIEF` share a node, also when one
/// expansion reaches the same new belief twice (its nodes are entered
/// before their beliefs are moved in): a copy of an action makes every new
/// posterior of the original come twice.
#[test]
fn no_two_nodes_hold_the_same_belief() {
    let mut with_copy = models();
    for (name, model) in models() {
        let mut parts = model.to_parts();
        parts.actions.push("copy-of-the-first-action".into());
        parts.transitions.push(parts.transitions[0].clone());
        parts.observation_probs.push(parts.observation_probs[0].clone());
        parts.rewards.push(parts.rewards[0].clone());
        with_copy.push((format!("{name} with an action copied"), Pomdp::new(parts).unwrap()));
    }
    let mut shared = 0;
    for (name, model) in with_copy {
        let copied = model.num_actions() - 1;
        let solver = solved(&model, 30);
        let tree = &solver.tree;
        let mut by_key: std::collections::HashMap<u64, Vec<NodeId>> = std::collections::HashMap::new();
        for (id, node) in tree.nodes.iter().enumerate() {
            if let Some(local) = node.local.as_ref() {
                by_key
                    .entry(SearchTree::key(&local.belief))
                    .or_default()
                    .push(id as NodeId);
            }
            if name.ends_with("copied") && tree.is_expanded(id as NodeId) {
                let first = tree.outcomes(id as NodeId, 0).unwrap();
                let copy = tree.outcomes(id as NodeId, copied).unwrap();
                assert_eq!(first, copy, "{name}, node {id}: the copy's children");
                shared += first.len();
            }
        }
        for ids in by_key.values() {
            for (i, &x) in ids.iter().enumerate() {
                for &y in &ids[i + 1..] {
                    let (bx, by) = (belief_of(&tree.nodes[x as usize]), belief_of(&tree.nodes[y as usize]));
                    assert!(
                        !SearchTree::same_belief(bx, by),
                        "{name}: nodes {x} and {y} hold one belief"
                    );
                }
            }
        }
    }
    assert!(shared >= 20, "{shared} children shared by an action and its copy");
}
