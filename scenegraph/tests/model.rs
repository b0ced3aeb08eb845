//! Property test: random sequences of add / remove / link / detach / set-transform / switch / delete run against the
//! universe and against a plain reference model; after every step the outcomes agree, the universe's own invariant
//! check passes, and the instance list, world transforms and bounds equal the model's naive recomputation.

use glam::{Mat4, Vec3};
use proptest::prelude::*;
use scenegraph::*;

#[derive(Clone, Debug)]
enum Kind {
    Group,
    Branch,
    Tg(Mat4),
    Switch(u8),
    Shared,
    Link(Option<usize>),
    Shape,
}

#[derive(Clone, Debug)]
struct MNode {
    kind: Kind,
    parent: Option<usize>,
    children: Vec<usize>,
    attached: bool,
    alive: bool,
}

#[derive(Default)]
struct Model {
    nodes: Vec<MNode>,
}

impl Model {
    fn is_group(&self, n: usize) -> bool {
        matches!(self.nodes[n].kind, Kind::Group | Kind::Branch | Kind::Tg(_) | Kind::Switch(_) | Kind::Shared)
    }
    fn root(&self, mut n: usize) -> usize {
        while let Some(p) = self.nodes[n].parent {
            n = p;
        }
        n
    }
    fn reaches(&self, top: usize, target: usize) -> bool {
        let mut stack = vec![top];
        let mut guard = 0;
        while let Some(n) = stack.pop() {
            guard += 1;
            assert!(guard < 100_000, "model cycle");
            if let Kind::Link(Some(sg)) = self.nodes[n].kind {
                if sg == target {
                    return true;
                }
                stack.push(sg);
            }
            stack.extend(self.nodes[n].children.iter().copied());
        }
        false
    }
    fn live(&self, n: usize) -> bool {
        let mut stack: Vec<usize> =
            (0..self.nodes.len()).filter(|&i| self.nodes[i].alive && self.nodes[i].attached).collect();
        let mut seen = vec![false; self.nodes.len()];
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut seen[x], true) {
                continue;
            }
            stack.extend(self.nodes[x].children.iter().copied());
            if let Kind::Link(Some(sg)) = self.nodes[x].kind {
                stack.push(sg);
            }
        }
        seen[n]
    }
    fn links_to(&self, sg: usize) -> usize {
        self.nodes.iter().filter(|m| m.alive && matches!(m.kind, Kind::Link(Some(s)) if s == sg)).count()
    }
    /// Bounds in the node's local frame, naively.
    fn bounds(&self, n: usize) -> BoundingBox {
        let node = &self.nodes[n];
        let union =
            |ids: &mut dyn Iterator<Item = usize>| ids.fold(BoundingBox::EMPTY, |b, c| b.combined(&self.bounds(c)));
        match &node.kind {
            Kind::Shape => BoundingBox::new(Vec3::splat(-1.0), Vec3::splat(1.0)).unwrap(),
            Kind::Group | Kind::Branch | Kind::Shared => union(&mut node.children.iter().copied()),
            Kind::Switch(mask) => union(
                &mut node.children.iter().enumerate().filter(|(i, _)| *i < 3 && mask & (1 << i) != 0).map(|(_, c)| *c),
            ),
            Kind::Tg(m) => union(&mut node.children.iter().copied()).transformed(m),
            Kind::Link(Some(sg)) => self.bounds(*sg),
            Kind::Link(None) => BoundingBox::EMPTY,
        }
    }
    fn walk(&self, n: usize, m: Mat4, links: &mut Vec<usize>, out: &mut Vec<(usize, Vec<usize>, Mat4)>) {
        let node = &self.nodes[n];
        match &node.kind {
            Kind::Shape => out.push((n, links.clone(), m)),
            Kind::Link(Some(sg)) => {
                links.push(n);
                self.walk(*sg, m, links, out);
                links.pop();
            }
            Kind::Link(None) => {}
            Kind::Switch(mask) => {
                for (i, c) in node.children.iter().enumerate() {
                    if i < 3 && mask & (1 << i) != 0 {
                        self.walk(*c, m, links, out);
                    }
                }
            }
            Kind::Tg(t) => {
                for c in &node.children {
                    self.walk(*c, m * *t, links, out);
                }
            }
            _ => {
                for c in &node.children {
                    self.walk(*c, m, links, out);
                }
            }
        }
    }
}

