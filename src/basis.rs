//! Change of basis between a child frame and its parent, as the row-vector text the README
//! cites writes it.
//!
//! A child frame C is given in its parent P by its axes i, j, k and its origin t, all in
//! parent coordinates. The text's M_C->P has the rows [i 0], [j 0], [k 0], [t 1] and maps
//! child coordinates to parent coordinates as p_P = p_C M_C->P (row vectors). In glam's
//! column-vector convention (p_P = M p_C) the same matrix has i, j, k and t as its columns,
//! and since a row-vector matrix typed row by row is byte-identical to glam's column-major
//! `Mat4` (see [`crate::row_vector`]), [`child_to_parent`] returns exactly the text's 16
//! numbers in the text's order. [`parent_to_child`] is its inverse, M_P->C.

use crate::error::{Error, Result};
use glam::{DMat3, Mat4, Vec3};

/// Largest deviation from orthonormality (|i·i - 1|, |i·j|, ...) for which
/// [`parent_to_child`] inverts by transposing.
pub const ORTHONORMAL_TOLERANCE: f32 = 1e-6;

/// M_C->P: child coordinates to parent coordinates, p_P = M p_C, for a child frame with axes
/// `i`, `j`, `k` and origin `t` in parent coordinates. The columns are (i, 0), (j, 0), (k, 0)
/// and (t, 1); the text's rows, byte for byte. Any axes are accepted (non-orthogonal,
/// scaled, left-handed); only [`parent_to_child`] needs them independent.
pub fn child_to_parent(i: Vec3, j: Vec3, k: Vec3, t: Vec3) -> Mat4 {
    Mat4::from_cols(i.extend(0.0), j.extend(0.0), k.extend(0.0), t.extend(1.0))
}

/// Whether `i`, `j`, `k` are orthonormal within [`ORTHONORMAL_TOLERANCE`] (unit length,
/// pairwise perpendicular; right- or left-handed).
pub fn is_orthonormal(i: Vec3, j: Vec3, k: Vec3) -> bool {
    let (i, j, k) = (i.as_dvec3(), j.as_dvec3(), k.as_dvec3());
    let tol = f64::from(ORTHONORMAL_TOLERANCE);
    [
        i.dot(i) - 1.0,
        j.dot(j) - 1.0,
        k.dot(k) - 1.0,
        i.dot(j),
        j.dot(k),
        k.dot(i),
    ]
    .iter()
    .all(|d| d.abs() <= tol)
}

/// M_P->C, the inverse of [`child_to_parent`]: parent coordinates to child coordinates.
///
/// Orthonormal axes (see [`is_orthonormal`]) are inverted by transposing: the rows are i, j,
/// k and the translation is -(i·t, j·t, k·t). Other axes go through the general inverse of
/// the 3x3, computed in f64. Non-finite input, or axes that are linearly dependent (|det| at
/// most 1e-7 times |i||j||k|, too close to singular for f32 to invert), are
/// `Error::InvalidInput` naming `i, j, k` (or `t`).
pub fn parent_to_child(i: Vec3, j: Vec3, k: Vec3, t: Vec3) -> Result<Mat4> {
    if !(i.is_finite() && j.is_finite() && k.is_finite()) {
        return Err(Error::invalid(
            "i, j, k",
            None,
            "a basis vector has a NaN or infinite component",
        ));
    }
    if !t.is_finite() {
        return Err(Error::invalid(
            "t",
            None,
            "the origin has a NaN or infinite component",
        ));
    }
    if is_orthonormal(i, j, k) {
        let r = glam::Mat3::from_cols(i, j, k).transpose();
        return Ok(Mat4::from_cols(
            r.x_axis.extend(0.0),
            r.y_axis.extend(0.0),
            r.z_axis.extend(0.0),
            (-(r * t)).extend(1.0),
        ));
    }
    let m = DMat3::from_cols(i.as_dvec3(), j.as_dvec3(), k.as_dvec3());
    let det = m.determinant();
    let scale = i.as_dvec3().length() * j.as_dvec3().length() * k.as_dvec3().length();
    if scale == 0.0 || det.abs() <= 1e-7 * scale {
        return Err(Error::invalid(
            "i, j, k",
            None,
            format!("the basis vectors are linearly dependent (det {det:e}): the frame has no inverse"),
        ));
    }
    let inv = m.inverse();
    let tr = -(inv * t.as_dvec3());
    let out = Mat4::from_cols(
        inv.x_axis.as_vec3().extend(0.0),
        inv.y_axis.as_vec3().extend(0.0),
        inv.z_axis.as_vec3().extend(0.0),
        tr.as_vec3().extend(1.0),
    );
    if !out.is_finite() {
        return Err(Error::invalid("i, j, k", None, "the inverse overflows f32"));
    }
    Ok(out)
}
