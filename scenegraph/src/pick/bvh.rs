//! A BVH over primitive boxes (built by obvhs), with our own conservative traversals: a ray slab test that never
//! rejects a box the ray touches (Ize's rounding bound, exact handling of zero direction components) and box queries.

#![allow(
    unsafe_code,
    reason = "SSE2 lane conversion and prefetch hints in the BVH walk, and an inline traversal stack; each block says why it is sound"
)]

use std::mem::MaybeUninit;
use std::time::Duration;

use glam::{Vec3, Vec3A, Vec4};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;

/// A BVH whose leaves refer to primitives by their index in the box list it was built from.
#[derive(Clone)]
pub(crate) struct PrimitiveBvh {
    bvh: Bvh2,
    /// The same tree with every three levels folded into one node of up to eight children, for SIMD ray traversal.
    wide: Vec<WideNode>,
    /// Depth of the wide tree (bounds the traversal stack).
    wide_depth: usize,
    /// For each binary node, the wide node that has it as a lane ([`EMPTY`]: the root, or folded inside one).
    lane_of: Vec<u32>,
    /// For each wide node, the binary node of each lane ([`EMPTY`]: no lane).
    lanes: Vec<[u32; WIDTH]>,
    /// For each primitive (by its index among the boxes built from), the binary leaf holding it ([`EMPTY`]: left
    /// out, its box was empty or not finite).
    leaf_of: Vec<u32>,
}

/// A lane with no child.
const EMPTY: u32 = u32::MAX;

/// Children of a wide node.
const WIDTH: usize = 8;

/// Eight child boxes in two cache lines: each box is stored as 8-bit offsets from the node's own box corner in
/// power-of-two steps per axis, rounded outward and checked at build time against the exact f32 arithmetic the
/// traversal uses, so a dequantized box always contains the true one and the slab test stays conservative. Each lane
/// is an inner node (`count` 0, `child` its index), a leaf (`count` primitives from slot `child`) or empty.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct WideNode {
    origin: [f32; 3],
    /// Biased exponents (`e + 127`) of the step per axis.
    step: [u8; 3],
    lo: [[u8; WIDTH]; 3],
    hi: [[u8; WIDTH]; 3],
    count: [u8; WIDTH],
    child: [u32; WIDTH],
}

/// `count` of an empty lane.
const EMPTY_LANE: u8 = u8::MAX;

const _: () = assert!(std::mem::size_of::<WideNode>() == 128);

impl WideNode {
    const NONE: WideNode = WideNode {
        origin: [0.0; 3],
        step: [127; 3],
        lo: [[0; WIDTH]; 3],
        hi: [[0; WIDTH]; 3],
        count: [EMPTY_LANE; WIDTH],
        child: [0; WIDTH],
    };

    /// Quantizes up to [`WIDTH`] boxes (with their lane's child and count).
    fn new(lanes: &[(Aabb, u32, u8)]) -> Self {
        let mut n = WideNode::NONE;
        let mut union = Aabb::empty();
        for (b, _, _) in lanes {
            union = union.union(b);
        }
        for axis in 0..3 {
            let (lo, hi) = (union.min[axis], union.max[axis]);
            if !(lo.is_finite() && hi.is_finite()) {
                // Non-finite coordinates: every lane spans [−MAX, +∞].
                n.origin[axis] = -f32::MAX;
                n.step[axis] = 254;
                for lane in 0..lanes.len() {
                    (n.lo[axis][lane], n.hi[axis][lane]) = (0, u8::MAX);
                }
                continue;
            }
            // The smallest power-of-two step (a normal float) spanning the extent in 254 steps, then larger ones
            // until every lane's rounded-out box, dequantized exactly as the traversal does, holds the true box.
            let mut e: i32 = if hi > lo { ((hi - lo) / 254.0).log2().ceil() as i32 } else { -126 };
            e = e.clamp(-126, 127);
            loop {
                let step = step_of((e + 127) as u8);
                let deq = |q: u8| q as f32 * step + lo;
                let mut ok = true;
                for (lane, (b, _, _)) in lanes.iter().enumerate() {
                    let (blo, bhi) = (b.min[axis], b.max[axis]);
                    if !(blo.is_finite() && bhi.is_finite()) {
                        (n.lo[axis][lane], n.hi[axis][lane]) = (0, u8::MAX); // an empty box: never reached
                        continue;
                    }
                    let mut qlo = ((blo - lo) / step).floor().clamp(0.0, 255.0) as u8;
                    while qlo > 0 && deq(qlo) > blo {
                        qlo -= 1;
                    }
                    let mut qhi = ((bhi - lo) / step).ceil().clamp(0.0, 255.0) as u8;
                    while qhi < u8::MAX && deq(qhi) < bhi {
                        qhi += 1;
                    }
                    ok &= deq(qlo) <= blo && deq(qhi) >= bhi;
                    (n.lo[axis][lane], n.hi[axis][lane]) = (qlo, qhi);
                }
                if ok || e == 127 {
                    break;
                }
                e += 1;
            }
            n.origin[axis] = lo;
            n.step[axis] = (e + 127) as u8;
        }
        for (lane, &(_, child, count)) in lanes.iter().enumerate() {
            n.child[lane] = child;
            n.count[lane] = count;
        }
        n
    }

