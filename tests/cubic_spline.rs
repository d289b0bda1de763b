//! CUBICSPLINE sampling (cubic Hermite with in- and out-tangents) on the device against an f64
//! Hermite: rotations normalised after, translation and scale, poses, uploaded tracks, exact
//! key times, times outside the keys, and tracks without tangents rejected.
mod common;

use common::*;
use glam::{DQuat, Quat, Vec3};
use rand::Rng;
use vkxform::cpu::sample as cs;
use vkxform::{
    Error, Extrapolation, Interpolation, RotationTracks, SampleOptions, TransformTracks, Vec3Tracks,
};

const CUBIC: SampleOptions = SampleOptions {
    interpolation: Interpolation::CubicSpline,
    extrapolation: Extrapolation::Clamp,
};

type Parts<K> = (Vec<f32>, Vec<K>, Vec<K>, Vec<K>);

/// Random tracks of up to 40 keys, uneven times, tangents of the size of the key steps.
fn tracks<K>(seed: u64, n: usize, key: impl Fn(&mut rand_pcg::Pcg64) -> K) -> Vec<Parts<K>> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let len = r.gen_range(1..40);
            let mut t = r.gen_range(-1.0f32..1.0);
            let times: Vec<f32> = (0..len)
                .map(|_| {
                    t += r.gen_range(0.02..0.4);
                    t
                })
                .collect();
            let keys = (0..len).map(|_| key(&mut r)).collect();
            let a = (0..len).map(|_| key(&mut r)).collect();
            let b = (0..len).map(|_| key(&mut r)).collect();
            (times, keys, a, b)
        })
        .collect()
}

fn rotations(seed: u64, n: usize) -> RotationTracks {
    let parts = tracks(seed, n, random_quat);
    RotationTracks::with_tangents(parts.iter().map(|(t, k, a, b)| (&t[..], &k[..], &a[..], &b[..]))).unwrap()
}

fn vectors(seed: u64, n: usize) -> Vec3Tracks {
    let parts = tracks(seed, n, |r| {
        Vec3::new(
            r.gen_range(-2.0..2.0),
            r.gen_range(-2.0..2.0),
            r.gen_range(-2.0..2.0),
        )
    });
    Vec3Tracks::with_tangents(parts.iter().map(|(t, k, a, b)| (&t[..], &k[..], &a[..], &b[..]))).unwrap()
}

/// Largest component difference, up to sign.
fn quat_err(got: &[Quat], want: &[DQuat]) -> f64 {
    got.iter()
        .zip(want)
        .map(|(g, w)| {
            let g = glam::Vec4::from(*g).as_dvec4();
            let w = glam::DVec4::from(*w);
            (g - w).abs().max_element().min((g + w).abs().max_element())
        })
        .fold(0.0, f64::max)
}

#[test]
fn rotations_match_an_f64_hermite() {
    let Some(gpu) = gpu() else { return };
    let tr = rotations(1, 50);
    let mut r = rng(2);
    let times: Vec<f32> = (0..300).map(|_| r.gen_range(-2.0..14.0)).collect();
    let want = cs::sample_tracks_f64(&tr, &times, CUBIC).unwrap();
    let got = gpu.sample_tracks(&tr, &times, CUBIC).unwrap();
    let e = quat_err(&got, &want);
    let glam = cs::sample_tracks(&tr, &times, CUBIC).unwrap();
    println!("cubic rotations: {e:.2e} (glam {:.2e})", quat_err(&glam, &want));
    assert!(e < 1e-6, "{e:e}");
    assert!(got.iter().all(|q| (q.length() - 1.0).abs() < 1e-6));
    let up = gpu.upload_tracks(&tr).unwrap();
    assert!(up.has_tangents());
    assert_eq!(gpu.sample_uploaded_tracks(&up, &times, CUBIC).unwrap(), got);
    // Other interpolations ignore the tangents.
    let slerp = SampleOptions::default();
    let e = quat_err(
        &gpu.sample_tracks(&tr, &times, slerp).unwrap(),
        &cs::sample_tracks_f64(&tr, &times, slerp).unwrap(),
    );
    assert!(e < 2e-6, "{e:e}");
    assert_no_validation_errors(gpu);
}

