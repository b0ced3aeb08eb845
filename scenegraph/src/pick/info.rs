//! What picking answers and how it is asked: the mode, the flags, the root, and the [`PickInfo`] and
//! [`IntersectionInfo`] a pick returns (Java3D's `PickInfo` and `PickInfo.IntersectionInfo`).

use glam::{DMat4, DVec3, Vec3, Vec4};

use crate::handles::{GeometryId, LocaleId, NodeId};
use crate::traverse::ScenePath;

/// Whether picking tests bounds only or the geometry itself (Java3D `PickInfo.PICK_BOUNDS` / `PICK_GEOMETRY`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PickMode {
    /// The instances' world bounds.
    Bounds,
    /// The primitives (default).
    #[default]
    Geometry,
}

/// Which parts of a [`PickInfo`] to fill (Java3D's `PickInfo` flags). All on by default, but
/// `all_geometry_info`, which lists every intersection instead of only the closest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PickFlags {
    /// `SCENEGRAPHPATH`.
    pub scene_graph_path: bool,
    /// `NODE`.
    pub node: bool,
    /// `LOCAL_TO_VWORLD`.
    pub local_to_vworld: bool,
    /// `CLOSEST_INTERSECTION_POINT`.
    pub closest_intersection_point: bool,
    /// `CLOSEST_DISTANCE`.
    pub closest_distance: bool,
    /// `CLOSEST_GEOM_INFO`.
    pub closest_geometry_info: bool,
    /// `ALL_GEOM_INFO`.
    pub all_geometry_info: bool,
}

impl Default for PickFlags {
    /// Every flag but ALL_GEOMETRY_INFO.
    fn default() -> Self {
        Self { all_geometry_info: false, ..Self::ALL }
    }
}

impl PickFlags {
    /// Every flag, all intersections included.
    pub const ALL: PickFlags = PickFlags {
        scene_graph_path: true,
        node: true,
        local_to_vworld: true,
        closest_intersection_point: true,
        closest_distance: true,
        closest_geometry_info: true,
        all_geometry_info: true,
    };
    /// No flag: a pick then only says which instances were hit.
    pub const NONE: PickFlags = PickFlags {
        scene_graph_path: false,
        node: false,
        local_to_vworld: false,
        closest_intersection_point: false,
        closest_distance: false,
        closest_geometry_info: false,
        all_geometry_info: false,
    };
    /// Java3D `SCENEGRAPHPATH` alone.
    pub const SCENEGRAPHPATH: PickFlags = PickFlags { scene_graph_path: true, ..Self::NONE };
    /// Java3D `NODE` alone.
    pub const NODE: PickFlags = PickFlags { node: true, ..Self::NONE };
    /// Java3D `LOCAL_TO_VWORLD` alone.
    pub const LOCAL_TO_VWORLD: PickFlags = PickFlags { local_to_vworld: true, ..Self::NONE };
    /// Java3D `CLOSEST_INTERSECTION_POINT` alone.
    pub const CLOSEST_INTERSECTION_POINT: PickFlags = PickFlags { closest_intersection_point: true, ..Self::NONE };
    /// Java3D `CLOSEST_DISTANCE` alone.
    pub const CLOSEST_DISTANCE: PickFlags = PickFlags { closest_distance: true, ..Self::NONE };
    /// Java3D `CLOSEST_GEOM_INFO` alone.
    pub const CLOSEST_GEOM_INFO: PickFlags = PickFlags { closest_geometry_info: true, ..Self::NONE };
    /// Java3D `ALL_GEOM_INFO` alone.
    pub const ALL_GEOM_INFO: PickFlags = PickFlags { all_geometry_info: true, ..Self::NONE };

    fn bits(self) -> u8 {
        [
            self.scene_graph_path,
            self.node,
            self.local_to_vworld,
            self.closest_intersection_point,
            self.closest_distance,
            self.closest_geometry_info,
            self.all_geometry_info,
        ]
        .iter()
        .enumerate()
        .fold(0, |b, (k, on)| b | (u8::from(*on) << k))
    }

