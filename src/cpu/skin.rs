//! glam and f64 references for [`crate::skin`]: linear-blend and dual-quaternion skinning of
//! positions and normals, many instances at once, with the device's semantics and errors.

use crate::anim::skin::{check_influences, check_vertex};
use crate::anim::{JointIndices, SkinMethod, SkinOptions};
use crate::error::{check_len, Result};
use crate::ops::skin::skin_shape;
use glam::{DMat3, DMat4, DQuat, DVec3, DVec4, Mat4, Quat, Vec3, Vec4};
use rayon::prelude::*;

/// Weights divided by their sum; zero when they sum to zero (the vertex keeps its bind pose).
#[inline]
fn normalised(w: Vec4) -> Vec4 {
    let s = w.x + w.y + w.z + w.w;
    if s > 0.0 {
        w / s
    } else {
        Vec4::ZERO
    }
}

/// The weighted sum of a vertex's joint matrices (identity for zero weights).
#[inline]
fn blend(m: &[Mat4], idx: [u16; 4], w: Vec4) -> Mat4 {
    if w == Vec4::ZERO {
        return Mat4::IDENTITY;
    }
    m[usize::from(idx[0])] * w.x
        + m[usize::from(idx[1])] * w.y
        + m[usize::from(idx[2])] * w.z
        + m[usize::from(idx[3])] * w.w
}

/// n' = cofactor(B3) n with det's sign, renormalised: the inverse transpose's direction.
#[inline]
fn blend_normal(b: &Mat4, n: Vec3) -> Vec3 {
    let (x, y, z) = (b.x_axis.truncate(), b.y_axis.truncate(), b.z_axis.truncate());
    let yz = y.cross(z);
    let r = yz * n.x + z.cross(x) * n.y + x.cross(y) * n.z;
    (if x.dot(yz) < 0.0 { -r } else { r }).normalize()
}

/// Rotation quaternion, dual part and uniform scale of a joint matrix, as on the device.
#[inline]
fn to_dual_quat(m: &Mat4) -> (Vec4, Vec4, f32) {
    let s = (m.x_axis.truncate().length() + m.y_axis.truncate().length() + m.z_axis.truncate().length())
        * (1.0 / 3.0);
    let inv = if s > 0.0 { 1.0 / s } else { 1.0 };
    let r = |row: usize, col: usize| m.col(col)[row] * inv;
    let (m00, m01, m02) = (r(0, 0), r(0, 1), r(0, 2));
    let (m10, m11, m12) = (r(1, 0), r(1, 1), r(1, 2));
    let (m20, m21, m22) = (r(2, 0), r(2, 1), r(2, 2));
    let tr = m00 + m11 + m22;
    let mut q = Vec4::new(m21 - m12, m02 - m20, m10 - m01, 1.0 + tr);
    let mut best = tr;
    if m00 > best {
        q = Vec4::new(1.0 + m00 - m11 - m22, m01 + m10, m02 + m20, m21 - m12);
    }
    best = best.max(m00);
    if m11 > best {
        q = Vec4::new(m01 + m10, 1.0 - m00 + m11 - m22, m12 + m21, m02 - m20);
    }
    best = best.max(m11);
    if m22 > best {
        q = Vec4::new(m02 + m20, m12 + m21, 1.0 - m00 - m11 + m22, m10 - m01);
    }
    let real = q.normalize();
    let dual = Vec4::from(Quat::from_vec4(m.w_axis.truncate().extend(0.0)) * Quat::from_vec4(real)) * 0.5;
    (real, dual, s)
}