    /// The lane's primitive count (0 for an inner node), or [`EMPTY`].
    #[inline(always)]
    fn lane_count(&self, lane: usize) -> u32 {
        match self.count[lane] {
            EMPTY_LANE => EMPTY,
            c => c as u32,
        }
    }
}

/// The step `2^(biased − 127)`, exactly.
#[inline(always)]
fn step_of(biased: u8) -> f32 {
    f32::from_bits((biased.max(1) as u32) << 23)
}

/// Four 8-bit lane offsets (lanes `4h .. 4h + 4`) as floats (exact: every u8 is a float).
#[inline(always)]
fn lanes_f32(q: &[u8; WIDTH], h: usize) -> Vec4 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            _mm_cvtepi32_ps, _mm_cvtsi32_si128, _mm_setzero_si128, _mm_unpacklo_epi8, _mm_unpacklo_epi16,
        };
        let word = i32::from_le_bytes([q[4 * h], q[4 * h + 1], q[4 * h + 2], q[4 * h + 3]]);
        // SAFETY: SSE2 is part of the x86_64 baseline; these only move and convert register values.
        unsafe {
            let zero = _mm_setzero_si128();
            let bytes = _mm_cvtsi32_si128(word);
            let ints = _mm_unpacklo_epi16(_mm_unpacklo_epi8(bytes, zero), zero);
            Vec4::from(_mm_cvtepi32_ps(ints))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    Vec4::new(q[4 * h] as f32, q[4 * h + 1] as f32, q[4 * h + 2] as f32, q[4 * h + 3] as f32)
}

/// A ray prepared for four boxes at once, with the same conservative rules as [`SlabRay`].
struct SlabRayWide {
    origin: [Vec4; 3],
    inv: [Vec4; 3],
    zero: [bool; 3],
    /// Whether the ray moves down the axis, so that it enters a slab at its upper plane.
    enters_high: [bool; 3],
}

impl SlabRayWide {
    fn new(r: &SlabRay) -> Self {
        let o = r.origin;
        let i = r.inv;
        Self {
            origin: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: [Vec4::splat(i.x), Vec4::splat(i.y), Vec4::splat(i.z)],
            zero: [r.zero.test(0), r.zero.test(1), r.zero.test(2)],
            enters_high: [i.x < 0.0, i.y < 0.0, i.z < 0.0],
        }
    }

    /// Entry parameters of the eight boxes (two halves of four), and a bit mask of those the ray enters.
    #[inline(always)]
    fn entry(&self, n: &WideNode, t_min: f32, t_max: f32) -> ([Vec4; 2], u32) {
        let mut near = [Vec4::splat(t_min); 2];
        let mut far = [Vec4::splat(t_max); 2];
        for k in 0..3 {
            // The same f32 operations as `WideNode::new` checked: q · step + origin.
            let step = Vec4::splat(step_of(n.step[k]));
            let origin = Vec4::splat(n.origin[k]);
            if self.zero[k] {
                for (h, far) in far.iter_mut().enumerate() {
                    let lo = lanes_f32(&n.lo[k], h) * step + origin;
                    let hi = lanes_f32(&n.hi[k], h) * step + origin;
                    let inside = self.origin[k].cmpge(lo) & self.origin[k].cmple(hi);
                    *far = Vec4::select(inside, *far, Vec4::NEG_INFINITY);
                }
            } else {
                // The entry plane is known from the direction's sign (rounding is monotonic, so no min/max).
                let (qn, qf) = if self.enters_high[k] { (&n.hi[k], &n.lo[k]) } else { (&n.lo[k], &n.hi[k]) };
                for h in 0..2 {
                    let enter = lanes_f32(qn, h) * step + origin;
                    let leave = lanes_f32(qf, h) * step + origin;
                    near[h] = near[h].max((enter - self.origin[k]) * self.inv[k]);
                    far[h] = far[h].min((leave - self.origin[k]) * self.inv[k] * SLAB_GROWTH);
                }
            }
        }
        let mask = near[0].cmple(far[0]).bitmask() | near[1].cmple(far[1]).bitmask() << 4;
        (near, mask)
    }
}

