//! Point sprites (our extension): boxes, spheres and billboards drawn once per point in one instanced call, their
//! points re-uploaded only over the changed range; and the alpha test on every shape.

use std::sync::Arc;

use glam::{Vec3, Vec4};
use scenegraph::appearance::Filter;
use scenegraph::*;
use viewer::{RenderStats, Renderer};

use crate::common;

use common::*;

/// Where a world point at z = 0 lands in the 64×64 frame of `common::world` (camera 3 back, 45° field of view).
fn pixel(p: Vec3) -> (u32, u32) {
    let half = 3.0 * (std::f32::consts::FRAC_PI_8).tan();
    let x = (SIZE as f32 / 2.0 * (1.0 + p.x / half)).floor();
    let y = (SIZE as f32 / 2.0 * (1.0 - p.y / half)).floor();
    (x as u32, y as u32)
}

fn points(coords: &[Vec3]) -> GeometryArray {
    let mut g = GeometryBuilder::new(Primitive::Points)
        .coordinates(coords.iter().flat_map(|p| p.to_array()).collect())
        .by_reference()
        .build()
        .unwrap();
    g.set_capability(Capability::AllowRefDataWrite).unwrap();
    g.set_capability(Capability::AllowCountWrite).unwrap();
    g
}

fn sprite_appearance(shape: SpriteShape, size: f32, color: Vec3) -> Appearance {
    Appearance::new()
        .with_coloring(ColoringAttributes { color, shade_model: ShadeModel::Gouraud })
        .with_point(PointAttributes { sprite: Some(PointSprite::new(shape, size)), ..Default::default() })
}

/// Draws `pts` as sprites of `app` (live) and returns the frame and its statistics.
fn draw(pts: &[Vec3], app: Appearance) -> (image::RgbaImage, RenderStats) {
    let (mut u, root) = world();
    let g = u.add_geometry(points(pts));
    let a = u.add_appearance(app);
    let s = u.new_shape(&[g], Some(a)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let img = r.render(&mut u, None).unwrap();
    (img, r.stats)
}

const PTS: [Vec3; 3] = [Vec3::new(-0.7, 0.0, 0.0), Vec3::new(0.7, 0.0, 0.0), Vec3::new(0.0, 0.7, 0.0)];

fn check_three(img: &image::RgbaImage, color: [u8; 4]) {
    for p in PTS {
        let (x, y) = pixel(p);
        assert_eq!(img.get_pixel(x, y).0, color, "at the point {p} (pixel {x},{y})");
    }
    for between in [Vec3::ZERO, Vec3::new(-0.35, 0.35, 0.0), Vec3::new(0.0, -0.7, 0.0)] {
        let (x, y) = pixel(between);
        assert_eq!(img.get_pixel(x, y).0, [0, 0, 0, 255], "between the points, at {between}");
    }
}

#[test]
fn box_sprites_cover_their_points_only() {
    let (img, stats) = draw(&PTS, sprite_appearance(SpriteShape::Box, 0.3, Vec3::X));
    check_three(&img, [255, 0, 0, 255]);
    assert_eq!((stats.draw_calls, stats.triangles), (1, 3 * 12), "one instanced call of 12 triangles a point");
    // Edge 0.3: 0.1 beside a point is inside, 0.25 beside it is outside.
    let (x, y) = pixel(PTS[1] + Vec3::new(0.1, 0.1, 0.0));
    assert_eq!(img.get_pixel(x, y).0, [255, 0, 0, 255]);
    let (x, y) = pixel(PTS[1] + Vec3::new(0.25, 0.0, 0.0));
    assert_eq!(img.get_pixel(x, y).0, [0, 0, 0, 255]);
}

#[test]
fn sphere_sprites_cover_their_points_only() {
    let (img, stats) = draw(&PTS, sprite_appearance(SpriteShape::Sphere, 0.3, Vec3::Y));
    check_three(&img, [0, 255, 0, 255]);
    assert_eq!(stats.draw_calls, 1);
    assert!(stats.triangles >= 3 * 64);
    // Round: the corner of the bounding square (0.13, 0.13 away: 0.18 > radius 0.15) is background.
    let (x, y) = pixel(PTS[1] + Vec3::new(0.13, 0.13, 0.0));
    assert_eq!(img.get_pixel(x, y).0, [0, 0, 0, 255]);
}

#[test]
fn billboards_face_the_eye_whatever_the_shape_transform() {
    // Under a quarter turn about y a flat quad in the xy plane would be seen edge-on; a billboard still faces the eye.
    let (mut u, root) = world();
    let g = u.add_geometry(points(&[Vec3::ZERO]));
    let a = u.add_appearance(sprite_appearance(SpriteShape::Billboard, 0.6, Vec3::Z));
    let s = u.new_shape(&[g], Some(a)).unwrap();
    let tg = u.new_transform_group(Transform3D::rot_y(std::f32::consts::FRAC_PI_2));
    u.add_child(tg, s).unwrap();
    u.add_child(root, tg).unwrap();
    let g2 = u.add_geometry(points(&[PTS[0], PTS[1]]));
    let s2 = u.new_shape(&[g2], Some(a)).unwrap();
    u.add_child(root, s2).unwrap();
    let img = render(&mut u, root);
    for p in [Vec3::ZERO, Vec3::new(0.25, 0.25, 0.0), PTS[0], PTS[1]] {
        let (x, y) = pixel(p);
        assert_eq!(img.get_pixel(x, y).0, [0, 0, 255, 255], "at {p}");
    }
    let (x, y) = pixel(Vec3::new(0.0, -0.4, 0.0));
    assert_eq!(img.get_pixel(x, y).0, [0, 0, 0, 255], "side 0.6 ends 0.3 from the centre");
}

#[test]
fn sprites_are_lit_by_their_material() {
    // A box facing the light head on shows its full diffuse colour on the face towards the eye.
    let (mut u, root) = world();
    let light = u
        .new_light(
            Light::directional(Vec3::ONE, -Vec3::Z)
                .with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 100.0).unwrap()),
        )
        .unwrap();
    u.add_child(root, light).unwrap();
    let g = u.add_geometry(points(&[Vec3::ZERO]));
    let m = Material {
        ambient: Vec3::ZERO,
        diffuse: Vec3::new(0.0, 0.8, 0.0),
        specular: Vec3::ZERO,
        ..Material::default()
    };
    let a = u.add_appearance(sprite_appearance(SpriteShape::Box, 0.5, Vec3::X).with_material(m));
    let s = u.new_shape(&[g], Some(a)).unwrap();
    u.add_child(root, s).unwrap();
    let img = render(&mut u, root);
    let c = centre(&img);
    assert!(c[0] == 0 && (c[1] as i32 - 204).abs() <= 2 && c[2] == 0, "lit front face: {c:?}");
}

