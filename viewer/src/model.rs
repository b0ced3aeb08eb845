//! A model file (glTF 2.0 `.gltf`/`.glb`, Wavefront `.obj`) in a scene of its own: a sun and a sky light, a grey
//! background, and an orbiting camera that frames the model by its bounds. A glTF file's first animation plays
//! (as the core's path interpolators, on the universe clock).

use std::path::Path;

use glam::Vec3;
use scenegraph::behavior::OrbitBehavior;
use scenegraph::*;

/// A model and the scene around it.
pub struct ModelScene {
    /// The universe.
    pub universe: VirtualUniverse,
    /// The model's BranchGroup, as imported.
    pub model: NodeId,
    /// The centre and radius of the model's bounds.
    pub bounds: (Vec3, f32),
    /// What the importer left out and why.
    pub warnings: Vec<String>,
}

impl ModelScene {
    /// Opens `path` by its extension (`.gltf`, `.glb` or `.obj`).
    pub fn open(path: &Path) -> Result<ModelScene, Box<dyn std::error::Error>> {
        let mut u = VirtualUniverse::new();
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let (model, warnings) = match ext.as_deref() {
            Some("gltf" | "glb") => {
                let first = gltf::ImportOptions { animation: Some(0), ..Default::default() };
                let imported = match gltf::import_file(&mut u, path, &first) {
                    Err(gltf::GltfError::BadAnimation { .. }) => gltf::import_file(&mut u, path, &Default::default()),
                    other => other,
                }?;
                (imported.root, imported.warnings)
            }
            Some("obj") => {
                let m = obj::import_obj_file(&mut u, path, &obj::ObjOptions::default())?;
                (m.root, m.warnings)
            }
            _ => {
                return Err(format!("{}: a model is a .gltf, .glb or .obj file", path.display()).into());
            }
        };
        let b = u.bounds(model)?.to_box();
        if b.is_empty() || !(b.lower.is_finite() && b.upper.is_finite()) {
            return Err(format!("{}: the model has nothing to draw", path.display()).into());
        }
        let centre = 0.5 * (b.lower + b.upper);
        let radius = (0.5 * (b.upper - b.lower).length()).max(1e-3);
        let root = u.new_branch_group();
        u.add_child(root, model)?;
        let everywhere: Bounds = BoundingSphere::new(centre, radius * 100.0)?.into();
        let sun = Light::directional(Vec3::splat(0.85), Vec3::new(-0.5, -0.8, -0.3))
            .with_influencing_bounds(everywhere.clone());
        let sky = Light::ambient(Vec3::splat(0.35)).with_influencing_bounds(everywhere.clone());
        let background = Background::color(Vec3::splat(0.3)).with_application_bounds(everywhere.clone());
        for n in [u.new_light(sun)?, u.new_light(sky)?, u.new_background(background)?] {
            u.add_child(root, n)?;
        }
        let eye = u.new_transform_group(Transform3D::IDENTITY);
        u.set_capability(eye, Capability::AllowTransformWrite)?;
        let vp = u.new_view_platform(ViewPlatform { activation_radius: radius * 100.0 })?;
        u.add_child(eye, vp)?;
        u.add_child(root, eye)?;
        // Far enough for the bounding sphere to fit Java3D's default 45° horizontal field of view in a 4:3 frame
        // (r / d = sin 17.25°, with a margin), looking down a little.
        let mut orbit = OrbitBehavior::new(eye, centre, radius * 3.6);
        orbit.pitch = -0.35;
        orbit.yaw = 0.6;
        let b = u.new_behavior(Box::new(orbit), Some(everywhere))?;
        u.add_child(root, b)?;
        u.add_view(View {
            view_platform: Some(vp),
            front_clip_distance: radius * 0.01,
            back_clip_distance: radius * 20.0,
            ..View::default()
        })?;
        u.add_branch_graph(u.default_locale(), root)?;
        Ok(ModelScene { universe: u, model, bounds: (centre, radius), warnings })
    }
}