/// The blended unit dual quaternion and scale of one vertex (identity for zero weights).
#[inline]
fn blend_dual(m: &[Mat4], idx: [u16; 4], w: Vec4) -> (Quat, Vec4, f32) {
    if w == Vec4::ZERO {
        return (Quat::IDENTITY, Vec4::ZERO, 1.0);
    }
    let d: [(Vec4, Vec4, f32); 4] = idx.map(|j| to_dual_quat(&m[usize::from(j)]));
    let k = Vec4::new(
        w.x,
        if d[0].0.dot(d[1].0) < 0.0 { -w.y } else { w.y },
        if d[0].0.dot(d[2].0) < 0.0 { -w.z } else { w.z },
        if d[0].0.dot(d[3].0) < 0.0 { -w.w } else { w.w },
    );
    let real = d[0].0 * k.x + d[1].0 * k.y + d[2].0 * k.z + d[3].0 * k.w;
    let dual = d[0].1 * k.x + d[1].1 * k.y + d[2].1 * k.z + d[3].1 * k.w;
    let scale = w.dot(Vec4::new(d[0].2, d[1].2, d[2].2, d[3].2));
    let len = real.length();
    (Quat::from_vec4(real / len), dual / len, scale)
}

/// The rigid motion of a unit dual quaternion applied to `p`.
#[inline]
fn dual_apply(real: Quat, dual: Vec4, p: Vec3) -> Vec3 {
    let r = Vec3::new(real.x, real.y, real.z);
    let moved = p + 2.0 * r.cross(r.cross(p) + real.w * p);
    moved + 2.0 * (real.w * dual.truncate() - dual.w * r + r.cross(dual.truncate()))
}

/// One skinned vertex or normal.
#[inline]
pub(crate) fn skin_one(
    m: &[Mat4],
    idx: [u16; 4],
    w: Vec4,
    v: Vec3,
    method: SkinMethod,
    normal: bool,
) -> Vec3 {
    let w = normalised(w);
    match (method, normal) {
        (SkinMethod::Linear, false) => blend(m, idx, w).transform_point3(v),
        (SkinMethod::Linear, true) => blend_normal(&blend(m, idx, w), v),
        (SkinMethod::DualQuaternion, false) => {
            let (real, dual, s) = blend_dual(m, idx, w);
            dual_apply(real, dual, v * s)
        }
        (SkinMethod::DualQuaternion, true) => (blend_dual(m, idx, w).0 * v).normalize(),
    }
}

/// Host checks shared by every reference, in the device's order; the joint count. With
/// `parallel` the influences are checked on all cores (the lowest bad vertex is the one
/// reported, as on one thread).
fn checked(
    first: &'static str,
    data: &[Vec3],
    joint_indices: JointIndices<'_>,
    weights: &[Vec4],
    joint_matrices: &[Mat4],
    opts: SkinOptions,
    parallel: bool,
) -> Result<usize> {
    let (joints, _) = skin_shape(first, data.len(), joint_indices, weights, joint_matrices, opts)?;
    if parallel {
        let n = weights.len().min(joint_indices.len());
        let bad = (0..n)
            .into_par_iter()
            .with_min_len(1 << 14)
            .find_first(|&v| check_vertex(joint_indices.get(v), weights[v], joints, v).is_err());
        if let Some(v) = bad {
            check_vertex(joint_indices.get(v), weights[v], joints, v)?;
        }
    } else {
        check_influences(joint_indices, weights, joints)?;
    }
    Ok(joints)
}

/// The inputs of one skinning call.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    /// Positions or normals, and the argument name they came as.
    data: (&'static str, &'a [Vec3]),
    joint_indices: JointIndices<'a>,
    weights: &'a [Vec4],
    joint_matrices: &'a [Mat4],
    opts: SkinOptions,
}

/// Checks `x` and skins it into `out` (`instances * vertices` long), on one thread or in
/// parallel blocks of 4,096 vertices; the same results either way.
fn skin_into(x: Inputs<'_>, normal: bool, parallel: bool, out: &mut [Vec3]) -> Result<()> {
    let (name, data) = x.data;
    let joints = checked(
        name,
        data,
        x.joint_indices,
        x.weights,
        x.joint_matrices,
        x.opts,
        parallel,
    )?;
    check_len(
        "out",
        out.len(),
        "instances x vertices",
        data.len() * x.opts.instances,
    )?;
    let n = data.len();
    if n == 0 {
        return Ok(());
    }
    let one = |c: usize, v: usize| {
        let m = &x.joint_matrices[c * joints..(c + 1) * joints];
        skin_one(
            m,
            x.joint_indices.get(v),
            x.weights[v],
            data[v],
            x.opts.method,
            normal,
        )
    };
    const BLOCK: usize = 4096;
    if parallel {
        out.par_chunks_mut(n).enumerate().for_each(|(c, out)| {
            out.par_chunks_mut(BLOCK).enumerate().for_each(|(b, block)| {
                for (k, o) in block.iter_mut().enumerate() {
                    *o = one(c, b * BLOCK + k);
                }
            });
        });
    } else {
        for (c, out) in out.chunks_mut(n).enumerate() {
            for (v, o) in out.iter_mut().enumerate() {
                *o = one(c, v);
            }
        }
    }
    Ok(())
}