/// 2×2 texels: the left column transparent green, the right column opaque red.
fn half_transparent() -> Arc<Texture2D> {
    let mut img = image::RgbaImage::new(2, 2);
    for y in 0..2 {
        img.put_pixel(0, y, image::Rgba([0, 255, 0, 0]));
        img.put_pixel(1, y, image::Rgba([255, 0, 0, 255]));
    }
    let mut t = Texture2D::from_image(img).unwrap();
    t.mag_filter = Filter::Nearest;
    t.min_filter = Filter::Nearest;
    Arc::new(t)
}

fn textured(app: Appearance, alpha_test: f32) -> Appearance {
    let attrs = TextureAttributes { mode: TextureMode::Replace, blend_color: Vec4::ZERO, ..Default::default() };
    app.with_texture(half_transparent(), attrs)
        .with_rendering(RenderingAttributes { alpha_test_value: alpha_test, ..Default::default() })
}

#[test]
fn the_alpha_test_discards_transparent_texels_of_sprites_and_shapes() {
    let left = pixel(Vec3::new(-0.25, 0.0, 0.0));
    let right = pixel(Vec3::new(0.25, 0.0, 0.0));
    // A textured billboard drop: without the test its transparent half is drawn (no blending), with it discarded.
    for (test, want_left) in [(0.0, [0, 255, 0]), (0.5, [0, 0, 0])] {
        let (img, _) = draw(&[Vec3::ZERO], textured(sprite_appearance(SpriteShape::Billboard, 1.0, Vec3::ONE), test));
        assert_eq!(img.get_pixel(left.0, left.1).0[..3], want_left, "alpha test {test}");
        assert_eq!(img.get_pixel(right.0, right.1).0, [255, 0, 0, 255]);
    }
    // The same on an ordinary quad.
    let (mut u, root) = world();
    let g = u.add_geometry(
        GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![-0.5, -0.5, 0.0, 0.5, -0.5, 0.0, 0.5, 0.5, 0.0, -0.5, 0.5, 0.0])
            .tex_coords2(vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0])
            .build()
            .unwrap(),
    );
    let a = u.add_appearance(textured(Appearance::new(), 0.5));
    let s = u.new_shape(&[g], Some(a)).unwrap();
    u.add_child(root, s).unwrap();
    let img = render(&mut u, root);
    assert_eq!(img.get_pixel(left.0, left.1).0, [0, 0, 0, 255]);
    assert_eq!(img.get_pixel(right.0, right.1).0, [255, 0, 0, 255]);
}

