//! The character scenarios of `vkxform bench`: skinning, hierarchy and fused clip evaluation,
//! on a synthetic character built the same way every run.

use super::accuracy::max_sampled;
use super::inputs::{host_vec, points};
use super::measure::{Measured, Row};
use crate::CliResult;
use glam::{DMat4, Mat4, Quat, Vec3, Vec4};
use vkxform::cpu::{clip as cc, hierarchy as ch, skin as cs};
use vkxform::{
    Channel, ChannelData, Clip, ClipOptions, Gpu, HierarchyScheme, Interpolation, JointStorage, Skeleton,
    Skin, SkinOptions, SkinnedMesh, Trs,
};

/// A character: `joints` joints ~14 levels deep (each joint hangs below joint (j - 1) 3/4), a
/// two-second clip baked at 30 fps (rotation and translation of every joint, LINEAR), and a
/// mesh of `vertices` vertices with four influences on neighbouring joints, as real meshes
/// have them.
struct Character {
    skeleton: Skeleton,
    skin: Skin,
    mesh: SkinnedMesh,
    clip: Clip,
}

fn character(joints: usize, vertices: usize, seed: u64) -> CliResult<Character> {
    let parents: Vec<Option<usize>> = (0..joints).map(|j| (j > 0).then(|| (j - 1) * 3 / 4)).collect();
    let skeleton = Skeleton::new(&parents)?;
    let jitter = points(joints * 62 + vertices + 1, seed, 1.0)?;
    let rest: Vec<Trs> = (0..joints)
        .map(|j| {
            Trs::new(
                Vec3::new(0.0, 0.3, 0.05) + jitter[j] * 0.05,
                Quat::from_rotation_z(0.2 * jitter[j].x),
                Vec3::ONE,
            )
        })
        .collect();
    let mut model: Vec<Mat4> = rest.iter().map(Trs::to_mat4).collect();
    for &j in skeleton.order() {
        if let Some(p) = parents[j as usize] {
            model[j as usize] = model[p] * model[j as usize];
        }
    }
    let inverse_bind: Vec<Mat4> = model.iter().map(Mat4::inverse).collect();
    let skin = Skin::new(&skeleton, &(0..joints).collect::<Vec<_>>(), &inverse_bind)?;
    let times: Vec<f32> = (0..61).map(|k| k as f32 / 30.0).collect();
    let mut channels = Vec::with_capacity(2 * joints);
    for j in 0..joints {
        let r: Vec<Quat> = (0..61)
            .map(|k| {
                let a = jitter[joints + j * 61 + k];
                rest[j].rotation * Quat::from_euler(glam::EulerRot::XYZ, 0.4 * a.x, 0.4 * a.y, 0.4 * a.z)
            })
            .collect();
        let t: Vec<Vec3> = (0..61)
            .map(|k| rest[j].translation + jitter[(joints + j * 61 + k) % jitter.len()] * 0.02)
            .collect();
        channels.push((
            j,
            ChannelData::Rotation(Channel::new(times.clone(), r, Interpolation::Slerp)),
        ));
        channels.push((
            j,
            ChannelData::Translation(Channel::new(times.clone(), t, Interpolation::Slerp)),
        ));
    }
    let clip = Clip::new(Some("bench".into()), &rest, &channels)?;
    let mut positions = Vec::with_capacity(vertices);
    let mut indices = Vec::with_capacity(vertices);
    let mut weights = Vec::with_capacity(vertices);
    for v in 0..vertices {
        let j0 = v * joints / vertices.max(1);
        let near = |d: usize| ((j0 + d) % joints) as u16;
        indices.push([near(0), near(1), near(joints - 1), near(2)]);
        let w = Vec4::new(0.55, 0.25, 0.15, 0.05);
        weights.push(w);
        positions.push(model[j0].w_axis.truncate() + jitter[(joints * 62 + v) % jitter.len()] * 0.1);
    }
    let mesh = SkinnedMesh::new(positions, None, JointStorage::U16(indices), weights, joints)?;
    Ok(Character {
        skeleton,
        skin,
        mesh,
        clip,
    })
}

