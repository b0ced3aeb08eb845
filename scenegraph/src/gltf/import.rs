//! Reading glTF 2.0 (`.gltf` with external files or base64 data URIs, and `.glb`) into a BranchGroup.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DQuat, DVec3, Mat4, Vec3};
use gltf::Document;
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};

use super::check;
use super::error::{GltfError, from_gltf, short_uri};
use super::material::pbr_to_phong;
use crate::appearance::{
    Appearance, BoundaryMode, CullFace, Filter, PolygonAttributes, RenderingAttributes, Texture2D, TextureAttributes,
    TextureMode, TransparencyAttributes, TransparencyMode,
};
use crate::error::SceneGraphError;
use crate::geometry::array::{GeometryArray, GeometryBuilder, Primitive};
use crate::graph::VirtualUniverse;
use crate::handles::{AppearanceId, GeometryId, NodeId, ViewId};
use crate::math::bounds::BoundingSphere;
use crate::math::transform::Transform3D;
use crate::node::{Light, ProjectionPolicy, View, ViewPlatform};

/// What to import.
#[derive(Clone, Debug, Default)]
pub struct ImportOptions {
    /// The scene to import, by index; `None`: the asset's default scene (its first if it names none).
    pub scene: Option<usize>,
    /// The animation to import, by index, as looping path interpolators (one Behavior per animated node, below
    /// [`Imported::root`], scheduled everywhere); `None`: no animation (each is named in the warnings).
    pub animation: Option<usize>,
}

/// An imported scene: a BranchGroup (not attached to a locale) with one TransformGroup per glTF node.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The BranchGroup holding the scene's root nodes.
    pub root: NodeId,
    /// The TransformGroup made for each glTF node, by node index (`None` for nodes outside the scene).
    pub nodes: Vec<Option<NodeId>>,
    /// The TransformGroups of the named nodes (the first node of each name).
    pub nodes_by_name: HashMap<String, NodeId>,
    /// The geometries made for each glTF mesh, one per primitive, by mesh index (empty for meshes the scene does
    /// not use). Every node using a mesh shares these.
    pub meshes: Vec<Vec<GeometryId>>,
    /// The views made for the scene's cameras, in node order.
    pub views: Vec<ViewId>,
    /// The names of the asset's animations (unnamed ones as `animation N`), imported or not.
    pub animations: Vec<String>,
    /// The interpolator Behaviors of the imported animation, one per animated node.
    pub behaviors: Vec<NodeId>,
    /// What was skipped or approximated, one sentence each.
    pub warnings: Vec<String>,
}

/// Imports a `.gltf` or `.glb` file; relative uris are read beside it.
///
/// ```no_run
/// use scenegraph::VirtualUniverse;
/// use scenegraph::gltf::{ImportOptions, import_file};
///
/// let mut u = VirtualUniverse::new();
/// let scene = import_file(&mut u, "model.glb", &ImportOptions::default())?;
/// u.add_branch_graph(u.default_locale(), scene.root)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn import_file(
    u: &mut VirtualUniverse,
    path: impl AsRef<Path>,
    options: &ImportOptions,
) -> Result<Imported, GltfError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| GltfError::Io { path: path.to_path_buf(), source })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let base = if base.as_os_str().is_empty() { Path::new(".") } else { base };
    import_slice(u, &bytes, Some(base), options)
}

/// Imports glTF JSON or a `.glb` from memory. `base` is the folder relative uris are read from; with `None`, only
/// data URIs and the `.glb` BIN chunk are read and an external uri is a [`GltfError::BadUri`].
///
/// On an error nothing is left in the universe.
///
/// ```
/// use scenegraph::VirtualUniverse;
/// use scenegraph::gltf::{GltfError, ImportOptions, import_slice};
///
/// let mut u = VirtualUniverse::new();
/// let json = br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"name":"empty"}]}"#;
/// let scene = import_slice(&mut u, json, None, &ImportOptions::default())?;
/// assert!(scene.nodes_by_name.contains_key("empty"));
/// let bad = import_slice(&mut u, b"{not json", None, &ImportOptions::default());
/// assert!(matches!(bad, Err(GltfError::Malformed(_))));
/// # Ok::<(), GltfError>(())
/// ```
pub fn import_slice(
    u: &mut VirtualUniverse,
    bytes: &[u8],
    base: Option<&Path>,
    options: &ImportOptions,
) -> Result<Imported, GltfError> {
    // A .glb's BIN chunk is read where it lies in `bytes` (not copied); the JSON is parsed alone.
    let (json, bin) = if bytes.starts_with(b"glTF") {
        check::glb_header(bytes)?;
        let glb = gltf::Glb::from_slice(bytes).map_err(from_gltf)?;
        (glb.json, glb.bin)
    } else {
        (Cow::Borrowed(bytes), None)
    };
    let gltf::Gltf { document, .. } = gltf::Gltf::from_slice_without_validation(&json).map_err(from_gltf)?;
    let json = document.into_json();
    check::before_validation(&json)?;
    let doc = Document::from_json(json).map_err(from_gltf)?;
    check::uris(&doc, base.is_some())?;
    check::hierarchy(&doc)?;
    let buffers = load_buffers(&doc, base, bin)?;
    check::views(&doc, &buffers)?;
    check::accessors(&doc, &buffers)?;
    let plan = Plan::read(&doc, &buffers, base, options)?;
    plan.build(u)
}

