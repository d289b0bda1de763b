//! glam and f64 references for clip evaluation ([`crate::Gpu::evaluate_clip`] and its
//! relatives): the same sampling (each channel with its own interpolation), hierarchy,
//! skinning matrices and skinning, with the same errors, on one thread, on all cores
//! ([`par`]), and in f64 from the same f32 keys ([`exact`]).

use crate::anim::skin::{check_character, check_clip_joints, check_rigid};
use crate::anim::{Clip, Skeleton, Skin, SkinMethod, SkinnedMesh};
use crate::clip::{map_times, ClipOptions};
use crate::cpu::hierarchy::{compose_f64, compose_poses, par::compose_all};
use crate::cpu::sample::{rotation_at, rotation_at_f64, vec3_at, vec3_at_f64};
use crate::cpu::skin::{exact::skin_vertex, skin_one};
use crate::error::{Error, Result};
use crate::tracks::{check_sample_times, Extrapolation};
use glam::{DMat4, DVec3, Mat4, Vec3};
use rayon::prelude::*;

/// Checks of every form, in the device's order; the times on the clip's time line.
fn checked_times(clip: &Clip, skeleton: &Skeleton, times: &[f32], opts: ClipOptions) -> Result<Vec<f32>> {
    check_clip_joints(clip.joints(), skeleton.len())?;
    check_sample_times("times", times)?;
    Ok(map_times(times, clip.start(), clip.end(), opts.extrapolation))
}

fn checked_skin(skeleton: &Skeleton, skin: &Skin, mesh: Option<&SkinnedMesh>) -> Result<()> {
    check_character(skeleton, skin, mesh)
}

/// The local T * R * S of joint `j` at (mapped) time `t`.
fn local(clip: &Clip, j: usize, t: f32) -> Mat4 {
    let tr = clip.tracks();
    let ext = Extrapolation::Clamp;
    let r = rotation_at(tr.rotations(), j, t, clip.interpolation(0, j), ext);
    let p = vec3_at(tr.translations(), j, t, clip.interpolation(1, j), ext);
    let s = vec3_at(tr.scales(), j, t, clip.interpolation(2, j), ext);
    Mat4::from_scale_rotation_translation(s, r, p)
}

/// [`local`] in f64.
fn local_f64(clip: &Clip, j: usize, t: f32) -> DMat4 {
    let tr = clip.tracks();
    let ext = Extrapolation::Clamp;
    let r = rotation_at_f64(tr.rotations(), j, t, clip.interpolation(0, j), ext);
    let p = vec3_at_f64(tr.translations(), j, t, clip.interpolation(1, j), ext);
    let s = vec3_at_f64(tr.scales(), j, t, clip.interpolation(2, j), ext);
    DMat4::from_scale_rotation_translation(s, r.normalize(), p)
}

/// Model matrices of every instance, `[c * joints + j]`; `parallel` on all cores.
fn model(clip: &Clip, skeleton: &Skeleton, times: &[f32], parallel: bool) -> Vec<Mat4> {
    let n = skeleton.len();
    let mut m: Vec<Mat4> = if parallel {
        (0..times.len() * n)
            .into_par_iter()
            .map(|q| local(clip, q % n, times[q / n]))
            .collect()
    } else {
        (0..times.len() * n)
            .map(|q| local(clip, q % n, times[q / n]))
            .collect()
    };
    if parallel {
        compose_all(skeleton, &mut m);
    } else {
        compose_poses(skeleton, &mut m);
    }
    m
}

/// Skinning matrices of every instance, `[c * joints + k]`, checked for dual quaternions;
/// `parallel` on all cores (the lowest failing instance is the one reported, as on one
/// thread).
fn palette(
    skeleton: &Skeleton,
    skin: &Skin,
    model: &[Mat4],
    instances: usize,
    method: SkinMethod,
    parallel: bool,
) -> Result<Vec<Mat4>> {
    let (n, k) = (skeleton.len(), skin.len());
    let one = |c: usize, out: &mut [Mat4]| -> Result<()> {
        for (j, (node, ibm)) in skin.joints().iter().zip(skin.inverse_bind()).enumerate() {
            let m = model[c * n + *node as usize] * *ibm;
            if method == SkinMethod::DualQuaternion && check_rigid(&m, "times", Some(c)).is_err() {
                return Err(not_rigid(c, j));
            }
            out[j] = m;
        }
        Ok(())
    };
    let mut out: Vec<Mat4> = bytemuck::zeroed_vec(instances * k);
    if k == 0 {
        return Ok(out);
    }
    if parallel {
        let bad = out
            .par_chunks_mut(k)
            .enumerate()
            .with_min_len((4096 / k).max(1))
            .filter_map(|(c, o)| one(c, o).err().map(|e| (c, e)))
            .min_by_key(|(c, _)| *c);
        if let Some((_, e)) = bad {
            return Err(e);
        }
    } else {
        for (c, o) in out.chunks_mut(k).enumerate() {
            one(c, o)?;
        }
    }
    Ok(out)
}

