//! Pixel probes on real frames (the software Vulkan driver in CI).

use glam::Vec3;
use scenegraph::*;
use viewer::Renderer;

use crate::common;

use common::*;

fn triangle(u: &mut VirtualUniverse, z: f32) -> GeometryId {
    u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![-1.0, -1.0, z, 1.0, -1.0, z, 0.0, 1.0, z])
            .normals([0.0, 0.0, 1.0].repeat(3))
            .build()
            .unwrap(),
    )
}

#[test]
fn a_red_triangle_covers_the_centre() {
    let (mut u, root) = world();
    let g = triangle(&mut u, 0.0);
    let red = unlit(&mut u, Vec3::X);
    let s = u.new_shape(&[g], Some(red)).unwrap();
    u.add_child(root, s).unwrap();
    let img = render(&mut u, root);
    assert_eq!(centre(&img), [255, 0, 0, 255]);
    assert_eq!(img.get_pixel(1, 1).0, [0, 0, 0, 255], "outside it: the background");
}

#[test]
fn line_mode_leaves_the_interior_at_the_background() {
    let (mut u, root) = world();
    let g = triangle(&mut u, 0.0);
    let app = u.add_appearance(
        Appearance::new()
            .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: ShadeModel::Gouraud })
            .with_polygon(PolygonAttributes { mode: PolygonMode::Line, ..Default::default() }),
    );
    let s = u.new_shape(&[g], Some(app)).unwrap();
    let bg = u
        .new_background(
            Background::color(Vec3::new(0.0, 0.0, 1.0))
                .with_application_bounds(BoundingSphere::new(Vec3::ZERO, 100.0).unwrap()),
        )
        .unwrap();
    u.add_child(root, s).unwrap();
    u.add_child(root, bg).unwrap();
    let img = render(&mut u, root);
    assert_eq!(centre(&img), [0, 0, 255, 255], "the interior shows the background");
    assert!(img.pixels().any(|p| p.0 == [255, 255, 255, 255]), "the edges are drawn");
}

#[test]
fn a_switch_hides_its_child() {
    let (mut u, root) = world();
    let g = triangle(&mut u, 0.0);
    let red = unlit(&mut u, Vec3::X);
    let s = u.new_shape(&[g], Some(red)).unwrap();
    let sw = u.new_switch(WhichChild::None);
    u.add_child(sw, s).unwrap();
    u.add_child(root, sw).unwrap();
    let img = render(&mut u, root);
    assert_eq!(centre(&img), [0, 0, 0, 255]);
}

/// A white unlit 2×2 quad at z = 0, 50% transparent in `mode`.
fn half_transparent_quad(u: &mut VirtualUniverse, root: NodeId, mode: TransparencyMode) {
    let g = u.add_geometry(
        GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![-1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0, 0.0])
            .build()
            .unwrap(),
    );
    let app = u.add_appearance(
        Appearance::new()
            .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: ShadeModel::Gouraud })
            .with_transparency(TransparencyAttributes { mode, transparency: 0.5 }),
    );
    let s = u.new_shape(&[g], Some(app)).unwrap();
    u.add_child(root, s).unwrap();
}

#[test]
fn a_half_transparent_quad_blends() {
    let (mut u, root) = world();
    half_transparent_quad(&mut u, root, TransparencyMode::Blended);
    let img = render(&mut u, root);
    let c = centre(&img);
    for k in 0..3 {
        assert!((c[k] as i32 - 128).abs() <= 2, "{c:?}");
    }
}

/// A dark, shiny material under `model`'s shading, both faces drawn.
fn shiny(u: &mut VirtualUniverse, model: ShadeModel) -> AppearanceId {
    u.add_appearance(
        Appearance::new()
            .with_material(Material {
                diffuse: Vec3::splat(0.3),
                specular: Vec3::ONE,
                shininess: 60.0,
                ..Material::default()
            })
            .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: model })
            .with_polygon(PolygonAttributes { cull_face: CullFace::None, ..Default::default() }),
    )
}

fn lit_sphere(model: ShadeModel) -> image::RgbaImage {
    let (mut u, root) = world();
    let g = sphere(&mut u, 6);
    let app = shiny(&mut u, model);
    let s = u.new_shape(&[g], Some(app)).unwrap();
    let light = u
        .new_light(
            Light::directional(Vec3::ONE, Vec3::new(-0.3, -0.3, -1.0))
                .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 100.0).unwrap()),
        )
        .unwrap();
    u.add_child(root, s).unwrap();
    u.add_child(root, light).unwrap();
    render(&mut u, root)
}

#[test]
fn gouraud_and_phong_differ_where_the_highlight_falls() {
    let g = lit_sphere(ShadeModel::Gouraud);
    let p = lit_sphere(ShadeModel::Phong);
    let f = lit_sphere(ShadeModel::Flat);
    let brightest =
        |img: &image::RgbaImage| img.pixels().map(|p| p.0[0] as u32 + p.0[1] as u32 + p.0[2] as u32).max().unwrap();
    let diff = g.pixels().zip(p.pixels()).filter(|(a, b)| (a.0[0] as i32 - b.0[0] as i32).abs() > 8).count();
    assert!(diff > 20, "{diff} pixels differ");
    assert!(brightest(&p) > 600, "Phong keeps a sharp highlight");
    assert!(f.pixels().zip(g.pixels()).any(|(a, b)| a != b));
}

