//! [`Transform3D`]: a 4×4 double-precision transform with Java3D's operations, over glam.

use std::ops::Mul;

use glam::{DMat3, DMat4, DQuat, DVec3, DVec4, Mat3, Mat4, Quat, Vec3};

use super::svd::{almost_one, almost_zero, scale_rotation};
use super::transform_type::TransformType;
use crate::error::{Result, SceneGraphError};

/// A 4×4 transformation matrix in double precision, as Java3D's `Transform3D`.
///
/// The matrix is stored and composed in f64 (glam's `DMat4`), as Java3D's is, so a transform placing geometry far from
/// the origin (a translation of 10⁵, a scale of 3.3) maps points exactly enough that a pick ray through a vertex as
/// the graph places it still meets that vertex. The f32 methods (`rot_x`, `from_translation`, `transform_point`, …)
/// are conveniences over the f64 ones (`from_translation_f64`, `transform_point_f64`, `matrix_f64`): their inputs are
/// widened, the arithmetic is f64, and only results are rounded to f32.
///
/// Constructors build the common transforms; setters change one aspect (translation, scale, rotation) and keep the
/// others, as Java3D's `setTranslation`/`setScale`/`setRotation` do, factoring scale and rotation as Java3D does
/// (column lengths for orthogonal matrices, a singular value decomposition otherwise). Every fallible entry point
/// refuses NaN and infinity; the infallible ones (`rot_x(NaN)`, a product `*` that overflows) can give a non-finite
/// value, which [`is_finite`](Self::is_finite) tells, [`checked_mul`](Self::checked_mul) refuses, and the scene graph
/// refuses wherever a transform is stored.
///
/// The scene graph's rule: every stored transform, every cached local-to-world transform and every bound is finite.
/// A call that would make a world transform non-finite (setting a transform, attaching a subgraph, pointing a Link,
/// adding a branch graph to a far locale) is refused with [`SceneGraphError::NonFinite`]; bounds that would
/// overflow are saturated to ±`f32::MAX` instead.
///
/// ```
/// use scenegraph::Transform3D;
/// use glam::{DVec3, Vec3};
///
/// let mut t = Transform3D::rot_y(std::f32::consts::FRAC_PI_2);
/// t.set_translation(Vec3::new(0.0, 0.0, -3.0));
/// let p = t.transform_point(Vec3::X);
/// assert!((p - Vec3::new(0.0, 0.0, -4.0)).length() < 1e-6);
/// let back = t.invert().unwrap().transform_point(p);
/// assert!((back - Vec3::X).length() < 1e-6);
///
/// // Far from the origin, in f64: the round trip is exact to ~1e-11, not ~1e-2.
/// let far = Transform3D::from_translation_f64(DVec3::new(98765.4321, 0.0, 43210.987)).unwrap();
/// let q = far.invert().unwrap().transform_point_f64(far.transform_point_f64(DVec3::new(0.25, 0.0, 0.0)));
/// assert!((q.x - 0.25).abs() < 1e-10);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform3D {
    m: DMat4,
}

impl Default for Transform3D {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// The quaternion scaled to unit length; `None` for a zero or non-finite one.
fn unit_quat(q: DQuat) -> Option<DQuat> {
    let len = q.length();
    (len > 0.0 && len.is_finite()).then(|| q * (1.0 / len))
}

fn non_finite(what: &'static str) -> SceneGraphError {
    SceneGraphError::NonFinite { what }
}

impl Transform3D {
    /// The identity transform.
    pub const IDENTITY: Self = Self { m: DMat4::IDENTITY };

    /// Wraps an f32 matrix (widened to f64), refusing NaN or infinite entries.
    pub fn from_mat4(m: Mat4) -> Result<Self> {
        Self::from_dmat4(m.as_dmat4())
    }

    /// Wraps an f64 matrix (Java3D `Transform3D(Matrix4d)`), refusing NaN or infinite entries.
    pub fn from_dmat4(m: DMat4) -> Result<Self> {
        if m.is_finite() { Ok(Self { m }) } else { Err(non_finite("transform")) }
    }

    /// The matrix rounded to f32 (column-major, glam's convention), for renderers and f32 geometry.
    pub fn matrix(&self) -> Mat4 {
        self.m.as_mat4()
    }

    /// The matrix in double precision (Java3D `get(Matrix4d)`).
    pub fn matrix_f64(&self) -> DMat4 {
        self.m
    }

    /// A rotation about the x axis by `angle` radians (Java3D `rotX`), computed in f64.
    pub fn rot_x(angle: f32) -> Self {
        Self { m: DMat4::from_rotation_x(angle as f64) }
    }