#[derive(Default)]
struct World {
    model: ModelWithOrder,
    u: VirtualUniverse,
    ids: Vec<NodeId>,
    cube: Option<GeometryId>,
}

#[derive(Default)]
struct ModelWithOrder {
    inner: Model,
    attach_order: Vec<usize>,
}

impl ModelWithOrder {
    /// Shape instances in drawing order: (shape, links, world).
    fn instances(&self) -> Vec<(usize, Vec<usize>, Mat4)> {
        let mut out = Vec::new();
        for &r in &self.attach_order {
            self.inner.walk(r, Mat4::IDENTITY, &mut Vec::new(), &mut out);
        }
        out
    }
}

impl std::ops::Deref for ModelWithOrder {
    type Target = Model;
    fn deref(&self) -> &Model {
        &self.inner
    }
}
impl std::ops::DerefMut for ModelWithOrder {
    fn deref_mut(&mut self) -> &mut Model {
        &mut self.inner
    }
}

#[derive(Clone, Debug)]
enum Op {
    New(u8, f32),
    Add(usize, usize),
    Remove(usize, usize),
    SetLink(usize, Option<usize>),
    Attach(usize),
    Detach(usize),
    SetTransform(usize, f32, f32),
    SetSwitch(usize, u8),
    Delete(usize),
    Build(f32),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => (0u8..7, -3.0f32..3.0).prop_map(|(k, a)| Op::New(k, a)),
        8 => (0usize..64, 0usize..64).prop_map(|(p, c)| Op::Add(p, c)),
        1 => (0usize..64, 0usize..4).prop_map(|(p, i)| Op::Remove(p, i)),
        1 => (0usize..64, proptest::option::of(0usize..64)).prop_map(|(l, s)| Op::SetLink(l, s)),
        1 => (0usize..64).prop_map(Op::Attach),
        1 => (0usize..64).prop_map(Op::Detach),
        2 => (0usize..64, -3.0f32..3.0, -5.0f32..5.0).prop_map(|(n, a, t)| Op::SetTransform(n, a, t)),
        1 => (0usize..64, 0u8..8).prop_map(|(n, m)| Op::SetSwitch(n, m)),
        1 => (0usize..64).prop_map(Op::Delete),
        1 => (-1.0f32..1.0).prop_map(Op::Build),
        1 => (0usize..64, 0usize..64).prop_map(|(p, c)| Op::Add(p, c)),
    ]
}

fn tg_matrix(angle: f32, tx: f32) -> Mat4 {
    Mat4::from_rotation_y(angle) * Mat4::from_translation(Vec3::new(tx, 0.0, 0.0))
}

fn mask_vec(m: u8) -> WhichChild {
    WhichChild::Mask((0..3).map(|i| m & (1 << i) != 0).collect())
}

impl World {
    /// Node `i` (mod count) among those of a kind; one in eight picks any node, dead ones included, to exercise
    /// refusals and stale handles.
    fn pick_where(&self, i: usize, want: impl Fn(&Kind) -> bool) -> Option<usize> {
        if self.ids.is_empty() {
            return None;
        }
        if i % 8 == 7 {
            return Some((i / 8) % self.ids.len());
        }
        let cands: Vec<usize> =
            (0..self.ids.len()).filter(|&k| self.model.nodes[k].alive && want(&self.model.nodes[k].kind)).collect();
        if cands.is_empty() { Some(i % self.ids.len()) } else { Some(cands[i % cands.len()]) }
    }

    fn pick(&self, i: usize) -> Option<usize> {
        self.pick_where(i, |_| true)
    }

