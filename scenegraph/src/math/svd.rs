//! The scale–rotation factoring of a transform's upper 3×3, as Java3D's `Transform3D` does it: fast paths for
//! congruent and orthogonal matrices, a singular value decomposition otherwise.

use glam::{DMat3, DVec3};

/// Java3D's absolute tolerance (`EPSILON_ABSOLUTE`) of its classification tests.
pub(crate) const EPSILON_ABSOLUTE: f64 = 1.0e-5;
/// Java3D's `EPSILON` and `EPSILON_RELATIVE` of `almostEqual`.
const EPSILON: f64 = 1.0e-10;
const EPSILON_RELATIVE: f64 = 1.0e-4;
/// Java3D's threshold under which its Givens rotations treat an entry as zero (squared values).
const GIVENS_EPS: f64 = 1.110223024e-16;

pub(crate) fn almost_zero(a: f64) -> bool {
    a < EPSILON_ABSOLUTE && a > -EPSILON_ABSOLUTE
}

pub(crate) fn almost_one(a: f64) -> bool {
    a < 1.0 + EPSILON_ABSOLUTE && a > 1.0 - EPSILON_ABSOLUTE
}

/// Java3D's `almostEqual`: within 1e-10 absolutely or 1e-4 relatively.
pub(crate) fn almost_equal(a: f64, b: f64) -> bool {
    let diff = a - b;
    if diff.abs() < EPSILON {
        return true;
    }
    if diff >= 0.0 {
        if b > 0.0 || a > -b { diff < EPSILON_RELATIVE * a } else { diff < -EPSILON_RELATIVE * b }
    } else if b < 0.0 || -a > b {
        diff > EPSILON_RELATIVE * a
    } else {
        diff > -EPSILON_RELATIVE * b
    }
}

/// Whether the columns are pairwise orthogonal (Java3D's `isOrtho`, absolute tolerance).
pub(crate) fn columns_orthogonal(m: &DMat3) -> bool {
    almost_zero(m.x_axis.dot(m.z_axis)) && almost_zero(m.x_axis.dot(m.y_axis)) && almost_zero(m.y_axis.dot(m.z_axis))
}

/// Whether the three columns have equal squared lengths (Java3D's congruence test, after the orthogonality one).
pub(crate) fn equal_column_lengths(m: &DMat3) -> bool {
    let s0 = m.x_axis.length_squared();
    almost_equal(s0, m.y_axis.length_squared()) && almost_equal(m.z_axis.length_squared(), s0)
}

/// The factoring `m ≈ rotation · diag(scale)` Java3D's `getScale`, `setScale`, `setRotation` and `normalize` use.
/// `force_svd` (normalize) skips the fast paths.
pub(crate) fn scale_rotation(m: &DMat3, force_svd: bool) -> (DVec3, DMat3) {
    if !force_svd && columns_orthogonal(m) {
        let lengths = DVec3::new(m.x_axis.length(), m.y_axis.length(), m.z_axis.length());
        if equal_column_lengths(m) {
            // Congruent: one scale, the length of the first column.
            let s = lengths.x;
            if s != 0.0 {
                return (DVec3::splat(s), *m * (1.0 / s));
            }
        } else if lengths.cmpne(DVec3::ZERO).all() {
            let r = DMat3::from_cols(m.x_axis / lengths.x, m.y_axis / lengths.y, m.z_axis / lengths.z);
            return (lengths, r);
        }
    }
    svd_scale_rotation(m)
}

/// The singular values of `m`, ordered to the axes by Java3D's rule, and the orthogonal polar factor `U·Vᵀ`.
///
/// Java3D pairs the singular values with the axes by rank: axis k gets the value whose rank among the singular
/// values equals the rank of row k of the bidiagonal form its Givens rotations reach (the same rotations, in the
/// same order, are applied here). Equal singular values keep the decomposition's order.
fn svd_scale_rotation(m: &DMat3) -> (DVec3, DMat3) {
    let (u, sigma, v) = jacobi_svd(m);
    let rotation = u * v.transpose();
    let mut sorted = [sigma.x, sigma.y, sigma.z];
    sorted.sort_by(|a, b| b.total_cmp(a));
    if almost_equal(sorted[0], sorted[1]) && almost_equal(sorted[1], sorted[2]) {
        return (sigma, rotation);
    }
    let rows = bidiagonal_row_norms(m);
    let rank = |k: usize| (0..3).filter(|&j| rows[j] > rows[k] || (rows[j] == rows[k] && j < k)).count();
    (DVec3::new(sorted[rank(0)], sorted[rank(1)], sorted[rank(2)]), rotation)
}

