//! [`GeometryArray`]: Java3D's geometry array family (point, line, triangle, quad, strips, fans, each also indexed),
//! built with [`GeometryBuilder`] and changed in place through [`GeometryUpdater`].

use std::collections::VecDeque;
use std::ops::Range;
use std::sync::OnceLock;

use crate::capability::{Capabilities, Capability};
use crate::error::{Result, SceneGraphError};
use crate::math::bounds::BoundingBox;

use super::format::{ColorFormat, MAX_VERTEX_ATTRS, VertexAttrs, VertexFormat};
use super::vertex_data::{Layout, VertexData, all_finite};

/// The primitive a geometry array draws, with the strip counts of the strip and fan kinds.
///
/// With an index array the counts (and strip counts) are of indices, as in Java3D's indexed arrays.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Primitive {
    /// `PointArray`: one point per vertex.
    Points,
    /// `LineArray`: a segment per two vertices.
    Lines,
    /// `TriangleArray`: a triangle per three vertices.
    Triangles,
    /// `QuadArray`: a quad per four vertices, split into (0,1,2) and (0,2,3).
    Quads,
    /// `LineStripArray`: polylines of the given vertex counts (each ≥ 2).
    LineStrips(Vec<u32>),
    /// `TriangleStripArray`: strips of the given vertex counts (each ≥ 3).
    TriangleStrips(Vec<u32>),
    /// `TriangleFanArray`: fans of the given vertex counts (each ≥ 3).
    TriangleFans(Vec<u32>),
}

/// What a primitive is made of, for code that treats the families alike.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PrimitiveClass {
    /// Points.
    Points,
    /// Line segments.
    Lines,
    /// Triangles (triangles, quads, strips, fans).
    Triangles,
}

impl Primitive {
    /// Whether it is made of points, lines or triangles.
    pub fn class(&self) -> PrimitiveClass {
        match self {
            Primitive::Points => PrimitiveClass::Points,
            Primitive::Lines | Primitive::LineStrips(_) => PrimitiveClass::Lines,
            _ => PrimitiveClass::Triangles,
        }
    }

    fn strip_counts(&self) -> Option<(&[u32], u32)> {
        match self {
            Primitive::LineStrips(s) => Some((s, 2)),
            Primitive::TriangleStrips(s) | Primitive::TriangleFans(s) => Some((s, 3)),
            _ => None,
        }
    }
}

/// Keeps at most this many change records; an older consumer gets the whole array as changed.
const CHANGE_LOG_LEN: usize = 64;

/// A geometry array: vertex data, an optional index array, and the primitive they draw.
///
/// ```
/// use scenegraph::{GeometryBuilder, Primitive};
///
/// // Java3D's IndexedQuadArray of one unit square.
/// let quad = GeometryBuilder::new(Primitive::Quads)
///     .coordinates(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0])
///     .indices(vec![0, 1, 2, 3])
///     .build()
///     .unwrap();
/// assert_eq!(quad.java3d_class(), "IndexedQuadArray");
/// assert_eq!(quad.triangles(), vec![[0, 1, 2], [0, 2, 3]]);
/// ```
#[derive(Clone, Debug)]
pub struct GeometryArray {
    primitive: Primitive,
    indices: Option<Vec<u32>>,
    data: VertexData,
    by_reference: bool,
    valid_count: usize,
    pub(crate) capabilities: Capabilities,
    pub(crate) live_users: u32,
    pub(crate) compiled: bool,
    version: u64,
    topology_version: u64,
    changes: VecDeque<(u64, Range<usize>)>,
    /// Computed on the first read after a change: an update costs nothing per vertex it did not touch.
    bounds: OnceLock<BoundingBox>,
}

impl GeometryArray {
    /// The primitive drawn.
    pub fn primitive(&self) -> &Primitive {
        &self.primitive
    }

    /// The vertex data.
    pub fn data(&self) -> &VertexData {
        &self.data
    }

    /// The vertex format.
    pub fn format(&self) -> VertexFormat {
        self.data.format
    }

    /// The number of vertices in the arrays.
    pub fn vertex_count(&self) -> usize {
        self.data.vertex_count
    }

    /// The index array of an indexed geometry.
    pub fn indices(&self) -> Option<&[u32]> {
        self.indices.as_deref()
    }

    /// Whether the data stays in the user's buffers (Java3D `BY_REFERENCE`).
    pub fn is_by_reference(&self) -> bool {
        self.by_reference
    }

    /// How many vertices (or, indexed, indices) are drawn, from the start (Java3D `validVertexCount`).
    pub fn valid_count(&self) -> usize {
        self.valid_count
    }