/// An asset's buffers: the .glb's BIN chunk borrowed from the input, others read from their uris.
pub(crate) struct Buffers<'a> {
    data: Vec<Cow<'a, [u8]>>,
    /// Owned copies in the `gltf` crate's type, made only when an image is read from a buffer view.
    owned: std::cell::OnceCell<Vec<gltf::buffer::Data>>,
}

impl Buffers<'_> {
    /// Buffer `i`'s bytes.
    pub(crate) fn get(&self, i: usize) -> Option<&[u8]> {
        self.data.get(i).map(|d| &d[..])
    }

    /// The buffers as the `gltf` crate's image reader takes them (copied once, at the first call).
    fn as_gltf(&self) -> &[gltf::buffer::Data] {
        self.owned.get_or_init(|| self.data.iter().map(|d| gltf::buffer::Data(d.to_vec())).collect())
    }
}

fn load_buffers<'a>(doc: &Document, base: Option<&Path>, bin: Option<Cow<'a, [u8]>>) -> Result<Buffers<'a>, GltfError> {
    let mut bin = bin;
    let mut data = Vec::new();
    for b in doc.buffers() {
        let uri = match b.source() {
            gltf::buffer::Source::Uri(u) => Some(u),
            gltf::buffer::Source::Bin => None,
        };
        let bytes = match (b.source(), bin.take()) {
            // The chunk where it lies, when it is whole 4-byte words (the `gltf` crate's reader pads to them).
            (gltf::buffer::Source::Bin, Some(chunk)) if chunk.len() % 4 == 0 => chunk,
            (source, chunk) => {
                // A uri's buffer leaves the BIN chunk to the next buffer without one.
                let (mut blob, kept) = match source {
                    gltf::buffer::Source::Bin => (chunk.map(Cow::into_owned), None),
                    gltf::buffer::Source::Uri(_) => (None, chunk),
                };
                bin = kept;
                let read = gltf::buffer::Data::from_source_and_blob(source, base, &mut blob).map_err(|e| match e {
                    gltf::Error::MissingBlob => GltfError::MissingBuffer {
                        buffer: b.index(),
                        reason: "it has no uri, and there is no (unused) .glb BIN chunk".into(),
                    },
                    gltf::Error::Base64(e) => GltfError::BadUri {
                        uri: short_uri(uri.unwrap_or_default()),
                        reason: format!("its base64 does not decode: {e}"),
                    },
                    gltf::Error::Io(source) => {
                        GltfError::Io { path: base.unwrap_or(Path::new("")).join(uri.unwrap_or_default()), source }
                    }
                    other => from_gltf(other),
                })?;
                Cow::Owned(read.0)
            }
        };
        data.push(bytes);
    }
    Ok(Buffers { data, owned: std::cell::OnceCell::new() })
}

/// A primitive's geometry and material index (`None`: glTF's default material).
/// A primitive's geometry, its morph targets (each the whole geometry displaced) and its material.
type PlannedPrimitive = (GeometryArray, Vec<GeometryArray>, Option<usize>);

/// The most morph targets a primitive may have (each one is a copy of its geometry).
const MAX_MORPH_TARGETS: usize = 256;

/// Everything read from the asset, before anything is added to the universe.
struct Plan {
    /// The nodes to make, parents before children: (glTF index, parent's glTF index, transform).
    nodes: Vec<(usize, Option<usize>, Transform3D)>,
    names: Vec<Option<String>>,
    /// Per glTF node: its mesh, light and camera.
    node_mesh: Vec<Option<usize>>,
    /// Per node: its morph weights (glTF `node.weights`, else its mesh's, else zeros).
    node_weights: Vec<Vec<f32>>,
    node_light: Vec<Option<Light>>,
    node_camera: Vec<Option<View>>,
    /// Per used mesh: its primitives' geometry and material (`None`: glTF's default material).
    meshes: Vec<Option<Vec<PlannedPrimitive>>>,
    /// Per used material.
    materials: Vec<Option<Appearance>>,
    node_count: usize,
    mesh_count: usize,
    animation: Option<super::animation::Planned>,
    animations: Vec<String>,
    warnings: Vec<String>,
}

fn to_transform(node: &gltf::Node) -> Result<Transform3D, GltfError> {
    let bad = |e: SceneGraphError| GltfError::BadNode { node: node.index(), reason: format!("its transform: {e}") };
    let t = match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            Transform3D::from_dmat4(Mat4::from_cols_array_2d(&matrix).as_dmat4()).map_err(bad)?
        }
        gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
            let q = DQuat::from_array(rotation.map(f64::from));
            let q = if q.length() > 0.0 { q.normalize() } else { DQuat::IDENTITY };
            Transform3D::from_scale_rotation_translation_f64(
                DVec3::from_array(scale.map(f64::from)),
                q,
                DVec3::from_array(translation.map(f64::from)),
            )
            .map_err(bad)?
        }
    };
    if !t.is_finite() {
        return Err(bad(SceneGraphError::NonFinite { what: "transform" }));
    }
    if !t.is_affine() {
        return Err(bad(SceneGraphError::NotAffine));
    }
    Ok(t)
}

