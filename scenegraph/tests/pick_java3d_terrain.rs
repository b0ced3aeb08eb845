//! Java3D's 18 terrain picking variants (issue "Exact picks everywhere"), rebuilt from their description: a 5×5 vertex
//! field as TriangleArray, TriangleStripArrays, IndexedTriangleArray, 16 tiles and one strip mesh; rays from y = 100
//! and 10000; cells of 10 at (1000, 2000); non-dyadic 0.1 × 0.3 cells and heights; TransformGroups with translations
//! of ~1e3 and ~1e5, scales 7.3 and 3.3 and a rotation; coordinates ~1e5 stored in the geometry. Vertical rays go
//! through every vertex, edge point (0.25, 0.5) and diagonal point (0.25, 0.5, 0.75) placed exactly as the graph
//! places the mesh (the f64 local-to-world transform of the f32 vertices): no miss, no double hit, distances within
//! 1e-9 relative.

use glam::{DMat4, DVec3};
use scenegraph::pick::*;
use scenegraph::*;

const N: usize = 5;

#[derive(Clone, Copy, Debug)]
enum Kind {
    /// One TriangleArray, two triangles per cell.
    Triangles,
    /// One Shape3D with a TriangleStripArray per row (four geometries).
    RowStrips,
    /// One IndexedTriangleArray over the 25 shared vertices.
    Indexed,
    /// 16 Shape3Ds, one per cell.
    Tiles,
    /// One TriangleStripArray holding every row's strip.
    StripMesh,
}

#[derive(Clone, Copy, Debug)]
struct Variant {
    kind: Kind,
    /// Ray origins' height (world).
    y0: f64,
    /// Cell size (x, z) and height scale, and the field's offset stored in the geometry.
    cell: (f32, f32),
    dyadic: bool,
    offset: (f32, f32),
    scale: f64,
    rotation_y: f64,
    translation: DVec3,
}

const BASE: Variant = Variant {
    kind: Kind::Triangles,
    y0: 100.0,
    cell: (1.0, 1.0),
    dyadic: true,
    offset: (0.0, 0.0),
    scale: 1.0,
    rotation_y: 0.0,
    translation: DVec3::ZERO,
};

fn variants() -> Vec<Variant> {
    let far = DVec3::new(98765.4321, 0.0, 43210.987);
    let non_dyadic = Variant { cell: (0.1, 0.3), dyadic: false, ..BASE };
    vec![
        BASE,
        Variant { kind: Kind::RowStrips, ..BASE },
        Variant { kind: Kind::Indexed, ..BASE },
        Variant { kind: Kind::Tiles, ..BASE },
        Variant { kind: Kind::StripMesh, ..BASE },
        Variant { y0: 10000.0, ..BASE },
        Variant { cell: (10.0, 10.0), offset: (1000.0, 2000.0), ..BASE },
        non_dyadic,
        Variant { translation: DVec3::new(1234.5678, 12.25, 987.654), ..BASE },
        Variant { translation: far, ..BASE },
        Variant { scale: 7.3, ..BASE },
        Variant { scale: 3.3, translation: far, ..BASE },
        Variant { rotation_y: 0.7, translation: DVec3::new(1000.5, 0.0, -2000.25), ..BASE },
        Variant { offset: (100000.0, 100000.0), ..BASE },
        Variant { kind: Kind::Indexed, scale: 3.3, translation: far, ..non_dyadic },
        Variant {
            kind: Kind::RowStrips,
            scale: 7.3,
            rotation_y: 0.7,
            translation: DVec3::new(1500.0, 3.0, 800.0),
            ..BASE
        },
        Variant { kind: Kind::Tiles, translation: far, ..non_dyadic },
        Variant { kind: Kind::StripMesh, offset: (100000.0, 100000.0), scale: 7.3, y0: 10000.0, ..BASE },
    ]
}

impl Variant {
    fn vertex(&self, x: usize, z: usize) -> [f32; 3] {
        let k = ((x * 3 + z * 5) % 7) as f32;
        let h = if self.dyadic { k * 0.25 } else { k * 0.1 + 0.3 };
        [self.offset.0 + x as f32 * self.cell.0, h, self.offset.1 + z as f32 * self.cell.1]
    }

    /// The two triangles of cell (x, z), split along the diagonal from (x + 1, z) to (x, z + 1).
    fn cell_triangles(&self, x: usize, z: usize) -> Vec<f32> {
        let v = |x, z| self.vertex(x, z);
        [v(x, z), v(x + 1, z), v(x, z + 1), v(x + 1, z), v(x + 1, z + 1), v(x, z + 1)].concat()
    }

    /// A strip of row z: (0, z), (0, z + 1), (1, z), (1, z + 1), … — the same split as the triangles.
    fn row_strip(&self, z: usize) -> Vec<f32> {
        (0..N).flat_map(|x| [self.vertex(x, z), self.vertex(x, z + 1)].concat()).collect()
    }