/// 1 + 2·γ(3) with γ(n) = nε/(1 − nε): Ize's bound on the rounding of a slab test.
const SLAB_GROWTH: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A ray prepared for slab tests.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlabRay {
    origin: Vec3A,
    inv: Vec3A,
    zero: glam::BVec3A,
}

impl SlabRay {
    pub(crate) fn new(origin: Vec3, dir: Vec3) -> Self {
        let dir = Vec3A::from(dir);
        Self { origin: origin.into(), inv: dir.recip(), zero: dir.cmpeq(Vec3A::ZERO) }
    }

    /// The entry parameter into `[lo, hi]` within `[t_min, t_max]`, conservatively: a box the exact ray touches is
    /// never rejected. An axis the ray does not move along only asks whether the origin lies in the slab (no
    /// `0 × ∞`).
    #[inline(always)]
    pub(crate) fn entry(&self, lo: Vec3A, hi: Vec3A, t_min: f32, t_max: f32) -> Option<f32> {
        let a = (lo - self.origin) * self.inv;
        let b = (hi - self.origin) * self.inv;
        let inside = self.origin.cmpge(lo) & self.origin.cmple(hi);
        let near = Vec3A::select(self.zero, Vec3A::select(inside, Vec3A::NEG_INFINITY, Vec3A::INFINITY), a.min(b));
        let far = Vec3A::select(
            self.zero,
            Vec3A::select(inside, Vec3A::INFINITY, Vec3A::NEG_INFINITY),
            a.max(b) * SLAB_GROWTH,
        );
        let tn = near.max_element().max(t_min);
        let tf = far.min_element().min(t_max);
        (tn <= tf).then_some(tn)
    }
}

impl PrimitiveBvh {
    /// Builds over the boxes (one per primitive). A box that is empty or not finite (a primitive with a NaN or
    /// infinite corner) is left out: such a primitive can be hit by nothing, and the builder needs finite boxes.
    pub(crate) fn build(boxes: &[Aabb]) -> Self {
        let kept: Vec<u32> = (0..boxes.len() as u32)
            .filter(|&i| {
                let b = &boxes[i as usize];
                b.min.is_finite() && b.max.is_finite() && b.min.cmple(b.max).all()
            })
            .collect();
        if kept.is_empty() {
            return Self {
                bvh: Bvh2::default(),
                wide: Vec::new(),
                wide_depth: 0,
                lane_of: Vec::new(),
                lanes: Vec::new(),
                leaf_of: vec![EMPTY; boxes.len()],
            };
        }
        let mut t = Duration::ZERO;
        let params = BvhBuildParams { max_prims_per_leaf: 4, ..BvhBuildParams::fast_build() };
        // The builder's centres and Morton scale overflow f32 for boxes beyond a quarter of f32::MAX (and then index
        // out of bounds): such trees are built on the boxes scaled by 2⁻⁸, which orders them the same, and refitted.
        let far = kept
            .iter()
            .any(|&i| boxes[i as usize].min.abs().max(boxes[i as usize].max.abs()).max_element() > f32::MAX / 4.0);
        let mut bvh = if kept.len() == boxes.len() && !far {
            build_bvh2(boxes, params, &mut t)
        } else {
            let shrink = if far { 1.0 / 256.0 } else { 1.0 };
            let subset: Vec<Aabb> = kept
                .iter()
                .map(|&i| Aabb::new(boxes[i as usize].min * shrink, boxes[i as usize].max * shrink))
                .collect();
            let mut bvh = build_bvh2(&subset, params, &mut t);
            // Slots name primitives by their index among all the boxes.
            for p in &mut bvh.primitive_indices {
                *p = kept[*p as usize];
            }
            bvh.primitives_to_nodes.clear();
            bvh
        };
        bvh.init_parents_if_uninit();
        let mut leaf_of = vec![EMPTY; boxes.len()];
        for (id, node) in bvh.nodes.iter().enumerate() {
            if node.is_leaf() {
                for slot in node.first_index..node.first_index + node.prim_count {
                    leaf_of[bvh.primitive_indices[slot as usize] as usize] = id as u32;
                }
            }
        }
        let mut me = Self { bvh, wide: Vec::new(), wide_depth: 0, lane_of: Vec::new(), lanes: Vec::new(), leaf_of };
        if far {
            me.refit(boxes);
        } else {
            me.fold();
        }
        me
    }

