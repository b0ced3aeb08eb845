//! The level-of-detail chunk tree: selections tile the map exactly, errors are exact and grow up the tree, chunk
//! meshes carry the full grid's normals, and the scene keeps to the view's choice within its cache budget.

use glam::Vec3;
use scenegraph::*;
use terrain::grid::ColorRamp;
use terrain::lod::{ChunkTree, LodParams, TerrainLod, VertexColors};
use terrain::{FractalParams, HeightMap, generate};

/// Marks the cells the selected nodes cover; every cell must be covered exactly once.
fn assert_tiles(tree: &ChunkTree, map: &HeightMap, selected: &[u32]) {
    let (w, h) = (map.width() - 1, map.height() - 1);
    let mut seen = vec![0u8; w * h];
    for &id in selected {
        let n = &tree.nodes()[id as usize];
        for y in n.y0..(n.y0 + n.cells).min(h) {
            for x in n.x0..(n.x0 + n.cells).min(w) {
                seen[y * w + x] += 1;
            }
        }
    }
    assert!(seen.iter().all(|&s| s == 1), "every cell once: {} cells not", seen.iter().filter(|&&s| s != 1).count());
}

#[test]
fn every_selection_tiles_the_map_once() {
    for (w, h) in [(129, 129), (50, 40), (33, 97)] {
        let full = generate(&FractalParams::new(7, 3)).unwrap();
        let data: Vec<f32> = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| full.at(x, y)).collect();
        let map = HeightMap::new(w, h, data, 1.0).unwrap();
        let tree = ChunkTree::new(&map, 8).unwrap();
        let mut sel = Vec::new();
        for eye in [Vec3::new(10.0, 30.0, 10.0), Vec3::new(-500.0, 900.0, 40.0), Vec3::new(25.0, 5.0, 20.0)] {
            for px in [0.25, 1.0, 8.0] {
                tree.select(eye, 800.0, px, &mut sel);
                assert_tiles(&tree, &map, &sel);
            }
        }
        tree.select(Vec3::ZERO, 1e9, 1e-9, &mut sel);
        assert!(sel.iter().all(|&id| tree.nodes()[id as usize].step == 1), "no budget: every leaf");
        tree.select(Vec3::splat(1e9), 1.0, 1e9, &mut sel);
        assert_eq!(sel, vec![0], "a huge budget: the root alone");
    }
}

#[test]
fn errors_are_exact_and_grow_up_the_tree() {
    // A 9 × 9 plane with one spike between the root's samples (every 4 cells with chunks of 2).
    let mut data = vec![0.0f32; 81];
    data[9 + 1] = 5.0;
    let map = HeightMap::new(9, 9, data, 1.0).unwrap();
    let tree = ChunkTree::new(&map, 2).unwrap();
    let root = &tree.nodes()[0];
    assert_eq!((root.cells, root.step), (8, 4));
    assert_eq!(root.error, 5.0, "the spike is missing from the root's samples");
    assert_eq!((root.min, root.max), (0.0, 5.0));
    for n in tree.nodes() {
        for &c in &n.children {
            assert!(tree.nodes()[c as usize].error <= n.error);
        }
        if n.step == 1 {
            assert_eq!(n.error, 0.0, "a leaf samples every cell");
        }
    }
    // A tilted plane is exact at every level.
    let plane: Vec<f32> = (0..33 * 33).map(|i| 0.3 * (i % 33) as f32 + 0.7 * (i / 33) as f32).collect();
    let tree = ChunkTree::new(&HeightMap::new(33, 33, plane, 1.0).unwrap(), 4).unwrap();
    assert!(tree.nodes().iter().all(|n| n.error < 1e-4), "planes need no detail");
    assert!(ChunkTree::new(&map, 3).is_err() && ChunkTree::new(&map, 1).is_err());
}

