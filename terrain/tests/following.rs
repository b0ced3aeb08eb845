//! Mesh, terrain following and the grid ray cast share one split: exact at vertices, continuous across edges, and
//! in agreement with the scene graph's picking of the same mesh.

use glam::Vec3;
use scenegraph::pick::{PickShape, PickTool};
use scenegraph::*;
use terrain::grid::{ColorRamp, cell_triangles, height_at, raycast, surface_at};
use terrain::mesh::{terrain_geometry, terrain_shape};
use terrain::{FractalParams, HeightMap, generate};

fn map() -> HeightMap {
    generate(&FractalParams { amplitude: 8.0, roughness: 0.55, cell_size: 2.0, ..FractalParams::new(5, 77) }).unwrap()
}

#[test]
fn following_is_exact_at_vertices_and_continuous_across_edges() {
    let m = map();
    let c = m.cell_size();
    for y in 0..m.height() {
        for x in 0..m.width() {
            assert_eq!(height_at(&m, x as f32 * c, y as f32 * c), Some(m.at(x, y)));
        }
    }
    // Approach every kind of edge from both sides.
    let eps = 1e-3;
    for y in 0..m.height() - 1 {
        for x in 0..m.width() - 1 {
            let (px, pz) = (x as f32 * c, y as f32 * c);
            let across = [
                ((px + 0.37 * c, pz + 0.37 * c + eps), (px + 0.37 * c, pz + 0.37 * c - eps)), // the diagonal
                ((px + c - eps, pz + 0.5 * c), (px + c + eps, pz + 0.5 * c)),                 // a vertical edge
                ((px + 0.5 * c, pz + c - eps), (px + 0.5 * c, pz + c + eps)),                 // a horizontal edge
            ];
            for ((ax, az), (bx, bz)) in across {
                if let (Some(a), Some(b)) = (height_at(&m, ax, az), height_at(&m, bx, bz)) {
                    assert!((a - b).abs() < 0.05, "jump across an edge at ({x}, {y}): {a} vs {b}");
                }
            }
        }
    }
    assert!(height_at(&m, -0.1, 0.0).is_none());
    assert!(height_at(&m, 0.0, (m.height() - 1) as f32 * c + 0.01).is_none());
}

#[test]
fn slopes_of_a_plane() {
    // h = 0.5·x − 0.25·z on a grid of cell size 2.
    let (w, h) = (4, 3);
    let data: Vec<f32> = (0..w * h).map(|i| 0.5 * ((i % w) as f32 * 2.0) - 0.25 * ((i / w) as f32 * 2.0)).collect();
    let m = HeightMap::new(w, h, data, 2.0).unwrap();
    for (px, pz) in [(0.3, 0.2), (2.9, 3.7), (5.5, 0.1)] {
        let s = surface_at(&m, px, pz).unwrap();
        assert!((s.height - (0.5 * px - 0.25 * pz)).abs() < 1e-5);
        assert!((s.slope_x - 0.5f32.atan()).abs() < 1e-6 && (s.slope_z + 0.25f32.atan()).abs() < 1e-6);
        assert!((s.normal - Vec3::new(-0.5, 1.0, 0.25).normalize()).length() < 1e-6);
    }
}

#[test]
fn the_mesh_uses_the_split() {
    let m = map();
    let g = terrain_geometry(&m, &ColorRamp::default()).unwrap();
    let mut expect = Vec::new();
    for y in 0..m.height() - 1 {
        for x in 0..m.width() - 1 {
            expect.extend(cell_triangles(x, y, m.width()));
        }
    }
    assert_eq!(g.triangles(), expect);
    for [a, b, c] in g.triangles() {
        let d = g.data();
        let (pa, pb, pc) = (d.coordinate(a as usize), d.coordinate(b as usize), d.coordinate(c as usize));
        assert!((pb - pa).cross(pc - pa).y > 0.0, "faces up");
    }
    assert!(terrain_geometry(&HeightMap::flat(1, 5, 0.0).unwrap(), &ColorRamp::default()).is_err());
}

