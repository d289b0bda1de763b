//! Affine transforms on the device against glam and f64, at every size and limit that matters.
mod common;

use common::*;
use glam::{Mat4, Quat, Vec3, Vec4};
use std::time::Duration;
use vkxform::{cpu, Error, Gpu, GpuOptions, MemoryStrategy, ShaderVariant};

/// Checks points, vectors and normals of `p` under `m` against f64 (tight) and glam (2x).
fn check_all_ops(gpu: &Gpu, m: &Mat4, p: &[Vec3]) {
    let pts = gpu.transform_points(m, p).unwrap();
    let glam_pts = cpu::transform_points(m, p).unwrap();
    assert_eq!(pts.len(), p.len());
    for i in 0..p.len() {
        let b = cpu::bound::point(m, p[i]);
        assert_within(
            "points vs f64",
            i,
            pts[i],
            cpu::exact::transform_point(m, p[i]),
            b,
        );
        assert_within("points vs glam", i, pts[i], glam_pts[i].as_dvec3(), 2.0 * b);
    }
    let vs = gpu.transform_vectors(m, p).unwrap();
    let glam_vs = cpu::transform_vectors(m, p).unwrap();
    for i in 0..p.len() {
        let b = cpu::bound::vector(m, p[i]);
        assert_within(
            "vectors vs f64",
            i,
            vs[i],
            cpu::exact::transform_vector(m, p[i]),
            b,
        );
        assert_within("vectors vs glam", i, vs[i], glam_vs[i].as_dvec3(), 2.0 * b);
    }
    let nm = vkxform::affine::normal_matrix(m).unwrap();
    let ns = gpu.transform_normals(m, p).unwrap();
    let glam_ns = cpu::transform_normals(m, p).unwrap();
    for i in 0..p.len() {
        let b = cpu::bound::vector(&nm, p[i]);
        assert_within(
            "normals vs f64",
            i,
            ns[i],
            cpu::exact::transform_vector(&nm, p[i]),
            b,
        );
        assert_within("normals vs glam", i, ns[i], glam_ns[i].as_dvec3(), 2.0 * b);
    }
}

fn sizes_on(gpu: &Gpu) {
    let mut r = rng(7);
    for (k, n) in [0usize, 1, 2, 3, 4, 5, 255, 256, 257, 1023, 4097, 100_003]
        .into_iter()
        .enumerate()
    {
        let m = random_affine(&mut r);
        let p = random_points(100 + k as u64, n, 1000.0);
        check_all_ops(gpu, &m, &p);
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn random_inputs_all_sizes_default_variant() {
    let Some(gpu) = gpu() else { return };
    sizes_on(gpu);
}

#[test]
fn random_inputs_all_sizes_lane_variant() {
    let Some(gpu) = gpu_with(GpuOptions {
        variant: ShaderVariant::Lane,
        ..test_options()
    }) else {
        return;
    };
    assert_eq!(gpu.shader_variant(), ShaderVariant::Lane);
    sizes_on(&gpu);
}

#[test]
fn random_inputs_all_sizes_wide_variant() {
    let Some(gpu) = gpu_with(GpuOptions {
        variant: ShaderVariant::Wide,
        ..test_options()
    }) else {
        return;
    };
    assert_eq!(gpu.shader_variant(), ShaderVariant::Wide);
    sizes_on(&gpu);
}

#[test]
fn staging_path_with_flushes_small_budget() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory: MemoryStrategy::Staging,
        force_flush: true,
        memory_budget: 1 << 20,
        ..test_options()
    }) else {
        return;
    };
    assert!(!gpu.uses_direct_memory());
    sizes_on(&gpu);
    let mut r = rng(70);
    let ms: Vec<Mat4> = (0..300_001).map(|_| random_affine(&mut r)).collect();
    let p = random_points(71, ms.len(), 50.0);
    let got = gpu.transform_points_each(&ms, &p).unwrap();
    for i in 0..p.len() {
        assert_within(
            "each staged",
            i,
            got[i],
            cpu::exact::transform_point(&ms[i], p[i]),
            cpu::bound::point(&ms[i], p[i]),
        );
    }
    assert!(
        gpu.memory_stats().peak <= 1 << 20,
        "peak {:?}",
        gpu.memory_stats()
    );
    assert_no_validation_errors(&gpu);
}