#[test]
fn chunk_meshes_carry_the_full_grids_positions_and_normals() {
    let map = generate(&FractalParams::new(6, 9)).unwrap();
    let full = terrain::mesh::terrain_geometry(&map, &ColorRamp::default()).unwrap();
    let (lo, hi) = map.min_max();
    let tree = ChunkTree::new(&map, 8).unwrap();
    let w = map.width();
    for (id, n) in tree.nodes().iter().enumerate() {
        let g = tree.geometry(&map, id as u32, &ColorRamp::default(), lo, hi, 0.0).unwrap();
        let d = g.data();
        let cols = n.cells / n.step + 1;
        for k in 0..g.vertex_count() {
            let (x, y) = (n.x0 + (k % cols) * n.step, n.y0 + (k / cols) * n.step);
            let full_k = y * w + x;
            assert_eq!(d.coordinate(k), full.data().coordinate(full_k), "node {id} vertex {k}");
            let (a, b) = (d.normal(k).unwrap(), full.data().normal(full_k).unwrap());
            assert!(a.distance(b) < 1e-5, "node {id} vertex {k}: {a} vs {b}");
        }
    }
    // With skirts, inner edges get hanging strips; the map's own border none.
    let leaf = tree.nodes().iter().position(|n| n.step == 1 && n.x0 > 0 && n.y0 > 0).unwrap() as u32;
    let plain = tree.geometry(&map, leaf, &ColorRamp::default(), lo, hi, 0.0).unwrap();
    let skirted = tree.geometry(&map, leaf, &ColorRamp::default(), lo, hi, tree.skirt(leaf)).unwrap();
    assert!(skirted.vertex_count() > plain.vertex_count());
    assert!(skirted.bounds().lower.y < plain.bounds().lower.y);
}

/// Every triangle of a chunk faces out of the terrain: its surface up, its skirts out of the chunk (with back faces
/// culled, the skirt that shows through a crack is the far chunk's, which faces the eye).
#[test]
fn chunk_surfaces_face_up_and_skirts_face_out_of_their_chunk() {
    let map = generate(&FractalParams::new(6, 9)).unwrap();
    let (lo, hi) = map.min_max();
    let tree = ChunkTree::new(&map, 8).unwrap();
    let (mut skirts, mut tops) = (0, 0);
    for (id, n) in tree.nodes().iter().enumerate() {
        let g = tree.geometry(&map, id as u32, &ColorRamp::default(), lo, hi, tree.skirt(id as u32)).unwrap();
        let d = g.data();
        let centre = Vec3::new(n.x0 as f32 + 0.5 * n.cells as f32, 0.0, n.y0 as f32 + 0.5 * n.cells as f32);
        for t in g.triangles() {
            let [a, b, c] = t.map(|k| d.coordinate(k as usize));
            let normal = (b - a).cross(c - a);
            if normal.y.abs() > 1e-6 * normal.length() {
                assert!(normal.y > 0.0, "node {id}: a surface triangle faces down");
                tops += 1;
            } else {
                let out = (a + b + c) / 3.0 - centre;
                assert!(normal.x * out.x + normal.z * out.z > 0.0, "node {id}: a skirt faces into its chunk");
                skirts += 1;
            }
        }
    }
    assert!(skirts > 0 && tops > 0);
}

#[test]
fn nodata_cells_stay_outside_every_chunk() {
    let map = generate(&FractalParams::new(5, 2)).unwrap();
    let w = map.width();
    let mut mask = vec![false; w * w];
    for y in 5..12 {
        for x in 7..20 {
            mask[y * w + x] = true;
        }
    }
    let map = map.with_nodata(mask.clone()).unwrap();
    let (lo, hi) = map.min_max();
    let tree = ChunkTree::new(&map, 4).unwrap();
    let mut sel = Vec::new();
    tree.select(Vec3::new(16.0, 40.0, 16.0), 600.0, 1.0, &mut sel);
    for &id in &sel {
        let n = &tree.nodes()[id as usize];
        let Ok(g) = tree.geometry(&map, id, &ColorRamp::default(), lo, hi, 0.0) else { continue };
        let cols = n.cells.min(w - 1 - n.x0) / n.step + 1;
        for t in g.indices().unwrap().chunks(3) {
            for &k in t {
                let (x, y) = (n.x0 + (k as usize % cols) * n.step, n.y0 + (k as usize / cols) * n.step);
                assert!(!mask[y * w + x], "a triangle touches nodata at ({x}, {y})");
            }
        }
    }
}

/// A live universe with a view on a writable eye TransformGroup, and `map`'s level-of-detail terrain attached:
/// the universe, the eye, the terrain, its Group and the view's pixels per radian at the terrain's 1280 pixels.
fn lod_scene(
    map: HeightMap,
    tree: ChunkTree,
    params: LodParams,
    reach: f32,
) -> (VirtualUniverse, NodeId, std::rc::Rc<std::cell::RefCell<TerrainLod>>, NodeId, f32) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let eye = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(eye, Capability::AllowTransformWrite).unwrap();
    let vp = u.new_view_platform(ViewPlatform { activation_radius: reach }).unwrap();
    u.add_child(eye, vp).unwrap();
    u.add_child(root, eye).unwrap();
    let view = View { view_platform: Some(vp), back_clip_distance: reach, ..View::default() };
    let ppr = 1280.0 / (2.0 * (view.field_of_view * 0.5).tan());
    u.add_view(view).unwrap();
    let app = u.add_appearance(Appearance::new());
    u.set_appearance_capability(app, Capability::AllowPolygonAttributesWrite).unwrap();
    let everywhere: Bounds = BoundingSphere::new(Vec3::ZERO, reach).unwrap().into();
    let colors = VertexColors::Ramp(ColorRamp::default());
    let (lod, group, _) = TerrainLod::attach(&mut u, map, tree, colors, app, params, everywhere).unwrap();
    u.add_child(root, group).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, eye, lod, group, ppr)
}