impl Plan {
    fn read(
        doc: &Document,
        buffers: &Buffers,
        base: Option<&Path>,
        options: &ImportOptions,
    ) -> Result<Self, GltfError> {
        let scene = match options.scene {
            Some(i) => doc.scenes().nth(i),
            None => doc.default_scene().or_else(|| doc.scenes().next()),
        }
        .ok_or(GltfError::NoScene { index: options.scene, count: doc.scenes().len() })?;
        let n = doc.nodes().len();
        let mut plan = Plan {
            nodes: Vec::new(),
            names: vec![None; n],
            node_mesh: vec![None; n],
            node_weights: vec![Vec::new(); n],
            node_light: vec![None; n],
            node_camera: vec![None; n],
            meshes: vec![None; doc.meshes().len()],
            materials: vec![None; doc.materials().len()],
            node_count: n,
            mesh_count: doc.meshes().len(),
            animation: None,
            animations: Vec::new(),
            warnings: Vec::new(),
        };
        let mut textures: HashMap<usize, Arc<Texture2D>> = HashMap::new();
        // Depth first with an explicit stack: a deep chain of nodes cannot overflow the call stack.
        let mut stack: Vec<(gltf::Node, Option<usize>)> = {
            let mut roots: Vec<_> = scene.nodes().map(|r| (r, None)).collect();
            roots.reverse();
            roots
        };
        let mut skinned = 0usize;
        while let Some((node, parent)) = stack.pop() {
            let i = node.index();
            plan.nodes.push((i, parent, to_transform(&node)?));
            plan.names[i] = node.name().map(str::to_owned);
            if node.skin().is_some() {
                skinned += 1;
            }
            if let Some(mesh) = node.mesh() {
                plan.node_mesh[i] = Some(mesh.index());
                plan.node_weights[i] = node.weights().or(mesh.weights()).map(<[f32]>::to_vec).unwrap_or_default();
                if plan.node_weights[i].iter().any(|w| !w.is_finite()) {
                    return Err(GltfError::BadNode { node: i, reason: "a morph weight is not finite".into() });
                }
                if plan.meshes[mesh.index()].is_none() {
                    let mut prims = Vec::new();
                    for prim in mesh.primitives() {
                        let g = read_primitive(&mesh, &prim, buffers, &mut plan.warnings)?;
                        let targets = read_targets(&mesh, &prim, buffers, &g)?;
                        let material = prim.material().index();
                        if let Some(m) = material
                            && plan.materials[m].is_none()
                        {
                            let a = read_material(&prim.material(), buffers, base, &mut textures, &mut plan)?;
                            plan.materials[m] = Some(a);
                        }
                        prims.push((g, targets, material));
                    }
                    plan.meshes[mesh.index()] = Some(prims);
                }
            }
            if let Some(light) = node.light() {
                plan.node_light[i] = Some(read_light(&node, &light)?);
            }
            if let Some(camera) = node.camera() {
                match read_camera(&camera) {
                    Ok(view) => plan.node_camera[i] = Some(view),
                    Err(why) => plan.warnings.push(format!("node {i}: camera {} skipped: {why}", camera.index())),
                }
            }
            let first = stack.len();
            stack.extend(node.children().map(|c| (c, Some(i))));
            stack[first..].reverse();
        }
        if skinned > 0 {
            plan.warnings
                .push(format!("{skinned} skinned node(s): skins are not imported, the meshes are drawn unskinned"));
        }
        for a in doc.animations() {
            plan.animations.push(a.name().map_or_else(|| format!("animation {}", a.index()), str::to_owned));
        }
        if let Some(i) = options.animation {
            let anim = doc.animations().nth(i).ok_or_else(|| GltfError::BadAnimation {
                animation: i,
                reason: format!("there are {} animations", doc.animations().len()),
            })?;
            plan.animation = Some(super::animation::read(&anim, buffers, &mut plan.warnings)?);
        }
        let skipped: Vec<&str> = plan
            .animations
            .iter()
            .enumerate()
            .filter(|(i, _)| options.animation != Some(*i))
            .map(|(_, n)| n.as_str())
            .collect();
        if !skipped.is_empty() {
            plan.warnings.push(format!("animations not imported: {}", skipped.join(", ")));
        }
        let unused: Vec<&str> = doc
            .extensions_used()
            .filter(|e| !json_extension_handled(e) && !doc.extensions_required().any(|r| r == *e))
            .collect();
        if !unused.is_empty() {
            plan.warnings.push(format!("optional extensions ignored: {}", unused.join(", ")));
        }
        Ok(plan)
    }

    /// Adds the plan to the universe; on an error, removes what it added.
    fn build(self, u: &mut VirtualUniverse) -> Result<Imported, GltfError> {
        let root = u.new_branch_group();
        let mut geometries: Vec<GeometryId> = Vec::new();
        let mut appearances: Vec<AppearanceId> = Vec::new();
        let mut views: Vec<ViewId> = Vec::new();
        let result = self.build_into(u, root, &mut geometries, &mut appearances, &mut views);
        if result.is_err() {
            // Every node made hangs below `root`; the geometries and appearances are then unused.
            let _ = u.delete_subgraph(root);
            for g in geometries {
                let _ = u.remove_geometry(g);
            }
            for a in appearances {
                let _ = u.remove_appearance(a);
            }
            for v in views {
                let _ = u.remove_view(v);
            }
        }
        result
    }

