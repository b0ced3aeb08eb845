//! Writing a subgraph as glTF 2.0 (`.gltf` with the buffer as a base64 data URI, or `.glb`).

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use glam::{Mat4, Quat, Vec3, Vec4};
use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::error::GltfError;
use super::material::phong_to_pbr;
use crate::appearance::{BoundaryMode, CullFace, Filter, Texture2D, TextureMode, TransparencyMode};
use crate::geometry::array::{GeometryArray, Primitive};
use crate::graph::VirtualUniverse;
use crate::handles::{AppearanceId, GeometryId, NodeId};
use crate::math::bounds::Bounds;
use crate::node::{LightKind, NodeKind, WhichChild};

/// How to export.
#[derive(Clone, Debug, Default)]
pub struct ExportOptions {
    /// Names to write on the glTF nodes made for these scene-graph nodes (scene-graph nodes have none of their
    /// own); e.g. an import's `nodes_by_name`, inverted.
    pub names: HashMap<NodeId, String>,
}

/// A scene-graph node glTF cannot hold, left out of the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Skipped {
    /// The node.
    pub node: NodeId,
    /// Its kind ("Background", "Fog", "Behavior", ...).
    pub kind: &'static str,
    /// Why, and what was lost with it.
    pub reason: String,
}

/// What an export left out or approximated: nothing is dropped silently.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportReport {
    /// Nodes (and their subgraphs) not in the file.
    pub skipped: Vec<Skipped>,
    /// Things written, but not exactly: one sentence each.
    pub approximations: Vec<String>,
}

impl ExportReport {
    /// Whether the file holds the subgraph exactly.
    pub fn is_lossless(&self) -> bool {
        self.skipped.is_empty() && self.approximations.is_empty()
    }
}

/// Exports the subgraph below `top` as a binary glTF (`.glb`).
///
/// `top` may be any node. A BranchGroup or Group with no leaves of its own is not written itself: its children
/// are the scene's roots. TransformGroups become nodes with a matrix; the Shape3Ds directly below a group become
/// the primitives of one mesh on that group's node, reused by every node with the same shapes (shared
/// geometry stays shared). Quads are written as triangles, strips and fans as glTF strips and fans (one
/// primitive per strip). Appearances become metallic-roughness materials through the inverse of the
/// [`material`](super::material) mapping, lights `KHR_lights_punctual` lights. Links are written as a copy of
/// their SharedGroup's nodes (the meshes reused). What glTF cannot hold is listed in the [`ExportReport`].
///
/// ```
/// use scenegraph::*;
/// use scenegraph::gltf::{ExportOptions, export_glb, import_slice};
///
/// let mut u = VirtualUniverse::new();
/// let root = u.new_branch_group();
/// let tg = u.new_transform_group(Transform3D::rot_y(0.5));
/// let cube = u.add_geometry(color_cube(0.4));
/// let look = u.add_appearance(Appearance::new().with_material(Material::default()));
/// let shape = u.new_shape(&[cube], Some(look))?;
/// u.add_child(tg, shape)?;
/// u.add_child(root, tg)?;
/// let (glb, report) = export_glb(&u, root, &ExportOptions::default())?;
/// assert!(report.is_lossless(), "{report:?}");
/// let back = import_slice(&mut u, &glb, None, &Default::default())?;
/// assert_eq!(u.children(back.root)?.len(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn export_glb(
    u: &VirtualUniverse,
    top: NodeId,
    options: &ExportOptions,
) -> Result<(Vec<u8>, ExportReport), GltfError> {
    let (root, bin, report) = write(u, top, options, false)?;
    let text = json::serialize::to_vec(&root).map_err(|e| GltfError::Malformed(e.to_string()))?;
    // The file is written once, into memory of its final size: header, JSON chunk (padded with spaces), BIN chunk
    // (the buffer's pieces straight from where the universe stores them, padded with zeros).
    let json_len = text.len().next_multiple_of(4);
    let bin_chunk = if bin.len == 0 { 0 } else { 8 + bin.len };
    let total = 12 + 8 + json_len + bin_chunk;
    let length = u32::try_from(total).map_err(|_| GltfError::Malformed(format!("a .glb of {total} bytes")))?;
    let mut bytes = Vec::with_capacity(total);
    bytes.extend_from_slice(b"glTF");
    bytes.extend_from_slice(&2u32.to_le_bytes());
    bytes.extend_from_slice(&length.to_le_bytes());
    bytes.extend_from_slice(&(json_len as u32).to_le_bytes());
    bytes.extend_from_slice(b"JSON");
    bytes.extend_from_slice(&text);
    bytes.resize(20 + json_len, b' ');
    if bin.len > 0 {
        bytes.extend_from_slice(&(bin.len as u32).to_le_bytes());
        bytes.extend_from_slice(b"BIN\0");
        bin.write_to(&mut bytes);
    }
    debug_assert_eq!(bytes.len(), total);
    Ok((bytes, report))
}

/// Exports the subgraph below `top` as glTF JSON with its one buffer embedded as a base64 data URI; see
/// [`export_glb`] for what is written.
pub fn export_gltf(
    u: &VirtualUniverse,
    top: NodeId,
    options: &ExportOptions,
) -> Result<(String, ExportReport), GltfError> {
    let (root, _, report) = write(u, top, options, true)?;
    let text = json::serialize::to_string_pretty(&root).map_err(|e| GltfError::Malformed(e.to_string()))?;
    Ok((text, report))
}

/// Exports to a file: binary glTF where the name ends in `.glb`, glTF JSON (buffer embedded) otherwise.
pub fn export_file(
    u: &VirtualUniverse,
    top: NodeId,
    path: impl AsRef<Path>,
    options: &ExportOptions,
) -> Result<ExportReport, GltfError> {
    let path = path.as_ref();
    let glb = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let (bytes, report) = if glb {
        export_glb(u, top, options)?
    } else {
        let (text, report) = export_gltf(u, top, options)?;
        (text.into_bytes(), report)
    };
    std::fs::write(path, bytes).map_err(|source| GltfError::Io { path: path.to_path_buf(), source })?;
    Ok(report)
}