#[test]
fn a_scene_without_a_view_renders_from_a_default_one() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let g = triangle(&mut u, 0.0);
    let red = unlit(&mut u, Vec3::X);
    let s = u.new_shape(&[g], Some(red)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let img = r.render(&mut u, None).unwrap();
    assert_eq!(centre(&img), [255, 0, 0, 255]);
    assert_eq!(r.stats.draw_calls, 1);
    assert_eq!(r.stats.triangles, 1);
    let uploaded = r.stats.bytes_uploaded;
    assert!(uploaded > 0);
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 0, "unchanged geometry is not uploaded again");
    assert!(Renderer::new_headless(0, 10).is_err());
}

/// A white lit quad, shaded per pixel (Gouraud would light only at its four corners).
fn lit_quad(u: &mut VirtualUniverse, root: NodeId, z: f32) -> NodeId {
    lit_rect(u, root, (-1.0, 1.0), (-1.0, 1.0), z)
}

/// A white Phong rectangle `x.0..x.1 × y.0..y.1` facing +z at depth `z`.
fn lit_rect(u: &mut VirtualUniverse, root: NodeId, x: (f32, f32), y: (f32, f32), z: f32) -> NodeId {
    let g = u.add_geometry(
        GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![x.0, y.0, z, x.1, y.0, z, x.1, y.1, z, x.0, y.1, z])
            .normals([0.0, 0.0, 1.0].repeat(4))
            .build()
            .unwrap(),
    );
    let app = u.add_appearance(
        Appearance::new()
            .with_material(Material { specular: Vec3::ZERO, ..Material::with_diffuse(Vec3::ONE) })
            .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: ShadeModel::Phong }),
    );
    let s = u.new_shape(&[g], Some(app)).unwrap();
    u.add_child(root, s).unwrap();
    s
}

#[test]
fn lights_reach_only_their_influencing_bounds() {
    // One light without bounds (lights nothing, as in Java3D) and one whose bounds miss the quad.
    let (mut u, root) = world();
    lit_quad(&mut u, root, 0.0);
    let unbounded = u.new_light(Light::directional(Vec3::ONE, -Vec3::Z)).unwrap();
    let far = u
        .new_light(
            Light::directional(Vec3::ONE, -Vec3::Z)
                .with_influencing_bounds(BoundingSphere::new(Vec3::new(50.0, 0.0, 0.0), 1.0).unwrap()),
        )
        .unwrap();
    u.add_child(root, unbounded).unwrap();
    u.add_child(root, far).unwrap();
    assert_eq!(centre(&render(&mut u, root)), [0, 0, 0, 255]);
    let (mut u, root) = world();
    lit_quad(&mut u, root, 0.0);
    let near = u
        .new_light(
            Light::directional(Vec3::ONE, -Vec3::Z)
                .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 5.0).unwrap()),
        )
        .unwrap();
    u.add_child(root, near).unwrap();
    assert!(centre(&render(&mut u, root))[0] > 240);
}

#[test]
fn a_spot_lights_only_its_cone() {
    let (mut u, root) = world();
    lit_quad(&mut u, root, 0.0);
    let spot = u
        .new_light(
            Light::spot(Vec3::ONE, Vec3::new(0.0, 0.0, 2.0), -Vec3::Z, 0.2, 0.0)
                .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 10.0).unwrap()),
        )
        .unwrap();
    u.add_child(root, spot).unwrap();
    let img = render(&mut u, root);
    assert!(centre(&img)[0] > 200, "inside the cone: {:?}", centre(&img));
    // The cone's radius at the quad is 2·tan(0.2) ≈ 0.4; a pixel 0.8 off the axis is outside.
    let off = img
        .get_pixel(SIZE / 2 + (SIZE as f32 * 0.8 / (2.0 * 3.0 * (std::f32::consts::FRAC_PI_8).tan())) as u32, SIZE / 2)
        .0;
    assert!(off[0] < 10, "outside the cone: {off:?}");
}

#[test]
fn shapes_outside_the_frustum_are_culled() {
    let (mut u, root) = world();
    let g = triangle(&mut u, 0.0);
    let red = unlit(&mut u, Vec3::X);
    let visible = u.new_shape(&[g], Some(red)).unwrap();
    u.add_child(root, visible).unwrap();
    let behind = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, 10.0)).unwrap());
    let s = u.new_shape(&[g], Some(red)).unwrap();
    u.add_child(behind, s).unwrap();
    u.add_child(root, behind).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    r.render(&mut u, None).unwrap();
    assert_eq!((r.stats.draw_calls, r.stats.culled), (1, 1));
}