    fn build_into(
        self,
        u: &mut VirtualUniverse,
        root: NodeId,
        geometries: &mut Vec<GeometryId>,
        appearances: &mut Vec<AppearanceId>,
        views: &mut Vec<ViewId>,
    ) -> Result<Imported, GltfError> {
        let mut warnings = self.warnings;
        let material_ids: Vec<Option<AppearanceId>> = self
            .materials
            .into_iter()
            .map(|m| {
                m.map(|a| {
                    let id = u.add_appearance(a);
                    appearances.push(id);
                    id
                })
            })
            .collect();
        let mut default_material = None;
        // Per mesh, per primitive: its geometry, its morph targets' geometries, its appearance.
        type BuiltPrimitive = (GeometryId, Vec<GeometryId>, Option<AppearanceId>);
        let mut meshes: Vec<Vec<BuiltPrimitive>> = vec![Vec::new(); self.mesh_count];
        for (m, prims) in self.meshes.into_iter().enumerate() {
            for (g, targets, material) in prims.into_iter().flatten() {
                let id = u.add_geometry(g);
                geometries.push(id);
                let targets: Vec<GeometryId> = targets
                    .into_iter()
                    .map(|t| {
                        let t = u.add_geometry(t);
                        geometries.push(t);
                        t
                    })
                    .collect();
                let a = match material {
                    Some(k) => material_ids[k],
                    None => Some(*default_material.get_or_insert_with(|| {
                        let id = u.add_appearance(Appearance::new().with_material(pbr_to_phong(
                            Vec3::ONE,
                            1.0,
                            1.0,
                            Vec3::ZERO,
                        )));
                        appearances.push(id);
                        id
                    })),
                };
                meshes[m].push((id, targets, a));
            }
        }
        let mut nodes: Vec<Option<NodeId>> = vec![None; self.node_count];
        // The Morphs made for each glTF node (one per primitive with morph targets).
        let mut node_morphs: Vec<Vec<NodeId>> = vec![Vec::new(); self.node_count];
        let mut nodes_by_name = HashMap::new();
        let mut node_light = self.node_light;
        let mut node_camera = self.node_camera;
        for (i, parent, t) in self.nodes {
            let tg = u.try_new_transform_group(t)?;
            let parent_id = parent.and_then(|p| nodes[p]).unwrap_or(root);
            u.add_child(parent_id, tg)?;
            nodes[i] = Some(tg);
            if let Some(name) = &self.names[i] {
                if nodes_by_name.contains_key(name) {
                    warnings.push(format!("node {i}: the name {name:?} is taken; look it up by index"));
                } else {
                    nodes_by_name.insert(name.clone(), tg);
                }
            }
            if let Some(m) = self.node_mesh[i] {
                for (g, targets, a) in &meshes[m] {
                    if targets.is_empty() {
                        let shape = u.new_shape(&[*g], *a)?;
                        u.add_child(tg, shape)?;
                        continue;
                    }
                    // glTF blends base + Σ wₖ·(targetₖ − base); Java3D's Morph Σ wₖ·geometryₖ with weights summing
                    // to 1: the base takes 1 − Σ wₖ, each target's geometry wₖ (missing weights are 0).
                    let w: Vec<f32> =
                        (0..targets.len()).map(|k| self.node_weights[i].get(k).copied().unwrap_or(0.0)).collect();
                    let mut weights = vec![1.0 - w.iter().sum::<f32>()];
                    weights.extend(&w);
                    let mut all = vec![*g];
                    all.extend(targets);
                    let morph = u.new_morph(&all, &weights, *a)?;
                    u.set_capability(morph, crate::capability::Capability::AllowWeightsWrite)?;
                    u.add_child(tg, morph)?;
                    node_morphs[i].push(morph);
                }
            }
            if let Some(light) = node_light[i].take() {
                let l = u.new_light(light)?;
                u.add_child(tg, l)?;
            }
            if let Some(view) = node_camera[i].take() {
                let vp = u.new_view_platform(ViewPlatform::default())?;
                u.add_child(tg, vp)?;
                let id = u.add_view(View { view_platform: Some(vp), ..view })?;
                views.push(id);
            }
        }
        let mut behaviors = Vec::new();
        if let Some(anim) = self.animation {
            for track in anim.tracks {
                let Some(tg) = nodes[track.node] else {
                    warnings.push(format!("animation: node {} is not in the scene", track.node));
                    continue;
                };
                let everywhere = BoundingSphere::new(Vec3::ZERO, 1.0e30)?;
                if let Some(keys) = &track.weights {
                    if node_morphs[track.node].is_empty() {
                        warnings.push(format!("animation: node {} has weights but no morph targets", track.node));
                    }
                    for &morph in &node_morphs[track.node] {
                        let targets = match u.node_kind(morph)? {
                            crate::node::NodeKind::Morph(m) => m.geometries.len().saturating_sub(1),
                            _ => 0,
                        };
                        if keys.iter().any(|w| w.len() != targets) {
                            warnings.push(format!(
                                "animation: node {}: {} weights a key for {targets} morph targets; not animated",
                                track.node,
                                keys[0].len()
                            ));
                            continue;
                        }
                        // The Morph's weights: the base takes what the targets leave.
                        let full: Vec<Vec<f32>> = keys
                            .iter()
                            .map(|w| std::iter::once(1.0 - w.iter().sum::<f32>()).chain(w.iter().copied()).collect())
                            .collect();
                        let path = crate::interpolate::MorphWeightsPathInterpolator::new(
                            u,
                            crate::interpolate::Alpha::new(-1, anim.duration_ms)?,
                            morph,
                            track.knots.clone(),
                            full,
                        )?;
                        let b = u.new_behavior(Box::new(path), Some(everywhere.into()))?;
                        u.add_child(root, b)?;
                        behaviors.push(b);
                    }
                }
                if !track.moves {
                    continue;
                }
                u.set_capability(tg, crate::graph::Capability::AllowTransformWrite)?;
                let interpolator = crate::interpolate::RotPosScalePathInterpolator::trs_path(
                    crate::interpolate::Alpha::new(-1, anim.duration_ms)?,
                    tg,
                    Transform3D::IDENTITY,
                    track.knots,
                    track.positions,
                    track.rotations,
                    track.scales,
                    crate::interpolate::RotationBlend::Slerp,
                )?;
                let b = u.new_behavior(Box::new(interpolator), Some(everywhere.into()))?;
                u.add_child(root, b)?;
                behaviors.push(b);
            }
        }
        Ok(Imported {
            behaviors,
            root,
            nodes,
            nodes_by_name,
            meshes: meshes.into_iter().map(|p| p.into_iter().map(|(g, _, _)| g).collect()).collect(),
            views: views.clone(),
            animations: self.animations,
            warnings,
        })
    }
}