    /// A rotation about the y axis by `angle` radians (Java3D `rotY`), computed in f64.
    pub fn rot_y(angle: f32) -> Self {
        Self { m: DMat4::from_rotation_y(angle as f64) }
    }

    /// A rotation about the z axis by `angle` radians (Java3D `rotZ`), computed in f64.
    pub fn rot_z(angle: f32) -> Self {
        Self { m: DMat4::from_rotation_z(angle as f64) }
    }

    /// A rotation of `angle` radians about `axis` (Java3D's `AxisAngle4f`); the axis need not be unit length.
    pub fn from_axis_angle(axis: Vec3, angle: f32) -> Result<Self> {
        if !axis.is_finite() || !angle.is_finite() {
            return Err(non_finite("axis-angle rotation"));
        }
        let axis = axis.as_dvec3().try_normalize().ok_or_else(|| SceneGraphError::InvalidParameter {
            name: "axis",
            reason: "the rotation axis has zero length".into(),
        })?;
        Ok(Self { m: DMat4::from_axis_angle(axis, angle as f64) })
    }

    /// A rotation by a quaternion (normalised first; Java3D `set(Quat4f)`).
    pub fn from_quat(q: Quat) -> Result<Self> {
        if !q.is_finite() {
            return Err(non_finite("quaternion"));
        }
        let q = unit_quat(q.as_dquat()).ok_or_else(|| SceneGraphError::InvalidParameter {
            name: "quaternion",
            reason: "a zero quaternion is no rotation".into(),
        })?;
        Ok(Self { m: DMat4::from_quat(q) })
    }

    /// A pure translation.
    pub fn from_translation(v: Vec3) -> Result<Self> {
        Self::from_translation_f64(v.as_dvec3())
    }

    /// A pure translation in double precision (Java3D `set(Vector3d)`).
    pub fn from_translation_f64(v: DVec3) -> Result<Self> {
        Self::from_dmat4(DMat4::from_translation(v))
    }

    /// A uniform scale.
    pub fn from_scale(s: f32) -> Result<Self> {
        Self::from_dmat4(DMat4::from_scale(DVec3::splat(s as f64)))
    }

    /// A non-uniform scale along x, y, z.
    pub fn from_scale_non_uniform(s: Vec3) -> Result<Self> {
        Self::from_dmat4(DMat4::from_scale(s.as_dvec3()))
    }

    /// Scale, then rotate, then translate.
    pub fn from_scale_rotation_translation(scale: Vec3, rotation: Quat, translation: Vec3) -> Result<Self> {
        Self::from_scale_rotation_translation_f64(scale.as_dvec3(), rotation.as_dquat(), translation.as_dvec3())
    }

    /// Scale, then rotate, then translate, in double precision.
    pub fn from_scale_rotation_translation_f64(scale: DVec3, rotation: DQuat, translation: DVec3) -> Result<Self> {
        if !(scale.is_finite() && rotation.is_finite() && translation.is_finite()) {
            return Err(non_finite("scale, rotation or translation"));
        }
        let q = unit_quat(rotation).unwrap_or(DQuat::IDENTITY);
        Self::from_dmat4(DMat4::from_scale_rotation_translation(scale, q, translation))
    }

    /// The translation component (Java3D `get(Vector3f)`).
    pub fn translation(&self) -> Vec3 {
        self.translation_f64().as_vec3()
    }

    /// The translation component in double precision (Java3D `get(Vector3d)`).
    pub fn translation_f64(&self) -> DVec3 {
        self.m.w_axis.truncate()
    }

    /// Replaces the translation component, keeping rotation and scale (Java3D `setTranslation`).
    pub fn set_translation(&mut self, v: Vec3) -> Result<()> {
        self.set_translation_f64(v.as_dvec3())
    }

    /// [`set_translation`](Self::set_translation) in double precision.
    pub fn set_translation_f64(&mut self, v: DVec3) -> Result<()> {
        if !v.is_finite() {
            return Err(non_finite("translation"));
        }
        self.m.w_axis = v.extend(self.m.w_axis.w);
        Ok(())
    }

    fn upper(&self) -> DMat3 {
        DMat3::from_mat4(self.m)
    }

    fn set_upper(&mut self, m: DMat3) {
        self.m.x_axis = m.x_axis.extend(self.m.x_axis.w);
        self.m.y_axis = m.y_axis.extend(self.m.y_axis.w);
        self.m.z_axis = m.z_axis.extend(self.m.z_axis.w);
    }

