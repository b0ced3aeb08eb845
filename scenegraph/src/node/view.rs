//! ViewPlatform (a leaf) and View (the camera attached to it).

use glam::Mat4;

use crate::handles::NodeId;

/// Java3D `ViewPlatform`: where a view sits in the scene. Its local-to-world transform places the eye.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewPlatform {
    /// Radius of the activation volume around the platform (Java3D default 62).
    pub activation_radius: f32,
}

impl Default for ViewPlatform {
    fn default() -> Self {
        Self { activation_radius: 62.0 }
    }
}

/// Perspective or parallel projection (Java3D `View.PERSPECTIVE_PROJECTION` / `PARALLEL_PROJECTION`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ProjectionPolicy {
    /// Perspective (default).
    #[default]
    Perspective,
    /// Parallel.
    Parallel,
}

/// Java3D `View`: projection parameters and the platform it looks from. Not a node: it lives in the universe.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// Horizontal field of view in radians (Java3D default π/4).
    pub field_of_view: f32,
    /// Near clip distance (default 0.1).
    pub front_clip_distance: f32,
    /// Far clip distance (default 10).
    pub back_clip_distance: f32,
    /// Perspective or parallel.
    pub projection_policy: ProjectionPolicy,
    /// Half-width of the view volume for parallel projection.
    pub parallel_half_width: f32,
    /// The platform it looks from.
    pub view_platform: Option<NodeId>,
}

impl Default for View {
    fn default() -> Self {
        Self {
            field_of_view: std::f32::consts::FRAC_PI_4,
            front_clip_distance: 0.1,
            back_clip_distance: 10.0,
            projection_policy: ProjectionPolicy::Perspective,
            parallel_half_width: 1.0,
            view_platform: None,
        }
    }
}

impl View {
    /// The projection for a viewport of `aspect` = width / height, with depth mapped to 0..1 (wgpu, Vulkan).
    pub fn projection_matrix(&self, aspect: f32) -> Mat4 {
        let aspect = if aspect > 0.0 && aspect.is_finite() { aspect } else { 1.0 };
        match self.projection_policy {
            ProjectionPolicy::Perspective => {
                let fovy = 2.0 * ((self.field_of_view * 0.5).tan() / aspect).atan();
                glam::camera::rh::proj::directx::perspective(
                    fovy,
                    aspect,
                    self.front_clip_distance,
                    self.back_clip_distance,
                )
            }
            ProjectionPolicy::Parallel => {
                let w = self.parallel_half_width;
                let h = w / aspect;
                glam::camera::rh::proj::directx::orthographic(
                    -w,
                    w,
                    -h,
                    h,
                    self.front_clip_distance,
                    self.back_clip_distance,
                )
            }
        }
    }

    /// Checks the parameters (positive clip distances, near < far, field of view in (0, π)).
    pub fn validate(&self) -> crate::Result<()> {
        let ok = self.front_clip_distance > 0.0
            && self.back_clip_distance > self.front_clip_distance
            && self.back_clip_distance.is_finite()
            && self.field_of_view > 0.0
            && self.field_of_view < std::f32::consts::PI
            && self.parallel_half_width > 0.0
            && self.parallel_half_width.is_finite();
        if ok {
            Ok(())
        } else {
            Err(crate::SceneGraphError::InvalidParameter {
                name: "view",
                reason: "need 0 < front clip < back clip, 0 < field of view < π and a positive parallel width".into(),
            })
        }
    }
}
