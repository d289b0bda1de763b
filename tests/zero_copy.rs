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