    /// The scale along each axis (Java3D `getScale(Vector3d)`): the column lengths of an orthogonal upper 3×3, the
    /// singular values otherwise, paired with the axes as Java3D pairs them.
    pub fn scale(&self) -> Vec3 {
        self.scale_f64().as_vec3()
    }

    /// [`scale`](Self::scale) in double precision.
    pub fn scale_f64(&self) -> DVec3 {
        scale_rotation(&self.upper(), false).0
    }

    /// The largest scale factor (Java3D `getScale()`): the largest singular value of the upper 3×3.
    pub fn max_scale(&self) -> f64 {
        self.scale_f64().max_element()
    }

    /// Replaces the scale with a uniform one, keeping rotation and translation (Java3D `setScale(double)`): the old
    /// scale is factored out first (by SVD where the upper 3×3 is not orthogonal, so a shear's rotation part stays).
    pub fn set_scale(&mut self, s: f32) -> Result<()> {
        self.set_scale_f64(DVec3::splat(s as f64))
    }

    /// Replaces the scale with a per-axis one, keeping rotation and translation (Java3D `setScale(Vector3d)`).
    pub fn set_scale_non_uniform(&mut self, s: Vec3) -> Result<()> {
        self.set_scale_f64(s.as_dvec3())
    }

    /// [`set_scale_non_uniform`](Self::set_scale_non_uniform) in double precision.
    pub fn set_scale_f64(&mut self, s: DVec3) -> Result<()> {
        if !s.is_finite() {
            return Err(non_finite("scale"));
        }
        let (_, rotation) = scale_rotation(&self.upper(), false);
        self.set_upper(rotation * DMat3::from_diagonal(s));
        Ok(())
    }

    /// The rotation component with scale removed (Java3D `get(Quat4f)`), identity where there is none.
    pub fn rotation(&self) -> Quat {
        self.rotation_f64().as_quat()
    }

    /// [`rotation`](Self::rotation) in double precision.
    pub fn rotation_f64(&self) -> DQuat {
        let (_, r) = scale_rotation(&self.upper(), false);
        // A reflection has no quaternion: take the rotation of −r.
        let r = if r.determinant() < 0.0 { -r } else { r };
        let q = DQuat::from_mat3(&r);
        unit_quat(q).unwrap_or(DQuat::IDENTITY)
    }

    /// Replaces the rotation, keeping scale and translation (Java3D `setRotation(Quat4d)`; the quaternion is
    /// normalised first).
    pub fn set_rotation(&mut self, q: Quat) -> Result<()> {
        if !q.is_finite() {
            return Err(non_finite("rotation"));
        }
        let s = self.scale_f64();
        let q = unit_quat(q.as_dquat()).unwrap_or(DQuat::IDENTITY);
        self.set_upper(DMat3::from_quat(q) * DMat3::from_diagonal(s));
        Ok(())
    }

    /// Java3D `normalize()`: re-orthogonalises the upper 3×3 by SVD, keeping its scale (the remedy for rotations that
    /// drift after many products). Non-finite matrices are left as they are.
    pub fn normalize(&mut self) {
        if !self.m.is_finite() {
            return;
        }
        let (s, r) = scale_rotation(&self.upper(), true);
        self.set_upper(r * DMat3::from_diagonal(s));
    }

    /// Java3D `getType()`: every classification this matrix belongs to (see [`TransformType`]).
    pub fn get_type(&self) -> TransformType {
        TransformType::classify(&self.m)
    }

    /// Java3D `getBestType()`: the least general of [`get_type`](Self::get_type)'s classes.
    pub fn get_best_type(&self) -> TransformType {
        self.get_type().best()
    }

    /// Java3D `getDeterminantSign()`: `true` for a non-negative (or NaN) determinant.
    pub fn determinant_sign(&self) -> bool {
        let det = self.m.determinant();
        det.is_nan() || det >= 0.0
    }

    /// The determinant of the 4×4 (Java3D `determinant()`).
    pub fn determinant(&self) -> f64 {
        self.m.determinant()
    }

    /// `self * rhs` (`rhs` applied first), refusing a product that overflows to a non-finite value.
    pub fn checked_mul(&self, rhs: &Transform3D) -> Result<Transform3D> {
        Self::from_dmat4(self.m * rhs.m)
    }

    /// Java3D `mulTransposeLeft(t1, t2)`: `t1ᵀ · t2`.
    pub fn mul_transpose_left(t1: &Transform3D, t2: &Transform3D) -> Result<Transform3D> {
        Self::from_dmat4(t1.m.transpose() * t2.m)
    }

