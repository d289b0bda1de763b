//! Plain sampling calls keep the tracks on the device: a second call with the same tracks
//! value binds the copy the first one made. These tests check that a kept copy gives the
//! results an uncached call and the CPU reference give, that it is freed when either the
//! tracks or the `Gpu` goes first, that it stays within the memory budget, and that values
//! made from others never see another value's copy.

mod common;

use common::{assert_no_validation_errors, gpu, gpu_with, random_quat, rng, test_options};
use glam::{Quat, Vec3};
use rand::Rng;
use vkxform::cpu::sample as cs;
use vkxform::{Axes, Gpu, GpuOptions, RotationTracks, SampleOptions, TransformTracks, Vec3Tracks};

/// `n` tracks of `k` keys each (times 0, 1, ...), random rotations.
fn rotations(seed: u64, n: usize, k: usize) -> RotationTracks {
    let mut r = rng(seed);
    let times: Vec<f32> = (0..k).map(|i| i as f32).collect();
    let keys: Vec<Vec<Quat>> = (0..n)
        .map(|_| (0..k).map(|_| random_quat(&mut r)).collect())
        .collect();
    RotationTracks::new(keys.iter().map(|ks| (&times[..], &ks[..]))).unwrap()
}

fn vec3s(seed: u64, n: usize, k: usize, base: f32) -> Vec3Tracks {
    let mut r = rng(seed);
    let times: Vec<f32> = (0..k).map(|i| i as f32 * 0.5).collect();
    let keys: Vec<Vec<Vec3>> = (0..n)
        .map(|_| {
            (0..k)
                .map(|_| Vec3::splat(base) + Vec3::new(r.gen(), r.gen(), r.gen()))
                .collect()
        })
        .collect();
    Vec3Tracks::new(keys.iter().map(|ks| (&times[..], &ks[..]))).unwrap()
}

fn transforms(seed: u64, n: usize, k: usize) -> TransformTracks {
    TransformTracks::new(
        rotations(seed, n, k),
        vec3s(seed + 1, n, k, -0.5),
        vec3s(seed + 2, n, k, 0.5),
    )
    .unwrap()
}

fn times() -> Vec<f32> {
    vec![-1.0, 0.0, 0.25, 3.5, 7.75, 40.0]
}

#[track_caller]
fn assert_quats_near(got: &[Quat], want: &[Quat]) {
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let d = (*g - *w).length();
        assert!(d <= 1e-5, "item {i}: {g} vs {w}: difference {d} > allowed 1e-5");
    }
}

fn current(gpu: &Gpu) -> u64 {
    gpu.memory_stats().current
}

#[test]
fn second_call_binds_the_kept_copy_and_matches_uncached_and_cpu() {
    let Some(gpu) = gpu() else { return };
    let tracks = rotations(1, 64, 33);
    let t = times();
    let opts = SampleOptions::default();
    let uploaded = gpu.upload_tracks(&tracks).unwrap();
    let want = gpu.sample_uploaded_tracks(&uploaded, &t, opts).unwrap();
    let first = gpu.sample_tracks(&tracks, &t, opts).unwrap();
    let held = current(gpu);
    let second = gpu.sample_tracks(&tracks, &t, opts).unwrap();
    let clone = tracks.clone();
    let third = gpu.sample_tracks(&clone, &t, opts).unwrap();
    assert_eq!(first, want, "first call");
    assert_eq!(second, want, "second call (kept copy)");
    assert_eq!(third, want, "a clone shares the copy");
    assert_quats_near(&second, &cs::sample_tracks(&tracks, &t, opts).unwrap());
    // Every form, and the other interpolations, on the same copy.
    let mut out = vec![Quat::IDENTITY; want.len()];
    gpu.sample_tracks_into(&tracks, &t, opts, &mut out).unwrap();
    assert_eq!(out, want);
    let mut dst = gpu.buffer::<Quat>(want.len()).unwrap();
    gpu.sample_tracks_buf(&tracks, &t, opts, &mut dst).unwrap();
    assert_eq!(dst.read().unwrap(), want);
    drop(dst);
    for interpolation in [vkxform::Interpolation::Nlerp, vkxform::Interpolation::Step] {
        let o = SampleOptions {
            interpolation,
            ..opts
        };
        assert_eq!(
            gpu.sample_tracks(&tracks, &t, o).unwrap(),
            gpu.sample_uploaded_tracks(&uploaded, &t, o).unwrap(),
            "{interpolation:?}"
        );
    }
    let track: Vec<u32> = (0..200).map(|i| (i * 7 % 64) as u32).collect();
    let time: Vec<f32> = (0..200).map(|i| i as f32 * 0.17 - 2.0).collect();
    let at = gpu.sample_tracks_at(&tracks, &track, &time, opts).unwrap();
    assert_quats_near(&at, &cs::sample_tracks_at(&tracks, &track, &time, opts).unwrap());
    assert_eq!(current(gpu), held, "no new device memory once the copy is kept");
    assert_no_validation_errors(gpu);
}

