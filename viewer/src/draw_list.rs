//! The renderer's first stage: the *draw list* of a frame, built on the CPU from the scene alone — the visible
//! instances (frustum-culled), their lights (Java3D's per-shape selection of at most 8), fog and background, the
//! per-draw uniforms, opaque draws batched into instanced ones, blended ones sorted back to front, and the global
//! uniforms with the sun's shadow matrix. It touches no GPU object, so it is tested without one; the renderer's
//! *prepare* stage then makes its GPU resources and *submit* records and submits them.

use std::sync::Arc;

use glam::{Mat4, Vec3, Vec4};
use scenegraph::{
    CullFace, GeometryArray, GeometryId, LeafKind, LightKind, NodeKind, PointSprite, PolygonMode, Primitive,
    PrimitiveClass, ShadeModel, SpriteShape, Texture2D, TextureMode, TransparencyMode, VirtualUniverse,
};

use crate::error::ViewerError;
use crate::mesh::{MeshSource, Topology};
use crate::shadow::light_matrix;
use crate::uniforms::{Globals, GpuLight, InstanceData, MAX_LIGHTS, Object};

/// Lights that light one shape at most (Java3D's per-shape selection, as its renderer's 8 hardware lights).
pub(crate) const LIGHTS_PER_SHAPE: usize = 8;

/// What a draw's render pipeline is made for (the renderer keeps one pipeline a key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct PipelineKey {
    pub(crate) topology: Topology,
    pub(crate) cull: CullFace,
    pub(crate) blend: bool,
    pub(crate) depth_test: bool,
    pub(crate) depth_write: bool,
    /// A full-screen background image rather than a shape.
    pub(crate) background: bool,
    /// A point sprite: the template per vertex, the points per instance.
    pub(crate) sprite: bool,
    /// A point sprite with a colour per point (a second instance stream).
    pub(crate) sprite_colors: bool,
    /// A point sprite with a scale per point (another instance stream, from a generic vertex attribute).
    pub(crate) sprite_scaled: bool,
    /// A billboard sprite (spanning the eye's axes) rather than a box or sphere.
    pub(crate) billboard: bool,
    /// The fragment work the pipeline's shader is specialised for.
    pub(crate) fragment: FragmentWork,
}

/// What a draw's fragments do, fixed in its pipeline (the shader's override constants) rather than read from its
/// uniforms, so that a rasteriser running shaders on the CPU (Mesa's llvmpipe) never pays for a branch the draw
/// does not take: the flat model's derivatives, a texture fetch, a discard.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub(crate) struct FragmentWork {
    /// 0 flat, 1 Gouraud, 2 Phong (the Object's `flags.x`).
    pub(crate) shade: u8,
    /// Lighting on (`flags.y`).
    pub(crate) lit: bool,
    /// A texture is applied (`extra.z` ≠ 0).
    pub(crate) textured: bool,
    /// Fragments may be discarded: an alpha test or screen-door transparency.
    pub(crate) discards: bool,
    /// Normals come from an object-space normal map (Phong and lit only), turned to the world by the normal
    /// matrix in the draw's uniforms (such draws are never batched).
    pub(crate) normal_mapped: bool,
}

impl PipelineKey {
    /// The shader's override constants for a pipeline of this key (`shadowed`: the frame has a shadow map;
    /// `positional`: its lights include a point or spot light).
    pub(crate) fn constants(self, shadowed: bool, positional: bool) -> [(&'static str, f64); 8] {
        let f = self.fragment;
        [
            ("BILLBOARD", self.billboard as u8 as f64),
            ("POSITIONAL_LIGHTS", positional as u8 as f64),
            ("NORMAL_MAPPED", f.normal_mapped as u8 as f64),
            ("SHADE_MODEL", f.shade as f64),
            ("LIT", f.lit as u8 as f64),
            ("TEXTURED", f.textured as u8 as f64),
            ("DISCARDS", f.discards as u8 as f64),
            ("SHADOWED", shadowed as u8 as f64),
        ]
    }
}

/// One draw call of a frame.
pub(crate) struct Draw {
    pub(crate) key: PipelineKey,
    pub(crate) object: Object,
    pub(crate) mesh: (MeshSource, Topology),
    pub(crate) texture: Option<Arc<Texture2D>>,
    /// The appearance's object-space normal map, where the draw uses it (Phong, lit).
    pub(crate) normal_map: Option<Arc<Texture2D>>,
    pub(crate) depth: f32,
    /// Indices a draw of its mesh takes (set when its mesh is prepared).
    pub(crate) count: u32,
    pub(crate) instances: Vec<InstanceData>,
    /// A point-sprite draw: the geometry whose points are the instances, and how many are drawn.
    pub(crate) sprite: Option<(GeometryId, u32)>,
    /// A scaled sprite's vertex attribute holding the scales.
    pub(crate) scale_attr: Option<usize>,
    /// With shadows on, a hash of its instances' world transforms (f64, not camera-relative): what the shadow map
    /// depends on of the instances, the same for any eye.
    pub(crate) world_key: u64,
}

/// What a frame's list is built for besides the scene.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FrameInput {
    /// World to eye, in f64 (the list is made camera-relative from it).
    pub(crate) view_m: glam::DMat4,
    pub(crate) proj: Mat4,
    /// Whether the sun casts shadows.
    pub(crate) shadows: bool,
    /// The shadow map's depth bias and texel size (the globals' `shadow_params`).
    pub(crate) shadow_params: [f32; 4],
    /// Shape instances expected (the last frame's), to size the walk's list.
    pub(crate) shapes_hint: usize,
}

