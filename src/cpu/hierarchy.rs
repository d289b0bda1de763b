//! glam and f64 references for [`crate::hierarchy`]: local joint transforms to model space.
//!
//! Same semantics and errors as the device: `locals[pose * joints + j]`, caller's joint order,
//! `model[j] = model[parent(j)] * local[j]`.

use crate::affine::check_affine;
use crate::anim::{Skeleton, Trs};
use crate::error::{Error, Result};
use crate::ops::hierarchy::check_poses;
use crate::quat::unit_quat;
use glam::{DMat4, Mat4};
use rayon::prelude::*;

/// Checks every local matrix (finite, affine), naming `locals` and the element.
fn check_matrices(skeleton: &Skeleton, locals: &[Mat4]) -> Result<()> {
    check_poses("locals", locals.len(), skeleton.len())?;
    for (i, m) in locals.iter().enumerate() {
        check_affine(m, "locals", Some(i))?;
    }
    Ok(())
}

/// The matrices of TRS locals, each checked (finite, non-zero rotation).
pub(crate) fn trs_matrices(skeleton: &Skeleton, locals: &[Trs]) -> Result<Vec<Mat4>> {
    check_poses("locals", locals.len(), skeleton.len())?;
    locals
        .iter()
        .enumerate()
        .map(|(i, t)| {
            if !t.translation.is_finite() || !t.scale.is_finite() {
                return Err(Error::invalid(
                    "locals",
                    Some(i),
                    "local transform has a NaN or infinite component",
                ));
            }
            let r = unit_quat(t.rotation, "locals", Some(i))?;
            Ok(Mat4::from_scale_rotation_translation(t.scale, r, t.translation))
        })
        .collect()
}

/// Composes one pose in place: `pose[j] = pose[parent(j)] * pose[j]` in composition order.
fn compose_pose(skeleton: &Skeleton, pose: &mut [Mat4]) {
    for &j in skeleton.order() {
        let j = j as usize;
        if let Some(p) = skeleton.parent(j) {
            pose[j] = pose[p] * pose[j];
        }
    }
}

/// Composes every pose of `poses` in place, on one thread.
pub(crate) fn compose_poses(skeleton: &Skeleton, poses: &mut [Mat4]) {
    for pose in poses.chunks_mut(skeleton.len().max(1)) {
        compose_pose(skeleton, pose);
    }
}

/// Model-space matrices of every pose, glam on one thread.
pub fn local_to_model(skeleton: &Skeleton, locals: &[Mat4]) -> Result<Vec<Mat4>> {
    check_matrices(skeleton, locals)?;
    let mut out = locals.to_vec();
    compose_poses(skeleton, &mut out);
    Ok(out)
}

/// [`local_to_model`] from TRS locals.
pub fn local_to_model_trs(skeleton: &Skeleton, locals: &[Trs]) -> Result<Vec<Mat4>> {
    let mut out = trs_matrices(skeleton, locals)?;
    compose_poses(skeleton, &mut out);
    Ok(out)
}

/// The same on all cores (rayon, by blocks of poses); identical results.
pub mod par {
    use super::*;

    /// Joints per parallel task: about 4,096, in whole poses.
    fn per_task(skeleton: &Skeleton) -> usize {
        let n = skeleton.len().max(1);
        (4096 / n).max(1) * n
    }

    /// [`super::local_to_model`] on all cores: each task checks, copies and composes its own
    /// block of poses (the output's pages are first touched there too), and the lowest bad
    /// index is the one reported, as on one thread.
    pub fn local_to_model(skeleton: &Skeleton, locals: &[Mat4]) -> Result<Vec<Mat4>> {
        check_poses("locals", locals.len(), skeleton.len())?;
        let per_task = per_task(skeleton);
        let n = skeleton.len().max(1);
        let mut out: Vec<Mat4> = bytemuck::zeroed_vec(locals.len());
        let bad = out
            .par_chunks_mut(per_task)
            .zip(locals.par_chunks(per_task))
            .enumerate()
            .filter_map(|(b, (block, src))| {
                for (i, m) in src.iter().enumerate() {
                    if let Err(e) = check_affine(m, "locals", Some(b * per_task + i)) {
                        return Some((b * per_task + i, e));
                    }
                }
                block.copy_from_slice(src);
                for pose in block.chunks_mut(n) {
                    compose_pose(skeleton, pose);
                }
                None
            })
            .min_by_key(|(i, _)| *i);
        match bad {
            Some((_, e)) => Err(e),
            None => Ok(out),
        }
    }

    /// Composes every pose of `poses` in place, in parallel.
    pub(crate) fn compose_all(skeleton: &Skeleton, poses: &mut [Mat4]) {
        let n = skeleton.len().max(1);
        poses.par_chunks_mut(per_task(skeleton)).for_each(|block| {
            for pose in block.chunks_mut(n) {
                compose_pose(skeleton, pose);
            }
        });
    }
}

/// f64 reference: the same composition in f64 on the f32 locals (checked as above).
pub fn local_to_model_f64(skeleton: &Skeleton, locals: &[Mat4]) -> Result<Vec<DMat4>> {
    check_matrices(skeleton, locals)?;
    Ok(compose_f64(skeleton, locals.iter().map(Mat4::as_dmat4).collect()))
}

/// f64 reference from TRS locals (the TRS matrices built in f64).
pub fn local_to_model_trs_f64(skeleton: &Skeleton, locals: &[Trs]) -> Result<Vec<DMat4>> {
    trs_matrices(skeleton, locals)?;
    let m = locals
        .iter()
        .map(|t| {
            DMat4::from_scale_rotation_translation(
                t.scale.as_dvec3(),
                t.rotation.as_dquat().normalize(),
                t.translation.as_dvec3(),
            )
        })
        .collect();
    Ok(compose_f64(skeleton, m))
}

/// Composes every pose of f64 locals.
pub(crate) fn compose_f64(skeleton: &Skeleton, mut m: Vec<DMat4>) -> Vec<DMat4> {
    let n = skeleton.len().max(1);
    for pose in m.chunks_mut(n) {
        for &j in skeleton.order() {
            let j = j as usize;
            if let Some(p) = skeleton.parent(j) {
                pose[j] = pose[p] * pose[j];
            }
        }
    }
    m
}
