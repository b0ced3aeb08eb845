//! OBJ import (Java3D's ObjectFile): groups as shapes, `.mtl` materials with ObjectFile's numbers, textures,
//! generated normals with the crease angle, RESIZE, and hostile files as typed errors.
#![cfg(feature = "obj")]

use glam::Vec3;
use scenegraph::obj::{ObjError, ObjOptions, import_obj_file, import_obj_str};
use scenegraph::*;

const CUBE: &str = "\
mtllib cube.mtl
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
g bottom_and_top
usemtl shiny
f 1/1 2/2 6/3 5/4
f 4/1 8/2 7/3 3/4
g sides
usemtl glass
f 1/1 5/2 8/3 4/4
f 2/1 3/2 7/3 6/4
f 1/1 4/2 3/3 2/4
f 5/1 6/2 7/3 8/4
";

const MTL: &str = "\
newmtl shiny
Ka 0.1 0.2 0.3
Kd 0.8 0.4 0.2
Ks 0.9 0.9 0.9
Ns 500
illum 2
map_Kd checker.png
newmtl glass
Kd 0.2 0.5 0.9
Ks 1 1 1
Ns 0.2
d 0.25
illum 1
";

fn shape_parts(u: &VirtualUniverse, shape: NodeId) -> (GeometryArray, Appearance) {
    let NodeKind::Shape3D(s) = u.node_kind(shape).unwrap() else { panic!("not a shape") };
    (u.geometry(s.geometries[0]).unwrap().clone(), u.appearance(s.appearance.unwrap()).unwrap().clone())
}

fn corners(g: &GeometryArray) -> Vec<(Vec3, Vec3)> {
    let d = g.data();
    g.indices().unwrap().iter().map(|&i| (d.coordinate(i as usize), d.normal(i as usize).unwrap())).collect()
}

fn cube_dir() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("obj-import-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cube.obj"), CUBE).unwrap();
    std::fs::write(dir.join("cube.mtl"), MTL).unwrap();
    let img = image::RgbaImage::from_fn(4, 2, |x, y| image::Rgba([(x * 60) as u8, (y * 100) as u8, 7, 255]));
    img.save(dir.join("checker.png")).unwrap();
    dir
}

#[test]
fn groups_materials_and_textures_as_object_file_makes_them() {
    let dir = cube_dir();
    let mut u = VirtualUniverse::new();
    let m = import_obj_file(&mut u, dir.join("cube.obj"), &ObjOptions::default()).unwrap();
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    assert_eq!(u.children(m.root).unwrap().len(), 2);
    let (g, a) = shape_parts(&u, m.shapes_by_name["bottom_and_top"]);
    assert_eq!(g.indices().unwrap().len(), 2 * 6, "two quads, triangulated");
    assert!(g.format().tex_coord_sets == 1, "texture coordinates kept");
    let mat = a.material.unwrap();
    assert_eq!((mat.ambient, mat.diffuse), (Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.8, 0.4, 0.2)));
    assert_eq!(mat.specular, Vec3::splat(0.9));
    assert_eq!(mat.shininess, 128.0, "Ns clamped to Java3D's range");
    let tex = a.texture.expect("map_Kd loaded");
    assert_eq!((tex.image().width(), tex.image().height()), (4, 2));
    assert!(a.transparency.is_none());

    let (g, a) = shape_parts(&u, m.shapes_by_name["sides"]);
    assert_eq!(g.indices().unwrap().len(), 4 * 6);
    let mat = a.material.unwrap();
    assert_eq!(mat.specular, Vec3::ZERO, "illum 1: no specular");
    assert_eq!(mat.shininess, 1.0, "Ns clamped up to 1");
    assert!(mat.lighting_enable);
    let t = a.transparency.unwrap();
    assert!((t.transparency - 0.75).abs() < 1e-6, "d is the opacity: {}", t.transparency);
    assert!(a.texture.is_none());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn normals_are_generated_with_the_crease_angle() {
    let mut u = VirtualUniverse::new();
    // The cube without materials: at 44° its faces (90° apart) keep flat normals.
    let flat = import_obj_str(&mut u, CUBE, None, &ObjOptions::default()).unwrap();
    assert!(flat.warnings.iter().any(|w| w.contains("cube.mtl")), "the missing library is a warning");
    for shape in flat.shapes_by_name.values() {
        let (g, _) = shape_parts(&u, *shape);
        for tri in corners(&g).chunks(3) {
            let facet = (tri[1].0 - tri[0].0).cross(tri[2].0 - tri[0].0).normalize();
            for (_, n) in tri {
                assert!(n.abs_diff_eq(facet, 1e-6), "{n} vs {facet}");
                assert!(n.dot(facet) > 0.0);
            }
        }
    }
    // At 180° every corner is smoothed over the faces around it: no component is zero.
    let one_group: String =
        CUBE.lines().filter(|l| !l.starts_with('g') && !l.starts_with("usemtl")).map(|l| format!("{l}\n")).collect();
    let smooth = import_obj_str(
        &mut u,
        &one_group,
        None,
        &ObjOptions { crease_angle: std::f32::consts::PI, ..Default::default() },
    )
    .unwrap();
    let (g, _) = shape_parts(&u, *smooth.shapes_by_name.values().next().unwrap());
    for (p, n) in corners(&g) {
        assert!((n.length() - 1.0).abs() < 1e-5);
        assert!(n.x * p.x > 0.0 && n.y * p.y > 0.0 && n.z * p.z > 0.0, "{n} points out of the corner {p}");
    }
    // Normals in the file are kept as they are.
    let given = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 1 0 0\nf 1//1 2//2 3//3\n";
    let m = import_obj_str(&mut u, given, None, &ObjOptions::default()).unwrap();
    let (g, _) = shape_parts(&u, m.shapes_by_name["default"]);
    let ns: Vec<Vec3> = corners(&g).into_iter().map(|c| c.1).collect();
    assert_eq!(ns, vec![Vec3::Z, Vec3::Z, Vec3::X]);
}