    fn from_bits(b: u8) -> PickFlags {
        let on = |k: u8| b & (1 << k) != 0;
        PickFlags {
            scene_graph_path: on(0),
            node: on(1),
            local_to_vworld: on(2),
            closest_intersection_point: on(3),
            closest_distance: on(4),
            closest_geometry_info: on(5),
            all_geometry_info: on(6),
        }
    }

    /// Whether every flag of `other` is set here.
    ///
    /// ```
    /// use scenegraph::pick::PickFlags;
    /// let f = PickFlags::NODE | PickFlags::CLOSEST_DISTANCE;
    /// assert!(f.contains(PickFlags::NODE) && !f.contains(PickFlags::SCENEGRAPHPATH));
    /// assert_eq!(f & PickFlags::NODE, PickFlags::NODE);
    /// assert_eq!(PickFlags::ALL - PickFlags::ALL_GEOM_INFO, PickFlags::default());
    /// ```
    pub fn contains(self, other: PickFlags) -> bool {
        self.bits() & other.bits() == other.bits()
    }
}

impl std::ops::BitOr for PickFlags {
    type Output = PickFlags;
    fn bitor(self, rhs: PickFlags) -> PickFlags {
        PickFlags::from_bits(self.bits() | rhs.bits())
    }
}

impl std::ops::BitOrAssign for PickFlags {
    fn bitor_assign(&mut self, rhs: PickFlags) {
        *self = *self | rhs;
    }
}

impl std::ops::BitAnd for PickFlags {
    type Output = PickFlags;
    fn bitand(self, rhs: PickFlags) -> PickFlags {
        PickFlags::from_bits(self.bits() & rhs.bits())
    }
}

impl std::ops::Sub for PickFlags {
    type Output = PickFlags;
    /// The flags of `self` not in `rhs`.
    fn sub(self, rhs: PickFlags) -> PickFlags {
        PickFlags::from_bits(self.bits() & !rhs.bits())
    }
}

/// One intersection with a primitive (Java3D `PickInfo.IntersectionInfo`).
#[derive(Clone, Debug, PartialEq)]
pub struct IntersectionInfo {
    /// Which of the shape's geometries (index in its list).
    pub geometry_index: usize,
    /// The geometry (`None` for a Morph's blended geometry).
    pub geometry: Option<GeometryId>,
    /// The primitive's index in drawing order (triangles as `GeometryArray::for_each_triangle` yields them).
    pub primitive_index: usize,
    /// The primitive's vertex indices (3 for a triangle, 2 for a segment, 1 for a point).
    pub vertex_indices: Vec<u32>,
    /// Barycentric weights of those vertices at the intersection.
    pub weights: Vec<f32>,
    /// The intersection point in world coordinates (f64, as Java3D's `Point3d`).
    pub point: DVec3,
    /// Distance from the pick shape's origin (the start of a ray or segment, the apex of a cone, the centre of
    /// bounds or the pick point), in f64: exact rays and segments compute it in f64 from the local geometry.
    pub distance: f64,
    /// The interpolated normal in world coordinates, if the geometry has normals.
    pub normal: Option<Vec3>,
    /// The interpolated colour, if the geometry has colours.
    pub color: Option<Vec4>,
    /// The interpolated first texture coordinate, if the geometry has one.
    pub tex_coord: Option<Vec3>,
}

/// What a pick found on one instance of a node (Java3D `PickInfo`); fields the flags leave out are `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct PickInfo {
    /// The path to the instance, through its Links.
    pub path: Option<ScenePath>,
    /// The picked node.
    pub node: Option<NodeId>,
    /// The instance's local-to-world transform (f64, as composed).
    pub local_to_vworld: Option<DMat4>,
    /// The closest intersection point, in world coordinates.
    pub closest_point: Option<DVec3>,
    /// The distance to it.
    pub closest_distance: Option<f64>,
    /// The closest intersection, or all of them (sorted by distance) with `all_geometry_info`.
    pub intersections: Vec<IntersectionInfo>,
}

/// Where a pick looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PickRoot {
    /// Everything live in the universe.
    Universe,
    /// The BranchGroups attached to one locale.
    Locale(LocaleId),
    /// Instances below one BranchGroup (or any group).
    Branch(NodeId),
}