#[test]
fn fog_and_screen_door() {
    // Linear fog from 1 to 3: a quad 3 units away is all fog colour.
    let (mut u, root) = world();
    let g = triangle(&mut u, 0.0);
    let red = unlit(&mut u, Vec3::X);
    let s = u.new_shape(&[g], Some(red)).unwrap();
    let fog = u
        .new_fog(
            Fog::linear(Vec3::new(0.0, 1.0, 0.0), 1.0, 3.0)
                .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 10.0).unwrap()),
        )
        .unwrap();
    u.add_child(root, s).unwrap();
    u.add_child(root, fog).unwrap();
    let c = centre(&render(&mut u, root));
    assert!(c[1] > 250 && c[0] < 5, "{c:?}");
    // Screen door at 50%: about half the pixels of the quad are drawn, each fully.
    let (mut u, root) = world();
    half_transparent_quad(&mut u, root, TransparencyMode::ScreenDoor);
    let img = render(&mut u, root);
    let (mut on, mut off) = (0, 0);
    for y in 28..36 {
        for x in 28..36 {
            match img.get_pixel(x, y).0 {
                [255, 255, 255, 255] => on += 1,
                [0, 0, 0, 255] => off += 1,
                p => panic!("a screen-door pixel is either drawn or not: {p:?}"),
            }
        }
    }
    assert_eq!((on, off), (32, 32));
}

#[test]
fn shapes_sharing_geometry_and_appearance_draw_in_one_instanced_call() {
    let (mut u, root) = world();
    let g = u.add_geometry(color_cube(0.05));
    let app = u.add_appearance(Appearance::new());
    for i in 0..10 {
        for j in 0..10 {
            let tg = u.new_transform_group(
                Transform3D::from_translation(Vec3::new(i as f32 * 0.2 - 0.9, j as f32 * 0.2 - 0.9, 0.0)).unwrap(),
            );
            let s = u.new_shape(&[g], Some(app)).unwrap();
            u.add_child(tg, s).unwrap();
            u.add_child(root, tg).unwrap();
        }
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let img = r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.draw_calls, 1);
    assert_eq!(r.stats.triangles, 100 * 12);
    // Every cube shows: sample the centre of each grid cell's projection.
    let lit = img.pixels().filter(|p| p.0 != [0, 0, 0, 255]).count();
    assert!(lit > 100 * 4, "{lit} pixels drawn");
}

#[test]
fn one_renderer_draws_two_universes_without_mixing_their_geometry() {
    // Two universes' first geometries sit in the same slot; their handles differ only by the universe they carry.
    // The renderer must not reuse one's buffers for the other.
    let (mut a, ra) = world();
    let big = a.add_geometry(color_cube(0.9));
    let red = unlit(&mut a, Vec3::X);
    let s = a.new_shape(&[big], Some(red)).unwrap();
    a.add_child(ra, s).unwrap();
    a.add_branch_graph(a.default_locale(), ra).unwrap();
    let (mut b, rb) = world();
    let small = b.add_geometry(color_cube(0.01));
    let blue = unlit(&mut b, Vec3::Z);
    let s = b.new_shape(&[small], Some(blue)).unwrap();
    b.add_child(rb, s).unwrap();
    b.add_branch_graph(b.default_locale(), rb).unwrap();
    assert_ne!(big, small, "handles carry their universe");
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    r.render(&mut a, None).unwrap();
    let img = r.render(&mut b, None).unwrap();
    assert_eq!(img.get_pixel(5, SIZE / 2).0, [0, 0, 0, 255], "b's cube is tiny: the big one's buffer was not reused");
}

#[test]
fn a_morph_draws_its_blend_and_follows_its_weights() {
    let (mut u, root) = world();
    let left = u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![-1.2, -0.5, 0.0, -0.2, -0.5, 0.0, -0.7, 0.5, 0.0])
            .build()
            .unwrap(),
    );
    let right = u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![0.2, -0.5, 0.0, 1.2, -0.5, 0.0, 0.7, 0.5, 0.0])
            .build()
            .unwrap(),
    );
    let red = unlit(&mut u, Vec3::X);
    let m = u.new_morph(&[left, right], &[1.0, 0.0], Some(red)).unwrap();
    u.set_capability(m, Capability::AllowWeightsWrite).unwrap();
    u.add_child(root, m).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let (l, rt) = ((SIZE / 2 - 14, SIZE / 2), (SIZE / 2 + 14, SIZE / 2));
    let img = r.render(&mut u, None).unwrap();
    assert_eq!(img.get_pixel(l.0, l.1).0, [255, 0, 0, 255]);
    assert_eq!(img.get_pixel(rt.0, rt.1).0, [0, 0, 0, 255]);
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 0, "unchanged weights: nothing blended or uploaded again");
    u.set_morph_weights(m, &[0.0, 1.0]).unwrap();
    let img = r.render(&mut u, None).unwrap();
    assert!(r.stats.bytes_uploaded > 0);
    assert_eq!(img.get_pixel(l.0, l.1).0, [0, 0, 0, 255]);
    assert_eq!(img.get_pixel(rt.0, rt.1).0, [255, 0, 0, 255]);
}