fn not_rigid(c: usize, k: usize) -> Error {
    Error::invalid(
        "times",
        Some(c),
        format!(
            "at this time the skinning matrix of skin joint {k} is not a rotation, a uniform \
             scale and a translation: dual-quaternion skinning cannot follow it; use SkinMethod::Linear"
        ),
    )
}

/// Skins every instance of `mesh` (positions, or normals with `normal`).
fn skin_all(
    mesh: &SkinnedMesh,
    palette: &[Mat4],
    joints: usize,
    method: SkinMethod,
    normal: bool,
    parallel: bool,
) -> Vec<Vec3> {
    let v = mesh.len();
    let data = if normal {
        mesh.normals().unwrap_or(&[])
    } else {
        mesh.positions()
    };
    let idx = mesh.joint_indices();
    let w = mesh.weights();
    let one = |q: usize| {
        let c = q / v;
        let m = &palette[c * joints..(c + 1) * joints];
        skin_one(m, idx.get(q % v), w[q % v], data[q % v], method, normal)
    };
    let instances = palette.len() / joints.max(1);
    if parallel {
        (0..instances * v)
            .into_par_iter()
            .with_min_len(4096)
            .map(one)
            .collect()
    } else {
        (0..instances * v).map(one).collect()
    }
}

/// What every skinned form computes: checked times, then skinning matrices.
fn joints_of(
    clip: &Clip,
    skeleton: &Skeleton,
    skin: &Skin,
    mesh: Option<&SkinnedMesh>,
    times: &[f32],
    opts: ClipOptions,
    parallel: bool,
) -> Result<Vec<Mat4>> {
    let times = checked_times(clip, skeleton, times, opts)?;
    checked_skin(skeleton, skin, mesh)?;
    let m = model(clip, skeleton, &times, parallel);
    palette(skeleton, skin, &m, times.len(), opts.method, parallel)
}

fn no_normals(mesh: &SkinnedMesh) -> Result<()> {
    if mesh.normals().is_none() {
        return Err(Error::invalid("skin", None, "the mesh has no normals"));
    }
    Ok(())
}

/// Model matrices of every joint of every instance, glam on one thread.
pub fn evaluate_clip_model(
    clip: &Clip,
    skeleton: &Skeleton,
    times: &[f32],
    opts: ClipOptions,
) -> Result<Vec<Mat4>> {
    let times = checked_times(clip, skeleton, times, opts)?;
    Ok(model(clip, skeleton, &times, false))
}

/// Skinning matrices of every skin joint of every instance, glam on one thread.
pub fn evaluate_clip_joints(
    clip: &Clip,
    skeleton: &Skeleton,
    skin: &Skin,
    times: &[f32],
    opts: ClipOptions,
) -> Result<Vec<Mat4>> {
    joints_of(clip, skeleton, skin, None, times, opts, false)
}

/// Skinned positions of every instance, glam on one thread.
pub fn evaluate_clip(
    clip: &Clip,
    skeleton: &Skeleton,
    skin: &Skin,
    mesh: &SkinnedMesh,
    times: &[f32],
    opts: ClipOptions,
) -> Result<Vec<Vec3>> {
    let p = joints_of(clip, skeleton, skin, Some(mesh), times, opts, false)?;
    Ok(skin_all(mesh, &p, skin.len(), opts.method, false, false))
}

/// Skinned positions and normals of every instance, glam on one thread.
pub fn evaluate_clip_with_normals(
    clip: &Clip,
    skeleton: &Skeleton,
    skin: &Skin,
    mesh: &SkinnedMesh,
    times: &[f32],
    opts: ClipOptions,
) -> Result<(Vec<Vec3>, Vec<Vec3>)> {
    checked_times(clip, skeleton, times, opts)?;
    no_normals(mesh)?;
    let p = joints_of(clip, skeleton, skin, Some(mesh), times, opts, false)?;
    Ok((
        skin_all(mesh, &p, skin.len(), opts.method, false, false),
        skin_all(mesh, &p, skin.len(), opts.method, true, false),
    ))
}