/// [`skin_into`] into a new vector.
fn skinned(x: Inputs<'_>, normal: bool, parallel: bool) -> Result<Vec<Vec3>> {
    let mut out = vec![Vec3::ZERO; x.data.1.len() * x.opts.instances];
    skin_into(x, normal, parallel, &mut out)?;
    Ok(out)
}

fn positions<'a>(
    bind_positions: &'a [Vec3],
    joint_indices: JointIndices<'a>,
    weights: &'a [Vec4],
    joint_matrices: &'a [Mat4],
    opts: SkinOptions,
) -> Inputs<'a> {
    Inputs {
        data: ("bind_positions", bind_positions),
        joint_indices,
        weights,
        joint_matrices,
        opts,
    }
}

/// Skinned positions, glam on one thread: `out[c * vertices + v]` (see [`crate::skin`]).
pub fn skin_points(
    bind_positions: &[Vec3],
    joint_indices: JointIndices<'_>,
    weights: &[Vec4],
    joint_matrices: &[Mat4],
    opts: SkinOptions,
) -> Result<Vec<Vec3>> {
    skinned(
        positions(bind_positions, joint_indices, weights, joint_matrices, opts),
        false,
        false,
    )
}

/// [`skin_points`] into `out` (`instances * vertices` long).
pub fn skin_points_into(
    bind_positions: &[Vec3],
    joint_indices: JointIndices<'_>,
    weights: &[Vec4],
    joint_matrices: &[Mat4],
    opts: SkinOptions,
    out: &mut [Vec3],
) -> Result<()> {
    let x = positions(bind_positions, joint_indices, weights, joint_matrices, opts);
    skin_into(x, false, false, out)
}

/// Skinned normals, glam on one thread.
pub fn skin_normals(
    bind_normals: &[Vec3],
    joint_indices: JointIndices<'_>,
    weights: &[Vec4],
    joint_matrices: &[Mat4],
    opts: SkinOptions,
) -> Result<Vec<Vec3>> {
    let x = Inputs {
        data: ("bind_normals", bind_normals),
        ..positions(bind_normals, joint_indices, weights, joint_matrices, opts)
    };
    skinned(x, true, false)
}

/// The same on all cores (rayon, blocks of vertices); identical results.
pub mod par {
    use super::*;

    /// [`super::skin_points`] on all cores.
    pub fn skin_points(
        bind_positions: &[Vec3],
        joint_indices: JointIndices<'_>,
        weights: &[Vec4],
        joint_matrices: &[Mat4],
        opts: SkinOptions,
    ) -> Result<Vec<Vec3>> {
        skinned(
            positions(bind_positions, joint_indices, weights, joint_matrices, opts),
            false,
            true,
        )
    }

    /// [`super::skin_points_into`] on all cores.
    pub fn skin_points_into(
        bind_positions: &[Vec3],
        joint_indices: JointIndices<'_>,
        weights: &[Vec4],
        joint_matrices: &[Mat4],
        opts: SkinOptions,
        out: &mut [Vec3],
    ) -> Result<()> {
        let x = positions(bind_positions, joint_indices, weights, joint_matrices, opts);
        skin_into(x, false, true, out)
    }
}

/// f64 references: the same blending in f64 on the f32 inputs, with independent formulas (the
/// inverse transpose for normals, glam's `DQuat::from_mat3` for dual quaternions).
pub mod exact {
    use super::*;