/// A frame's draw list: what the GPU will draw, in order, with the uniforms it needs.
pub(crate) struct DrawList {
    /// Opaque draws first (instanced where they share everything but the transform), then blended ones back to
    /// front.
    pub(crate) draws: Vec<Draw>,
    pub(crate) globals: Globals,
    pub(crate) background: Vec3,
    pub(crate) background_image: Option<Arc<Texture2D>>,
    /// Whether the sun's shadow map is drawn (the globals hold its matrix then).
    pub(crate) shadow: bool,
    /// What the map depends on besides its casters: the light's box in world coordinates, its direction and the
    /// map's parameters, hashed (the same for any eye).
    pub(crate) shadow_key: u64,
    /// Shape instances culled by the view frustum.
    pub(crate) culled: usize,
    /// Shape instances the walk found.
    pub(crate) shapes: usize,
}

/// Builds the draw list of `u` (its world transforms and bounds up to date) for `frame`.
pub(crate) fn build(u: &VirtualUniverse, frame: &FrameInput) -> Result<DrawList, ViewerError> {
    let (view_m, proj) = (frame.view_m, frame.proj);
    let mut culled = 0usize;
    // Camera-relative rendering: everything the GPU sees is placed relative to the eye, composed in f64 and
    // rounded once, so a scene far from the origin (a DEM in UTM metres, a locale at 1e6) does not jitter.
    let origin = view_m.inverse().transform_point3(glam::DVec3::ZERO);
    let to_origin = glam::DMat4::from_translation(-origin);
    let view_m = (view_m * glam::DMat4::from_translation(origin)).as_mat4();
    let relative = |world: &glam::DMat4| (to_origin * *world).as_mat4();
    let eye_to_world = view_m.inverse();
    let eye = eye_to_world.transform_point3(Vec3::ZERO);
    // Lights (with their world influencing bounds and scopes), fog and background.
    let mut lights: Vec<SceneLight> = Vec::new();
    let mut backgrounds: Vec<(Vec3, Option<Arc<Texture2D>>, scenegraph::Bounds)> = Vec::new();
    let mut fog: Option<(scenegraph::Fog, Option<scenegraph::Bounds>)> = None;
    let mut shapes = Vec::with_capacity(frame.shapes_hint);
    u.for_each_instance(|i| match i.leaf {
        LeafKind::Light => {
            if let Ok(NodeKind::Light(l)) = u.node_kind(i.node)
                && l.enabled
            {
                lights.push(scene_light(l, &relative(&i.local_to_vworld_f64)));
            }
        }
        LeafKind::Background => {
            if let Ok(NodeKind::Background(b)) = u.node_kind(i.node)
                && let Some(bounds) = &b.application_bounds
            {
                backgrounds.push((b.color, b.image.clone(), bounds.transformed(&relative(&i.local_to_vworld_f64))));
            }
        }
        LeafKind::Fog => {
            if let Ok(NodeKind::Fog(f)) = u.node_kind(i.node)
                && fog.is_none()
            {
                let m = relative(&i.local_to_vworld_f64);
                fog = Some((f.clone(), f.influencing_bounds.as_ref().map(|b| b.transformed(&m))));
            }
        }
        LeafKind::Shape | LeafKind::Morph => {
            let key = if frame.shadows { world_key(&i.local_to_vworld_f64) } else { 0 };
            shapes.push((i.node, i.links.to_vec(), relative(&i.local_to_vworld_f64), key))
        }
        _ => {}
    });
    // Java3D: the background whose application bounds hold the viewer, the one centred nearest when several do.
    let (background, background_image) = backgrounds
        .into_iter()
        .filter(|b| b.2.contains_point(eye))
        .min_by(|a, b| a.2.center().distance(eye).total_cmp(&b.2.center().distance(eye)))
        .map_or((Vec3::ZERO, None), |b| (b.0, b.1));
    let shape_count = shapes.len();
    let directional: Vec<usize> = (0..lights.len()).filter(|&k| lights[k].gpu.is_some()).take(MAX_LIGHTS).collect();
    let (fog_kind, fog_params) = match fog.as_ref().map(|f| f.0.kind) {
        Some(scenegraph::FogKind::Linear { front, back }) => (1, [front, back, 0.0, 0.0]),
        Some(scenegraph::FogKind::Exponential { density }) => (2, [density, 0.0, 0.0, 0.0]),
        None => (0, [0.0; 4]),
    };
    let mut globals = Globals {
        view_proj: (proj * view_m).to_cols_array_2d(),
        eye: eye.extend(1.0).to_array(),
        cam_right: eye_to_world.transform_vector3(Vec3::X).normalize_or_zero().extend(0.0).to_array(),
        cam_up: eye_to_world.transform_vector3(Vec3::Y).normalize_or_zero().extend(0.0).to_array(),
        ambient: [1.0; 4],
        counts: [directional.len() as u32, fog_kind, 0, 0],
        fog_color: fog.as_ref().map_or(Vec3::ZERO, |f| f.0.color).extend(1.0).to_array(),
        fog_params,
        shadow_matrix: Mat4::IDENTITY.to_cols_array_2d(),
        shadow_params: frame.shadow_params,
        lights: [GpuLight {
            position: [0.0; 4],
            color: [0.0; 4],
            attenuation: [1.0, 0.0, 0.0, 0.0],
            spot: [0.0, 0.0, -1.0, -2.0],
            spot_extra: [0.0; 4],
        }; MAX_LIGHTS],
    };
    for (slot, &k) in directional.iter().enumerate() {
        globals.lights[slot] = lights[k].gpu.expect("listed lights have a GPU form");
    }
    // The sun: the brightest directional light casts the shadows.
    let sun = frame.shadows.then(|| {
        let luminance = |c: [f32; 4]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        (0..directional.len())
            .filter(|&slot| globals.lights[slot].position[3] == 0.0)
            .max_by(|&a, &b| luminance(globals.lights[a].color).total_cmp(&luminance(globals.lights[b].color)))
    });
    let sun = sun.flatten();
    let frustum = frustum_planes(proj * view_m);
    // What the shadow map must hold: the opaque shapes in view (point sprites aside).
    let mut shadowed = scenegraph::BoundingBox::EMPTY;
    let any_scope = lights.iter().any(|l| !l.scope.is_empty());

    // Draw list: opaque first, blended ones back to front.
    // Opaque shapes that share geometry, pipeline, material and texture become one instanced draw (at the place
    // of the first; only depth-tested, depth-writing opaque draws, whose order does not change the picture).
    let mut draws: Vec<Draw> = Vec::new();
    // Keyed by what the draw's uniforms are made of (appearance, light mask, ambient light, fog), not by the
    // uniform bytes: a small key, hashed once per instance with FxHash.
    type BatchKey = (PipelineKey, (MeshSource, Topology), Option<scenegraph::AppearanceId>, u32, [u32; 3], bool);
    let mut slot: rustc_hash::FxHashMap<BatchKey, usize> = Default::default();
    let no_appearance = scenegraph::Appearance::default();
    for (node, links, world, world_key) in shapes {
        // A Shape3D draws its geometries; a Morph its blend (described by its first geometry here).
        let (appearance, parts): (_, Vec<(MeshSource, &GeometryArray)>) = match u.node_kind(node)? {
            NodeKind::Shape3D(s) => (
                s.appearance,
                s.geometries
                    .iter()
                    .map(|g| Ok((MeshSource::Geometry(*g), u.geometry(*g)?)))
                    .collect::<Result<_, ViewerError>>()?,
            ),
            NodeKind::Morph(m) => match m.geometries.first() {
                Some(g) => (m.appearance, vec![(MeshSource::Morph(node), u.geometry(*g)?)]),
                None => continue,
            },
            _ => continue,
        };
        let app = match appearance {
            Some(a) => u.appearance(a)?,
            None => &no_appearance,
        };
        let sprite = app.point.and_then(|p| p.sprite).filter(|s| s.size.is_finite() && s.size > 0.0);
        let mut local_bounds = u.bounds(node)?;
        if let Some(s) = sprite {
            // The points' box grows by the sprite's reach (half a box diagonal covers every shape), at the largest
            // scale of any point's.
            let largest = parts.iter().map(|(_, g)| largest_scale(g, s)).fold(1.0f32, f32::max);
            let mut b = local_bounds.to_box();
            if !b.is_empty() {
                let reach = Vec3::splat(0.5 * 3f32.sqrt() * s.size * largest);
                (b.lower, b.upper) = (b.lower - reach, b.upper + reach);
            }
            local_bounds = scenegraph::Bounds::Box(b);
        }
        let world_bounds = local_bounds.transformed(&world);
        if outside(&frustum, &world_bounds.to_box()) {
            culled += 1;
            continue;
        }
        if sun.is_some() && sprite.is_none() {
            shadowed = shadowed.combined(&world_bounds.to_box());
        }
        let path = if any_scope {
            scenegraph::ScenePath { locale: None, links, node }.nodes(u).unwrap_or_default()
        } else {
            Vec::new()
        };
        // Java3D: a light lights what its influencing bounds meet (nothing without bounds), within its scope.
        let influences = |l: &SceneLight| {
            l.bounds.as_ref().is_some_and(|b| b.intersects(&world_bounds))
                && (l.scope.is_empty() || l.scope.iter().any(|g| path.contains(g)))
        };
        // Each shape takes the (at most 8) lights that influence it, as Java3D selects them per shape.
        let light_mask = directional
            .iter()
            .enumerate()
            .filter(|(_, k)| influences(&lights[**k]))
            .take(LIGHTS_PER_SHAPE)
            .fold(0u32, |m, (slot, _)| m | (1 << slot));
        let ambient_light: Vec3 = lights.iter().filter(|l| l.gpu.is_none() && influences(l)).map(|l| l.ambient).sum();
        let fogged = fog.as_ref().is_some_and(|(_, b)| b.as_ref().is_some_and(|b| b.intersects(&world_bounds)));
        if app.rendering.is_some_and(|r| !r.visible) {
            continue;
        }
        let instance = instance_data(&world);
        let (object, key) = appearance_uniforms(app, ambient_light, light_mask, fogged, &instance);
        let rendering = app.rendering.unwrap_or_default();
        let poly = app.polygon.unwrap_or_default();
        let [shade, lit, _, _] = object.flags;
        let centre = world.transform_point3(local_bounds.center());
        let depth = view_m.transform_point3(centre).z;
        for &(source, g) in &parts {
            let use_colors = g.format().color != scenegraph::ColorFormat::None && !rendering.ignore_vertex_colors;
            if let (Some(s), MeshSource::Geometry(id)) = (sprite, source)
                && *g.primitive() == Primitive::Points
                && g.indices().is_none()
            {
                let scaled = scale_attr(g, s).is_some();
                let (key, object) = (
                    PipelineKey {
                        sprite_colors: use_colors,
                        sprite_scaled: scaled,
                        fragment: FragmentWork { normal_mapped: false, ..key.fragment },
                        ..key
                    },
                    Object { flags: [shade, lit, use_colors as u32, light_mask], ..object },
                );
                let d = sprite_draw(id, g, s, key, object, &world, app.texture.clone(), depth);
                if let Some(d) = d {
                    draws.push(d);
                }
                continue;
            }
            let topology = match (g.primitive().class(), poly.mode) {
                (PrimitiveClass::Triangles, PolygonMode::Fill) => Topology::Triangles,
                (PrimitiveClass::Triangles, PolygonMode::Line) | (PrimitiveClass::Lines, _) => Topology::Lines,
                _ => Topology::Points,
            };
            // A normal map needs the geometry's texture coordinates to be read at.
            let normal_mapped =
                key.fragment.normal_mapped && topology == Topology::Triangles && g.format().tex_coord_sets > 0;
            let fragment = FragmentWork { normal_mapped, ..key.fragment };
            let mut d = Draw {
                key: PipelineKey { topology, fragment, ..key },
                // The transform travels per instance: the uniforms of shapes with one appearance stay equal,
                // so their draws share one material group (a normal-mapped draw keeps its normal matrix).
                object: Object {
                    flags: [shade, lit, use_colors as u32, light_mask],
                    model: Mat4::IDENTITY.to_cols_array_2d(),
                    normal: if normal_mapped { instance.normal } else { [[0.0; 4]; 3] },
                    ..object
                },
                mesh: (source, topology),
                texture: app.texture.clone(),
                normal_map: if normal_mapped { app.normal_map.clone() } else { None },
                depth,
                count: 0,
                instances: Vec::new(),
                sprite: None,
                scale_attr: None,
                world_key: 0,
            };
            if d.key.blend || !d.key.depth_test || !d.key.depth_write || normal_mapped {
                d.push(instance, world_key);
                draws.push(d);
                continue;
            }
            let lighting = (light_mask, ambient_light.to_array().map(f32::to_bits), fogged);
            match slot.entry((d.key, d.mesh, appearance, lighting.0, lighting.1, lighting.2)) {
                std::collections::hash_map::Entry::Occupied(e) => draws[*e.get()].push(instance, world_key),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(draws.len());
                    d.push(instance, world_key);
                    draws.push(d);
                }
            }
        }
    }
    // Opaque in list order; blended back to front (most negative eye-space z first).
    draws.sort_by(|a, b| {
        a.key.blend.cmp(&b.key.blend).then(if a.key.blend {
            a.depth.total_cmp(&b.depth)
        } else {
            std::cmp::Ordering::Equal
        })
    });
    // The sun's view of the scene, when something is in view to shadow: around the box of the shapes in view, in
    // world coordinates rounded outward to a grid of 1/1024 of its size, so that an eye that moves over the same
    // shapes keeps the same map (the renderer then reuses it). The grid's lines, and the sizes where its step
    // doubles, are offset by an odd fraction: bounds at round numbers, computed camera-relative in f32, would
    // fall either side of them.
    let shadow_matrix = sun.filter(|_| !shadowed.is_empty()).and_then(|slot| {
        let d = Vec3::from_slice(&globals.lights[slot].position[..3]);
        let (lower, upper) = (shadowed.lower.as_dvec3() + origin, shadowed.upper.as_dvec3() + origin);
        const OFFSET: f64 = 0.381_966;
        let grid = 2f64.powi(((upper - lower).max_element().max(1e-6).log2() + OFFSET).ceil() as i32 - 10);
        let (lower, upper) =
            (((lower / grid - OFFSET).floor() + OFFSET) * grid, ((upper / grid - OFFSET).ceil() + OFFSET) * grid);
        let anchor = (lower + upper) * 0.5;
        let m = light_matrix(d, (lower - anchor).as_vec3(), (upper - anchor).as_vec3())?;
        // Camera-relative positions are the anchor's plus (origin − anchor).
        let m = m * Mat4::from_translation((origin - anchor).as_vec3());
        let mut key = rustc_hash::FxHasher::default();
        std::hash::Hash::hash(&(lower.to_array().map(f64::to_bits), upper.to_array().map(f64::to_bits)), &mut key);
        std::hash::Hash::hash(&(d.to_array().map(f32::to_bits), frame.shadow_params.map(f32::to_bits)), &mut key);
        m.is_finite().then(|| (slot, m, std::hash::Hasher::finish(&key)))
    });
    if let Some((slot, m, _)) = shadow_matrix {
        globals.shadow_matrix = m.to_cols_array_2d();
        globals.counts[2] = slot as u32 + 1;
    }
    Ok(DrawList {
        draws,
        globals,
        background,
        background_image,
        shadow: shadow_matrix.is_some(),
        shadow_key: shadow_matrix.map_or(0, |(_, _, key)| key),
        culled,
        shapes: shape_count,
    })
}

