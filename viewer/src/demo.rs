//! The demo scene: a generated fractal terrain coloured by height, lit by a sun and the sky, drawn with Phong shading,
//! seen from an orbiting view. The water module's rain and lakes will plug in at [`DemoScene::water_root`].

use glam::Vec3;
use scenegraph::behavior::OrbitBehavior;
use scenegraph::*;
use terrain::grid::ColorRamp;
use terrain::{FractalParams, HeightMap, generate};

/// What the demo builds.
pub struct DemoScene {
    /// The universe.
    pub universe: VirtualUniverse,
    /// The terrain.
    pub map: HeightMap,
    /// The terrain's shape.
    pub terrain: NodeId,
    /// The TransformGroup above the view platform (the orbit behavior drives it).
    pub eye: NodeId,
    /// An empty, extendable group where the water module's rain and lakes will attach.
    pub water_root: NodeId,
}

/// Demo parameters.
#[derive(Clone, Debug)]
pub struct DemoParams {
    /// Terrain subdivisions: the map is 2ⁿ + 1 square.
    pub iterations: u32,
    /// Roughness of the fractal.
    pub roughness: f32,
    /// Seed.
    pub seed: u64,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self { iterations: 9, roughness: 0.55, seed: 2008 }
    }
}

/// Builds the demo scene.
pub fn build(params: &DemoParams) -> Result<DemoScene, Box<dyn std::error::Error>> {
    let size = (1usize << params.iterations) as f32;
    let fp = FractalParams {
        roughness: params.roughness,
        amplitude: size * 0.12,
        cell_size: 1.0,
        ..FractalParams::new(params.iterations, params.seed)
    };
    let map = generate(&fp)?;
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let app = u.add_appearance(
        Appearance::new()
            .with_material(Material { specular: Vec3::splat(0.15), shininess: 24.0, ..Material::default() })
            .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: ShadeModel::Phong }),
    );
    let (terrain, _) = terrain::mesh::terrain_shape(&mut u, &map, &ColorRamp::default(), Some(app))?;
    // Centre the terrain on the origin.
    let place = u.new_transform_group(Transform3D::from_translation(Vec3::new(-size / 2.0, 0.0, -size / 2.0))?);
    u.add_child(place, terrain)?;
    u.add_child(root, place)?;
    let water_root = u.new_group();
    u.set_capability(water_root, Capability::AllowChildrenExtend)?;
    u.add_child(place, water_root)?;
    let everywhere: Bounds = BoundingSphere::new(Vec3::ZERO, size * 10.0)?.into();
    let sun = u.new_light(
        Light::directional(Vec3::splat(0.9), Vec3::new(-0.5, -0.8, -0.3)).with_influencing_bounds(everywhere.clone()),
    )?;
    let sky = u.new_light(Light::ambient(Vec3::splat(0.35)).with_influencing_bounds(everywhere.clone()))?;
    let background =
        u.new_background(Background::color(Vec3::new(0.55, 0.7, 0.9)).with_application_bounds(everywhere.clone()))?;
    for n in [sun, sky, background] {
        u.add_child(root, n)?;
    }
    let eye = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(eye, Capability::AllowTransformWrite)?;
    let vp = u.new_view_platform(ViewPlatform { activation_radius: size * 10.0 })?;
    u.add_child(eye, vp)?;
    u.add_child(root, eye)?;
    let mut orbit = OrbitBehavior::new(eye, Vec3::new(0.0, size * 0.02, 0.0), size * 1.7);
    orbit.pitch = -0.6;
    orbit.yaw = 0.6;
    let b = u.new_behavior(Box::new(orbit), Some(everywhere))?;
    u.add_child(root, b)?;
    u.add_view(View {
        view_platform: Some(vp),
        front_clip_distance: size * 0.01,
        back_clip_distance: size * 10.0,
        ..View::default()
    })?;
    u.add_branch_graph(u.default_locale(), root)?;
    Ok(DemoScene { universe: u, map, terrain, eye, water_root })
}
