//! World-sized point sprites (our extension to Java3D): the template meshes drawn once per point, and the points
//! themselves kept on the GPU per geometry as an instance stream of 12 bytes a point (and, for a geometry with
//! per-vertex colours, a second stream of 4: the colour packed as RGBA8), written again only over the range a
//! by-reference update reports.

use std::collections::HashMap;
use std::f32::consts::{PI, TAU};

use scenegraph::{GeometryArray, GeometryId, SpriteShape};

use crate::mesh::Vertex;

/// Bytes per point in the instance stream (Float32x3).
pub(crate) const POINT_BYTES: usize = 12;
/// Bytes per point in the colour stream (Unorm8x4: the core's f32 colours packed on upload).
pub(crate) const COLOR_BYTES: usize = 4;

/// Stacks and slices of the sphere template: 2·16 + 6·32 = 224 triangles.
const SPHERE_STACKS: usize = 8;
const SPHERE_SLICES: usize = 16;

fn vertex(position: [f32; 3], normal: [f32; 3], uv: [f32; 2]) -> Vertex {
    Vertex { position, normal, color: [1.0; 4], uv }
}

/// A template mesh centred on the origin, of unit size (box edge, sphere diameter, billboard side), wound
/// counter-clockwise seen from outside. The billboard lies in the xy plane: the shader spans it along the eye's
/// right and up axes.
pub(crate) fn template(shape: SpriteShape) -> (Vec<Vertex>, Vec<u32>) {
    match shape {
        SpriteShape::Box => unit_box(),
        SpriteShape::Sphere => unit_sphere(),
        SpriteShape::Billboard => {
            let v = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]
                .map(|[x, y]| vertex([x, y, 0.0], [0.0, 0.0, 1.0], [x + 0.5, y + 0.5]));
            (v.to_vec(), vec![0, 1, 2, 0, 2, 3])
        }
    }
}

/// Six quads of four vertices, each with its face normal and texture coordinates 0..1 over the face.
fn unit_box() -> (Vec<Vertex>, Vec<u32>) {
    // Per face: the normal, and the axes along which s and t grow (s × t = normal, so the quad is CCW outside).
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ];
    let (mut verts, mut indices) = (Vec::with_capacity(24), Vec::with_capacity(36));
    for (n, s, t) in faces {
        let base = verts.len() as u32;
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            let p = std::array::from_fn(|k| 0.5 * n[k] + (u - 0.5) * s[k] + (v - 0.5) * t[k]);
            verts.push(vertex(p, n, [u, v]));
        }
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    (verts, indices)
}

/// A UV sphere of diameter 1: s around the equator, t from the south pole (0) to the north pole (1).
fn unit_sphere() -> (Vec<Vertex>, Vec<u32>) {
    let mut verts = Vec::with_capacity((SPHERE_STACKS + 1) * (SPHERE_SLICES + 1));
    for i in 0..=SPHERE_STACKS {
        let theta = PI * i as f32 / SPHERE_STACKS as f32;
        for j in 0..=SPHERE_SLICES {
            let phi = TAU * j as f32 / SPHERE_SLICES as f32;
            let n = [theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin()];
            let uv = [j as f32 / SPHERE_SLICES as f32, 1.0 - i as f32 / SPHERE_STACKS as f32];
            verts.push(vertex(n.map(|c| 0.5 * c), n, uv));
        }
    }
    let at = |i: usize, j: usize| (i * (SPHERE_SLICES + 1) + j) as u32;
    let mut indices = Vec::new();
    for i in 0..SPHERE_STACKS {
        for j in 0..SPHERE_SLICES {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if i > 0 {
                indices.extend([a, b, d]);
            }
            if i + 1 < SPHERE_STACKS {
                indices.extend([d, b, c]);
            }
        }
    }
    (verts, indices)
}

/// Bytes of one point's scale (an f32).
pub(crate) const SCALE_BYTES: usize = 4;