    /// Java3D `mulTransposeRight(t1, t2)`: `t1 · t2ᵀ`.
    pub fn mul_transpose_right(t1: &Transform3D, t2: &Transform3D) -> Result<Transform3D> {
        Self::from_dmat4(t1.m * t2.m.transpose())
    }

    /// Java3D `mulTransposeBoth(t1, t2)`: `t1ᵀ · t2ᵀ`.
    pub fn mul_transpose_both(t1: &Transform3D, t2: &Transform3D) -> Result<Transform3D> {
        Self::from_dmat4(t1.m.transpose() * t2.m.transpose())
    }

    /// Java3D `transpose()`: the matrix transposed.
    pub fn transpose(&self) -> Transform3D {
        Transform3D { m: self.m.transpose() }
    }

    /// Java3D `setEuler(Vector3d)`: the rotation of Euler angles (radians) about x, then y, then z
    /// (`Rz · Ry · Rx`), replacing the whole matrix (no translation, unit scale), computed in f64 as Java3D does.
    ///
    /// ```
    /// use scenegraph::Transform3D;
    /// use glam::Vec3;
    /// let t = Transform3D::from_euler(Vec3::new(0.0, 0.0, std::f32::consts::FRAC_PI_2)).unwrap();
    /// assert!((t.transform_vector(Vec3::X) - Vec3::Y).length() < 1e-6);
    /// ```
    pub fn from_euler(euler: Vec3) -> Result<Transform3D> {
        Self::from_euler_f64(euler.as_dvec3())
    }

    /// [`from_euler`](Self::from_euler) in double precision.
    pub fn from_euler_f64(e: DVec3) -> Result<Transform3D> {
        if !e.is_finite() {
            return Err(non_finite("Euler angles"));
        }
        let (sa, ca) = e.x.sin_cos();
        let (sb, cb) = e.y.sin_cos();
        let (sc, cc) = e.z.sin_cos();
        // Java3D's rows.
        let rows = [
            [cb * cc, -(ca * sc) + (sa * sb * cc), (sa * sc) + (ca * sb * cc)],
            [cb * sc, (ca * cc) + (sa * sb * sc), -(sa * cc) + (ca * sb * sc)],
            [-sb, sa * cb, ca * cb],
        ];
        let col = |c: usize| DVec4::new(rows[0][c], rows[1][c], rows[2][c], 0.0);
        Ok(Transform3D { m: DMat4::from_cols(col(0), col(1), col(2), DVec4::W) })
    }

    /// Java3D `setEuler(Vector3d)` on this transform (see [`from_euler`](Self::from_euler)).
    pub fn set_euler(&mut self, euler: Vec3) -> Result<()> {
        *self = Self::from_euler(euler)?;
        Ok(())
    }

    /// The inverse (Java3D `invert()`), or an error where the matrix is singular.
    pub fn invert(&self) -> Result<Transform3D> {
        let det = self.m.determinant();
        if det == 0.0 || !det.is_finite() {
            return Err(SceneGraphError::SingularTransform);
        }
        let inv = self.m.inverse();
        if inv.is_finite() { Ok(Transform3D { m: inv }) } else { Err(SceneGraphError::SingularTransform) }
    }

    /// Whether the last row is (0, 0, 0, 1) within Java3D's tolerance (1e-5), as Java3D requires of a
    /// TransformGroup's transform.
    pub fn is_affine(&self) -> bool {
        let r = self.m.row(3);
        self.m.is_finite() && almost_zero(r.x) && almost_zero(r.y) && almost_zero(r.z) && almost_one(r.w)
    }

    /// Whether every entry is finite (always true for a value built through the public API).
    pub fn is_finite(&self) -> bool {
        self.m.is_finite()
    }

    /// Whether the upper 3×3 is a rotation times a uniform scale (Java3D's CONGRUENT class).
    pub fn is_congruent(&self) -> bool {
        self.get_type().contains(TransformType::CONGRUENT)
    }

    /// A viewing transform from world to eye space, the camera at `eye` looking at `center` (Java3D `lookAt`).
    pub fn look_at(eye: Vec3, center: Vec3, up: Vec3) -> Result<Transform3D> {
        Self::look_at_f64(eye.as_dvec3(), center.as_dvec3(), up.as_dvec3())
    }

