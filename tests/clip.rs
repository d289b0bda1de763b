//! Fused clip evaluation on the device against the f64 reference (sampling, hierarchy,
//! skinning matrices and skinning all in f64): characters with shuffled joints, plain nodes
//! between joints, two roots, an animated node outside the skin; channels with their own key
//! times and STEP/LINEAR/CUBICSPLINE; times outside the keys; both hierarchy schemes; several
//! batches; and per-frame calls that allocate nothing.
mod characters;
mod common;

use characters::*;
use common::*;
use glam::{DMat4, Mat4, Vec3};
use vkxform::cpu::clip as cc;
use vkxform::{ClipOptions, Error, Extrapolation, GpuOptions, HierarchyScheme, Interpolation, SkinMethod};

const SHAPE: Shape = Shape {
    nodes: 40,
    vertices: 1_001,
    scale: true,
    interpolations: ALL,
};

fn worst_mats(got: &[Mat4], want: &[DMat4], per: usize) -> f64 {
    got.chunks(per)
        .zip(want.chunks(per))
        .map(|(g, w)| {
            let extent = w
                .iter()
                .flat_map(|m| m.to_cols_array())
                .fold(1.0f64, |m, x| m.max(x.abs()));
            g.iter()
                .zip(w)
                .flat_map(|(g, w)| (g.as_dmat4() - *w).to_cols_array())
                .fold(0.0f64, |m, x| m.max(x.abs()))
                / extent
        })
        .fold(0.0, f64::max)
}

