//! Zero-copy import of caller memory (VK_EXT_external_memory_host): every alignment and length
//! gives exactly the copy path's result, and nothing outside the slice is touched.
mod common;

use common::*;
use glam::{Mat4, Quat, Vec3};
use rand::Rng;
use vkxform::{GpuOptions, ShaderVariant};

#[test]
fn imported_slices_match_the_copy_path_at_every_alignment_and_length() {
    for variant in [ShaderVariant::Wide, ShaderVariant::Lane] {
        let Some(zc) = gpu_with(GpuOptions {
            zero_copy: true,
            zero_copy_min_bytes: 0,
            variant,
            ..test_options()
        }) else {
            return;
        };
        let copy = gpu_with(GpuOptions {
            zero_copy: false,
            variant,
            ..test_options()
        })
        .unwrap();
        assert!(!copy.uses_zero_copy());
        if !zc.uses_zero_copy() {
            eprintln!(
                "{}: no VK_EXT_external_memory_host; only the copy path is tested",
                zc.device_info().name
            );
        }
        let mut r = rng(1);
        let m = random_affine(&mut r);
        let q = random_quat(&mut r);
        let big = random_points(2, 120_000, 50.0);
        let qs: Vec<Quat> = (0..120_000)
            .map(|_| random_quat(&mut r) * r.gen_range(0.5..2.0))
            .collect();
        let ms: Vec<Mat4> = (0..120_000).map(|_| random_affine(&mut r)).collect();
        let t: Vec<f32> = (0..120_000).map(|_| r.gen_range(0.0..1.0)).collect();
        for start in 0..8 {
            for len in [1usize, 3, 4, 5, 8, 255, 256, 257, 4097, 100_003] {
                let p = &big[start..start + len];
                let (qa, qb) = (&qs[start..start + len], &qs[start + 1..start + 1 + len]);
                assert_eq!(
                    zc.transform_points(&m, p).unwrap(),
                    copy.transform_points(&m, p).unwrap(),
                    "points {start} {len}"
                );
                assert_eq!(
                    zc.rotate_vectors(q, p).unwrap(),
                    copy.rotate_vectors(q, p).unwrap(),
                    "rotate {start} {len}"
                );
                assert_eq!(
                    zc.rotate_vectors_each(qa, p).unwrap(),
                    copy.rotate_vectors_each(qa, p).unwrap()
                );
                let mm = &ms[start..start + len];
                assert_eq!(
                    zc.transform_points_each(mm, p).unwrap(),
                    copy.transform_points_each(mm, p).unwrap()
                );
                let tt = &t[start..start + len];
                assert_eq!(
                    zc.slerp_each(qa, qb, tt).unwrap(),
                    copy.slerp_each(qa, qb, tt).unwrap()
                );
                // Into a sub-slice of a larger buffer: the neighbours stay untouched.
                let mut guard = vec![Vec3::splat(-7.0); len + 16];
                zc.rotate_vectors_into(q, p, &mut guard[start..start + len])
                    .unwrap();
                assert!(guard[..start]
                    .iter()
                    .chain(&guard[start + len..])
                    .all(|v| *v == Vec3::splat(-7.0)));
            }
        }
        // A bad element in the imported part and in the copied tail is reported with its index.
        let mut bad = qs[..1003].to_vec();
        for at in [10usize, 1001] {
            bad[at] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
            let err = zc.rotate_vectors_each(&bad, &big[..1003]).unwrap_err();
            assert!(
                matches!(err, vkxform::Error::InvalidInput { index: Some(i), .. } if i == at),
                "{err}"
            );
            bad[at] = Quat::IDENTITY;
        }
        // `_into` outputs stay untouched when the copied tail fails after the imported part.
        let mut ms_bad = ms[..1003].to_vec();
        ms_bad[1001].x_axis.w = 3.0;
        let mut out = vec![Vec3::splat(4.0); 1003];
        assert!(zc
            .transform_points_each_into(&ms_bad, &big[..1003], &mut out)
            .is_err());
        assert!(
            out.iter().all(|v| *v == Vec3::splat(4.0)),
            "out changed by a failed call"
        );
        if zc.uses_zero_copy() {
            assert!(zc.memory_stats().imported > 0, "the import path was not taken");
        }
        assert_no_validation_errors(&zc);
        assert_no_validation_errors(&copy);
    }
}

/// Imported inputs are read in place, by their enclosing pages: neither the slice nor anything
/// around it on those pages is written, whatever its alignment and length.
#[test]
fn imported_inputs_and_their_neighbours_are_never_written() {
    let Some(gpu) = gpu_with(GpuOptions {
        zero_copy: true,
        zero_copy_min_bytes: 0,
        ..test_options()
    }) else {
        return;
    };
    let mut r = rng(5);
    let m = random_affine(&mut r);
    let guard = Vec3::splat(-7.5);
    let mut big = vec![guard; 40_000];
    let inner = random_points(6, 30_000, 20.0);
    let q = random_quat(&mut r);
    for start in [0usize, 1, 3, 1000, 4096] {
        for len in [4usize, 255, 4097, 20_001] {
            big.fill(guard);
            big[start..start + len].copy_from_slice(&inner[..len]);
            let before = big.clone();
            let p = &big[start..start + len];
            let moved = gpu.transform_points(&m, p).unwrap();
            let turned = gpu.rotate_vectors(q, p).unwrap();
            let each = gpu.transform_points_each(&vec![m; len], p).unwrap();
            assert_eq!(moved, each, "{start} {len}");
            assert_eq!(moved.len(), len);
            assert_eq!(turned.len(), len);
            assert!(
                big == before,
                "input or its neighbours written: start {start}, len {len}"
            );
        }
    }
    assert!(!gpu.uses_zero_copy() || gpu.memory_stats().imported > 0);
    assert_no_validation_errors(&gpu);
}

/// When a wait times out with caller memory imported (the input and the returned `Vec`), the
/// call waits for the device before it returns: memory freed by the failed call and handed out
/// again is never written by the device afterwards.
#[test]
fn a_timeout_with_imported_memory_waits_before_the_memory_is_released() {
    let Some(gpu) = gpu_with(GpuOptions {
        zero_copy: true,
        timeout: std::time::Duration::from_nanos(1),
        ..test_options()
    }) else {
        return;
    };
    if !gpu.uses_zero_copy() {
        eprintln!(
            "{}: no VK_EXT_external_memory_host; nothing is imported",
            gpu.device_info().name
        );
        return;
    }
    let n = 4_000_000;
    let p = random_points(7, n, 10.0);
    let mut timeouts = 0;
    for _ in 0..3 {
        match gpu.transform_points(&glam::Mat4::from_translation(Vec3::ONE), &p) {
            Err(vkxform::Error::Timeout { .. }) => timeouts += 1,
            Ok(_) => {}
            Err(e) => panic!("{e}"),
        }
        // The freed result's pages are likely handed out again right away.
        let fresh = vec![Vec3::splat(3.0); n];
        std::thread::sleep(std::time::Duration::from_millis(150));
        assert!(
            fresh.iter().all(|v| *v == Vec3::splat(3.0)),
            "the device wrote into memory after the call returned"
        );
    }
    assert!(
        timeouts > 0,
        "48 MB finished within 1 ns three times: no timeout to test"
    );
}