/// Extensions the importer maps (others in `extensionsUsed` are reported as ignored).
fn json_extension_handled(name: &str) -> bool {
    matches!(name, "KHR_lights_punctual" | "KHR_texture_transform")
}

/// Whether the accessor is one of `dims` with one of `types` (integer types normalized where `normalized_ints`).
fn expect(
    a: &gltf::Accessor,
    dims: &[Dimensions],
    types: &[DataType],
    normalized_ints: bool,
    what: &str,
) -> Result<(), String> {
    let ok_dims = dims.contains(&a.dimensions());
    let ok_type = types.contains(&a.data_type());
    let ok_norm = a.data_type() == DataType::F32 || a.normalized() == normalized_ints;
    if ok_dims && ok_type && ok_norm {
        Ok(())
    } else {
        Err(format!(
            "{what} is accessor {} of {:?} {:?}{}, expected {dims:?} of {types:?}{}",
            a.index(),
            a.dimensions(),
            a.data_type(),
            if a.normalized() { " normalized" } else { "" },
            if normalized_ints { " (integers normalized)" } else { "" }
        ))
    }
}

/// A primitive's morph targets, each as the whole geometry displaced by the target's POSITION (and NORMAL)
/// displacements. Tangent displacements are not used (the core has no tangents).
fn read_targets(
    mesh: &gltf::Mesh,
    prim: &gltf::Primitive,
    buffers: &Buffers,
    base: &GeometryArray,
) -> Result<Vec<GeometryArray>, GltfError> {
    use DataType::F32;
    use Dimensions::Vec3 as V3;
    let (m, p) = (mesh.index(), prim.index());
    let bad = |reason: String| GltfError::BadPrimitive { mesh: m, primitive: p, reason };
    let targets: Vec<_> = prim.morph_targets().collect();
    if targets.len() > MAX_MORPH_TARGETS {
        return Err(bad(format!("{} morph targets (at most {MAX_MORPH_TARGETS} are read)", targets.len())));
    }
    let n = base.vertex_count();
    for (k, t) in targets.iter().enumerate() {
        for (a, what) in [(t.positions(), "POSITION"), (t.normals(), "NORMAL")] {
            if let Some(a) = a {
                expect(&a, &[V3], &[F32], false, what).map_err(|e| bad(format!("morph target {k}: {e}")))?;
                if a.count() != n {
                    return Err(bad(format!("morph target {k}: {what} has {} elements, POSITION {n}", a.count())));
                }
            }
        }
    }
    let reader = prim.reader(|b| buffers.get(b.index()));
    let d = base.data();
    let mut out = Vec::with_capacity(targets.len());
    for (k, (positions, normals, _)) in reader.read_morph_targets().enumerate() {
        let short = || bad(format!("morph target {k} could not be read"));
        let mut g = base.clone();
        if let Some(dp) = positions {
            let coords: Vec<f32> =
                dp.zip(0..n).flat_map(|(v, i)| (d.coordinate(i) + Vec3::from_array(v)).to_array()).collect();
            if coords.len() != 3 * n {
                return Err(short());
            }
            if coords.iter().any(|c| !c.is_finite()) {
                return Err(bad(format!("morph target {k}: a displaced position is not finite")));
            }
            g.set_coordinates(0, &coords).map_err(|e| bad(format!("morph target {k}: {e}")))?;
        }
        if let (Some(dn), true) = (normals, base.format().normals) {
            let normals: Vec<f32> = dn
                .zip(0..n)
                .flat_map(|(v, i)| (d.normal(i).unwrap_or(Vec3::Z) + Vec3::from_array(v)).to_array())
                .collect();
            if normals.len() != 3 * n {
                return Err(short());
            }
            g.set_normals(0, &normals).map_err(|e| bad(format!("morph target {k}: {e}")))?;
        }
        out.push(g);
    }
    Ok(out)
}

/// The bytes of a non-sparse accessor whose elements lie packed one after another in its buffer view (no stride
/// gap), straight from the buffer; `None` for any other accessor (the `gltf` crate's reader takes those).
fn packed_bytes<'a>(a: &gltf::Accessor, buffers: &'a Buffers) -> Option<&'a [u8]> {
    if a.sparse().is_some() || a.normalized() {
        return None;
    }
    let view = a.view()?;
    let element = a.size();
    if view.stride().is_some_and(|s| s != element) {
        return None;
    }
    let start = view.offset().checked_add(a.offset())?;
    let end = start.checked_add(a.count().checked_mul(element)?)?;
    if end > view.offset().checked_add(view.length())? {
        return None;
    }
    buffers.get(view.buffer().index())?.get(start..end)
}

/// A packed float accessor's values (glTF is little-endian), read at the speed of copying them.
fn packed_f32(a: &gltf::Accessor, buffers: &Buffers) -> Option<Vec<f32>> {
    if a.data_type() != DataType::F32 {
        return None;
    }
    let bytes = packed_bytes(a, buffers)?;
    Some(little_endian_words(bytes, f32::from_le_bytes))
}