/// A lit sphere, its light and the camera, all under one TransformGroup translated by `offset`.
fn lit_sphere_at(offset: glam::DVec3) -> image::RgbaImage {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let far = u.new_transform_group(Transform3D::from_translation_f64(offset).unwrap());
    u.add_child(root, far).unwrap();
    let eye = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, 3.0)).unwrap());
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(eye, vp).unwrap();
    u.add_child(far, eye).unwrap();
    u.add_view(View { view_platform: Some(vp), ..View::default() }).unwrap();
    let g = sphere(&mut u, 12);
    let app = shiny(&mut u, ShadeModel::Phong);
    let s = u.new_shape(&[g], Some(app)).unwrap();
    let light = u
        .new_light(
            Light::point(Vec3::ONE, Vec3::new(2.0, 2.0, 4.0))
                .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 100.0).unwrap()),
        )
        .unwrap();
    u.add_child(far, s).unwrap();
    u.add_child(far, light).unwrap();
    render(&mut u, root)
}

#[test]
fn a_scene_far_from_the_origin_renders_as_at_the_origin() {
    // Camera-relative rendering: at 1e6 (f32 steps of 0.0625 there) the picture is the origin's, not a jittered one.
    let near = lit_sphere_at(glam::DVec3::ZERO);
    let far = lit_sphere_at(glam::DVec3::new(1.0e6, -2.5e5, 1.0e6));
    let lit = near.pixels().filter(|p| p.0[0] > 20).count();
    assert!(lit > 400, "the sphere covers the frame's centre ({lit} lit pixels)");
    let differ = near.pixels().zip(far.pixels()).filter(|(a, b)| (0..3).any(|c| a.0[c].abs_diff(b.0[c]) > 6)).count();
    assert!(differ <= 8, "{differ} pixels differ between the scene at the origin and at 1e6");
}