#[test]
fn key_times_and_times_outside_give_the_keys() {
    let Some(gpu) = gpu() else { return };
    let tr = rotations(3, 5);
    for i in 0..tr.len() {
        let (ts, ks) = tr.track(i).unwrap();
        let mut times = ts.to_vec();
        times.extend([ts[0] - 5.0, ts[ts.len() - 1] + 5.0]);
        let track = vec![i as u32; times.len()];
        let got = gpu.sample_tracks_at(&tr, &track, &times, CUBIC).unwrap();
        for (k, q) in ks.iter().enumerate() {
            assert_eq!(got[k], *q, "track {i} key {k}");
        }
        assert_eq!(got[ts.len()], ks[0]);
        assert_eq!(got[ts.len() + 1], ks[ks.len() - 1]);
    }
}

#[test]
fn poses_with_cubic_translation_rotation_and_scale() {
    let Some(gpu) = gpu() else { return };
    let tt = TransformTracks::new(rotations(4, 9), vectors(5, 9), vectors(6, 9)).unwrap();
    assert!(tt.has_tangents());
    let mut r = rng(7);
    let times: Vec<f32> = (0..100).map(|_| r.gen_range(-1.0..12.0)).collect();
    let got = gpu.sample_poses(&tt, &times, CUBIC).unwrap();
    let want = cs::sample_poses(&tt, &times, CUBIC).unwrap();
    let mut worst = 0.0f32;
    for (g, w) in got.iter().zip(&want) {
        let d = (*g - *w)
            .to_cols_array()
            .iter()
            .fold(0.0f32, |m, x| m.max(x.abs()));
        let s = w.to_cols_array().iter().fold(1.0f32, |m, x| m.max(x.abs()));
        worst = worst.max(d / s);
    }
    println!("cubic poses against glam: {worst:.2e}");
    assert!(worst < 2e-6, "{worst:e}");
    let up = gpu.upload_transform_tracks(&tt).unwrap();
    assert_eq!(gpu.sample_uploaded_poses(&up, &times, CUBIC).unwrap(), got);
    // Translation alone against the f64 Hermite.
    let vt = vectors(8, 20);
    let trans_only = TransformTracks::new(
        RotationTracks::with_tangents((0..20).map(|_| {
            (
                &[0.0f32][..],
                &[Quat::IDENTITY][..],
                &[Quat::IDENTITY][..],
                &[Quat::IDENTITY][..],
            )
        }))
        .unwrap(),
        vt.clone(),
        Vec3Tracks::with_tangents((0..20).map(|_| {
            (
                &[0.0f32][..],
                &[Vec3::ONE][..],
                &[Vec3::ZERO][..],
                &[Vec3::ZERO][..],
            )
        }))
        .unwrap(),
    )
    .unwrap();
    let got = gpu.sample_poses(&trans_only, &times, CUBIC).unwrap();
    for (j, &t) in times.iter().enumerate() {
        for i in 0..20 {
            let want = reference_vec3(&vt, i, t);
            let g = got[j * 20 + i].w_axis.truncate().as_dvec3();
            let scale = want.abs().max_element().max(1.0);
            assert!(
                (g - want).abs().max_element() / scale < 1e-6,
                "track {i} at {t}: {g} vs {want}"
            );
        }
    }
}