/// Which per-point streams a sprite draw reads beside the points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Streams {
    /// A colour per point.
    pub colors: bool,
    /// A scale per point, from this generic vertex attribute's first float.
    pub scale_attr: Option<usize>,
}

/// One geometry's points on the GPU.
struct PointStream {
    buffer: wgpu::Buffer,
    /// The points' colours, for a stream made with colours.
    colors: Option<wgpu::Buffer>,
    /// The points' scales, for a stream made with scales.
    scales: Option<wgpu::Buffer>,
    /// The streams it was made with.
    streams: Streams,
    /// Points the buffers hold room for.
    capacity: usize,
    /// The geometry version the buffers hold.
    version: u64,
}

/// The instance streams of the sprite geometries, by geometry.
#[derive(Default)]
pub(crate) struct PointStreams {
    streams: HashMap<GeometryId, PointStream>,
}

impl PointStreams {
    /// Forgets every stream (another universe is drawn).
    pub fn clear(&mut self) {
        self.streams.clear();
    }

    /// Keeps the streams of the geometries `keep` accepts (the others are gone from the universe).
    pub fn retain(&mut self, mut keep: impl FnMut(GeometryId) -> bool) {
        self.streams.retain(|id, _| keep(*id));
    }

    /// The buffers of a geometry's points, colours and scales, once [`update`](Self::update) made them.
    pub fn buffers(&self, id: GeometryId) -> Option<(wgpu::Buffer, Option<wgpu::Buffer>, Option<wgpu::Buffer>)> {
        self.streams.get(&id).map(|s| (s.buffer.clone(), s.colors.clone(), s.scales.clone()))
    }

    /// Brings a geometry's points (and the colours and scales `streams` asks for) up to date on the GPU and
    /// returns the bytes written: everything the first time, when the buffer is too small (it grows to at least
    /// twice its size) or when the streams asked for changed, otherwise only the range changed since the version
    /// it holds.
    pub fn update(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        id: GeometryId,
        g: &GeometryArray,
        streams: Streams,
    ) -> usize {
        let n = g.vertex_count();
        let fresh = match self.streams.get(&id) {
            Some(s) if s.capacity >= n && s.streams == streams => None,
            Some(s) if s.capacity >= n => Some(s.capacity),
            old => Some(n.max(old.map_or(0, |s| 2 * s.capacity)).max(1)),
        };
        let range = match fresh {
            Some(capacity) => {
                let buffer = |label, bytes: usize| {
                    device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some(label),
                        size: (capacity * bytes) as u64,
                        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                        mapped_at_creation: false,
                    })
                };
                let stream = PointStream {
                    buffer: buffer("sprite points", POINT_BYTES),
                    colors: streams.colors.then(|| buffer("sprite colours", COLOR_BYTES)),
                    scales: streams.scale_attr.map(|_| buffer("sprite scales", SCALE_BYTES)),
                    streams,
                    capacity,
                    version: g.version(),
                };
                self.streams.insert(id, stream);
                0..n
            }
            None => {
                let s = &self.streams[&id];
                g.changes_since(s.version).map_or(0..0, |r| r.start.min(n)..r.end.min(n))
            }
        };
        let stream = self.streams.get_mut(&id).expect("inserted above");
        stream.version = g.version();
        if range.is_empty() {
            return 0;
        }
        let mut written = write_points(queue, &stream.buffer, g, range.clone());
        if let Some(buffer) = &stream.colors {
            written += write_colors(queue, buffer, g, range.clone());
        }
        if let (Some(buffer), Some(k)) = (&stream.scales, streams.scale_attr) {
            written += write_scales(queue, buffer, g, k, range);
        }
        written
    }
}

