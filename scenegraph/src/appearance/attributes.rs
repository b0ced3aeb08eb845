//! The attribute components of an [`Appearance`](super::Appearance), each mirroring its Java3D class.

use glam::Vec3;

/// Java3D `Material`: the lighting colours of a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Ambient reflectance.
    pub ambient: Vec3,
    /// Diffuse reflectance.
    pub diffuse: Vec3,
    /// Specular reflectance.
    pub specular: Vec3,
    /// Emitted colour.
    pub emissive: Vec3,
    /// Specular exponent, 1 to 128 as in Java3D.
    pub shininess: f32,
    /// Whether lighting applies; when off, the object colour is used as is.
    pub lighting_enable: bool,
    /// Which colour a `ColorInterpolator` writes (Java3D `setColorTarget`; diffuse by default).
    pub color_target: ColorTarget,
}

/// Java3D `Material`'s colour targets (`AMBIENT`, `EMISSIVE`, `DIFFUSE`, `SPECULAR`, `AMBIENT_AND_DIFFUSE`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ColorTarget {
    /// The ambient colour.
    Ambient,
    /// The emitted colour.
    Emissive,
    /// The diffuse colour (Java3D's default).
    #[default]
    Diffuse,
    /// The specular colour.
    Specular,
    /// Both the ambient and the diffuse colour.
    AmbientAndDiffuse,
}

impl Default for Material {
    /// Java3D's defaults: ambient 0.2, diffuse 1, specular 1, emissive 0, shininess 64, lighting on.
    fn default() -> Self {
        Self {
            ambient: Vec3::splat(0.2),
            diffuse: Vec3::ONE,
            specular: Vec3::ONE,
            emissive: Vec3::ZERO,
            shininess: 64.0,
            lighting_enable: true,
            color_target: ColorTarget::Diffuse,
        }
    }
}

impl Material {
    /// A material of one diffuse colour with Java3D's other defaults.
    pub fn with_diffuse(diffuse: Vec3) -> Self {
        Self { diffuse, ..Self::default() }
    }
}

/// How colours are interpolated across a primitive.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ShadeModel {
    /// One colour per primitive.
    Flat,
    /// Lighting per vertex, colours interpolated (Java3D's default, `NICEST`/`FASTEST` map here).
    #[default]
    Gouraud,
    /// Lighting per pixel with interpolated normals: our extension to Java3D.
    Phong,
}

/// Java3D `ColoringAttributes`: the intrinsic colour (used when there is no material or lighting) and shade model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColoringAttributes {
    /// The colour, white by default.
    pub color: Vec3,
    /// The shade model.
    pub shade_model: ShadeModel,
}

impl Default for ColoringAttributes {
    fn default() -> Self {
        Self { color: Vec3::ONE, shade_model: ShadeModel::Gouraud }
    }
}

/// Java3D's transparency modes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum TransparencyMode {
    /// Opaque.
    #[default]
    None,
    /// The implementation's fastest method (blending here).
    Fastest,
    /// The implementation's nicest method (blending here).
    Nicest,
    /// Alpha blending, drawn back to front after opaque shapes.
    Blended,
    /// A screen-door (dither) pattern.
    ScreenDoor,
}

/// Java3D `TransparencyAttributes`: mode and transparency value (0 opaque, 1 fully transparent).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TransparencyAttributes {
    /// The mode.
    pub mode: TransparencyMode,
    /// 0 is opaque, 1 is invisible.
    pub transparency: f32,
}

/// How polygons are rasterised.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum PolygonMode {
    /// Vertices only.
    Point,
    /// Edges only.
    Line,
    /// Filled (default).
    #[default]
    Fill,
}

/// Which faces are culled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum CullFace {
    /// None.
    None,
    /// Back faces (default).
    #[default]
    Back,
    /// Front faces.
    Front,
}

/// Java3D `PolygonAttributes`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PolygonAttributes {
    /// Fill, line or point.
    pub mode: PolygonMode,
    /// Face culling.
    pub cull_face: CullFace,
    /// Flip the normals of back faces when they are lit.
    pub back_face_normal_flip: bool,
    /// Constant depth offset.
    pub polygon_offset: f32,
    /// Slope-scaled depth offset.
    pub polygon_offset_factor: f32,
}

