//! Resident device buffers: every `_buf` operation gives the slice operation's result, on
//! mapped (direct) and staged memory, and data stays on the device between operations.
mod common;

use common::*;
use glam::{Mat4, Quat, Vec3};
use rand::Rng;
use vkxform::{Error, Gpu, GpuOptions, MemoryStrategy, RotationTracks, SampleOptions, ShaderVariant};

fn all_ops_match(gpu: &Gpu) {
    let mut r = rng(1);
    for n in [0usize, 1, 3, 257, 100_003] {
        let m = random_affine(&mut r);
        let p = random_points(2 + n as u64, n, 100.0);
        let ms: Vec<Mat4> = (0..n).map(|_| random_affine(&mut r)).collect();
        let qs: Vec<Quat> = (0..n).map(|_| random_quat(&mut r) * 2.0).collect();
        let qb: Vec<Quat> = (0..n).map(|_| random_quat(&mut r)).collect();
        let t: Vec<f32> = (0..n).map(|_| r.gen_range(-0.5..1.5)).collect();
        let tr = random_points(3, n, 10.0);

        let src = gpu.buffer_from(&p).unwrap();
        let mut dst = gpu.buffer::<Vec3>(n).unwrap();
        gpu.transform_points_buf(&m, &src, &mut dst).unwrap();
        assert_eq!(
            dst.read().unwrap(),
            gpu.transform_points(&m, &p).unwrap(),
            "points n={n}"
        );
        gpu.transform_vectors_buf(&m, &src, &mut dst).unwrap();
        assert_eq!(
            dst.read().unwrap(),
            gpu.transform_vectors(&m, &p).unwrap(),
            "vectors n={n}"
        );
        gpu.transform_normals_buf(&m, &src, &mut dst).unwrap();
        assert_eq!(
            dst.read().unwrap(),
            gpu.transform_normals(&m, &p).unwrap(),
            "normals n={n}"
        );
        let msb = gpu.buffer_from(&ms).unwrap();
        gpu.transform_points_each_buf(&msb, &src, &mut dst).unwrap();
        assert_eq!(
            dst.read().unwrap(),
            gpu.transform_points_each(&ms, &p).unwrap(),
            "each n={n}"
        );
        gpu.rotate_vectors_buf(qs.first().copied().unwrap_or(Quat::IDENTITY), &src, &mut dst)
            .unwrap();
        assert_eq!(
            dst.read().unwrap(),
            gpu.rotate_vectors(qs.first().copied().unwrap_or(Quat::IDENTITY), &p)
                .unwrap()
        );
        let qsb = gpu.buffer_from(&qs).unwrap();
        gpu.rotate_vectors_each_buf(&qsb, &src, &mut dst).unwrap();
        assert_eq!(
            dst.read().unwrap(),
            gpu.rotate_vectors_each(&qs, &p).unwrap(),
            "rotate_each n={n}"
        );
        let trb = gpu.buffer_from(&tr).unwrap();
        gpu.transform_points_rigid_each_buf(&qsb, &trb, &src, &mut dst)
            .unwrap();
        assert_eq!(
            dst.read().unwrap(),
            gpu.transform_points_rigid_each(&qs, &tr, &p).unwrap(),
            "rigid n={n}"
        );
        let qbb = gpu.buffer_from(&qb).unwrap();
        let tb = gpu.buffer_from(&t).unwrap();
        let mut qdst = gpu.buffer::<Quat>(n).unwrap();
        gpu.slerp_each_buf(&qsb, &qbb, &tb, &mut qdst).unwrap();
        assert_eq!(
            qdst.read().unwrap(),
            gpu.slerp_each(&qs, &qb, &t).unwrap(),
            "slerp n={n}"
        );
        gpu.nlerp_each_buf(&qsb, &qbb, &tb, &mut qdst).unwrap();
        assert_eq!(
            qdst.read().unwrap(),
            gpu.nlerp_each(&qs, &qb, &t).unwrap(),
            "nlerp n={n}"
        );
    }
    // Tracks into a buffer.
    let times = [0.0f32, 1.0, 2.0];
    let keys = [
        Quat::IDENTITY,
        Quat::from_rotation_x(1.0),
        Quat::from_rotation_y(1.0),
    ];
    let tracks = RotationTracks::new([(&times[..], &keys[..]), (&times[..1], &keys[1..2])]).unwrap();
    let at: Vec<f32> = (0..1000).map(|k| k as f32 * 0.003 - 0.5).collect();
    let mut sdst = gpu.buffer::<Quat>(2000).unwrap();
    gpu.sample_tracks_buf(&tracks, &at, SampleOptions::default(), &mut sdst)
        .unwrap();
    assert_eq!(
        sdst.read().unwrap(),
        gpu.sample_tracks(&tracks, &at, SampleOptions::default()).unwrap()
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn buffer_ops_match_slice_ops_direct() {
    let Some(gpu) = gpu() else { return };
    all_ops_match(gpu);
}

#[test]
fn buffer_ops_match_slice_ops_staged_lane() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory: MemoryStrategy::Staging,
        variant: ShaderVariant::Lane,
        force_flush: true,
        memory_budget: 1 << 20,
        ..test_options()
    }) else {
        return;
    };
    all_ops_match(&gpu);
    let b = gpu.buffer_from(&[Vec3::ONE; 10]).unwrap();
    assert!(b.as_slice().is_none(), "staged buffers are not mapped");
}