    /// Derives the wide form from the binary tree (same leaves; boxes quantized outward).
    fn fold(&mut self) {
        self.wide.clear();
        self.lanes.clear();
        let nodes = &self.bvh.nodes;
        self.lane_of.clear();
        self.lane_of.resize(nodes.len(), EMPTY);
        if nodes.is_empty() || nodes[0].is_leaf() {
            return;
        }
        let mut work = vec![(0u32, 0usize, 1usize)];
        self.wide_depth = 0;
        self.wide.push(WideNode::NONE);
        self.lanes.push([EMPTY; WIDTH]);
        while let Some((b2, slot, depth)) = work.pop() {
            self.wide_depth = self.wide_depth.max(depth);
            // Up to WIDTH descendants: open the largest inner child until there are WIDTH.
            let n = &nodes[b2 as usize];
            let mut kids = vec![n.first_index, n.first_index + 1];
            while kids.len() < WIDTH {
                let Some(pos) = kids
                    .iter()
                    .enumerate()
                    .filter(|(_, k)| !nodes[**k as usize].is_leaf())
                    .max_by(|a, b| {
                        nodes[*a.1 as usize].aabb().half_area().total_cmp(&nodes[*b.1 as usize].aabb().half_area())
                    })
                    .map(|(i, _)| i)
                else {
                    break;
                };
                let k = kids.swap_remove(pos);
                kids.push(nodes[k as usize].first_index);
                kids.push(nodes[k as usize].first_index + 1);
            }
            let mut lanes = Vec::with_capacity(WIDTH);
            for (lane, &k) in kids.iter().enumerate() {
                let c = &nodes[k as usize];
                self.lane_of[k as usize] = slot as u32;
                self.lanes[slot][lane] = k;
                if c.is_leaf() {
                    // Leaves hold at most max_prims_per_leaf (≤ 8) primitives.
                    lanes.push((*c.aabb(), c.first_index, c.prim_count.min(EMPTY_LANE as u32 - 1) as u8));
                } else {
                    let idx = self.wide.len();
                    self.wide.push(WideNode::NONE);
                    self.lanes.push([EMPTY; WIDTH]);
                    lanes.push((*c.aabb(), idx as u32, 0));
                    work.push((k, idx, depth + 1));
                }
            }
            self.wide[slot] = WideNode::new(&lanes);
        }
    }

    /// The original primitive index of each slot, in BVH order: leaves cover consecutive slots.
    pub(crate) fn slot_primitives(&self) -> &[u32] {
        &self.bvh.primitive_indices
    }

    /// The slot (in BVH order) of a primitive, if it is in the tree.
    pub(crate) fn slot_of(&self, p: u32) -> Option<usize> {
        let leaf = *self.leaf_of.get(p as usize).filter(|l| **l != EMPTY)?;
        let node = &self.bvh.nodes[leaf as usize];
        (node.first_index..node.first_index + node.prim_count)
            .find(|&slot| self.bvh.primitive_indices[slot as usize] == p)
            .map(|slot| slot as usize)
    }

    /// Refits to moved primitives (same count and order): leaf boxes are recomputed, inner ones merged upward.
    pub(crate) fn refit(&mut self, boxes: &[Aabb]) {
        for node in &mut self.bvh.nodes {
            if node.is_leaf() {
                let mut b = Aabb::empty();
                for i in node.first_index..node.first_index + node.prim_count {
                    b = b.union(&boxes[self.bvh.primitive_indices[i as usize] as usize]);
                }
                node.set_aabb(b);
            }
        }
        self.bvh.refit_all();
        self.fold();
    }

