//! Puddles and lakes: the water settled in each pit, filled, spilled and merged on the terrain's
//! [`LakeTree`] with Fill–Spill–Merge's rules (Barnes, Callaghan & Wickert 2021), counted in integer quanta so the
//! balance is exact.
//!
//! Water reaching a pit raises that pit's lake. A full node **spills** over its saddle into its sibling's subtree,
//! entering the pit across the saddle; when both siblings are full they **merge** and rise together as their parent's
//! lake; a full root spills into the basin it overflows into, or off the map. Each node holds the water of its own
//! layer (between its children's saddle and its own), so pouring is O(the nodes the water passes), and the result
//! depends only on how much water reached each pit, never on the order: pouring everything at once and pouring it
//! drop by drop give the same levels.
//!
//! ```
//! use terrain::{HeightMap, lakes::LakeTree};
//! use water::lakes::Lakes;
//! // Two pits, 1 m and 2 m deep, joined over a 3 m saddle, in a 9 m rim (1 m cells).
//! let m = HeightMap::new(5, 3, vec![9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 1.0, 3.0, 2.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0], 1.0)?;
//! let mut lakes = Lakes::new(std::sync::Arc::new(LakeTree::new(&m)), 0.25);
//! let left = lakes.tree().basin(6).unwrap();
//! assert_eq!(lakes.pour(left, 12), 0, "3 m³ stay on the map");
//! lakes.refresh();
//! // 2 m³ fill the left pit to its 3 m saddle, 1 m³ spills into the right one (to 3 m as well, then they merge).
//! let all = lakes.lakes();
//! assert_eq!(all.len(), 1);
//! assert_eq!(all[0].level, 3.0);
//! # Ok::<(), terrain::TerrainError>(())
//! ```

use std::sync::Arc;

use rayon::prelude::*;

use terrain::lakes::{LakeTree, LevelPiece};

use crate::error::{Result, WaterError};
use crate::prefetch::prefetch;

/// No shortcut yet.
const NO_JUMP: u32 = u32::MAX;
/// The overflow leaves the map.
const OFF: u32 = u32::MAX - 1;
/// How far ahead (in pours, or in nodes of a refresh) memory is asked for.
const BATCH: usize = 32;
/// No node (a root's parent, a pit's children).
const NIL: u32 = u32::MAX;

/// Node flags: full, its own layer holds water, listed for the next refresh.
const FULL: u8 = 1;
const WET: u8 = 2;
const TOUCHED: u8 = 4;
/// All of the node's descendants' cells are marked as maybe wet.
const BELOW_MARKED: u8 = 8;
/// The parent's own layer can hold water (both its children full): kept in each child's line, so that finding a
/// full node's lake reads the parent's line only when the walk goes on to it.
const UP_MERGED: u8 = 16;

/// One node's water and links, in one cache line: a pour or a refresh reads a line a node it passes.
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
struct Node {
    /// The water in its own layer, that layer's capacity and its children's together, in quanta.
    own: u64,
    own_cap: u64,
    below_cap: u64,
    /// For a full node, a node its overflow is known to pass through (or [`OFF`]): routes only ever extend
    /// through nodes that are full, so a shortcut once found stays true.
    jump: u32,
    /// Derived by [`Lakes::refresh`]: a union–find link towards the lake holding it (a node's own cells are under
    /// that lake's water where lower than its level), its level, and where the level's search ended.
    up: u32,
    level: f32,
    cursor: u32,
    /// The tree's links ([`NIL`] for none).
    parent: u32,
    children: [u32; 2],
    /// How many of its own cells (rising) are marked as maybe wet, and the height of the next one (−∞ before the
    /// first marking, +∞ once all are): a level at or below it floods no cell not yet marked.
    marked: u32,
    next_flood: f32,
    /// Children not full (0 for a pit): its own layer holds water only at 0.
    open: u8,
    flags: u8,
    /// The [`Lakes::jump_epoch`] its `jump` was found in: older shortcuts may pass through a node that is no longer
    /// full, and are not taken.
    jump_epoch: u16,
}

// A node is one cache line.
const _: () = assert!(std::mem::size_of::<Node>() == 64);

/// A level piece aligned to a cache line, so that reading one ahead fetches all of it (unaligned, most pieces
/// straddled two lines and the second was missed after the read-ahead).
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
struct Piece(LevelPiece);

const _: () = assert!(std::mem::size_of::<Piece>() == 64);

/// The lakes of one map and the water in them.
#[derive(Clone, Debug)]
pub struct Lakes {
    tree: Arc<LakeTree>,
    quantum: f64,
    nodes: Vec<Node>,
    /// Per node, the piece of its volume–level function its level was last found in, one cache line each.
    pieces: Vec<Piece>,
    /// A bit a node: its level changed since the last refresh (the nodes are in `changed` too); the refresh's list
    /// comes out in node order by a scan of these words rather than a sort when it is long.
    listed: Vec<u64>,
    changed: Vec<u32>,
    /// A bit a node: levelled by the refresh under way (each top once).
    levelled: Vec<u64>,
    path: Vec<u32>,
    stored: u64,
    off_map: u64,
    touched: Vec<u32>,
    /// Per node, the fraction of a quantum of evaporation owed (carried to the next step).
    evaporation_carry: Vec<f64>,
    evaporated: u64,
    /// A bit a node, set while its own layer holds water (as its [`WET`] flag), so that evaporation visits the
    /// lakes and not every node of the tree, in node order (the nodes' lines read in sequence).
    wet: Vec<u64>,
    /// Bumped whenever a full node stops being full: the overflow shortcuts found before are not taken (a node's
    /// `jump` counts only in the epoch it was found in; on wrapping, every shortcut is cleared).
    jump_epoch: u16,
    /// At least every level a pour or a refresh gave a lake (levels only fall between refreshes): nothing at or
    /// above it is under water.
    level_bound: f32,
    /// A bit a vertex: set for every pit's lowest vertex from the start and for every other once a level floods
    /// it, cleared only by [`Lakes::clear`] — a superset of the flooded vertices that answers "dry" for most of the
    /// map from a few kilobytes, before [`Lakes::at_cell`].
    maybe_wet: Vec<u64>,
}

/// One lake: a node whose layers up from its pits are all merged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lake {
    /// The node of the lake tree.
    pub node: usize,
    /// Its deepest pit.
    pub pit: usize,
    /// The water level.
    pub level: f32,
    /// The water it holds, quanta.
    pub quanta: u64,
    /// The water it holds, m³.
    pub volume: f64,
    /// The vertices it floods.
    pub cells: u64,
    /// The area it floods (the flooded vertices' columns), m².
    pub area: f64,
    /// Whether it is full (its water spills on).
    pub full: bool,
}