#[test]
fn mapped_buffers_are_used_in_place_and_chain_on_the_device() {
    let Some(gpu) = gpu() else { return };
    if !gpu.uses_direct_memory() {
        return;
    }
    let n = 50_001;
    let mut a = gpu.buffer::<Vec3>(n).unwrap();
    let p = random_points(9, n, 10.0);
    a.as_mut_slice().unwrap().copy_from_slice(&p);
    let mut b = gpu.buffer::<Vec3>(n).unwrap();
    let q = Quat::from_rotation_z(0.7);
    let m = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0));
    gpu.rotate_vectors_buf(q, &a, &mut b).unwrap();
    gpu.transform_points_buf(&m, &b, &mut a).unwrap();
    let want = gpu
        .transform_points(&m, &gpu.rotate_vectors(q, &p).unwrap())
        .unwrap();
    assert_eq!(a.as_slice().unwrap(), &want[..]);
    assert_no_validation_errors(gpu);
}

#[test]
fn resident_buffer_larger_than_one_binding() {
    let Some(gpu) = gpu_with(GpuOptions {
        variant: ShaderVariant::Lane,
        local_size: 64,
        ..test_options()
    }) else {
        return;
    };
    let n = (gpu.device_info().max_storage_buffer_range as usize / 12 + 777).min(30_000_000);
    let p: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new(i as f32, 1.0, -(i as f32) * 0.5))
        .collect();
    let src = gpu.buffer_from(&p).unwrap();
    let mut dst = gpu.buffer::<Vec3>(n).unwrap();
    let m = Mat4::from_scale(Vec3::new(2.0, 3.0, 4.0));
    gpu.transform_points_buf(&m, &src, &mut dst).unwrap();
    let got = dst.read().unwrap();
    for i in (0..n).step_by(9_973).chain(n - 5..n) {
        assert_eq!(got[i], m.transform_point3(p[i]), "{i}");
    }
    assert_no_validation_errors(&gpu);
}

