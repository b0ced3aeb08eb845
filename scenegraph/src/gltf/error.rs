//! [`GltfError`]: every way reading or writing glTF can fail.

use std::path::PathBuf;

use crate::error::SceneGraphError;

/// Why a glTF asset could not be imported or a subgraph not exported. Nothing in the `gltf` module panics on a
/// file's content: each malformed or unsupported thing gets one of these.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// The file could not be read or written.
    #[error("cannot access {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The JSON (or the binary container around it) does not parse.
    #[error("malformed glTF: {0}")]
    Malformed(String),
    /// The JSON parses but breaks the glTF 2.0 schema (each entry names the path and the problem).
    #[error("invalid glTF: {}", .0.join("; "))]
    Invalid(Vec<String>),
    /// `extensionsRequired` names extensions this importer does not implement.
    #[error("unsupported required extension(s): {}", .0.join(", "))]
    UnsupportedExtensions(Vec<String>),
    /// A buffer holds fewer bytes than its `byteLength` says.
    #[error("buffer {buffer} has {actual} bytes, but its byteLength is {expected}")]
    BufferTooShort {
        /// The buffer's index.
        buffer: usize,
        /// Its declared length.
        expected: usize,
        /// The bytes found.
        actual: usize,
    },
    /// A buffer's data is missing: a `.glb` without a BIN chunk, a buffer with no `uri` in a `.gltf`.
    #[error("buffer {buffer} has no data: {reason}")]
    MissingBuffer {
        /// The buffer's index.
        buffer: usize,
        /// What is missing.
        reason: String,
    },
    /// A `uri` that cannot be used: an external file when importing from memory without a base folder, a scheme
    /// other than `data:` and files, a percent-encoding that is not UTF-8, a data URI that is not base64.
    #[error("unusable uri {uri:?}: {reason}")]
    BadUri {
        /// The uri (cut to 80 characters).
        uri: String,
        /// Why.
        reason: String,
    },
    /// A buffer view reaching past its buffer's data.
    #[error("buffer view {view} ends at byte {end}, past the {len} bytes of buffer {buffer}")]
    ViewOutOfBounds {
        /// The view's index.
        view: usize,
        /// The buffer's index.
        buffer: usize,
        /// Where the view ends (`offset + byteLength`).
        end: u64,
        /// The buffer's length.
        len: usize,
    },
    /// An accessor whose elements do not fit in its buffer view (or whose count, stride or offset is absurd).
    #[error("accessor {accessor}: {reason}")]
    BadAccessor {
        /// The accessor's index.
        accessor: usize,
        /// What is wrong.
        reason: String,
    },
    /// A mesh primitive attribute of the wrong type or count.
    #[error("mesh {mesh} primitive {primitive}: {reason}")]
    BadPrimitive {
        /// The mesh's index.
        mesh: usize,
        /// The primitive's index in the mesh.
        primitive: usize,
        /// What is wrong.
        reason: String,
    },
    /// A node that cannot be imported: the hierarchy is not a forest (a node its own ancestor, a child of two
    /// parents), or its transform, light or camera is unusable.
    #[error("node {node}: {reason}")]
    BadNode {
        /// The node's index.
        node: usize,
        /// "is its own ancestor (a cycle)", "is a child of both node 1 and node 2", ...
        reason: String,
    },
    /// A primitive's index names a vertex its attributes do not have.
    #[error("mesh {mesh} primitive {primitive}: index {position} is {value}, but there are {vertex_count} vertices")]
    IndexOutOfRange {
        /// The mesh's index.
        mesh: usize,
        /// The primitive's index in the mesh.
        primitive: usize,
        /// Where in the index accessor.
        position: usize,
        /// The index.
        value: u32,
        /// How many vertices the attributes hold.
        vertex_count: usize,
    },
    /// An animation asked for that does not exist or cannot be read (key times not increasing, values of the
    /// wrong type or count).
    #[error("animation {animation}: {reason}")]
    BadAnimation {
        /// The animation's index.
        animation: usize,
        /// What is wrong.
        reason: String,
    },
    /// The asset has no scene to import, or the scene asked for does not exist.
    #[error("no scene {index:?} in an asset of {count} scene(s)")]
    NoScene {
        /// The scene asked for (`None`: the default one).
        index: Option<usize>,
        /// How many there are.
        count: usize,
    },
    /// An image could not be read or decoded.
    #[error("image {image}: {reason}")]
    Image {
        /// The image's index.
        image: usize,
        /// Why.
        reason: String,
    },
    /// The scene graph refused what the asset describes (or what an export read).
    #[error(transparent)]
    SceneGraph(#[from] SceneGraphError),
}

/// The first 80 characters of a uri, for error messages (a data URI can be megabytes long).
pub(crate) fn short_uri(uri: &str) -> String {
    uri.chars().take(80).collect()
}

/// A `gltf` crate error, typed.
pub(crate) fn from_gltf(e: gltf::Error) -> GltfError {
    match e {
        gltf::Error::Validation(errors) => {
            GltfError::Invalid(errors.iter().map(|(p, e)| format!("{p}: {e}")).collect())
        }
        gltf::Error::Deserialize(e) => GltfError::Malformed(e.to_string()),
        gltf::Error::Binary(e) => GltfError::Malformed(format!("binary glTF: {e}")),
        gltf::Error::Io(source) => GltfError::Io { path: PathBuf::new(), source },
        other => GltfError::Malformed(other.to_string()),
    }
}