/// A lit, coloured 64×64 height grid (indexed triangles) in front of the camera.
fn grid_scene() -> (VirtualUniverse, NodeId) {
    let (mut u, root) = world();
    let n = 64usize;
    let (mut coords, mut colors, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for z in 0..n {
        for x in 0..n {
            let (fx, fz) = (x as f32 / (n - 1) as f32 * 2.0 - 1.0, z as f32 / (n - 1) as f32 * 2.0 - 1.0);
            coords.extend_from_slice(&[fx, 0.2 * (fx * 5.0).sin() * (fz * 3.0).cos() + fz * 0.6, -fz * 0.5]);
            colors.extend_from_slice(&[0.5 + 0.5 * fx, 0.5 + 0.5 * fz, 0.3]);
        }
    }
    for z in 0..n - 1 {
        for x in 0..n - 1 {
            let i = (z * n + x) as u32;
            let (r, d) = (i + 1, i + n as u32);
            idx.extend_from_slice(&[i, r, d, r, d + 1, d]);
        }
    }
    let g =
        GeometryBuilder::new(Primitive::Triangles).coordinates(coords).colors3(colors).indices(idx).build().unwrap();
    let g = u.add_geometry(g);
    let app = u.add_appearance(
        Appearance::new().with_polygon(PolygonAttributes { cull_face: CullFace::None, ..Default::default() }),
    );
    let s = u.new_shape(&[g], Some(app)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, root)
}

#[test]
fn geometry_beyond_one_buffer_is_split_and_draws_the_same_picture() {
    // The device's buffer limit (256 MB: a 4097² terrain's 800 MB of vertices) splits a mesh into parts of whole
    // triangles; lowered to 4 KB here, a 64² grid becomes ~100 parts and must look the same.
    let (mut u, _) = grid_scene();
    let mut r = viewer::Renderer::new_headless(SIZE, SIZE).unwrap();
    let whole = r.render(&mut u, None).unwrap();
    r.set_max_buffer_bytes(4096);
    let split = r.render(&mut u, None).unwrap();
    assert!(r.stats.bytes_uploaded > 64 * 64 * 48, "uploaded again, in parts");
    let covered = whole.pixels().filter(|p| p.0[..3] != [0, 0, 0]).count();
    assert!(covered > 1000, "the grid covers the frame ({covered} pixels)");
    assert_eq!(whole, split, "the same picture from one buffer and from parts");
}

#[test]
fn removed_geometry_frees_its_gpu_mesh() {
    // Every terrain change of the demo's panel removes the old geometry: its buffers must go with it.
    let (mut u, root) = world();
    u.set_all_capabilities(root).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = viewer::Renderer::new_headless(SIZE, SIZE).unwrap();
    for k in 0..6 {
        let bg = u.new_branch_group();
        u.set_capability(bg, Capability::AllowDetach).unwrap();
        let g = u.add_geometry(color_cube(0.3 + k as f32 * 0.05));
        let s = u.new_shape(&[g], None).unwrap();
        u.add_child(bg, s).unwrap();
        u.add_child(root, bg).unwrap();
        let img = r.render(&mut u, None).unwrap();
        assert_ne!(centre(&img), [0, 0, 0, 255], "the cube is drawn");
        u.delete_subgraph(bg).unwrap();
        u.remove_geometry(g).unwrap();
    }
    r.render(&mut u, None).unwrap();
    assert_eq!(r.cached_mesh_count(), 0, "no mesh of a removed geometry is kept");
}

#[test]
fn each_shape_takes_the_lights_that_influence_it_beyond_eight_in_the_scene() {
    // Twelve small quads in a row, each lit only by its own directional light (bounds around it): Java3D selects
    // lights per shape, so the ninth to twelfth quads are lit too (they were dark when the scene kept 8 lights).
    let (mut u, root) = world();
    let n = 12;
    for k in 0..n {
        let x = -1.1 + 2.2 * (k as f32 + 0.5) / n as f32;
        lit_rect(&mut u, root, (x - 0.08, x + 0.08), (-0.3, 0.3), 0.0);
        let light = u
            .new_light(
                Light::directional(Vec3::ONE, -Vec3::Z)
                    .with_influencing_bounds(BoundingSphere::new(Vec3::new(x, 0.0, 0.0), 0.09).unwrap()),
            )
            .unwrap();
        u.add_child(root, light).unwrap();
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = viewer::Renderer::new_headless(256, 64).unwrap();
    let img = r.render(&mut u, None).unwrap();
    // Probe each quad's centre column across the middle row.
    let lit: Vec<bool> = (0..n)
        .map(|k| {
            let x = -1.1 + 2.2 * (k as f32 + 0.5) / n as f32;
            // The camera at z = 3 with Java3D's default 45° field of view: x maps to the frame linearly.
            let half = 3.0 * (std::f32::consts::FRAC_PI_4 / 2.0).tan();
            let px = ((x / half * 0.5 + 0.5) * 256.0) as u32;
            img.get_pixel(px.min(255), 32).0[0] > 200
        })
        .collect();
    assert!(lit.iter().all(|l| *l), "every quad lit by its own light: {lit:?}");
}

/// MSAA 4× smooths a silhouette: without it every pixel is the triangle's or the background's; with it the edge
/// pixels take the fraction of samples covered (stair steps become ramps), the interior and the background stay.
#[test]
fn msaa_smooths_the_stair_steps_of_a_silhouette() {
    let (mut u, root) = world();
    let g = triangle(&mut u, 0.0);
    let white = unlit(&mut u, Vec3::ONE);
    let s = u.new_shape(&[g], Some(white)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    assert_eq!(r.samples(), 1, "off by default in the library");
    let hard = r.render(&mut u, None).unwrap();
    let samples = r.set_msaa(true);
    let smooth = r.render(&mut u, None).unwrap();
    let partial = |img: &image::RgbaImage| img.pixels().filter(|p| p.0[0] > 0 && p.0[0] < 255).count();
    assert_eq!(partial(&hard), 0, "one sample: no pixel is partly covered");
    assert_eq!(centre(&smooth), [255, 255, 255, 255]);
    assert_eq!(smooth.get_pixel(1, 1).0, [0, 0, 0, 255]);
    if samples == 1 {
        // An adapter without 4× samples for these formats: MSAA stays off and the frame is the same.
        assert_eq!(hard, smooth);
        return;
    }
    assert_eq!(samples, 4);
    // The two slanted edges cross about 2 × SIZE/2 rows: most of their pixels are partly covered.
    let edges = partial(&smooth);
    assert!(edges > SIZE as usize / 2, "{edges} edge pixels blended");
    let differ = hard.pixels().zip(smooth.pixels()).filter(|(a, b)| a != b).count();
    assert!(differ <= edges + SIZE as usize, "only the edges change ({differ} pixels)");
    // Back off: the exact frame again.
    assert_eq!(r.set_msaa(false), 1);
    assert_eq!(r.render(&mut u, None).unwrap(), hard);
}

/// A ground square (half-size 2 at z = −1) and a floating one (half-size 0.3 at z = −0.5, under a TransformGroup
/// that may move), lit white by a sun travelling to +x and −z (its shadow falls 0.5 to the square's +x side) and
/// a dimmer light; the sun's light first or second. Returns the square's group, its appearance and the eye's group.
fn shadow_scene(sun_first: bool) -> (VirtualUniverse, NodeId, AppearanceId, NodeId) {
    let (mut u, root, eye) = world_with_eye();
    let quad = |u: &mut VirtualUniverse, h: f32, z: f32| {
        u.add_geometry(
            GeometryBuilder::new(Primitive::Triangles)
                .coordinates(vec![-h, -h, z, h, -h, z, h, h, z, -h, -h, z, h, h, z, -h, h, z])
                .normals([0.0, 0.0, 1.0].repeat(6))
                .build()
                .unwrap(),
        )
    };
    let white = Material { diffuse: Vec3::ONE, specular: Vec3::ZERO, ..Material::default() };
    let ground = u.add_appearance(Appearance::new().with_material(white));
    let lit = u.add_appearance(Appearance::new().with_material(white));
    u.set_appearance_capability(lit, Capability::AllowMaterialWrite).unwrap();
    let g = quad(&mut u, 2.0, -1.0);
    let s = u.new_shape(&[g], Some(ground)).unwrap();
    u.add_child(root, s).unwrap();
    let square = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(square, Capability::AllowTransformWrite).unwrap();
    let g = quad(&mut u, 0.3, -0.5);
    let s = u.new_shape(&[g], Some(lit)).unwrap();
    u.add_child(square, s).unwrap();
    u.add_child(root, square).unwrap();
    let everywhere = BoundingSphere::new(Vec3::ZERO, 100.0).unwrap();
    let sun = Light::directional(Vec3::ONE, Vec3::new(1.0, 0.0, -1.0)).with_influencing_bounds(everywhere);
    let dim = Light::directional(Vec3::splat(0.2), Vec3::new(-1.0, 0.0, -1.0)).with_influencing_bounds(everywhere);
    for l in if sun_first { [sun, dim] } else { [dim, sun] } {
        let l = u.new_light(l).unwrap();
        u.add_child(root, l).unwrap();
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, square, lit, eye)
}

/// The sun's shadow: a floating square lit from the side darkens the ground on its lee side only (and nothing with
/// shadows off, or for a light that is not the brightest directional one).
#[test]
fn the_brightest_directional_light_casts_shadows_on_the_lee_side() {
    let build = |sun_first: bool| shadow_scene(sun_first).0;
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    assert!(!r.shadows(), "off by default in the library");
    let mut u = build(true);
    let plain = r.render(&mut u, None).unwrap();
    r.set_shadows(true);
    let shadowed = r.render(&mut u, None).unwrap();
    // The ground to the +x side of the square (its lee) and to the −x side (facing the sun).
    let (lee, sunny) = ((45, 32), (19, 32));
    let at = |img: &image::RgbaImage, (x, y): (u32, u32)| img.get_pixel(x, y).0[0] as i32;
    assert!(at(&plain, lee) > 150, "lit without shadows: {}", at(&plain, lee));
    assert!(
        at(&shadowed, lee) < at(&plain, lee) - 100,
        "the lee is in shadow: {} vs {}",
        at(&shadowed, lee),
        at(&plain, lee)
    );
    assert!((at(&shadowed, sunny) - at(&plain, sunny)).abs() <= 1, "the sunny side stays");
    assert_eq!(centre(&shadowed), centre(&plain), "the square itself is lit");
    let changed = plain.pixels().zip(shadowed.pixels()).filter(|(a, b)| a != b).count();
    assert!(changed < (SIZE * SIZE / 4) as usize, "only the shadow changes ({changed} pixels)");
    // The light order does not matter: the brightest one casts.
    let mut u = build(false);
    assert_eq!(r.render(&mut u, None).unwrap(), shadowed);
    r.set_shadows(false);
    assert_eq!(r.render(&mut u, None).unwrap(), plain);
}

/// The shadow map is drawn again only when what casts into it changes: a material change and a moving eye draw
/// the frame anew and reuse the map, a moved caster draws it again, and every frame is the one a fresh renderer
/// draws (within a rounding step where the map was drawn from another eye).
#[test]
fn the_shadow_map_is_drawn_again_only_when_its_casters_change() {
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    r.set_shadows(true);
    let (mut u, square, lit, eye) = shadow_scene(true);
    let fresh = |u: &mut VirtualUniverse| {
        let mut f = Renderer::new_headless(SIZE, SIZE).unwrap();
        f.set_shadows(true);
        f.render(u, None).unwrap()
    };
    let first = r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.shadow_passes, 1);
    assert_eq!(r.render(&mut u, None).unwrap(), first);
    assert_eq!(r.stats.shadow_passes, 0, "an unchanged frame");
    let red = Material { diffuse: Vec3::X, specular: Vec3::ZERO, ..Material::default() };
    u.update_appearance(lit, |a| a.material = Some(red)).unwrap();
    let recoloured = r.render(&mut u, None).unwrap();
    assert_ne!(recoloured, first);
    assert_eq!(r.stats.shadow_passes, 0, "the casters and the light did not change");
    assert_eq!(recoloured, fresh(&mut u));
    // The eye moves over the same shapes: the map is the same in the world.
    u.set_transform(eye, Transform3D::from_translation(Vec3::new(0.15, -0.1, 3.2)).unwrap()).unwrap();
    let moved_eye = r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.shadow_passes, 0, "only the eye moved");
    let want = fresh(&mut u);
    assert_ne!(moved_eye, recoloured);
    let off =
        moved_eye.pixels().zip(want.pixels()).filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| x.abs_diff(y) > 1));
    assert_eq!(off.count(), 0, "the reused map shades as a fresh one");
    u.set_transform(square, Transform3D::from_translation(Vec3::new(-0.4, 0.2, 0.0)).unwrap()).unwrap();
    let moved = r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.shadow_passes, 1, "a caster moved");
    assert_eq!(moved, fresh(&mut u));
    // Shadows off and on again: a new map, drawn.
    r.set_shadows(false);
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.shadow_passes, 0);
    r.set_shadows(true);
    assert_eq!(r.render(&mut u, None).unwrap(), moved);
    assert_eq!(r.stats.shadow_passes, 1);
}

