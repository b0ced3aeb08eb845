//! Checks run before the `gltf` crate's reader touches a file's bytes: what its validation leaves to the reader
//! (buffer views inside their buffers, accessors inside their views, the node hierarchy a forest), so that a bad
//! file gets a [`GltfError`] and no allocation is sized by a count the buffers cannot hold.

use gltf::Document;
use gltf::json;

use super::error::{GltfError, short_uri};

/// The most elements an accessor without a buffer view (a sparse accessor over zeros) may have: its size is not
/// bounded by any buffer, so it is bounded here (16 Mi elements).
pub const MAX_IMPLICIT_ELEMENTS: usize = 1 << 24;

/// Checks on the raw JSON that must precede the `gltf` crate's validation (which indexes the POSITION accessor
/// unchecked) and the extensions it would only report as "unsupported".
pub(crate) fn before_validation(root: &json::Root) -> Result<(), GltfError> {
    let unsupported: Vec<String> = root
        .extensions_required
        .iter()
        .filter(|e| !json::extensions::ENABLED_EXTENSIONS.contains(&e.as_str()))
        .cloned()
        .collect();
    if !unsupported.is_empty() {
        return Err(GltfError::UnsupportedExtensions(unsupported));
    }
    // The `gltf` crate unwraps these where its validation lets them through.
    let mut invalid = Vec::new();
    for (i, c) in root.cameras.iter().enumerate() {
        use json::camera::Type;
        use json::validation::Checked::Valid;
        match c.type_ {
            Valid(Type::Perspective) if c.perspective.is_none() => {
                invalid.push(format!("cameras[{i}]: a perspective camera without \"perspective\""))
            }
            Valid(Type::Orthographic) if c.orthographic.is_none() => {
                invalid.push(format!("cameras[{i}]: an orthographic camera without \"orthographic\""))
            }
            _ => {}
        }
    }
    for (i, img) in root.images.iter().enumerate() {
        match (&img.uri, &img.buffer_view, &img.mime_type) {
            (None, None, _) => invalid.push(format!("images[{i}]: neither a uri nor a bufferView")),
            (None, Some(_), None) => invalid.push(format!("images[{i}]: a bufferView image needs a mimeType")),
            _ => {}
        }
    }
    if !invalid.is_empty() {
        return Err(GltfError::Invalid(invalid));
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= root.accessors.len() {
                    return Err(GltfError::BadPrimitive {
                        mesh: m,
                        primitive: p,
                        reason: format!(
                            "attribute {semantic:?} names accessor {}, but there are {}",
                            index.value(),
                            root.accessors.len()
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// Every uri is one the importer can read: a base64 data URI, or (with a base folder) a relative path or `file:`
/// URI whose percent-encoding decodes to UTF-8.
pub(crate) fn uris(doc: &Document, has_base: bool) -> Result<(), GltfError> {
    let buffer_uris = doc.buffers().filter_map(|b| match b.source() {
        gltf::buffer::Source::Uri(u) => Some(u),
        gltf::buffer::Source::Bin => None,
    });
    let image_uris = doc.images().filter_map(|i| match i.source() {
        gltf::image::Source::Uri { uri, .. } => Some(uri),
        gltf::image::Source::View { .. } => None,
    });
    for uri in buffer_uris.chain(image_uris) {
        let bad = |reason: &str| Err(GltfError::BadUri { uri: short_uri(uri), reason: reason.into() });
        if let Some(rest) = uri.strip_prefix("data:") {
            if !rest.contains(";base64,") {
                return bad("a data URI that is not base64 (no \";base64,\")");
            }
        } else if uri.starts_with("file:") || !uri.contains(':') {
            if !has_base {
                return bad("an external file, but the asset was read from memory without a base folder");
            }
            if !uri.contains(':') && urlencoding::decode(uri).is_err() {
                return bad("its percent-encoding does not decode to UTF-8");
            }
        } else {
            return bad("only data: URIs and relative or file: paths are read");
        }
    }
    Ok(())
}

/// A .glb header's total length covers at least the header and at most the input (the `gltf` crate's reader
/// subtracts the header's size from it unchecked).
pub(crate) fn glb_header(bytes: &[u8]) -> Result<(), GltfError> {
    let word = |at: usize| bytes.get(at..at + 4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as usize);
    match word(8) {
        Some(length) if (12..=bytes.len()).contains(&length) => Ok(()),
        Some(length) => Err(GltfError::Malformed(format!(
            "the .glb header gives a length of {length} bytes, for a file of {} (at least 12)",
            bytes.len()
        ))),
        None => Err(GltfError::Malformed(format!("a .glb of {} bytes has no whole header", bytes.len()))),
    }
}

/// The buffers hold their declared lengths, and every buffer view lies inside its buffer.
pub(crate) fn views(doc: &Document, buffers: &super::import::Buffers) -> Result<(), GltfError> {
    for b in doc.buffers() {
        let actual = buffers.get(b.index()).map_or(0, |d| d.len());
        if actual < b.length() {
            return Err(GltfError::BufferTooShort { buffer: b.index(), expected: b.length(), actual });
        }
    }
    for v in doc.views() {
        let len = buffers.get(v.buffer().index()).map_or(0, |d| d.len());
        let end = (v.offset() as u64).checked_add(v.length() as u64);
        match end {
            Some(end) if end <= len as u64 => {}
            _ => {
                return Err(GltfError::ViewOutOfBounds {
                    view: v.index(),
                    buffer: v.buffer().index(),
                    end: end.unwrap_or(u64::MAX),
                    len,
                });
            }
        }
    }
    Ok(())
}

/// `count` elements of `elem` bytes, `stride` apart from `offset`, fit in a view of `view_len` bytes.
fn fits(offset: usize, stride: usize, count: usize, elem: usize, view_len: usize) -> Result<(), String> {
    if count == 0 {
        return Err("a count of 0 (glTF needs at least 1)".into());
    }
    if stride < elem {
        return Err(format!("a byte stride of {stride} is smaller than its {elem}-byte elements"));
    }
    let end = stride.checked_mul(count - 1).and_then(|s| s.checked_add(elem)).and_then(|s| s.checked_add(offset));
    match end {
        Some(end) if end <= view_len => Ok(()),
        Some(end) => Err(format!("{count} elements from byte {offset} end at byte {end}, past the view's {view_len}")),
        None => Err(format!("{count} elements of stride {stride} from byte {offset} overflow")),
    }
}

/// Every accessor's elements (and its sparse indices and values) lie inside their buffer views; run after
/// [`views`].
pub(crate) fn accessors(doc: &Document, buffers: &super::import::Buffers) -> Result<(), GltfError> {
    for a in doc.accessors() {
        let bad = |reason: String| GltfError::BadAccessor { accessor: a.index(), reason };
        let elem = a.size();
        match a.view() {
            Some(v) => fits(a.offset(), v.stride().unwrap_or(elem), a.count(), elem, v.length()).map_err(bad)?,
            None if a.sparse().is_none() => {
                return Err(bad("has neither a bufferView nor sparse values (all-zero accessors are not read)".into()));
            }
            None if a.count() > MAX_IMPLICIT_ELEMENTS => {
                return Err(bad(format!(
                    "{} elements without a buffer view (at most {MAX_IMPLICIT_ELEMENTS})",
                    a.count()
                )));
            }
            None => {}
        }
        if let Some(s) = a.sparse() {
            if s.count() == 0 || s.count() > a.count() {
                return Err(bad(format!("{} sparse values for {} elements", s.count(), a.count())));
            }
            let ix = s.indices();
            let size = ix.index_type().size();
            fits(ix.offset(), ix.view().stride().unwrap_or(size), s.count(), size, ix.view().length())
                .map_err(|r| bad(format!("sparse indices: {r}")))?;
            // The reader applies sparse values while their indices increase and silently drops the rest: refuse
            // indices that do not strictly increase or that point past the accessor.
            let stride = ix.view().stride().unwrap_or(size);
            let start = ix.view().offset() + ix.offset();
            let end = start + stride * (s.count() - 1) + size;
            let bytes = buffers
                .get(ix.view().buffer().index())
                .and_then(|b| b.get(start..end))
                .ok_or_else(|| bad("sparse indices outside their buffer".into()))?;
            use gltf::accessor::sparse::IndexType;
            use gltf::accessor::util::{ItemIter, SparseIndicesIter};
            let indices = match ix.index_type() {
                IndexType::U8 => SparseIndicesIter::U8(ItemIter::new(bytes, stride)),
                IndexType::U16 => SparseIndicesIter::U16(ItemIter::new(bytes, stride)),
                IndexType::U32 => SparseIndicesIter::U32(ItemIter::new(bytes, stride)),
            };
            let mut previous: Option<u32> = None;
            for i in indices {
                if previous.is_some_and(|p| i <= p) || i as usize >= a.count() {
                    return Err(bad(format!(
                        "sparse index {i} after {previous:?}: indices must increase and stay below {}",
                        a.count()
                    )));
                }
                previous = Some(i);
            }
            let vals = s.values();
            fits(vals.offset(), vals.view().stride().unwrap_or(elem), s.count(), elem, vals.view().length())
                .map_err(|r| bad(format!("sparse values: {r}")))?;
        }
    }
    Ok(())
}

/// The node hierarchy is a forest: no node has two parents or is its own ancestor. Returns each node's parent.
pub(crate) fn hierarchy(doc: &Document) -> Result<Vec<Option<usize>>, GltfError> {
    let n = doc.nodes().len();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    for node in doc.nodes() {
        for child in node.children() {
            let c = child.index();
            if c == node.index() {
                return Err(GltfError::BadNode { node: c, reason: "is its own child (a cycle)".into() });
            }
            if let Some(p) = parent[c] {
                return Err(GltfError::BadNode {
                    node: c,
                    reason: format!("is a child of both node {p} and node {} (or listed twice)", node.index()),
                });
            }
            parent[c] = Some(node.index());
        }
    }
    // With one parent each, a cycle is a walk up the parents that never reaches a root: colour as we go.
    let mut state = vec![0u8; n]; // 0 unseen, 1 on the current walk, 2 known to reach a root
    for start in 0..n {
        let mut path = Vec::new();
        let mut cur = Some(start);
        while let Some(c) = cur {
            match state[c] {
                2 => break,
                1 => return Err(GltfError::BadNode { node: c, reason: "is its own ancestor (a cycle)".into() }),
                _ => {
                    state[c] = 1;
                    path.push(c);
                    cur = parent[c];
                }
            }
        }
        for c in path {
            state[c] = 2;
        }
    }
    for scene in doc.scenes() {
        for root in scene.nodes() {
            if let Some(p) = parent[root.index()] {
                return Err(GltfError::BadNode {
                    node: root.index(),
                    reason: format!("is a root of scene {} but a child of node {p}", scene.index()),
                });
            }
        }
    }
    Ok(parent)
}