#[test]
fn skinned_positions_normals_and_matrices_match_the_f64_reference() {
    let Some(gpu) = gpu() else { return };
    let ch = character(1, SHAPE);
    let (skeleton, skin, clip) = (ch.skeleton(), ch.skin(), ch.clip());
    let times = ch.times(2, 37);
    let gclip = gpu.upload_clip(&clip).unwrap();
    for u8_indices in [false, true] {
        let mesh = ch.mesh(u8_indices);
        let gskin = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
        for hierarchy in [
            HierarchyScheme::Walk,
            HierarchyScheme::Level,
            HierarchyScheme::Auto,
        ] {
            for extrapolation in [Extrapolation::Clamp, Extrapolation::Loop] {
                let opts = ClipOptions {
                    hierarchy,
                    extrapolation,
                    ..ClipOptions::default()
                };
                let want =
                    cc::exact::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts, false).unwrap();
                let got = gpu.evaluate_clip(&gclip, &gskin, &times, opts).unwrap();
                let e = worst_of_extent(&got, &want, mesh.len());
                let glam = cc::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts).unwrap();
                let eg = worst_of_extent(&glam, &want, mesh.len());
                println!(
                    "{hierarchy:?} {extrapolation:?} u8={u8_indices}: positions {e:.2e} (glam {eg:.2e})"
                );
                assert!(e < 1e-6, "{e:e}");
                assert_eq!(
                    glam,
                    cc::par::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts).unwrap()
                );
                let model = gpu.evaluate_clip_model(&gclip, &gskin, &times, opts).unwrap();
                let e = worst_mats(
                    &model,
                    &cc::exact::evaluate_clip_model(&clip, &skeleton, &times, opts).unwrap(),
                    skeleton.len(),
                );
                assert!(e < 1e-6, "model {e:e}");
                let joints = gpu.evaluate_clip_joints(&gclip, &gskin, &times, opts).unwrap();
                let e = worst_mats(
                    &joints,
                    &cc::exact::evaluate_clip_joints(&clip, &skeleton, &skin, &times, opts).unwrap(),
                    skin.len(),
                );
                assert!(e < 1e-6, "joints {e:e}");
            }
        }
        let opts = ClipOptions::default();
        let (p, n) = gpu
            .evaluate_clip_with_normals(&gclip, &gskin, &times, opts)
            .unwrap();
        assert_eq!(p, gpu.evaluate_clip(&gclip, &gskin, &times, opts).unwrap());
        let want_n = cc::exact::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts, true).unwrap();
        let e = worst_of_extent(&n, &want_n, mesh.len());
        println!("normals {e:.2e}");
        // Normals are as well conditioned as the blended matrix: here scales of 0.6 to 1.4.
        assert!(e < 1e-5, "normals {e:e}");
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn every_form_and_dual_quaternions() {
    let Some(gpu) = gpu() else { return };
    let ch = character(
        3,
        Shape {
            scale: false,
            ..SHAPE
        },
    );
    let (skeleton, skin, clip, mesh) = (ch.skeleton(), ch.skin(), ch.clip(), ch.mesh(false));
    let times = ch.times(4, 9);
    let gclip = gpu.upload_clip(&clip).unwrap();
    let gskin = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
    let opts = ClipOptions {
        method: SkinMethod::DualQuaternion,
        ..ClipOptions::default()
    };
    let want = cc::exact::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts, false).unwrap();
    let got = gpu.evaluate_clip(&gclip, &gskin, &times, opts).unwrap();
    let e = worst_of_extent(&got, &want, mesh.len());
    println!("dual quaternions: {e:.2e}");
    assert!(e < 1e-6, "{e:e}");
    let mut into = vec![Vec3::ZERO; got.len()];
    gpu.evaluate_clip_into(&gclip, &gskin, &times, opts, &mut into)
        .unwrap();
    assert_eq!(into, got);
    let mut dst = gpu.buffer(got.len()).unwrap();
    gpu.evaluate_clip_buf(&gclip, &gskin, &times, opts, &mut dst)
        .unwrap();
    assert_eq!(dst.read().unwrap(), got);
    let (mut p, mut n) = (gpu.buffer(got.len()).unwrap(), gpu.buffer(got.len()).unwrap());
    gpu.evaluate_clip_with_normals_buf(&gclip, &gskin, &times, opts, &mut p, &mut n)
        .unwrap();
    assert_eq!(p.read().unwrap(), got);
    let (hp, hn) = gpu
        .evaluate_clip_with_normals(&gclip, &gskin, &times, opts)
        .unwrap();
    assert_eq!((hp, hn), (p.read().unwrap(), n.read().unwrap()));
    let joints = gpu.evaluate_clip_joints(&gclip, &gskin, &times, opts).unwrap();
    let mut dj = gpu.buffer(joints.len()).unwrap();
    gpu.evaluate_clip_joints_buf(&gclip, &gskin, &times, opts, &mut dj)
        .unwrap();
    assert_eq!(dj.read().unwrap(), joints);
    let model = gpu.evaluate_clip_model(&gclip, &gskin, &times, opts).unwrap();
    let mut dm = gpu.buffer(model.len()).unwrap();
    gpu.evaluate_clip_model_buf(&gclip, &gskin, &times, opts, &mut dm)
        .unwrap();
    assert_eq!(dm.read().unwrap(), model);
    // The skinning matrices skin the mesh exactly as the fused call does.
    let m = vkxform::SkinOptions {
        method: opts.method,
        instances: times.len(),
    };
    let separate = gpu
        .skin_points(mesh.positions(), mesh.joint_indices(), mesh.weights(), &joints, m)
        .unwrap();
    assert!(
        worst_of_extent(
            &separate,
            &got.iter().map(|v| v.as_dvec3()).collect::<Vec<_>>(),
            mesh.len()
        ) < 1e-6
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn scaled_joints_are_an_error_for_dual_quaternions() {
    let Some(gpu) = gpu() else { return };
    let ch = character(5, SHAPE);
    let (skeleton, skin, clip, mesh) = (ch.skeleton(), ch.skin(), ch.clip(), ch.mesh(false));
    let times = ch.times(6, 5);
    let gclip = gpu.upload_clip(&clip).unwrap();
    let gskin = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
    let opts = ClipOptions {
        method: SkinMethod::DualQuaternion,
        ..ClipOptions::default()
    };
    let named = |e: Error| match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("{other}"),
    };
    let cpu = named(cc::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts).unwrap_err());
    let mut out = vec![Vec3::ONE; times.len() * mesh.len()];
    let got = named(
        gpu.evaluate_clip_into(&gclip, &gskin, &times, opts, &mut out)
            .unwrap_err(),
    );
    assert_eq!(got, cpu);
    assert_eq!(got.0, "times");
    assert!(out.iter().all(|v| *v == Vec3::ONE));
    let bad = named(
        gpu.evaluate_clip(&gclip, &gskin, &[0.0, f32::NAN], opts)
            .unwrap_err(),
    );
    assert_eq!(bad, ("times".to_string(), Some(1)));
    assert!(gpu.evaluate_clip(&gclip, &gskin, &[], opts).unwrap().is_empty());
    let other = character(7, Shape { nodes: 12, ..SHAPE });
    let wrong = gpu.upload_clip(&other.clip()).unwrap();
    assert_eq!(
        named(gpu.evaluate_clip(&wrong, &gskin, &times, opts).unwrap_err()).0,
        "clip"
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn repeated_frames_allocate_nothing_and_batches_agree() {
    let ch = character(8, SHAPE);
    let (skeleton, skin, clip, mesh) = (ch.skeleton(), ch.skin(), ch.clip(), ch.mesh(false));
    let times = ch.times(9, 64);
    let opts = ClipOptions::default();
    let want = cc::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts).unwrap();
    for budget in [256 << 20, 512 << 10] {
        let Some(gpu) = gpu_with(GpuOptions {
            memory_budget: budget,
            ..test_options()
        }) else {
            return;
        };
        let gclip = gpu.upload_clip(&clip).unwrap();
        let gskin = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
        let mut dst = gpu.buffer(times.len() * mesh.len()).unwrap();
        gpu.evaluate_clip_buf(&gclip, &gskin, &times, opts, &mut dst)
            .unwrap();
        let before = gpu.memory_stats();
        for frame in 0..5 {
            let t: Vec<f32> = times.iter().map(|t| t + frame as f32 * 0.01).collect();
            gpu.evaluate_clip_buf(&gclip, &gskin, &t, opts, &mut dst).unwrap();
        }
        let after = gpu.memory_stats();
        assert_eq!(
            (before.current, before.peak),
            (after.current, after.peak),
            "budget {budget}"
        );
        gpu.evaluate_clip_buf(&gclip, &gskin, &times, opts, &mut dst)
            .unwrap();
        let got = dst.read().unwrap();
        let e = worst_of_extent(
            &got,
            &want.iter().map(|v| v.as_dvec3()).collect::<Vec<_>>(),
            mesh.len(),
        );
        assert!(e < 1e-6, "budget {budget}: {e:e}");
        assert_eq!(gpu.evaluate_clip(&gclip, &gskin, &times, opts).unwrap(), got);
        assert_no_validation_errors(&gpu);
    }
}