#[test]
fn more_workgroups_than_one_dispatch_allows() {
    // Lane variant, local size 64: one dispatch covers 65535 * 64 items on lavapipe; go past it.
    let Some(gpu) = gpu_with(GpuOptions {
        variant: ShaderVariant::Lane,
        local_size: 64,
        memory_budget: 1 << 30,
        ..test_options()
    }) else {
        return;
    };
    let limit = gpu.device_info().max_workgroup_count as usize * 64;
    let n = (limit + 1000).min(20_000_000);
    let m = Mat4::from_scale_rotation_translation(
        Vec3::new(2.0, 3.0, 4.0),
        Quat::from_rotation_y(1.0),
        Vec3::ONE,
    );
    let p = random_points(11, n, 100.0);
    let got = gpu.transform_points(&m, &p).unwrap();
    for i in (0..n).step_by(7).chain(n - 1000..n) {
        assert_within(
            "points",
            i,
            got[i],
            cpu::exact::transform_point(&m, p[i]),
            cpu::bound::point(&m, p[i]),
        );
    }
    assert_no_validation_errors(&gpu);
}

#[test]
fn dispatch_split_with_capped_workgroup_count() {
    for variant in [ShaderVariant::Wide, ShaderVariant::Lane] {
        let Some(gpu) = gpu_with(GpuOptions {
            variant,
            local_size: 32,
            max_workgroups_per_dispatch: Some(3),
            ..test_options()
        }) else {
            return;
        };
        let mut r = rng(12);
        let m = random_affine(&mut r);
        let ms: Vec<Mat4> = (0..10_007).map(|_| random_affine(&mut r)).collect();
        let p = random_points(13, 10_007, 10.0);
        check_all_ops(&gpu, &m, &p);
        let each = gpu.transform_points_each(&ms, &p).unwrap();
        for i in 0..p.len() {
            assert_within(
                "each",
                i,
                each[i],
                cpu::exact::transform_point(&ms[i], p[i]),
                cpu::bound::point(&ms[i], p[i]),
            );
        }
        assert_no_validation_errors(&gpu);
    }
}

#[test]
fn more_bytes_than_one_binding_allows() {
    // With a 1 GiB budget the binding limit (maxStorageBufferRange) is what cuts the chunks.
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 1 << 30,
        ..test_options()
    }) else {
        return;
    };
    let range = gpu.device_info().max_storage_buffer_range as usize;
    let n = (range / 12 + 4321).min(40_000_000);
    let m = Mat4::from_rotation_translation(Quat::from_rotation_x(0.3), Vec3::new(5.0, -6.0, 7.0));
    let p = random_points(21, n, 500.0);
    let got = gpu.transform_points(&m, &p).unwrap();
    for i in (0..n).step_by(3) {
        assert_within(
            "points",
            i,
            got[i],
            cpu::exact::transform_point(&m, p[i]),
            cpu::bound::point(&m, p[i]),
        );
    }
    assert!(gpu.memory_stats().peak <= 1 << 30);
    assert_no_validation_errors(&gpu);
}

#[test]
fn more_data_than_the_memory_budget() {
    let budget = 256 << 10;
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: budget,
        ..test_options()
    }) else {
        return;
    };
    let mut r = rng(31);
    let m = random_affine(&mut r);
    let p = random_points(32, 1_000_003, 100.0);
    check_all_ops(&gpu, &m, &p);
    let stats = gpu.memory_stats();
    assert!(stats.peak <= budget, "peak {} over budget {budget}", stats.peak);
    assert!(stats.peak > 0);
    assert_no_validation_errors(&gpu);
}