/// Largest |got - want| relative to the largest coordinate of `want`.
fn rel_err(got: &[Vec3], want: &[glam::DVec3]) -> f64 {
    let extent = want.iter().fold(1e-30f64, |m, p| m.max(p.abs().max_element()));
    got.iter()
        .zip(want)
        .map(|(g, w)| (g.as_dvec3() - *w).abs().max_element())
        .fold(0.0, f64::max)
        / extent
}

fn mat_err(got: &[Mat4], want: &[DMat4]) -> f64 {
    let extent = want
        .iter()
        .flat_map(|m| m.to_cols_array())
        .fold(1.0f64, |m, x| m.max(x.abs()));
    got.iter()
        .zip(want)
        .flat_map(|(g, w)| (g.as_dmat4() - *w).to_cols_array())
        .fold(0.0f64, |m, x| m.max(x.abs()))
        / extent
}

/// `skin`: n vertices x 4 influences of 64 joints, one pose, skinned from a mesh and joint
/// matrices already on the device (`gpu_resident`) or from host slices (`gpu_plain`), against
/// the glam reference on one thread and on all cores.
pub(crate) fn skin(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let c = character(64, n, 21)?;
    let joints = cc::evaluate_clip_joints(&c.clip, &c.skeleton, &c.skin, &[0.7], ClipOptions::default())?;
    let opts = SkinOptions::default();
    let (p, idx, w) = (c.mesh.positions(), c.mesh.joint_indices(), c.mesh.weights());
    let got = gpu.skin_points(p, idx, w, &joints, opts)?;
    let jd: Vec<DMat4> = joints.iter().map(Mat4::as_dmat4).collect();
    let err = max_sampled(n, 200_000, |v| {
        let want = cs::exact::skin_vertex(&jd, idx.get(v), w[v], p[v], opts.method, false);
        (got[v].as_dvec3() - want).abs().max_element() / want.abs().max_element().max(1.0)
    });
    drop(got);
    let skin = gpu.upload_skin(&c.skeleton, &c.skin, &c.mesh)?;
    let palette = gpu.buffer_from(&joints)?;
    let mut dst = gpu.buffer::<Vec3>(n)?;
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "skin", n, (12 + 8 + 16 + 12) * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.skin_points(p, idx, w, &joints, opts)?);
        Ok(())
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.skin_uploaded_points_buf(&skin, &palette, opts, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        Ok(cs::skin_points_into(p, idx, w, &joints, opts, &mut out)?)
    });
    ms.add("glam_rayon", None, || {
        Ok(cs::par::skin_points_into(p, idx, w, &joints, opts, &mut out_par)?)
    });
    ms.finish()
}

/// `hierarchy`: n / 100 poses of 100 joints, local matrices to model space.
pub(crate) fn hierarchy(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let c = character(100, 0, 22)?;
    let poses = (n / 100).max(1);
    let times: Vec<f32> = (0..poses).map(|i| 2.0 * i as f32 / poses as f32).collect();
    let model = cc::evaluate_clip_model(&c.clip, &c.skeleton, &times, ClipOptions::default())?;
    // Locals back from model space, so that the inputs are a real animation's.
    let locals: Vec<Mat4> = (0..poses * 100)
        .map(|q| match c.skeleton.parent(q % 100) {
            Some(p) => model[q - q % 100 + p].inverse() * model[q],
            None => model[q],
        })
        .collect();
    let n = locals.len();
    let got = gpu.local_to_model(&c.skeleton, &locals)?;
    let want = ch::local_to_model_f64(&c.skeleton, &locals[..100 * poses.min(50)])?;
    let err = mat_err(&got[..want.len()], &want);
    drop(got);
    let src = gpu.buffer_from(&locals)?;
    let mut dst = gpu.buffer::<Mat4>(n)?;
    let mut ms = Measured::new(rows, "hierarchy", n, 128 * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.local_to_model(&c.skeleton, &locals)?);
        Ok(())
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.local_to_model_buf(&c.skeleton, &src, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        std::hint::black_box(ch::local_to_model(&c.skeleton, &locals)?);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        std::hint::black_box(ch::par::local_to_model(&c.skeleton, &locals)?);
        Ok(())
    });
    ms.finish()
}