/// 4-byte little-endian words: one copy of the bytes where they are aligned words on a little-endian machine,
/// decoded one by one elsewhere.
fn little_endian_words<T: bytemuck::Pod>(bytes: &[u8], decode: fn([u8; 4]) -> T) -> Vec<T> {
    match bytemuck::try_cast_slice::<u8, T>(bytes) {
        Ok(words) if cfg!(target_endian = "little") => words.to_vec(),
        _ => bytes.chunks_exact(4).map(|b| decode([b[0], b[1], b[2], b[3]])).collect(),
    }
}

/// A packed index accessor's values as u32.
fn packed_indices(a: &gltf::Accessor, buffers: &Buffers) -> Option<Vec<u32>> {
    let bytes = packed_bytes(a, buffers)?;
    match a.data_type() {
        DataType::U32 => Some(little_endian_words(bytes, u32::from_le_bytes)),
        DataType::U16 => Some(bytes.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]]) as u32).collect()),
        DataType::U8 => Some(bytes.iter().map(|&b| b as u32).collect()),
        _ => None,
    }
}

fn read_primitive(
    mesh: &gltf::Mesh,
    prim: &gltf::Primitive,
    buffers: &Buffers,
    warnings: &mut Vec<String>,
) -> Result<GeometryArray, GltfError> {
    use DataType::{F32, U8, U16, U32};
    use Dimensions::{Scalar, Vec2, Vec3 as V3, Vec4};
    let (m, p) = (mesh.index(), prim.index());
    let bad = |reason: String| GltfError::BadPrimitive { mesh: m, primitive: p, reason };
    let reader = prim.reader(|b| buffers.get(b.index()));
    let pos = prim.get(&Semantic::Positions).ok_or_else(|| bad("no POSITION attribute".into()))?;
    expect(&pos, &[V3], &[F32], false, "POSITION").map_err(bad)?;
    let n = pos.count();
    let count_of = |a: &gltf::Accessor, what: &str| {
        if a.count() == n { Ok(()) } else { Err(bad(format!("{what} has {} elements, POSITION {n}", a.count()))) }
    };
    let short = |what: &str| bad(format!("{what} could not be read"));
    let coords: Vec<f32> = match packed_f32(&pos, buffers) {
        Some(c) => c,
        None => reader.read_positions().ok_or_else(|| short("POSITION"))?.flatten().collect(),
    };
    let mut normals = None;
    if let Some(a) = prim.get(&Semantic::Normals) {
        expect(&a, &[V3], &[F32], false, "NORMAL").map_err(bad)?;
        count_of(&a, "NORMAL")?;
        normals = Some(match packed_f32(&a, buffers) {
            Some(n) => n,
            None => reader.read_normals().ok_or_else(|| short("NORMAL"))?.flatten().collect::<Vec<f32>>(),
        });
    }
    let mut colors = None;
    if let Some(a) = prim.get(&Semantic::Colors(0)) {
        expect(&a, &[V3, Vec4], &[F32, U8, U16], true, "COLOR_0").map_err(bad)?;
        count_of(&a, "COLOR_0")?;
        let c = reader.read_colors(0).ok_or_else(|| short("COLOR_0"))?;
        colors = Some(if a.dimensions() == Vec4 {
            (true, c.into_rgba_f32().flatten().collect::<Vec<f32>>())
        } else {
            (false, c.into_rgb_f32().flatten().collect())
        });
    }
    let mut tex_coords = None;
    if let Some(a) = prim.get(&Semantic::TexCoords(0)) {
        expect(&a, &[Vec2], &[F32, U8, U16], true, "TEXCOORD_0").map_err(bad)?;
        count_of(&a, "TEXCOORD_0")?;
        let uv = reader.read_tex_coords(0).ok_or_else(|| short("TEXCOORD_0"))?.into_f32();
        // glTF's v runs down the image, Java3D's t up it.
        tex_coords = Some(uv.flat_map(|[s, t]| [s, 1.0 - t]).collect::<Vec<f32>>());
    }
    let ignored: Vec<String> = prim
        .attributes()
        .map(|(s, _)| s)
        .filter(|s| {
            !matches!(s, Semantic::Positions | Semantic::Normals | Semantic::Colors(0) | Semantic::TexCoords(0))
        })
        .map(|s| s.to_string())
        .collect();
    if !ignored.is_empty() {
        warnings.push(format!("mesh {m} primitive {p}: attributes not imported: {}", ignored.join(", ")));
    }
    let mut indices: Option<Vec<u32>> = match prim.indices() {
        Some(a) => {
            expect(&a, &[Scalar], &[U8, U16, U32], false, "indices").map_err(bad)?;
            Some(match packed_indices(&a, buffers) {
                Some(ix) => ix,
                None => reader.read_indices().ok_or_else(|| short("indices"))?.into_u32().collect(),
            })
        }
        None => None,
    };
    let count = indices.as_ref().map_or(n, Vec::len);
    let count32 = u32::try_from(count).map_err(|_| bad(format!("{count} vertices is more than a strip can count")))?;
    let primitive = match prim.mode() {
        Mode::Points => Primitive::Points,
        Mode::Lines => Primitive::Lines,
        Mode::LineStrip => Primitive::LineStrips(vec![count32]),
        Mode::LineLoop => {
            // A closed strip: the first vertex again at the end.
            let ix = indices.get_or_insert_with(|| (0..count32).collect());
            let first = *ix.first().ok_or_else(|| bad("an empty line loop".into()))?;
            ix.push(first);
            Primitive::LineStrips(vec![count32.checked_add(1).ok_or_else(|| bad("too many vertices".into()))?])
        }
        Mode::Triangles => Primitive::Triangles,
        Mode::TriangleStrip => Primitive::TriangleStrips(vec![count32]),
        Mode::TriangleFan => Primitive::TriangleFans(vec![count32]),
    };
    let mut builder = GeometryBuilder::new(primitive).coordinates(coords);
    if let Some(n) = normals {
        builder = builder.normals(n);
    }
    builder = match colors {
        Some((true, c)) => builder.colors4(c),
        Some((false, c)) => builder.colors3(c),
        None => builder,
    };
    if let Some(t) = tex_coords {
        builder = builder.tex_coords2(t);
    }
    if let Some(ix) = indices {
        builder = builder.indices(ix);
    }
    builder.build().map_err(|e| match e {
        SceneGraphError::IndexOutOfRange { position, value, vertex_count } => {
            GltfError::IndexOutOfRange { mesh: m, primitive: p, position, value, vertex_count }
        }
        other => bad(other.to_string()),
    })
}