/// The binary buffer as it is made: its pieces at their offsets, each borrowed from the universe where it is
/// written as stored (copied once, into the file) or owned where it was computed.
#[derive(Default)]
struct Bin<'a> {
    pieces: Vec<(usize, Piece<'a>)>,
    /// Its length, padded to 4 bytes.
    len: usize,
}

/// A piece of the binary buffer.
enum Piece<'a> {
    Floats(Cow<'a, [f32]>),
    Indices(Cow<'a, [u32]>),
    Bytes(Vec<u8>),
}

impl Piece<'_> {
    fn len(&self) -> usize {
        match self {
            Piece::Floats(v) => 4 * v.len(),
            Piece::Indices(v) => 4 * v.len(),
            Piece::Bytes(v) => v.len(),
        }
    }
}

impl<'a> Bin<'a> {
    /// Appends a piece at the next 4-byte boundary; returns its offset and length.
    fn push(&mut self, piece: Piece<'a>) -> (usize, usize) {
        let offset = self.len;
        let len = piece.len();
        self.pieces.push((offset, piece));
        self.len = (offset + len).next_multiple_of(4);
        (offset, len)
    }

    /// Writes the buffer (little-endian, zeros between pieces and at the end) after what `out` holds.
    fn write_to(&self, out: &mut Vec<u8>) {
        let start = out.len();
        for (offset, piece) in &self.pieces {
            out.resize(start + offset, 0);
            match piece {
                Piece::Floats(v) => little_endian(out, v, f32::to_le_bytes),
                Piece::Indices(v) => little_endian(out, v, u32::to_le_bytes),
                Piece::Bytes(b) => out.extend_from_slice(b),
            }
        }
        out.resize(start + self.len, 0);
    }
}

/// The JSON document, the binary buffer and the report.
fn write<'a>(
    u: &'a VirtualUniverse,
    top: NodeId,
    options: &'a ExportOptions,
    embed: bool,
) -> Result<(json::Root, Bin<'a>, ExportReport), GltfError> {
    let mut w = Writer {
        u,
        options,
        root: json::Root::default(),
        bin: Bin::default(),
        geometry_prims: HashMap::new(),
        meshes: HashMap::new(),
        materials: HashMap::new(),
        textures: HashMap::new(),
        lights_used: false,
        report: ExportReport::default(),
        written: HashMap::new(),
        sampled: Vec::new(),
    };
    w.root.asset.generator = Some("scenegraph (Java3D-model scene graph)".into());
    let scene_nodes = w.walk(top)?;
    w.animation()?;
    w.root.scenes.push(json::Scene { extensions: None, extras: Default::default(), name: None, nodes: scene_nodes });
    w.root.scene = Some(json::Index::new(0));
    if w.bin.len > 0 {
        let uri = embed.then(|| {
            let mut bytes = Vec::with_capacity(w.bin.len);
            w.bin.write_to(&mut bytes);
            format!("data:application/octet-stream;base64,{}", base64::encode(&bytes))
        });
        w.root.buffers.push(json::Buffer {
            byte_length: USize64::from(w.bin.len),
            name: None,
            uri,
            extensions: None,
            extras: Default::default(),
        });
    }
    if w.lights_used {
        w.root.extensions_used.push("KHR_lights_punctual".into());
    }
    if w.root
        .materials
        .iter()
        .any(|m| m.pbr_metallic_roughness.base_color_texture.as_ref().is_some_and(|t| t.extensions.is_some()))
    {
        w.root.extensions_used.push("KHR_texture_transform".into());
    }
    Ok((w.root, w.bin, w.report))
}

/// Children with their index.
type Numbered = Vec<(usize, NodeId)>;

/// A mesh's identity: the geometries and appearance of each of its shapes.
type MeshKey = Vec<(Vec<GeometryId>, Option<AppearanceId>)>;

struct Writer<'a> {
    u: &'a VirtualUniverse,
    options: &'a ExportOptions,
    root: json::Root,
    bin: Bin<'a>,
    /// The primitives (without material) written for each geometry.
    geometry_prims: HashMap<GeometryId, Vec<json::mesh::Primitive>>,
    meshes: HashMap<MeshKey, json::Index<json::Mesh>>,
    /// Materials by appearance and whether the primitive has texture coordinates.
    materials: HashMap<(AppearanceId, bool), json::Index<json::Material>>,
    textures: HashMap<*const Texture2D, json::Index<json::Texture>>,
    lights_used: bool,
    report: ExportReport,
    /// The glTF nodes written for each TransformGroup and each Morph (several through Links).
    written: HashMap<NodeId, Vec<json::Index<json::Node>>>,
    /// The interpolators met, sampled, with whether each loops for ever, and the behavior node.
    sampled: Vec<(NodeId, super::export_animation::Sampled, bool)>,
}

fn is_group(k: &NodeKind) -> bool {
    k.is_group() || matches!(k, NodeKind::Link(_))
}

impl<'a> Writer<'a> {
    fn skip(&mut self, node: NodeId, kind: &'static str, reason: impl Into<String>) {
        self.report.skipped.push(Skipped { node, kind, reason: reason.into() });
    }