/// `clip`: one frame of 100 characters (64 joints, n / 100 vertices each) at staggered times:
/// sampling, hierarchy, skinning matrices and skinning, against the CPU reference doing the
/// same.
pub(crate) fn clip(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let characters = 100;
    let per = (n / characters).max(4);
    let c = character(64, per, 23)?;
    let times: Vec<f32> = (0..characters)
        .map(|i| 2.0 * i as f32 / characters as f32)
        .collect();
    let n = per * characters;
    let opts = ClipOptions::default();
    let gclip = gpu.upload_clip(&c.clip)?;
    let skin = gpu.upload_skin(&c.skeleton, &c.skin, &c.mesh)?;
    let got = gpu.evaluate_clip(&gclip, &skin, &times, opts)?;
    let want = cc::exact::evaluate_clip(&c.clip, &c.skeleton, &c.skin, &c.mesh, &times[..2], opts, false)?;
    let err = rel_err(&got[..want.len()], &want);
    drop(got);
    let mut dst = gpu.buffer::<Vec3>(n)?;
    let mut ms = Measured::new(rows, "clip", n, (48 + 12) * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.evaluate_clip(&gclip, &skin, &times, opts)?);
        Ok(())
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.evaluate_clip_buf(&gclip, &skin, &times, opts, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        std::hint::black_box(cc::evaluate_clip(
            &c.clip,
            &c.skeleton,
            &c.skin,
            &c.mesh,
            &times,
            opts,
        )?);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        std::hint::black_box(cc::par::evaluate_clip(
            &c.clip,
            &c.skeleton,
            &c.skin,
            &c.mesh,
            &times,
            opts,
        )?);
        Ok(())
    });
    ms.finish()
}

/// `clip_joints`: n / 100 poses of a 100-joint character: sampling, hierarchy and skinning
/// matrices (the hierarchy alone, without a mesh), with both hierarchy schemes on the device.
pub(crate) fn clip_joints(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let c = character(100, 0, 24)?;
    let poses = (n / 100).max(1);
    let times: Vec<f32> = (0..poses).map(|i| 2.0 * i as f32 / poses as f32).collect();
    let n = poses * 100;
    let gclip = gpu.upload_clip(&c.clip)?;
    let skin = gpu.upload_skin(&c.skeleton, &c.skin, &c.mesh)?;
    let opts = ClipOptions::default();
    let scheme = |hierarchy| ClipOptions { hierarchy, ..opts };
    let got = gpu.evaluate_clip_joints(&gclip, &skin, &times, opts)?;
    let k = poses.min(20);
    let want = cc::exact::evaluate_clip_joints(&c.clip, &c.skeleton, &c.skin, &times[..k], opts)?;
    let err = mat_err(&got[..want.len()], &want);
    drop(got);
    let mut dst = gpu.buffer::<Mat4>(n)?;
    let mut dst_walk = gpu.buffer::<Mat4>(n)?;
    let mut dst_level = gpu.buffer::<Mat4>(n)?;
    let mut ms = Measured::new(rows, "clip_joints", n, (64 + 64) * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.evaluate_clip_joints(&gclip, &skin, &times, opts)?);
        Ok(())
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.evaluate_clip_joints_buf(&gclip, &skin, &times, opts, &mut dst)?)
    });
    ms.add("gpu_walk", Some(err), || {
        Ok(gpu.evaluate_clip_joints_buf(
            &gclip,
            &skin,
            &times,
            scheme(HierarchyScheme::Walk),
            &mut dst_walk,
        )?)
    });
    ms.add("gpu_level", Some(err), || {
        Ok(gpu.evaluate_clip_joints_buf(
            &gclip,
            &skin,
            &times,
            scheme(HierarchyScheme::Level),
            &mut dst_level,
        )?)
    });
    ms.add("glam_1t", None, || {
        std::hint::black_box(cc::evaluate_clip_joints(
            &c.clip,
            &c.skeleton,
            &c.skin,
            &times,
            opts,
        )?);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        std::hint::black_box(cc::par::evaluate_clip_joints(
            &c.clip,
            &c.skeleton,
            &c.skin,
            &times,
            opts,
        )?);
        Ok(())
    });
    ms.finish()
}

