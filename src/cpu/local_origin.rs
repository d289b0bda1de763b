//! References for the f64 path of [`crate::local_origin`]: the exact transforms in f64 and
//! the bound of what the device's f32 arithmetic on the offsets may add.

use glam::{DMat4, DQuat, DVec3};

/// M p in f64 (w = 1).
pub fn transform_point(m: &DMat4, p: DVec3) -> DVec3 {
    m.transform_point3(p)
}

/// q p q^-1 (+ t) in f64, for any non-zero q.
pub fn rotate(q: DQuat, p: DVec3, t: DVec3) -> DVec3 {
    q.normalize() * p + t
}

/// Per-component bound of a result of the f64 path for a point at offset `d` from its block's
/// origin `o`, under the transform with linear part `m` (upper 3x3) and translation `t`:
/// `4 eps sum_j |L_kj| |d_j|` for the offset's rounding to f32 (eps/2), the matrix's rounding
/// to f32 (eps/2) and the device's three-term dot (3 eps), plus the f64 rounding of
/// L o + t (`4 eps64 (sum_j |L_kj| |o_j| + |t_k|)`).
pub fn bound(m: &DMat4, d: DVec3, o: DVec3) -> DVec3 {
    let (c0, c1, c2) = (
        m.x_axis.truncate().abs(),
        m.y_axis.truncate().abs(),
        m.z_axis.truncate().abs(),
    );
    let offset = c0 * d.x.abs() + c1 * d.y.abs() + c2 * d.z.abs();
    let origin = c0 * o.x.abs() + c1 * o.y.abs() + c2 * o.z.abs() + m.w_axis.truncate().abs();
    offset * (4.0 * f64::from(f32::EPSILON)) + origin * (4.0 * f64::EPSILON) + DVec3::splat(1e-30)
}

/// Per-component bound of a result of the f64 rotation forms (`rotate_vectors_f64*`,
/// `transform_points_rigid_f64_each`) for a point at offset `d` from its block's origin `o`,
/// translated by `t`: the device's quaternion rotation (`16 eps |d|`,
/// [`crate::cpu::quat::bound::rotate`]) plus the offset's and the quaternion's rounding to f32,
/// plus the f64 rounding of q o q^-1 + t.
pub fn rotation_bound(d: DVec3, o: DVec3, t: DVec3) -> f64 {
    18.0 * f64::from(f32::EPSILON) * d.length() + 8.0 * f64::EPSILON * (o.length() + t.length()) + 1e-30
}