#[test]
fn budget_too_small_for_one_chunk_is_an_error() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 64,
        ..test_options()
    }) else {
        return;
    };
    let err = gpu
        .transform_points(&Mat4::IDENTITY, &[Vec3::ONE; 10])
        .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "memory_budget"),
        "{err}"
    );
}

#[test]
fn per_point_matrices() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(41);
    for n in [0usize, 1, 3, 257, 50_001] {
        let ms: Vec<Mat4> = (0..n).map(|_| random_affine(&mut r)).collect();
        let p = random_points(42, n, 100.0);
        let got = gpu.transform_points_each(&ms, &p).unwrap();
        let glam = cpu::transform_points_each(&ms, &p).unwrap();
        for i in 0..n {
            let b = cpu::bound::point(&ms[i], p[i]);
            assert_within(
                "each vs f64",
                i,
                got[i],
                cpu::exact::transform_point(&ms[i], p[i]),
                b,
            );
            assert_within("each vs glam", i, got[i], glam[i].as_dvec3(), 2.0 * b);
        }
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn per_point_matrix_errors_name_the_index() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 512 << 10,
        ..test_options()
    }) else {
        return;
    };
    let mut r = rng(43);
    let n = 20_000;
    let p = random_points(44, n, 10.0);
    for bad in [0usize, 1, 4095, 12_345, n - 1] {
        for kind in 0..3 {
            let mut ms: Vec<Mat4> = (0..n).map(|_| random_affine(&mut r)).collect();
            match kind {
                0 => ms[bad].x_axis.w = 0.5,
                1 => ms[bad].w_axis.w = 2.0,
                _ => ms[bad].y_axis.y = f32::NAN,
            }
            // A later bad matrix must not hide the first one.
            if bad + 5 < n {
                ms[bad + 5].z_axis.w = 1.0;
            }
            let err = gpu.transform_points_each(&ms, &p).unwrap_err();
            assert!(
                matches!(&err, Error::InvalidInput { argument, index: Some(i), .. } if argument == "ms" && *i == bad),
                "bad {bad} kind {kind}: {err}"
            );
            let cpu_err = cpu::transform_points_each(&ms, &p).unwrap_err();
            assert!(matches!(cpu_err, Error::InvalidInput { index: Some(i), .. } if i == bad));
            // into and in place leave the caller's buffers unchanged.
            let mut out = vec![Vec3::splat(9.0); n];
            assert!(gpu.transform_points_each_into(&ms, &p, &mut out).is_err());
            assert!(
                out.iter().all(|v| *v == Vec3::splat(9.0)),
                "out changed after error at {bad}"
            );
            let mut inplace = p.clone();
            assert!(gpu.transform_points_each_in_place(&ms, &mut inplace).is_err());
            assert_eq!(inplace, p);
        }
    }
    let err = gpu
        .transform_points_each(&[Mat4::IDENTITY; 3], &p[..4])
        .unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("ms") && text.contains('3') && text.contains('4'),
        "{text}"
    );
    assert_no_validation_errors(&gpu);
}