impl Lakes {
    /// Empty lakes on `tree`, counting water in quanta of `quantum` m³.
    pub fn new(tree: Arc<LakeTree>, quantum: f64) -> Lakes {
        let n = tree.len();
        let to_quanta = |v: f64| {
            let q = (v / quantum).floor();
            if q >= u64::MAX as f64 { u64::MAX } else { q.max(0.0) as u64 }
        };
        let mut cap: Vec<u64> = (0..n).map(|k| to_quanta(tree.capacity(k))).collect();
        let mut nodes = Vec::with_capacity(n);
        for k in 0..n {
            let children = tree.children(k);
            let below = children.map_or(0, |[a, b]| cap[a].saturating_add(cap[b]));
            // Rounding must never make a parent hold less than its children.
            cap[k] = cap[k].max(below);
            nodes.push(Node {
                own: 0,
                own_cap: cap[k] - below,
                below_cap: below,
                jump: NO_JUMP,
                up: k as u32,
                level: tree.start_level(k),
                cursor: 0,
                parent: tree.parent(k).map_or(NIL, |p| p as u32),
                children: children.map_or([NIL; 2], |c| c.map(|c| c as u32)),
                marked: 0,
                next_flood: f32::NEG_INFINITY,
                open: if children.is_some() { 2 } else { 0 },
                // A pit has no descendants to mark.
                flags: if children.is_some() { 0 } else { BELOW_MARKED },
                jump_epoch: 0,
            });
        }
        // Each pit's first piece of its volume–level function, the one its first quantum lies in, found here in
        // one pass along the tree's cells (in node order) rather than by a scattered search at its first pour.
        // Its lowest vertex is marked as maybe wet from the start (any water floods it), so that a first pour
        // that floods nothing else is levelled at once too.
        let mut pieces = vec![Piece(LevelPiece::EMPTY); n];
        let mut maybe_wet = vec![0u64; tree.vertices().div_ceil(64)];
        let pits = tree.pits().min(n);
        let first: Vec<(Piece, u32, Option<u32>, f32)> = (0..pits)
            .into_par_iter()
            .map(|k| {
                let mut cursor = 0;
                let piece = Piece(tree.level_piece(k, quantum, &mut cursor));
                let heights = tree.own_heights(k);
                (piece, cursor, tree.own_cells(k).first().copied(), heights.get(1).copied().unwrap_or(f32::INFINITY))
            })
            .collect();
        for (k, (piece, cursor, lowest, next_flood)) in first.into_iter().enumerate() {
            pieces[k] = piece;
            let node = &mut nodes[k];
            node.cursor = cursor;
            if let Some(c) = lowest.filter(|&c| (c as usize) < maybe_wet.len() * 64) {
                maybe_wet[c as usize / 64] |= 1 << (c % 64);
                node.marked = 1;
                node.next_flood = next_flood;
            }
        }
        Lakes {
            quantum,
            nodes,
            pieces,
            listed: vec![0; n.div_ceil(64)],
            changed: Vec::new(),
            levelled: vec![0; n.div_ceil(64)],
            path: Vec::new(),
            stored: 0,
            off_map: 0,
            touched: Vec::new(),
            evaporation_carry: vec![0.0; n],
            evaporated: 0,
            level_bound: f32::NEG_INFINITY,
            wet: vec![0; n.div_ceil(64)],
            jump_epoch: 0,
            maybe_wet,
            tree,
        }
    }

    /// The lake tree.
    pub fn tree(&self) -> &LakeTree {
        &self.tree
    }

    /// The quantum, m³.
    pub fn quantum(&self) -> f64 {
        self.quantum
    }

    /// Quanta in lakes now.
    pub fn stored(&self) -> u64 {
        self.stored
    }

    /// Quanta that overflowed off the map so far.
    pub fn off_map(&self) -> u64 {
        self.off_map
    }

    /// Node `n`'s capacity in quanta.
    pub fn capacity(&self, n: usize) -> u64 {
        self.nodes[n].below_cap + self.nodes[n].own_cap
    }

    /// Whether node `n` is full.
    pub fn is_full(&self, n: usize) -> bool {
        self.full(n)
    }

    #[inline]
    fn full(&self, n: usize) -> bool {
        self.nodes[n].flags & FULL != 0
    }

    /// Whether node `n`'s own layer can hold water: a pit, or a merge whose children are both full.
    #[inline]
    fn merged(&self, n: usize) -> bool {
        self.nodes[n].open == 0
    }

    /// Marks node `n` full (or not), keeping its parent's count of children not full.
    fn set_full(&mut self, n: usize, full: bool) {
        let node = &mut self.nodes[n];
        if (node.flags & FULL != 0) == full {
            return;
        }
        node.flags ^= FULL;
        let p = node.parent;
        if p != NIL {
            let parent = &mut self.nodes[p as usize];
            let was = parent.open == 0;
            if full {
                parent.open -= 1;
            } else {
                parent.open += 1;
            }
            let (now, children) = (parent.open == 0, parent.children);
            if now != was {
                for c in children {
                    self.nodes[c as usize].flags ^= UP_MERGED;
                }
            }
        }
    }

    /// Whether node `n`'s parent's layer is merged ([`UP_MERGED`]; false for a root), from `n`'s own line.
    #[inline]
    fn up_merged(&self, n: usize) -> bool {
        self.nodes[n].flags & UP_MERGED != 0
    }

    #[inline]
    fn touch(&mut self, n: usize) {
        let f = &mut self.nodes[n].flags;
        if *f & TOUCHED == 0 {
            *f |= TOUCHED;
            self.touched.push(n as u32);
        }
    }

    /// Lists node `n` among those whose level changed since the last refresh.
    #[inline]
    fn list(&mut self, n: usize) {
        let bit = &mut self.listed[n / 64];
        if *bit >> (n % 64) & 1 == 0 {
            *bit |= 1 << (n % 64);
            self.changed.push(n as u32);
        }
    }