    /// Writes the subgraph below `top`; returns the scene's root nodes.
    fn walk(&mut self, top: NodeId) -> Result<Vec<json::Index<json::Node>>, GltfError> {
        let kind = self.u.node_kind(top)?;
        let children = self.u.children(top)?;
        let bare = matches!(kind, NodeKind::BranchGroup | NodeKind::Group)
            && !self.options.names.contains_key(&top)
            && children.iter().all(|&c| self.u.node_kind(c).is_ok_and(is_group));
        let mut roots = Vec::new();
        // Work: (scene-graph node, its glTF parent). Iterative, so deep graphs cannot overflow the stack.
        let mut stack: Vec<(NodeId, Option<json::Index<json::Node>>)> = Vec::new();
        if bare {
            stack.extend(children.iter().rev().map(|&c| (c, None)));
        } else if is_group(kind) {
            stack.push((top, None));
        } else {
            // A leaf on its own: a node holding it.
            let n = self.new_node(None, None);
            roots.push(n);
            self.leaves(n, &[top])?;
        }
        while let Some((id, parent)) = stack.pop() {
            let kind = self.u.node_kind(id)?.clone();
            let matrix = match &kind {
                NodeKind::TransformGroup(t) if *t != crate::math::transform::Transform3D::IDENTITY => Some(t.matrix()),
                _ => None,
            };
            let node = self.new_node(matrix, self.options.names.get(&id).cloned());
            if matches!(kind, NodeKind::TransformGroup(_)) {
                self.written.entry(id).or_default().push(node);
            }
            match parent {
                Some(p) => self.root.nodes[p.value()].children.get_or_insert_with(Vec::new).push(node),
                None => roots.push(node),
            }
            let all: Vec<NodeId> = match &kind {
                NodeKind::Link(None) => Vec::new(),
                NodeKind::Link(Some(shared)) => self.u.children(*shared)?.to_vec(),
                _ => self.u.children(id)?.to_vec(),
            };
            let selected: Vec<NodeId> = match &kind {
                NodeKind::Switch(which) => {
                    let (on, off): (Numbered, Numbered) =
                        all.iter().copied().enumerate().partition(|(i, _)| which.selects(*i));
                    if !off.is_empty() {
                        let why = match which {
                            WhichChild::None => "the Switch selects no child".to_owned(),
                            _ => format!("the Switch selects {which:?}: only the selected children are written"),
                        };
                        for (_, c) in off {
                            let k = self.u.node_kind(c)?.name();
                            self.skip(c, k, why.clone());
                        }
                    }
                    on.into_iter().map(|(_, c)| c).collect()
                }
                NodeKind::OrderedGroup(_) => {
                    self.report
                        .approximations
                        .push(format!("OrderedGroup {id:?}: written as a plain node; glTF has no drawing order"));
                    all
                }
                _ => all,
            };
            let (groups, leaves): (Vec<NodeId>, Vec<NodeId>) =
                selected.into_iter().partition(|&c| self.u.node_kind(c).is_ok_and(is_group));
            self.leaves(node, &leaves)?;
            stack.extend(groups.into_iter().rev().map(|c| (c, Some(node))));
        }
        Ok(roots)
    }

    fn new_node(&mut self, matrix: Option<Mat4>, name: Option<String>) -> json::Index<json::Node> {
        self.root.push(json::Node { matrix: matrix.map(|m| m.to_cols_array()), name, ..Default::default() })
    }

    /// Writes a group's leaves on its node: shapes as its mesh, lights on it or on child nodes.
    fn leaves(&mut self, node: json::Index<json::Node>, leaves: &[NodeId]) -> Result<(), GltfError> {
        let mut key: MeshKey = Vec::new();
        // A Morph's geometries, weights and appearance.
        type MorphLeaf = (NodeId, Vec<GeometryId>, Vec<f32>, Option<AppearanceId>);
        let mut morphs: Vec<MorphLeaf> = Vec::new();
        for &leaf in leaves {
            match self.u.node_kind(leaf)? {
                NodeKind::Shape3D(s) => {
                    if s.appearance.is_none() {
                        self.report.approximations.push(format!(
                            "Shape3D {leaf:?}: no Appearance (drawn white, unlit); glTF draws it with its default \
                             material (white, lit)"
                        ));
                    }
                    key.push((s.geometries.clone(), s.appearance))
                }
                NodeKind::Morph(m) => morphs.push((leaf, m.geometries.clone(), m.weights.clone(), m.appearance)),
                NodeKind::Behavior(_) if !self.u.behavior_enable(leaf)? => {
                    self.skip(leaf, "Behavior", "disabled (setEnable(false)): nothing runs, nothing is animated")
                }
                NodeKind::Behavior(_) => match super::export_animation::sample(self.u, leaf) {
                    Some((sampled, forever)) => self.sampled.push((leaf, sampled, forever)),
                    None => self.skip(leaf, "Behavior", "behaviors are code, glTF holds data"),
                },
                NodeKind::Light(l) => {
                    let l = l.clone();
                    self.light(node, leaf, &l)?;
                }
                NodeKind::ViewPlatform(_) => self.camera(node, leaf),
                other => {
                    let (kind, why) = match other {
                        NodeKind::Background(_) => ("Background", "glTF has no backgrounds"),
                        NodeKind::Fog(_) => ("Fog", "glTF has no fog"),
                        NodeKind::BoundingLeaf(_) => ("BoundingLeaf", "glTF has no bounding leaves"),
                        _ => (other.name(), "glTF cannot hold it"),
                    };
                    self.skip(leaf, kind, why);
                }
            }
        }
        for (leaf, geometries, weights, appearance) in morphs {
            // On a node of its own: a glTF mesh's primitives share one list of targets and weights.
            if let Some(mesh) = self.morph_mesh(&geometries, &weights, appearance)? {
                let child = self.new_node(None, None);
                self.written.entry(leaf).or_default().push(child);
                self.root.nodes[child.value()].mesh = Some(mesh);
                self.root.nodes[node.value()].children.get_or_insert_with(Vec::new).push(child);
            }
        }
        if key.is_empty() {
            return Ok(());
        }
        let mesh = match self.meshes.get(&key).copied() {
            Some(m) => m,
            None => {
                let mut primitives = Vec::new();
                for (geometries, appearance) in &key {
                    for &g in geometries {
                        if !self.geometry_prims.contains_key(&g) {
                            let prims = self.geometry(self.u.geometry(g)?, g)?;
                            self.geometry_prims.insert(g, prims);
                        }
                        for p in self.geometry_prims[&g].clone() {
                            let material = self.material_for(*appearance, &p)?;
                            primitives.push(json::mesh::Primitive { material, ..p });
                        }
                    }
                }
                if primitives.is_empty() {
                    return Ok(());
                }
                let m = self.root.push(json::Mesh {
                    extensions: None,
                    extras: Default::default(),
                    name: None,
                    primitives,
                    weights: None,
                });
                self.meshes.insert(key, m);
                m
            }
        };
        self.root.nodes[node.value()].mesh = Some(mesh);
        Ok(())
    }

