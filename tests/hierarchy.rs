//! Local joint transforms to model space on the device against the f64 reference: skeletons
//! with joints in random order and several roots, many poses, several chunks, every form, and
//! bad locals named by element.
mod common;

use common::*;
use glam::{DMat4, Mat4, Quat, Vec3};
use rand::seq::SliceRandom;
use rand::Rng;
use vkxform::cpu::hierarchy as ch;
use vkxform::{Error, GpuOptions, Skeleton, Trs};

/// A random forest of `n` joints whose indices are shuffled: parents are not before children.
/// Each joint hangs below one of the `reach` joints placed before it (small: deep chains).
fn random_skeleton(seed: u64, n: usize, roots: usize, reach: usize) -> Skeleton {
    let mut r = rng(seed);
    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(&mut r);
    let mut parents = vec![None; n];
    for k in roots.min(n)..n {
        let lo = k.saturating_sub(reach);
        parents[perm[k]] = Some(perm[r.gen_range(lo..k)]);
    }
    Skeleton::new(&parents).unwrap()
}

fn random_trs(r: &mut rand_pcg::Pcg64) -> Trs {
    Trs::new(
        Vec3::new(
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
        ),
        random_quat(r),
        Vec3::new(
            r.gen_range(0.9..1.1),
            r.gen_range(0.9..1.1),
            r.gen_range(0.9..1.1),
        ),
    )
}

/// Largest entry difference relative to the extent of its pose: the largest entry of any
/// model matrix of the pose (at least 1, the size of a rotation's entries), as positions are
/// measured against the model's extent.
fn worst_rel(got: &[Mat4], want: &[DMat4], joints: usize) -> f64 {
    assert_eq!(got.len(), want.len());
    got.chunks(joints.max(1))
        .zip(want.chunks(joints.max(1)))
        .map(|(g, w)| {
            let extent = w
                .iter()
                .flat_map(|m| m.to_cols_array())
                .fold(1.0f64, |m, x| m.max(x.abs()));
            let diff = g
                .iter()
                .zip(w)
                .flat_map(|(g, w)| (g.as_dmat4() - *w).to_cols_array())
                .fold(0.0f64, |m, x| m.max(x.abs()));
            diff / extent
        })
        .fold(0.0, f64::max)
}

#[test]
fn matches_the_f64_reference_in_every_form() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(1);
    for (n, roots, reach, poses) in [
        (1usize, 1usize, 1usize, 7usize),
        (64, 1, 6, 300),
        (100, 3, 100, 41),
        (37, 37, 1, 5),
    ] {
        let s = random_skeleton(n as u64, n, roots, reach);
        let trs: Vec<Trs> = (0..n * poses).map(|_| random_trs(&mut r)).collect();
        let locals: Vec<Mat4> = trs.iter().map(Trs::to_mat4).collect();
        let want = ch::local_to_model_f64(&s, &locals).unwrap();
        let got = gpu.local_to_model(&s, &locals).unwrap();
        let e = worst_rel(&got, &want, n);
        let glam = ch::local_to_model(&s, &locals).unwrap();
        let eg = worst_rel(&glam, &want, n);
        println!(
            "{n} joints ({} levels) x {poses} poses: worst relative error {e:.2e} (glam {eg:.2e})",
            s.depth()
        );
        assert!(e < 1e-6, "{e:e}");
        // The glam reference on one thread and on all cores agree with it.
        assert_eq!(glam, ch::par::local_to_model(&s, &locals).unwrap());
        assert!(eg < 1e-6);
        let mut into = vec![Mat4::ZERO; locals.len()];
        gpu.local_to_model_into(&s, &locals, &mut into).unwrap();
        assert_eq!(into, got);
        let mut in_place = locals.clone();
        gpu.local_to_model_in_place(&s, &mut in_place).unwrap();
        assert_eq!(in_place, got);
        let src = gpu.buffer_from(&locals).unwrap();
        let mut dst = gpu.buffer(locals.len()).unwrap();
        gpu.local_to_model_buf(&s, &src, &mut dst).unwrap();
        assert_eq!(dst.read().unwrap(), got);
        let from_trs = gpu.local_to_model_trs(&s, &trs).unwrap();
        let e = worst_rel(&from_trs, &ch::local_to_model_trs_f64(&s, &trs).unwrap(), n);
        println!("  from TRS: {e:.2e}");
        // Each level also rounds its TRS matrix (a few ulps): the bound grows with depth.
        assert!(
            e < (s.depth() as f64 * f32::EPSILON as f64).max(1e-6),
            "TRS: {e:e}"
        );
    }
    assert_no_validation_errors(gpu);
}