/// Squared row norms of the bidiagonal form B = G·m that Java3D's sequence of row rotations reaches (column rotations
/// do not change row norms): rows 0–1 to clear m₁₀, rows 0–2 to clear m₂₀, then rows 1–2 to clear the (1, 2) entry
/// left below the superdiagonal after the column rotation.
fn bidiagonal_row_norms(m: &DMat3) -> [f64; 3] {
    let mut r = [m.row(0), m.row(1), m.row(2)];
    let rotate_rows = |r: &mut [DVec3; 3], i: usize, j: usize, col: usize| {
        let (a, b) = (r[i][col], r[j][col]);
        if b * b < GIVENS_EPS {
            return;
        }
        if a * a < GIVENS_EPS {
            let old = r[i];
            r[i] = r[j];
            r[j] = -old;
            return;
        }
        let g = 1.0 / (a * a + b * b).sqrt();
        let (c, s) = (a * g, b * g);
        let (ri, rj) = (r[i], r[j]);
        r[i] = ri * c + rj * s;
        r[j] = rj * c - ri * s;
    };
    rotate_rows(&mut r, 0, 1, 0);
    rotate_rows(&mut r, 0, 2, 0);
    // The column rotation that clears B₀₂ mixes columns 1 and 2; apply it so the last row rotation sees its inputs.
    let (p, q) = (r[0].y, r[0].z);
    if q * q >= GIVENS_EPS {
        let (c, s) = if p * p < GIVENS_EPS {
            (0.0, 1.0)
        } else {
            let g = 1.0 / (p * p + q * q).sqrt();
            (p * g, q * g)
        };
        for row in &mut r {
            let (y, z) = (row.y, row.z);
            row.y = c * y + s * z;
            row.z = c * z - s * y;
        }
    }
    rotate_rows(&mut r, 1, 2, 1);
    [r[0].length_squared(), r[1].length_squared(), r[2].length_squared()]
}