    /// Pours `quanta` into pit `pit` (its lake, or on over its saddles). Returns the quanta that left the map.
    /// The lake it raises may be levelled at once; [`Lakes::refresh`] brings every level up to date.
    pub fn pour(&mut self, pit: usize, quanta: u64) -> u64 {
        let mut q = quanta;
        let mut n = pit;
        let mut out: u64 = 0;
        if pit >= self.tree.pits() {
            self.off_map = self.off_map.saturating_add(q);
            return q;
        }
        let mut dest = n as u32;
        self.path.clear();
        while q > 0 {
            // Water arrives at `n` from below (or at a pit): it stays in `n`'s own layer while there is room.
            if !self.full(n) && self.merged(n) {
                let node = &mut self.nodes[n];
                let t = q.min(node.own_cap - node.own);
                node.own += t;
                if t > 0 && node.flags & WET == 0 {
                    node.flags |= WET;
                    self.wet[n / 64] |= 1 << (n % 64);
                }
                let now_full = node.own == node.own_cap;
                let own_lake = node.up as usize == n;
                self.stored = self.stored.saturating_add(t);
                q -= t;
                dest = n as u32;
                if now_full {
                    self.touch(n);
                    self.set_full(n, true);
                    continue;
                }
                // Most pours raise a lake that is its own node within the piece of its volume–level function found
                // last: levelled at once, while the node's line and its piece's are in cache. The rest wait for
                // the refresh.
                // A level that floods a cell not yet marked waits too: the refresh reads those cells ahead.
                let volume = self.water(n) as f64 * self.quantum;
                match self.pieces[n].0.level(volume) {
                    Some(l) if own_lake && t > 0 && l <= self.nodes[n].next_flood => {
                        self.set_level(n, l);
                        self.list(n);
                    }
                    _ => self.touch(n),
                }
                continue;
            }
            // `n` is full: over its saddle (by the shortcut if one is known).
            self.path.push(n as u32);
            let node = &self.nodes[n];
            let next = match node.jump {
                j if j != NO_JUMP && node.jump_epoch == self.jump_epoch => j,
                _ => self.next_hop(n),
            };
            if next == OFF {
                self.off_map = self.off_map.saturating_add(q);
                out = out.saturating_add(q);
                q = 0;
                dest = OFF;
            } else {
                n = next as usize;
            }
        }
        for k in 0..self.path.len() {
            let v = self.path[k] as usize;
            if v as u32 != dest {
                self.nodes[v].jump = dest;
                self.nodes[v].jump_epoch = self.jump_epoch;
            }
        }
        out
    }

    /// Pours each `(pit, quanta)` in turn, as [`Lakes::pour`] does one (the same result), each pit's node and
    /// level piece asked for 32 pours ahead so that their cache misses overlap: for a step's settle events.
    /// Returns the quanta that left the map.
    pub fn pour_many(&mut self, pours: &[(usize, u64)]) -> u64 {
        let mut out = 0;
        for (i, &(pit, quanta)) in pours.iter().enumerate() {
            if let Some(&(ahead, _)) = pours.get(i + BATCH)
                && let (Some(node), Some(piece)) = (self.nodes.get(ahead), self.pieces.get(ahead))
            {
                prefetch(node);
                prefetch(piece);
            }
            if !self.pour_within_piece(pit, quanta) {
                out = self.pour(pit, quanta).saturating_add(out);
            }
        }
        out
    }

    /// [`Lakes::pour`]'s commonest case, alone: `quanta` into a pit that is its own lake, leaving it not full,
    /// its level within the piece found last and flooding no cell not yet marked. Then the pit is levelled at
    /// once and `true` returned; otherwise nothing changes and `false` is returned.
    #[inline(always)]
    fn pour_within_piece(&mut self, pit: usize, quanta: u64) -> bool {
        if pit >= self.tree.pits() || quanta == 0 {
            return false;
        }
        let node = &self.nodes[pit];
        if node.flags & (FULL | BELOW_MARKED) != BELOW_MARKED || node.open != 0 || node.up as usize != pit {
            return false;
        }
        let own = node.own.saturating_add(quanta);
        if own >= node.own_cap {
            return false;
        }
        let volume = (node.below_cap + own) as f64 * self.quantum;
        let Some(level) = self.pieces[pit].0.level(volume) else {
            return false;
        };
        if level.is_nan() || level > node.next_flood {
            return false;
        }
        let node = &mut self.nodes[pit];
        node.own = own;
        node.level = level;
        if node.flags & WET == 0 {
            node.flags |= WET;
            self.wet[pit / 64] |= 1 << (pit % 64);
        }
        self.stored = self.stored.saturating_add(quanta);
        self.level_bound = self.level_bound.max(level);
        self.list(pit);
        true
    }

    /// Where the overflow of full node `n` goes next: its parent when the sibling is full too, else the pit
    /// across its saddle; for a root, the pit it spills into or [`OFF`].
    fn next_hop(&self, n: usize) -> u32 {
        match self.nodes[n].parent {
            NIL => self.tree.entry_pit(n).map_or(OFF, |p| p as u32),
            m => {
                let [a, b] = self.nodes[m as usize].children;
                let s = if a as usize == n { b } else { a } as usize;
                if self.full(s) { m } else { self.tree.entry_pit(n).unwrap_or_else(|| self.tree.lowest_pit(s)) as u32 }
            }
        }
    }

    /// The water in node `n`'s lake when it is merged, quanta.
    #[inline]
    fn water(&self, n: usize) -> u64 {
        self.nodes[n].below_cap + self.nodes[n].own
    }

    /// The lake node holding pit or node `n`'s water: up while the layer above is merged.
    pub fn top(&self, mut n: usize) -> usize {
        while self.full(n) && self.up_merged(n) {
            n = self.nodes[n].parent as usize;
        }
        n
    }

