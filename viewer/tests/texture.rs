//! Textures in Java3D's four modes, background images, and re-uploading only what by-reference updates changed.

use std::sync::Arc;

use glam::{Vec3, Vec4};
use scenegraph::appearance::Filter;
use scenegraph::*;
use viewer::Renderer;

use crate::common;

use common::*;

/// 2×2 texels: top-left red, top-right green (alpha 0), bottom-left blue, bottom-right white (alpha 128).
fn checker() -> Arc<Texture2D> {
    let mut img = image::RgbaImage::new(2, 2);
    img.put_pixel(0, 0, image::Rgba([255, 0, 0, 255]));
    img.put_pixel(1, 0, image::Rgba([0, 255, 0, 0]));
    img.put_pixel(0, 1, image::Rgba([0, 0, 255, 255]));
    img.put_pixel(1, 1, image::Rgba([255, 255, 255, 128]));
    let mut t = Texture2D::from_image(img).unwrap();
    t.mag_filter = Filter::Nearest;
    t.min_filter = Filter::Nearest;
    Arc::new(t)
}

/// A 2×2 quad at z = 0 with texture coordinates 0..1, in an unlit grey (0.5) appearance with the checker in `mode`.
fn textured_quad(mode: TextureMode) -> image::RgbaImage {
    let (mut u, root) = world();
    let g = u.add_geometry(
        GeometryBuilder::new(Primitive::Quads)
            .coordinates(vec![-1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0, 0.0])
            .tex_coords2(vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0])
            .build()
            .unwrap(),
    );
    let attrs = TextureAttributes { mode, blend_color: Vec4::new(0.0, 0.0, 1.0, 1.0), ..Default::default() };
    let app = u.add_appearance(
        Appearance::new()
            .with_coloring(ColoringAttributes { color: Vec3::splat(0.5), shade_model: ShadeModel::Gouraud })
            .with_texture(checker(), attrs),
    );
    let s = u.new_shape(&[g], Some(app)).unwrap();
    u.add_child(root, s).unwrap();
    render(&mut u, root)
}

/// The pixels over the four texels: top-left, top-right, bottom-left, bottom-right.
fn texels(img: &image::RgbaImage) -> [[i32; 4]; 4] {
    let (a, b) = (SIZE / 2 - 12, SIZE / 2 + 12);
    [(a, a), (b, a), (a, b), (b, b)].map(|(x, y)| img.get_pixel(x, y).0.map(i32::from))
}

fn close(got: [i32; 4], want: [i32; 3]) -> bool {
    (0..3).all(|k| (got[k] - want[k]).abs() <= 2)
}

#[test]
fn modulate_multiplies_the_object_colour() {
    let t = texels(&textured_quad(TextureMode::Modulate));
    for (got, want) in t.into_iter().zip([[128, 0, 0], [0, 128, 0], [0, 0, 128], [128, 128, 128]]) {
        assert!(close(got, want), "{got:?} vs {want:?}; all {t:?}");
    }
}