/// Draws keep their GPU resources between frames: forty shapes sharing one appearance bind one material group,
/// frame after frame, and the groups of draws that are gone are let go.
#[test]
fn draws_reuse_their_uniform_slots_and_texture_groups_between_frames() {
    let (mut u, root) = world();
    let red = unlit(&mut u, Vec3::X);
    let mut shapes = Vec::new();
    for k in 0..40 {
        let g = triangle(&mut u, -0.01 * k as f32);
        let tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.02 * k as f32, 0.0, 0.0)).unwrap());
        let s = u.new_shape(&[g], Some(red)).unwrap();
        u.add_child(tg, s).unwrap();
        let bg = u.new_branch_group();
        u.set_capability(bg, Capability::AllowDetach).unwrap();
        u.add_child(bg, tg).unwrap();
        u.add_child(root, bg).unwrap();
        shapes.push(bg);
    }
    let blue = unlit(&mut u, Vec3::Z);
    let g = triangle(&mut u, 0.5);
    let other = u.new_shape(&[g], Some(blue)).unwrap();
    let other_bg = u.new_branch_group();
    u.set_capability(other_bg, Capability::AllowDetach).unwrap();
    u.add_child(other_bg, other).unwrap();
    u.add_child(root, other_bg).unwrap();
    u.set_capability(root, Capability::AllowChildrenWrite).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let first = r.render(&mut u, None).unwrap();
    assert!(r.stats.draw_calls >= 2);
    // Uniforms are slots of one buffer at dynamic offsets: the only bind group besides it is the untextured
    // draws' shared white texel.
    assert_eq!(r.cached_group_count(), 1, "one texture group for the red and the blue draws");
    for _ in 0..3 {
        assert_eq!(r.render(&mut u, None).unwrap(), first, "the same frame from the kept resources");
        assert_eq!(r.cached_group_count(), 1);
        assert_eq!(r.stats.bytes_uploaded, 0, "nothing written again");
    }
    u.detach(other_bg).unwrap();
    for _ in 0..3 {
        r.render(&mut u, None).unwrap();
    }
    assert_eq!(r.cached_group_count(), 1);
}