    /// Applies an op to both; returns (model says ok, universe said ok).
    fn apply(&mut self, op: &Op) -> (bool, bool) {
        let u = &mut self.u;
        match *op {
            Op::New(k, a) => {
                let (kind, id) = match k {
                    0 => (Kind::Group, u.new_group()),
                    1 => (Kind::Branch, u.new_branch_group()),
                    2 => (
                        Kind::Tg(tg_matrix(a, a)),
                        u.new_transform_group(Transform3D::from_mat4(tg_matrix(a, a)).unwrap()),
                    ),
                    3 => (Kind::Switch(5), u.new_switch(mask_vec(5))),
                    4 => (Kind::Shared, u.new_shared_group()),
                    5 => (Kind::Link(None), u.new_link(None).unwrap()),
                    _ => {
                        let g = *self.cube.get_or_insert_with(|| u.add_geometry(color_cube(1.0)));
                        (Kind::Shape, u.new_shape(&[g], None).unwrap())
                    }
                };
                u.set_all_capabilities(id).unwrap();
                self.ids.push(id);
                self.model.nodes.push(MNode { kind, parent: None, children: vec![], attached: false, alive: true });
                (true, true)
            }
            Op::Add(p, c) => {
                let (Some(p), Some(c)) = (
                    self.pick_where(p, |k| {
                        matches!(k, Kind::Group | Kind::Branch | Kind::Tg(_) | Kind::Switch(_) | Kind::Shared)
                    }),
                    self.pick(c),
                ) else {
                    return (false, false);
                };
                self.add_abs(p, c)
            }
            Op::Build(a) => {
                // A small ready-made branch: BG → TG → (Switch → 3 shapes, Link → SG → TG → shape), maybe attached.
                let base = self.ids.len();
                for k in [1u8, 2, 3, 6, 6, 6, 4, 2, 6, 5] {
                    self.apply(&Op::New(k, a));
                }
                let (bg, tg, sw, sg, itg, sh, link) =
                    (base, base + 1, base + 2, base + 6, base + 7, base + 8, base + 9);
                let mut ok = true;
                for (p, c) in [
                    (bg, tg),
                    (tg, sw),
                    (sw, base + 3),
                    (sw, base + 4),
                    (sw, base + 5),
                    (sg, itg),
                    (itg, sh),
                    (tg, link),
                ] {
                    let (m, r) = self.add_abs(p, c);
                    ok &= m && r;
                }
                let link_real = self.u.set_link_target(self.ids[link], Some(self.ids[sg])).is_ok();
                self.model.nodes[link].kind = Kind::Link(Some(sg));
                if a > 0.0 {
                    ok &= self.u.add_branch_graph(self.u.default_locale(), self.ids[bg]).is_ok();
                    self.model.nodes[bg].attached = true;
                    self.model.attach_order.push(bg);
                }
                (true, ok && link_real)
            }
            Op::Remove(p, i) => {
                let Some(p) = self.pick_where(p, |k| {
                    matches!(k, Kind::Group | Kind::Branch | Kind::Tg(_) | Kind::Switch(_) | Kind::Shared)
                }) else {
                    return (false, false);
                };
                let m = &self.model;
                let ok = m.nodes[p].alive
                    && m.is_group(p)
                    && i < m.nodes[p].children.len()
                    && (!m.live(p) || matches!(m.nodes[m.nodes[p].children[i]].kind, Kind::Branch));
                let real = self.u.remove_child(self.ids[p], i).is_ok();
                if ok {
                    let c = self.model.nodes[p].children.remove(i);
                    self.model.nodes[c].parent = None;
                }
                (ok, real)
            }
            Op::SetLink(l, s) => {
                let Some(l) = self.pick_where(l, |k| matches!(k, Kind::Link(_))) else { return (false, false) };
                let s = s.and_then(|s| self.pick_where(s, |k| matches!(k, Kind::Shared)));
                let m = &self.model;
                let root = m.root(l);
                let ok = m.nodes[l].alive
                    && matches!(m.nodes[l].kind, Kind::Link(_))
                    && s.is_none_or(|s| {
                        m.nodes[s].alive
                            && matches!(m.nodes[s].kind, Kind::Shared)
                            && !(matches!(m.nodes[root].kind, Kind::Shared) && (s == root || m.reaches(s, root)))
                    });
                let real = self.u.set_link_target(self.ids[l], s.map(|s| self.ids[s])).is_ok();
                if ok {
                    self.model.nodes[l].kind = Kind::Link(s);
                }
                (ok, real)
            }
            Op::Attach(b) => {
                let Some(b) = self.pick_where(b, |k| matches!(k, Kind::Branch)) else { return (false, false) };
                let m = &self.model;
                let ok = m.nodes[b].alive
                    && matches!(m.nodes[b].kind, Kind::Branch)
                    && m.nodes[b].parent.is_none()
                    && !m.nodes[b].attached;
                let real = self.u.add_branch_graph(self.u.default_locale(), self.ids[b]).is_ok();
                if ok {
                    self.model.nodes[b].attached = true;
                    self.model.attach_order.push(b);
                }
                (ok, real)
            }
            Op::Detach(b) => {
                let Some(b) = self.pick_where(b, |k| matches!(k, Kind::Branch)) else { return (false, false) };
                let ok = self.model.nodes[b].alive && matches!(self.model.nodes[b].kind, Kind::Branch);
                let real = self.u.detach(self.ids[b]).is_ok();
                if ok {
                    self.model_detach(b);
                }
                (ok, real)
            }
            Op::SetTransform(n, a, t) => {
                let Some(n) = self.pick_where(n, |k| matches!(k, Kind::Tg(_))) else { return (false, false) };
                let ok = self.model.nodes[n].alive && matches!(self.model.nodes[n].kind, Kind::Tg(_));
                let real = self.u.set_transform(self.ids[n], Transform3D::from_mat4(tg_matrix(a, t)).unwrap()).is_ok();
                if ok {
                    self.model.nodes[n].kind = Kind::Tg(tg_matrix(a, t));
                }
                (ok, real)
            }
            Op::SetSwitch(n, mask) => {
                let Some(n) = self.pick_where(n, |k| matches!(k, Kind::Switch(_))) else { return (false, false) };
                let ok = self.model.nodes[n].alive && matches!(self.model.nodes[n].kind, Kind::Switch(_));
                let real = self.u.set_which_child(self.ids[n], mask_vec(mask)).is_ok();
                if ok {
                    self.model.nodes[n].kind = Kind::Switch(mask);
                }
                (ok, real)
            }
            Op::Delete(n) => {
                let Some(n) = self.pick(n) else { return (false, false) };
                let m = &self.model;
                let ok = m.nodes[n].alive
                    && !(matches!(m.nodes[n].kind, Kind::Shared) && m.links_to(n) > 0)
                    && m.nodes[n].parent.is_none_or(|p| !m.live(p) || matches!(m.nodes[n].kind, Kind::Branch));
                let real = self.u.delete_subgraph(self.ids[n]).is_ok();
                if ok {
                    self.model_detach(n);
                    let mut stack = vec![n];
                    while let Some(x) = stack.pop() {
                        self.model.nodes[x].alive = false;
                        stack.extend(self.model.nodes[x].children.clone());
                    }
                    // Links deleted with the subtree no longer count; Links elsewhere to a deleted
                    // SharedGroup cannot exist (deleting one with Links is refused).
                }
                (ok, real)
            }
        }
    }