/// Writes the coordinates of points `range` at their place in `buffer`; returns the bytes written.
fn write_points(queue: &wgpu::Queue, buffer: &wgpu::Buffer, g: &GeometryArray, range: std::ops::Range<usize>) -> usize {
    let offset = (range.start * POINT_BYTES) as u64;
    match g.data().coordinates() {
        // Separate arrays: the user's own coordinates, without a copy.
        Some(c) => {
            let bytes: &[u8] = bytemuck::cast_slice(&c[3 * range.start..3 * range.end]);
            queue.write_buffer(buffer, offset, bytes);
            bytes.len()
        }
        None => {
            let points: Vec<[f32; 3]> = range.map(|i| g.data().coordinate(i).to_array()).collect();
            let bytes: &[u8] = bytemuck::cast_slice(&points);
            queue.write_buffer(buffer, offset, bytes);
            bytes.len()
        }
    }
}

/// Packs the colours of points `range` as RGBA8 (alpha 1 for RGB colours, each channel clamped to 0..1) and writes
/// them at their place in `buffer`; returns the bytes written.
fn write_colors(queue: &wgpu::Queue, buffer: &wgpu::Buffer, g: &GeometryArray, range: std::ops::Range<usize>) -> usize {
    let offset = (range.start * COLOR_BYTES) as u64;
    let packed: Vec<[u8; 4]> = range.map(|i| pack_rgba8(g.data().color(i).unwrap_or(glam::Vec4::ONE))).collect();
    let bytes: &[u8] = bytemuck::cast_slice(&packed);
    queue.write_buffer(buffer, offset, bytes);
    bytes.len()
}

/// Writes the scales of points `range` (the first float of vertex attribute `k`; one that is not finite and
/// positive as 0, which draws nothing) at their place in `buffer`; returns the bytes written.
fn write_scales(
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
    g: &GeometryArray,
    k: usize,
    range: std::ops::Range<usize>,
) -> usize {
    let offset = (range.start * SCALE_BYTES) as u64;
    let scale = |i: usize| {
        let v = g.data().vertex_attr(k, i).and_then(|a| a.first().copied()).unwrap_or(1.0);
        if v.is_finite() && v > 0.0 { v } else { 0.0 }
    };
    let scales: Vec<f32> = range.map(scale).collect();
    let bytes: &[u8] = bytemuck::cast_slice(&scales);
    queue.write_buffer(buffer, offset, bytes);
    bytes.len()
}

/// A colour as four bytes (NaN as 0).
pub(crate) fn pack_rgba8(c: glam::Vec4) -> [u8; 4] {
    c.to_array().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn check_outward_ccw(shape: SpriteShape) -> usize {
        let (v, ix) = template(shape);
        for t in ix.chunks_exact(3) {
            let p = [0, 1, 2].map(|k| Vec3::from(v[t[k] as usize].position));
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            let centre = (p[0] + p[1] + p[2]) / 3.0;
            let out = if shape == SpriteShape::Billboard { Vec3::Z } else { centre };
            assert!(n.dot(out) > 0.0, "{shape:?}: triangle {t:?} faces inwards");
            assert!(n.dot(Vec3::from(v[t[0] as usize].normal)) > 0.0, "{shape:?}: normal disagrees with winding");
        }
        for p in &v {
            assert!(p.uv.iter().all(|c| (0.0..=1.0).contains(c)));
            assert!(Vec3::from(p.position).abs().max_element() <= 0.5 + 1e-6, "unit size");
        }
        ix.len() / 3
    }

    #[test]
    fn templates_are_closed_outward_and_unit_sized() {
        assert_eq!(check_outward_ccw(SpriteShape::Box), 12);
        assert_eq!(template(SpriteShape::Box).0.len(), 24);
        assert!(check_outward_ccw(SpriteShape::Sphere) >= 64);
        assert_eq!(check_outward_ccw(SpriteShape::Billboard), 2);
    }

    #[test]
    fn colours_pack_to_rounded_clamped_bytes() {
        assert_eq!(pack_rgba8(glam::Vec4::new(1.0, 0.5, 0.0, 1.0)), [255, 128, 0, 255]);
        assert_eq!(pack_rgba8(glam::Vec4::new(2.0, -1.0, f32::NAN, 0.2)), [255, 0, 0, 51]);
    }
}
