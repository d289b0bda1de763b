//! Axis conventions on the device and on the host: exact signed permutations of points,
//! quaternions and matrices between every pair of presets, the quaternion rule
//! q' = (det P * P v, w) against the matrix rule P R P^T, and keyframe tracks and poses.
mod common;

use common::*;
use glam::{Mat3, Mat4, Quat, Vec3};
use rand::Rng;
use vkxform::cpu::sample as cs;
use vkxform::{Axes, Error, RotationTracks, SampleOptions, TransformTracks, Vec3Tracks};

fn presets() -> Vec<(&'static str, Axes)> {
    Axes::presets().map(|(names, a)| (names[0], a)).collect()
}

/// Fails naming the first item whose bits differ.
#[track_caller]
fn assert_bits<T: bytemuck::Pod + std::fmt::Debug>(got: &[T], want: &[T], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            bytemuck::bytes_of(g) == bytemuck::bytes_of(w),
            "{what}: item {i} is {g:?}, want {w:?}"
        );
    }
}

fn max_abs(m: Mat3) -> f32 {
    m.to_cols_array().iter().fold(0.0f32, |a, x| a.max(x.abs()))
}

#[test]
fn points_quaternions_and_matrices_convert_exactly_between_every_preset() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(1);
    let mut p = random_points(2, 1_003, 100.0);
    p[0] = Vec3::new(f32::NAN, -0.0, f32::INFINITY);
    p[1] = Vec3::new(-0.0, 0.0, f32::NEG_INFINITY);
    let q: Vec<Quat> = (0..1_003).map(|_| random_quat(&mut r)).collect();
    let mut m: Vec<Mat4> = (0..1_003).map(|_| random_affine(&mut r)).collect();
    m[2] = Mat4::from_cols_array(&[
        1.0, 2.0, 3.0, 0.1, 5.0, 6.0, 7.0, 0.2, 9.0, 10.0, 11.0, 0.3, 13.0, 14.0, 15.0, 2.0,
    ]);
    for (an, a) in presets() {
        for (bn, b) in presets() {
            let c = a.to(&b);
            let what = format!("{an} -> {bn} {c}");
            let gp = gpu.convert_axes(&c, &p).unwrap();
            let host: Vec<Vec3> = p.iter().map(|v| c.convert_vec3(*v)).collect();
            assert_bits(&gp, &host, &format!("{what}: points"));
            let back = gpu.convert_axes(&c.inverse(), &gp).unwrap();
            assert_bits(&back, &p, &format!("{what}: there and back"));
            let gq = gpu.convert_axes_quats(&c, &q).unwrap();
            let hq: Vec<Quat> = q.iter().map(|x| c.convert_quat(*x)).collect();
            assert_bits(&gq, &hq, &format!("{what}: quaternions"));
            let gm = gpu.convert_axes_mat4(&c, &m).unwrap();
            let hm: Vec<Mat4> = m.iter().map(|x| c.convert_mat4(x)).collect();
            assert_bits(&gm, &hm, &format!("{what}: matrices"));
            let p3 = c.to_mat3();
            for i in 0..q.len() - 2 {
                // The quaternion rule and the matrix rule give the same rotation.
                let via_matrix = p3 * Mat3::from_quat(q[i]) * p3.transpose();
                let d = max_abs(Mat3::from_quat(gq[i]) - via_matrix);
                assert!(d <= 1e-6, "{what}: q'[{i}] is not P R P^T ({d:e})");
                // Converting, then rotating, is rotating, then converting.
                let v = p[i + 2];
                let lhs = gq[i] * c.convert_vec3(v);
                let rhs = c.convert_vec3(q[i] * v);
                assert!(
                    (lhs - rhs).abs().max_element() <= 1e-5 * v.length(),
                    "{what}: rotate {i}"
                );
                // A converted matrix maps converted points to converted images.
                let lhs = gm[i].transform_point3(c.convert_vec3(v));
                let rhs = c.convert_vec3(m[i].transform_point3(v));
                assert!((lhs - rhs).abs().max_element() <= 1e-4, "{what}: matrix {i}");
            }
            // A projective bottom row is permuted like a covector.
            let bottom = c.convert_vec3(Vec3::new(0.1, 0.2, 0.3)).extend(2.0);
            assert_eq!(gm[2].row(3), bottom, "{what}: bottom row");
            assert_eq!(c.flips_handedness(), a.handedness() != b.handedness(), "{what}");
        }
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn zero_quaternions_are_named() {
    let Some(gpu) = gpu() else { return };
    let mut q = vec![Quat::IDENTITY; 1_003];
    q[1_000] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let c = Axes::RIGHT_Y_UP.to(&Axes::LEFT_Z_UP);
    match gpu.convert_axes_quats(&c, &q).unwrap_err() {
        Error::InvalidInput { argument, index, .. } => {
            assert_eq!((argument.as_str(), index), ("q", Some(1_000)))
        }
        e => panic!("{e}"),
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn tracks_and_poses_convert_key_by_key() {
    let mut r = rng(3);
    let (n, keys) = (5, 7);
    let times: Vec<Vec<f32>> = (0..n)
        .map(|_| (0..keys).map(|k| k as f32 * 0.5).collect())
        .collect();
    let rot: Vec<Vec<Quat>> = (0..n)
        .map(|_| (0..keys).map(|_| random_quat(&mut r)).collect())
        .collect();
    let tr: Vec<Vec<Vec3>> = (0..n).map(|i| random_points(10 + i as u64, keys, 50.0)).collect();
    let sc: Vec<Vec<Vec3>> = (0..n)
        .map(|_| {
            (0..keys)
                .map(|_| {
                    Vec3::new(
                        r.gen_range(0.5..2.0),
                        r.gen_range(0.5..2.0),
                        r.gen_range(0.5..2.0),
                    )
                })
                .collect()
        })
        .collect();
    let rt = RotationTracks::new(times.iter().zip(&rot).map(|(t, k)| (&t[..], &k[..]))).unwrap();
    let vt = Vec3Tracks::new(times.iter().zip(&tr).map(|(t, k)| (&t[..], &k[..]))).unwrap();
    let st = Vec3Tracks::new(times.iter().zip(&sc).map(|(t, k)| (&t[..], &k[..]))).unwrap();
    let tt = TransformTracks::new(rt, vt, st).unwrap();
    let sample_times: Vec<f32> = (0..31).map(|k| k as f32 * 0.1 - 0.2).collect();
    let opts = SampleOptions::default();
    let poses = cs::sample_poses(&tt, &sample_times, opts).unwrap();
    for (an, a) in presets() {
        for (bn, b) in presets() {
            let c = a.to(&b);
            let converted = c.convert_transform_tracks(&tt);
            assert_eq!(converted.rotations().times(), tt.rotations().times());
            // Neighbouring keys stay in one hemisphere.
            for i in 0..n {
                let (_, keys) = converted.rotations().track(i).unwrap();
                assert!(
                    keys.windows(2).all(|w| w[0].dot(w[1]) >= -1e-6),
                    "{an} -> {bn}: track {i}"
                );
            }
            let got = cs::sample_poses(&converted, &sample_times, opts).unwrap();
            for (k, (g, p)) in got.iter().zip(&poses).enumerate() {
                let want = c.convert_mat4(p);
                let d = (*g - want)
                    .abs()
                    .to_cols_array()
                    .iter()
                    .fold(0.0f32, |x, y| x.max(*y));
                assert!(d <= 1e-4, "{an} -> {bn}: pose {k} differs by {d:e}");
            }
            // A single TRS pose.
            let (t, q, s) = (tr[0][0], rot[0][0], sc[0][0]);
            let (t2, q2, s2) = c.convert_trs(t, q, s);
            let lhs = Mat4::from_scale_rotation_translation(s2, q2, t2);
            let rhs = c.convert_mat4(&Mat4::from_scale_rotation_translation(s, q, t));
            let d = (lhs - rhs)
                .abs()
                .to_cols_array()
                .iter()
                .fold(0.0f32, |x, y| x.max(*y));
            assert!(d <= 1e-5, "{an} -> {bn}: TRS differs by {d:e}");
        }
    }
}