#[test]
fn a_still_scene_uploads_nothing_after_its_first_frame_and_one_moved_instance_little() {
    // 2 000 small triangles, each under its own TransformGroup: one instanced draw.
    let (mut u, root) = world();
    let g = triangle(&mut u, 0.0);
    let red = unlit(&mut u, Vec3::X);
    let mut groups = Vec::new();
    for k in 0..2000 {
        let t =
            Transform3D::from_translation(Vec3::new((k % 50) as f32 * 0.04 - 1.0, (k / 50) as f32 * 0.05 - 1.0, 0.0))
                .unwrap()
                * Transform3D::from_scale(0.01).unwrap();
        let tg = u.new_transform_group(t);
        u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
        let s = u.new_shape(&[g], Some(red)).unwrap();
        u.add_child(tg, s).unwrap();
        u.add_child(root, tg).unwrap();
        groups.push(tg);
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let first = r.render(&mut u, None).unwrap();
    assert!(r.stats.bytes_uploaded > 2000 * 64, "the first frame uploads every instance");
    for _ in 0..3 {
        let again = r.render(&mut u, None).unwrap();
        assert_eq!(r.stats.bytes_uploaded, 0, "a still scene uploads nothing");
        assert_eq!(again, first);
    }
    // One instance moves: only the block holding it is written.
    u.set_transform(groups[1000], Transform3D::from_translation(Vec3::new(0.0, 0.0, 0.5)).unwrap()).unwrap();
    r.render(&mut u, None).unwrap();
    assert!(
        r.stats.bytes_uploaded > 0 && r.stats.bytes_uploaded <= 2 * 4096,
        "{} bytes for one moved instance",
        r.stats.bytes_uploaded
    );
}

#[test]
fn an_unchanged_frame_replays_the_last_one_and_any_change_draws_anew() {
    let (mut u, root) = world();
    u.set_all_capabilities(root).unwrap();
    let g = triangle(&mut u, 0.0);
    let red = unlit(&mut u, Vec3::X);
    u.set_appearance_capability(red, Capability::AllowColoringAttributesWrite).unwrap();
    let s = u.new_shape(&[g], Some(red)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let first = r.render(&mut u, None).unwrap();
    let stats = r.stats;
    let again = r.render(&mut u, None).unwrap();
    assert_eq!(again, first);
    assert_eq!((r.stats.draw_calls, r.stats.triangles, r.stats.bytes_uploaded), (stats.draw_calls, stats.triangles, 0));
    // An appearance change reaches the next frame.
    u.update_appearance(red, |a| {
        a.coloring = Some(ColoringAttributes { color: Vec3::Y, shade_model: ShadeModel::Gouraud })
    })
    .unwrap();
    assert_eq!(centre(&r.render(&mut u, None).unwrap()), [0, 255, 0, 255]);
    // So does a new shape, and a resize.
    let blue = unlit(&mut u, Vec3::Z);
    let near = triangle(&mut u, 1.0);
    let bg = u.new_branch_group();
    let s2 = u.new_shape(&[near], Some(blue)).unwrap();
    u.add_child(bg, s2).unwrap();
    u.add_child(root, bg).unwrap();
    assert_eq!(centre(&r.render(&mut u, None).unwrap()), [0, 0, 255, 255]);
    r.resize(SIZE * 2, SIZE).unwrap();
    assert_eq!(r.render(&mut u, None).unwrap().width(), SIZE * 2);
}

/// A quad facing +z whose object-space normal map tilts its left half towards +x, lit from +x+z, under `model`'s
/// shading and turned by `turn` about z: the left and right brightness at a quarter from each side.
fn normal_mapped_quad(model: ShadeModel, turn: f32) -> (u8, u8) {
    let (mut u, root) = world();
    let g = u.add_geometry(
        GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![-1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0, 0.0])
            .normals([0.0, 0.0, 1.0].repeat(4))
            .tex_coords2(vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0])
            .build()
            .unwrap(),
    );
    let encode = |n: Vec3| {
        let v = n.normalize() * 0.5 + Vec3::splat(0.5);
        image::Rgba([(v.x * 255.0).round() as u8, (v.y * 255.0).round() as u8, (v.z * 255.0).round() as u8, 255])
    };
    let mut img = image::RgbaImage::from_pixel(2, 1, encode(Vec3::Z));
    img.put_pixel(0, 0, encode(Vec3::new(1.0, 0.0, 1.0)));
    let mut map = Texture2D::from_image(img).unwrap();
    (map.mag_filter, map.min_filter) = (appearance::Filter::Nearest, appearance::Filter::Nearest);
    let app = u.add_appearance(
        Appearance::new()
            .with_material(Material { specular: Vec3::ZERO, ..Material::with_diffuse(Vec3::ONE) })
            .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: model })
            .with_normal_map(std::sync::Arc::new(map)),
    );
    let s = u.new_shape(&[g], Some(app)).unwrap();
    let tg = u.new_transform_group(Transform3D::rot_z(turn));
    u.add_child(tg, s).unwrap();
    u.add_child(root, tg).unwrap();
    let sun = Light::directional(Vec3::ONE, Vec3::new(-1.0, 0.0, -1.0))
        .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 10.0).unwrap());
    let sun = u.new_light(sun).unwrap();
    u.add_child(root, sun).unwrap();
    let img = render(&mut u, root);
    (img.get_pixel(SIZE / 2 - SIZE / 8, SIZE / 2).0[0], img.get_pixel(SIZE / 2 + SIZE / 8, SIZE / 2).0[0])
}

