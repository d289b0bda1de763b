//! Faults found by attacking the library, each kept fixed by a test.
mod common;

use common::*;
use glam::{Mat4, Quat, Vec3};
use std::time::Duration;
use vkxform::{Error, GpuOptions, RotationTracks, SampleOptions};

/// A timeout too long to add to `Instant::now()` means no deadline, not a panic; waits for
/// working-set memory held by other threads still work.
#[test]
fn the_longest_timeout_is_no_deadline() {
    let Some(gpu) = gpu_with(GpuOptions {
        timeout: Duration::MAX,
        memory_budget: 512 << 10,
        ..test_options()
    }) else {
        return;
    };
    let p = random_points(1, 200_003, 10.0);
    let m = Mat4::from_translation(Vec3::ONE);
    let want = vkxform::cpu::transform_points(&m, &p).unwrap();
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| assert_eq!(gpu.transform_points(&m, &p).unwrap(), want));
        }
    });
    assert_no_validation_errors(&gpu);
}

/// A result too large for host memory is `Error::OutOfMemory`, not an abort.
#[test]
fn a_result_too_large_for_memory_is_an_error() {
    let Some(gpu) = gpu() else { return };
    let n = 4_000_000usize;
    let times: Vec<f32> = (0..n).map(|i| i as f32).collect();
    let tracks = RotationTracks::new((0..n).map(|i| (&times[i..i + 1], &[Quat::IDENTITY][..]))).unwrap();
    // 4M tracks x 4M times x 16 bytes: 256 TB, more than any address space.
    let err = gpu
        .sample_tracks(&tracks, &times, SampleOptions::default())
        .unwrap_err();
    assert!(matches!(err, Error::OutOfMemory { kind: "host", .. }), "{err}");
    let err = vkxform::cpu::sample::sample_tracks(&tracks, &times, SampleOptions::default()).unwrap_err();
    assert!(!matches!(err, Error::Unsupported { .. }), "{err}");
    assert_no_validation_errors(gpu);
}

/// Tracks that do not fit the memory budget get the same message from every form: it says
/// that the constant data is what does not fit.
#[test]
fn tracks_over_the_budget_say_so_in_every_form() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 1 << 20,
        ..test_options()
    }) else {
        return;
    };
    let keys = 100_000;
    let times: Vec<f32> = (0..keys).map(|i| i as f32).collect();
    let quats = vec![Quat::IDENTITY; keys];
    let tracks = RotationTracks::new([(&times[..], &quats[..])]).unwrap();
    let at = [0.5f32];
    let opts = SampleOptions::default();
    let plain = gpu.sample_tracks(&tracks, &at, opts).unwrap_err();
    let mut dst = gpu.buffer::<Quat>(1).unwrap();
    let buf = gpu.sample_tracks_buf(&tracks, &at, opts, &mut dst).unwrap_err();
    let mut out = [Quat::IDENTITY];
    let into = gpu.sample_tracks_into(&tracks, &at, opts, &mut out).unwrap_err();
    for e in [&buf, &into] {
        assert_eq!(e.to_string(), plain.to_string());
    }
    let text = plain.to_string();
    assert!(
        text.contains("memory_budget") && text.contains("constant data"),
        "{text}"
    );
    // Uploaded once, the same tracks sample within the same budget.
    let up = gpu.upload_tracks(&tracks).unwrap();
    assert_eq!(
        gpu.sample_uploaded_tracks(&up, &at, opts).unwrap(),
        [Quat::IDENTITY]
    );
    assert_no_validation_errors(&gpu);
}