#[test]
fn poses_keep_their_packed_copy() {
    let Some(gpu) = gpu() else { return };
    let tracks = transforms(10, 40, 9);
    let t = times();
    let opts = SampleOptions::default();
    let uploaded = gpu.upload_transform_tracks(&tracks).unwrap();
    let want = gpu.sample_uploaded_poses(&uploaded, &t, opts).unwrap();
    for call in 0..3 {
        assert_eq!(gpu.sample_poses(&tracks, &t, opts).unwrap(), want, "call {call}");
    }
    let cpu = cs::sample_poses(&tracks, &t, opts).unwrap();
    for (i, (g, w)) in want.iter().zip(&cpu).enumerate() {
        assert!(g.abs_diff_eq(*w, 1e-4), "pose {i}: {g} vs {w}");
    }
    // The rotation channel alone is its own value with its own copy.
    assert_eq!(
        gpu.sample_tracks(tracks.rotations(), &t, opts).unwrap(),
        gpu.sample_uploaded_tracks(&gpu.upload_tracks(tracks.rotations()).unwrap(), &t, opts)
            .unwrap()
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn a_value_made_from_another_never_sees_its_copy() {
    let Some(gpu) = gpu() else { return };
    let tracks = rotations(20, 16, 5);
    let t = times();
    let opts = SampleOptions::default();
    let before = gpu.sample_tracks(&tracks, &t, opts).unwrap();
    let change = Axes::RIGHT_Y_UP.to(&Axes::RIGHT_Z_UP);
    let converted = change.convert_rotation_tracks(&tracks);
    let after = gpu.sample_tracks(&converted, &t, opts).unwrap();
    assert_ne!(before, after);
    assert_quats_near(&after, &cs::sample_tracks(&converted, &t, opts).unwrap());
    assert_eq!(gpu.sample_tracks(&tracks, &t, opts).unwrap(), before);
    assert_no_validation_errors(gpu);
}

#[test]
fn tracks_dropped_before_the_gpu_free_their_copy() {
    let Some(gpu) = gpu_with(test_options()) else {
        return;
    };
    let t = times();
    let opts = SampleOptions::default();
    // Warm the streaming slots first, so that only the copy is counted below.
    let warm = rotations(30, 100, 50);
    gpu.sample_tracks(&warm, &t, opts).unwrap();
    drop(warm);
    let base = current(&gpu);
    let tracks = rotations(31, 100, 50);
    gpu.sample_tracks(&tracks, &t, opts).unwrap();
    let held = current(&gpu);
    assert!(
        held >= base + 100 * 50 * 16,
        "the copy is held: {base} -> {held} bytes"
    );
    let clone = tracks.clone();
    drop(tracks);
    assert_eq!(current(&gpu), held, "a clone keeps the copy");
    gpu.sample_tracks(&clone, &t, opts).unwrap();
    drop(clone);
    assert_eq!(current(&gpu), base, "the last clone's drop frees the copy");
    assert_no_validation_errors(&gpu);
}

#[test]
fn a_gpu_dropped_before_the_tracks_frees_their_copy() {
    let tracks = rotations(40, 30, 12);
    let t = times();
    let opts = SampleOptions::default();
    let first = {
        let Some(gpu) = gpu_with(test_options()) else {
            return;
        };
        let r = gpu.sample_tracks(&tracks, &t, opts).unwrap();
        assert_no_validation_errors(&gpu);
        r
        // The Gpu goes first: it frees the copy, and the tracks keep nothing of it.
    };
    let Some(gpu) = gpu_with(test_options()) else {
        return;
    };
    assert_eq!(gpu.sample_tracks(&tracks, &t, opts).unwrap(), first);
    assert_eq!(gpu.sample_tracks(&tracks, &t, opts).unwrap(), first);
    assert_no_validation_errors(&gpu);
    drop(gpu);
    drop(tracks);
}

#[test]
fn two_gpus_keep_their_own_copies() {
    let (Some(a), Some(b)) = (gpu_with(test_options()), gpu_with(test_options())) else {
        return;
    };
    let t = times();
    let opts = SampleOptions::default();
    let warm = rotations(50, 80, 20);
    b.sample_tracks(&warm, &t, opts).unwrap();
    drop(warm);
    let base_b = current(&b);
    let tracks = rotations(51, 80, 20);
    let ra = a.sample_tracks(&tracks, &t, opts).unwrap();
    let rb = b.sample_tracks(&tracks, &t, opts).unwrap();
    assert_eq!(ra, rb);
    drop(a);
    assert_eq!(b.sample_tracks(&tracks, &t, opts).unwrap(), rb);
    assert!(current(&b) > base_b);
    drop(tracks);
    assert_eq!(current(&b), base_b);
    assert_no_validation_errors(&b);
}

#[test]
fn copies_count_against_the_memory_budget() {
    // Room for one copy of 4 MiB of keys beside the streaming slots, not for two.
    let budget = 6 << 20;
    let options = GpuOptions {
        memory_budget: budget,
        // Every call streams through the slots, none reads the caller's memory in place.
        zero_copy: false,
        ..test_options()
    };
    let Some(gpu) = gpu_with(options) else { return };
    let t = times();
    let opts = SampleOptions::default();
    let a = rotations(60, 256, 1000); // 4 MiB of keys
    let b = rotations(61, 256, 1000);
    let ra = gpu.sample_tracks(&a, &t, opts).unwrap();
    let rb = gpu.sample_tracks(&b, &t, opts).unwrap();
    assert_eq!(gpu.sample_tracks(&a, &t, opts).unwrap(), ra);
    assert_eq!(gpu.sample_tracks(&b, &t, opts).unwrap(), rb);
    assert_quats_near(&rb, &cs::sample_tracks(&b, &t, opts).unwrap());
    assert!(
        gpu.memory_stats().peak <= budget,
        "copies and slots within the budget: {:?}",
        gpu.memory_stats()
    );
    // A call whose working set needs the budget evicts the idle copy instead of waiting.
    let points = common::random_points(62, 200_000, 10.0);
    let moved = gpu.transform_points(&glam::Mat4::IDENTITY, &points).unwrap();
    assert_eq!(moved, points);
    assert_eq!(
        gpu.sample_tracks(&b, &t, opts).unwrap(),
        rb,
        "made again after eviction"
    );
    // Tracks larger than the whole budget are uploaded per call, as without the cache.
    let big = rotations(63, 512, 1000); // 8 MiB of keys
    let e = gpu.sample_tracks(&big, &t, opts).unwrap_err();
    assert!(
        matches!(&e, vkxform::Error::InvalidInput { argument, .. } if argument == "memory_budget"),
        "{e}"
    );
    assert!(gpu.memory_stats().peak <= budget, "{:?}", gpu.memory_stats());
    assert_no_validation_errors(&gpu);
}

#[test]
fn threads_share_one_copy() {
    let Some(gpu) = gpu() else { return };
    let tracks = rotations(70, 200, 40);
    let t = times();
    let opts = SampleOptions::default();
    let want = cs::sample_tracks(&tracks, &t, opts).unwrap();
    let me = std::thread::current().name().unwrap_or("threads").to_string();
    std::thread::scope(|s| {
        for k in 0..4 {
            let tracks = tracks.clone();
            let (t, want) = (&t, &want);
            std::thread::Builder::new()
                .name(format!("{me}/{k}"))
                .spawn_scoped(s, move || {
                    for _ in 0..5 {
                        assert_quats_near(&gpu.sample_tracks(&tracks, t, opts).unwrap(), want);
                    }
                })
                .unwrap();
        }
    });
    assert_no_validation_errors(gpu);
}

#[test]
fn bad_times_are_rejected_before_anything_is_kept() {
    let Some(gpu) = gpu_with(test_options()) else {
        return;
    };
    let tracks = rotations(80, 20, 4);
    let opts = SampleOptions::default();
    gpu.sample_tracks(&rotations(81, 20, 4), &[0.0], opts).unwrap();
    let base = current(&gpu);
    let err = gpu.sample_tracks(&tracks, &[0.0, f32::NAN], opts).unwrap_err();
    assert!(
        matches!(&err, vkxform::Error::InvalidInput { argument, index: Some(1), .. } if argument == "times"),
        "{err}"
    );
    assert_eq!(current(&gpu), base);
    assert_no_validation_errors(&gpu);
}