#[test]
fn resize_centres_and_scales_into_the_unit_cube() {
    let mut u = VirtualUniverse::new();
    let obj = "v 10 20 30\nv 14 20 30\nv 14 22 31\nf 1 2 3\n";
    let m = import_obj_str(&mut u, obj, None, &ObjOptions { resize: true, ..Default::default() }).unwrap();
    let (g, _) = shape_parts(&u, m.shapes_by_name["default"]);
    let ps: Vec<Vec3> = corners(&g).into_iter().map(|c| c.0).collect();
    assert_eq!(ps, vec![Vec3::new(-1.0, -0.5, -0.25), Vec3::new(1.0, -0.5, -0.25), Vec3::new(1.0, 0.5, 0.25)]);
    // A pentagon is triangulated into three triangles.
    let penta = "v 0 0 0\nv 2 0 0\nv 3 1 0\nv 1 2 0\nv -1 1 0\nf 1 2 3 4 5\n";
    let m = import_obj_str(&mut u, penta, None, &ObjOptions::default()).unwrap();
    let (g, _) = shape_parts(&u, m.shapes_by_name["default"]);
    assert_eq!(g.indices().unwrap().len(), 9);
}

#[test]
fn hostile_files_are_typed_errors() {
    let mut u = VirtualUniverse::new();
    let o = ObjOptions::default();
    let cases: &[(&str, &str)] = &[
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "index past the end"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n", "an index that overflows"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -7\n", "a relative index before the first vertex"),
        ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "a NaN coordinate"),
        ("v 1e39 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "an infinite coordinate"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn inf 0 0\nf 1//1 2//1 3//1\n", "an infinite normal"),
        ("v 0 0\nf 1 1 1\n", "a vertex with two coordinates"),
        ("f 1 2 3\n", "a face without vertices"),
    ];
    for (text, what) in cases {
        let got = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| import_obj_str(&mut u, text, None, &o)));
        match got {
            Ok(Err(e)) => assert!(!e.to_string().is_empty(), "{what}"),
            Ok(Ok(m)) => panic!("{what}: accepted ({:?})", m.shapes_by_name.keys().collect::<Vec<_>>()),
            Err(_) => panic!("{what}: panicked"),
        }
    }
    // A texture index past the end: the group comes without texture coordinates.
    let m = import_obj_str(&mut u, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2/5 3/5\n", None, &o).unwrap();
    let (g, _) = shape_parts(&u, m.shapes_by_name["default"]);
    assert_eq!(g.format().tex_coord_sets, 0);
    // Text that is not OBJ at all, and an empty file: nothing to draw, said in the warnings or no shapes.
    for text in ["", "hello world\n\u{0}\u{1}binary", "# only a comment\n"] {
        let m = import_obj_str(&mut u, text, None, &o).unwrap();
        assert!(m.shapes_by_name.is_empty());
    }
    for bad in [f32::NAN, -0.1, 4.0] {
        let e = import_obj_str(&mut u, "", None, &ObjOptions { crease_angle: bad, ..o }).unwrap_err();
        assert!(matches!(e, ObjError::InvalidOption { .. }), "{e}");
    }
    let e = import_obj_file(&mut u, "/nonexistent/x.obj", &o).unwrap_err();
    assert!(matches!(e, ObjError::Io { .. }), "{e}");
    // A missing texture is a warning; the material is kept.
    let dir = std::env::temp_dir().join(format!("obj-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("m.mtl"), "newmtl a\nKd 1 0 0\nmap_Kd missing.png\n").unwrap();
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
    let m = import_obj_str(&mut u, obj, Some(&dir), &o).unwrap();
    assert!(m.warnings.iter().any(|w| w.contains("missing.png")), "{:?}", m.warnings);
    let (_, a) = shape_parts(&u, m.shapes_by_name["default"]);
    assert_eq!(a.material.unwrap().diffuse, Vec3::X);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mutated_files_never_panic() {
    let mut u = VirtualUniverse::new();
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let alphabet = b"0123456789-+.eE /\nfvtnglusemtl#\t\x00";
    for _ in 0..3000 {
        let mut bytes = CUBE.as_bytes().to_vec();
        for _ in 0..1 + next() % 6 {
            let at = (next() % bytes.len() as u64) as usize;
            match next() % 3 {
                0 => bytes[at] = alphabet[(next() % alphabet.len() as u64) as usize],
                1 => {
                    bytes.remove(at);
                }
                _ => bytes.insert(at, alphabet[(next() % alphabet.len() as u64) as usize]),
            }
        }
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let got = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            import_obj_str(&mut u, &text, None, &ObjOptions::default())
        }));
        assert!(got.is_ok(), "panicked on:\n{text}");
    }
}
