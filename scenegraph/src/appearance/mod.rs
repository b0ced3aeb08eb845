//! [`Appearance`] and its attribute components.

pub mod attributes;
pub mod texture;

use std::sync::Arc;

pub use attributes::*;
pub use texture::{BoundaryMode, Filter, Texture2D};

use crate::capability::{Capabilities, Capability};

/// Java3D `Appearance`: a bundle of optional attribute components; `None` means Java3D's default for it.
///
/// Appearances live in the universe and are shared between shapes by [`AppearanceId`](crate::AppearanceId);
/// textures are shared by `Arc`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Appearance {
    /// Lighting colours; `None` disables lighting (Java3D: no material, no lighting).
    pub material: Option<Material>,
    /// Intrinsic colour and shade model.
    pub coloring: Option<ColoringAttributes>,
    /// Transparency.
    pub transparency: Option<TransparencyAttributes>,
    /// Polygon mode, culling, offset.
    pub polygon: Option<PolygonAttributes>,
    /// Point size, or a world-sized sprite per point (our extension).
    pub point: Option<PointAttributes>,
    /// Line width and pattern.
    pub line: Option<LineAttributes>,
    /// Depth and visibility.
    pub rendering: Option<RenderingAttributes>,
    /// The texture.
    pub texture: Option<Arc<Texture2D>>,
    /// How the texture combines.
    pub texture_attributes: Option<TextureAttributes>,
    /// Our extension (three.js's object-space normal map): per-pixel normals in the shape's local coordinates,
    /// each texel's RGB holding `(n + 1) / 2`, sampled at the texture coordinates (after the texture transform)
    /// in place of the interpolated vertex normal wherever lighting is per pixel (Phong shading); the other
    /// shade models light per vertex or per face and ignore it, as do geometries without texture coordinates.
    /// Written under `AllowTextureWrite`.
    pub normal_map: Option<Arc<Texture2D>>,
    pub(crate) capabilities: Capabilities,
    pub(crate) live_users: u32,
    pub(crate) compiled: bool,
}

impl Appearance {
    /// An empty appearance (every component at Java3D's default).
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the material (builder style).
    pub fn with_material(mut self, m: Material) -> Self {
        self.material = Some(m);
        self
    }

    /// Sets the colouring attributes (builder style).
    pub fn with_coloring(mut self, c: ColoringAttributes) -> Self {
        self.coloring = Some(c);
        self
    }

    /// Sets the transparency attributes (builder style).
    pub fn with_transparency(mut self, t: TransparencyAttributes) -> Self {
        self.transparency = Some(t);
        self
    }

    /// Sets the polygon attributes (builder style).
    pub fn with_polygon(mut self, p: PolygonAttributes) -> Self {
        self.polygon = Some(p);
        self
    }

    /// Sets the rendering attributes (builder style).
    pub fn with_rendering(mut self, r: RenderingAttributes) -> Self {
        self.rendering = Some(r);
        self
    }

    /// Sets the texture (builder style).
    pub fn with_texture(mut self, t: Arc<Texture2D>, attributes: TextureAttributes) -> Self {
        self.texture = Some(t);
        self.texture_attributes = Some(attributes);
        self
    }

    /// Sets the object-space normal map (builder style; see [`normal_map`](Self::normal_map)).
    pub fn with_normal_map(mut self, t: Arc<Texture2D>) -> Self {
        self.normal_map = Some(t);
        self
    }

    /// Sets a capability bit (builder style). Capabilities cannot change once the appearance is live.
    pub fn with_capability(mut self, c: Capability) -> Self {
        self.capabilities.insert(c);
        self
    }

    /// Whether a capability bit is set.
    pub fn capability(&self, c: Capability) -> bool {
        self.capabilities.contains(c)
    }

    /// Whether a live shape uses this appearance.
    pub fn is_live(&self) -> bool {
        self.live_users > 0
    }

    /// Whether `other` draws as `self` does: every component equal (textures the same ones), whatever the
    /// capabilities and users.
    pub fn draws_like(&self, other: &Appearance) -> bool {
        self.capabilities_to_become(other).is_empty()
    }

    /// The capabilities needed to turn `self` into `new`: one per component that differs.
    pub(crate) fn capabilities_to_become(&self, new: &Appearance) -> Vec<Capability> {
        let mut need = Vec::new();
        let same = |a: &Option<Arc<Texture2D>>, b: &Option<Arc<Texture2D>>| match (a, b) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b) || a == b,
            (None, None) => true,
            _ => false,
        };
        let tex_same = same(&self.texture, &new.texture) && same(&self.normal_map, &new.normal_map);
        let pairs = [
            (self.material != new.material, Capability::AllowMaterialWrite),
            (self.coloring != new.coloring, Capability::AllowColoringAttributesWrite),
            (self.transparency != new.transparency, Capability::AllowTransparencyAttributesWrite),
            (self.polygon != new.polygon, Capability::AllowPolygonAttributesWrite),
            (self.point != new.point, Capability::AllowPointAttributesWrite),
            (self.line != new.line, Capability::AllowLineAttributesWrite),
            (self.rendering != new.rendering, Capability::AllowRenderingAttributesWrite),
            (!tex_same, Capability::AllowTextureWrite),
            (self.texture_attributes != new.texture_attributes, Capability::AllowTextureAttributesWrite),
        ];
        for (changed, c) in pairs {
            if changed {
                need.push(c);
            }
        }
        need
    }

    /// Refuses components whose values cannot be drawn (a point sprite of a non-finite or non-positive size).
    pub fn validate(&self) -> crate::Result<()> {
        match &self.point {
            Some(p) => p.validate(),
            None => Ok(()),
        }
    }

    /// Sets the point attributes (builder style).
    pub fn with_point(mut self, p: PointAttributes) -> Self {
        self.point = Some(p);
        self
    }

    /// The same components, for comparing what two appearances draw (ignores capability and live state).
    pub fn renders_like(&self, other: &Appearance) -> bool {
        self.capabilities_to_become(other).is_empty()
    }
}