    /// Brings levels and the flooded cells up to date with the water poured since the last call; returns the lake
    /// nodes whose level changed, in node order.
    pub fn refresh(&mut self) -> Vec<usize> {
        let mut levelled: Vec<u32> = Vec::new();
        let touched = std::mem::take(&mut self.touched);
        // Each touched node's lines asked for ahead of its turn, in three stages: two groups ahead its node, its
        // last piece and its entry in the tree; a group ahead (those in cache by then) the tree's cells where a
        // level search and a marking of flooded cells would start; half a group ahead the maybe-wet bits the first
        // marking writes.
        touched.iter().take(2 * BATCH).for_each(|&k| self.ask_node(k as usize));
        for i in 0..touched.len() {
            if let Some(&k) = touched.get(i + 2 * BATCH) {
                self.ask_node(k as usize);
            }
            if let Some(&k) = touched.get(i + BATCH) {
                self.ask_cells(k as usize);
            }
            if let Some(&k) = touched.get(i + BATCH / 2) {
                self.ask_marks(k as usize);
            }
            let k = touched[i] as usize;
            self.nodes[k].flags &= !TOUCHED;
            // From the lake it belonged to, up through layers merged since.
            let mut t = self.find(k);
            while self.full(t) {
                let p = self.nodes[t].parent;
                if p == NIL || !self.merged(p as usize) {
                    break;
                }
                for c in self.nodes[p as usize].children {
                    self.nodes[c as usize].up = p;
                }
                t = p as usize;
            }
            self.nodes[k].up = t as u32;
            let bit = &mut self.levelled[t / 64];
            if *bit >> (t % 64) & 1 == 0 {
                *bit |= 1 << (t % 64);
                levelled.push(t as u32);
                self.list(t);
                self.level(t);
            }
        }
        self.touched = touched;
        self.touched.clear();
        levelled.iter().for_each(|&t| self.levelled[t as usize / 64] = 0);
        // In node order: a scan of the listed bits where that is cheaper than a sort (a word a 64 nodes against
        // about a dozen steps a top).
        let mut tops: Vec<usize> = Vec::with_capacity(self.changed.len());
        if self.changed.len() * 16 >= self.listed.len() {
            for (w, word) in self.listed.iter_mut().enumerate() {
                let mut b = std::mem::take(word);
                while b != 0 {
                    tops.push(w * 64 + b.trailing_zeros() as usize);
                    b &= b - 1;
                }
            }
        } else {
            tops.extend(self.changed.iter().map(|&t| t as usize));
            tops.iter().for_each(|&t| self.listed[t / 64] = 0);
            tops.sort_unstable();
        }
        self.changed.clear();
        tops
    }

    /// Levels top node `n` for its water: from the piece of its volume–level function found last time when the
    /// water is still in it, else searched from where the last search ended.
    fn level(&mut self, n: usize) {
        let volume = self.water(n) as f64 * self.quantum;
        let l = match self.pieces[n].0.level(volume) {
            Some(l) => l,
            None if volume.is_nan() || volume <= 0.0 => self.tree.start_level(n),
            None => {
                let piece = self.tree.level_piece(n, volume, &mut self.nodes[n].cursor);
                self.pieces[n] = Piece(piece);
                piece.level(volume).expect("a piece holds the volume it was found for")
            }
        };
        self.set_level(n, l);
    }

    /// Asks for node `n`'s line, its last piece and its entry in the tree (a prefetch hint).
    #[inline]
    fn ask_node(&self, n: usize) {
        prefetch(&self.nodes[n]);
        prefetch(&self.pieces[n]);
        prefetch(self.tree.level_entry(n));
    }

    /// Asks for the tree's cells of node `n` where its next level search and marking start (its line and entry in
    /// the tree should be in cache).
    #[inline]
    fn ask_cells(&self, n: usize) {
        let node = &self.nodes[n];
        if let Some((h, p, _)) = self.tree.level_cell(n, node.cursor as usize) {
            prefetch(h);
            prefetch(p);
        }
        if let Some((_, _, c)) = self.tree.level_cell(n, node.marked as usize) {
            prefetch(c);
        }
    }

    /// Asks for the word of the maybe-wet bits that marking node `n`'s next own cell writes (its cells should be
    /// in cache).
    #[inline]
    fn ask_marks(&self, n: usize) {
        if let Some((_, _, &c)) = self.tree.level_cell(n, self.nodes[n].marked as usize)
            && let Some(word) = self.maybe_wet.get(c as usize / 64)
        {
            prefetch(word);
        }
    }

    /// Sets top node `n`'s level: `l`, or its end when full.
    #[inline]
    fn set_level(&mut self, n: usize, l: f32) {
        let node = &mut self.nodes[n];
        node.level = if node.flags & FULL != 0 { self.tree.end_level(n) } else { l };
        self.level_bound = self.level_bound.max(node.level);
        self.mark(n);
    }

    /// Marks as maybe wet top node `n`'s own cells below its level and, the first time, every cell of its
    /// descendants (under a lake, they are all flooded). Each cell is marked once, so the marking costs the cells
    /// a lake ever floods, not a pass over the lake per refresh.
    fn mark(&mut self, n: usize) {
        let Lakes { tree, nodes, maybe_wet, .. } = self;
        // Most refreshes raise a level by a little: no new own cell below it, the descendants marked already —
        // answered from the node's own line, without reading the tree.
        if nodes[n].level <= nodes[n].next_flood && nodes[n].flags & BELOW_MARKED != 0 {
            return;
        }
        let mut set = |cells: &[u32]| cells.iter().for_each(|&c| maybe_wet[c as usize / 64] |= 1 << (c % 64));
        let below = tree.own_cells_below_from(n, nodes[n].level, nodes[n].marked as usize);
        let from = nodes[n].marked as usize;
        if below > from {
            set(&tree.own_cells(n)[from..below]);
            nodes[n].marked = below as u32;
        }
        let marked = nodes[n].marked as usize;
        nodes[n].next_flood = tree.own_heights(n).get(marked).copied().unwrap_or(f32::INFINITY);
        if nodes[n].flags & BELOW_MARKED != 0 {
            return;
        }
        nodes[n].flags |= BELOW_MARKED;
        let mut stack: Vec<usize> = tree.children(n).into_iter().flatten().collect();
        while let Some(d) = stack.pop() {
            let own = tree.own_cells(d);
            set(&own[nodes[d].marked as usize..]);
            nodes[d].marked = own.len() as u32;
            nodes[d].next_flood = f32::INFINITY;
            if nodes[d].flags & BELOW_MARKED == 0 {
                nodes[d].flags |= BELOW_MARKED;
                stack.extend(tree.children(d).into_iter().flatten());
            }
        }
    }

    /// Whether vertex `cell` may be under water: `false` means [`Lakes::at_cell`] answers `None` for it (a quick
    /// test from a bit a vertex; `true` may still be dry).
    #[inline]
    pub fn maybe_wet(&self, cell: usize) -> bool {
        self.maybe_wet.get(cell / 64).is_some_and(|b| b >> (cell % 64) & 1 == 1)
    }

    /// The lake node holding node `n` as of the last refresh (following the links without shortening them).
    #[inline]
    fn find(&self, mut n: usize) -> usize {
        while self.nodes[n].up as usize != n {
            n = self.nodes[n].up as usize;
        }
        n
    }

    /// A height at or above which nothing is under water (as of the last refresh): a quick test before
    /// [`Lakes::at_cell`].
    #[inline]
    pub fn level_bound(&self) -> f32 {
        self.level_bound
    }

    /// The lake over vertex `cell` (a raster index) of height `z`, and its level, as of the last refresh: `None`
    /// where the vertex is dry.
    #[inline]
    pub fn at_cell(&self, cell: usize, z: f32) -> Option<(usize, f32)> {
        let t = self.find(self.tree.owner(cell)?);
        let l = self.nodes[t].level;
        (z < l && self.merged(t)).then_some((t, l))
    }