    /// Refits after the primitives `moved` (indices among the boxes built from) changed their boxes, `box_of`
    /// giving each primitive's box now: only their leaves, the binary nodes above them and the wide nodes with
    /// those as lanes are recomputed, so the cost grows with what moved, not with the tree. Returns false, having
    /// changed nothing, when a moved primitive is not in the tree or its box became empty or not finite: rebuild
    /// then.
    pub(crate) fn refit_primitives(&mut self, moved: &[u32], box_of: impl Fn(u32) -> Aabb) -> bool {
        let usable = |b: &Aabb| b.min.is_finite() && b.max.is_finite() && b.min.cmple(b.max).all();
        let mut leaves = Vec::with_capacity(moved.len());
        for &p in moved {
            match self.leaf_of.get(p as usize) {
                Some(&leaf) if leaf != EMPTY && usable(&box_of(p)) => leaves.push(leaf),
                _ => return false,
            }
        }
        leaves.sort_unstable();
        leaves.dedup();
        let mut wide_dirty = Vec::new();
        for &leaf in &leaves {
            let node = &self.bvh.nodes[leaf as usize];
            let mut b = Aabb::empty();
            for slot in node.first_index..node.first_index + node.prim_count {
                b = b.union(&box_of(self.bvh.primitive_indices[slot as usize]));
            }
            self.bvh.nodes[leaf as usize].set_aabb(b);
        }
        // Each leaf's whole chain to the root: chains that meet are recomputed again above the meeting point,
        // after both children are current.
        for &leaf in &leaves {
            let mut index = leaf as usize;
            loop {
                let node = &self.bvh.nodes[index];
                if !node.is_leaf() {
                    let first = *self.bvh.nodes[node.first_index as usize].aabb();
                    let second = *self.bvh.nodes[node.first_index as usize + 1].aabb();
                    self.bvh.nodes[index].set_aabb(first.union(&second));
                }
                if let Some(&w) = self.lane_of.get(index)
                    && w != EMPTY
                {
                    wide_dirty.push(w);
                }
                if index == 0 {
                    break;
                }
                index = self.bvh.parents[index] as usize;
            }
        }
        wide_dirty.sort_unstable();
        wide_dirty.dedup();
        for w in wide_dirty {
            let (node, kids) = (&self.wide[w as usize], &self.lanes[w as usize]);
            let lanes: Vec<(Aabb, u32, u8)> = kids
                .iter()
                .take_while(|k| **k != EMPTY)
                .enumerate()
                .map(|(lane, &k)| (*self.bvh.nodes[k as usize].aabb(), node.child[lane], node.count[lane]))
                .collect();
            self.wide[w as usize] = WideNode::new(&lanes);
        }
        true
    }

    /// Visits the primitives whose leaf boxes the ray enters within `[t_min, *t_max]`, nearer boxes first, by their
    /// slot in BVH order (see [`slot_primitives`](Self::slot_primitives)); the visitor may shrink `*t_max` (closest
    /// hit) or return `false` to stop. Walks the wide form, four child boxes per SIMD test.
    pub(crate) fn ray(
        &self,
        ray: &SlabRay,
        t_min: f32,
        t_max: &mut f32,
        prefetch_leaf: impl Fn(usize, usize),
        mut visit: impl FnMut(usize, &mut f32) -> bool,
    ) {
        if self.bvh.nodes.is_empty() {
            return;
        }
        let root = &self.bvh.nodes[0];
        if root.is_leaf() {
            if ray.entry(root.aabb().min, root.aabb().max, t_min, *t_max).is_some() {
                for p in root.first_index..root.first_index + root.prim_count {
                    if !visit(p as usize, t_max) {
                        return;
                    }
                }
            }
            return;
        }
        let wide = SlabRayWide::new(ray);
        let mut stack = Stack::new((WIDTH - 1) * self.wide_depth + 1);
        stack.push((0, 0, t_min));
        while let Some((index, count, t_entry)) = stack.pop() {
            if t_entry > *t_max {
                continue;
            }
            if count > 0 {
                for p in index..index + count {
                    if !visit(p as usize, t_max) {
                        return;
                    }
                }
                continue;
            }
            let node = &self.wide[index as usize];
            let (t, hit) = wide.entry(node, t_min, *t_max);
            let t = [t[0].to_array(), t[1].to_array()];
            // Collect the hit lanes sorted nearest first (insertion sort of at most eight), then push them farthest
            // first so the nearest comes off the stack next.
            let mut lanes: [(f32, usize); WIDTH] = [(0.0, 0); WIDTH];
            let mut n = 0;
            let mut bits = hit;
            while bits != 0 {
                let k = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if node.lane_count(k) == EMPTY {
                    continue;
                }
                let tk = t[k / 4][k % 4];
                let mut j = n;
                while j > 0 && lanes[j - 1].0 > tk {
                    lanes[j] = lanes[j - 1];
                    j -= 1;
                }
                lanes[j] = (tk, k);
                n += 1;
            }
            for &(tk, k) in lanes[..n].iter().rev() {
                let count = node.lane_count(k);
                // Start fetching every child the ray enters now, so that their cache misses overlap.
                if count == 0 {
                    prefetch(&self.wide[node.child[k] as usize]);
                } else {
                    prefetch_leaf(node.child[k] as usize, count as usize);
                }
                stack.push((node.child[k], count, tk));
            }
        }
    }