    /// Java3D's class name for this geometry ("TriangleStripArray", "IndexedQuadArray", ...).
    pub fn java3d_class(&self) -> &'static str {
        let indexed = self.indices.is_some();
        match (&self.primitive, indexed) {
            (Primitive::Points, false) => "PointArray",
            (Primitive::Points, true) => "IndexedPointArray",
            (Primitive::Lines, false) => "LineArray",
            (Primitive::Lines, true) => "IndexedLineArray",
            (Primitive::Triangles, false) => "TriangleArray",
            (Primitive::Triangles, true) => "IndexedTriangleArray",
            (Primitive::Quads, false) => "QuadArray",
            (Primitive::Quads, true) => "IndexedQuadArray",
            (Primitive::LineStrips(_), false) => "LineStripArray",
            (Primitive::LineStrips(_), true) => "IndexedLineStripArray",
            (Primitive::TriangleStrips(_), false) => "TriangleStripArray",
            (Primitive::TriangleStrips(_), true) => "IndexedTriangleStripArray",
            (Primitive::TriangleFans(_), false) => "TriangleFanArray",
            (Primitive::TriangleFans(_), true) => "IndexedTriangleFanArray",
        }
    }

    /// Bumped by every change of vertex data.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Bumped when what is drawn changes shape (the valid count); vertex updates leave it alone, so a BVH over
    /// the geometry may be refitted rather than rebuilt while it stays the same.
    pub fn topology_version(&self) -> u64 {
        self.topology_version
    }

    /// The vertex range changed since `version` (the union of every change after it), or `None` if nothing
    /// changed. A consumer older than the change log gets the whole array.
    pub fn changes_since(&self, version: u64) -> Option<Range<usize>> {
        if version >= self.version {
            return None;
        }
        let oldest_logged = self.changes.front().map_or(self.version, |c| c.0);
        if version + 1 < oldest_logged {
            return Some(0..self.data.vertex_count);
        }
        self.changes
            .iter()
            .filter(|(v, _)| *v > version)
            .map(|(_, r)| r.clone())
            .reduce(|a, b| a.start.min(b.start)..a.end.max(b.end))
    }

    /// The box around every finite coordinate that is drawn (the whole vertex array). Computed on the first call
    /// after a change (one pass over the coordinates), then cached.
    pub fn bounds(&self) -> BoundingBox {
        *self.bounds.get_or_init(|| compute_bounds(&self.data))
    }

    /// Whether the bounds are cached, i.e. nothing changed since they were last read.
    pub fn bounds_cached(&self) -> bool {
        self.bounds.get().is_some()
    }

    /// Whether a capability bit is set.
    pub fn capability(&self, c: Capability) -> bool {
        self.capabilities.contains(c)
    }

    /// Whether a live shape uses this geometry.
    pub fn is_live(&self) -> bool {
        self.live_users > 0
    }

    pub(crate) fn live_or_compiled(&self) -> bool {
        self.live_users > 0 || self.compiled
    }

    pub(crate) fn check_capability(&self, c: Capability) -> Result<()> {
        if self.live_or_compiled() && !self.capabilities.contains(c) {
            Err(SceneGraphError::CapabilityNotSet { capability: c, kind: "geometry" })
        } else {
            Ok(())
        }
    }

    /// Sets a capability bit; refused once live or compiled, as in Java3D.
    pub fn set_capability(&mut self, c: Capability) -> Result<()> {
        if self.live_or_compiled() {
            return Err(SceneGraphError::RestrictedAccess("capabilities cannot change on live or compiled geometry"));
        }
        self.capabilities.insert(c);
        Ok(())
    }

    /// Java3D's `updateData`: runs `updater` on the user's own buffers (no copy) and records the range it says it
    /// changed, bumping the version. By-reference geometry only; a live one needs `ALLOW_REF_DATA_WRITE`.
    ///
    /// A non-finite coordinate written by the updater is kept (the data is the user's) but is left out of the
    /// bounds, and the call reports it as [`SceneGraphError::NonFinite`].
    ///
    /// The updater changes values, not the shape: an updater that replaces the whole [`VertexData`] with one of
    /// another vertex count, format or layout is refused ([`SceneGraphError::InvalidGeometry`]) and the arrays are
    /// reset to zeros of the old shape (the old values are gone with the replaced data), so indices, counts and
    /// picks stay in range. A replacement of the same shape is taken as a change of every vertex. The check is O(1).
    pub fn update_data<U: GeometryUpdater + ?Sized>(&mut self, updater: &mut U) -> Result<Range<usize>> {
        if !self.by_reference {
            return Err(SceneGraphError::ByReference("update_data needs by-reference geometry"));
        }
        self.check_capability(Capability::AllowRefDataWrite)?;
        let (format, n, interleaved, buffer) =
            (self.data.format, self.data.vertex_count, self.data.is_interleaved(), self.data.buffer_ptr());
        let range = updater.update_data(&mut self.data);
        if self.data.format != format || self.data.vertex_count != n || self.data.is_interleaved() != interleaved {
            self.data = VertexData::zeroed(format, n, interleaved);
            self.record_change(0..n);
            return Err(SceneGraphError::InvalidGeometry(
                "the geometry updater replaced the vertex data with one of another count, format or layout".into(),
            ));
        }
        // Replaced by data of the same shape: every vertex may have changed.
        let replaced = self.data.buffer_ptr() != buffer;
        let range = if !replaced && range.start <= range.end && range.end <= n { range } else { 0..n };
        if range.is_empty() {
            // Nothing written: no new version, the bounds and every consumer's cache stay valid.
            return Ok(range);
        }
        self.record_change(range.clone());
        match self.data.first_non_finite(range.clone()) {
            Some(_) => Err(SceneGraphError::NonFinite { what: "coordinates written by the geometry updater" }),
            None => Ok(range),
        }
    }

    /// Copies `coords` (3 floats a vertex) over the coordinates from vertex `start` (Java3D `setCoordinates`).
    /// Copied geometry only; a live one needs `ALLOW_COORDINATE_WRITE`.
    pub fn set_coordinates(&mut self, start: usize, coords: &[f32]) -> Result<()> {
        self.check_copy_write(Capability::AllowCoordinateWrite)?;
        let range = self.checked_range(start, coords.len(), 3)?;
        if coords.iter().any(|c| !c.is_finite()) {
            return Err(SceneGraphError::NonFinite { what: "coordinates" });
        }
        for (k, i) in range.clone().enumerate() {
            self.data.set_coordinate(i, glam::Vec3::from_slice(&coords[3 * k..3 * k + 3]));
        }
        self.record_change(range);
        Ok(())
    }

    /// Copies `normals` over the normals from vertex `start`; a live geometry needs `ALLOW_NORMAL_WRITE`.
    pub fn set_normals(&mut self, start: usize, normals: &[f32]) -> Result<()> {
        self.check_copy_write(Capability::AllowNormalWrite)?;
        if !self.data.format.normals {
            return Err(SceneGraphError::InvalidGeometry("the vertex format has no normals".into()));
        }
        let range = self.checked_range(start, normals.len(), 3)?;
        for (k, i) in range.clone().enumerate() {
            self.data.set_normal(i, glam::Vec3::from_slice(&normals[3 * k..3 * k + 3]));
        }
        self.record_change(range);
        Ok(())
    }

    /// Copies `colors` (3 or 4 floats a vertex, as the format says) from vertex `start`; a live geometry needs
    /// `ALLOW_COLOR_WRITE`.
    pub fn set_colors(&mut self, start: usize, colors: &[f32]) -> Result<()> {
        self.check_copy_write(Capability::AllowColorWrite)?;
        let n = self.data.format.color.components();
        if n == 0 {
            return Err(SceneGraphError::InvalidGeometry("the vertex format has no colours".into()));
        }
        let range = self.checked_range(start, colors.len(), n)?;
        for (k, i) in range.clone().enumerate() {
            let mut c = [1.0f32; 4];
            c[..n].copy_from_slice(&colors[n * k..n * k + n]);
            self.data.set_color(i, glam::Vec4::from_array(c));
        }
        self.record_change(range);
        Ok(())
    }

    /// Draws only the first `count` vertices (indexed: indices); a live geometry needs `ALLOW_COUNT_WRITE`.
    pub fn set_valid_count(&mut self, count: usize) -> Result<()> {
        self.check_capability(Capability::AllowCountWrite)?;
        let total = self.indices.as_ref().map_or(self.data.vertex_count, Vec::len);
        if count > total {
            return Err(SceneGraphError::InvalidGeometry(format!("valid count {count} exceeds the {total} available")));
        }
        if self.primitive.strip_counts().is_some() {
            return Err(SceneGraphError::InvalidGeometry("strip arrays take their count from the strip counts".into()));
        }
        check_primitive_count(&self.primitive, count)?;
        self.valid_count = count;
        self.topology_version += 1;
        Ok(())
    }

    fn check_copy_write(&self, c: Capability) -> Result<()> {
        if self.by_reference {
            return Err(SceneGraphError::ByReference("by-reference geometry is changed through update_data"));
        }
        self.check_capability(c)
    }

    fn checked_range(&self, start: usize, len: usize, per_vertex: usize) -> Result<Range<usize>> {
        if !len.is_multiple_of(per_vertex) {
            return Err(SceneGraphError::InvalidGeometry(format!("{len} floats is not a whole number of vertices")));
        }
        let end = start.checked_add(len / per_vertex).filter(|e| *e <= self.data.vertex_count);
        let Some(end) = end else {
            return Err(SceneGraphError::InvalidGeometry(format!(
                "{} vertices from {start} exceed the vertex count {}",
                len / per_vertex,
                self.data.vertex_count
            )));
        };
        Ok(start..end)
    }

    /// The vertex range of the latest change.
    pub(crate) fn last_change(&self) -> Option<Range<usize>> {
        self.changes.back().map(|c| c.1.clone())
    }

    fn record_change(&mut self, range: Range<usize>) {
        self.version += 1;
        if self.changes.len() == CHANGE_LOG_LEN {
            self.changes.pop_front();
        }
        self.changes.push_back((self.version, range));
        self.bounds = OnceLock::new();
    }

    /// The vertex index of element `k` of what is drawn (through the index array where there is one).
    #[inline]
    fn vertex_at(&self, k: usize) -> u32 {
        match &self.indices {
            Some(ix) => ix[k],
            None => k as u32,
        }
    }

    /// Calls `f` with every triangle's vertex indices, in drawing order: quads split into (0,1,2),(0,2,3), strips
    /// with alternating winding so every triangle faces the same way, fans around their first vertex. Renderer,
    /// picking and `compile` all use this one split. Nothing for point and line geometry.
    pub fn for_each_triangle(&self, mut f: impl FnMut([u32; 3])) {
        let n = self.valid_count;
        match &self.primitive {
            Primitive::Triangles => {
                for t in 0..n / 3 {
                    f([self.vertex_at(3 * t), self.vertex_at(3 * t + 1), self.vertex_at(3 * t + 2)]);
                }
            }
            Primitive::Quads => {
                for q in 0..n / 4 {
                    let v = [
                        self.vertex_at(4 * q),
                        self.vertex_at(4 * q + 1),
                        self.vertex_at(4 * q + 2),
                        self.vertex_at(4 * q + 3),
                    ];
                    f([v[0], v[1], v[2]]);
                    f([v[0], v[2], v[3]]);
                }
            }
            Primitive::TriangleStrips(strips) => {
                let mut base = 0usize;
                for &len in strips {
                    for i in 0..(len as usize).saturating_sub(2) {
                        let (a, b, c) =
                            (self.vertex_at(base + i), self.vertex_at(base + i + 1), self.vertex_at(base + i + 2));
                        f(if i % 2 == 0 { [a, b, c] } else { [b, a, c] });
                    }
                    base += len as usize;
                }
            }
            Primitive::TriangleFans(fans) => {
                let mut base = 0usize;
                for &len in fans {
                    let hub = self.vertex_at(base);
                    for i in 1..(len as usize).saturating_sub(1) {
                        f([hub, self.vertex_at(base + i), self.vertex_at(base + i + 1)]);
                    }
                    base += len as usize;
                }
            }
            Primitive::Points | Primitive::Lines | Primitive::LineStrips(_) => {}
        }
    }

    /// Every triangle's vertex indices (see [`for_each_triangle`](Self::for_each_triangle)).
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let mut out = Vec::new();
        self.for_each_triangle(|t| out.push(t));
        out
    }

    /// Calls `f` with every line segment's vertex indices; nothing for point and triangle geometry.
    pub fn for_each_line(&self, mut f: impl FnMut([u32; 2])) {
        match &self.primitive {
            Primitive::Lines => {
                for s in 0..self.valid_count / 2 {
                    f([self.vertex_at(2 * s), self.vertex_at(2 * s + 1)]);
                }
            }
            Primitive::LineStrips(strips) => {
                let mut base = 0usize;
                for &len in strips {
                    for i in 0..(len as usize).saturating_sub(1) {
                        f([self.vertex_at(base + i), self.vertex_at(base + i + 1)]);
                    }
                    base += len as usize;
                }
            }
            _ => {}
        }
    }

    /// Calls `f` with every point's vertex index; nothing for line and triangle geometry.
    pub fn for_each_point(&self, mut f: impl FnMut(u32)) {
        if self.primitive == Primitive::Points {
            for k in 0..self.valid_count {
                f(self.vertex_at(k));
            }
        }
    }
}