    fn add_abs(&mut self, p: usize, c: usize) -> (bool, bool) {
        let m = &self.model;
        let ok = m.nodes[p].alive
            && m.nodes[c].alive
            && m.is_group(p)
            && m.nodes[c].parent.is_none()
            && !m.nodes[c].attached
            && !matches!(m.nodes[c].kind, Kind::Shared)
            && m.root(p) != c
            && (!m.live(p) || matches!(m.nodes[c].kind, Kind::Branch))
            && (!matches!(m.nodes[m.root(p)].kind, Kind::Shared) || !m.reaches(c, m.root(p)));
        let real = self.u.add_child(self.ids[p], self.ids[c]).is_ok();
        if ok {
            self.model.nodes[p].children.push(c);
            self.model.nodes[c].parent = Some(p);
        }
        (ok, real)
    }

    fn model_detach(&mut self, b: usize) {
        if let Some(p) = self.model.nodes[b].parent.take() {
            self.model.nodes[p].children.retain(|c| *c != b);
        }
        if self.model.nodes[b].attached {
            self.model.nodes[b].attached = false;
            self.model.attach_order.retain(|x| *x != b);
        }
    }

    fn check(&mut self) -> Result<(), String> {
        self.u.check_invariants()?;
        // World transforms and bounds, read before update() (stale caches must still answer right).
        for i in 0..self.ids.len() {
            let node = &self.model.nodes[i];
            if !node.alive {
                if self.u.contains(self.ids[i]) {
                    return Err(format!("node {i} should be deleted"));
                }
                continue;
            }
            if self.u.is_live(self.ids[i]).unwrap() != self.model.live(i) {
                return Err(format!("live flag of {i}"));
            }
            let b = self.u.bounds(self.ids[i]).unwrap().to_box();
            let mb = self.model.bounds(i);
            let same = (b.is_empty() && mb.is_empty())
                || ((b.lower - mb.lower).abs().max_element() < 1e-3 && (b.upper - mb.upper).abs().max_element() < 1e-3);
            if !same {
                return Err(format!("bounds of {i}: {b:?} vs model {mb:?}"));
            }
            if !matches!(self.model.nodes[self.model.root(i)].kind, Kind::Shared) {
                let mut m = Mat4::IDENTITY;
                let mut chain = vec![];
                let mut cur = self.model.nodes[i].parent;
                while let Some(p) = cur {
                    chain.push(p);
                    cur = self.model.nodes[p].parent;
                }
                for p in chain.into_iter().rev() {
                    if let Kind::Tg(t) = self.model.nodes[p].kind {
                        m *= t;
                    }
                }
                let w = self.u.local_to_vworld(self.ids[i]).unwrap();
                if !w.abs_diff_eq(m, 1e-3) {
                    return Err(format!("world of {i}"));
                }
            }
        }
        let expected = self.model.instances();
        let got: Vec<Instance> = self.u.instances().into_iter().filter(|i| i.leaf == LeafKind::Shape).collect();
        if expected.len() != got.len() {
            return Err(format!("{} instances, model {}", got.len(), expected.len()));
        }
        for (e, g) in expected.iter().zip(&got) {
            let links: Vec<NodeId> = e.1.iter().map(|l| self.ids[*l]).collect();
            if self.ids[e.0] != g.path.node || links != g.path.links || !e.2.abs_diff_eq(g.local_to_vworld, 1e-3) {
                return Err(format!("instance mismatch: model {e:?}, universe {g:?}"));
            }
        }
        self.u.check_invariants()
    }
}