#[test]
fn buffer_errors() {
    let Some(gpu) = gpu() else { return };
    let a = gpu.buffer::<Vec3>(10).unwrap();
    let mut b = gpu.buffer::<Vec3>(11).unwrap();
    let err = gpu.transform_points_buf(&Mat4::IDENTITY, &a, &mut b).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "dst"),
        "{err}"
    );
    let err = b.write(&[Vec3::ZERO; 3]).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "data"),
        "{err}"
    );
    let other = gpu_with(test_options()).unwrap();
    let mut c = other.buffer::<Vec3>(10).unwrap();
    let err = gpu.transform_points_buf(&Mat4::IDENTITY, &a, &mut c).unwrap_err();
    assert!(err.to_string().contains("another Gpu"), "{err}");
    let mut qs = vec![Quat::IDENTITY; 10];
    qs[4] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let qb = gpu.buffer_from(&qs).unwrap();
    let mut d = gpu.buffer::<Vec3>(10).unwrap();
    let err = gpu.rotate_vectors_each_buf(&qb, &a, &mut d).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { index: Some(4), .. }),
        "{err}"
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn mapped_access_after_a_timeout_waits_for_the_device() {
    let Some(gpu) = gpu_with(GpuOptions {
        timeout: std::time::Duration::from_micros(50),
        ..test_options()
    }) else {
        return;
    };
    if !gpu.uses_direct_memory() {
        return;
    }
    let n = 4_000_000;
    let ms = gpu
        .buffer_from(&vec![Mat4::from_translation(Vec3::ONE); n])
        .unwrap();
    let p = gpu.buffer_from(&vec![Vec3::ZERO; n]).unwrap();
    let mut dst = gpu.buffer::<Vec3>(n).unwrap();
    match gpu.transform_points_each_buf(&ms, &p, &mut dst) {
        Err(Error::Timeout { .. }) => {
            // The first mapped access waits until the work that timed out has finished, so the
            // contents no longer change under the slice.
            let first = dst.as_slice().unwrap().to_vec();
            std::thread::sleep(std::time::Duration::from_millis(200));
            assert_eq!(dst.as_slice().unwrap(), &first[..]);
        }
        Ok(()) => panic!("256 MB of work finished within the 50 us timeout: no timeout to test"),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn staged_copies_that_time_out_free_their_memory_once_the_device_is_done() {
    let Some(gpu) = gpu_with(GpuOptions {
        timeout: std::time::Duration::from_nanos(1),
        memory: MemoryStrategy::Staging,
        ..test_options()
    }) else {
        return;
    };
    let data = vec![Vec3::ONE; 2_000_000]; // 24 MB per staging copy
    let before = gpu.memory_stats().current;
    let mut timeouts = 0;
    for _ in 0..3 {
        match gpu.buffer_from(&data) {
            Ok(b) => match b.read() {
                Ok(v) => assert_eq!(v, data),
                Err(Error::Timeout { .. }) => timeouts += 1,
                Err(e) => panic!("{e}"),
            },
            Err(Error::Timeout { .. }) => timeouts += 1,
            Err(e) => panic!("{e}"),
        }
    }
    assert!(
        timeouts > 0,
        "every 24 MB copy finished within the 1 ns timeout: no timeout to test"
    );
    // Each timed-out copy leaves its staging buffer, command pool and fence behind while the
    // device may still use them; a later call frees them once the device is done.
    std::thread::sleep(std::time::Duration::from_millis(500));
    // The next copy frees them first (it may time out too, leaving only its own 12 bytes).
    let _ = gpu.buffer_from(&[Vec3::ONE]).map(|b| b.read());
    let after = gpu.memory_stats().current;
    assert!(
        after < before + 1_000_000,
        "{after} bytes in use, {before} before"
    );
}

#[test]
fn copy_from_copies_on_the_device_and_checks_its_source() {
    for memory in [MemoryStrategy::Auto, MemoryStrategy::Staging] {
        let Some(gpu) = gpu_with(GpuOptions {
            memory,
            ..test_options()
        }) else {
            return;
        };
        for n in [0usize, 1, 257, 100_003] {
            let p = random_points(40 + n as u64, n, 100.0);
            let src = gpu.buffer_from(&p).unwrap();
            let mut dst = gpu.buffer::<Vec3>(n).unwrap();
            dst.copy_from(&src).unwrap();
            assert_eq!(dst.read().unwrap(), p, "n = {n}, {memory:?}");
            assert_eq!(src.read().unwrap(), p, "source changed, n = {n}");
            // The copy is usable by an operation right away.
            let m = Mat4::from_translation(Vec3::X);
            let mut out = gpu.buffer::<Vec3>(n).unwrap();
            gpu.transform_points_buf(&m, &dst, &mut out).unwrap();
            assert_eq!(out.read().unwrap(), gpu.transform_points(&m, &p).unwrap());
        }
        let src = gpu.buffer_from(&[Vec3::ONE; 3]).unwrap();
        let mut short = gpu.buffer::<Vec3>(2).unwrap();
        let err = short.copy_from(&src).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidInput { argument, .. } if argument == "src"),
            "{err}"
        );
        assert_eq!(short.read().unwrap(), [Vec3::ZERO; 2]);
        let other = gpu_with(test_options()).unwrap();
        let foreign = other.buffer_from(&[Vec3::ONE; 2]).unwrap();
        let err = short.copy_from(&foreign).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidInput { argument, .. } if argument == "src"),
            "{err}"
        );
        assert_no_validation_errors(&gpu);
    }
}
