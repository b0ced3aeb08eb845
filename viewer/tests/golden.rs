//! Golden images: whole frames of a few scenes compared with committed PNGs, within 1/255 per channel (a small
//! share of pixels, at most 0.1%, may differ more: triangle-edge coverage is the one thing drivers round
//! differently). `UPDATE_GOLDEN=1 cargo test -p viewer --test integration golden::` rewrites them; a mismatch
//! writes the frame to `target/golden-diff/`.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Vec3, Vec4};
use scenegraph::appearance::Filter;
use scenegraph::*;
use viewer::Renderer;
use viewer::demo::{DemoParams, DemoScene};

use crate::common;

use common::*;

fn check(name: &str, frame: &image::RgbaImage) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let path = dir.join(format!("{name}.png"));
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        frame.save(&path).unwrap();
        return;
    }
    let golden = image::open(&path).unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 writes it)", path.display()));
    let golden = golden.to_rgba8();
    assert_eq!(golden.dimensions(), frame.dimensions(), "{name}: size");
    let off = golden
        .pixels()
        .zip(frame.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| (*x as i32 - y as i32).abs() > 1))
        .count();
    let allowed = (frame.width() * frame.height()) as usize / 1000;
    if off > allowed {
        let out = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/golden-diff");
        std::fs::create_dir_all(&out).unwrap();
        frame.save(out.join(format!("{name}-actual.png"))).unwrap();
        panic!("{name}: {off} pixels differ by more than 1/255 (at most {allowed} may); frame in {}", out.display());
    }
}

fn frame(u: &mut VirtualUniverse, w: u32, h: u32) -> image::RgbaImage {
    let mut r = Renderer::new_headless(w, h).unwrap();
    r.render(u, None).unwrap()
}

#[test]
fn golden_lit_spheres() {
    // Three spheres, FLAT, GOURAUD and PHONG, under a directional, a point and a spot light.
    let (mut u, root) = world();
    let g = sphere(&mut u, 8);
    let everywhere = BoundingSphere::new(Vec3::ZERO, 100.0).unwrap();
    for (k, model) in [ShadeModel::Flat, ShadeModel::Gouraud, ShadeModel::Phong].into_iter().enumerate() {
        let app = u.add_appearance(
            Appearance::new()
                .with_material(Material {
                    diffuse: Vec3::new(0.6, 0.3, 0.2),
                    specular: Vec3::splat(0.8),
                    shininess: 40.0,
                    ..Material::default()
                })
                .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: model }),
        );
        let tg = u.new_transform_group(
            Transform3D::from_mat4(
                glam::Mat4::from_translation(Vec3::new(-0.8 + 0.8 * k as f32, 0.0, 0.0))
                    * glam::Mat4::from_scale(Vec3::splat(0.36)),
            )
            .unwrap(),
        );
        let s = u.new_shape(&[g], Some(app)).unwrap();
        u.add_child(tg, s).unwrap();
        u.add_child(root, tg).unwrap();
    }
    let lights = [
        Light::directional(Vec3::splat(0.6), Vec3::new(-0.4, -0.5, -1.0)),
        Light::point(Vec3::new(0.2, 0.4, 1.0), Vec3::new(0.0, 1.5, 1.5)),
        Light::spot(Vec3::new(1.0, 0.9, 0.5), Vec3::new(0.8, 0.0, 2.0), Vec3::new(0.0, 0.0, -1.0), 0.12, 4.0),
        Light::ambient(Vec3::splat(0.2)),
    ];
    for l in lights {
        let l = u.new_light(l.with_influencing_bounds(everywhere)).unwrap();
        u.add_child(root, l).unwrap();
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    check("lit_spheres", &frame(&mut u, 192, 80));
}

#[test]
fn golden_textures_lines_points_and_blending() {
    let (mut u, root) = world();
    // An 8×8 checker, filtered and mipmapped, on a quad in MODULATE over a red colour.
    let mut img = image::RgbaImage::new(8, 8);
    for (x, y, p) in img.enumerate_pixels_mut() {
        *p = if (x + y) % 2 == 0 { image::Rgba([255, 255, 255, 255]) } else { image::Rgba([40, 90, 200, 255]) };
    }
    let mut tex = Texture2D::from_image(img).unwrap();
    tex.mipmaps = true;
    tex.mag_filter = Filter::Linear;
    let quad = u.add_geometry(
        GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![-1.2, -0.7, 0.0, -0.1, -0.7, 0.0, -0.1, 0.7, 0.0, -1.2, 0.7, 0.0])
            .tex_coords2(vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0])
            .build()
            .unwrap(),
    );
    let textured = u.add_appearance(
        Appearance::new()
            .with_coloring(ColoringAttributes { color: Vec3::new(1.0, 0.6, 0.6), shade_model: ShadeModel::Gouraud })
            .with_texture(Arc::new(tex), TextureAttributes { mode: TextureMode::Modulate, ..Default::default() }),
    );
    // A wireframe sphere and its points, right.
    let g = sphere(&mut u, 6);
    let wire = u.add_appearance(
        Appearance::new()
            .with_coloring(ColoringAttributes { color: Vec3::new(0.2, 1.0, 0.3), shade_model: ShadeModel::Gouraud })
            .with_polygon(PolygonAttributes {
                mode: PolygonMode::Line,
                cull_face: CullFace::None,
                ..Default::default()
            }),
    );
    let points = u.add_appearance(
        Appearance::new()
            .with_coloring(ColoringAttributes { color: Vec3::new(1.0, 1.0, 0.0), shade_model: ShadeModel::Gouraud })
            .with_polygon(PolygonAttributes { mode: PolygonMode::Point, ..Default::default() }),
    );
    // A 40% transparent blue quad over both.
    let over = u.add_geometry(
        GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![-0.5, -0.4, 0.8, 0.5, -0.4, 0.8, 0.5, 0.4, 0.8, -0.5, 0.4, 0.8])
            .colors4(Vec4::new(0.1, 0.2, 1.0, 1.0).to_array().repeat(4))
            .build()
            .unwrap(),
    );
    let glass = u.add_appearance(
        Appearance::new()
            .with_transparency(TransparencyAttributes { mode: TransparencyMode::Blended, transparency: 0.4 }),
    );
    let right = u.new_transform_group(
        Transform3D::from_mat4(
            glam::Mat4::from_translation(Vec3::new(0.6, 0.0, 0.0)) * glam::Mat4::from_scale(Vec3::splat(0.6)),
        )
        .unwrap(),
    );
    for (geometry, app, parent) in [(quad, textured, root), (g, wire, right), (g, points, right), (over, glass, root)] {
        let s = u.new_shape(&[geometry], Some(app)).unwrap();
        u.add_child(parent, s).unwrap();
    }
    u.add_child(root, right).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    check("textures_lines_points_blending", &frame(&mut u, 160, 96));
}