    /// Node `n`'s lake (whether or not it is the top one).
    pub fn lake(&self, n: usize) -> Lake {
        let quanta = if self.merged(n) { self.water(n) } else { 0 };
        let level = if self.full(n) { self.tree.end_level(n) } else { self.nodes[n].level };
        let cells = if quanta > 0 { self.tree.cells_below(n, level) } else { 0 };
        Lake {
            node: n,
            pit: self.tree.lowest_pit(n),
            level,
            quanta,
            volume: quanta as f64 * self.quantum,
            cells,
            area: cells as f64 * self.tree.cell_area(),
            full: self.full(n),
        }
    }

    /// Every lake holding water (a merged node whose parent is not merged with it), by node, as of the last
    /// refresh (found up from the wet layers, not by a pass over the tree: [`Lakes::lake_tops`]).
    pub fn lakes(&self) -> Vec<Lake> {
        self.lake_tops().into_iter().map(|t| self.lake(t)).collect()
    }

    /// Calls `f` with every vertex lake node `n` floods (as of the last refresh): its own cells below its level and
    /// all of its descendants'.
    pub fn for_each_flooded(&self, n: usize, mut f: impl FnMut(u32)) {
        let t = &self.tree;
        let k = t.own_cells_below(n, self.nodes[n].level);
        t.own_cells(n)[..k].iter().for_each(|&c| f(c));
        let mut stack: Vec<usize> = t.children(n).into_iter().flatten().collect();
        while let Some(d) = stack.pop() {
            t.own_cells(d).iter().for_each(|&c| f(c));
            if let Some(c) = t.children(d) {
                stack.extend(c);
            }
        }
    }

    /// Every node's own water, in node order (what the state hash reads).
    pub fn own_water(&self) -> impl ExactSizeIterator<Item = u64> + '_ {
        self.nodes.iter().map(|n| n.own)
    }

    /// Pours `volume` m³ at world (`x`, `z`) (into the basin of the nearest vertex with data); returns the quanta
    /// poured.
    pub fn pour_at(&mut self, x: f32, z: f32, cell_size: f32, volume: f64) -> Result<u64> {
        let q = self.quanta_of("volume", volume)?;
        let w = self.tree.width();
        let h = self.tree.merge_tree().labels.len() / w.max(1);
        let (gx, gz) = ((x / cell_size).round(), (z / cell_size).round());
        let pit = (gx >= 0.0 && gz >= 0.0 && (gx as usize) < w && (gz as usize) < h)
            .then(|| self.tree.basin(gz as usize * w + gx as usize))
            .flatten()
            .ok_or_else(|| WaterError::InvalidParameter {
                name: "at",
                reason: format!("({x}, {z}) is not over a vertex with data"),
            })?;
        self.pour(pit, q);
        Ok(q)
    }

    /// Pours a uniform `depth` (m) of water over every vertex with data, each column's share into its basin's pit
    /// (Fill–Spill–Merge's uniform-rain example); returns the quanta poured.
    pub fn pour_depth(&mut self, depth: f64) -> Result<u64> {
        use rayon::prelude::*;
        let per_cell = self.quanta_of("depth", depth * self.tree.cell_area())?;
        let pits = self.tree.pits();
        let labels = &self.tree.merge_tree().labels;
        // Cells per pit, counted in a few parallel parts.
        let per_pit = labels
            .par_chunks(labels.len().div_ceil(4).max(1))
            .map(|chunk| {
                let mut count = vec![0u64; pits];
                for &l in chunk {
                    if l != 0 {
                        count[l as usize - 1] += 1;
                    }
                }
                count
            })
            .reduce_with(|mut a, b| {
                a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
                a
            })
            .unwrap_or_default();
        let too_many = || WaterError::InvalidParameter {
            name: "depth",
            reason: format!("{depth} m is too many quanta of {} m³", self.quantum),
        };
        let mut total = 0u64;
        let mut pours = Vec::with_capacity(pits);
        for (pit, cells) in per_pit.into_iter().enumerate() {
            let q = cells.checked_mul(per_cell).ok_or_else(too_many)?;
            total = total.checked_add(q).ok_or_else(too_many)?;
            pours.push((pit, q));
        }
        self.pour_many(&pours);
        Ok(total)
    }

    /// A volume as a whole number of quanta (rounded), refused when negative, not finite or beyond u64.
    fn quanta_of(&self, name: &'static str, volume: f64) -> Result<u64> {
        let q = (volume / self.quantum).round();
        if !(q.is_finite() && q >= 0.0 && q < u64::MAX as f64) {
            return Err(WaterError::InvalidParameter {
                name,
                reason: format!("{volume} m³ is not a volume of whole quanta of {} m³", self.quantum),
            });
        }
        Ok(q as u64)
    }

    /// The water level over every vertex of a map of `heights` (raster order): the lake's level where a lake
    /// floods it, NaN where dry.
    pub fn levels(&self, heights: &[f32]) -> Vec<f32> {
        heights.iter().enumerate().map(|(c, &z)| self.at_cell(c, z).map_or(f32::NAN, |(_, l)| l)).collect()
    }

    /// The quanta evaporated so far.
    pub fn evaporated(&self) -> u64 {
        self.evaporated
    }

    /// Whether node `n` is a lake's top node (holding water, its layer not merged into its parent's), as of the last
    /// refresh.
    fn is_top_lake(&self, n: usize) -> bool {
        self.merged(n) && self.water(n) > 0 && !(self.full(n) && self.up_merged(n))
    }

    /// Evaporates `rate` m/s over each lake's flooded area for `dt` s, in whole quanta with each lake's fraction of
    /// a quantum carried to the next call (so the total does not depend on how time is cut into calls, to the
    /// rounding of the carries). A lake lowers; a full one stops spilling; a merged lake whose own layer empties
    /// splits back into its two lakes, which evaporate on their own (the quanta still owed shared by their areas).
    /// Returns the quanta evaporated; call [`Lakes::refresh`] after.
    pub fn evaporate(&mut self, rate: f64, dt: f64) -> u64 {
        if !(rate > 0.0 && dt > 0.0 && rate.is_finite() && dt.is_finite()) {
            return 0;
        }
        let tops = self.lake_tops();
        let mut removed = 0;
        let mut unfilled = false;
        for t in tops {
            let level = if self.full(t) { self.tree.end_level(t) } else { self.nodes[t].level };
            let area = self.tree.cells_below(t, level) as f64 * self.tree.cell_area();
            let owed = rate * area * dt / self.quantum + self.evaporation_carry[t];
            let k = owed.floor().min(self.water(t) as f64);
            self.evaporation_carry[t] = if k < owed.floor() { 0.0 } else { owed - k };
            if k >= 1.0 {
                removed += self.take(t, k as u64, &mut unfilled);
            }
        }
        if unfilled {
            // Routes through nodes that are no longer full are no longer true: a new epoch, whose shortcuts are
            // found afresh (every one cleared when the epoch wraps).
            self.jump_epoch = self.jump_epoch.wrapping_add(1);
            if self.jump_epoch == 0 {
                self.nodes.iter_mut().for_each(|n| n.jump = NO_JUMP);
            }
        }
        self.stored -= removed;
        self.evaporated += removed;
        removed
    }

    /// Every top lake holding water, in node order: the lake over each node whose own layer is wet (a lake's
    /// water is in the own layers of its nodes), without visiting the dry rest of the tree. The wet layers are
    /// read in node order, and a walk up from one stops where an earlier walk passed (it found the same lake), so
    /// each node is read once; a node's own line says whether the walk goes on to its parent.
    fn lake_tops(&self) -> Vec<usize> {
        let words = self.wet.len();
        let (mut walked, mut found) = (vec![0u64; words], vec![0u64; words]);
        for mut n in set_bits(&self.wet) {
            // As `top`, marking the way.
            let top = loop {
                if walked[n / 64] >> (n % 64) & 1 != 0 {
                    break None;
                }
                walked[n / 64] |= 1 << (n % 64);
                if !(self.full(n) && self.up_merged(n)) {
                    break Some(n);
                }
                n = self.nodes[n].parent as usize;
            };
            if let Some(t) = top
                && self.is_top_lake(t)
            {
                found[t / 64] |= 1 << (t % 64);
            }
        }
        set_bits(&found).collect()
    }

    /// Takes up to `k` quanta from merged node `n`'s water: its own layer first, then, when that is empty, from its
    /// two children (which stop being merged), shared by their flooded areas. Returns the quanta taken.
    fn take(&mut self, n: usize, k: u64, unfilled: &mut bool) -> u64 {
        if k == 0 {
            return 0;
        }
        if self.full(n) {
            self.set_full(n, false);
            *unfilled = true;
        }
        self.touch(n);
        let own = k.min(self.nodes[n].own);
        let node = &mut self.nodes[n];
        node.own -= own;
        if node.own == 0 && node.flags & WET != 0 {
            // Its layer dried up: no longer among the wet.
            node.flags &= !WET;
            self.wet[n / 64] &= !(1 << (n % 64));
        }
        let rest = k - own;
        let mut taken = own;
        if rest > 0
            && let Some([a, b]) = self.tree.children(n).filter(|&[a, b]| self.full(a) && self.full(b))
        {
            self.unmerge(n);
            let [ca, cb] = [a, b].map(|c| self.tree.cells_below(c, self.tree.end_level(c)).max(1));
            let ka = ((rest as u128 * ca as u128) / (ca as u128 + cb as u128)) as u64;
            taken += self.take(a, ka, unfilled);
            taken += self.take(b, rest - ka, unfilled);
        }
        taken
    }

    /// Node `n`'s lake splits into its children's: every node below it is found afresh by the next refresh.
    fn unmerge(&mut self, n: usize) {
        let mut stack = vec![n];
        while let Some(d) = stack.pop() {
            self.nodes[d].up = d as u32;
            self.touch(d);
            if let Some(c) = self.tree.children(d) {
                stack.extend(c);
            }
        }
    }

    /// Empties every lake.
    pub fn clear(&mut self) {
        *self = Lakes::new(self.tree.clone(), self.quantum);
    }
}

