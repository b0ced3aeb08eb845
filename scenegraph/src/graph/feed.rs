//! The change feed: what changed in a universe, one entry per change, for the caches built on it.
//!
//! A renderer, a [`PickTool`](crate::pick::PickTool) or a simulation keeps data derived from the graph (GPU
//! buffers, BVHs, instance lists). Rather than comparing global counters, each holds a [`ChangeCursor`] and, before
//! it uses its cache, reads the entries appended since its last read with [`VirtualUniverse::changes`]. The
//! universe appends a [`Change`] at every mutation of what a consumer may derive from: a geometry's vertex range,
//! its topology, a removal, a transform, an edge, a Switch selection, a flag.
//!
//! The protocol:
//! - [`VirtualUniverse::change_cursor`] registers a cursor at the end of the feed (it sees only later changes).
//! - [`VirtualUniverse::changes`] gives the entries after the cursor and moves the cursor to the end. The answer is
//!   [`Changes::Since`] with the list, or [`Changes::Lost`] when the entries are gone (the cursor fell more than
//!   [`FEED_CAPACITY`] entries behind, or belongs to another universe): the consumer then rebuilds from the graph.
//! - Entries every live cursor has read are dropped (compacted). Dropping a cursor unregisters it, and with no
//!   cursor the universe records nothing, so a graph nobody watches pays nothing.
//!
//! ```
//! use scenegraph::graph::{Change, Changes};
//! use scenegraph::{Capability, Transform3D, VirtualUniverse};
//!
//! let mut u = VirtualUniverse::new();
//! let mut cursor = u.change_cursor();
//! let tg = u.new_transform_group(Transform3D::IDENTITY);
//! u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
//! let root = u.new_branch_group();
//! u.add_child(root, tg).unwrap();
//! u.add_branch_graph(u.default_locale(), root).unwrap();
//! u.set_transform(tg, Transform3D::rot_y(0.5)).unwrap();
//!
//! // A consumer's sync: react to each change, or rebuild when the feed lost its place.
//! match u.changes(&mut cursor) {
//!     Changes::Since(list) => {
//!         assert!(list.contains(&Change::Transform(tg)));
//!         assert!(list.iter().any(|c| c.is_structural()));
//!     }
//!     Changes::Lost => unreachable!("read at once"),
//! }
//! // Read up to the end: nothing new.
//! assert!(matches!(u.changes(&mut cursor), Changes::Since([])));
//! ```

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Weak};

use super::{AppearanceId, GeometryId, NodeId, VirtualUniverse};

/// The most entries the feed keeps for a lagging cursor; beyond it the oldest go and that cursor reads
/// [`Changes::Lost`]. (A consumer reading once a frame is never that far behind unless a frame changed more.)
pub const FEED_CAPACITY: usize = 1 << 20;

/// Compaction runs when the log has grown by this many entries since the last one.
const COMPACT_EVERY: usize = 4096;

/// One change of a universe.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Change {
    /// Vertices `range` of a geometry were written (coordinates, normals, colours or texture coordinates).
    GeometryData {
        /// The geometry written.
        geometry: GeometryId,
        /// The vertices written.
        range: Range<usize>,
    },
    /// What a geometry draws changed shape (its valid count): caches of its primitives are rebuilt, not refitted.
    GeometryTopology(GeometryId),
    /// A geometry was removed from the universe.
    GeometryRemoved(GeometryId),
    /// An appearance's attributes changed.
    AppearanceChanged(AppearanceId),
    /// An appearance was removed from the universe.
    AppearanceRemoved(AppearanceId),
    /// A TransformGroup's transform changed: every world transform below it.
    Transform(NodeId),
    /// A node's user bounds or its auto-compute flag changed.
    Bounds(NodeId),
    /// A child was added under `parent` (`None`: a branch graph added to a locale).
    Attached {
        /// The new parent.
        parent: Option<NodeId>,
        /// The node attached (with its subgraph).
        child: NodeId,
    },
    /// A child was taken from `parent` (`None`: a branch graph taken from its locale).
    Detached {
        /// The former parent.
        parent: Option<NodeId>,
        /// The node detached (with its subgraph).
        child: NodeId,
    },
    /// A node (and the subgraph below it) was deleted.
    NodeRemoved(NodeId),
    /// A Switch's selection or an OrderedGroup's child order changed.
    Selection(NodeId),
    /// A Link's target changed.
    Link(NodeId),
    /// A node's pickable or collidable flag changed.
    Flags(NodeId),
    /// A Shape3D's or Morph's geometries or appearance were replaced.
    Components(NodeId),
    /// A Morph's weights changed.
    MorphWeights(NodeId),
    /// A light, fog, background or view platform changed.
    Leaf(NodeId),
}