/// Java3D `PointAttributes`, with world-sized sprites as our extension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointAttributes {
    /// Size in pixels.
    pub size: f32,
    /// Antialiasing.
    pub antialiasing: bool,
    /// Draw each point as a small mesh of world size instead of a pixel: our extension to Java3D (`None`, the
    /// default, keeps Java3D's points).
    pub sprite: Option<PointSprite>,
}

impl Default for PointAttributes {
    fn default() -> Self {
        Self { size: 1.0, antialiasing: false, sprite: None }
    }
}

impl PointAttributes {
    /// Refuses a sprite whose size is not finite and positive.
    pub fn validate(&self) -> crate::Result<()> {
        match self.sprite {
            Some(s) => s.validate(),
            None => Ok(()),
        }
    }
}

/// The mesh a point sprite draws at every point (our extension to Java3D).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SpriteShape {
    /// An axis-aligned cube with one texture square per face (the thesis's textured box drop).
    #[default]
    Box,
    /// A UV sphere, textured by longitude and latitude.
    Sphere,
    /// A square facing the eye, textured 0..1.
    Billboard,
}

/// A world-sized sprite drawn at every point of a point geometry (our extension to Java3D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointSprite {
    /// The mesh drawn.
    pub shape: SpriteShape,
    /// In the shape's local units: the box edge, the sphere diameter, the billboard side.
    pub size: f32,
    /// The generic vertex attribute ([`VertexAttrs`](crate::VertexAttrs)) whose first float scales each point's
    /// sprite (drawn `size × scale`; a scale that is not finite and positive draws nothing), so points can differ in
    /// size — a drop that merged with another drawn larger. `None`: every point at `size`.
    pub scale_attr: Option<u8>,
}

impl PointSprite {
    /// A sprite of `shape` and `size`, every point the same size.
    pub fn new(shape: SpriteShape, size: f32) -> Self {
        Self { shape, size, scale_attr: None }
    }

    /// Refuses a size that is not finite and positive.
    pub fn validate(&self) -> crate::Result<()> {
        if self.size.is_finite() && self.size > 0.0 {
            Ok(())
        } else {
            Err(crate::SceneGraphError::InvalidParameter {
                name: "PointSprite::size",
                reason: format!("{} is not a finite positive size", self.size),
            })
        }
    }
}

/// Java3D's line patterns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum LinePattern {
    /// Solid.
    #[default]
    Solid,
    /// Dashed.
    Dash,
    /// Dotted.
    Dot,
    /// Dash-dot.
    DashDot,
}

/// Java3D `LineAttributes`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineAttributes {
    /// Width in pixels.
    pub width: f32,
    /// Pattern.
    pub pattern: LinePattern,
    /// Antialiasing.
    pub antialiasing: bool,
}

impl Default for LineAttributes {
    fn default() -> Self {
        Self { width: 1.0, pattern: LinePattern::Solid, antialiasing: false }
    }
}

/// Java3D `RenderingAttributes`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderingAttributes {
    /// Depth test on.
    pub depth_test: bool,
    /// Depth write on.
    pub depth_write: bool,
    /// Whether the shape is drawn at all (an invisible shape can still be picked).
    pub visible: bool,
    /// Discard fragments whose alpha is at or below this value (0 = off).
    pub alpha_test_value: f32,
    /// Whether per-vertex colours are ignored in favour of the material.
    pub ignore_vertex_colors: bool,
}

impl Default for RenderingAttributes {
    fn default() -> Self {
        Self { depth_test: true, depth_write: true, visible: true, alpha_test_value: 0.0, ignore_vertex_colors: false }
    }
}

/// How a texture colour combines with the object colour (Java3D `TextureAttributes` modes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum TextureMode {
    /// Multiply (default).
    #[default]
    Modulate,
    /// Texture colour replaces the object colour.
    Replace,
    /// Blend by the texture's alpha.
    Decal,
    /// Blend with the blend colour by the texture colour.
    Blend,
}

/// Java3D `TextureAttributes`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureAttributes {
    /// The combine mode.
    pub mode: TextureMode,
    /// The colour of `Blend` mode (RGBA).
    pub blend_color: glam::Vec4,
    /// A transform applied to texture coordinates.
    pub transform: glam::Mat4,
}

impl Default for TextureAttributes {
    fn default() -> Self {
        Self { mode: TextureMode::Modulate, blend_color: glam::Vec4::ZERO, transform: glam::Mat4::IDENTITY }
    }
}