/// A light of the scene, in the frame's camera-relative world: its GPU form (none for an ambient light), the
/// ambient colour it adds, its influencing bounds and its scope.
struct SceneLight {
    gpu: Option<GpuLight>,
    ambient: Vec3,
    bounds: Option<scenegraph::Bounds>,
    scope: Vec<scenegraph::NodeId>,
}

/// Light `l` placed by `m` (its local to camera-relative world transform).
fn scene_light(l: &scenegraph::Light, m: &Mat4) -> SceneLight {
    let bounds = l.influencing_bounds.as_ref().map(|b| b.transformed(m));
    let spot = |direction: Vec3, spread: f32, concentration: f32| {
        [
            m.transform_vector3(direction).normalize_or_zero().extend(spread.cos()).to_array(),
            [concentration, 0.0, 0.0, 0.0],
        ]
    };
    let none = [[0.0, 0.0, -1.0, -2.0], [0.0; 4]];
    let gpu = |position: [f32; 4], attenuation: Vec3, spot: [[f32; 4]; 2]| GpuLight {
        position,
        color: l.color.extend(1.0).to_array(),
        attenuation: attenuation.extend(0.0).to_array(),
        spot: spot[0],
        spot_extra: spot[1],
    };
    let (g, ambient) = match l.kind {
        LightKind::Ambient => (None, l.color),
        LightKind::Directional { direction } => (
            Some(gpu(m.transform_vector3(direction).normalize_or_zero().extend(0.0).to_array(), Vec3::X, none)),
            Vec3::ZERO,
        ),
        LightKind::Point { position, attenuation } => {
            (Some(gpu(m.transform_point3(position).extend(1.0).to_array(), attenuation, none)), Vec3::ZERO)
        }
        LightKind::Spot { position, attenuation, direction, spread_angle, concentration } => (
            Some(gpu(
                m.transform_point3(position).extend(1.0).to_array(),
                attenuation,
                spot(direction, spread_angle, concentration),
            )),
            Vec3::ZERO,
        ),
    };
    SceneLight { gpu: g, ambient, bounds, scope: l.scope.clone() }
}