    /// The interpolators met as one glTF animation (they run together, as the behaviors do): a sampler and a
    /// channel per animated property of each node written for their targets. An animated node gets TRS in place
    /// of its matrix (glTF animates only those).
    fn animation(&mut self) -> Result<(), GltfError> {
        use super::export_animation::Values;
        use json::accessor::Type;
        use json::animation::{Interpolation, Property};
        let mut sampled = std::mem::take(&mut self.sampled);
        // One glTF animation loops as a whole: shorter loops are repeated to the least common multiple of the
        // loops' lengths, when that stays within 8 times the longest and 10 minutes.
        let loop_ms =
            |s: &super::export_animation::Sampled| (s.times.last().copied().unwrap_or(0.0) * 1000.0).round() as i64;
        let longest = sampled.iter().map(|(_, s, _)| loop_ms(s)).max().unwrap_or(0).max(1);
        let lcm = sampled.iter().map(|(_, s, _)| loop_ms(s).max(1)).try_fold(1i64, |a, b| {
            let l = a / gcd(a, b) * b;
            (l <= longest.saturating_mul(8) && l <= 600_000).then_some(l)
        });
        for (behavior, s, _) in &mut sampled {
            let period = loop_ms(s).max(1);
            match lcm {
                Some(total) if total > period => s.repeat((total / period) as usize),
                Some(_) => {}
                None => self.report.approximations.push(format!(
                    "Behavior {behavior:?}: its loop ({period} ms) does not divide the animation's ({longest} ms); \
                     it holds its last value until the animation loops"
                )),
            }
        }
        let (mut channels, mut samplers) = (Vec::new(), Vec::new());
        let mut taken: std::collections::HashSet<(usize, u8)> = Default::default();
        for (behavior, s, forever) in sampled {
            let Some(nodes) = self.written.get(&s.target).cloned() else {
                self.skip(behavior, "Behavior", "its target is not in the exported subgraph");
                continue;
            };
            if !forever {
                self.report
                    .approximations
                    .push(format!("Behavior {behavior:?}: its Alpha loops a set number of times; one loop is written"));
            }
            // Animation data: views with no target (not vertex buffers).
            let input = self.floats(s.times.clone(), Type::Scalar, true, None);
            let outputs: Vec<(Property, json::Index<json::Accessor>)> = match &s.values {
                Values::Trs(t, r, sc) => {
                    let t: Vec<f32> = t.iter().flat_map(|v| v.to_array()).collect();
                    // Consecutive rotations on one hemisphere, so that a blend between them takes the short way.
                    let mut prev = Quat::IDENTITY;
                    let r: Vec<f32> = r
                        .iter()
                        .flat_map(|q| {
                            let q = if q.dot(prev) < 0.0 { -*q } else { *q };
                            prev = q;
                            q.to_array()
                        })
                        .collect();
                    let sc: Vec<f32> = sc.iter().flat_map(|v| v.to_array()).collect();
                    vec![
                        (Property::Translation, self.floats(t, Type::Vec3, false, None)),
                        (Property::Rotation, self.floats(r, Type::Vec4, false, None)),
                        (Property::Scale, self.floats(sc, Type::Vec3, false, None)),
                    ]
                }
                Values::Weights(w) => {
                    // glTF's weights are the targets': every weight but the base's.
                    if w.first().is_none_or(|w| w.len() < 2) {
                        continue;
                    }
                    let flat: Vec<f32> = w.iter().flat_map(|w| w[1..].to_vec()).collect();
                    vec![(Property::MorphTargetWeights, self.floats(flat, Type::Scalar, false, None))]
                }
            };
            for (path, output) in outputs {
                let sampler = json::Index::new(samplers.len() as u32);
                samplers.push(json::animation::Sampler {
                    extensions: None,
                    extras: Default::default(),
                    input,
                    interpolation: Valid(Interpolation::Linear),
                    output,
                });
                for &node in &nodes {
                    if !taken.insert((node.value(), path as u8)) {
                        self.report.approximations.push(format!(
                            "Behavior {behavior:?}: another interpolator animates the same node and property; \
                             the first is written"
                        ));
                        continue;
                    }
                    self.trs_in_place_of_matrix(node);
                    channels.push(json::animation::Channel {
                        sampler,
                        target: json::animation::Target {
                            extensions: None,
                            extras: Default::default(),
                            node,
                            path: Valid(path),
                        },
                        extensions: None,
                        extras: Default::default(),
                    });
                }
            }
        }
        if !channels.is_empty() {
            self.root.push(json::Animation {
                extensions: None,
                extras: Default::default(),
                channels,
                name: Some("interpolators".into()),
                samplers,
            });
        }
        Ok(())
    }

    /// Writes a node's matrix as translation, rotation and scale (an animated node may not have a matrix).
    fn trs_in_place_of_matrix(&mut self, node: json::Index<json::Node>) {
        let n = &mut self.root.nodes[node.value()];
        if let Some(m) = n.matrix.take() {
            let (s, r, t) = Mat4::from_cols_array(&m).to_scale_rotation_translation();
            n.translation = Some(t.to_array());
            n.rotation = Some(json::scene::UnitQuaternion(r.to_array()));
            n.scale = Some(s.to_array());
        }
    }