fn read_material(
    mat: &gltf::Material,
    buffers: &Buffers,
    base: Option<&Path>,
    textures: &mut HashMap<usize, Arc<Texture2D>>,
    plan: &mut Plan,
) -> Result<Appearance, GltfError> {
    let pbr = mat.pbr_metallic_roughness();
    let [r, g, b, alpha] = pbr.base_color_factor();
    let material = pbr_to_phong(
        Vec3::new(r, g, b),
        pbr.metallic_factor(),
        pbr.roughness_factor(),
        Vec3::from_array(mat.emissive_factor()),
    );
    let mut a = Appearance::new().with_material(material);
    let label = mat.index().map_or("default".to_owned(), |i| i.to_string());
    match mat.alpha_mode() {
        gltf::material::AlphaMode::Opaque => {}
        gltf::material::AlphaMode::Mask => {
            a = a.with_rendering(RenderingAttributes {
                alpha_test_value: mat.alpha_cutoff().unwrap_or(0.5),
                ..RenderingAttributes::default()
            });
        }
        gltf::material::AlphaMode::Blend => {
            a = a.with_transparency(TransparencyAttributes {
                mode: TransparencyMode::Blended,
                transparency: (1.0 - alpha).clamp(0.0, 1.0),
            });
        }
    }
    if mat.double_sided() {
        a = a.with_polygon(PolygonAttributes {
            cull_face: CullFace::None,
            back_face_normal_flip: true,
            ..PolygonAttributes::default()
        });
    }
    if let Some(info) = pbr.base_color_texture() {
        if info.tex_coord() != 0 {
            plan.warnings.push(format!(
                "material {label}: the base colour texture uses TEXCOORD_{}, only TEXCOORD_0 is imported",
                info.tex_coord()
            ));
        }
        let tex = info.texture();
        let texture = match textures.get(&tex.index()) {
            Some(t) => t.clone(),
            None => {
                let t = Arc::new(read_texture(&tex, buffers, base, &mut plan.warnings)?);
                textures.insert(tex.index(), t.clone());
                t
            }
        };
        let transform = match info.texture_transform() {
            Some(tt) => {
                let [ox, oy] = tt.offset();
                let [sx, sy] = tt.scale();
                // KHR_texture_transform: T · R · S in glTF's uv, with R turning by −rotation. In Java3D's (s, t)
                // = (u, 1 − v) it is F · M · F, F the flip.
                let m = Mat4::from_translation(glam::Vec3::new(ox, oy, 0.0))
                    * Mat4::from_rotation_z(-tt.rotation())
                    * Mat4::from_scale(glam::Vec3::new(sx, sy, 1.0));
                let flip = Mat4::from_translation(glam::Vec3::Y) * Mat4::from_scale(glam::Vec3::new(1.0, -1.0, 1.0));
                flip * m * flip
            }
            None => Mat4::IDENTITY,
        };
        a = a.with_texture(
            texture,
            TextureAttributes { mode: TextureMode::Modulate, transform, ..TextureAttributes::default() },
        );
    }
    let mut skipped = Vec::new();
    if pbr.metallic_roughness_texture().is_some() {
        skipped.push("metallicRoughnessTexture");
    }
    if mat.normal_texture().is_some() {
        skipped.push("normalTexture");
    }
    if mat.occlusion_texture().is_some() {
        skipped.push("occlusionTexture");
    }
    if mat.emissive_texture().is_some() {
        skipped.push("emissiveTexture");
    }
    if !skipped.is_empty() {
        plan.warnings.push(format!("material {label}: not imported: {}", skipped.join(", ")));
    }
    Ok(a)
}

