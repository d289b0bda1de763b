//! Soak: many threads share one `Gpu` for a while, running a mix of operations and forms on
//! random sizes against the CPU reference, under a small memory budget so that they contend.
//! Ignored by default; run it with
//! `VKXFORM_SOAK_SECS=300 VKXFORM_SOAK_THREADS=16 cargo test --release --test soak -- --ignored --nocapture`.
mod common;

use common::*;
use glam::{Quat, Vec3, Vec4};
use rand::Rng;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use vkxform::cpu::{quat as cq, slerp as csl};
use vkxform::{cpu, GpuOptions};

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Within `tol` relative to the operands' size: the points are within 100 of the origin, the
/// matrices scale by at most 5 and translate by at most 100.
fn close(a: &[Vec3], b: &[Vec3], tol: f32) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (*x - *y).abs().max_element() <= tol * 1000.0)
}

fn quats_close(a: &[Quat], b: &[Quat]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            let (x, y) = (Vec4::from(*x), Vec4::from(*y));
            (x - y).abs().max_element().min((x + y).abs().max_element()) <= 2e-6
        })
}

#[test]
#[ignore = "runs for VKXFORM_SOAK_SECS seconds (default 30); see the file's doc"]
fn many_threads_mixed_operations_for_a_while() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 8 << 20,
        ..test_options()
    }) else {
        return;
    };
    let secs = env("VKXFORM_SOAK_SECS", 30);
    let threads = env("VKXFORM_SOAK_THREADS", 8);
    let calls = AtomicU64::new(0);
    let items = AtomicU64::new(0);
    let end = Instant::now() + Duration::from_secs(secs);
    std::thread::scope(|s| {
        for t in 0..threads {
            let (gpu, calls, items) = (&gpu, &calls, &items);
            s.spawn(move || {
                let mut r = rng(7000 + t);
                while Instant::now() < end {
                    let n = if r.gen_bool(0.2) { r.gen_range(0..10) } else { r.gen_range(1..300_000) };
                    let p = random_points(r.gen(), n, 100.0);
                    let qs: Vec<Quat> = (0..n).map(|_| random_quat(&mut r)).collect();
                    match r.gen_range(0..5) {
                        0 => {
                            let m = random_affine(&mut r);
                            let got = gpu.transform_points(&m, &p).unwrap();
                            let want = cpu::transform_points(&m, &p).unwrap();
                            assert!(close(&got, &want, 1e-6));
                        }
                        1 => {
                            let mut out = vec![Vec3::ZERO; n];
                            gpu.rotate_vectors_each_into(&qs, &p, &mut out).unwrap();
                            let want = cq::rotate_vectors_each(&qs, &p).unwrap();
                            assert!(close(&out, &want, 1e-6));
                        }
                        2 => {
                            let t: Vec<f32> = (0..n).map(|_| r.gen_range(0.0..1.0)).collect();
                            let got = gpu.slerp_each(&qs, &qs[..].iter().rev().copied().collect::<Vec<_>>(), &t).unwrap();
                            let b: Vec<Quat> = qs.iter().rev().copied().collect();
                            assert!(quats_close(&got, &csl::slerp_each(&qs, &b, &t).unwrap()));
                        }
                        3 => {
                            let src = gpu.buffer_from(&p).unwrap();
                            let mut dst = gpu.buffer::<Vec3>(n).unwrap();
                            let q = random_quat(&mut r);
                            gpu.rotate_vectors_buf(q, &src, &mut dst).unwrap();
                            let want = cq::rotate_vectors(q, &p).unwrap();
                            assert!(close(&dst.read().unwrap(), &want, 1e-6));
                        }
                        _ => {
                            let mut bad = qs.clone();
                            if n > 0 {
                                let at = r.gen_range(0..n);
                                bad[at] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
                                let err = gpu.quat_normalize_each(&bad).unwrap_err();
                                assert!(matches!(err, vkxform::Error::InvalidInput { index: Some(i), .. } if i <= at), "{err}");
                            }
                        }
                    }
                    calls.fetch_add(1, Ordering::Relaxed);
                    items.fetch_add(n as u64, Ordering::Relaxed);
                }
            });
        }
    });
    let (c, i) = (calls.load(Ordering::Relaxed), items.load(Ordering::Relaxed));
    eprintln!(
        "soak: {threads} threads, {secs} s: {c} calls, {:.2} G items, peak {} bytes of a {} byte budget",
        i as f64 / 1e9,
        gpu.memory_stats().peak,
        gpu.options().memory_budget
    );
    assert!(c > 0);
    assert!(gpu.memory_stats().peak <= gpu.options().memory_budget + (1 << 20) * threads * 4);
    assert_no_validation_errors(&gpu);
}
