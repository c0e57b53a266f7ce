//! Lazy evaluation of the path checks (as in lazy PRM and lazy weighted A*): a node is generated
//! with every check but `path` (the IK along its swings and slides, most of the search's time),
//! and its move is run again with every check, `path` included, only when the node is popped for
//! expansion. Nodes whose move fails then are dropped and the search goes on with the others: it
//! expands, and emits, only verified nodes.
//!
//! Duplicates are settled as the eager search settles them: there, the first node generated for a
//! stance key that passes every check holds the key and later ones are dropped. Here the nodes of
//! a key are kept in generation order until one of them is popped; they are then verified in that
//! order, and the first that passes holds the key (the ones after it are dropped unverified, as
//! the eager search would never have kept them).

use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// The stance keys held by verified nodes, and the unverified nodes of every other key.
#[derive(Debug, Default)]
pub struct LazyKeys {
    verified: BTreeSet<String>,
    pending: BTreeMap<String, VecDeque<usize>>,
}

impl LazyKeys {
    /// Records that verified node holds `key` (the start node).
    pub fn hold(&mut self, key: &str) {
        self.verified.insert(key.to_owned());
        self.pending.remove(key);
    }

    /// Whether a node generated with `key` is kept (as the unverified node `id`): not when a
    /// verified node already holds the key.
    pub fn admit(&mut self, key: &str, id: usize) -> bool {
        if self.verified.contains(key) {
            return false;
        }
        self.pending
            .entry(key.to_owned())
            .or_default()
            .push_back(id);
        true
    }

    /// Whether a verified node holds `key`.
    #[cfg(test)]
    pub fn is_held(&self, key: &str) -> bool {
        self.verified.contains(key)
    }

    /// The next unverified node of `key` to verify (the oldest), unless the key is held.
    pub fn next_to_verify(&self, key: &str) -> Option<usize> {
        if self.verified.contains(key) {
            return None;
        }
        self.pending.get(key).and_then(|q| q.front().copied())
    }

    /// The outcome of verifying `id`, the node [`Self::next_to_verify`] gave for `key`: passed,
    /// it holds the key (the other unverified nodes of the key are dropped); failed, the next
    /// one comes up.
    pub fn settle(&mut self, key: &str, id: usize, passed: bool) {
        if passed {
            self.hold(key);
            return;
        }
        if let Some(q) = self.pending.get_mut(key) {
            q.retain(|&x| x != id);
            if q.is_empty() {
                self.pending.remove(key);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Verifies `key`'s nodes in order with `passes`, as the search does on a pop: the holder.
    fn resolve(keys: &mut LazyKeys, key: &str, passes: &[usize]) -> Option<usize> {
        while let Some(id) = keys.next_to_verify(key) {
            let ok = passes.contains(&id);
            keys.settle(key, id, ok);
            if ok {
                return Some(id);
            }
        }
        None
    }

    #[test]
    fn the_oldest_node_of_a_key_that_passes_holds_it() {
        let mut keys = LazyKeys::default();
        assert!(keys.admit("a", 1));
        assert!(keys.admit("a", 2));
        assert!(keys.admit("a", 3));
        assert!(keys.admit("b", 4));
        // Node 1 fails its path check when popped: node 2 (generated next) holds the key, node
        // 3 is dropped unverified, node 4's key is untouched.
        assert_eq!(resolve(&mut keys, "a", &[2, 3, 4]), Some(2));
        assert!(keys.is_held("a"));
        assert!(!keys.admit("a", 5));
        assert_eq!(keys.next_to_verify("a"), None);
        assert_eq!(keys.next_to_verify("b"), Some(4));
    }

    #[test]
    fn a_key_whose_nodes_all_fail_is_free_again() {
        let mut keys = LazyKeys::default();
        keys.admit("a", 1);
        keys.admit("a", 2);
        assert_eq!(resolve(&mut keys, "a", &[]), None);
        assert!(!keys.is_held("a"));
        // A later route to the same stance is kept and verified on its own.
        assert!(keys.admit("a", 7));
        assert_eq!(resolve(&mut keys, "a", &[7]), Some(7));
        // The start holds its key from the outset.
        keys.hold("s");
        assert!(!keys.admit("s", 8));
    }
}