impl Change {
    /// Whether the change alters which instances a traversal meets (edges, removals, selections, Links, flags,
    /// a shape's components): an instance list is then walked again rather than patched.
    pub fn is_structural(&self) -> bool {
        matches!(
            self,
            Change::Attached { .. }
                | Change::Detached { .. }
                | Change::NodeRemoved(_)
                | Change::Selection(_)
                | Change::Link(_)
                | Change::Flags(_)
                | Change::Components(_)
        )
    }

    /// The node the change is about, if it is about a node.
    pub fn node(&self) -> Option<NodeId> {
        match self {
            Change::Transform(n)
            | Change::Bounds(n)
            | Change::NodeRemoved(n)
            | Change::Selection(n)
            | Change::Link(n)
            | Change::Flags(n)
            | Change::Components(n)
            | Change::MorphWeights(n)
            | Change::Leaf(n) => Some(*n),
            Change::Attached { child, .. } | Change::Detached { child, .. } => Some(*child),
            _ => None,
        }
    }

    /// The geometry the change is about, if it is about a geometry.
    pub fn geometry(&self) -> Option<GeometryId> {
        match self {
            Change::GeometryData { geometry, .. } => Some(*geometry),
            Change::GeometryTopology(g) | Change::GeometryRemoved(g) => Some(*g),
            _ => None,
        }
    }
}

/// What [`VirtualUniverse::changes`] gives a cursor.
#[derive(Debug, PartialEq, Eq)]
pub enum Changes<'a> {
    /// Every change since the cursor's last read, oldest first.
    Since(&'a [Change]),
    /// The changes since the last read are no longer kept (or the cursor is another universe's): rebuild.
    Lost,
}

/// A consumer's place in a universe's change feed. Dropping it unregisters it.
#[derive(Debug)]
pub struct ChangeCursor {
    universe: u64,
    /// The sequence number of the next change to read, shared with the feed (which reads it to compact).
    next: Arc<AtomicU64>,
}

impl ChangeCursor {
    /// The universe whose feed this cursor reads.
    pub fn universe(&self) -> u64 {
        self.universe
    }
}

/// The log of a universe's changes, with its registered cursors.
#[derive(Debug, Default)]
pub(crate) struct ChangeFeed {
    log: Vec<Change>,
    /// The sequence number of `log[0]`.
    first: u64,
    /// The log's length after the last compaction.
    compacted_len: usize,
    /// Registered cursors (a `Mutex`, because a consumer may register through a shared reference).
    cursors: Mutex<Vec<Weak<AtomicU64>>>,
    /// Whether a cursor may be alive (set on registering, cleared when compaction finds none): changes are
    /// recorded only then.
    watched: AtomicBool,
}

impl ChangeFeed {
    fn end(&self) -> u64 {
        self.first + self.log.len() as u64
    }

    fn cursors(&self) -> std::sync::MutexGuard<'_, Vec<Weak<AtomicU64>>> {
        // A poisoned lock only means a panic elsewhere while registering: the list itself is always whole.
        self.cursors.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn register(&self) -> Arc<AtomicU64> {
        let next = Arc::new(AtomicU64::new(self.end()));
        self.cursors().push(Arc::downgrade(&next));
        self.watched.store(true, Ordering::Relaxed);
        next
    }

    fn push(&mut self, c: Change) {
        if !self.watched.load(Ordering::Relaxed) {
            return;
        }
        self.log.push(c);
        if self.log.len() >= self.compacted_len + COMPACT_EVERY {
            self.compact();
        }
    }

    /// Drops the entries every live cursor has read, and the oldest beyond [`FEED_CAPACITY`].
    fn compact(&mut self) {
        let end = self.end();
        let oldest_needed = {
            let mut cursors = self.cursors();
            cursors.retain(|w| w.strong_count() > 0);
            cursors.iter().filter_map(Weak::upgrade).map(|n| n.load(Ordering::Relaxed)).min()
        };
        let Some(oldest_needed) = oldest_needed else {
            // Nobody watches any more: forget everything and stop recording.
            self.first = end;
            self.log.clear();
            self.watched.store(false, Ordering::Relaxed);
            self.compacted_len = 0;
            return;
        };
        let keep_from = oldest_needed.clamp(self.first, end).max(end.saturating_sub(FEED_CAPACITY as u64));
        let drop = (keep_from - self.first) as usize;
        if drop > 0 {
            self.log.drain(..drop);
            self.first = keep_from;
        }
        self.compacted_len = self.log.len();
    }