    /// [`look_at`](Self::look_at) in double precision.
    pub fn look_at_f64(eye: DVec3, center: DVec3, up: DVec3) -> Result<Transform3D> {
        if !(eye.is_finite() && center.is_finite() && up.is_finite()) {
            return Err(non_finite("look_at"));
        }
        let dir = center - eye;
        if dir.length_squared() == 0.0 || dir.cross(up).length_squared() == 0.0 {
            return Err(SceneGraphError::InvalidParameter {
                name: "look_at",
                reason: "eye equals center, or up is parallel to the view direction".into(),
            });
        }
        Self::from_dmat4(glam::dcamera::rh::view::look_at_mat4(eye, center, up))
    }

    /// A perspective projection with a horizontal field of view `fovx` (radians), Java3D's `perspective`, to its
    /// numbers: Java3D's third row is OpenGL's negated, so depth runs from +1 at the near plane to −1 at the far
    /// one (and the determinant has the opposite sign). A renderer converts to its own depth range.
    pub fn perspective(fovx: f32, aspect: f32, near: f32, far: f32) -> Result<Transform3D> {
        check_projection(near, far)?;
        if !(fovx > 0.0 && fovx < std::f32::consts::PI && aspect > 0.0 && aspect.is_finite()) {
            return Err(SceneGraphError::InvalidParameter {
                name: "perspective",
                reason: format!("field of view {fovx} must lie in (0, π) and aspect {aspect} must be positive"),
            });
        }
        let (half, aspect, n, f) = (fovx as f64 * 0.5, aspect as f64, near as f64, far as f64);
        let cot = half.cos() / half.sin();
        let m = DMat4::from_cols(
            DVec4::new(cot, 0.0, 0.0, 0.0),
            DVec4::new(0.0, cot * aspect, 0.0, 0.0),
            DVec4::new(0.0, 0.0, (f + n) / (f - n), -1.0),
            DVec4::new(0.0, 0.0, 2.0 * n * f / (f - n), 0.0),
        );
        Self::from_dmat4(m)
    }

    /// A perspective projection from the near plane's rectangle (Java3D `frustum`, its numbers: near at +1, far at
    /// −1).
    pub fn frustum(left: f32, right: f32, bottom: f32, top: f32, near: f32, far: f32) -> Result<Transform3D> {
        check_projection(near, far)?;
        check_rect(left, right, bottom, top)?;
        let [l, r, b, t, n, f] = [left, right, bottom, top, near, far].map(f64::from);
        let m = DMat4::from_cols(
            DVec4::new(2.0 * n / (r - l), 0.0, 0.0, 0.0),
            DVec4::new(0.0, 2.0 * n / (t - b), 0.0, 0.0),
            DVec4::new((r + l) / (r - l), (t + b) / (t - b), (f + n) / (f - n), -1.0),
            DVec4::new(0.0, 0.0, 2.0 * f * n / (f - n), 0.0),
        );
        Self::from_dmat4(m)
    }

    /// A parallel projection of the given box (Java3D `ortho`, its numbers: near at +1, far at −1).
    pub fn ortho(left: f32, right: f32, bottom: f32, top: f32, near: f32, far: f32) -> Result<Transform3D> {
        check_rect(left, right, bottom, top)?;
        if !(near.is_finite() && far.is_finite()) || near == far {
            return Err(SceneGraphError::InvalidParameter {
                name: "ortho",
                reason: "near and far must be finite and differ".into(),
            });
        }
        let [l, r, b, t, n, f] = [left, right, bottom, top, near, far].map(f64::from);
        let m = DMat4::from_cols(
            DVec4::new(2.0 / (r - l), 0.0, 0.0, 0.0),
            DVec4::new(0.0, 2.0 / (t - b), 0.0, 0.0),
            DVec4::new(0.0, 0.0, 2.0 / (f - n), 0.0),
            DVec4::new(-(r + l) / (r - l), -(t + b) / (t - b), (f + n) / (f - n), 1.0),
        );
        Self::from_dmat4(m)
    }

    /// Transforms a point as Java3D's `transform(Point3d)` does: by the upper 3×4 (rotation, scale, shear and
    /// translation), ignoring the bottom row — no division by w, even for a projective matrix (a general matrix
    /// and the point (1, 2, 3) give Java3D's numbers). [`project_point`](Self::project_point) divides.
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.transform_point_f64(p.as_dvec3()).as_vec3()
    }

    /// [`transform_point`](Self::transform_point) in double precision (Java3D `transform(Point3d)`).
    pub fn transform_point_f64(&self, p: DVec3) -> DVec3 {
        (self.m.x_axis * p.x + self.m.y_axis * p.y + self.m.z_axis * p.z + self.m.w_axis).truncate()
    }