/// A deep chain: each level adds its rounding, so the bound is the depth times a few ulps.
#[test]
fn deep_chains_stay_within_a_bound_that_grows_with_depth() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(2);
    let n = 40usize;
    let s = Skeleton::new(&(0..n).map(|j| j.checked_sub(1)).collect::<Vec<_>>()).unwrap();
    let locals: Vec<Mat4> = (0..n * 16)
        .map(|_| {
            Mat4::from_rotation_translation(random_quat(&mut r), Vec3::new(0.0, r.gen_range(0.1..0.3), 0.0))
        })
        .collect();
    let e = worst_rel(
        &gpu.local_to_model(&s, &locals).unwrap(),
        &ch::local_to_model_f64(&s, &locals).unwrap(),
        n,
    );
    println!("40-joint chain: worst relative error {e:.2e}");
    assert!(e < 40.0 * 4.0 * f32::EPSILON as f64, "{e:e}");
}

#[test]
fn many_chunks_and_imports_cut_whole_poses() {
    let mut r = rng(3);
    let s = random_skeleton(9, 23, 2, 3);
    let locals: Vec<Mat4> = (0..23 * 5_003).map(|_| random_trs(&mut r).to_mat4()).collect();
    let want = ch::local_to_model(&s, &locals).unwrap();
    for zero_copy in [true, false] {
        let Some(gpu) = gpu_with(GpuOptions {
            memory_budget: 256 << 10,
            zero_copy,
            zero_copy_min_bytes: 0,
            ..test_options()
        }) else {
            return;
        };
        let got = gpu.local_to_model(&s, &locals).unwrap();
        let e = worst_rel(&got, &ch::local_to_model_f64(&s, &locals).unwrap(), 23);
        assert!(e < 1e-6, "{e:e}");
        assert!(worst_rel(&want, &got.iter().map(Mat4::as_dmat4).collect::<Vec<_>>(), 23) < 1e-6);
        assert_no_validation_errors(&gpu);
    }
}

fn named(e: Error) -> (String, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

#[test]
fn bad_locals_are_named_by_element_and_leave_out_alone() {
    let Some(gpu) = gpu() else { return };
    let s = random_skeleton(4, 10, 1, 10);
    let mut locals = vec![Mat4::IDENTITY; 10 * 300];
    assert_eq!(
        named(gpu.local_to_model(&s, &locals[..25]).unwrap_err()),
        ("locals".into(), None)
    );
    for (at, bad) in [(7usize, f32::NAN), (2_345, 0.5)] {
        locals[at].y_axis.w = bad;
        for e in [
            gpu.local_to_model(&s, &locals).unwrap_err(),
            ch::local_to_model(&s, &locals).unwrap_err(),
        ] {
            assert_eq!(named(e), ("locals".into(), Some(at)));
        }
        let mut out = vec![Mat4::ZERO; locals.len()];
        assert_eq!(
            named(gpu.local_to_model_into(&s, &locals, &mut out).unwrap_err()),
            ("locals".into(), Some(at))
        );
        assert!(out.iter().all(|m| *m == Mat4::ZERO));
        locals[at] = Mat4::IDENTITY;
    }
    let mut trs = vec![Trs::IDENTITY; 20];
    trs[13].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    assert_eq!(
        named(gpu.local_to_model_trs(&s, &trs).unwrap_err()),
        ("locals".into(), Some(13))
    );
    assert_eq!(
        named(ch::local_to_model_trs(&s, &trs).unwrap_err()),
        ("locals".into(), Some(13))
    );
    trs[13] = Trs::IDENTITY;
    trs[4].scale.z = f32::INFINITY;
    assert_eq!(
        named(gpu.local_to_model_trs(&s, &trs).unwrap_err()),
        ("locals".into(), Some(4))
    );
    let empty = Skeleton::new(&[]).unwrap();
    assert!(gpu.local_to_model(&empty, &[]).unwrap().is_empty());
    assert_eq!(
        named(gpu.local_to_model(&empty, &[Mat4::IDENTITY]).unwrap_err()),
        ("locals".into(), Some(0))
    );
    assert_no_validation_errors(gpu);
}
