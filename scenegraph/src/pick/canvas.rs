//! Picking from a window position (Java3D's `PickCanvas`): a pixel of a view's canvas becomes the pick shape that
//! starts at the eye and passes through that pixel — a ray with no tolerance, a cone ray (perspective) or a
//! cylinder ray (parallel) as wide as `tolerance` pixels otherwise.

use glam::{DMat4, DVec3, DVec4};

use super::info::{PickFlags, PickInfo, PickMode, PickRoot};
use super::shape::PickShape;
use super::tool::PickTool;
use crate::error::{Result, SceneGraphError};
use crate::graph::VirtualUniverse;
use crate::handles::ViewId;
use crate::node::view::ProjectionPolicy;

/// Java3D `PickCanvas`: a [`PickTool`] whose shape comes from a position on a view's canvas.
///
/// The canvas is `width × height` pixels with (0, 0) at the top-left corner of the top-left pixel (a window
/// system's cursor position): pixel (i, j) has its centre at (i + 0.5, j + 0.5). The view's projection is the one
/// [`View::projection_matrix`](crate::node::view::View::projection_matrix) gives for the canvas's aspect ratio, so
/// the shape passes exactly through what a renderer draws at that position. As Java3D's, the shape starts at the
/// eye (not at the front clip plane) and the default tolerance is 2 pixels.
///
/// ```
/// use glam::Vec3;
/// use scenegraph::*;
/// use scenegraph::pick::PickCanvas;
///
/// let mut u = VirtualUniverse::new();
/// let root = u.new_branch_group();
/// let cube = u.add_geometry(color_cube(1.0));
/// let shape = u.new_shape(&[cube], None)?;
/// let tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, -5.0))?);
/// u.add_child(tg, shape)?;
/// u.add_child(root, tg)?;
/// let vp = u.new_view_platform(ViewPlatform::default())?;
/// u.add_child(root, vp)?;
/// let view = u.add_view(View { view_platform: Some(vp), ..View::default() })?;
/// u.add_branch_graph(u.default_locale(), root)?;
///
/// let mut canvas = PickCanvas::new(view, 640, 480)?;
/// canvas.set_tolerance(0.0)?;
/// canvas.set_shape_location(&u, 320.0, 240.0)?; // the middle of the canvas
/// let hit = canvas.pick_closest(&u)?.expect("the cube is in front of the eye");
/// assert!((hit.closest_distance.unwrap() - 4.0).abs() < 1e-6);
/// # Ok::<(), SceneGraphError>(())
/// ```
pub struct PickCanvas {
    tool: PickTool,
    view: ViewId,
    size: (u32, u32),
    tolerance: f32,
    location: Option<(f64, f64)>,
}

impl PickCanvas {
    /// A pick canvas for `view` drawn on a `width × height` canvas, picking in GEOMETRY mode over the whole
    /// universe with a tolerance of 2 pixels (Java3D's default).
    pub fn new(view: ViewId, width: u32, height: u32) -> Result<Self> {
        check_size(width, height)?;
        // A placeholder until the first location: picks before it are refused.
        let shape = PickShape::Ray { origin: DVec3::ZERO, direction: DVec3::NEG_Z };
        Ok(Self { tool: PickTool::new(shape), view, size: (width, height), tolerance: 2.0, location: None })
    }

    /// The view it picks through.
    pub fn view(&self) -> ViewId {
        self.view
    }

    /// The canvas size in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// Sets the canvas size (after a window resize); the shape is made again at the last location on the next
    /// [`set_shape_location`](Self::set_shape_location).
    pub fn set_size(&mut self, width: u32, height: u32) -> Result<()> {
        check_size(width, height)?;
        self.size = (width, height);
        self.location = None;
        Ok(())
    }