    /// A Morph as a glTF mesh with morph targets: its first geometry is the base, every other one a target of
    /// displacements from it, and the weights of those (glTF's base + Σ wₖ·(gₖ − g₀) is the Morph's Σ wₖ·gₖ, its
    /// weights summing to 1). `None` when nothing is drawn.
    fn morph_mesh(
        &mut self,
        geometries: &[GeometryId],
        weights: &[f32],
        appearance: Option<AppearanceId>,
    ) -> Result<Option<json::Index<json::Mesh>>, GltfError> {
        use json::accessor::Type;
        let Some(&first) = geometries.first() else { return Ok(None) };
        let base = self.u.geometry(first)?;
        let prims = self.geometry(base, first)?;
        if prims.is_empty() {
            return Ok(None);
        }
        let (n, normals) = (base.vertex_count(), base.format().normals);
        let unit = |v: Option<Vec3>| v.unwrap_or(Vec3::Z).try_normalize().unwrap_or(Vec3::Z);
        let mut targets = Vec::new();
        for &g in &geometries[1..] {
            let (d0, dk) = (self.u.geometry(first)?.data(), self.u.geometry(g)?.data());
            let dp: Vec<f32> = (0..n).flat_map(|i| (dk.coordinate(i) - d0.coordinate(i)).to_array()).collect();
            let dn: Option<Vec<f32>> =
                normals.then(|| (0..n).flat_map(|i| (unit(dk.normal(i)) - unit(d0.normal(i))).to_array()).collect());
            targets.push(json::mesh::MorphTarget {
                positions: Some(self.float_accessor(dp, Type::Vec3, true)),
                normals: dn.map(|dn| self.float_accessor(dn, Type::Vec3, false)),
                tangents: None,
            });
        }
        let mut primitives = Vec::new();
        for p in prims {
            let material = self.material_for(appearance, &p)?;
            let targets = (!targets.is_empty()).then(|| targets.clone());
            primitives.push(json::mesh::Primitive { material, targets, ..p });
        }
        Ok(Some(self.root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: None,
            primitives,
            weights: (geometries.len() > 1).then(|| weights[1..].to_vec()),
        })))
    }

    /// Appends a piece of the buffer as a buffer view (4-aligned).
    fn view(&mut self, piece: Piece<'a>, target: Option<json::buffer::Target>) -> json::Index<json::buffer::View> {
        let (offset, len) = self.bin.push(piece);
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(len),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        })
    }

    /// A float accessor of vertex data (its view targets the vertex buffer).
    fn float_accessor(
        &mut self,
        values: impl Into<Cow<'a, [f32]>>,
        type_: json::accessor::Type,
        bounds: bool,
    ) -> json::Index<json::Accessor> {
        self.floats(values, type_, bounds, Some(json::buffer::Target::ArrayBuffer))
    }

    /// A float accessor of `values` (`type_` a value), with its min and max when `bounds`.
    fn floats(
        &mut self,
        values: impl Into<Cow<'a, [f32]>>,
        type_: json::accessor::Type,
        bounds: bool,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let values = values.into();
        let dims = type_.multiplicity();
        let count = values.len() / dims;
        let (min, max) = if bounds {
            let (lo, hi) = if dims == 3 { bounds3(&values) } else { bounds_of(&values, dims) };
            (Some(json::Value::from(lo)), Some(json::Value::from(hi)))
        } else {
            (None, None)
        };
        let view = self.view(Piece::Floats(values), target);
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(json::accessor::ComponentType::F32)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn index_accessor(&mut self, indices: Cow<'a, [u32]>) -> json::Index<json::Accessor> {
        let count = indices.len();
        let view = self.view(Piece::Indices(indices), Some(json::buffer::Target::ElementArrayBuffer));
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(json::accessor::ComponentType::U32)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(json::accessor::Type::Scalar),
            min: None,
            max: None,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// The primitives (without material) for one geometry: shared vertex accessors, one primitive per strip.
    fn geometry(&mut self, g: &'a GeometryArray, id: GeometryId) -> Result<Vec<json::mesh::Primitive>, GltfError> {
        use json::accessor::Type;
        use json::mesh::{Mode, Semantic};
        let d = g.data();
        let n = g.vertex_count();
        if n == 0 || g.valid_count() == 0 {
            self.report.approximations.push(format!("geometry {id:?}: empty, not written"));
            return Ok(Vec::new());
        }
        let f = d.format();
        let mut attributes = BTreeMap::new();
        let coords: Cow<[f32]> = match d.coordinates() {
            Some(c) => Cow::Borrowed(c),
            None => Cow::Owned((0..n).flat_map(|i| d.coordinate(i).to_array()).collect()),
        };
        attributes.insert(Valid(Semantic::Positions), self.float_accessor(coords, Type::Vec3, true));
        if f.normals {
            // glTF wants unit normals.
            let unit = |v: Vec3| v.try_normalize().unwrap_or(Vec3::Z).to_array();
            let normals: Cow<[f32]> = match d.normals() {
                // Already unit (to well within the validator's tolerance): written as they are stored.
                Some(nm) if unit_length(nm) => Cow::Borrowed(nm),
                Some(nm) => Cow::Owned(nm.chunks_exact(3).flat_map(|v| unit(Vec3::new(v[0], v[1], v[2]))).collect()),
                None => Cow::Owned((0..n).flat_map(|i| unit(d.normal(i).unwrap_or(Vec3::Z))).collect()),
            };
            attributes.insert(Valid(Semantic::Normals), self.float_accessor(normals, Type::Vec3, false));
        }
        match f.color.components() {
            3 => {
                let c: Vec<f32> = (0..n).flat_map(|i| d.color(i).unwrap_or(Vec4::ONE).truncate().to_array()).collect();
                attributes.insert(Valid(Semantic::Colors(0)), self.float_accessor(c, Type::Vec3, false));
            }
            4 => {
                let c: Vec<f32> = (0..n).flat_map(|i| d.color(i).unwrap_or(Vec4::ONE).to_array()).collect();
                attributes.insert(Valid(Semantic::Colors(0)), self.float_accessor(c, Type::Vec4, false));
            }
            _ => {}
        }
        if f.tex_coord_dim == 3 {
            self.report.approximations.push(format!("geometry {id:?}: 3D texture coordinates written as 2D (s, t)"));
        }
        if f.vertex_attrs.count() > 0 {
            self.report.approximations.push(format!(
                "geometry {id:?}: {} generic vertex attribute(s) not written (glTF has no place for them)",
                f.vertex_attrs.count()
            ));
        }
        for set in 0..f.tex_coord_sets as usize {
            // Java3D's t runs up the image, glTF's v down it.
            let uv: Vec<f32> = (0..n)
                .flat_map(|i| {
                    let t = d.tex_coord(set, i).unwrap_or(Vec3::ZERO);
                    [t.x, 1.0 - t.y]
                })
                .collect();
            let set32 = u32::try_from(set).unwrap_or(u32::MAX);
            attributes.insert(Valid(Semantic::TexCoords(set32)), self.float_accessor(uv, Type::Vec2, false));
        }
        // The drawn vertex sequence: the indices, or 0..n, cut to the valid count for list kinds.
        let valid = g.valid_count();
        let sequence: Cow<'a, [u32]> = match g.indices() {
            Some(ix) => Cow::Borrowed(&ix[..valid.min(ix.len())]),
            None => {
                let valid = u32::try_from(valid).map_err(|_| {
                    crate::SceneGraphError::InvalidGeometry(format!("{valid} vertices do not fit glTF's u32 indices"))
                })?;
                Cow::Owned((0..valid).collect())
            }
        };
        let plain = g.indices().is_none() && valid == n;
        let mut out = Vec::new();
        // A part of the sequence: borrowed from the geometry where it is its index array.
        let part = |r: std::ops::Range<usize>| -> Cow<'a, [u32]> {
            match &sequence {
                Cow::Borrowed(s) => Cow::Borrowed(&s[r]),
                Cow::Owned(v) => Cow::Owned(v[r].to_vec()),
            }
        };
        let all = 0..sequence.len();
        let mut push = |w: &mut Self, mode: Mode, indices: Option<Cow<'a, [u32]>>| {
            let indices = indices.map(|ix| w.index_accessor(ix));
            out.push(json::mesh::Primitive {
                attributes: attributes.clone(),
                extensions: None,
                extras: Default::default(),
                indices,
                material: None,
                mode: Valid(mode),
                targets: None,
            });
        };
        match g.primitive() {
            Primitive::Points => push(self, Mode::Points, (!plain).then(|| part(all))),
            Primitive::Lines => push(self, Mode::Lines, (!plain).then(|| part(all))),
            Primitive::Triangles => push(self, Mode::Triangles, (!plain).then(|| part(all))),
            Primitive::Quads => {
                let tris: Vec<u32> =
                    sequence.chunks_exact(4).flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]]).collect();
                push(self, Mode::Triangles, Some(Cow::Owned(tris)));
            }
            Primitive::LineStrips(counts) | Primitive::TriangleStrips(counts) | Primitive::TriangleFans(counts) => {
                let mode = match g.primitive() {
                    Primitive::LineStrips(_) => Mode::LineStrip,
                    Primitive::TriangleStrips(_) => Mode::TriangleStrip,
                    _ => Mode::TriangleFan,
                };
                if counts.len() == 1 && plain {
                    push(self, mode, None);
                } else {
                    let mut base = 0usize;
                    for &c in counts {
                        let end = base.saturating_add(c as usize).min(sequence.len());
                        push(self, mode, Some(part(base..end)));
                        base = end;
                    }
                }
            }
        }
        Ok(out)
    }

    /// The material of `appearance` for primitive `p`: without its texture where `p` has no texture coordinates
    /// (a texture then needs TEXCOORD_0 in glTF; sprites and generated coordinates have none).
    fn material_for(
        &mut self,
        appearance: Option<AppearanceId>,
        p: &json::mesh::Primitive,
    ) -> Result<Option<json::Index<json::Material>>, GltfError> {
        let Some(a) = appearance else { return Ok(None) };
        let has_uv = p.attributes.contains_key(&Valid(json::mesh::Semantic::TexCoords(0)));
        self.material(a, has_uv).map(Some)
    }

    fn material(&mut self, id: AppearanceId, textured: bool) -> Result<json::Index<json::Material>, GltfError> {
        if let Some(m) = self.materials.get(&(id, textured)) {
            return Ok(*m);
        }
        let a = self.u.appearance(id)?.clone();
        if !textured && a.texture.is_some() {
            self.report.approximations.push(format!(
                "appearance {id:?}: its texture is left out on geometry without texture coordinates (glTF needs \
                 TEXCOORD_0; point sprites and generated coordinates have none)"
            ));
        }
        let mut m = json::Material::default();
        let (base, metallic, roughness) = match &a.material {
            Some(mat) => {
                if !mat.lighting_enable {
                    self.report
                        .approximations
                        .push(format!("appearance {id:?}: unlit material written as a lit glTF material"));
                }
                let e = mat.emissive.clamp(Vec3::ZERO, Vec3::ONE);
                if e != mat.emissive {
                    self.report.approximations.push(format!("appearance {id:?}: emissive clamped to 0–1"));
                }
                m.emissive_factor = json::material::EmissiveFactor(e.to_array());
                phong_to_pbr(mat)
            }
            None => {
                self.report.approximations.push(format!(
                    "appearance {id:?}: no Material (unlit); its colour is written as a lit base colour"
                ));
                (a.coloring.map_or(Vec3::ONE, |c| c.color), 0.0, 1.0)
            }
        };
        let mut alpha = 1.0;
        if let Some(t) = a.transparency
            && t.mode != TransparencyMode::None
            && t.transparency > 0.0
        {
            alpha = (1.0 - t.transparency).clamp(0.0, 1.0);
            m.alpha_mode = Valid(json::material::AlphaMode::Blend);
        }
        if let Some(r) = a.rendering
            && r.alpha_test_value > 0.0
        {
            if alpha < 1.0 {
                self.report.approximations.push(format!(
                    "appearance {id:?}: both transparent and alpha-tested; written as MASK at full alpha"
                ));
                alpha = 1.0;
            }
            m.alpha_mode = Valid(json::material::AlphaMode::Mask);
            m.alpha_cutoff = Some(json::material::AlphaCutoff(r.alpha_test_value));
        }
        match a.polygon.map(|p| p.cull_face) {
            Some(CullFace::None) => m.double_sided = true,
            Some(CullFace::Front) => self.report.approximations.push(format!(
                "appearance {id:?}: front-face culling is not in glTF; written single-sided (back culled)"
            )),
            _ => {}
        }
        m.pbr_metallic_roughness.base_color_factor =
            json::material::PbrBaseColorFactor([base.x, base.y, base.z, alpha]);
        m.pbr_metallic_roughness.metallic_factor = json::material::StrengthFactor(metallic);
        m.pbr_metallic_roughness.roughness_factor = json::material::StrengthFactor(roughness);
        if let Some(tex) = a.texture.as_ref().filter(|_| textured) {
            let attrs = a.texture_attributes.unwrap_or_default();
            if attrs.mode != TextureMode::Modulate {
                self.report
                    .approximations
                    .push(format!("appearance {id:?}: texture mode {:?} written as glTF's (MODULATE)", attrs.mode));
            }
            let index = self.texture(tex)?;
            let extensions = if attrs.transform == Mat4::IDENTITY {
                None
            } else {
                Some(json::extensions::texture::Info {
                    texture_transform: Some(self.texture_transform(id, attrs.transform)),
                })
            };
            m.pbr_metallic_roughness.base_color_texture =
                Some(json::texture::Info { index, tex_coord: 0, extensions, extras: Default::default() });
        }
        let index = self.root.push(m);
        self.materials.insert((id, textured), index);
        Ok(index)
    }

    /// KHR_texture_transform for a Java3D texture transform (in (s, t) = (u, 1 − v)): offset, rotation and scale of
    /// F · M · F; a shear or projective part is reported.
    fn texture_transform(&mut self, id: AppearanceId, t: Mat4) -> json::extensions::texture::TextureTransform {
        let flip = Mat4::from_translation(Vec3::Y) * Mat4::from_scale(Vec3::new(1.0, -1.0, 1.0));
        let m = flip * t * flip;
        let (c0, c1) = (m.x_axis.truncate().truncate(), m.y_axis.truncate().truncate());
        let sx = c0.length();
        let rotation = (-c0.y).atan2(c0.x);
        let (s, c) = rotation.sin_cos();
        let sy = c1.dot(glam::Vec2::new(s, c));
        let rebuilt = Mat4::from_translation(Vec3::new(m.w_axis.x, m.w_axis.y, 0.0))
            * Mat4::from_rotation_z(-rotation)
            * Mat4::from_scale(Vec3::new(sx, sy, 1.0));
        let planar = |a: &Mat4| [a.x_axis.x, a.x_axis.y, a.y_axis.x, a.y_axis.y, a.w_axis.x, a.w_axis.y];
        if planar(&rebuilt).iter().zip(planar(&m)).any(|(a, b)| (a - b).abs() > 1e-5) {
            self.report.approximations.push(format!(
                "appearance {id:?}: the texture transform has a shear or 3D part; written as offset, rotation, scale"
            ));
        }
        use json::extensions::texture::*;
        TextureTransform {
            offset: TextureTransformOffset([m.w_axis.x, m.w_axis.y]),
            rotation: TextureTransformRotation(rotation),
            scale: TextureTransformScale([sx, sy]),
            // The set the texture info names (gltf-json writes `None` as `null`, which the validator refuses).
            tex_coord: Some(0),
            extras: Default::default(),
        }
    }

    fn texture(&mut self, tex: &std::sync::Arc<Texture2D>) -> Result<json::Index<json::Texture>, GltfError> {
        let key = std::sync::Arc::as_ptr(tex);
        if let Some(t) = self.textures.get(&key) {
            return Ok(*t);
        }
        let mut png = Vec::new();
        tex.image()
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| GltfError::Image { image: self.root.images.len(), reason: e.to_string() })?;
        let view = self.view(Piece::Bytes(png), None);
        let image = self.root.push(json::Image {
            buffer_view: Some(view),
            mime_type: Some(json::image::MimeType("image/png".into())),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        use json::texture::{MagFilter, MinFilter, WrappingMode};
        let wrap = |b: BoundaryMode| match b {
            BoundaryMode::Wrap => WrappingMode::Repeat,
            BoundaryMode::Clamp => WrappingMode::ClampToEdge,
        };
        let min = match (tex.min_filter, tex.mipmaps) {
            (Filter::Nearest, false) => MinFilter::Nearest,
            (Filter::Linear, false) => MinFilter::Linear,
            (Filter::Nearest, true) => MinFilter::NearestMipmapNearest,
            (Filter::Linear, true) => MinFilter::LinearMipmapLinear,
        };
        let sampler = self.root.push(json::texture::Sampler {
            mag_filter: Some(Valid(match tex.mag_filter {
                Filter::Nearest => MagFilter::Nearest,
                Filter::Linear => MagFilter::Linear,
            })),
            min_filter: Some(Valid(min)),
            name: None,
            wrap_s: Valid(wrap(tex.boundary_s)),
            wrap_t: Valid(wrap(tex.boundary_t)),
            extensions: None,
            extras: Default::default(),
        });
        let t = self.root.push(json::Texture {
            name: None,
            sampler: Some(sampler),
            source: image,
            extensions: None,
            extras: Default::default(),
        });
        self.textures.insert(key, t);
        Ok(t)
    }

    /// A light on the group's node when it sits at the origin shining down −z (as glTF's do) and the node has
    /// none yet, otherwise on a child node placing it.
    fn light(&mut self, node: json::Index<json::Node>, id: NodeId, l: &crate::node::Light) -> Result<(), GltfError> {
        use json::extensions::scene::khr_lights_punctual as k;
        let (type_, position, direction, spot, attenuation) = match &l.kind {
            LightKind::Ambient => {
                self.skip(id, "AmbientLight", "KHR_lights_punctual has no ambient light");
                return Ok(());
            }
            LightKind::Directional { direction } => (k::Type::Directional, Vec3::ZERO, *direction, None, None),
            LightKind::Point { position, attenuation } => {
                (k::Type::Point, *position, Vec3::NEG_Z, None, Some(*attenuation))
            }
            LightKind::Spot { position, attenuation, direction, spread_angle, concentration } => {
                if *concentration != 0.0 {
                    self.report.approximations.push(format!(
                        "light {id:?}: spot concentration {concentration} not in glTF (a hard cone edge is written)"
                    ));
                }
                let outer = spread_angle.clamp(1e-4, std::f32::consts::FRAC_PI_2);
                let spot = k::Spot { inner_cone_angle: 0.0, outer_cone_angle: outer };
                (k::Type::Spot, *position, *direction, Some(spot), Some(*attenuation))
            }
        };
        if attenuation.is_some_and(|a| a != Vec3::new(0.0, 0.0, 1.0)) {
            self.report.approximations.push(format!(
                "light {id:?}: attenuation {:?} written as glTF's inverse square",
                attenuation.unwrap_or_default()
            ));
        }
        if !l.enabled {
            self.report.approximations.push(format!("light {id:?}: disabled, written enabled"));
        }
        if !l.scope.is_empty() {
            self.report.approximations.push(format!("light {id:?}: its scope is not in glTF (it lights all)"));
        }
        let range = match &l.influencing_bounds {
            None => None,
            Some(Bounds::Sphere(s)) if type_ != k::Type::Directional => {
                if s.center != position {
                    self.report.approximations.push(format!(
                        "light {id:?}: influencing sphere not centred on the light, written as its range"
                    ));
                }
                Some(s.radius)
            }
            Some(_) => {
                self.report.approximations.push(format!(
                    "light {id:?}: influencing bounds not in glTF (only a point or spot light's range is); dropped"
                ));
                None
            }
        };
        let intensity = l.color.max_element().max(1.0);
        let light = self.root_lights().len();
        self.root_lights().push(k::Light {
            color: (l.color / intensity).to_array(),
            extensions: None,
            extras: Default::default(),
            intensity,
            name: None,
            range: range.filter(|r| *r > 0.0),
            spot,
            type_: Valid(type_),
        });
        self.lights_used = true;
        let ext = json::extensions::scene::Node {
            khr_lights_punctual: Some(k::KhrLightsPunctual {
                light: json::Index::new(u32::try_from(light).unwrap_or(u32::MAX)),
            }),
        };
        let dir = direction.try_normalize().unwrap_or(Vec3::NEG_Z);
        let here = position == Vec3::ZERO && dir == Vec3::NEG_Z;
        if here && self.root.nodes[node.value()].extensions.is_none() {
            self.root.nodes[node.value()].extensions = Some(ext);
        } else {
            let rotation = Quat::from_rotation_arc(Vec3::NEG_Z, dir);
            let m = Mat4::from_rotation_translation(rotation, position);
            let child = self.new_node(Some(m), self.options.names.get(&id).cloned());
            self.root.nodes[child.value()].extensions = Some(ext);
            self.root.nodes[node.value()].children.get_or_insert_with(Vec::new).push(child);
        }
        Ok(())
    }

    /// A camera for the first View looking through a ViewPlatform, on the group's node (a platform looks down its
    /// −z, as a glTF camera does) or, when that node has a camera already, on a child node.
    fn camera(&mut self, node: json::Index<json::Node>, platform: NodeId) {
        let views: Vec<crate::node::View> =
            self.u.views().filter(|(_, v)| v.view_platform == Some(platform)).map(|(_, v)| v.clone()).collect();
        let Some(v) = views.first() else {
            self.skip(platform, "ViewPlatform", "no View looks through it: there is no camera to write");
            return;
        };
        if views.len() > 1 {
            self.report.approximations.push(format!(
                "ViewPlatform {platform:?}: {} views look through it; the first is written as its camera",
                views.len()
            ));
        }
        use json::camera::{Orthographic, Perspective, Type};
        let (type_, perspective, orthographic) = match v.projection_policy {
            // Java3D's field of view is horizontal; without an aspect ratio glTF's yfov is read with aspect 1,
            // which gives it back.
            crate::node::ProjectionPolicy::Perspective => (
                Type::Perspective,
                Some(Perspective {
                    aspect_ratio: None,
                    yfov: v.field_of_view,
                    zfar: Some(v.back_clip_distance),
                    znear: v.front_clip_distance,
                    extensions: None,
                    extras: Default::default(),
                }),
                None,
            ),
            crate::node::ProjectionPolicy::Parallel => (
                Type::Orthographic,
                None,
                Some(Orthographic {
                    xmag: v.parallel_half_width,
                    ymag: v.parallel_half_width,
                    zfar: v.back_clip_distance,
                    znear: v.front_clip_distance,
                    extensions: None,
                    extras: Default::default(),
                }),
            ),
        };
        let camera = self.root.push(json::Camera {
            name: None,
            orthographic,
            perspective,
            type_: Valid(type_),
            extensions: None,
            extras: Default::default(),
        });
        if self.root.nodes[node.value()].camera.is_none() {
            self.root.nodes[node.value()].camera = Some(camera);
        } else {
            let child = self.new_node(None, self.options.names.get(&platform).cloned());
            self.root.nodes[child.value()].camera = Some(camera);
            self.root.nodes[node.value()].children.get_or_insert_with(Vec::new).push(child);
        }
    }

    fn root_lights(&mut self) -> &mut Vec<json::extensions::scene::khr_lights_punctual::Light> {
        let ext = self.root.extensions.get_or_insert_with(Default::default);
        &mut ext.khr_lights_punctual.get_or_insert_with(Default::default).lights
    }
}