    fn geometries(&self) -> Vec<Vec<GeometryArray>> {
        let tri = |c: Vec<f32>| GeometryBuilder::new(Primitive::Triangles).coordinates(c).build().unwrap();
        let strips = |c: Vec<f32>, n: usize| {
            GeometryBuilder::new(Primitive::TriangleStrips(vec![2 * N as u32; n])).coordinates(c).build().unwrap()
        };
        let cells = || (0..N - 1).flat_map(|z| (0..N - 1).map(move |x| (x, z)));
        match self.kind {
            Kind::Triangles => vec![vec![tri(cells().flat_map(|(x, z)| self.cell_triangles(x, z)).collect())]],
            Kind::RowStrips => vec![(0..N - 1).map(|z| strips(self.row_strip(z), 1)).collect()],
            Kind::StripMesh => vec![vec![strips((0..N - 1).flat_map(|z| self.row_strip(z)).collect(), N - 1)]],
            Kind::Tiles => cells().map(|(x, z)| vec![tri(self.cell_triangles(x, z))]).collect(),
            Kind::Indexed => {
                let coords: Vec<f32> = (0..N).flat_map(|z| (0..N).flat_map(move |x| self.vertex(x, z))).collect();
                let id = |x: usize, z: usize| (z * N + x) as u32;
                let idx = cells()
                    .flat_map(|(x, z)| {
                        [id(x, z), id(x + 1, z), id(x, z + 1), id(x + 1, z), id(x + 1, z + 1), id(x, z + 1)]
                    })
                    .collect();
                vec![vec![GeometryBuilder::new(Primitive::Triangles).coordinates(coords).indices(idx).build().unwrap()]]
            }
        }
    }

    fn transform(&self) -> DMat4 {
        DMat4::from_translation(self.translation)
            * DMat4::from_rotation_y(self.rotation_y)
            * DMat4::from_scale(DVec3::splat(self.scale))
    }

    /// The local point at grid position (gx, gz) on a vertex, an edge or a cell's diagonal, interpolated in f64
    /// between the f32 vertices.
    fn local_point(&self, a: (usize, usize), b: (usize, usize), f: f64) -> DVec3 {
        let (pa, pb) =
            (DVec3::from(self.vertex(a.0, a.1).map(f64::from)), DVec3::from(self.vertex(b.0, b.1).map(f64::from)));
        pa + (pb - pa) * f
    }
}

/// A sample point: first vertex, second vertex, fraction between them, how many tiles hold it.
type Sample = ((usize, usize), (usize, usize), f64, usize);

/// Every sample point.
fn samples() -> Vec<Sample> {
    let span = |i: usize| if i == 0 || i == N - 1 { 1 } else { 2 };
    let mut out = Vec::new();
    for z in 0..N {
        for x in 0..N {
            out.push(((x, z), (x, z), 0.0, span(x) * span(z)));
            for f in [0.25, 0.5] {
                if x + 1 < N {
                    out.push(((x, z), (x + 1, z), f, span(z)));
                }
                if z + 1 < N {
                    out.push(((x, z), (x, z + 1), f, span(x)));
                }
            }
            if x + 1 < N && z + 1 < N {
                for f in [0.25, 0.5, 0.75] {
                    out.push(((x + 1, z), (x, z + 1), f, 1));
                }
            }
        }
    }
    out
}

#[test]
fn java3ds_eighteen_terrain_variants_have_no_miss_no_double_hit_and_exact_distances() {
    let variants = variants();
    assert_eq!(variants.len(), 18);
    let mut report = Vec::new();
    for (k, v) in variants.iter().enumerate() {
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        let tg = u.new_transform_group(Transform3D::from_dmat4(v.transform()).unwrap());
        u.add_child(root, tg).unwrap();
        let mut shapes = Vec::new();
        for geoms in v.geometries() {
            let ids: Vec<GeometryId> = geoms.into_iter().map(|g| u.add_geometry(g)).collect();
            let s = u.new_shape(&ids, None).unwrap();
            u.add_child(tg, s).unwrap();
            shapes.push(s);
        }
        u.add_branch_graph(u.default_locale(), root).unwrap();
        let world = u.local_to_vworld_f64(shapes[0]).unwrap();
        let mut tool = PickTool::new(PickShape::ray(DVec3::ZERO, DVec3::NEG_Y).unwrap());
        tool.set_flags(PickFlags::default() | PickFlags::ALL_GEOM_INFO);
        let (mut misses, mut doubles, mut worst) = (0, 0, 0.0f64);
        for (a, b, f, tiles) in samples() {
            let p = world.transform_point3(v.local_point(a, b, f));
            tool.set_shape(PickShape::ray(DVec3::new(p.x, v.y0, p.z), DVec3::NEG_Y).unwrap());
            let all = tool.pick_all(&u).unwrap();
            let want_infos = if matches!(v.kind, Kind::Tiles) { tiles } else { 1 };
            if all.is_empty() {
                misses += 1;
                continue;
            }
            if all.len() > want_infos || all.iter().any(|i| i.intersections.len() != 1) {
                doubles += 1;
            }
            let want = v.y0 - p.y;
            for info in &all {
                let d = info.closest_distance.unwrap();
                worst = worst.max((d - want).abs() / want);
            }
        }
        report
            .push(format!("variant {k} {:?}: {misses} misses, {doubles} double hits, worst error {worst:.2e}", v.kind));
        assert!(misses == 0 && doubles == 0 && worst <= 1e-9, "{}", report.last().unwrap());
    }
    eprintln!("{}", report.join("\n"));
}