    /// Transforms a point projectively: the full 4×4 on (x, y, z, 1), then division by w (for projection
    /// matrices; not a Java3D method).
    pub fn project_point(&self, p: Vec3) -> Vec3 {
        self.m.project_point3(p.as_dvec3()).as_vec3()
    }

    /// Transforms a direction (w = 0; Java3D `transform(Vector3f)`).
    pub fn transform_vector(&self, v: Vec3) -> Vec3 {
        self.transform_vector_f64(v.as_dvec3()).as_vec3()
    }

    /// [`transform_vector`](Self::transform_vector) in double precision.
    pub fn transform_vector_f64(&self, v: DVec3) -> DVec3 {
        self.m.transform_vector3(v)
    }

    /// Transforms a surface normal by the inverse transpose, normalised; `None` where the matrix is singular.
    pub fn transform_normal(&self, n: Vec3) -> Option<Vec3> {
        normal_matrix(self.matrix()).map(|nm| (nm * n).normalize_or_zero())
    }
}

/// The inverse transpose of the upper 3×3, for normals; `None` where it is singular (renderers and picking share
/// this guard).
pub fn normal_matrix(m: Mat4) -> Option<Mat3> {
    let m3 = Mat3::from_mat4(m);
    let det = m3.determinant();
    if det == 0.0 || !det.is_finite() { None } else { Some(m3.inverse().transpose()) }
}

fn check_projection(near: f32, far: f32) -> Result<()> {
    if near > 0.0 && far > near && far.is_finite() {
        Ok(())
    } else {
        Err(SceneGraphError::InvalidParameter {
            name: "near/far",
            reason: format!("need 0 < near < far, got near {near}, far {far}"),
        })
    }
}

fn check_rect(left: f32, right: f32, bottom: f32, top: f32) -> Result<()> {
    let finite = left.is_finite() && right.is_finite() && bottom.is_finite() && top.is_finite();
    if finite && left != right && bottom != top {
        Ok(())
    } else {
        Err(SceneGraphError::InvalidParameter {
            name: "projection rectangle",
            reason: "left/right and bottom/top must be finite and differ".into(),
        })
    }
}

/// `a * b` (or `a.mul(b)`, Java3D's `mul`): `b` is applied first.
impl Mul for Transform3D {
    type Output = Transform3D;
    fn mul(self, rhs: Transform3D) -> Transform3D {
        Transform3D { m: self.m * rhs.m }
    }
}

impl TryFrom<Mat4> for Transform3D {
    type Error = SceneGraphError;
    fn try_from(m: Mat4) -> Result<Self> {
        Self::from_mat4(m)
    }
}

impl TryFrom<DMat4> for Transform3D {
    type Error = SceneGraphError;
    fn try_from(m: DMat4) -> Result<Self> {
        Self::from_dmat4(m)
    }
}

impl From<Transform3D> for Mat4 {
    fn from(t: Transform3D) -> Mat4 {
        t.matrix()
    }
}

impl From<Transform3D> for DMat4 {
    fn from(t: Transform3D) -> DMat4 {
        t.m
    }
}

