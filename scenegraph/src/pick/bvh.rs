//! A BVH over primitive boxes (built by obvhs), with our own conservative traversals: a ray slab test that never
//! rejects a box the ray touches (Ize's rounding bound, exact handling of zero direction components) and box queries.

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
    /// The same tree with every two levels folded into one node of four children, for SIMD ray traversal.
    wide: Vec<Node4>,
    /// Depth of the 4-wide tree (bounds the traversal stack).
    wide_depth: usize,
}

/// A lane with no child.
const EMPTY: u32 = u32::MAX;

/// Four child boxes side by side (structure of arrays), each an inner node (`count` 0, `child` its index) or a leaf
/// (`count` primitives from slot `child`).
#[derive(Clone, Copy, Debug)]
struct Node4 {
    lo: [Vec4; 3],
    hi: [Vec4; 3],
    child: [u32; 4],
    count: [u32; 4],
}

/// A ray prepared for four boxes at once, with the same conservative rules as [`SlabRay`].
struct SlabRay4 {
    origin: [Vec4; 3],
    inv: [Vec4; 3],
    zero: [bool; 3],
}

impl SlabRay4 {
    fn new(r: &SlabRay) -> Self {
        let o = r.origin;
        let i = r.inv;
        Self {
            origin: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: [Vec4::splat(i.x), Vec4::splat(i.y), Vec4::splat(i.z)],
            zero: [r.zero.test(0), r.zero.test(1), r.zero.test(2)],
        }
    }

    /// Entry parameters of the four boxes, and which of them the ray enters.
    #[inline(always)]
    fn entry(&self, n: &Node4, t_min: f32, t_max: f32) -> (Vec4, glam::BVec4A) {
        let mut near = Vec4::splat(t_min);
        let mut far = Vec4::splat(t_max);
        for k in 0..3 {
            if self.zero[k] {
                let inside = self.origin[k].cmpge(n.lo[k]) & self.origin[k].cmple(n.hi[k]);
                far = Vec4::select(inside, far, Vec4::NEG_INFINITY);
            } else {
                let a = (n.lo[k] - self.origin[k]) * self.inv[k];
                let b = (n.hi[k] - self.origin[k]) * self.inv[k];
                near = near.max(a.min(b));
                far = far.min(a.max(b) * SLAB_GROWTH);
            }
        }
        (near, near.cmple(far))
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
    /// Builds over the boxes (one per primitive).
    pub(crate) fn build(boxes: &[Aabb]) -> Self {
        if boxes.is_empty() {
            return Self { bvh: Bvh2::default(), wide: Vec::new(), wide_depth: 0 };
        }
        let mut t = Duration::ZERO;
        let mut bvh =
            build_bvh2(boxes, BvhBuildParams { max_prims_per_leaf: 4, ..BvhBuildParams::fast_build() }, &mut t);
        bvh.init_parents_if_uninit();
        let mut me = Self { bvh, wide: Vec::new(), wide_depth: 0 };
        me.fold();
        me
    }

    /// Derives the 4-wide form from the binary tree (same leaves, same boxes).
    fn fold(&mut self) {
        self.wide.clear();
        let nodes = &self.bvh.nodes;
        if nodes.is_empty() || nodes[0].is_leaf() {
            return;
        }
        let mut work = vec![(0u32, 0usize, 1usize)];
        self.wide_depth = 0;
        self.wide.push(Node4 { lo: [Vec4::ZERO; 3], hi: [Vec4::ZERO; 3], child: [EMPTY; 4], count: [EMPTY; 4] });
        while let Some((b2, slot, depth)) = work.pop() {
            self.wide_depth = self.wide_depth.max(depth);
            // Up to four descendants: open the largest inner child until there are four.
            let n = &nodes[b2 as usize];
            let mut kids = vec![n.first_index, n.first_index + 1];
            while kids.len() < 4 {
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
            let mut w = Node4 {
                lo: [Vec4::splat(f32::INFINITY); 3],
                hi: [Vec4::splat(f32::NEG_INFINITY); 3],
                child: [EMPTY; 4],
                count: [EMPTY; 4],
            };
            for (lane, &k) in kids.iter().enumerate() {
                let c = &nodes[k as usize];
                let b = c.aabb();
                for axis in 0..3 {
                    w.lo[axis][lane] = b.min[axis];
                    w.hi[axis][lane] = b.max[axis];
                }
                if c.is_leaf() {
                    w.child[lane] = c.first_index;
                    w.count[lane] = c.prim_count;
                } else {
                    let idx = self.wide.len();
                    self.wide.push(w);
                    w.child[lane] = idx as u32;
                    w.count[lane] = 0;
                    work.push((k, idx, depth + 1));
                }
            }
            self.wide[slot] = w;
        }
    }

    /// The original primitive index of each slot, in BVH order: leaves cover consecutive slots.
    pub(crate) fn slot_primitives(&self) -> &[u32] {
        &self.bvh.primitive_indices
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

    /// Visits the primitives whose leaf boxes the ray enters within `[t_min, *t_max]`, nearer boxes first, by their
    /// slot in BVH order (see [`slot_primitives`](Self::slot_primitives)); the visitor may shrink `*t_max` (closest
    /// hit) or return `false` to stop. Walks the 4-wide form, four child boxes per SIMD test.
    pub(crate) fn ray(
        &self,
        ray: &SlabRay,
        t_min: f32,
        t_max: &mut f32,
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
        let wide = SlabRay4::new(ray);
        let mut stack = Stack::new(3 * self.wide_depth + 1);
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
            let hit = hit.bitmask();
            let t = t.to_array();
            // Collect the hit lanes sorted nearest first (insertion sort of at most four), then push them farthest
            // first so the nearest comes off the stack next.
            let mut lanes: [(f32, usize); 4] = [(0.0, 0); 4];
            let mut n = 0;
            for (k, &tk) in t.iter().enumerate() {
                if hit & (1 << k) != 0 && node.count[k] != EMPTY {
                    let mut j = n;
                    while j > 0 && lanes[j - 1].0 > tk {
                        lanes[j] = lanes[j - 1];
                        j -= 1;
                    }
                    lanes[j] = (tk, k);
                    n += 1;
                }
            }
            for &(tk, k) in lanes[..n].iter().rev() {
                stack.push((node.child[k], node.count[k], tk));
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

/// A traversal stack on the call stack for BVHs of ordinary depth, on the heap for deeper ones.
struct Stack {
    inline: [(u32, u32, f32); 256],
    len: usize,
    heap: Vec<(u32, u32, f32)>,
    use_heap: bool,
}

impl Stack {
    #[inline(always)]
    fn new(max_len: usize) -> Self {
        Self { inline: [(0, 0, 0.0); 256], len: 0, heap: Vec::new(), use_heap: max_len >= 256 }
    }

    #[inline(always)]
    fn push(&mut self, x: (u32, u32, f32)) {
        if self.use_heap {
            self.heap.push(x);
        } else {
            self.inline[self.len] = x;
            self.len += 1;
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, u32, f32)> {
        if self.use_heap {
            self.heap.pop()
        } else if self.len == 0 {
            None
        } else {
            self.len -= 1;
            Some(self.inline[self.len])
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