/// The greatest common divisor of two positive numbers.
fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// Appends `values` as little-endian bytes: one copy on a little-endian machine.
fn little_endian<T: bytemuck::Pod>(bin: &mut Vec<u8>, values: &[T], encode: fn(T) -> [u8; 4]) {
    if cfg!(target_endian = "little") {
        bin.extend_from_slice(bytemuck::cast_slice(values));
    } else {
        bin.extend(values.iter().flat_map(|v| encode(*v)));
    }
}

/// Whether every 3-vector is of unit length to 1e-6 (in one branch-free pass).
fn unit_length(values: &[f32]) -> bool {
    values.chunks_exact(3).fold(true, |ok, v| ok & (((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - 1.0).abs() <= 1e-6))
}

/// The per-component minimum and maximum of 3-vectors (a glTF POSITION accessor's `min`/`max`).
fn bounds3(values: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for v in values.chunks_exact(3) {
        let v = Vec3::new(v[0], v[1], v[2]);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo.to_array().to_vec(), hi.to_array().to_vec())
}

/// The per-component minimum and maximum of `dims`-vectors.
fn bounds_of(values: &[f32], dims: usize) -> (Vec<f32>, Vec<f32>) {
    let mut lo = vec![f32::INFINITY; dims];
    let mut hi = vec![f32::NEG_INFINITY; dims];
    for v in values.chunks_exact(dims) {
        for k in 0..dims {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    (lo, hi)
}