/// Java3D's `GeometryUpdater`: changes by-reference data in place and says which vertex range it changed.
///
/// Any `FnMut(&mut VertexData) -> Range<usize>` is an updater.
pub trait GeometryUpdater {
    /// Changes the data; returns the changed vertex range.
    fn update_data(&mut self, data: &mut VertexData) -> Range<usize>;
}

impl<F: FnMut(&mut VertexData) -> Range<usize>> GeometryUpdater for F {
    fn update_data(&mut self, data: &mut VertexData) -> Range<usize> {
        self(data)
    }
}

fn compute_bounds(data: &VertexData) -> BoundingBox {
    match &data.layout {
        Layout::Separate { coordinates, .. } => bounds_of_coordinates(coordinates),
        Layout::Interleaved(_) => BoundingBox::from_points((0..data.vertex_count).map(|i| data.coordinate(i))),
    }
}

/// The box around the finite points of a coordinate array (3 floats a point), as `BoundingBox::from_points`: when
/// every float is finite (checked first, vectorized), four points at a time in branch-free comparisons.
fn bounds_of_coordinates(c: &[f32]) -> BoundingBox {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    let rest = if super::vertex_data::all_finite(c) {
        let (mut lo4, mut hi4) = ([f32::INFINITY; 12], [f32::NEG_INFINITY; 12]);
        let blocks = c.chunks_exact(12);
        let rest = blocks.remainder();
        for b in blocks {
            for k in 0..12 {
                lo4[k] = if b[k] < lo4[k] { b[k] } else { lo4[k] };
                hi4[k] = if b[k] > hi4[k] { b[k] } else { hi4[k] };
            }
        }
        for k in 0..12 {
            lo[k % 3] = lo[k % 3].min(lo4[k]);
            hi[k % 3] = hi[k % 3].max(hi4[k]);
        }
        rest
    } else {
        c
    };
    for p in rest.chunks_exact(3) {
        if p.iter().all(|x| x.is_finite()) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    if lo[0] > hi[0] {
        return BoundingBox::EMPTY;
    }
    BoundingBox { lower: glam::Vec3::from_array(lo), upper: glam::Vec3::from_array(hi) }
}

fn check_primitive_count(p: &Primitive, count: usize) -> Result<()> {
    let per = match p {
        Primitive::Points => 1,
        Primitive::Lines => 2,
        Primitive::Triangles => 3,
        Primitive::Quads => 4,
        _ => 1,
    };
    if !count.is_multiple_of(per) {
        return Err(SceneGraphError::InvalidGeometry(format!("{count} vertices is not a multiple of {per} for {p:?}")));
    }
    Ok(())
}

/// Builds a [`GeometryArray`], checking that the arrays fit together.
///
/// ```
/// use scenegraph::{GeometryBuilder, Primitive};
///
/// // Java3D's TriangleStripArray with one strip of four vertices, colours and normals, by reference.
/// let strip = GeometryBuilder::new(Primitive::TriangleStrips(vec![4]))
///     .coordinates(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0])
///     .normals(vec![0.0, 0.0, 1.0].repeat(4))
///     .colors3(vec![1.0, 0.0, 0.0].repeat(4))
///     .by_reference()
///     .build()
///     .unwrap();
/// assert_eq!(strip.triangles(), vec![[0, 1, 2], [2, 1, 3]]);
/// assert!(GeometryBuilder::new(Primitive::Triangles).coordinates(vec![0.0; 6]).build().is_err());
/// ```
#[derive(Clone, Debug)]
pub struct GeometryBuilder {
    primitive: Primitive,
    coordinates: Vec<f32>,
    normals: Option<Vec<f32>>,
    colors: Option<(ColorFormat, Vec<f32>)>,
    tex_coords: Vec<(u8, Vec<f32>)>,
    vertex_attrs: Vec<(u8, Vec<f32>)>,
    interleaved: Option<(VertexFormat, Vec<f32>)>,
    indices: Option<Vec<u32>>,
    by_reference: bool,
}

impl GeometryBuilder {
    /// Starts a geometry of the given primitive.
    pub fn new(primitive: Primitive) -> Self {
        Self {
            primitive,
            coordinates: Vec::new(),
            normals: None,
            colors: None,
            tex_coords: Vec::new(),
            vertex_attrs: Vec::new(),
            interleaved: None,
            indices: None,
            by_reference: false,
        }
    }

    /// The coordinates, 3 floats a vertex.
    pub fn coordinates(mut self, c: Vec<f32>) -> Self {
        self.coordinates = c;
        self
    }

    /// Per-vertex normals, 3 floats a vertex.
    pub fn normals(mut self, n: Vec<f32>) -> Self {
        self.normals = Some(n);
        self
    }

    /// Per-vertex RGB colours.
    pub fn colors3(mut self, c: Vec<f32>) -> Self {
        self.colors = Some((ColorFormat::Rgb, c));
        self
    }

    /// Per-vertex RGBA colours.
    pub fn colors4(mut self, c: Vec<f32>) -> Self {
        self.colors = Some((ColorFormat::Rgba, c));
        self
    }

    /// Adds a set of 2-D texture coordinates.
    pub fn tex_coords2(mut self, t: Vec<f32>) -> Self {
        self.tex_coords.push((2, t));
        self
    }

    /// Adds a set of 3-D texture coordinates.
    pub fn tex_coords3(mut self, t: Vec<f32>) -> Self {
        self.tex_coords.push((3, t));
        self
    }

    /// Adds a generic vertex attribute of `size` floats a vertex (1 to 4; Java3D `VERTEX_ATTRIBUTES`), numbered in
    /// the order added.
    ///
    /// ```
    /// use scenegraph::{GeometryBuilder, Primitive};
    /// let points = GeometryBuilder::new(Primitive::Points)
    ///     .coordinates(vec![0.0; 6])
    ///     .vertex_attr(1, vec![1.0, 2.5])
    ///     .by_reference()
    ///     .build()
    ///     .unwrap();
    /// assert_eq!(points.data().vertex_attr(0, 1), Some(&[2.5][..]));
    /// assert!(GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 6]).vertex_attr(5, vec![0.0; 10]).build().is_err());
    /// ```
    pub fn vertex_attr(mut self, size: u8, data: Vec<f32>) -> Self {
        self.vertex_attrs.push((size, data));
        self
    }

    /// All attributes in one interleaved array of `format` (Java3D `INTERLEAVED`, order T/C/N/V); replaces the
    /// separate arrays.
    pub fn interleaved(mut self, format: VertexFormat, data: Vec<f32>) -> Self {
        self.interleaved = Some((format, data));
        self
    }

    /// Makes it an indexed geometry (one index array for every attribute).
    pub fn indices(mut self, i: Vec<u32>) -> Self {
        self.indices = Some(i);
        self
    }

    /// Keeps the arrays by reference: they are changed through [`GeometryArray::update_data`] only.
    pub fn by_reference(mut self) -> Self {
        self.by_reference = true;
        self
    }

    /// Checks the arrays and builds the geometry.
    pub fn build(self) -> Result<GeometryArray> {
        let data = match self.interleaved {
            Some((format, d)) => {
                check_format(&format)?;
                if format.vertex_attrs.count() > 0 || !self.vertex_attrs.is_empty() {
                    // Java3D: "VERTEX_ATTRIBUTES is not supported in INTERLEAVED mode".
                    return Err(SceneGraphError::InvalidGeometry(
                        "generic vertex attributes need separate arrays, not an interleaved one".into(),
                    ));
                }
                let stride = format.stride();
                if d.len() % stride != 0 {
                    return Err(SceneGraphError::InvalidGeometry(format!(
                        "interleaved array of {} floats is not a multiple of the stride {stride}",
                        d.len()
                    )));
                }
                VertexData { format, vertex_count: d.len() / stride, layout: Layout::Interleaved(d) }
            }
            None => {
                if !self.coordinates.len().is_multiple_of(3) {
                    return Err(SceneGraphError::InvalidGeometry(format!(
                        "{} coordinate floats is not a multiple of 3",
                        self.coordinates.len()
                    )));
                }
                let n = self.coordinates.len() / 3;
                let check = |what: &str, len: usize, per: usize| {
                    if len == n * per {
                        Ok(())
                    } else {
                        Err(SceneGraphError::InvalidGeometry(format!(
                            "{what}: {len} floats for {n} vertices (expected {})",
                            n * per
                        )))
                    }
                };
                if let Some(nm) = &self.normals {
                    check("normals", nm.len(), 3)?;
                }
                let color = self.colors.as_ref().map_or(ColorFormat::None, |c| c.0);
                if let Some((cf, c)) = &self.colors {
                    check("colours", c.len(), cf.components())?;
                }
                let dim = self.tex_coords.first().map_or(0, |t| t.0);
                let Ok(sets) = u8::try_from(self.tex_coords.len()) else {
                    return Err(SceneGraphError::InvalidGeometry(format!(
                        "{} texture coordinate sets (at most {})",
                        self.tex_coords.len(),
                        u8::MAX
                    )));
                };
                for (d, t) in &self.tex_coords {
                    if *d != dim {
                        return Err(SceneGraphError::InvalidGeometry(
                            "texture coordinate sets differ in dimension".into(),
                        ));
                    }
                    check("texture coordinates", t.len(), *d as usize)?;
                }
                let sizes: Vec<u8> = self.vertex_attrs.iter().map(|a| a.0).collect();
                let Some(vertex_attrs) = VertexAttrs::new(&sizes) else {
                    return Err(SceneGraphError::InvalidGeometry(format!(
                        "vertex attribute sizes {sizes:?} (each 1 to 4 floats, at most {MAX_VERTEX_ATTRS} attributes)"
                    )));
                };
                for (size, a) in &self.vertex_attrs {
                    check("vertex attribute", a.len(), *size as usize)?;
                    if !all_finite(a) {
                        return Err(SceneGraphError::NonFinite { what: "vertex attributes" });
                    }
                }
                let format = VertexFormat {
                    normals: self.normals.is_some(),
                    color,
                    tex_coord_dim: dim,
                    tex_coord_sets: sets,
                    vertex_attrs,
                };
                VertexData {
                    format,
                    vertex_count: n,
                    layout: Layout::Separate {
                        coordinates: self.coordinates,
                        normals: self.normals.unwrap_or_default(),
                        colors: self.colors.map(|c| c.1).unwrap_or_default(),
                        tex_coords: self.tex_coords.into_iter().map(|t| t.1).collect(),
                        vertex_attrs: self.vertex_attrs.into_iter().map(|a| a.1).collect(),
                    },
                }
            }
        };
        if let Some(i) = data.first_non_finite(0..data.vertex_count) {
            let _ = i;
            return Err(SceneGraphError::NonFinite { what: "coordinates" });
        }
        let count = match &self.indices {
            Some(ix) => {
                if !all_below(ix, data.vertex_count)
                    && let Some((pos, &v)) = ix.iter().enumerate().find(|(_, v)| **v as usize >= data.vertex_count)
                {
                    return Err(SceneGraphError::IndexOutOfRange {
                        position: pos,
                        value: v,
                        vertex_count: data.vertex_count,
                    });
                }
                ix.len()
            }
            None => data.vertex_count,
        };
        match self.primitive.strip_counts() {
            Some((strips, min)) => {
                if let Some(s) = strips.iter().find(|s| **s < min) {
                    return Err(SceneGraphError::InvalidGeometry(format!("a strip of {s} vertices (minimum {min})")));
                }
                let sum: u64 = strips.iter().map(|s| *s as u64).sum();
                if sum != count as u64 {
                    return Err(SceneGraphError::InvalidGeometry(format!(
                        "strip counts add up to {sum}, but there are {count} vertices"
                    )));
                }
            }
            None => check_primitive_count(&self.primitive, count)?,
        }
        Ok(GeometryArray {
            primitive: self.primitive,
            indices: self.indices,
            data,
            by_reference: self.by_reference,
            valid_count: count,
            capabilities: Capabilities::default(),
            live_users: 0,
            compiled: false,
            version: 0,
            topology_version: 0,
            changes: VecDeque::new(),
            bounds: OnceLock::new(),
        })
    }
}

/// Whether every index is below `n`, in one branch-free pass over sixteen lanes (vectorized), so that only a list
/// with a bad index is searched for it.
fn all_below(ix: &[u32], n: usize) -> bool {
    let Ok(n) = u32::try_from(n) else { return true };
    let mut lanes = [0u32; 16];
    let mut chunks = ix.chunks_exact(16);
    for chunk in &mut chunks {
        for (m, v) in lanes.iter_mut().zip(chunk) {
            *m = (*m).max(*v);
        }
    }
    let largest = chunks.remainder().iter().chain(&lanes).copied().max();
    largest.is_none_or(|m| m < n)
}

fn check_format(f: &VertexFormat) -> Result<()> {
    let ok = match f.tex_coord_dim {
        0 => f.tex_coord_sets == 0,
        2 | 3 => f.tex_coord_sets > 0,
        _ => false,
    };
    if ok { Ok(()) } else { Err(SceneGraphError::InvalidGeometry(format!("bad texture coordinate format {f:?}"))) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec3, Vec4};

    fn square() -> Vec<f32> {
        vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0]
    }

    #[test]
    fn every_kind_splits_into_the_documented_primitives() {
        let pts = GeometryBuilder::new(Primitive::Points).coordinates(square()).build().unwrap();
        let mut p = vec![];
        pts.for_each_point(|i| p.push(i));
        assert_eq!(p, vec![0, 1, 2, 3]);
        let lines = GeometryBuilder::new(Primitive::Lines).coordinates(square()).build().unwrap();
        let mut l = vec![];
        lines.for_each_line(|s| l.push(s));
        assert_eq!(l, vec![[0, 1], [2, 3]]);
        let ls = GeometryBuilder::new(Primitive::LineStrips(vec![4])).coordinates(square()).build().unwrap();
        let mut l = vec![];
        ls.for_each_line(|s| l.push(s));
        assert_eq!(l, vec![[0, 1], [1, 2], [2, 3]]);
        let fan = GeometryBuilder::new(Primitive::TriangleFans(vec![4])).coordinates(square()).build().unwrap();
        assert_eq!(fan.triangles(), vec![[0, 1, 2], [0, 2, 3]]);
        let tri = GeometryBuilder::new(Primitive::Triangles)
            .coordinates(square())
            .indices(vec![0, 1, 2, 0, 2, 3])
            .build()
            .unwrap();
        assert_eq!(tri.java3d_class(), "IndexedTriangleArray");
        assert_eq!(tri.triangles(), vec![[0, 1, 2], [0, 2, 3]]);
        let istrip = GeometryBuilder::new(Primitive::TriangleStrips(vec![3, 3]))
            .coordinates(square())
            .indices(vec![0, 1, 2, 2, 3, 0])
            .build()
            .unwrap();
        assert_eq!(istrip.triangles(), vec![[0, 1, 2], [2, 3, 0]]);
    }

    #[test]
    fn strip_winding_keeps_every_normal_facing_up() {
        // A 2×3-vertex strip in the xy plane: every triangle's normal must be +z.
        let c = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 2.0, 0.0, 1.0, 2.0, 0.0];
        let g = GeometryBuilder::new(Primitive::TriangleStrips(vec![6])).coordinates(c).build().unwrap();
        for [a, b, c] in g.triangles() {
            let (a, b, c) =
                (g.data().coordinate(a as usize), g.data().coordinate(b as usize), g.data().coordinate(c as usize));
            assert!((b - a).cross(c - a).z > 0.0);
        }
    }

    #[test]
    fn bad_arrays_are_refused() {
        let e = GeometryBuilder::new(Primitive::Triangles).coordinates(square()).build();
        assert!(matches!(e, Err(SceneGraphError::InvalidGeometry(_))));
        let e = GeometryBuilder::new(Primitive::Quads).coordinates(square()).indices(vec![0, 1, 2, 4]).build();
        assert!(matches!(e, Err(SceneGraphError::IndexOutOfRange { position: 3, value: 4, .. })));
        let e = GeometryBuilder::new(Primitive::TriangleStrips(vec![2, 2])).coordinates(square()).build();
        assert!(e.is_err());
        let e = GeometryBuilder::new(Primitive::Quads).coordinates(square()).normals(vec![0.0; 9]).build();
        assert!(e.is_err());
        let mut c = square();
        c[4] = f32::NAN;
        let e = GeometryBuilder::new(Primitive::Quads).coordinates(c).build();
        assert!(matches!(e, Err(SceneGraphError::NonFinite { .. })));
    }

    #[test]
    fn interleaved_and_separate_read_the_same() {
        let f = VertexFormat {
            normals: true,
            color: ColorFormat::Rgba,
            tex_coord_dim: 2,
            tex_coord_sets: 1,
            ..VertexFormat::COORDINATES
        };
        let mut d = Vec::new();
        for i in 0..4 {
            let x = i as f32;
            d.extend_from_slice(&[x, -x, 1.0, 0.5, 0.25, 1.0, 0.0, 0.0, 1.0, x, 2.0 * x, 3.0 * x]);
        }
        let g = GeometryBuilder::new(Primitive::Quads).interleaved(f, d).by_reference().build().unwrap();
        assert_eq!(g.vertex_count(), 4);
        assert_eq!(g.data().coordinate(2), Vec3::new(2.0, 4.0, 6.0));
        assert_eq!(g.data().normal(1), Some(Vec3::Z));
        assert_eq!(g.data().color(3), Some(Vec4::new(1.0, 0.5, 0.25, 1.0)));
        assert_eq!(g.data().tex_coord(0, 3), Some(Vec3::new(3.0, -3.0, 0.0)));
        assert_eq!(g.bounds().upper, Vec3::new(3.0, 6.0, 9.0));
    }

    #[test]
    fn updater_works_in_place_and_logs_ranges() {
        let mut g = GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 30]).by_reference().build().unwrap();
        let before = g.data().coordinates().unwrap().as_ptr();
        let r = g
            .update_data(&mut |d: &mut VertexData| {
                d.coordinates_mut().unwrap()[3 * 4 + 1] = 5.0;
                4..5
            })
            .unwrap();
        assert_eq!(r, 4..5);
        assert_eq!(g.data().coordinates().unwrap().as_ptr(), before, "no copy");
        assert_eq!(g.version(), 1);
        assert_eq!(g.bounds().upper.y, 5.0);
        g.update_data(&mut |d: &mut VertexData| {
            d.set_coordinate(7, Vec3::ONE);
            7..8
        })
        .unwrap();
        assert_eq!(g.changes_since(0), Some(4..8));
        assert_eq!(g.changes_since(1), Some(7..8));
        assert_eq!(g.changes_since(2), None);
        for _ in 0..100 {
            g.update_data(&mut |_: &mut VertexData| 1..2).unwrap();
        }
        assert_eq!(g.changes_since(0), Some(0..10), "older than the log: everything");
        assert_eq!(g.topology_version(), 0);
        // A NaN written through the updater is reported and left out of the bounds.
        let e = g.update_data(&mut |d: &mut VertexData| {
            d.set_coordinate(0, Vec3::NAN);
            0..1
        });
        assert!(matches!(e, Err(SceneGraphError::NonFinite { .. })));
        assert!(g.bounds().upper.is_finite());
        // Copying setters are for copied geometry only.
        assert!(g.set_coordinates(0, &[1.0, 2.0, 3.0]).is_err());
    }

    #[test]
    fn bounds_are_computed_on_first_read_after_a_change() {
        let mut g = GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 30]).by_reference().build().unwrap();
        assert!(!g.bounds_cached(), "not computed by build");
        assert_eq!(g.bounds().upper, Vec3::ZERO);
        assert!(g.bounds_cached());
        g.update_data(&mut |d: &mut VertexData| {
            d.set_coordinate(9, Vec3::new(1.0, 2.0, 3.0));
            9..10
        })
        .unwrap();
        assert!(!g.bounds_cached(), "a change only resets the cache");
        assert_eq!(g.bounds().upper, Vec3::new(1.0, 2.0, 3.0));
        // A clone keeps the cache and can be read from another thread.
        let c = g.clone();
        assert!(c.bounds_cached());
        assert_eq!(std::thread::spawn(move || c.bounds()).join().unwrap(), g.bounds());
        // The NaN check covers only the reported range: a NaN outside it is not re-reported.
        g.update_data(&mut |d: &mut VertexData| {
            d.set_coordinate(0, Vec3::NAN);
            0..1
        })
        .unwrap_err();
        g.update_data(&mut |_: &mut VertexData| 5..6).unwrap();
        assert_eq!(g.bounds().lower, Vec3::ZERO, "the NaN is left out");
    }

    #[test]
    fn fast_bounds_equal_the_plain_ones() {
        for n in [0usize, 1, 3, 4, 5, 17, 100] {
            let c: Vec<f32> = (0..3 * n).map(|i| ((i * 7919) % 101) as f32 - 50.0).collect();
            let plain = BoundingBox::from_points(c.chunks_exact(3).map(Vec3::from_slice));
            assert_eq!(bounds_of_coordinates(&c), plain, "{n} points");
            if n > 2 {
                let mut bad = c.clone();
                bad[4] = f32::NAN;
                bad[3 * n - 1] = f32::INFINITY;
                let plain = BoundingBox::from_points(bad.chunks_exact(3).map(Vec3::from_slice));
                assert_eq!(bounds_of_coordinates(&bad), plain, "{n} points with non-finite ones");
                let d = VertexData {
                    format: VertexFormat::COORDINATES,
                    vertex_count: n,
                    layout: Layout::Separate {
                        coordinates: bad,
                        normals: vec![],
                        colors: vec![],
                        tex_coords: vec![],
                        vertex_attrs: vec![],
                    },
                };
                assert_eq!(d.first_non_finite(0..n), Some(1));
                assert_eq!(d.first_non_finite(2..n), Some(n - 1));
                assert_eq!(d.first_non_finite(2..n - 1), None);
            }
        }
    }

    #[test]
    fn copying_setters_check_ranges() {
        let mut g = GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 6]).build().unwrap();
        g.set_coordinates(1, &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(g.data().coordinate(1), Vec3::new(1.0, 2.0, 3.0));
        assert!(g.set_coordinates(1, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).is_err());
        assert!(g.set_coordinates(0, &[f32::NAN, 0.0, 0.0]).is_err());
        assert!(g.update_data(&mut |_: &mut VertexData| 0..1).is_err());
        assert!(g.set_valid_count(1).is_ok());
        assert_eq!(g.topology_version(), 1);
    }
}