/// The indices of the set bits of a bitset (bit `i % 64` of word `i / 64`), rising.
fn set_bits(words: &[u64]) -> impl Iterator<Item = usize> + '_ {
    words.iter().enumerate().flat_map(|(k, &word)| {
        let mut bits = word;
        std::iter::from_fn(move || {
            (bits != 0).then(|| {
                let i = 64 * k + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                i
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain::HeightMap;

    /// A `w × h` map of 1 m cells, heights drawn from `rng` in steps of 0.2 m up to 5.8 m (ties and many pits).
    fn random_map(rng: &mut rand_chacha::ChaCha8Rng, w: usize, h: usize) -> HeightMap {
        use rand_core::Rng;
        let data = (0..w * h).map(|_| (rng.next_u32() % 30) as f32 * 0.2).collect();
        HeightMap::new(w, h, data, 1.0).unwrap()
    }

    /// A [`random_map`] of `w0` to `w0 + 7` by `h0` to `h0 + 7` cells, and its size.
    fn random_sized_map(rng: &mut rand_chacha::ChaCha8Rng, w0: usize, h0: usize) -> (HeightMap, usize, usize) {
        use rand_core::Rng;
        let (w, h) = (w0 + (rng.next_u32() % 8) as usize, h0 + (rng.next_u32() % 8) as usize);
        (random_map(rng, w, h), w, h)
    }

    /// Three pits in a row (bottoms 1, 2, 0.5) with saddles 3 and 4, a 9 m rim with an outlet at 6 m on the right.
    fn three() -> HeightMap {
        let row = [9.0, 1.0, 3.0, 2.0, 4.0, 0.5, 9.0];
        let mut d: Vec<f32> = vec![9.0; 7];
        d.extend(row);
        d.extend([9.0; 7]);
        let mut m = HeightMap::new(7, 3, d, 1.0).unwrap();
        m.set(6, 1, 6.0).unwrap();
        m
    }

    #[test]
    fn spills_into_the_sibling_then_merges_then_leaves() {
        let m = three();
        let tree = Arc::new(LakeTree::new(&m));
        let mut lakes = Lakes::new(tree.clone(), 1.0 / 16.0);
        let p = |x: usize| tree.basin(7 + x).unwrap();
        let (a, b, c) = (p(1), p(3), p(5));
        assert_eq!(lakes.tree().parent(c), lakes.tree().parent(lakes.tree().parent(a).unwrap()));
        // Pit a holds 2 m³ to its 3 m saddle with b (its own cell and the saddle cell at 3 m: (3 − 1)).
        assert_eq!(lakes.pour(a, 16), 0);
        lakes.refresh();
        assert_eq!(lakes.lake(a).level, 2.0, "1 m³ on one cell: 1 m deep");
        assert_eq!(lakes.pour(a, 32), 0, "1 m³ more fills a; the rest spills into b");
        lakes.refresh();
        assert!(lakes.is_full(a));
        assert_eq!(lakes.lake(b).level, 3.0, "b got 1 m³ on its cell at 2 m: full at 3 m, so they merge");
        let all = lakes.lakes();
        assert_eq!(all.len(), 1);
        assert_eq!(all[0].level, 3.0);
        // Everything poured now: a+b merged fills to 4 m, spills into c, c and (a+b) merge at 4, then out at 6.
        let total = 100_000;
        let out = lakes.pour(b, total);
        lakes.refresh();
        let all = lakes.lakes();
        assert_eq!(all.len(), 1, "{all:?}");
        assert_eq!(all[0].level, 6.0);
        assert!(all[0].full);
        assert_eq!(lakes.stored() + lakes.off_map(), 48 + total);
        assert_eq!(lakes.stored(), 312, "19.5 m³ below the 6 m outlet");
        assert_eq!(out, lakes.off_map());
        assert_eq!(lakes.stored(), lakes.capacity(all[0].node));
    }

    #[test]
    fn evaporation_lowers_splits_and_refills_consistently() {
        let m = three();
        let tree = Arc::new(LakeTree::new(&m));
        let mut lakes = Lakes::new(tree.clone(), 1.0 / 16.0);
        let p = |x: usize| tree.basin(7 + x).unwrap();
        let (a, b) = (p(1), p(3));
        lakes.pour(a, 48);
        lakes.refresh();
        assert_eq!(lakes.lakes().len(), 1, "a and b merged at their 3 m saddle");
        // 0.25 m/s over the 2 m² below 3 m for 1 s: 0.5 m³, 8 quanta, shared by a and b (one cell each).
        assert_eq!(lakes.evaporate(0.25, 1.0), 8);
        lakes.refresh();
        let all = lakes.lakes();
        assert_eq!(all.len(), 2, "split back into two lakes: {all:?}");
        assert!(all.iter().all(|l| l.level == 2.75 && !l.full), "{all:?}");
        assert_eq!((lakes.stored(), lakes.evaporated()), (40, 8));
        assert_eq!(lakes.at_cell(7 + 1, 1.0).map(|(_, l)| l), Some(2.75));
        assert_eq!(lakes.at_cell(7 + 3, 2.0).map(|(_, l)| l), Some(2.75));
        // Refilling: a takes its 4 quanta back (no stale route over it), then the overflow goes to b, and they merge.
        lakes.pour(a, 4);
        lakes.refresh();
        assert!(lakes.is_full(a) && !lakes.is_full(b));
        assert_eq!(lakes.lake(b).level, 2.75);
        lakes.pour(a, 4);
        lakes.refresh();
        let all = lakes.lakes();
        assert_eq!(all.len(), 1);
        assert_eq!(all[0].level, 3.0);
        // A fraction of a quantum is carried: 1/64 m/s over 2 m² for 1 s is half a quantum.
        assert_eq!(lakes.evaporate(1.0 / 64.0, 1.0), 0);
        assert_eq!(lakes.evaporate(1.0 / 64.0, 1.0), 1);
        // Everything: the lakes dry up, exactly.
        lakes.refresh();
        let before = lakes.stored();
        assert_eq!(lakes.evaporate(1e6, 1.0), before);
        lakes.refresh();
        assert_eq!(lakes.stored(), 0);
        assert!(lakes.lakes().is_empty());
        assert!(lakes.levels(m.data()).iter().all(|l| l.is_nan()));
        assert_eq!(lakes.evaporated(), 8 + 1 + before);
    }

    #[test]
    fn evaporation_finds_every_lake_from_the_wet_layers() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..6 {
            let (m, w, h) = random_sized_map(&mut rng, 12, 11);
            let tree = Arc::new(LakeTree::new(&m));
            let mut lakes = Lakes::new(tree.clone(), 0.001);
            for round in 0..60 {
                for _ in 0..3 {
                    let p = (rng.next_u32() as usize) % tree.pits();
                    lakes.pour(p, (rng.next_u32() % 4000) as u64);
                }
                lakes.refresh();
                let all: Vec<usize> = (0..tree.len()).filter(|&n| lakes.is_top_lake(n)).collect();
                assert_eq!(lakes.lake_tops(), all, "round {round}");
                lakes.evaporate(0.002 * (1 + rng.next_u32() % 50) as f64, 1.0);
                lakes.refresh();
                let all: Vec<usize> = (0..tree.len()).filter(|&n| lakes.is_top_lake(n)).collect();
                assert_eq!(lakes.lake_tops(), all, "round {round}, after evaporation");
                let listed: Vec<usize> = lakes.lakes().iter().map(|l| l.node).collect();
                let scanned = (0..tree.len()).filter(|&n| lakes.merged(n) && lakes.top(n) == n && lakes.water(n) > 0);
                assert_eq!(listed, scanned.collect::<Vec<_>>(), "round {round}: the lakes, as a scan of the tree");
                // What the walks read from a node's own line agrees with the tree: its parent's layer merged, its
                // own layer wet.
                for n in 0..tree.len() {
                    assert_eq!(lakes.up_merged(n), tree.parent(n).is_some_and(|p| lakes.merged(p)), "node {n}");
                    let wet = lakes.wet[n / 64] >> (n % 64) & 1 != 0;
                    assert_eq!((wet, lakes.nodes[n].flags & WET != 0), (lakes.nodes[n].own > 0, wet), "node {n}");
                }
                for cell in 0..w * h {
                    let z = m.data()[cell];
                    assert!(lakes.maybe_wet(cell) || lakes.at_cell(cell, z).is_none(), "a flooded vertex is marked");
                }
            }
            assert!(lakes.evaporated() > 0);
        }
    }

    #[test]
    fn a_refresh_lists_every_lake_whose_level_changed_once_in_order() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (w, h) = (16, 14);
        let tree = Arc::new(LakeTree::new(&random_map(&mut rng, w, h)));
        let mut lakes = Lakes::new(tree.clone(), 0.001);
        let levels = |l: &Lakes| l.lakes().into_iter().map(|k| (k.node, k.level)).collect::<Vec<_>>();
        let mut before = levels(&lakes);
        for _ in 0..300 {
            // Pours that mostly stay within a level piece (levelled as they are poured) and some that fill pits.
            for _ in 0..1 + rng.next_u32() % 6 {
                let q = if rng.next_u32() % 5 == 0 { 500 } else { 1 + (rng.next_u32() % 20) as u64 };
                lakes.pour(rng.next_u32() as usize % tree.pits(), q);
            }
            let listed = lakes.refresh();
            assert!(listed.windows(2).all(|p| p[0] < p[1]), "in node order, once each: {listed:?}");
            let after = levels(&lakes);
            for &(node, level) in &after {
                if !before.contains(&(node, level)) {
                    assert!(listed.contains(&node), "lake {node} changed to {level} unlisted: {listed:?}");
                }
            }
            before = after;
        }
    }

    #[test]
    fn hostile_quanta_give_no_panic() {
        let tree = Arc::new(LakeTree::new(&three()));
        for q in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::MIN_POSITIVE, 1e-300, 1e300] {
            let mut lakes = Lakes::new(tree.clone(), q);
            for pit in 0..tree.pits() + 2 {
                lakes.pour(pit, 7);
                // Past u64::MAX in all, the off-map count saturates rather than overflows.
                lakes.pour_many(&[(pit, 1), (pit, u64::MAX / 4)]);
            }
            lakes.refresh();
            lakes.lakes();
        }
    }

    #[test]
    fn pouring_in_batches_is_pouring_one_by_one() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..6 {
            let (m, w, h) = random_sized_map(&mut rng, 12, 11);
            let tree = Arc::new(LakeTree::new(&m));
            let (mut one, mut many) = (Lakes::new(tree.clone(), 0.001), Lakes::new(tree.clone(), 0.001));
            for _ in 0..60 {
                // Mostly small pours (the batch's common case), some large ones, some off the pits' range.
                let pours: Vec<(usize, u64)> = (0..1 + rng.next_u32() % 80)
                    .map(|_| {
                        let q = if rng.next_u32() % 9 == 0 { 400 } else { (rng.next_u32() % 5) as u64 };
                        ((rng.next_u32() as usize) % (tree.pits() + 1), q)
                    })
                    .collect();
                let out: u64 = pours.iter().map(|&(p, q)| one.pour(p, q)).sum();
                assert_eq!(many.pour_many(&pours), out);
                assert_eq!(one.refresh(), many.refresh());
                assert!(one.own_water().eq(many.own_water()));
                assert_eq!((one.stored(), one.off_map()), (many.stored(), many.off_map()));
                assert_eq!(one.lakes(), many.lakes());
                assert_eq!(one.level_bound(), many.level_bound());
                for cell in 0..w * h {
                    assert_eq!(one.maybe_wet(cell), many.maybe_wet(cell), "cell {cell}");
                    assert_eq!(one.at_cell(cell, m.data()[cell]), many.at_cell(cell, m.data()[cell]));
                }
            }
        }
    }

    #[test]
    fn nodata_cells_hold_no_lake_and_the_balance_holds() {
        // A map of nodata alone is refused before any lake is made; half a map of it is outside the map.
        assert!(HeightMap::new(4, 3, vec![1.0; 12], 1.0).unwrap().with_nodata(vec![true; 12]).is_err());
        let mut half = vec![false; 12];
        half[..6].fill(true);
        let data = (0..12).map(|i| (i % 5) as f32).collect();
        let m = HeightMap::new(4, 3, data, 1.0).unwrap().with_nodata(half).unwrap();
        let tree = Arc::new(LakeTree::new(&m));
        let mut lakes = Lakes::new(tree.clone(), 0.01);
        let pours: Vec<(usize, u64)> = (0..tree.pits() + 1).map(|p| (p, 30)).collect();
        let out = lakes.pour_many(&pours);
        lakes.refresh();
        assert_eq!(lakes.stored() + out, 30 * pours.len() as u64, "the balance holds");
        for cell in 0..6 {
            assert!(lakes.at_cell(cell, 0.0).is_none() && !lakes.maybe_wet(cell), "nodata cell {cell} is outside");
        }
    }

    #[test]
    fn the_order_of_pouring_does_not_matter() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..8 {
            let (m, w, h) = random_sized_map(&mut rng, 10, 9);
            let tree = Arc::new(LakeTree::new(&m));
            let pits = tree.pits();
            let amounts: Vec<u64> = (0..pits).map(|_| (rng.next_u32() % 3000) as u64).collect();
            let mut once = Lakes::new(tree.clone(), 0.001);
            for (p, &q) in amounts.iter().enumerate() {
                once.pour(p, q);
            }
            once.refresh();
            let mut drip = Lakes::new(tree.clone(), 0.001);
            let mut left = amounts.clone();
            while left.iter().any(|&q| q > 0) {
                let p = (rng.next_u32() as usize) % pits;
                let q = left[p].min(1 + (rng.next_u32() % 50) as u64);
                drip.pour(p, q);
                left[p] -= q;
                if rng.next_u32() % 7 == 0 {
                    drip.refresh();
                }
            }
            drip.refresh();
            assert!(once.own_water().eq(drip.own_water()));
            assert_eq!(once.off_map(), drip.off_map());
            assert_eq!(once.stored() + once.off_map(), amounts.iter().sum::<u64>());
            assert_eq!(once.lakes(), drip.lakes());
            for cell in 0..w * h {
                let z = m.data()[cell];
                assert_eq!(once.at_cell(cell, z), drip.at_cell(cell, z), "cell {cell}");
                for l in [&once, &drip] {
                    assert!(l.maybe_wet(cell) || l.at_cell(cell, z).is_none(), "a flooded vertex is marked");
                }
                if let Some((_, level)) = once.at_cell(cell, z) {
                    assert!(level <= once.level_bound(), "nothing is under water above the bound");
                }
            }
            // Flooded cells lie below their lake's level; dry cells of a lake's basins above it.
            for lake in once.lakes() {
                assert!(lake.volume <= tree.capacity(lake.node) + 1e-9);
                let v = tree.volume_at(lake.node, lake.level);
                assert!((v - lake.volume).abs() <= 0.001 + 1e-9 * v, "level matches the volume: {v} {lake:?}");
            }
            // Every cell of a lake's basins below its level is flooded.
            for lake in once.lakes() {
                let mut count = 0;
                once.for_each_flooded(lake.node, |c| {
                    count += 1;
                    assert_eq!(once.at_cell(c as usize, m.data()[c as usize]).map(|x| x.0), Some(lake.node));
                });
                assert_eq!(count as u64, lake.cells);
            }
        }
    }

    #[test]
    fn a_flat_map_spills_at_once() {
        let m = HeightMap::flat(9, 9, 2.0).unwrap();
        let mut lakes = Lakes::new(Arc::new(LakeTree::new(&m)), 1e-3);
        assert_eq!(lakes.pour(0, 500), 500);
        lakes.refresh();
        assert!(lakes.lakes().is_empty());
    }
}