/// In a universe: the Behavior attaches the view's chunks every frame, fewer from farther away, and deletes chunks
/// past the cache budget with their geometry.
#[test]
fn the_scene_follows_the_view_within_its_budget() {
    let map = generate(&FractalParams::new(8, 4)).unwrap(); // 257²
    let tree = ChunkTree::new(&map, 16).unwrap();
    let params = LodParams { cache: 4, ..LodParams::default() };
    let (mut u, eye, lod, group, _) = lod_scene(map, tree, params, 1e5);
    let place = |u: &mut VirtualUniverse, p: Vec3| {
        let t = glam::camera::rh::view::look_at_mat4(p, Vec3::new(128.0, 0.0, 128.0), Vec3::Y).inverse();
        u.set_transform(eye, Transform3D::from_mat4(t).unwrap()).unwrap();
    };
    place(&mut u, Vec3::new(128.0, 60.0, 300.0));
    u.tick(0, &[]).unwrap();
    let near = lod.borrow().stats();
    assert!(near.chunks > 1 && near.triangles > 0);
    assert_eq!(u.children(group).unwrap().len(), near.chunks + 1, "the chunks and the behavior");
    place(&mut u, Vec3::new(128.0, 3000.0, 4000.0));
    u.tick(20, &[]).unwrap();
    let far = lod.borrow().stats();
    assert!(far.triangles < near.triangles / 2, "far away, coarser: {far:?} vs {near:?}");
    for k in 0..12 {
        place(&mut u, Vec3::new(20.0 * k as f32, 40.0, 20.0 * k as f32));
        u.tick(40 + k * 20, &[]).unwrap();
        let s = lod.borrow().stats();
        let live = s.built - s.evicted;
        assert!(live <= s.chunks + 4, "{live} chunks kept for {} drawn and a cache of 4", s.chunks);
    }
    assert!(lod.borrow().stats().evicted > 0);
    let kept: Vec<_> = lod.borrow().selected().to_vec();
    assert!(!kept.is_empty());
    lod.borrow_mut().remove(&mut u).unwrap();
    assert_eq!(u.children(group).unwrap().len(), 1, "only the behavior is left");
}

#[test]
fn chunks_take_per_vertex_colours_of_the_right_length_only() {
    let map = generate(&FractalParams::new(5, 6)).unwrap();
    let n = map.width() * map.height();
    let tree = ChunkTree::new(&map, 8).unwrap();
    let mut u = VirtualUniverse::new();
    let app = u.add_appearance(Appearance::new());
    let b: Bounds = BoundingSphere::new(Vec3::ZERO, 1e4).unwrap().into();
    let short = VertexColors::PerVertex(std::sync::Arc::new(vec![0.5; 3 * n - 3]));
    let p = LodParams::default();
    assert!(TerrainLod::attach(&mut u, map.clone(), tree.clone(), short, app, p, b.clone()).is_err());
    let red: Vec<f32> = (0..n).flat_map(|_| [1.0, 0.0, 0.0]).collect();
    let colors = VertexColors::PerVertex(std::sync::Arc::new(red));
    let g = tree.geometry_with(&map, 0, &|x, y, _| Vec3::new(x as f32, y as f32, 0.0), 0.0, 0.0).unwrap();
    assert_eq!(g.data().color(1).map(|c| c.truncate()), Some(Vec3::new(tree.nodes()[0].step as f32, 0.0, 0.0)));
    assert!(TerrainLod::attach(&mut u, map, tree, colors, app, LodParams { pixel_error: 0.0, ..p }, b).is_err());
}