    /// The primitives of every leaf whose box passes `test`.
    pub(crate) fn collect(&self, test: impl FnMut(Vec3, Vec3) -> bool) -> Vec<usize> {
        let mut out = Vec::new();
        self.query(test, |p| {
            out.push(p);
            true
        });
        out
    }

    /// Visits the primitives of every leaf whose box passes `test`; the visitor returns `false` to stop.
    pub(crate) fn query(&self, mut test: impl FnMut(Vec3, Vec3) -> bool, mut visit: impl FnMut(usize) -> bool) {
        let nodes = &self.bvh.nodes;
        if nodes.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            let node = &nodes[i as usize];
            if !test(node.aabb().min.into(), node.aabb().max.into()) {
                continue;
            }
            if node.is_leaf() {
                for p in node.first_index..node.first_index + node.prim_count {
                    if !visit(self.bvh.primitive_indices[p as usize] as usize) {
                        return;
                    }
                }
            } else {
                stack.push(node.first_index);
                stack.push(node.first_index + 1);
            }
        }
    }
}

/// Asks the CPU to bring a node's two cache lines in (a hint; nothing on other architectures).
#[inline(always)]
fn prefetch(node: &WideNode) {
    prefetch_slice(std::slice::from_ref(node));
}

/// Asks the CPU to bring the cache lines of `items` in (a hint; nothing on other architectures).
#[inline(always)]
pub(crate) fn prefetch_slice<T>(items: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let start = items.as_ptr() as *const i8;
        let len = std::mem::size_of_val(items);
        let mut offset = 0;
        while offset < len {
            // SAFETY: prefetching is a hint that never faults, and `start + offset` lies within `items`.
            unsafe { _mm_prefetch(start.add(offset), _MM_HINT_T0) };
            offset += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = items;
}

/// A traversal stack on the call stack for BVHs of ordinary depth, on the heap for deeper ones.
struct Stack {
    /// Entries `..len` are initialized.
    inline: [MaybeUninit<Entry>; INLINE_STACK],
    len: usize,
    heap: Vec<Entry>,
    use_heap: bool,
}

/// A stack entry: child index, primitive count (0 for an inner node), entry parameter.
type Entry = (u32, u32, f32);

/// Entries kept on the call stack (left uninitialized: zeroing them cost as much as a short traversal).
const INLINE_STACK: usize = 128;

impl Stack {
    #[inline(always)]
    fn new(max_len: usize) -> Self {
        Self {
            inline: [MaybeUninit::uninit(); INLINE_STACK],
            len: 0,
            heap: Vec::new(),
            use_heap: max_len > INLINE_STACK,
        }
    }

    #[inline(always)]
    fn push(&mut self, x: Entry) {
        if self.use_heap {
            self.heap.push(x);
        } else {
            // `max_len` bounds the entries ever held at once, so this index is in range.
            self.inline[self.len].write(x);
            self.len += 1;
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        if self.use_heap {
            self.heap.pop()
        } else if self.len == 0 {
            None
        } else {
            self.len -= 1;
            // SAFETY: entries below `len` were written by `push`.
            Some(unsafe { self.inline[self.len].assume_init() })
        }
    }
}

/// The box of some points.
pub(crate) fn aabb_of(points: &[Vec3]) -> Aabb {
    let mut b = Aabb::empty();
    for p in points {
        b.extend(Vec3A::from(*p));
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The box of lane `lane` as the traversal dequantizes it.
    fn dequantized(n: &WideNode, lane: usize) -> ([f32; 3], [f32; 3]) {
        let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
        for k in 0..3 {
            let h = lane / 4;
            let l = lanes_f32(&n.lo[k], h) * Vec4::splat(step_of(n.step[k])) + Vec4::splat(n.origin[k]);
            let u = lanes_f32(&n.hi[k], h) * Vec4::splat(step_of(n.step[k])) + Vec4::splat(n.origin[k]);
            lo[k] = l[lane % 4];
            hi[k] = u[lane % 4];
        }
        (lo, hi)
    }

    #[test]
    fn quantized_boxes_always_hold_the_true_ones() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for case in 0..2000 {
            // Scales from 1e-30 to 1e30, offsets far from the origin, flat and point boxes.
            let scale = 10f32.powi((case % 61) as i32 - 30);
            let offset = (next() - 0.5) * 10f32.powi((case % 13) as i32 * 3 - 18);
            let lanes: Vec<(Aabb, u32, u8)> = (0..1 + case % WIDTH)
                .map(|i| {
                    let a = Vec3A::new(next(), next(), next()) * scale + Vec3A::splat(offset);
                    let flat = if i % 3 == 0 { 0.0 } else { 1.0 };
                    let b = a + Vec3A::new(next(), next() * flat, next()) * scale * 0.3;
                    (Aabb::new(a.min(b), a.max(b)), i as u32, 1)
                })
                .collect();
            let n = WideNode::new(&lanes);
            for (lane, (b, _, _)) in lanes.iter().enumerate() {
                let (lo, hi) = dequantized(&n, lane);
                for k in 0..3 {
                    assert!(
                        lo[k] <= b.min[k] && hi[k] >= b.max[k],
                        "case {case} lane {lane} axis {k}: {lo:?}..{hi:?} vs {b:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn boxes_near_the_f32_range_build_and_are_all_found() {
        // Without scaling, obvhs's PLOC indexes out of bounds on these (centres and extent overflow).
        let mut boxes = vec![
            Aabb::new(Vec3A::splat(-1.0), Vec3A::splat(1.0)),
            Aabb::new(Vec3A::splat(-f32::MAX), Vec3A::splat(f32::MAX)),
            Aabb::new(Vec3A::splat(-3e38), Vec3A::splat(3e38)),
            Aabb::new(Vec3A::new(3e38, -3e38, 0.0), Vec3A::splat(3.4e38)),
            Aabb::new(Vec3A::splat(-f32::MAX), Vec3A::splat(-3e38)),
        ];
        boxes.extend((0..40).map(|k| Aabb::new(Vec3A::splat(k as f32), Vec3A::splat(k as f32 + 0.5))));
        for n in 1..6 {
            assert_eq!(PrimitiveBvh::build(&boxes[..n]).collect(|_, _| true).len(), n);
            // The same flattened onto x = 0 (under a zero scale).
            let flat: Vec<Aabb> = boxes[..n]
                .iter()
                .map(|b| Aabb::new(b.min * Vec3A::new(0.0, 1.0, 1.0), b.max * Vec3A::new(0.0, 1.0, 1.0)))
                .collect();
            assert_eq!(PrimitiveBvh::build(&flat).collect(|_, _| true).len(), n);
        }
        let bvh = PrimitiveBvh::build(&boxes);
        let mut all = bvh.collect(|_, _| true);
        all.sort_unstable();
        assert_eq!(all, (0..boxes.len()).collect::<Vec<_>>());
        let near = |q: Vec3A| {
            let mut hit = bvh.collect(|lo, hi| lo.cmple(q.into()).all() && Vec3::from(q).cmple(hi).all());
            hit.sort_unstable();
            hit
        };
        // Candidates: every box holding the point among them (a leaf may bring its neighbours).
        for q in [Vec3A::splat(10.25), Vec3A::splat(3.2e38), Vec3A::splat(-3.2e38)] {
            let found = near(q);
            for (i, b) in boxes.iter().enumerate() {
                if b.min.cmple(q).all() && q.cmple(b.max).all() {
                    assert!(found.contains(&i), "{q:?}: box {i} not among {found:?}");
                }
            }
        }
        assert!(near(Vec3A::splat(3.2e38)).contains(&3) && !near(Vec3A::splat(3.2e38)).contains(&20));
    }

    #[test]
    fn a_partial_refit_gives_the_tree_a_full_refit_gives() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut boxes: Vec<Aabb> = (0..5000)
            .map(|_| {
                let a = Vec3A::new(next(), next(), next()) * 100.0;
                Aabb::new(a, a + Vec3A::splat(0.5 + next()))
            })
            .collect();
        let mut partial = PrimitiveBvh::build(&boxes);
        for round in 0..5 {
            // A few primitives move far, in one corner or across the scene.
            let moved: Vec<u32> = (0..40).map(|k| ((k * 131 + round * 17) % boxes.len()) as u32).collect();
            for &p in &moved {
                let d = Vec3A::new(next() - 0.5, next() - 0.5, next() - 0.5) * 30.0 * (round + 1) as f32;
                boxes[p as usize] = Aabb::new(boxes[p as usize].min + d, boxes[p as usize].max + d);
            }
            let mut full = partial.clone();
            full.refit(&boxes);
            assert!(partial.refit_primitives(&moved, |p| boxes[p as usize]));
            // The binary tree's boxes are a full refit's; the wide tree keeps its shape (a full refit may fold
            // it anew) with every lane quantized from the current boxes.
            for (a, b) in partial.bvh.nodes.iter().zip(&full.bvh.nodes) {
                assert_eq!(a.aabb(), b.aabb(), "round {round}");
            }
            for (w, node) in partial.wide.iter().enumerate() {
                let lanes: Vec<(Aabb, u32, u8)> = partial.lanes[w]
                    .iter()
                    .take_while(|k| **k != EMPTY)
                    .enumerate()
                    .map(|(lane, &k)| (*partial.bvh.nodes[k as usize].aabb(), node.child[lane], node.count[lane]))
                    .collect();
                assert_eq!(format!("{node:?}"), format!("{:?}", WideNode::new(&lanes)), "round {round}");
            }
            // Rays see the same primitives through both trees.
            for r in 0..50 {
                let origin = Vec3::new(next() * 160.0 - 30.0, next() * 160.0 - 30.0, -50.0);
                let dir = Vec3::new(next() - 0.5, next() - 0.5, 1.0).normalize();
                let ray = SlabRay::new(origin, dir);
                let hits = |t: &PrimitiveBvh| {
                    let mut v = Vec::new();
                    let mut far = f32::INFINITY;
                    t.ray(
                        &ray,
                        0.0,
                        &mut far,
                        |_, _| {},
                        |slot, _| {
                            v.push(t.slot_primitives()[slot]);
                            true
                        },
                    );
                    v.sort_unstable();
                    v
                };
                let exact: Vec<u32> = (0..boxes.len() as u32)
                    .filter(|&p| {
                        let b = &boxes[p as usize];
                        ray.entry(b.min, b.max, 0.0, f32::INFINITY).is_some()
                    })
                    .collect();
                let (got, want) = (hits(&partial), hits(&full));
                assert!(exact.iter().all(|p| got.contains(p)), "round {round} ray {r}: a box the ray meets is missed");
                assert_eq!(!got.is_empty(), !want.is_empty(), "round {round} ray {r}");
            }
        }
        // A primitive whose box became empty cannot be refitted in place.
        boxes[7] = Aabb::empty();
        assert!(!partial.refit_primitives(&[7], |p| boxes[p as usize]));
        assert!(!partial.refit_primitives(&[5000], |_| Aabb::empty()), "an index past the boxes");
    }

    #[test]
    fn non_finite_boxes_quantize_to_everything() {
        let b = Aabb::new(Vec3A::new(f32::NEG_INFINITY, 0.0, 0.0), Vec3A::new(1.0, 1.0, 1.0));
        let n = WideNode::new(&[(b, 0, 1)]);
        let (lo, hi) = dequantized(&n, 0);
        assert_eq!((lo[0], hi[0]), (-f32::MAX, f32::INFINITY));
        assert!(lo[1] <= 0.0 && hi[1] >= 1.0);
    }
}