/// Java3D's `getDistanceScale`, by which a transformed sphere's radius grows: the length of the longest column of
/// the upper 3×3 (in f64).
pub(crate) fn distance_scale(m: DMat3) -> f64 {
    m.x_axis.length_squared().max(m.y_axis.length_squared()).max(m.z_axis.length_squared()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_2, PI};

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn euler_angles_and_transposed_products_are_java3ds() {
        let (a, b, c) = (0.3f32, -1.1f32, 2.2f32);
        let t = Transform3D::from_euler(Vec3::new(a, b, c)).unwrap();
        let want = Mat4::from_rotation_z(c) * Mat4::from_rotation_y(b) * Mat4::from_rotation_x(a);
        assert!(t.matrix().abs_diff_eq(want, 1e-6));
        let mut moved = Transform3D::from_translation(Vec3::ONE).unwrap();
        moved.set_euler(Vec3::new(a, b, c)).unwrap();
        assert_eq!(moved, t, "setEuler replaces the translation too");
        assert!(Transform3D::from_euler(Vec3::new(f32::NAN, 0.0, 0.0)).is_err());
        let (p, q) = (t, Transform3D::from_scale_non_uniform(Vec3::new(2.0, 3.0, 4.0)).unwrap());
        let (pm, qm) = (p.matrix_f64(), q.matrix_f64());
        assert_eq!(Transform3D::mul_transpose_left(&p, &q).unwrap().matrix_f64(), pm.transpose() * qm);
        assert_eq!(Transform3D::mul_transpose_right(&p, &q).unwrap().matrix_f64(), pm * qm.transpose());
        assert_eq!(Transform3D::mul_transpose_both(&p, &q).unwrap().matrix_f64(), pm.transpose() * qm.transpose());
        assert_eq!(p.transpose().matrix_f64(), pm.transpose());
    }

    #[test]
    fn the_distance_scale_is_java3ds_longest_column() {
        let m = DMat3::from_diagonal(DVec3::new(2.0, -7.0, 3.0));
        assert_eq!(distance_scale(m), 7.0);
        assert!(
            (distance_scale(DMat3::from_rotation_y(0.7) * DMat3::from_diagonal(DVec3::splat(10.0))) - 10.0).abs()
                < 1e-12
        );
        // A shear [[1, 1], [0, 1]]: its longest column is (1, 1, 0).
        let shear = DMat3::from_cols(DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Z);
        assert!((distance_scale(shear) - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn transform_point_ignores_the_bottom_row_as_java3d() {
        // A general matrix (bottom row 13 14 15 16): Java3D's transform(Point3d (1, 2, 3)) is the upper 3×4 only.
        let m = Mat4::from_cols_array(&[
            1.0, 5.0, 9.0, 13.0, 2.0, 6.0, 10.0, 14.0, 3.0, 7.0, 11.0, 15.0, 4.0, 8.0, 12.0, 16.0,
        ]);
        let t = Transform3D::from_mat4(m).unwrap();
        assert_eq!(t.transform_point(Vec3::new(1.0, 2.0, 3.0)), Vec3::new(18.0, 46.0, 74.0));
        let w = 13.0 + 28.0 + 45.0 + 16.0;
        assert!(close(t.project_point(Vec3::new(1.0, 2.0, 3.0)), Vec3::new(18.0, 46.0, 74.0) / w));
    }

    #[test]
    fn rotations_follow_the_right_hand_rule() {
        assert!(close(Transform3D::rot_x(FRAC_PI_2).transform_point(Vec3::Y), Vec3::Z));
        assert!(close(Transform3D::rot_y(FRAC_PI_2).transform_point(Vec3::Z), Vec3::X));
        assert!(close(Transform3D::rot_z(FRAC_PI_2).transform_point(Vec3::X), Vec3::Y));
        let aa = Transform3D::from_axis_angle(Vec3::new(0.0, 0.0, 2.0), FRAC_PI_2).unwrap();
        assert!(close(aa.transform_point(Vec3::X), Vec3::Y));
    }

    #[test]
    fn setters_keep_the_other_components() {
        let mut t = Transform3D::rot_z(FRAC_PI_2);
        t.set_translation(Vec3::new(1.0, 2.0, 3.0)).unwrap();
        t.set_scale(2.0).unwrap();
        assert!(close(t.translation(), Vec3::new(1.0, 2.0, 3.0)));
        assert!(close(t.scale(), Vec3::splat(2.0)));
        assert!(close(t.transform_point(Vec3::X), Vec3::new(1.0, 4.0, 3.0)));
        t.set_scale_non_uniform(Vec3::new(1.0, 2.0, 3.0)).unwrap();
        assert!(close(t.scale(), Vec3::new(1.0, 2.0, 3.0)));
        assert!(!t.is_congruent());
        t.set_rotation(Quat::IDENTITY).unwrap();
        assert!(close(t.transform_point(Vec3::ONE), Vec3::new(2.0, 4.0, 6.0)));
    }

    #[test]
    fn mul_applies_the_right_operand_first() {
        let r = Transform3D::rot_z(FRAC_PI_2);
        let t = Transform3D::from_translation(Vec3::X).unwrap();
        assert!(close((t * r).transform_point(Vec3::X), Vec3::new(1.0, 1.0, 0.0)));
        assert!(close(r.mul(t).transform_point(Vec3::X), Vec3::new(0.0, 2.0, 0.0)));
    }

    #[test]
    fn invert_round_trips_and_refuses_singular() {
        let t = Transform3D::from_scale_rotation_translation(
            Vec3::new(1.0, 2.0, 0.5),
            Quat::from_rotation_y(0.3),
            Vec3::new(4.0, -1.0, 2.0),
        )
        .unwrap();
        let p = Vec3::new(0.3, -7.0, 2.5);
        assert!(close(t.invert().unwrap().transform_point(t.transform_point(p)), p));
        let flat = Transform3D::from_scale_non_uniform(Vec3::new(1.0, 0.0, 1.0)).unwrap();
        assert!(matches!(flat.invert(), Err(SceneGraphError::SingularTransform)));
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(Transform3D::from_mat4(Mat4::from_translation(Vec3::new(f32::NAN, 0.0, 0.0))).is_err());
        assert!(Transform3D::from_axis_angle(Vec3::ZERO, 1.0).is_err());
        assert!(Transform3D::perspective(PI, 1.0, 0.1, 10.0).is_err());
        assert!(Transform3D::perspective(1.0, 1.0, 0.0, 10.0).is_err());
        assert!(Transform3D::look_at(Vec3::ZERO, Vec3::ZERO, Vec3::Y).is_err());
        assert!(Transform3D::IDENTITY.clone().set_translation(Vec3::splat(f32::INFINITY)).is_err());
    }

    #[test]
    fn projections_map_the_view_volume_to_clip_space() {
        let p = Transform3D::perspective(FRAC_PI_2, 1.0, 1.0, 10.0).unwrap();
        // A point on the right edge of the near plane (fovx = 90°: x = near): depth +1 there, −1 at far (Java3D).
        assert!(close(p.project_point(Vec3::new(1.0, 0.0, -1.0)), Vec3::new(1.0, 0.0, 1.0)));
        assert!((p.project_point(Vec3::new(0.0, 0.0, -10.0)).z + 1.0).abs() < 1e-5);
        let f = Transform3D::frustum(-1.0, 1.0, -1.0, 1.0, 1.0, 10.0).unwrap();
        assert!((f.matrix() - p.matrix()).abs().to_cols_array().iter().all(|d| *d < 1e-5));
        let o = Transform3D::ortho(-2.0, 2.0, -1.0, 1.0, 1.0, 3.0).unwrap();
        assert!(close(o.transform_point(Vec3::new(2.0, 1.0, -3.0)), Vec3::new(1.0, 1.0, -1.0)));
        // Java3D's entries (row-major mat[]): perspective(1.2, 1.5, 0.5, 80).
        let j = Transform3D::perspective(1.2, 1.5, 0.5, 80.0).unwrap().matrix();
        let cot = (0.6f64).cos() / (0.6f64).sin();
        let want = [
            (0, 0, cot),
            (1, 1, cot * 1.5),
            (2, 2, 80.5 / 79.5),
            (2, 3, 2.0 * 0.5 * 80.0 / 79.5),
            (3, 2, -1.0),
            (3, 3, 0.0),
        ];
        for (r, c, w) in want {
            assert!((j.col(c)[r] as f64 - w).abs() < 1e-5 * w.abs().max(1.0), "m{r}{c} = {} vs {w}", j.col(c)[r]);
        }
        assert!(j.determinant() > 0.0, "Java3D's sign: OpenGL's perspective has a negative determinant");
        // frustum(-1, 2, -0.5, 1, 1, 20) and ortho(-2, 2, -1, 3, 1, 9): the entries Java3D's code writes.
        let f = Transform3D::frustum(-1.0, 2.0, -0.5, 1.0, 1.0, 20.0).unwrap().matrix();
        for (r, c, w) in
            [(0, 0, 2.0 / 3.0), (0, 2, 1.0 / 3.0), (1, 1, 2.0 / 1.5), (1, 2, 0.5 / 1.5), (2, 2, 21.0 / 19.0)]
        {
            assert!((f.col(c)[r] - w).abs() < 1e-6, "frustum m{r}{c}");
        }
        assert!((f.col(3)[2] - 40.0 / 19.0).abs() < 1e-6 && f.col(2)[3] == -1.0);
        let o = Transform3D::ortho(-2.0, 2.0, -1.0, 3.0, 1.0, 9.0).unwrap().matrix();
        for (r, c, w) in [(0, 0, 0.5), (0, 3, 0.0), (1, 1, 0.5), (1, 3, -0.5), (2, 2, 0.25), (2, 3, 1.25)] {
            assert!((o.col(c)[r] - w).abs() < 1e-6, "ortho m{r}{c} = {}", o.col(c)[r]);
        }
        let v = Transform3D::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y).unwrap();
        assert!(close(v.transform_point(Vec3::ZERO), Vec3::new(0.0, 0.0, -5.0)));
    }

    #[test]
    fn affine_check() {
        assert!(Transform3D::rot_x(0.4).is_affine());
        assert!(!Transform3D::perspective(1.0, 1.0, 1.0, 2.0).unwrap().is_affine());
    }
}