    fn weights64(w: Vec4) -> DVec4 {
        let w = w.as_dvec4();
        let s = w.x + w.y + w.z + w.w;
        if s > 0.0 {
            w / s
        } else {
            DVec4::ZERO
        }
    }

    fn blend64(m: &[DMat4], idx: [u16; 4], w: DVec4) -> DMat4 {
        if w == DVec4::ZERO {
            return DMat4::IDENTITY;
        }
        (0..4).fold(DMat4::ZERO, |acc, k| acc + m[usize::from(idx[k])] * w[k])
    }

    fn dual64(m: &DMat4) -> (DQuat, DVec3, f64) {
        let m = *m;
        let m3 = DMat3::from_mat4(m);
        let s = (m3.x_axis.length() + m3.y_axis.length() + m3.z_axis.length()) / 3.0;
        (
            DQuat::from_mat3(&(m3 * (1.0 / s))).normalize(),
            m.w_axis.truncate(),
            s,
        )
    }

    /// One skinned vertex (or normal) in f64, with f64 joint matrices.
    pub fn skin_vertex(
        m: &[DMat4],
        idx: [u16; 4],
        w: Vec4,
        v: Vec3,
        method: SkinMethod,
        normal: bool,
    ) -> DVec3 {
        let w = weights64(w);
        let v = v.as_dvec3();
        match method {
            SkinMethod::Linear => {
                let b = blend64(m, idx, w);
                if normal {
                    (DMat3::from_mat4(b).inverse().transpose() * v).normalize()
                } else {
                    b.transform_point3(v)
                }
            }
            SkinMethod::DualQuaternion => {
                if w == DVec4::ZERO {
                    return if normal { v.normalize() } else { v };
                }
                let d: Vec<(DQuat, DVec3, f64)> = idx.iter().map(|j| dual64(&m[usize::from(*j)])).collect();
                let mut real = DVec4::ZERO;
                let mut dual = DVec4::ZERO;
                let mut scale = 0.0;
                for k in 0..4 {
                    let (q, t, s) = d[k];
                    let sign = if DVec4::from(d[0].0).dot(DVec4::from(q)) < 0.0 {
                        -1.0
                    } else {
                        1.0
                    };
                    // Dual part 0.5 t q of the rigid motion (q, t).
                    let dq = DQuat::from_xyzw(t.x, t.y, t.z, 0.0) * q * 0.5;
                    real += DVec4::from(q) * (w[k] * sign);
                    dual += DVec4::from(dq) * (w[k] * sign);
                    scale += w[k] * s;
                }
                let len = real.length();
                let (real, dual) = (DQuat::from_vec4(real / len), DQuat::from_vec4(dual / len));
                if normal {
                    return (real * v).normalize();
                }
                // t = 2 dual conj(real), the vector part.
                let t = dual * real.conjugate() * 2.0;
                real * (v * scale) + DVec3::new(t.x, t.y, t.z)
            }
        }
    }

    /// f64 skinned positions (or normals with `normal`), `[c * vertices + v]`, after the same
    /// checks as [`super::skin_points`].
    pub fn skin(
        data: &[Vec3],
        joint_indices: JointIndices<'_>,
        weights: &[Vec4],
        joint_matrices: &[Mat4],
        opts: SkinOptions,
        normal: bool,
    ) -> Result<Vec<DVec3>> {
        let joints = checked(
            "bind_positions",
            data,
            joint_indices,
            weights,
            joint_matrices,
            opts,
            false,
        )?;
        let mut out = Vec::with_capacity(data.len() * opts.instances);
        for c in 0..opts.instances {
            let m: Vec<DMat4> = joint_matrices[c * joints..(c + 1) * joints]
                .iter()
                .map(Mat4::as_dmat4)
                .collect();
            let m = &m[..];
            for v in 0..data.len() {
                check_vertex(joint_indices.get(v), weights[v], joints, v)?;
                out.push(skin_vertex(
                    m,
                    joint_indices.get(v),
                    weights[v],
                    data[v],
                    opts.method,
                    normal,
                ));
            }
        }
        Ok(out)
    }
}