#[test]
fn grid_ray_cast_agrees_with_picking() {
    let m = map();
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let (shape, _) = terrain_shape(&mut u, &m, &ColorRamp::default(), None).unwrap();
    u.add_child(root, shape).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(Vec3::ZERO, -Vec3::Y).unwrap());
    let size = (m.width() - 1) as f32 * m.cell_size();
    let mut state = 12345u64;
    let mut rnd = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut hits = 0;
    for k in 0..600 {
        let origin = Vec3::new(rnd() * size, 30.0, rnd() * size);
        // Vertical rays, rays along grid lines, and slanted ones.
        let dir = match k % 3 {
            0 => -Vec3::Y,
            1 => Vec3::new(1.0, -0.3, 0.0).normalize(),
            _ => Vec3::new(rnd() - 0.5, -0.6, rnd() - 0.5).normalize(),
        };
        let origin = if k % 3 == 0 && k % 2 == 0 {
            Vec3::new((origin.x / 2.0).round() * 2.0, 30.0, (origin.z / 2.0).round() * 2.0)
        } else {
            origin
        };
        let shape = PickShape::ray(origin, dir).unwrap();
        let PickShape::Ray { direction: dir, .. } = shape else { unreachable!() };
        tool.set_shape(shape);
        let picked = tool.pick_closest(&u).unwrap().map(|p| p.closest_distance.unwrap());
        let cast = raycast(&m, origin, dir.as_vec3()).map(|(t, _)| t);
        assert_eq!(picked.is_some(), cast.is_some(), "ray {k}: pick {picked:?} vs cast {cast:?}");
        if let (Some(a), Some(b)) = (picked, cast) {
            // The pick refines its distance in f64 on the same triangle; the terrain's cast is f32.
            assert!((a - b as f64).abs() <= 1e-6 * a.max(1.0), "ray {k}: {a} vs {b}");
            hits += 1;
        }
    }
    assert!(hits > 300);
}

#[test]
fn a_morph_between_two_terrains() {
    use scenegraph::interpolate::{Alpha, MorphInterpolator};
    let a = generate(&FractalParams::new(4, 1)).unwrap();
    let b = generate(&FractalParams::new(4, 2)).unwrap();
    let mut u = VirtualUniverse::new();
    let morph = terrain::mesh::terrain_morph(&mut u, &a, &b, &ColorRamp::default(), None).unwrap();
    let interp =
        MorphInterpolator::new(&u, Alpha::builder().loop_count(1).increasing(1000, 0).build().unwrap(), morph).unwrap();
    assert_eq!(interp.weights_at(0.5), vec![0.5, 0.5]);
    u.set_morph_weights(morph, &[0.5, 0.5]).unwrap();
    let g = u.blended_geometry(morph).unwrap();
    for (i, (ha, hb)) in a.data().iter().zip(b.data()).enumerate() {
        assert!((g.data().coordinate(i).y - 0.5 * (ha + hb)).abs() < 1e-5);
    }
    let small = generate(&FractalParams::new(3, 1)).unwrap();
    assert!(terrain::mesh::terrain_morph(&mut u, &a, &small, &ColorRamp::default(), None).is_err());
}

#[test]
fn nodata_vertices_are_outside_the_mesh_the_surface_and_the_ray_cast() {
    // A 6 × 5 ramp with a nodata hole at (2, 2) and a nodata cell on the border at (5, 0).
    let (w, h) = (6, 5);
    let data: Vec<f32> = (0..w * h).map(|k| 0.5 * (k % w) as f32 + 0.2 * (k / w) as f32).collect();
    let mut mask = vec![false; w * h];
    mask[2 * w + 2] = true;
    mask[5] = true;
    let mut m = HeightMap::new(w, h, data, 1.0).unwrap().with_nodata(mask.clone()).unwrap();
    // The stored height under a nodata cell does not matter: make it a wall.
    m.set(2, 2, 1660.0).unwrap();
    let g = terrain::mesh::terrain_geometry(&m, &terrain::grid::ColorRamp::default()).unwrap();
    let tris = g.triangles();
    assert!(tris.iter().all(|t| t.iter().all(|&i| !mask[i as usize])), "no triangle touches a nodata vertex");
    assert_eq!(tris.len(), 2 * (w - 1) * (h - 1) - 6 - 1, "the six triangles around the hole and one at the corner");
    let top = (0..g.vertex_count()).map(|i| g.data().coordinate(i).y).fold(f32::MIN, f32::max);
    assert!(top < 10.0, "the nodata wall is not in the mesh's coordinates: {top}");
    // Following and ray casting: None over the hole, heights beside it.
    assert!(terrain::grid::surface_at(&m, 2.0, 2.0).is_none());
    assert!(terrain::grid::surface_at(&m, 1.6, 2.2).is_none(), "a triangle with the hole as a corner");
    assert!(terrain::grid::surface_at(&m, 0.5, 0.5).is_some());
    let hit = terrain::grid::raycast(&m, glam::Vec3::new(2.0, 100.0, 2.0), -glam::Vec3::Y);
    assert!(hit.is_none(), "the hole has no surface: {hit:?}");
    let hit = terrain::grid::raycast(&m, glam::Vec3::new(0.5, 100.0, 0.5), -glam::Vec3::Y).unwrap();
    assert!((hit.1.y - terrain::grid::height_at(&m, 0.5, 0.5).unwrap()).abs() < 1e-5);
    // A map with no data triangle cannot be meshed.
    let sparse = HeightMap::flat(2, 2, 0.0).unwrap().with_nodata(vec![true, false, false, false]).unwrap();
    assert!(terrain::mesh::terrain_geometry(&sparse, &terrain::grid::ColorRamp::default()).is_err());
}
