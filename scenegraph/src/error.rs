//! The crate's one error type.

use std::path::PathBuf;

use crate::capability::Capability;

/// Every way an operation on the scene graph can be refused.
///
/// Each variant names what went wrong; nothing in this crate panics on user input.
#[derive(Debug, thiserror::Error)]
pub enum SceneGraphError {
    /// The handle refers to an object that was deleted (or never belonged to this universe).
    #[error("stale {kind} handle: the object was deleted or belongs to another universe")]
    StaleHandle {
        /// What the handle was meant to address ("node", "geometry", ...).
        kind: &'static str,
    },
    /// A node already has a parent (Java3D's `MultipleParentException`).
    #[error("node already has a parent; detach it first (MultipleParentException)")]
    MultipleParent,
    /// The operation would close a cycle in the graph (through Links).
    #[error("the operation would create a cycle in the scene graph")]
    Cycle,
    /// A SharedGroup may not be the child of any node; it is reached through Links only.
    #[error("a SharedGroup cannot have a parent; reference it through a Link")]
    SharedGroupAsChild,
    /// Java3D refuses some leaves anywhere below a SharedGroup.
    #[error("{kind} nodes are not allowed below a SharedGroup (IllegalSharingException)")]
    IllegalSharing {
        /// The refused node kind.
        kind: &'static str,
    },
    /// A SharedGroup still referenced by Links cannot be deleted.
    #[error("the SharedGroup is still referenced by {links} Link(s)")]
    SharedGroupInUse {
        /// How many Links still point at it.
        links: usize,
    },
    /// A live or compiled object was changed without the capability that allows it.
    #[error("capability {capability:?} is not set on this live or compiled {kind} (CapabilityNotSetException)")]
    CapabilityNotSet {
        /// The capability that the change needs.
        capability: Capability,
        /// What was changed ("node", "geometry", "appearance").
        kind: &'static str,
    },
    /// An operation that Java3D restricts on live or compiled objects (`RestrictedAccessException`).
    #[error("restricted on a live or compiled object: {0}")]
    RestrictedAccess(&'static str),
    /// A scene path that does not describe an instance: a Link missing, one that does not reference the
    /// SharedGroup the path passes, or Links the node is not below.
    #[error("invalid scene path: {0}")]
    InvalidPath(&'static str),
    /// The node is of the wrong kind for the operation.
    #[error("expected a {expected} node, found a {found} node")]
    WrongNodeKind {
        /// What the operation needs.
        expected: &'static str,
        /// What the node is.
        found: &'static str,
    },
    /// A child index beyond the group's children.
    #[error("child index {index} is out of range for a group of {len} children")]
    ChildIndexOutOfRange {
        /// The index asked for.
        index: usize,
        /// The number of children.
        len: usize,
    },
    /// A NaN or infinite value where it would corrupt matrices or bounds.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where the value was found.
        what: &'static str,
    },
    /// A TransformGroup's transform must be affine (Java3D's `BadTransformException`).
    #[error("the transform is not affine (its last row is not 0 0 0 1)")]
    NotAffine,
    /// The matrix has no inverse.
    #[error("the transform is singular and cannot be inverted")]
    SingularTransform,
    /// A parameter outside its allowed range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Why it was refused.
        reason: String,
    },
    /// Geometry whose arrays or counts do not fit together.
    #[error("invalid geometry: {0}")]
    InvalidGeometry(String),
    /// An index array entry that points past the vertex data.
    #[error("index {position} of the index array is {value}, but the geometry has {vertex_count} vertices")]
    IndexOutOfRange {
        /// Position in the index array.
        position: usize,
        /// The offending index.
        value: u32,
        /// How many vertices there are.
        vertex_count: usize,
    },
    /// A change that needs by-reference geometry was asked of copied geometry, or the reverse.
    #[error("{0}")]
    ByReference(&'static str),
    /// Geometries combined in one shape or morph must share a format and vertex count.
    #[error("geometries do not match: {0}")]
    GeometryMismatch(String),
    /// A geometry or appearance still used by nodes cannot be removed.
    #[error("the {kind} is still used by {users} node(s)")]
    InUse {
        /// "geometry" or "appearance".
        kind: &'static str,
        /// How many nodes use it.
        users: usize,
    },
    /// An image file could not be read or decoded.
    #[error("cannot load image {path}: {source}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
}

/// The crate's result type.
pub type Result<T, E = SceneGraphError> = std::result::Result<T, E>;