/// A fixed draw, so that a CI run never fails by chance; `PROPTEST_RNG_SEED=n` draws another.
fn seed() -> proptest::test_runner::RngSeed {
    let n = std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok());
    proptest::test_runner::RngSeed::Fixed(n.unwrap_or(0x5eed_f022))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, max_shrink_iters: 2000, rng_seed: seed(), ..ProptestConfig::default() })]

    #[test]
    fn random_edits_match_the_reference_model(ops in proptest::collection::vec(op(), 1..200)) {
        let mut w = World::default();
        let mut oks = 0;
        let mut max_inst = 0;
        for (k, op) in ops.iter().enumerate() {
            let (model_ok, real_ok) = w.apply(op);
            oks += model_ok as usize;
            max_inst = max_inst.max(w.model.instances().len());
            prop_assert_eq!(model_ok, real_ok, "step {}: {:?}", k, op);
            if let Err(e) = w.check() {
                prop_assert!(false, "step {}: {:?}: {}", k, op, e);
            }
        }
        if std::env::var("MODEL_STATS").is_ok() {
            let m = &w.model;
            let shapes_parented = m.nodes.iter().filter(|n| n.alive && matches!(n.kind, Kind::Shape) && n.parent.is_some()).count();
            eprintln!("ops {} ok {} max instances {} attached {} shapes-with-parent {} nodes {}", ops.len(), oks, max_inst, m.attach_order.len(), shapes_parented, m.nodes.len());
        }
    }
}