    /// Java3D `setTolerance`: the pick shape's half-width in pixels at the canvas (0 gives a ray). Negative or
    /// non-finite values are refused.
    pub fn set_tolerance(&mut self, tolerance: f32) -> Result<()> {
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(SceneGraphError::InvalidParameter {
                name: "tolerance",
                reason: format!("{tolerance} is not a finite non-negative number of pixels"),
            });
        }
        self.tolerance = tolerance;
        self.location = None;
        Ok(())
    }

    /// The tolerance in pixels.
    pub fn tolerance(&self) -> f32 {
        self.tolerance
    }

    /// Java3D `setShapeLocation`: makes the pick shape through canvas position (`x`, `y`) for the view as it is in
    /// `u` now. Positions outside the canvas are allowed (they are still on the view's image plane); non-finite
    /// ones, a stale view or a view whose platform has a singular transform are errors.
    pub fn set_shape_location(&mut self, u: &VirtualUniverse, x: f64, y: f64) -> Result<()> {
        let shape = self.shape_at(u, x, y)?;
        self.tool.set_shape(shape);
        self.location = Some((x, y));
        Ok(())
    }

    /// The last location given to [`set_shape_location`](Self::set_shape_location) (`None` after a size or
    /// tolerance change, until the next one).
    pub fn location(&self) -> Option<(f64, f64)> {
        self.location
    }

    /// The pick shape through canvas position (`x`, `y`), without changing the tool.
    pub fn shape_at(&self, u: &VirtualUniverse, x: f64, y: f64) -> Result<PickShape> {
        if !(x.is_finite() && y.is_finite()) {
            return Err(SceneGraphError::NonFinite { what: "canvas position" });
        }
        let view = u.view(self.view)?;
        let eye_to_world = match view.view_platform {
            Some(vp) => u.local_to_vworld_f64(vp)?,
            None => DMat4::IDENTITY,
        };
        let (w, h) = (self.size.0 as f64, self.size.1 as f64);
        // Normalised device coordinates of the position: x right, y up, both −1..1 across the canvas.
        let (nx, ny) = (2.0 * x / w - 1.0, 1.0 - 2.0 * y / h);
        let aspect = w / h;
        let tolerance = self.tolerance as f64;
        let (origin, direction, width) = match view.projection_policy {
            ProjectionPolicy::Perspective => {
                // The image plane at distance 1: half-width tan(fov / 2), as the projection's horizontal field.
                let half = (view.field_of_view as f64 * 0.5).tan();
                let d = DVec3::new(nx * half, ny * half / aspect, -1.0);
                // The spread: `tolerance` pixels seen from the eye at the position (Java3D's atan(Δ / distance)).
                let pixel = 2.0 * half / w;
                (DVec3::ZERO, d, (tolerance * pixel / d.length()).atan())
            }
            ProjectionPolicy::Parallel => {
                let half = view.parallel_half_width as f64;
                let o = DVec3::new(nx * half, ny * half / aspect, 0.0);
                (o, DVec3::NEG_Z, tolerance * 2.0 * half / w)
            }
        };
        let origin = eye_to_world * DVec4::from((origin, 1.0));
        if origin.w.abs() < f64::MIN_POSITIVE {
            return Err(SceneGraphError::NonFinite { what: "view platform transform" });
        }
        let origin = origin.truncate() / origin.w;
        let direction = eye_to_world.transform_vector3(direction);
        if tolerance == 0.0 {
            return PickShape::ray(origin, direction);
        }
        match view.projection_policy {
            ProjectionPolicy::Perspective => PickShape::cone_ray(origin, direction, width as f32),
            ProjectionPolicy::Parallel => {
                // The radius in world units: the platform's scale across the image plane (Java3D's getScale).
                let scale = eye_to_world.transform_vector3(DVec3::X).length();
                PickShape::cylinder_ray(origin, direction, (width * scale) as f32)
            }
        }
    }

    /// The tool (its shape is the last location's).
    pub fn tool(&self) -> &PickTool {
        &self.tool
    }

    /// The tool, to set what the canvas does not (its point/line tolerance, say).
    pub fn tool_mut(&mut self) -> &mut PickTool {
        &mut self.tool
    }

    /// BOUNDS or GEOMETRY.
    pub fn set_mode(&mut self, mode: PickMode) {
        self.tool.set_mode(mode);
    }

    /// What to report.
    pub fn set_flags(&mut self, flags: PickFlags) {
        self.tool.set_flags(flags);
    }

    /// Where to look.
    pub fn set_root(&mut self, root: PickRoot) {
        self.tool.set_root(root);
    }

    /// Java3D `pickClosest` at the last location.
    pub fn pick_closest(&mut self, u: &VirtualUniverse) -> Result<Option<PickInfo>> {
        self.located()?;
        self.tool.pick_closest(u)
    }

    /// Java3D `pickAny` at the last location.
    pub fn pick_any(&mut self, u: &VirtualUniverse) -> Result<Option<PickInfo>> {
        self.located()?;
        self.tool.pick_any(u)
    }

    /// Java3D `pickAll` at the last location.
    pub fn pick_all(&mut self, u: &VirtualUniverse) -> Result<Vec<PickInfo>> {
        self.located()?;
        self.tool.pick_all(u)
    }

    /// Java3D `pickAllSorted` at the last location.
    pub fn pick_all_sorted(&mut self, u: &VirtualUniverse) -> Result<Vec<PickInfo>> {
        self.located()?;
        self.tool.pick_all_sorted(u)
    }

    fn located(&self) -> Result<()> {
        match self.location {
            Some(_) => Ok(()),
            None => Err(SceneGraphError::InvalidParameter {
                name: "shape location",
                reason: "set_shape_location was not called since the canvas was made or changed".into(),
            }),
        }
    }
}

fn check_size(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(SceneGraphError::InvalidParameter {
            name: "canvas size",
            reason: format!("{width}×{height} has no pixel"),
        });
    }
    Ok(())
}