#[test]
fn changed_points_upload_twelve_bytes_each() {
    let (mut u, root) = world();
    let pts: Vec<Vec3> =
        (0..1000).map(|i| Vec3::new((i % 40) as f32 * 0.05 - 1.0, (i / 40) as f32 * 0.05 - 0.6, 0.0)).collect();
    let g = u.add_geometry(points(&pts));
    let a = u.add_appearance(sprite_appearance(SpriteShape::Box, 0.02, Vec3::ONE));
    let s = u.new_shape(&[g], Some(a)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    r.render(&mut u, None).unwrap();
    assert!(r.stats.bytes_uploaded >= 12_000, "the first frame uploads every point");
    assert_eq!((r.stats.draw_calls, r.stats.triangles), (1, 12_000));
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 0, "nothing changed");
    u.update_geometry(g, &mut |d: &mut VertexData| {
        let c = d.coordinates_mut().unwrap();
        for v in &mut c[3 * 500..3 * 520] {
            *v += 0.01;
        }
        500..520
    })
    .unwrap();
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 240, "20 points of 12 bytes");
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 0);
}

#[test]
fn the_valid_count_limits_the_sprites_drawn() {
    let (mut u, root) = world();
    let g = u.add_geometry(points(&PTS));
    let a = u.add_appearance(sprite_appearance(SpriteShape::Box, 0.3, Vec3::X));
    let s = u.new_shape(&[g], Some(a)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let at = |img: &image::RgbaImage, p: Vec3| {
        let (x, y) = pixel(p);
        img.get_pixel(x, y).0
    };
    let img = r.render(&mut u, None).unwrap();
    assert_eq!(at(&img, PTS[2]), [255, 0, 0, 255]);
    u.set_valid_count(g, 2).unwrap();
    let img = r.render(&mut u, None).unwrap();
    assert_eq!((at(&img, PTS[0]), at(&img, PTS[1])), ([255, 0, 0, 255], [255, 0, 0, 255]));
    assert_eq!(at(&img, PTS[2]), [0, 0, 0, 255], "the third point is not drawn");
    assert_eq!(r.stats.triangles, 2 * 12);
    assert_eq!(r.stats.bytes_uploaded, 0, "every point is on the GPU already");
    u.set_valid_count(g, 0).unwrap();
    r.render(&mut u, None).unwrap();
    assert_eq!((r.stats.draw_calls, r.stats.triangles), (0, 0), "nothing to draw");
}

fn colored_points(coords: &[Vec3], colors: &[Vec3]) -> GeometryArray {
    let mut g = GeometryBuilder::new(Primitive::Points)
        .coordinates(coords.iter().flat_map(|p| p.to_array()).collect())
        .colors3(colors.iter().flat_map(|c| c.to_array()).collect())
        .by_reference()
        .build()
        .unwrap();
    g.set_capability(Capability::AllowRefDataWrite).unwrap();
    g
}

#[test]
fn sprites_take_their_points_colours_unless_told_to_ignore_them() {
    let colors = [Vec3::X, Vec3::Y, Vec3::Z];
    for shape in [SpriteShape::Box, SpriteShape::Sphere, SpriteShape::Billboard] {
        for ignore in [false, true] {
            let (mut u, root) = world();
            let g = u.add_geometry(colored_points(&PTS, &colors));
            let app = sprite_appearance(shape, 0.3, Vec3::ONE)
                .with_rendering(RenderingAttributes { ignore_vertex_colors: ignore, ..Default::default() });
            let a = u.add_appearance(app);
            let s = u.new_shape(&[g], Some(a)).unwrap();
            u.add_child(root, s).unwrap();
            let img = render(&mut u, root);
            for (p, c) in PTS.iter().zip(colors) {
                let (x, y) = pixel(*p);
                let want = if ignore { [255; 3] } else { [c.x, c.y, c.z].map(|v| (v * 255.0) as u8) };
                assert_eq!(img.get_pixel(x, y).0[..3], want, "{shape:?}, ignore {ignore}, at {p}");
            }
        }
    }
}

#[test]
fn changed_coloured_points_upload_sixteen_bytes_each() {
    let (mut u, root) = world();
    let pts: Vec<Vec3> =
        (0..1000).map(|i| Vec3::new((i % 40) as f32 * 0.05 - 1.0, (i / 40) as f32 * 0.05 - 0.6, 0.0)).collect();
    let g = u.add_geometry(colored_points(&pts, &vec![Vec3::ONE; 1000]));
    let a = u.add_appearance(sprite_appearance(SpriteShape::Billboard, 0.02, Vec3::ONE));
    let s = u.new_shape(&[g], Some(a)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    r.render(&mut u, None).unwrap();
    assert!(r.stats.bytes_uploaded >= 16_000, "the first frame uploads every point and colour");
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 0, "nothing changed");
    u.update_geometry(g, &mut |d: &mut VertexData| {
        let c = d.colors_mut().unwrap();
        c[3 * 500..3 * 520].fill(0.5);
        500..520
    })
    .unwrap();
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 20 * 16, "20 points: 12 bytes of position, 4 of RGBA8 colour");
}