/// `sequence`: n / 64 characters of 64 joints (n = 6,400 is 100 characters), one frame: every
/// joint's pose sampled at the character's time, then composed to model space, and the model
/// matrices read back. `gpu_sequence` runs both steps as one recorded sequence (one submission,
/// one wait, the sampled poses staying on the device), `gpu_resident` calls the `_buf` forms
/// one by one on the same device data, `gpu_plain` the plain forms one by one.
pub(crate) fn sequence(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let c = character(64, 0, 23)?;
    let characters = (n / 64).max(1);
    let n = characters * 64;
    let tracks = c.clip.tracks();
    let opts = vkxform::SampleOptions::default();
    let times: Vec<f32> = (0..characters)
        .map(|i| 2.0 * i as f32 / characters as f32)
        .collect();
    let uploaded = gpu.upload_transform_tracks(tracks)?;
    let mut b = gpu.sequence();
    let frame = b.times(characters)?;
    let sampled = b.sample_poses(&uploaded, frame, opts)?;
    let model = b.local_to_model(&c.skeleton, sampled)?;
    let mut seq = b.build()?;
    seq.set_times(frame, &times)?;
    seq.run()?;
    let got = seq.read(model)?;
    let locals = gpu.sample_uploaded_poses(&uploaded, &times, opts)?;
    let one_by_one = gpu.local_to_model(&c.skeleton, &locals)?;
    if got != one_by_one {
        return Err("sequence: the recorded sequence differs from the calls one by one".into());
    }
    let check = 64 * characters.min(50);
    let want = ch::local_to_model_f64(&c.skeleton, &locals[..check])?;
    let err = mat_err(&got[..check], &want);
    drop((got, one_by_one));
    let mut locals_buf = gpu.buffer::<Mat4>(n)?;
    let mut model_buf = gpu.buffer::<Mat4>(n)?;
    let mut out = host_vec(n, Mat4::IDENTITY)?;
    let mut out_resident = host_vec(n, Mat4::IDENTITY)?;
    let mut ms = Measured::new(rows, "sequence", n, 128 * n as u64, runs);
    ms.add("gpu_sequence", Some(err), || {
        seq.set_times(frame, &times)?;
        seq.run()?;
        Ok(seq.read_into(model, &mut out)?)
    });
    ms.add("gpu_resident", Some(err), || {
        gpu.sample_uploaded_poses_buf(&uploaded, &times, opts, &mut locals_buf)?;
        gpu.local_to_model_buf(&c.skeleton, &locals_buf, &mut model_buf)?;
        Ok(model_buf.read_into(&mut out_resident)?)
    });
    ms.add("gpu_plain", Some(err), || {
        let locals = gpu.sample_poses(tracks, &times, opts)?;
        std::hint::black_box(gpu.local_to_model(&c.skeleton, &locals)?);
        Ok(())
    });
    ms.add("glam_1t", None, || {
        let locals = vkxform::cpu::sample::sample_poses(tracks, &times, opts)?;
        std::hint::black_box(ch::local_to_model(&c.skeleton, &locals)?);
        Ok(())
    });
    ms.finish()
}