/// Geomorphing: a chunk chosen just past its parent's split shows the parent's surface (nothing pops), half-way
/// through its morph range it shows half of its own detail, and well inside its level its own heights; with morphing
/// off, the new chunks show their own heights at once (the pop).
#[test]
fn chunks_morph_from_their_parents_surface_to_their_own() {
    for morph in [true, false] {
        // A 9 × 9 plane with a spike at (2, 2): a sample of the step-2 chunks, not of the root's step 4.
        let mut data = vec![0.0f32; 81];
        data[2 * 9 + 2] = 5.0;
        let map = HeightMap::new(9, 9, data, 1.0).unwrap();
        let tree = ChunkTree::new(&map, 2).unwrap();
        let (mut u, eye, lod, _, ppr) = lod_scene(map, tree, LodParams { morph, ..LodParams::default() }, 1e7);
        // The drawn height at (2, 2): the highest vertex there (skirts hang below).
        let drawn = |u: &VirtualUniverse| {
            let mut top = f32::NEG_INFINITY;
            u.for_each_instance(|i| {
                if let Ok(NodeKind::Shape3D(s)) = u.node_kind(i.node) {
                    let g = u.geometry(s.geometries[0]).unwrap();
                    for k in 0..g.vertex_count() {
                        let p = g.data().coordinate(k);
                        if (p.x - 2.0).abs() < 1e-6 && (p.z - 2.0).abs() < 1e-6 {
                            top = top.max(p.y);
                        }
                    }
                }
            });
            top
        };
        // Level with the top of the root's box (heights 0..5), `d` in front of it, the view is horizontal there:
        // its error of 5 is seen as 5·ppr/d pixels, its children's (2.5) as half that: past 1 pixel the root
        // splits.
        // The morph region ends where the parent's error is 1.5 pixels.
        let steps: &[(f32, f32)] = if morph {
            &[(1.01, 0.0), (1.25, 2.5), (100.0, 5.0), (1.25, 2.5), (1.01, 0.0)]
        } else {
            &[(1.01, 5.0), (1.5, 5.0)]
        };
        let mut t = 0;
        for &(root_pixels, want) in steps {
            let d = 5.0 * ppr / root_pixels;
            u.set_transform(eye, Transform3D::from_translation(Vec3::new(4.0, 5.0, -d)).unwrap()).unwrap();
            for _ in 0..2 {
                u.tick(t, &[]).unwrap();
                t += 16;
            }
            let got = drawn(&u);
            assert!(
                (got - want).abs() < 1e-4,
                "morph {morph}, the root seen as {root_pixels} px: height {got} at the spike, not {want}"
            );
        }
        assert_eq!(lod.borrow().stats().morphed > 0, morph);
    }
}

/// A chunk's normal map holds the full grid's vertex normals, and its texture coordinates put every vertex at the
/// centre of the texel of its own grid vertex, skirts included; a leaf's map is its vertices' own.
#[test]
fn normal_maps_hold_the_full_grids_normals_where_the_texture_coordinates_point() {
    let map = generate(&FractalParams::new(6, 9)).unwrap();
    let tree = ChunkTree::new(&map, 8).unwrap();
    let c = map.cell_size();
    let white = |_: usize, _: usize, _: f32| Vec3::ONE;
    for maps in [1usize, 4] {
        for (id, n) in tree.nodes().iter().enumerate() {
            let id = id as u32;
            let img = tree.normal_map(&map, id, maps).unwrap();
            let spacing = (n.step / maps).max(1);
            assert_eq!(img.width() as usize, n.cells.min(map.width() - 1 - n.x0) / spacing + 1);
            let g = tree.geometry_mapped(&map, id, &white, 0.0, tree.skirt(id), maps).unwrap();
            for k in 0..g.vertex_count() {
                let p = g.data().coordinate(k);
                let uv = g.data().tex_coord(0, k).unwrap();
                let (i, j) = (uv.x * img.width() as f32 - 0.5, (1.0 - uv.y) * img.height() as f32 - 0.5);
                assert!((i - i.round()).abs() < 1e-3 && (j - j.round()).abs() < 1e-3, "vertex {k} between texels");
                let (x, y) = ((p.x / c).round() as usize, (p.z / c).round() as usize);
                assert_eq!(n.x0 + i.round() as usize * spacing, x);
                assert_eq!(n.y0 + j.round() as usize * spacing, y);
                let want = terrain::lod::vertex_normal(&map, x, y);
                let got = img.get_pixel(i.round() as u32, j.round() as u32).0;
                let got = Vec3::new(got[0] as f32, got[1] as f32, got[2] as f32) / 255.0 * 2.0 - Vec3::ONE;
                assert!((got - want).abs().max_element() <= 1.0 / 255.0 + 1e-6, "{got} against {want}");
            }
        }
    }
    let g = tree.geometry_with(&map, 0, &white, 0.0, 0.0).unwrap();
    assert_eq!(g.data().tex_coord(0, 0), None, "no maps, no texture coordinates");
}