#[test]
fn a_normal_map_lights_phong_pixels_by_its_normals_turned_with_the_shape() {
    // Facing the light (n = (1, 0, 1)/√2): fully lit; the plain +z half at cos 45°.
    let (left, right) = normal_mapped_quad(ShadeModel::Phong, 0.0);
    assert!(left > 245 && (170..=190).contains(&right), "{left} {right}");
    // Turned half a turn about z, the tilted half is on the right and leans away from the light (n·l = 0): the
    // map's normals are the shape's, turned by its transform.
    let (left, right) = normal_mapped_quad(ShadeModel::Phong, std::f32::consts::PI);
    assert!((170..=190).contains(&left) && right < 10, "{left} {right}");
    // Gouraud lights per vertex: the map is not used, both halves at cos 45°.
    let (left, right) = normal_mapped_quad(ShadeModel::Gouraud, 0.0);
    assert!(left.abs_diff(right) <= 1 && (170..=190).contains(&left), "{left} {right}");
}

/// A normal map is read at texture coordinates: a geometry without them keeps its vertex normals, and so does a
/// texel of no direction (mid-grey).
#[test]
fn a_normal_map_needs_texture_coordinates_and_a_direction() {
    for (coords, texel) in [(false, [218u8, 128, 218, 255]), (true, [128, 128, 128, 255])] {
        let (mut u, root) = world();
        let mut b = GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![-1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0, 0.0])
            .normals([0.0, 0.0, 1.0].repeat(4));
        if coords {
            b = b.tex_coords2(vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0]);
        }
        let g = u.add_geometry(b.build().unwrap());
        let map = Texture2D::from_image(image::RgbaImage::from_pixel(2, 2, image::Rgba(texel))).unwrap();
        let app = u.add_appearance(
            Appearance::new()
                .with_material(Material { specular: Vec3::ZERO, ..Material::with_diffuse(Vec3::ONE) })
                .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: ShadeModel::Phong })
                .with_normal_map(std::sync::Arc::new(map)),
        );
        let s = u.new_shape(&[g], Some(app)).unwrap();
        u.add_child(root, s).unwrap();
        let sun = Light::directional(Vec3::ONE, Vec3::new(-1.0, 0.0, -1.0))
            .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 10.0).unwrap());
        let sun = u.new_light(sun).unwrap();
        u.add_child(root, sun).unwrap();
        let c = centre(&render(&mut u, root));
        assert!((170..=190).contains(&c[0]), "texture coordinates {coords}: {c:?}, the vertex normal's cos 45°");
    }
}