/// The same on all cores (rayon); identical results.
pub mod par {
    use super::*;

    /// [`super::evaluate_clip_model`] on all cores.
    pub fn evaluate_clip_model(
        clip: &Clip,
        skeleton: &Skeleton,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<Mat4>> {
        let times = checked_times(clip, skeleton, times, opts)?;
        Ok(model(clip, skeleton, &times, true))
    }

    /// [`super::evaluate_clip_joints`] on all cores.
    pub fn evaluate_clip_joints(
        clip: &Clip,
        skeleton: &Skeleton,
        skin: &Skin,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<Mat4>> {
        joints_of(clip, skeleton, skin, None, times, opts, true)
    }

    /// [`super::evaluate_clip`] on all cores.
    pub fn evaluate_clip(
        clip: &Clip,
        skeleton: &Skeleton,
        skin: &Skin,
        mesh: &SkinnedMesh,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<Vec3>> {
        let p = joints_of(clip, skeleton, skin, Some(mesh), times, opts, true)?;
        Ok(skin_all(mesh, &p, skin.len(), opts.method, false, true))
    }
}

/// f64 references: sampling, hierarchy, skinning matrices and skinning in f64 from the same
/// f32 keys, bind pose and weights (errors as the glam references).
pub mod exact {
    use super::*;

    fn model64(clip: &Clip, skeleton: &Skeleton, times: &[f32]) -> Vec<DMat4> {
        let n = skeleton.len();
        let m = (0..times.len() * n)
            .map(|q| local_f64(clip, q % n, times[q / n]))
            .collect();
        compose_f64(skeleton, m)
    }

    fn palette64(skeleton: &Skeleton, skin: &Skin, model: &[DMat4], instances: usize) -> Vec<DMat4> {
        let n = skeleton.len();
        (0..instances)
            .flat_map(|c| {
                skin.joints()
                    .iter()
                    .zip(skin.inverse_bind())
                    .map(move |(node, ibm)| model[c * n + *node as usize] * ibm.as_dmat4())
            })
            .collect()
    }

    /// Model matrices in f64.
    pub fn evaluate_clip_model(
        clip: &Clip,
        skeleton: &Skeleton,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<DMat4>> {
        let times = checked_times(clip, skeleton, times, opts)?;
        Ok(model64(clip, skeleton, &times))
    }

    /// Skinning matrices in f64 (the dual-quaternion check is the glam reference's).
    pub fn evaluate_clip_joints(
        clip: &Clip,
        skeleton: &Skeleton,
        skin: &Skin,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<DMat4>> {
        super::joints_of(clip, skeleton, skin, None, times, opts, false)?;
        let times = checked_times(clip, skeleton, times, opts)?;
        let m = model64(clip, skeleton, &times);
        Ok(palette64(skeleton, skin, &m, times.len()))
    }

    /// Skinned positions (or normals with `normal`) in f64.
    pub fn evaluate_clip(
        clip: &Clip,
        skeleton: &Skeleton,
        skin: &Skin,
        mesh: &SkinnedMesh,
        times: &[f32],
        opts: ClipOptions,
        normal: bool,
    ) -> Result<Vec<DVec3>> {
        if normal {
            checked_times(clip, skeleton, times, opts)?;
            no_normals(mesh)?;
        }
        super::joints_of(clip, skeleton, skin, Some(mesh), times, opts, false)?;
        let times = checked_times(clip, skeleton, times, opts)?;
        let m = model64(clip, skeleton, &times);
        let p = palette64(skeleton, skin, &m, times.len());
        let (k, v) = (skin.len(), mesh.len());
        let data = if normal {
            mesh.normals().unwrap_or(&[])
        } else {
            mesh.positions()
        };
        let idx = mesh.joint_indices();
        Ok((0..times.len() * v)
            .map(|q| {
                let c = q / v;
                skin_vertex(
                    &p[c * k..(c + 1) * k],
                    idx.get(q % v),
                    mesh.weights()[q % v],
                    data[q % v],
                    opts.method,
                    normal,
                )
            })
            .collect())
    }
}
