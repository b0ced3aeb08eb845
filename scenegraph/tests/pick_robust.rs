//! Edge-robust picking: rays through every vertex, edge midpoint and quad diagonal of fractal height grids, and
//! random rays through vertices and edges of closed meshes (plain and scaled/rotated instances), must hit exactly
//! once per surface crossing, at the right distance.

use glam::{Mat4, Quat, Vec3};
use scenegraph::pick::{PickFlags, PickShape, PickTool};
use scenegraph::*;

/// A small deterministic generator (xorshift64*), so the test needs no extra crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn signed(&mut self) -> f32 {
        self.f() * 2.0 - 1.0
    }
}

/// Diamond-square heights on an n×n grid (n = 2^k + 1).
fn fractal(n: usize, seed: u64) -> Vec<f32> {
    let mut h = vec![0.0f32; n * n];
    let mut rng = Rng(seed | 1);
    let mut step = n - 1;
    let mut amp = 8.0f32;
    while step > 1 {
        let half = step / 2;
        for y in (half..n).step_by(step) {
            for x in (half..n).step_by(step) {
                let avg = (h[(y - half) * n + x - half]
                    + h[(y - half) * n + x + half]
                    + h[(y + half) * n + x - half]
                    + h[(y + half) * n + x + half])
                    / 4.0;
                h[y * n + x] = avg + rng.signed() * amp;
            }
        }
        for y in (0..n).step_by(half) {
            for x in ((y / half).is_multiple_of(2) as usize * half..n).step_by(step) {
                let mut s = 0.0;
                let mut c = 0.0;
                for (dx, dy) in [(0i64, -(half as i64)), (0, half as i64), (-(half as i64), 0), (half as i64, 0)] {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if xx >= 0 && yy >= 0 && (xx as usize) < n && (yy as usize) < n {
                        s += h[yy as usize * n + xx as usize];
                        c += 1.0;
                    }
                }
                h[y * n + x] = s / c + rng.signed() * amp;
            }
        }
        step = half;
        amp *= 0.55;
    }
    h
}

/// An indexed triangle grid, x = column, z = row, each cell split along (r,c)–(r+1,c+1).
fn grid_geometry(n: usize, h: &[f32]) -> GeometryArray {
    let mut coords = Vec::with_capacity(n * n * 3);
    for r in 0..n {
        for c in 0..n {
            coords.extend_from_slice(&[c as f32, h[r * n + c], r as f32]);
        }
    }
    let mut idx = Vec::with_capacity((n - 1) * (n - 1) * 6);
    for r in 0..n - 1 {
        for c in 0..n - 1 {
            let (a, b, cc, d) =
                ((r * n + c) as u32, (r * n + c + 1) as u32, ((r + 1) * n + c + 1) as u32, ((r + 1) * n + c) as u32);
            idx.extend_from_slice(&[a, d, cc, a, cc, b]);
        }
    }
    GeometryBuilder::new(Primitive::Triangles).coordinates(coords).indices(idx).build().unwrap()
}

fn count_and_distance(tool: &mut PickTool, u: &VirtualUniverse, origin: Vec3, dir: Vec3) -> (usize, f32) {
    tool.set_shape(PickShape::ray(origin, dir).unwrap());
    let all = tool.pick_all(u).unwrap();
    let n: usize = all.iter().map(|p| p.intersections.len()).sum();
    let d = all.iter().filter_map(|p| p.closest_distance).fold(f64::INFINITY, f64::min);
    (n, d as f32)
}

#[test]
fn vertical_rays_through_every_vertex_edge_and_diagonal_of_height_grids() {
    for k in [2u32, 3, 5, 7, 10] {
        let n = (1usize << k) + 1;
        let h = fractal(n, 7 + k as u64);
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        let g = u.add_geometry(grid_geometry(n, &h));
        let s = u.new_shape(&[g], None).unwrap();
        u.add_child(root, s).unwrap();
        u.add_branch_graph(u.default_locale(), root).unwrap();
        let mut tool = PickTool::new(PickShape::ray(Vec3::ZERO, -Vec3::Y).unwrap());
        tool.set_flags(PickFlags::ALL);
        let top = h.iter().cloned().fold(f32::MIN, f32::max) + 10.0;
        let hh = |r: usize, c: usize| h[r * n + c];
        let (mut misses, mut doubles, mut worst) = (0usize, 0usize, 0.0f32);
        let mut check = |x: f32, z: f32, expect_h: f32| {
            let (count, d) = count_and_distance(&mut tool, &u, Vec3::new(x, top, z), -Vec3::Y);
            match count {
                0 => misses += 1,
                1 => {
                    let want = top - expect_h;
                    worst = worst.max((d - want).abs() / want);
                }
                _ => doubles += 1,
            }
        };
        for r in 0..n {
            for c in 0..n {
                check(c as f32, r as f32, hh(r, c));
                if c + 1 < n {
                    check(c as f32 + 0.5, r as f32, 0.5 * (hh(r, c) + hh(r, c + 1)));
                }
                if r + 1 < n {
                    check(c as f32, r as f32 + 0.5, 0.5 * (hh(r, c) + hh(r + 1, c)));
                }
                if r + 1 < n && c + 1 < n {
                    check(c as f32 + 0.5, r as f32 + 0.5, 0.5 * (hh(r, c) + hh(r + 1, c + 1)));
                }
            }
        }
        assert_eq!((misses, doubles), (0, 0), "{n}×{n} grid");
        assert!(worst < 1e-5, "{n}×{n}: relative distance error {worst}");
    }
}