/// The LOD scene gives coarse chunks their own appearance with a normal map (leaves keep the terrain's) and takes
/// it away with the chunk.
#[test]
fn coarse_chunks_carry_normal_maps_and_leave_no_appearance_behind() {
    let map = generate(&FractalParams::new(6, 2)).unwrap();
    let tree = ChunkTree::new(&map, 8).unwrap();
    let coarse = |id: u32| tree.nodes()[id as usize].step > 1;
    let (mut u, eye, lod, _, _) = lod_scene(map.clone(), tree.clone(), LodParams::default(), 1e6);
    // Beside the map, moving away until its far side coarsens while its near side does not.
    let side = 64.0 * map.cell_size();
    let mut selected = Vec::new();
    for k in 0..16 {
        let at = Vec3::new(0.5 * side, map.min_max().1, -side * 1.5f32.powi(k) / 8.0);
        u.set_transform(eye, Transform3D::from_translation(at).unwrap()).unwrap();
        u.tick(16 * k as i64, &[]).unwrap();
        selected = lod.borrow().selected().to_vec();
        if selected.iter().any(|&id| coarse(id)) && selected.iter().any(|&id| !coarse(id)) {
            break;
        }
    }
    assert!(selected.iter().any(|&id| coarse(id)) && selected.iter().any(|&id| !coarse(id)), "{selected:?}");
    let mut mapped = Vec::new();
    let mut plain = 0;
    u.for_each_instance(|i| {
        if let Ok(NodeKind::Shape3D(s)) = u.node_kind(i.node) {
            let a = s.appearance.unwrap();
            match u.appearance(a).unwrap().normal_map {
                Some(_) => mapped.push(a),
                None => plain += 1,
            }
        }
    });
    assert_eq!(mapped.len(), selected.iter().filter(|&&id| coarse(id)).count());
    assert_eq!(plain, selected.len() - mapped.len());
    // The terrain's appearance changes (a panel switching to wireframe): the chunks' own follow, maps kept.
    let mut base = None;
    u.for_each_instance(|i| {
        if let Ok(NodeKind::Shape3D(s)) = u.node_kind(i.node)
            && u.appearance(s.appearance.unwrap()).unwrap().normal_map.is_none()
        {
            base = s.appearance;
        }
    });
    let line = PolygonAttributes { mode: PolygonMode::Line, ..Default::default() };
    u.update_appearance(base.unwrap(), |a| a.polygon = Some(line)).unwrap();
    u.tick(1000, &[]).unwrap();
    for &a in &mapped {
        let a = u.appearance(a).unwrap();
        assert!(a.polygon == Some(line) && a.normal_map.is_some(), "{:?}", a.polygon);
    }
    lod.borrow_mut().remove(&mut u).unwrap();
    assert!(mapped.iter().all(|&a| u.appearance(a).is_err()), "the chunks' appearances went with them");
    let (mut u, _, lod, _, _) = lod_scene(map, tree, LodParams { normal_maps: 0, ..LodParams::default() }, 1e6);
    u.tick(0, &[]).unwrap();
    assert!(!lod.borrow().selected().is_empty());
    u.for_each_instance(|i| {
        if let Ok(NodeKind::Shape3D(s)) = u.node_kind(i.node) {
            assert!(u.appearance(s.appearance.unwrap()).unwrap().normal_map.is_none(), "maps off");
        }
    });
}

/// Normal maps past 4096 texels a side (chunk × texels a sample), or of an overflowing size, are refused with a
/// typed error before anything is allocated.
#[test]
fn oversized_normal_maps_are_refused() {
    let map = generate(&FractalParams::new(5, 1)).unwrap();
    let tree = ChunkTree::new(&map, 8).unwrap();
    let white = |_: usize, _: usize, _: f32| Vec3::ONE;
    for maps in [513, usize::MAX / 4, usize::MAX] {
        assert!(tree.normal_map(&map, 0, maps).is_err(), "{maps}");
        assert!(tree.geometry_mapped(&map, 0, &white, 0.0, 0.0, maps).is_err(), "{maps}");
        let mut u = VirtualUniverse::new();
        let app = u.add_appearance(Appearance::new());
        let b: Bounds = BoundingSphere::new(Vec3::ZERO, 1e4).unwrap().into();
        let p = LodParams { normal_maps: maps, ..LodParams::default() };
        let colors = VertexColors::Ramp(ColorRamp::default());
        assert!(TerrainLod::attach(&mut u, map.clone(), tree.clone(), colors, app, p, b).is_err(), "{maps}");
    }
    assert!(tree.normal_map(&map, 0, 512).is_ok(), "8 × 512 = 4096 texels a side is the limit");
}