/// An independent f64 Hermite of one Vec3 track (glTF's formula as written in the spec).
fn reference_vec3(tr: &Vec3Tracks, i: usize, t: f32) -> glam::DVec3 {
    let (ts, ks) = tr.track(i).unwrap();
    let base = tr.offsets()[i] as usize;
    let tan = tr.tangents().unwrap();
    let t = t as f64;
    if t <= ts[0] as f64 {
        return ks[0].as_dvec3();
    }
    if t >= ts[ts.len() - 1] as f64 {
        return ks[ks.len() - 1].as_dvec3();
    }
    let k = ts.iter().rposition(|x| (*x as f64) <= t).unwrap();
    let (t0, t1) = (ts[k] as f64, ts[k + 1] as f64);
    let dt = t1 - t0;
    let s = (t - t0) / dt;
    let (s2, s3) = (s * s, s * s * s);
    let p0 = ks[k].as_dvec3();
    let p1 = ks[k + 1].as_dvec3();
    let b0 = tan[2 * (base + k) + 1].as_dvec3();
    let a1 = tan[2 * (base + k + 1)].as_dvec3();
    p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + b0 * (dt * (s3 - 2.0 * s2 + s))
        + p1 * (-2.0 * s3 + 3.0 * s2)
        + a1 * (dt * (s3 - s2))
}

/// Tangents equal to the slope of each segment make the spline the straight line.
#[test]
fn slope_tangents_give_linear_interpolation() {
    let Some(gpu) = gpu() else { return };
    let t = [0.0f32, 2.0];
    let k = [Vec3::ZERO, Vec3::new(2.0, -4.0, 6.0)];
    let slope = [Vec3::new(1.0, -2.0, 3.0); 2];
    let v = Vec3Tracks::with_tangents([(&t[..], &k[..], &slope[..], &slope[..])]).unwrap();
    let rot = RotationTracks::with_tangents([(
        &t[..1],
        &[Quat::IDENTITY][..],
        &[Quat::IDENTITY][..],
        &[Quat::IDENTITY][..],
    )])
    .unwrap();
    let one = Vec3Tracks::with_tangents([(&t[..1], &[Vec3::ONE][..], &[Vec3::ZERO][..], &[Vec3::ZERO][..])])
        .unwrap();
    let tt = TransformTracks::new(rot, v, one).unwrap();
    let got = gpu.sample_poses(&tt, &[0.5, 1.0, 1.5], CUBIC).unwrap();
    for (m, f) in got.iter().zip([0.25f32, 0.5, 0.75]) {
        assert!(m.w_axis.truncate().abs_diff_eq(k[1] * f, 1e-6), "{}", m.w_axis);
    }
}

#[test]
fn tracks_without_tangents_are_rejected() {
    let Some(gpu) = gpu() else { return };
    let tr = RotationTracks::new([(&[0.0f32, 1.0][..], &[Quat::IDENTITY; 2][..])]).unwrap();
    assert!(!tr.has_tangents());
    for e in [
        gpu.sample_tracks(&tr, &[0.5], CUBIC).unwrap_err(),
        cs::sample_tracks(&tr, &[0.5], CUBIC).unwrap_err(),
        gpu.sample_tracks_at(&tr, &[0], &[0.5], CUBIC).unwrap_err(),
    ] {
        match e {
            Error::InvalidInput { argument, .. } => assert_eq!(argument, "tracks"),
            other => panic!("{other}"),
        }
    }
    let bad = RotationTracks::with_tangents([(
        &[0.0f32, 1.0][..],
        &[Quat::IDENTITY; 2][..],
        &[Quat::IDENTITY][..],
        &[Quat::IDENTITY; 2][..],
    )]);
    match bad.unwrap_err() {
        Error::InvalidInput { argument, .. } => assert_eq!(argument, "tracks[0].in_tangents"),
        other => panic!("{other}"),
    }
    let nan = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
    let bad = RotationTracks::with_tangents([(
        &[0.0f32, 1.0][..],
        &[Quat::IDENTITY; 2][..],
        &[Quat::IDENTITY; 2][..],
        &[Quat::IDENTITY, nan][..],
    )]);
    match bad.unwrap_err() {
        Error::InvalidInput { argument, index, .. } => {
            assert_eq!((argument.as_str(), index), ("tracks[0].out_tangents", Some(1)))
        }
        other => panic!("{other}"),
    }
}
