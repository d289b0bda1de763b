//! Skinning inputs shared by the skinning tests: random meshes with 0 to 4 influences per
//! vertex, random joint matrices, and the condition number that bounds a skinned normal's
//! error.
#![allow(dead_code)]

use crate::common::*;
use glam::{DMat3, DVec4, Mat4, Vec3, Vec4};
use rand::Rng;

/// A mesh of `n` vertices over `joints` joints: influence counts cycle through 0 to 4, weights
/// are random (not normalised), unused slots have weight 0 and index 0.
pub fn mesh(seed: u64, n: usize, joints: usize) -> (Vec<Vec3>, Vec<Vec3>, Vec<[u16; 4]>, Vec<Vec4>) {
    let mut r = rng(seed);
    let p = random_points(seed, n, 2.0);
    let normals: Vec<Vec3> = random_points(seed + 1, n, 1.0)
        .into_iter()
        .map(|v| (v + Vec3::new(0.0, 0.0, 1.5)).normalize())
        .collect();
    let mut idx = Vec::with_capacity(n);
    let mut w = Vec::with_capacity(n);
    for v in 0..n {
        let k = v % 5;
        let mut i = [0u16; 4];
        let mut ws = [0.0f32; 4];
        for s in 0..k {
            i[s] = r.gen_range(0..joints as u16);
            ws[s] = r.gen_range(0.05..2.0);
        }
        idx.push(i);
        w.push(Vec4::from(ws));
    }
    (p, normals, idx, w)
}

/// Joint matrices: rotations and translations, with uniform scale for dual quaternions and
/// non-uniform scale for linear blending.
pub fn joint_matrices(seed: u64, n: usize, rigid: bool) -> Vec<Mat4> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let s = if rigid {
                Vec3::splat(r.gen_range(0.8..1.2))
            } else {
                Vec3::new(
                    r.gen_range(0.5..2.0),
                    r.gen_range(0.5..2.0),
                    r.gen_range(0.5..2.0),
                )
            };
            let t = Vec3::new(
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
            );
            Mat4::from_scale_rotation_translation(s, random_quat(&mut r), t)
        })
        .collect()
}

/// Condition number (Frobenius) of the blended 3x3 of one vertex, in f64.
pub fn condition(m: &[Mat4], idx: [u16; 4], w: Vec4) -> f64 {
    let w = w.as_dvec4();
    let s = w.x + w.y + w.z + w.w;
    if s <= 0.0 {
        return 1.0;
    }
    let w: DVec4 = w / s;
    let b = (0..4).fold(DMat3::ZERO, |acc, j| {
        acc + DMat3::from_mat4(m[usize::from(idx[j])].as_dmat4()) * w[j]
    });
    let f = |m: DMat3| m.to_cols_array().iter().map(|x| x * x).sum::<f64>().sqrt();
    (f(b) * f(b.inverse()) / 3.0).max(1.0)
}