#[test]
fn replace_shows_the_texture_and_puts_t_upwards() {
    let t = texels(&textured_quad(TextureMode::Replace));
    // Image row 0 (the top) is at t = 1, the top of the quad, as in Java3D.
    for (got, want) in t.into_iter().zip([[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]) {
        assert!(close(got, want), "{got:?} vs {want:?}; all {t:?}");
    }
}

#[test]
fn decal_blends_by_the_texture_alpha() {
    let t = texels(&textured_quad(TextureMode::Decal));
    // Opaque texels replace; the transparent green shows the grey; the half-transparent white is halfway.
    for (got, want) in t.into_iter().zip([[255, 0, 0], [128, 128, 128], [0, 0, 255], [191, 191, 191]]) {
        assert!(close(got, want), "{got:?} vs {want:?}; all {t:?}");
    }
}

#[test]
fn blend_mixes_towards_the_blend_colour() {
    let t = texels(&textured_quad(TextureMode::Blend));
    // c·(1 − t) + blend·t with c = 0.5 grey and blend = blue.
    for (got, want) in t.into_iter().zip([[0, 128, 128], [128, 0, 128], [128, 128, 255], [0, 0, 255]]) {
        assert!(close(got, want), "{got:?} vs {want:?}; all {t:?}");
    }
}

#[test]
fn a_background_image_fills_the_viewport() {
    let (mut u, root) = world();
    let mut img = image::RgbaImage::from_pixel(2, 2, image::Rgba([0, 200, 0, 255]));
    img.put_pixel(0, 0, image::Rgba([200, 0, 0, 255]));
    let mut tex = Texture2D::from_image(img).unwrap();
    tex.mag_filter = Filter::Nearest;
    let bg = Background {
        image: Some(Arc::new(tex)),
        ..Background::color(Vec3::Z).with_application_bounds(BoundingSphere::new(Vec3::ZERO, 100.0).unwrap())
    };
    let bg = u.new_background(bg).unwrap();
    u.add_child(root, bg).unwrap();
    let frame = render(&mut u, root);
    assert_eq!(frame.get_pixel(2, 2).0, [200, 0, 0, 255], "the image's top-left at the frame's top-left");
    assert_eq!(frame.get_pixel(SIZE - 3, SIZE - 3).0, [0, 200, 0, 255]);
}

#[test]
fn a_background_applies_only_where_its_bounds_hold_the_viewer() {
    let (mut u, root) = world();
    let far = BoundingSphere::new(Vec3::new(100.0, 0.0, 0.0), 1.0).unwrap();
    let bg = u.new_background(Background::color(Vec3::X).with_application_bounds(far)).unwrap();
    u.add_child(root, bg).unwrap();
    assert_eq!(centre(&render(&mut u, root)), [0, 0, 0, 255]);
}

#[test]
fn a_texture_that_fails_to_decode_is_an_error_naming_it() {
    let dir = std::env::temp_dir().join(format!("viewer-texture-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.png");
    std::fs::write(&path, b"\x89PNG not really").unwrap();
    let e = Texture2D::from_file(&path).unwrap_err();
    assert!(e.to_string().contains("broken.png"), "{e}");
}

#[test]
fn by_reference_updates_upload_only_the_changed_range() {
    // A strip of 100 quads (400 vertices), by reference.
    let (mut u, root) = world();
    let mut coords = Vec::new();
    for q in 0..100 {
        let x0 = -1.0 + q as f32 * 0.02;
        let x1 = x0 + 0.02;
        coords.extend([x0, -1.0, 0.0, x1, -1.0, 0.0, x1, 1.0, 0.0, x0, 1.0, 0.0]);
    }
    let g = u.add_geometry(GeometryBuilder::new(Primitive::Quads).coordinates(coords).by_reference().build().unwrap());
    u.set_geometry_capability(g, Capability::AllowRefDataWrite).unwrap();
    let white = unlit(&mut u, Vec3::ONE);
    let s = u.new_shape(&[g], Some(white)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = Renderer::new_headless(SIZE, SIZE).unwrap();
    let before = r.render(&mut u, None).unwrap();
    assert_eq!(before.get_pixel(SIZE / 2 + 4, SIZE / 2).0, [255; 4]);
    assert!(r.stats.bytes_uploaded >= 400 * 48, "the first frame uploads everything");
    // Push quads 50..55 (vertices 200..220) behind the camera.
    u.update_geometry(g, &mut |d: &mut VertexData| {
        let c = d.coordinates_mut().unwrap();
        for v in 200..220 {
            c[3 * v + 2] = 10.0;
        }
        200..220
    })
    .unwrap();
    let after = r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 20 * 48, "20 vertices of 48 bytes");
    assert_eq!(after.get_pixel(SIZE / 2 + 1, SIZE / 2).0, [0, 0, 0, 255], "the moved quads are gone");
    assert_eq!(after.get_pixel(SIZE / 2 - 8, SIZE / 2).0, [255; 4], "the others stay");
    // Nothing changed: nothing uploaded.
    r.render(&mut u, None).unwrap();
    assert_eq!(r.stats.bytes_uploaded, 0);
}