/// A hash of a world transform's f64 bits.
fn world_key(world: &glam::DMat4) -> u64 {
    let mut key = rustc_hash::FxHasher::default();
    std::hash::Hash::hash(&world.to_cols_array().map(f64::to_bits), &mut key);
    std::hash::Hasher::finish(&key)
}

impl Draw {
    /// Adds an instance, and its world transform's key to the draw's.
    fn push(&mut self, instance: InstanceData, world_key: u64) {
        self.instances.push(instance);
        self.world_key = (self.world_key.rotate_left(5) ^ world_key).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

/// A shape instance's data: its (camera-relative) world matrix and the core's guarded normal matrix.
fn instance_data(world: &Mat4) -> InstanceData {
    // The core's guarded inverse transpose; a singular (flattened) transform keeps the cofactor matrix,
    // which has the same directions wherever the inverse exists and stays finite where it does not.
    let nm = scenegraph::math::transform::normal_matrix(*world).unwrap_or_else(|| {
        let m = glam::Mat3::from_mat4(*world);
        glam::Mat3::from_cols(m.y_axis.cross(m.z_axis), m.z_axis.cross(m.x_axis), m.x_axis.cross(m.y_axis))
    });
    InstanceData {
        model: world.to_cols_array_2d(),
        normal: [nm.x_axis.extend(0.0).to_array(), nm.y_axis.extend(0.0).to_array(), nm.z_axis.extend(0.0).to_array()],
    }
}

/// An appearance as the shader takes it — Java3D's material, colouring, transparency, texture and rendering
/// attributes, the ambient light reaching the shape, its light mask and fog — and the pipeline it needs (for
/// triangles; the caller sets the topology). The uniforms carry `instance`'s matrices (a point-sprite draw uses
/// them; other draws take theirs per instance).
fn appearance_uniforms(
    app: &scenegraph::Appearance,
    ambient_light: Vec3,
    light_mask: u32,
    fogged: bool,
    instance: &InstanceData,
) -> (Object, PipelineKey) {
    let poly = app.polygon.unwrap_or_default();
    let transparency = app.transparency.filter(|t| t.mode != TransparencyMode::None);
    let alpha = 1.0 - transparency.map_or(0.0, |t| t.transparency);
    let blend = transparency.is_some_and(|t| t.mode != TransparencyMode::ScreenDoor) && alpha < 1.0;
    let screen_door = transparency.is_some_and(|t| t.mode == TransparencyMode::ScreenDoor);
    let coloring = app.coloring.unwrap_or_default();
    let shade = match coloring.shade_model {
        ShadeModel::Flat => 0,
        ShadeModel::Gouraud => 1,
        ShadeModel::Phong => 2,
    };
    let (ambient_r, diffuse, specular, emissive, lit) = match app.material {
        Some(m) if m.lighting_enable => (m.ambient, m.diffuse, m.specular, m.emissive, 1),
        _ => (Vec3::ZERO, coloring.color, Vec3::ZERO, Vec3::ZERO, 0),
    };
    let shininess = app.material.map_or(64.0, |m| m.shininess);
    let tex_attrs = app.texture_attributes.unwrap_or_default();
    let tex_mode = match (&app.texture, tex_attrs.mode) {
        (None, _) => 0,
        (Some(_), TextureMode::Modulate) => 1,
        (Some(_), TextureMode::Replace) => 2,
        (Some(_), TextureMode::Decal) => 3,
        (Some(_), TextureMode::Blend) => 4,
    };
    let rendering = app.rendering.unwrap_or_default();
    let object = Object {
        ambient: (ambient_r * ambient_light).extend(1.0).to_array(),
        diffuse: diffuse.extend(alpha).to_array(),
        specular: specular.extend(shininess).to_array(),
        emissive: emissive.extend(0.0).to_array(),
        flags: [shade, lit, 0, light_mask],
        extra: [screen_door as u32, fogged as u32, tex_mode, 0],
        blend_color: tex_attrs.blend_color.to_array(),
        tex_transform: tex_attrs.transform.to_cols_array_2d(),
        model: instance.model,
        normal: instance.normal,
        sprite: [0.0; 4],
        alpha_test: [rendering.alpha_test_value, 0.0, 0.0, 0.0],
    };
    let key = PipelineKey {
        topology: Topology::Triangles,
        cull: poly.cull_face,
        blend,
        depth_test: rendering.depth_test,
        depth_write: rendering.depth_write && !blend,
        background: false,
        sprite: false,
        sprite_colors: false,
        sprite_scaled: false,
        billboard: false,
        fragment: FragmentWork {
            shade: shade as u8,
            lit: lit != 0,
            textured: tex_mode != 0,
            discards: screen_door || rendering.alpha_test_value > 0.0,
            normal_mapped: shade == 2 && lit != 0 && app.normal_map.is_some(),
        },
    };
    (object, key)
}

/// The one instanced draw of a point geometry drawn as sprites: the template once per valid point, with the
/// shape's transform in the uniform (none when no point is valid).
#[allow(clippy::too_many_arguments)]
fn sprite_draw(
    id: GeometryId,
    g: &GeometryArray,
    sprite: PointSprite,
    key: PipelineKey,
    object: Object,
    world: &Mat4,
    texture: Option<Arc<Texture2D>>,
    depth: f32,
) -> Option<Draw> {
    let points = g.valid_count().min(g.vertex_count()) as u32;
    if points == 0 {
        return None;
    }
    let shape = match sprite.shape {
        SpriteShape::Box => 0.0,
        SpriteShape::Sphere => 1.0,
        SpriteShape::Billboard => 2.0,
    };
    // A billboard keeps its side in local units: scaled by the transform's mean scale.
    let scale = glam::Mat3::from_mat4(*world).determinant().abs().cbrt();
    Some(Draw {
        key: PipelineKey { sprite: true, billboard: sprite.shape == SpriteShape::Billboard, ..key },
        object: Object { sprite: [sprite.size, shape, scale, 0.0], ..object },
        mesh: (MeshSource::Sprite(sprite.shape), Topology::Triangles),
        texture,
        normal_map: None,
        depth,
        count: 0,
        instances: Vec::new(),
        sprite: Some((id, points)),
        scale_attr: scale_attr(g, sprite),
        world_key: 0,
    })
}

/// The vertex attribute holding a sprite's per-point scales, when the sprite names one the geometry has (its first
/// float is the scale).
pub(crate) fn scale_attr(g: &GeometryArray, sprite: PointSprite) -> Option<usize> {
    let k = sprite.scale_attr? as usize;
    (g.format().vertex_attrs.size(k) > 0).then_some(k)
}

/// The largest per-point scale of a scaled sprite's valid points (1 for an unscaled sprite; scales that are not
/// finite and positive draw nothing and count as 0).
fn largest_scale(g: &GeometryArray, sprite: PointSprite) -> f32 {
    let Some(k) = scale_attr(g, sprite) else { return 1.0 };
    let size = g.format().vertex_attrs.size(k);
    let valid = g.valid_count().min(g.vertex_count());
    g.data()
        .vertex_attrs(k)
        .map_or(1.0, |a| a[..size * valid].iter().step_by(size).copied().filter(|v| v.is_finite()).fold(0.0, f32::max))
}

/// The six planes (a, b, c, d; inside where ax + by + cz + d ≥ 0) of a view-projection with depth 0..1.
fn frustum_planes(m: Mat4) -> [Vec4; 6] {
    let (r0, r1, r2, r3) = (m.row(0), m.row(1), m.row(2), m.row(3));
    [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2]
}

/// Whether a box lies wholly outside one of the planes.
fn outside(planes: &[Vec4; 6], b: &scenegraph::BoundingBox) -> bool {
    if b.is_empty() {
        return true;
    }
    planes.iter().any(|p| {
        // The corner furthest along the plane's normal.
        let c = Vec3::new(
            if p.x >= 0.0 { b.upper.x } else { b.lower.x },
            if p.y >= 0.0 { b.upper.y } else { b.lower.y },
            if p.z >= 0.0 { b.upper.z } else { b.lower.z },
        );
        p.truncate().dot(c) + p.w < 0.0
    })
}

#[cfg(test)]
mod tests {
    //! The draw list is plain data: these tests build it from a scene with no GPU in sight.

    use glam::DVec3;
    use scenegraph::{
        Appearance, BoundingSphere, ColoringAttributes, GeometryBuilder, Light, Transform3D, TransparencyAttributes,
        TransparencyMode,
    };

    use super::*;

    fn triangle(u: &mut VirtualUniverse) -> GeometryId {
        u.add_geometry(
            GeometryBuilder::new(Primitive::Triangles)
                .coordinates(vec![-0.1, -0.1, 0.0, 0.1, -0.1, 0.0, 0.0, 0.1, 0.0])
                .normals([0.0, 0.0, 1.0].repeat(3))
                .build()
                .unwrap(),
        )
    }

    fn colour(c: Vec3) -> Appearance {
        Appearance::new().with_coloring(ColoringAttributes { color: c, shade_model: ShadeModel::Gouraud })
    }

    /// A shape of `g` with `app` at `at` under `root`.
    fn place(
        u: &mut VirtualUniverse,
        root: scenegraph::NodeId,
        g: GeometryId,
        app: scenegraph::AppearanceId,
        at: Vec3,
    ) {
        let tg = u.new_transform_group(Transform3D::from_translation(at).unwrap());
        let s = u.new_shape(&[g], Some(app)).unwrap();
        u.add_child(tg, s).unwrap();
        u.add_child(root, tg).unwrap();
    }

    /// The list of `u` seen from (0, 0, 5) looking down −z.
    fn list(u: &mut VirtualUniverse, root: scenegraph::NodeId) -> DrawList {
        u.add_branch_graph(u.default_locale(), root).unwrap();
        u.update();
        let frame = FrameInput {
            view_m: glam::dcamera::rh::view::look_at_mat4(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, DVec3::Y),
            proj: scenegraph::View::default().projection_matrix(1.0),
            shadows: false,
            shadow_params: [0.0; 4],
            shapes_hint: 0,
        };
        build(u, &frame).unwrap()
    }

    #[test]
    fn opaque_shapes_batch_blended_ones_sort_back_to_front_and_culled_ones_are_counted() {
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        let g = triangle(&mut u);
        let red = u.add_appearance(colour(Vec3::X));
        let glass = u.add_appearance(
            colour(Vec3::Z)
                .with_transparency(TransparencyAttributes { mode: TransparencyMode::Blended, transparency: 0.5 }),
        );
        for k in 0..40 {
            place(&mut u, root, g, red, Vec3::new(k as f32 * 0.05 - 1.0, 0.0, 0.0));
        }
        // Blended: the nearer one added first; behind the eye: culled.
        place(&mut u, root, g, glass, Vec3::new(0.0, 0.0, 1.0));
        place(&mut u, root, g, glass, Vec3::new(0.0, 0.0, -2.0));
        place(&mut u, root, g, red, Vec3::new(0.0, 0.0, 10.0));
        let l = list(&mut u, root);
        assert_eq!(l.shapes, 43);
        assert_eq!(l.culled, 1, "the shape behind the eye");
        assert_eq!(l.draws.len(), 3, "one instanced opaque draw, two blended ones");
        assert!(!l.draws[0].key.blend && l.draws[0].instances.len() == 40, "the forty red shapes in one draw");
        assert!(l.draws[1].key.blend && l.draws[2].key.blend);
        assert!(l.draws[1].depth < l.draws[2].depth, "the farther glass first");
        let z = |d: &Draw| d.instances[0].model[3][2];
        assert!(z(&l.draws[1]) < z(&l.draws[2]), "camera-relative: the farther glass is further along −z");
        assert!(l.draws.iter().all(|d| d.count == 0), "counts are the prepare stage's");
    }

    #[test]
    fn each_shape_takes_at_most_eight_of_the_lights_that_reach_it() {
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        for k in 0..10 {
            let reach = if k == 9 { Vec3::new(100.0, 0.0, 0.0) } else { Vec3::ZERO };
            let light = Light::directional(Vec3::splat(0.1), -Vec3::Z)
                .with_influencing_bounds(BoundingSphere::new(reach, 1.0).unwrap());
            let l = u.new_light(light).unwrap();
            u.add_child(root, l).unwrap();
        }
        let g = triangle(&mut u);
        let lit = u.add_appearance(colour(Vec3::ONE).with_material(scenegraph::Material::default()));
        place(&mut u, root, g, lit, Vec3::ZERO);
        let l = list(&mut u, root);
        assert_eq!(l.globals.counts[0], 10, "every directional light is in the globals");
        let mask = l.draws[0].object.flags[3];
        assert_eq!(mask.count_ones(), LIGHTS_PER_SHAPE as u32, "eight of the nine that reach it");
        assert_eq!(mask & (1 << 9), 0, "not the light whose bounds are elsewhere");
    }
}