#[test]
fn bad_matrices_are_rejected_and_buffers_kept() {
    let Some(gpu) = gpu() else { return };
    let p = random_points(51, 1000, 10.0);
    // A perspective projection: bottom row (0, 0, -1, 0).
    let mut projective = Mat4::from_cols(
        Vec4::X,
        Vec4::Y,
        Vec4::new(0.0, 0.0, -1.0, -1.0),
        Vec4::new(0.0, 0.0, -0.2, 0.0),
    );
    let mut nan = Mat4::IDENTITY;
    nan.w_axis.x = f32::NAN;
    let mut inf = Mat4::IDENTITY;
    inf.x_axis.x = f32::INFINITY;
    for m in [projective, nan, inf] {
        for err in [
            gpu.transform_points(&m, &p).unwrap_err(),
            gpu.transform_vectors(&m, &p).unwrap_err(),
            gpu.transform_normals(&m, &p).unwrap_err(),
            cpu::transform_points(&m, &p).unwrap_err(),
        ] {
            assert!(
                matches!(&err, Error::InvalidInput { argument, index: None, .. } if argument == "m"),
                "{err}"
            );
        }
        let mut out = vec![Vec3::splat(3.0); p.len()];
        assert!(gpu.transform_points_into(&m, &p, &mut out).is_err());
        assert!(out.iter().all(|v| *v == Vec3::splat(3.0)));
        let mut q = p.clone();
        assert!(gpu.transform_points_in_place(&m, &mut q).is_err());
        assert_eq!(q, p);
    }
    // Within glam's tolerance the bottom row counts as affine; beyond it, not.
    projective = Mat4::IDENTITY;
    projective.x_axis.w = 5e-7;
    assert!(gpu.transform_points(&projective, &p).is_ok());
    projective.x_axis.w = 1e-5;
    assert!(gpu.transform_points(&projective, &p).is_err());
    // Singular matrices have no normal matrix.
    let singular = Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0));
    let err = gpu.transform_normals(&singular, &p).unwrap_err();
    assert!(err.to_string().contains("singular"), "{err}");
    assert!(
        gpu.transform_points(&singular, &p).is_ok(),
        "points under a singular matrix are fine"
    );
    // Length mismatch for into.
    let mut short = vec![Vec3::ZERO; 999];
    let err = gpu
        .transform_points_into(&Mat4::IDENTITY, &p, &mut short)
        .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "out"),
        "{err}"
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn into_and_in_place_variants_match() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 1 << 20,
        ..test_options()
    }) else {
        return;
    };
    let mut r = rng(61);
    let m = random_affine(&mut r);
    let ms: Vec<Mat4> = (0..77_777).map(|_| random_affine(&mut r)).collect();
    let p = random_points(62, 77_777, 100.0);
    let plain = [
        gpu.transform_points(&m, &p).unwrap(),
        gpu.transform_vectors(&m, &p).unwrap(),
        gpu.transform_normals(&m, &p).unwrap(),
        gpu.transform_points_each(&ms, &p).unwrap(),
    ];
    let mut into = vec![vec![Vec3::ZERO; p.len()]; 4];
    gpu.transform_points_into(&m, &p, &mut into[0]).unwrap();
    gpu.transform_vectors_into(&m, &p, &mut into[1]).unwrap();
    gpu.transform_normals_into(&m, &p, &mut into[2]).unwrap();
    gpu.transform_points_each_into(&ms, &p, &mut into[3]).unwrap();
    let mut inplace = vec![p.clone(); 4];
    gpu.transform_points_in_place(&m, &mut inplace[0]).unwrap();
    gpu.transform_vectors_in_place(&m, &mut inplace[1]).unwrap();
    gpu.transform_normals_in_place(&m, &mut inplace[2]).unwrap();
    gpu.transform_points_each_in_place(&ms, &mut inplace[3]).unwrap();
    for k in 0..4 {
        assert_eq!(plain[k], into[k], "into variant {k}");
        assert_eq!(plain[k], inplace[k], "in-place variant {k}");
    }
    assert_no_validation_errors(&gpu);
}

#[test]
fn nan_points_propagate() {
    let Some(gpu) = gpu() else { return };
    let p = [
        Vec3::new(f32::NAN, 0.0, 0.0),
        Vec3::ONE,
        Vec3::new(0.0, f32::INFINITY, 0.0),
    ];
    let out = gpu
        .transform_points(&Mat4::from_translation(Vec3::ONE), &p)
        .unwrap();
    assert!(out[0].x.is_nan());
    assert_eq!(out[1], Vec3::splat(2.0));
    assert!(out[2].y.is_infinite());
}