/// One interpolation at a time, and a clip without channels (the rest pose).
#[test]
fn each_interpolation_alone_and_the_rest_pose() {
    let Some(gpu) = gpu() else { return };
    for interp in [
        Interpolation::Step,
        Interpolation::Slerp,
        Interpolation::CubicSpline,
    ] {
        let only: &'static [Interpolation] = match interp {
            Interpolation::Step => &[Interpolation::Step],
            Interpolation::Slerp => &[Interpolation::Slerp],
            _ => &[Interpolation::CubicSpline],
        };
        let ch = character(
            10,
            Shape {
                interpolations: only,
                ..SHAPE
            },
        );
        let (skeleton, skin, clip, mesh) = (ch.skeleton(), ch.skin(), ch.clip(), ch.mesh(false));
        let times = ch.times(11, 7);
        let gclip = gpu.upload_clip(&clip).unwrap();
        let gskin = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
        let opts = ClipOptions::default();
        let want = cc::exact::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts, false).unwrap();
        let e = worst_of_extent(
            &gpu.evaluate_clip(&gclip, &gskin, &times, opts).unwrap(),
            &want,
            mesh.len(),
        );
        assert!(e < 1e-6, "{interp:?}: {e:e}");
    }
    let ch = character(12, SHAPE);
    let rest = vkxform::Clip::new(None, &ch.rest, &[]).unwrap();
    let (skeleton, skin, mesh) = (ch.skeleton(), ch.skin(), ch.mesh(false));
    let got = gpu
        .evaluate_clip(
            &gpu.upload_clip(&rest).unwrap(),
            &gpu.upload_skin(&skeleton, &skin, &mesh).unwrap(),
            &[0.0, 5.0],
            ClipOptions::default(),
        )
        .unwrap();
    // In the rest pose (the bind pose) every skinned vertex is where it was bound.
    for (g, p) in got.iter().zip(mesh.positions().iter().cycle()) {
        assert!(g.abs_diff_eq(*p, 2e-5 * p.length().max(1.0)), "{g} vs {p}");
    }
}

/// A frame whose wait runs past the timeout is `Error::Timeout`, leaves `out` as it was, and
/// its working memory waits in the retirement list; the next frame and dropping everything work.
#[test]
fn a_timed_out_frame_is_an_error_and_nothing_is_freed_early() {
    let Some(gpu) = gpu_with(GpuOptions {
        timeout: std::time::Duration::from_nanos(1),
        ..test_options()
    }) else {
        return;
    };
    let ch = character(
        13,
        Shape {
            vertices: 20_000,
            ..SHAPE
        },
    );
    let (skeleton, skin, clip, mesh) = (ch.skeleton(), ch.skin(), ch.clip(), ch.mesh(false));
    let gclip = gpu.upload_clip(&clip).unwrap();
    let gskin = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
    let times = ch.times(14, 50);
    let mut out = vec![Vec3::splat(7.0); times.len() * mesh.len()];
    let mut timeouts = 0;
    for _ in 0..2 {
        match gpu.evaluate_clip_into(&gclip, &gskin, &times, ClipOptions::default(), &mut out) {
            Err(Error::Timeout { .. }) => {
                assert!(out.iter().all(|v| *v == Vec3::splat(7.0)));
                timeouts += 1;
            }
            Ok(()) => out.fill(Vec3::splat(7.0)),
            Err(other) => panic!("{other}"),
        }
    }
    // A million skinned vertices take far longer than a nanosecond.
    assert!(timeouts > 0);
    drop(gskin);
    drop(gclip);
    drop(gpu);
}