/// Pixels of `img` nearest (in chromaticity) to each of `colors`, among those brighter than the background.
fn nearest_counts(img: &image::RgbaImage, colors: &[Vec3]) -> Vec<usize> {
    let mut counts = vec![0; colors.len()];
    for p in img.pixels() {
        let c = Vec3::new(p.0[0] as f32, p.0[1] as f32, p.0[2] as f32);
        if c.max_element() < 24.0 {
            continue;
        }
        let chroma = c / c.max_element();
        let nearest = (0..colors.len())
            .min_by(|&a, &b| {
                let d = |k: usize| (colors[k] / colors[k].max_element() - chroma).length();
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        counts[nearest] += 1;
    }
    counts
}

#[test]
fn water_drops_in_the_air_and_on_the_ground_are_drawn_in_their_phase_colours() {
    use water::scene::{PHASE_COLORS, WaterLook, WaterScene};
    use water::*;
    let frame = |color_by_phase: bool| {
        // Rain on a plane tilted along x: drops fall and run off, so both phases are always there.
        let n = 33;
        let map = terrain::HeightMap::new(n, n, (0..n * n).map(|k| 0.25 * (k % n) as f32).collect(), 1.0).unwrap();
        let mut sim = Simulation::new(&map, WaterParams { capacity: 3000, ..WaterParams::default() }).unwrap();
        let rain = RainEmitter { start: StartHeight::AboveTerrain(8.0), ..RainEmitter::default() };
        sim.add_emitter(Emitter::Rain(rain)).unwrap();
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        let look = WaterLook { color_by_phase, ..WaterLook::default() };
        let water = WaterScene::build(&mut u, sim, &look).unwrap();
        u.add_child(root, water.branch).unwrap();
        let light = Light::ambient(Vec3::ONE).with_influencing_bounds(BoundingSphere::new(Vec3::ZERO, 1e4).unwrap());
        let light = u.new_light(light).unwrap();
        u.add_child(root, light).unwrap();
        let to_eye = Transform3D::look_at(Vec3::new(16.0, 8.0, 60.0), Vec3::new(16.0, 5.0, 16.0), Vec3::Y).unwrap();
        let eye = u.new_transform_group(to_eye.invert().unwrap());
        let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
        u.add_child(eye, vp).unwrap();
        u.add_child(root, eye).unwrap();
        u.add_view(View { view_platform: Some(vp), back_clip_distance: 200.0, ..View::default() }).unwrap();
        u.add_branch_graph(u.default_locale(), root).unwrap();
        water.advance(&mut u, 3.0).unwrap();
        let run = water.run.borrow();
        let phases = &run.sim.drops().phase;
        let air = phases.iter().filter(|p| **p == Phase::Air).count();
        let ground = phases.iter().filter(|p| **p == Phase::Ground).count();
        assert!(air > 100 && ground > 100, "both phases: {air} in the air, {ground} on the ground");
        drop(run);
        let mut r = Renderer::new_headless(160, 120).unwrap();
        let img = r.render(&mut u, None).unwrap();
        let c = nearest_counts(&img, &[PHASE_COLORS[0], PHASE_COLORS[1], WaterLook::default().color]);
        [c[0], c[1], c[2]]
    };
    let [air, ground, water] = frame(true);
    eprintln!("coloured by phase: {air} air, {ground} ground, {water} water-coloured pixels");
    assert!(air > 100 && ground > 100, "coloured by phase: {air} air pixels, {ground} ground pixels, {water} other");
    assert!(water < (air + ground) / 10, "the water colour is gone: {water} of {}", air + ground + water);
    let [air, ground, water] = frame(false);
    eprintln!("one colour: {air} air, {ground} ground, {water} water-coloured pixels");
    assert!(ground == 0 && water > 100, "one water colour: {air} air-like, {ground} ground-like, {water} water");
}

#[test]
fn sprites_scale_by_a_vertex_attribute_point_by_point() {
    // Three billboards of side 0.25, the second scaled ×3 by vertex attribute 0, the third by a NaN (not drawn).
    let g = GeometryBuilder::new(Primitive::Points)
        .coordinates(PTS.iter().flat_map(|p| p.to_array()).collect())
        .vertex_attr(1, vec![1.0, 3.0, f32::NAN])
        .build();
    assert!(g.is_err(), "a non-finite attribute is refused at build");
    let mut g = GeometryBuilder::new(Primitive::Points)
        .coordinates(PTS.iter().flat_map(|p| p.to_array()).collect())
        .vertex_attr(1, vec![1.0, 3.0, 1.0])
        .by_reference()
        .build()
        .unwrap();
    g.set_capability(Capability::AllowRefDataWrite).unwrap();
    let (mut u, root) = world();
    let g = u.add_geometry(g);
    let sprite = PointSprite { scale_attr: Some(0), ..PointSprite::new(SpriteShape::Billboard, 0.25) };
    let app = Appearance::new()
        .with_coloring(ColoringAttributes { color: Vec3::X, shade_model: ShadeModel::Gouraud })
        .with_point(PointAttributes { sprite: Some(sprite), ..Default::default() });
    let a = u.add_appearance(app);
    let s = u.new_shape(&[g], Some(a)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    // The red run along the pixel row through a point: the billboard's side in pixels.
    let red_near = |img: &image::RgbaImage, p: Vec3| {
        let (cx, cy) = pixel(p);
        let red = |x: u32| img.get_pixel(x, cy).0 == [255, 0, 0, 255];
        if !red(cx) {
            return 0;
        }
        let left = (0..cx).rev().take_while(|&x| red(x)).count();
        let right = (cx + 1..SIZE).take_while(|&x| red(x)).count();
        (left + 1 + right) as u32
    };
    let img = r.render(&mut u, None).unwrap();
    let (small, big) = (red_near(&img, PTS[0]), red_near(&img, PTS[1]));
    let ratio = big as f32 / small as f32;
    assert!(small >= 4 && (2.5..3.5).contains(&ratio), "×3 the side: {small} and {big} pixels wide");
    // The scales change by reference like the points: the third drawn at 0 (a NaN written into the array draws
    // nothing), the first grown ×2.
    u.update_geometry(g, &mut |d: &mut VertexData| {
        let a = d.vertex_attrs_mut(0).unwrap();
        a[0] = 2.0;
        a[2] = f32::NAN;
        0..3
    })
    .unwrap();
    let img = r.render(&mut u, None).unwrap();
    let grown = red_near(&img, PTS[0]) as f32 / small as f32;
    assert!((1.6..2.4).contains(&grown), "×2 the side: {grown}× as wide");
    assert_eq!(red_near(&img, PTS[2]), 0, "a NaN scale draws nothing");
}