fn icosphere(subdivisions: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = std::collections::HashMap::new();
        let mut m = |a: u32, b: u32, v: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                (v.len() - 1) as u32
            })
        };
        let mut nf = Vec::new();
        for [a, b, c] in f {
            let (ab, bc, ca) = (m(a, b, &mut v), m(b, c, &mut v), m(c, a, &mut v));
            nf.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    (v, f)
}

fn cube_mesh() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    // Shared corners, each face split along a diagonal: 8 vertices, 12 triangles, outward CCW.
    let v: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new((i & 1) as f32 * 2.0 - 1.0, ((i >> 1) & 1) as f32 * 2.0 - 1.0, ((i >> 2) & 1) as f32 * 2.0 - 1.0)
        })
        .collect();
    let quads = [[0u32, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut f = Vec::new();
    for q in quads {
        f.push([q[0], q[1], q[2]]);
        f.push([q[0], q[2], q[3]]);
    }
    (v, f)
}

#[test]
fn random_rays_through_vertices_and_edges_of_closed_meshes_hit_twice() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for (name, (verts, faces)) in [("icosphere", icosphere(2)), ("cube", cube_mesh())] {
        for instance in [
            Mat4::IDENTITY,
            Mat4::from_scale_rotation_translation(
                Vec3::new(2.0, 0.5, 1.3),
                Quat::from_euler(glam::EulerRot::XYZ, 0.4, 1.1, -0.3),
                Vec3::new(3.0, -1.0, 2.0),
            ),
        ] {
            let mut u = VirtualUniverse::new();
            let root = u.new_branch_group();
            let tg = u.new_transform_group(Transform3D::from_mat4(instance).unwrap());
            let coords: Vec<f32> = verts.iter().flat_map(|v| v.to_array()).collect();
            let idx: Vec<u32> = faces.iter().flatten().copied().collect();
            let g = u.add_geometry(
                GeometryBuilder::new(Primitive::Triangles).coordinates(coords).indices(idx).build().unwrap(),
            );
            let s = u.new_shape(&[g], None).unwrap();
            u.add_child(tg, s).unwrap();
            u.add_child(root, tg).unwrap();
            u.add_branch_graph(u.default_locale(), root).unwrap();
            let mut tool = PickTool::new(PickShape::ray(Vec3::ZERO, Vec3::X).unwrap());
            tool.set_flags(PickFlags::ALL);
            let world = |p: Vec3| instance.transform_point3(p);
            let face_normal = |f: &[u32; 3]| {
                let (a, b, c) = (world(verts[f[0] as usize]), world(verts[f[1] as usize]), world(verts[f[2] as usize]));
                (b - a).cross(c - a).normalize()
            };
            let (mut misses, mut doubles, mut worst, mut tried) = (0, 0, 0.0f32, 0);
            // Targets: every vertex and every edge midpoint, with the faces around them.
            let mut targets: Vec<(Vec3, Vec<usize>)> = Vec::new();
            for vi in 0..verts.len() as u32 {
                let around: Vec<usize> =
                    faces.iter().enumerate().filter(|(_, f)| f.contains(&vi)).map(|(i, _)| i).collect();
                targets.push((world(verts[vi as usize]), around));
            }
            for (fi, f) in faces.iter().enumerate() {
                for e in 0..3 {
                    let (a, b) = (f[e], f[(e + 1) % 3]);
                    if a < b {
                        let around: Vec<usize> = faces
                            .iter()
                            .enumerate()
                            .filter(|(_, g)| g.contains(&a) && g.contains(&b))
                            .map(|(i, _)| i)
                            .collect();
                        let _ = fi;
                        targets.push((world((verts[a as usize] + verts[b as usize]) * 0.5), around));
                    }
                }
            }
            for (p, around) in targets {
                // A random direction entering the surface through every face around the target.
                let dir = loop {
                    let d = Vec3::new(rng.signed(), rng.signed(), rng.signed());
                    if d.length() > 0.1 && around.iter().all(|&fi| d.normalize().dot(face_normal(&faces[fi])) < -0.05) {
                        break d.normalize();
                    }
                };
                let l = 5.0 + rng.f() * 5.0;
                let origin = p - dir * l;
                tried += 1;
                let (count, d) = count_and_distance(&mut tool, &u, origin, dir);
                match count {
                    0 | 1 => misses += 1,
                    2 => worst = worst.max((d - l).abs() / l),
                    _ => doubles += 1,
                }
            }
            assert!(tried > 10);
            assert_eq!((misses, doubles), (0, 0), "{name}, instance {instance:?}");
            assert!(worst < 1e-5, "{name}: relative distance error {worst}");
        }
    }
}