    fn read(&self, cursor: &ChangeCursor) -> Changes<'_> {
        let at = cursor.next.load(Ordering::Relaxed);
        let end = self.end();
        cursor.next.store(end, Ordering::Relaxed);
        if at < self.first || at > end {
            return Changes::Lost;
        }
        Changes::Since(&self.log[(at - self.first) as usize..])
    }
}

impl VirtualUniverse {
    /// Registers a cursor at the end of the change feed: [`changes`](Self::changes) gives it every later change.
    pub fn change_cursor(&self) -> ChangeCursor {
        ChangeCursor { universe: self.id(), next: self.feed.register() }
    }

    /// The changes since `cursor` last read (or was made), oldest first; moves the cursor to the end. A cursor of
    /// another universe, or one that fell behind what the feed keeps, gets [`Changes::Lost`] (and is then in step).
    pub fn changes(&self, cursor: &mut ChangeCursor) -> Changes<'_> {
        if cursor.universe != self.id() {
            *cursor = self.change_cursor();
            return Changes::Lost;
        }
        self.feed.read(cursor)
    }

    /// Records a change for the feed's cursors.
    pub(crate) fn record(&mut self, c: Change) {
        self.feed.push(c);
    }

    /// How many changes the feed holds now (for tests of its compaction).
    pub fn feed_len(&self) -> usize {
        self.feed.log.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node_ids(n: usize) -> Vec<NodeId> {
        let mut u = VirtualUniverse::new();
        (0..n).map(|_| u.new_group()).collect()
    }

    #[test]
    fn nothing_is_recorded_without_a_cursor() {
        let mut u = VirtualUniverse::new();
        let g = node_ids(1)[0];
        u.record(Change::Leaf(g));
        assert_eq!(u.feed_len(), 0);
        let mut c = u.change_cursor();
        assert_eq!(u.changes(&mut c), Changes::Since(&[]));
        u.record(Change::Leaf(g));
        assert_eq!(u.changes(&mut c), Changes::Since(&[Change::Leaf(g)]));
    }

    #[test]
    fn read_entries_are_compacted_and_a_dropped_cursor_stops_recording() {
        let mut u = VirtualUniverse::new();
        let n = node_ids(1)[0];
        let mut a = u.change_cursor();
        let mut b = u.change_cursor();
        for _ in 0..COMPACT_EVERY * 3 {
            u.record(Change::Transform(n));
            let _ = u.changes(&mut a);
        }
        // `b` has read nothing: everything since it registered is kept for it.
        assert_eq!(u.feed_len(), COMPACT_EVERY * 3);
        match u.changes(&mut b) {
            Changes::Since(l) => assert_eq!(l.len(), COMPACT_EVERY * 3),
            Changes::Lost => panic!("kept for b"),
        }
        for _ in 0..COMPACT_EVERY {
            u.record(Change::Transform(n));
        }
        let _ = u.changes(&mut a);
        let _ = u.changes(&mut b);
        u.record(Change::Transform(n));
        for _ in 0..COMPACT_EVERY {
            u.record(Change::Transform(n));
        }
        assert!(u.feed_len() <= COMPACT_EVERY + 1, "read entries dropped: {}", u.feed_len());
        drop(a);
        drop(b);
        for _ in 0..COMPACT_EVERY * 2 {
            u.record(Change::Transform(n));
        }
        assert_eq!(u.feed_len(), 0, "no cursor: nothing kept");
    }

    #[test]
    fn a_cursor_too_far_behind_or_of_another_universe_is_told_to_rebuild() {
        let mut u = VirtualUniverse::new();
        let n = node_ids(1)[0];
        let mut lagging = u.change_cursor();
        for _ in 0..FEED_CAPACITY + 2 * COMPACT_EVERY {
            u.record(Change::Transform(n));
        }
        assert!(u.feed_len() <= FEED_CAPACITY + COMPACT_EVERY);
        assert_eq!(u.changes(&mut lagging), Changes::Lost);
        // In step again afterwards.
        u.record(Change::Bounds(n));
        assert_eq!(u.changes(&mut lagging), Changes::Since(&[Change::Bounds(n)]));

        let other = VirtualUniverse::new();
        let mut foreign = other.change_cursor();
        assert_eq!(u.changes(&mut foreign), Changes::Lost);
        assert_eq!(foreign.universe(), u.id());
        assert_eq!(u.changes(&mut foreign), Changes::Since(&[]));
    }
}
