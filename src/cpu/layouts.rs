//! glam references for the uniform transforms on 16-byte items and on columns, with the same
//! checks and semantics as the device (the fourth float of a 16-byte item is kept).

use crate::affine::{check_affine, normal_matrix};
use crate::error::{check_len, Result};
use crate::quat::unit_quat;
use glam::{Mat4, Quat, Vec3, Vec3A};

/// `f(xyz)` with the item's fourth float kept.
fn keep_w(p: Vec3A, f: impl Fn(Vec3) -> Vec3) -> Vec3A {
    let w = bytemuck::cast::<Vec3A, [f32; 4]>(p)[3];
    let r = f(Vec3::from(p));
    bytemuck::cast([r.x, r.y, r.z, w])
}

/// p' = M p (w = 1) on 16-byte items.
pub fn transform_points_a(m: &Mat4, p: &[Vec3A]) -> Result<Vec<Vec3A>> {
    check_affine(m, "m", None)?;
    Ok(p.iter().map(|p| keep_w(*p, |v| m.transform_point3(v))).collect())
}

/// v' = M v (w = 0) on 16-byte items.
pub fn transform_vectors_a(m: &Mat4, v: &[Vec3A]) -> Result<Vec<Vec3A>> {
    check_affine(m, "m", None)?;
    Ok(v.iter().map(|p| keep_w(*p, |v| m.transform_vector3(v))).collect())
}

/// n' = (M3^-1)^T n on 16-byte items.
pub fn transform_normals_a(m: &Mat4, n: &[Vec3A]) -> Result<Vec<Vec3A>> {
    let nm = normal_matrix(m)?;
    Ok(n.iter()
        .map(|p| keep_w(*p, |v| nm.transform_vector3(v)))
        .collect())
}

/// v' = q v q^-1 on 16-byte items.
pub fn rotate_vectors_a(q: Quat, v: &[Vec3A]) -> Result<Vec<Vec3A>> {
    let q = unit_quat(q, "q", None)?;
    Ok(v.iter().map(|p| keep_w(*p, |v| q * v)).collect())
}

fn columns(xs: &[f32], ys: &[f32], zs: &[f32], f: impl Fn(Vec3) -> Vec3) -> Result<[Vec<f32>; 3]> {
    check_len("ys", ys.len(), "xs", xs.len())?;
    check_len("zs", zs.len(), "xs", xs.len())?;
    let mut out = [
        Vec::with_capacity(xs.len()),
        Vec::with_capacity(xs.len()),
        Vec::with_capacity(xs.len()),
    ];
    for i in 0..xs.len() {
        let r = f(Vec3::new(xs[i], ys[i], zs[i]));
        out[0].push(r.x);
        out[1].push(r.y);
        out[2].push(r.z);
    }
    Ok(out)
}

/// p' = M p (w = 1) on columns.
pub fn transform_points_soa(m: &Mat4, xs: &[f32], ys: &[f32], zs: &[f32]) -> Result<[Vec<f32>; 3]> {
    check_affine(m, "m", None)?;
    columns(xs, ys, zs, |v| m.transform_point3(v))
}

/// v' = M v (w = 0) on columns.
pub fn transform_vectors_soa(m: &Mat4, xs: &[f32], ys: &[f32], zs: &[f32]) -> Result<[Vec<f32>; 3]> {
    check_affine(m, "m", None)?;
    columns(xs, ys, zs, |v| m.transform_vector3(v))
}

/// n' = (M3^-1)^T n on columns.
pub fn transform_normals_soa(m: &Mat4, xs: &[f32], ys: &[f32], zs: &[f32]) -> Result<[Vec<f32>; 3]> {
    let nm = normal_matrix(m)?;
    columns(xs, ys, zs, |v| nm.transform_vector3(v))
}

/// v' = q v q^-1 on columns.
pub fn rotate_vectors_soa(q: Quat, xs: &[f32], ys: &[f32], zs: &[f32]) -> Result<[Vec<f32>; 3]> {
    let q = unit_quat(q, "q", None)?;
    columns(xs, ys, zs, |v| q * v)
}
