//! [`TransformType`]: Java3D's classification bits of a `Transform3D` (`getType`, `getBestType`).

use std::ops::{BitAnd, BitOr};

use glam::{DMat3, DMat4};

use super::svd::{almost_one, almost_zero, columns_orthogonal, equal_column_lengths};

/// The classes a transform belongs to, as Java3D's `Transform3D.getType()` bit mask (same bit values).
///
/// ```
/// use scenegraph::Transform3D;
/// use scenegraph::math::transform_type::TransformType;
/// use glam::Vec3;
///
/// let t = Transform3D::from_translation(Vec3::X).unwrap();
/// let ty = t.get_type();
/// assert!(ty.contains(TransformType::TRANSLATION | TransformType::RIGID | TransformType::AFFINE));
/// assert!(!ty.contains(TransformType::ORTHOGONAL));
/// assert_eq!(t.get_best_type(), TransformType::TRANSLATION);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct TransformType(pub u32);

impl TransformType {
    /// No class.
    pub const NONE: Self = Self(0);
    /// Java3D `ZERO`: every entry zero.
    pub const ZERO: Self = Self(0x01);
    /// Java3D `IDENTITY`.
    pub const IDENTITY: Self = Self(0x02);
    /// Java3D `SCALE`: a uniform scale, nothing else.
    pub const SCALE: Self = Self(0x04);
    /// Java3D `TRANSLATION`: a translation, nothing else.
    pub const TRANSLATION: Self = Self(0x08);
    /// Java3D `ORTHOGONAL`: a rotation (or reflection) without translation or scale.
    pub const ORTHOGONAL: Self = Self(0x10);
    /// Java3D `RIGID`: rotation and translation, unit scale.
    pub const RIGID: Self = Self(0x20);
    /// Java3D `CONGRUENT`: rotation, translation and a uniform scale (angles kept).
    pub const CONGRUENT: Self = Self(0x40);
    /// Java3D `AFFINE`: the bottom row is (0, 0, 0, 1).
    pub const AFFINE: Self = Self(0x80);
    /// Java3D `NEGATIVE_DETERMINANT`.
    pub const NEGATIVE_DETERMINANT: Self = Self(0x100);

    /// Whether every bit of `other` is set.
    pub fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// Java3D `getBestType()`: the least general class set, in the order ZERO, IDENTITY, SCALE, TRANSLATION,
    /// ORTHOGONAL, RIGID, CONGRUENT, AFFINE, NEGATIVE_DETERMINANT.
    pub fn best(self) -> Self {
        [
            Self::ZERO,
            Self::IDENTITY,
            Self::SCALE,
            Self::TRANSLATION,
            Self::ORTHOGONAL,
            Self::RIGID,
            Self::CONGRUENT,
            Self::AFFINE,
            Self::NEGATIVE_DETERMINANT,
        ]
        .into_iter()
        .find(|c| self.contains(*c))
        .unwrap_or(Self::NONE)
    }

    /// Java3D's classification of a matrix (absolute tolerance 1e-5, relative 1e-4 for equal scales).
    pub(crate) fn classify(m: &DMat4) -> Self {
        let mut t = Self::NONE;
        let entry = |r: usize, c: usize| m.col(c)[r];
        let zero_translation = almost_zero(entry(0, 3)) && almost_zero(entry(1, 3)) && almost_zero(entry(2, 3));
        let rotate_zero =
            [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)].iter().all(|&(r, c)| almost_zero(entry(r, c)));
        let bottom = m.row(3);
        let affine = m.is_finite()
            && almost_zero(bottom.x)
            && almost_zero(bottom.y)
            && almost_zero(bottom.z)
            && almost_one(bottom.w);
        if affine {
            t = t | Self::AFFINE;
            let upper = DMat3::from_mat4(*m);
            if columns_orthogonal(&upper) && equal_column_lengths(&upper) {
                t = t | Self::CONGRUENT;
                let rigid = almost_one(upper.x_axis.length_squared());
                if rigid {
                    t = t | Self::RIGID;
                    if zero_translation {
                        t = t | Self::ORTHOGONAL;
                        if rotate_zero && entry(0, 0) > 0.0 && entry(1, 1) > 0.0 && entry(2, 2) > 0.0 {
                            t = t | Self::IDENTITY | Self::SCALE | Self::TRANSLATION;
                        }
                    } else if rotate_zero {
                        t = t | Self::TRANSLATION;
                    }
                } else if zero_translation && rotate_zero {
                    t = t | Self::SCALE;
                }
            }
        } else if almost_zero(bottom.x)
            && almost_zero(bottom.y)
            && almost_zero(bottom.z)
            && almost_zero(bottom.w)
            && zero_translation
            && rotate_zero
            && almost_zero(entry(0, 0))
            && almost_zero(entry(1, 1))
            && almost_zero(entry(2, 2))
        {
            t = t | Self::ZERO;
        }
        if m.determinant() < 0.0 {
            t = t | Self::NEGATIVE_DETERMINANT;
        }
        t
    }
}

impl BitOr for TransformType {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        Self(self.0 | rhs.0)
    }
}

impl BitAnd for TransformType {
    type Output = Self;
    fn bitand(self, rhs: Self) -> Self {
        Self(self.0 & rhs.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn ty(m: DMat4) -> u32 {
        TransformType::classify(&m).0
    }

    #[test]
    fn java3ds_bits_for_the_common_transforms() {
        // setIdentity: IDENTITY | SCALE | ORTHOGONAL | RIGID | CONGRUENT | AFFINE | TRANSLATION.
        assert_eq!(ty(DMat4::IDENTITY), 0x02 | 0x04 | 0x10 | 0x20 | 0x40 | 0x80 | 0x08);
        assert_eq!(ty(DMat4::from_rotation_y(0.3)), 0x10 | 0x20 | 0x40 | 0x80);
        assert_eq!(ty(DMat4::from_translation(DVec3::X)), 0x08 | 0x20 | 0x40 | 0x80);
        assert_eq!(ty(DMat4::from_scale(DVec3::splat(2.0))), 0x04 | 0x40 | 0x80);
        assert_eq!(ty(DMat4::from_scale(DVec3::new(1.0, 2.0, 3.0))), 0x80);
        assert_eq!(ty(DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0))), 0x10 | 0x20 | 0x40 | 0x80 | 0x100);
        assert_eq!(ty(DMat4::ZERO), 0x01);
        let mut projective = DMat4::IDENTITY;
        projective.z_axis.w = -1.0;
        assert_eq!(ty(projective), 0);
        assert_eq!(TransformType(ty(DMat4::IDENTITY)).best(), TransformType::IDENTITY);
        assert_eq!(TransformType(0x80 | 0x100).best(), TransformType::AFFINE);
    }
}