#[test]
fn golden_demo_terrain() {
    // The terrain alone (the rain is checked by pixel statistics below).
    let water = viewer::demo::WaterDemo { rain: false, ..Default::default() };
    let params = DemoParams { iterations: 6, water, ..DemoParams::default() };
    let mut scene = DemoScene::build(&params).unwrap();
    scene.universe.tick(0, &[]).unwrap(); // the orbit behavior places the eye
    check("demo_terrain", &frame(&mut scene.universe, 192, 108));
    scene.apply(&DemoParams { basins: true, polygon_mode: PolygonMode::Line, ..params }).unwrap();
    check("demo_terrain_basins_wireframe", &frame(&mut scene.universe, 192, 108));
}

#[test]
fn demo_rain_shows_drops_over_the_terrain() {
    // The same frame with and without rain: the drops are the pixels that changed, light blue, a few percent.
    let dry = DemoParams {
        iterations: 7,
        water: viewer::demo::WaterDemo { rain: false, ..Default::default() },
        ..DemoParams::default()
    };
    let mut a = DemoScene::build(&dry).unwrap();
    a.universe.tick(0, &[]).unwrap();
    let dry_frame = frame(&mut a.universe, 320, 180);
    let wet = DemoParams { water: viewer::demo::WaterDemo { size: 3.0, ..Default::default() }, ..dry };
    let mut b = DemoScene::build(&wet).unwrap();
    b.universe.tick(0, &[]).unwrap();
    let status = b.water_status().unwrap();
    // Most of what fell is still drops (the rest in lakes or off the map).
    let emitted = status.balance.emitted.drops as usize;
    assert!(emitted > 1000 && 2 * status.live > emitted && status.balance.is_balanced(), "{status:?}");
    let wet_frame = frame(&mut b.universe, 320, 180);
    let changed: Vec<_> =
        dry_frame.pixels().zip(wet_frame.pixels()).filter(|(d, w)| d.0 != w.0).map(|(_, w)| w.0).collect();
    let share = changed.len() as f64 / (320.0 * 180.0);
    assert!(share > 0.01 && share < 0.5, "{share}");
    let bluish = changed.iter().filter(|p| p[2] as u32 > p[0] as u32 + 10).count() as f64 / changed.len() as f64;
    assert!(bluish > 0.8, "drops are light blue: {bluish}");
}

#[test]
fn demo_lakes_fill_and_show_as_blue_surfaces() {
    // Thirty simulated seconds of the demo's rain: lakes hold water; hiding their surfaces changes only bluish
    // pixels.
    let water = viewer::demo::WaterDemo { warmup_s: 30.0, ..Default::default() };
    let wet = DemoParams { iterations: 7, water, ..DemoParams::default() };
    let mut s = DemoScene::build(&wet).unwrap();
    s.universe.tick(0, &[]).unwrap();
    let status = s.water_status().unwrap();
    let (lakes, _, _, largest) = status.lakes.unwrap();
    assert!(lakes > 10 && largest > 20.0 && status.balance.is_balanced(), "{status:?}");
    assert!(status.balance.in_lakes.quanta > 0);
    let with = frame(&mut s.universe, 320, 180);
    let dry = viewer::demo::WaterDemo { show_lakes: false, ..wet.water.clone() };
    s.apply(&DemoParams { water: dry, ..wet.clone() }).unwrap();
    let without = frame(&mut s.universe, 320, 180);
    let changed: Vec<_> = with.pixels().zip(without.pixels()).filter(|(a, b)| a.0 != b.0).map(|(a, _)| a.0).collect();
    let share = changed.len() as f64 / (320.0 * 180.0);
    assert!(share > 0.002 && share < 0.5, "lakes cover {share} of the frame");
    let bluish = changed.iter().filter(|p| p[2] as u32 > p[0] as u32 + 10).count() as f64 / changed.len() as f64;
    assert!(bluish > 0.8, "lakes are blue: {bluish}");
}