fn read_texture(
    tex: &gltf::Texture,
    buffers: &Buffers,
    base: Option<&Path>,
    warnings: &mut Vec<String>,
) -> Result<Texture2D, GltfError> {
    let img = tex.source();
    let bad = |reason: String| GltfError::Image { image: img.index(), reason };
    // Data URIs need some base to be read at all; external uris were refused without one already.
    let fallback = PathBuf::new();
    let data = gltf::image::Data::from_source(img.source(), Some(base.unwrap_or(&fallback)), buffers.as_gltf())
        .map_err(|e| bad(e.to_string()))?;
    let rgba = to_rgba(&data)
        .ok_or_else(|| bad(format!("{}×{} pixels of {:?} do not add up", data.width, data.height, data.format)))?;
    let mut t = Texture2D::from_image(rgba).map_err(|e| bad(e.to_string()))?;
    let sampler = tex.sampler();
    let wrap = |w: gltf::texture::WrappingMode, axis: &str, warnings: &mut Vec<String>| match w {
        gltf::texture::WrappingMode::ClampToEdge => BoundaryMode::Clamp,
        gltf::texture::WrappingMode::Repeat => BoundaryMode::Wrap,
        gltf::texture::WrappingMode::MirroredRepeat => {
            warnings.push(format!("texture {}: mirrored repeat in {axis} imported as repeat", tex.index()));
            BoundaryMode::Wrap
        }
    };
    t.boundary_s = wrap(sampler.wrap_s(), "s", warnings);
    t.boundary_t = wrap(sampler.wrap_t(), "t", warnings);
    use gltf::texture::{MagFilter, MinFilter};
    t.mag_filter = match sampler.mag_filter() {
        Some(MagFilter::Nearest) => Filter::Nearest,
        _ => Filter::Linear,
    };
    (t.min_filter, t.mipmaps) = match sampler.min_filter() {
        Some(MinFilter::Nearest) => (Filter::Nearest, false),
        Some(MinFilter::Linear) | None => (Filter::Linear, false),
        Some(MinFilter::NearestMipmapNearest | MinFilter::NearestMipmapLinear) => (Filter::Nearest, true),
        Some(MinFilter::LinearMipmapNearest | MinFilter::LinearMipmapLinear) => (Filter::Linear, true),
    };
    Ok(t)
}

/// The decoded image as 8-bit RGBA (grey as grey, 16-bit by its high byte, float clamped to 0–1).
fn to_rgba(d: &gltf::image::Data) -> Option<image::RgbaImage> {
    use gltf::image::Format::*;
    let px = d.pixels.as_slice();
    let f = |b: &[u8]| (f32::from_le_bytes([b[0], b[1], b[2], b[3]]).clamp(0.0, 1.0) * 255.0).round() as u8;
    let out: Vec<u8> = match d.format {
        R8 => px.iter().flat_map(|&l| [l, l, l, 255]).collect(),
        R8G8 => px.chunks_exact(2).flat_map(|c| [c[0], c[0], c[0], c[1]]).collect(),
        R8G8B8 => px.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect(),
        R8G8B8A8 => px.to_vec(),
        R16 => px.chunks_exact(2).flat_map(|c| [c[1], c[1], c[1], 255]).collect(),
        R16G16 => px.chunks_exact(4).flat_map(|c| [c[1], c[1], c[1], c[3]]).collect(),
        R16G16B16 => px.chunks_exact(6).flat_map(|c| [c[1], c[3], c[5], 255]).collect(),
        R16G16B16A16 => px.chunks_exact(8).flat_map(|c| [c[1], c[3], c[5], c[7]]).collect(),
        R32G32B32FLOAT => px.chunks_exact(12).flat_map(|c| [f(&c[0..4]), f(&c[4..8]), f(&c[8..12]), 255]).collect(),
        R32G32B32A32FLOAT => {
            px.chunks_exact(16).flat_map(|c| [f(&c[0..4]), f(&c[4..8]), f(&c[8..12]), f(&c[12..16])]).collect()
        }
    };
    image::RgbaImage::from_raw(d.width, d.height, out)
}

fn read_light(node: &gltf::Node, light: &gltf::khr_lights_punctual::Light) -> Result<Light, GltfError> {
    use gltf::khr_lights_punctual::Kind;
    let color = Vec3::from_array(light.color()) * light.intensity();
    // glTF lights sit at their node's origin and shine down its −z; point and spot lights fall off with the
    // inverse square of the distance (attenuation 0, 0, 1) within `range`.
    let inverse_square = Vec3::new(0.0, 0.0, 1.0);
    let mut l = match light.kind() {
        Kind::Directional => Light::directional(color, Vec3::NEG_Z),
        Kind::Point => {
            let mut l = Light::point(color, Vec3::ZERO);
            if let crate::node::LightKind::Point { attenuation, .. } = &mut l.kind {
                *attenuation = inverse_square;
            }
            l
        }
        Kind::Spot { outer_cone_angle, .. } => {
            let mut l = Light::spot(color, Vec3::ZERO, Vec3::NEG_Z, outer_cone_angle, 0.0);
            if let crate::node::LightKind::Spot { attenuation, .. } = &mut l.kind {
                *attenuation = inverse_square;
            }
            l
        }
    };
    if let Some(range) = light.range() {
        l = l.with_influencing_bounds(BoundingSphere { center: Vec3::ZERO, radius: range });
    }
    l.validate()
        .map_err(|e| GltfError::BadNode { node: node.index(), reason: format!("light {}: {e}", light.index()) })?;
    Ok(l)
}

/// A View for a glTF camera. Java3D's field of view is horizontal, glTF's vertical: they are related through the
/// camera's aspect ratio (1 when it gives none).
fn read_camera(camera: &gltf::Camera) -> Result<View, String> {
    let view = match camera.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let aspect = p.aspect_ratio().unwrap_or(1.0);
            let fov = 2.0 * ((p.yfov() * 0.5).tan() * aspect).atan();
            let far = p.zfar().unwrap_or(p.znear() * 1.0e4);
            View { field_of_view: fov, front_clip_distance: p.znear(), back_clip_distance: far, ..View::default() }
        }
        gltf::camera::Projection::Orthographic(o) => View {
            projection_policy: ProjectionPolicy::Parallel,
            parallel_half_width: o.xmag(),
            front_clip_distance: o.znear().max(1e-4),
            back_clip_distance: o.zfar(),
            ..View::default()
        },
    };
    view.validate().map_err(|e| e.to_string())?;
    Ok(view)
}