#[test]
fn eight_threads_share_one_gpu() {
    // A small budget makes the threads contend for working-set memory.
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 4 << 20,
        ..test_options()
    }) else {
        return;
    };
    std::thread::scope(|s| {
        for t in 0..8u64 {
            let gpu = &gpu;
            s.spawn(move || {
                let mut r = rng(1000 + t);
                for round in 0..4 {
                    let m = random_affine(&mut r);
                    let n = 1 + (t as usize * 37_171 + round * 91_001) % 300_000;
                    let p = random_points(t * 10 + round as u64, n, 100.0);
                    let got = gpu.transform_points(&m, &p).unwrap();
                    for i in 0..n {
                        assert_within(
                            "threaded",
                            i,
                            got[i],
                            cpu::exact::transform_point(&m, p[i]),
                            cpu::bound::point(&m, p[i]),
                        );
                    }
                    let ms: Vec<Mat4> = (0..n).map(|_| random_affine(&mut r)).collect();
                    let got = gpu.transform_points_each(&ms, &p).unwrap();
                    for i in 0..n {
                        assert_within(
                            "threaded each",
                            i,
                            got[i],
                            cpu::exact::transform_point(&ms[i], p[i]),
                            cpu::bound::point(&ms[i], p[i]),
                        );
                    }
                }
            });
        }
    });
    assert!(gpu.memory_stats().peak <= 4 << 20);
    assert_no_validation_errors(&gpu);
}

#[test]
fn a_wait_past_the_timeout_is_an_error_and_leaves_old_or_finished_items() {
    let Some(gpu) = gpu_with(GpuOptions {
        timeout: Duration::from_nanos(1),
        ..test_options()
    }) else {
        return;
    };
    let p = random_points(81, 4_000_000, 10.0);
    let mut out = vec![Vec3::splat(7.0); p.len()];
    let m = Mat4::from_translation(Vec3::ONE);
    let err = gpu.transform_points_into(&m, &p, &mut out).unwrap_err();
    assert!(matches!(err, Error::Timeout { .. }), "{err}");
    // An operation without per-item checks writes `out` directly: after a timeout each item
    // is either as it was or finished, never anything else.
    for (i, v) in out.iter().enumerate() {
        assert!(
            *v == Vec3::splat(7.0) || *v == m.transform_point3(p[i]),
            "out[{i}] = {v} is neither the old value nor the result"
        );
    }
    // A kernel with per-item checks keeps `out` unchanged whatever happens.
    let ms = vec![m; p.len()];
    let mut out = vec![Vec3::splat(7.0); p.len()];
    let err = gpu.transform_points_each_into(&ms, &p, &mut out).unwrap_err();
    assert!(matches!(err, Error::Timeout { .. }), "{err}");
    assert!(out.iter().all(|v| *v == Vec3::splat(7.0)));
    // Dropping the context waits for the device, then frees the slot that timed out.
    drop(gpu);
}

#[test]
fn hundred_million_points_through_the_plain_api() {
    // 1.2 GB in and 1.2 GB out; the device working set stays within the default 256 MiB budget.
    let Some(gpu) = gpu() else { return };
    let n = 100_000_000usize;
    let p: Vec<Vec3> = (0..n)
        .map(|i| {
            Vec3::new(
                (i % 1000) as f32,
                (i / 1000 % 1000) as f32,
                (i / 1_000_000) as f32,
            )
        })
        .collect();
    let m = Mat4::from_scale_rotation_translation(
        Vec3::splat(0.5),
        Quat::from_rotation_z(0.25),
        Vec3::new(1.0, 2.0, 3.0),
    );
    let got = gpu.transform_points(&m, &p).unwrap();
    for i in (0..n).step_by(997).chain(n - 10..n) {
        assert_within(
            "100M",
            i,
            got[i],
            cpu::exact::transform_point(&m, p[i]),
            cpu::bound::point(&m, p[i]),
        );
    }
    assert!(
        gpu.memory_stats().peak <= gpu.options().memory_budget,
        "{:?}",
        gpu.memory_stats()
    );
    assert_no_validation_errors(gpu);
}