/// One-sided Jacobi SVD: `m = u · diag(sigma) · vᵀ`, `u` and `v` orthogonal, `sigma ≥ 0`.
fn jacobi_svd(m: &DMat3) -> (DMat3, DVec3, DMat3) {
    let mut a = [m.x_axis, m.y_axis, m.z_axis];
    let mut v = [DVec3::X, DVec3::Y, DVec3::Z];
    for _sweep in 0..60 {
        let mut rotated = false;
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let alpha = a[i].length_squared();
            let beta = a[j].length_squared();
            let gamma = a[i].dot(a[j]);
            if gamma == 0.0 || gamma.abs() <= 1e-15 * (alpha * beta).sqrt() {
                continue;
            }
            rotated = true;
            let zeta = (beta - alpha) / (2.0 * gamma);
            let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
            let c = 1.0 / (1.0 + t * t).sqrt();
            let s = c * t;
            let (ai, aj) = (a[i], a[j]);
            a[i] = ai * c - aj * s;
            a[j] = ai * s + aj * c;
            let (vi, vj) = (v[i], v[j]);
            v[i] = vi * c - vj * s;
            v[j] = vi * s + vj * c;
        }
        if !rotated {
            break;
        }
    }
    let sigma = DVec3::new(a[0].length(), a[1].length(), a[2].length());
    let scale_max = sigma.max_element();
    // Orthonormal left vectors; the columns of a (near-)zero singular value are completed by cross products.
    let mut u = [DVec3::ZERO; 3];
    let mut known = [false; 3];
    for k in 0..3 {
        if sigma[k] > 1e-14 * scale_max && sigma[k] > 0.0 {
            u[k] = a[k] / sigma[k];
            known[k] = true;
        }
    }
    let count = known.iter().filter(|k| **k).count();
    match count {
        3 => {}
        2 => {
            let k = known.iter().position(|k| !k).unwrap_or(2);
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            u[k] = u[i].cross(u[j]).normalize_or(DVec3::Z);
        }
        1 => {
            let i = known.iter().position(|k| *k).unwrap_or(0);
            let other = u[i].any_orthonormal_vector();
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            u[j] = other;
            u[k] = u[i].cross(other);
        }
        _ => u = [DVec3::X, DVec3::Y, DVec3::Z],
    }
    (DMat3::from_cols(u[0], u[1], u[2]), sigma, DMat3::from_cols(v[0], v[1], v[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m3(rows: [[f64; 3]; 3]) -> DMat3 {
        DMat3::from_cols_array_2d(&rows).transpose()
    }

    #[test]
    fn singular_values_and_polar_factor_rebuild_the_matrix() {
        let m = m3([[1.0, 2.0, 3.0], [0.5, -4.0, 1.0], [2.0, 0.25, -1.5]]);
        let (u, s, v) = jacobi_svd(&m);
        let back = u * DMat3::from_diagonal(s) * v.transpose();
        assert!(back.abs_diff_eq(m, 1e-12), "{back:?}");
        assert!((u.transpose() * u).abs_diff_eq(DMat3::IDENTITY, 1e-12));
        // The singular values are the roots of the eigenvalues of mᵀm: their squares sum to the Frobenius norm².
        let frob: f64 = m.to_cols_array().iter().map(|x| x * x).sum();
        assert!((s.length_squared() - frob).abs() < 1e-10);
        let (_, r) = svd_scale_rotation(&m);
        assert!((r.transpose() * r).abs_diff_eq(DMat3::IDENTITY, 1e-12));
    }

    #[test]
    fn a_shear_factors_into_its_polar_rotation() {
        // [[1, a], [0, 1]]: singular values φ-like, the polar rotation by atan(a / 2).
        let a = 2.0 / 3.0;
        let m = m3([[1.0, a, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        let (s, r) = scale_rotation(&m, false);
        let theta = (a / 2.0f64).atan();
        assert!((r.col(1).x - theta.sin()).abs() < 1e-12, "m01 = {}", r.col(1).x);
        assert!((r.col(0).x - theta.cos()).abs() < 1e-12);
        let big = (a + (a * a + 4.0).sqrt()) / 2.0;
        assert!((s.max_element() - big).abs() < 1e-12);
        assert!((s.x * s.y * s.z - 1.0).abs() < 1e-12, "the determinant is kept");
    }

    #[test]
    fn fast_paths_give_column_lengths() {
        let m = DMat3::from_rotation_y(0.4) * DMat3::from_diagonal(DVec3::new(1.0, 2.0, 3.0));
        let (s, r) = scale_rotation(&m, false);
        assert!(s.abs_diff_eq(DVec3::new(1.0, 2.0, 3.0), 1e-12));
        assert!(r.abs_diff_eq(DMat3::from_rotation_y(0.4), 1e-12));
        // The forced SVD (normalize) pairs the same values with the same axes.
        let (s, r) = scale_rotation(&m, true);
        assert!(s.abs_diff_eq(DVec3::new(1.0, 2.0, 3.0), 1e-12), "{s:?}");
        assert!(r.abs_diff_eq(DMat3::from_rotation_y(0.4), 1e-12));
        let z = DMat3::from_rotation_z(std::f64::consts::FRAC_PI_2) * DMat3::from_diagonal(DVec3::new(1.0, 2.0, 3.0));
        let (s, _) = scale_rotation(&z, true);
        assert!(s.abs_diff_eq(DVec3::new(1.0, 2.0, 3.0), 1e-12), "{s:?}");
    }

    #[test]
    fn singular_matrices_still_give_an_orthogonal_factor() {
        for m in [DMat3::ZERO, DMat3::from_diagonal(DVec3::new(1.0, 0.0, 2.0)), m3([[1.0, 1.0, 1.0]; 3])] {
            let (s, r) = scale_rotation(&m, true);
            assert!(s.is_finite() && r.is_finite());
            assert!((r.transpose() * r).abs_diff_eq(DMat3::IDENTITY, 1e-9), "{m:?}");
        }
        assert!(almost_equal(1.0, 1.00005) && !almost_equal(1.0, 1.001) && almost_equal(-3.0, -3.0001));
    }
}
