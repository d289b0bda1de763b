//! Shared test harness: one validated `Gpu` per test binary, random inputs with fixed seeds,
//! and comparison helpers that print the allowed and the actual difference.
#![allow(dead_code)]

use glam::{Mat4, Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::sync::OnceLock;
use vkxform::{Gpu, GpuOptions};

/// Whether a missing device may skip tests (only when set explicitly).
pub fn allow_no_gpu() -> bool {
    std::env::var("VKXFORM_ALLOW_NO_GPU").is_ok_and(|v| v == "1")
}

/// Options every test context uses: validation on, the rest as the environment says.
pub fn test_options() -> GpuOptions {
    GpuOptions {
        validation: true,
        ..GpuOptions::from_env().expect("the VKXFORM_* environment of the tests is valid")
    }
}

/// Creates a context with `options`. No device fails the test unless `VKXFORM_ALLOW_NO_GPU=1`,
/// in which case `None` is returned and the caller returns early.
pub fn gpu_with(options: GpuOptions) -> Option<Gpu> {
    match Gpu::with_options(options) {
        Ok(g) => {
            assert!(g.validation_enabled(), "validation must be on in tests");
            Some(g)
        }
        Err(e) if allow_no_gpu() => {
            eprintln!("skipping: no Vulkan device ({e}) and VKXFORM_ALLOW_NO_GPU=1");
            None
        }
        Err(e) => panic!("no Vulkan device for the tests: {e}\n(set VKXFORM_ALLOW_NO_GPU=1 to skip)"),
    }
}

/// The shared validated context of this test binary.
pub fn gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(|| gpu_with(test_options())).as_ref()
}

/// Fails if the validation layer reported an error caused by this test: one raised on this
/// test's thread, on a thread named `<test>/...`, or on an unnamed thread (which cannot be
/// told apart). Errors of other tests sharing the `Gpu` are left for those tests to report.
pub fn assert_no_validation_errors(gpu: &Gpu) {
    let me = std::thread::current().name().map(str::to_string);
    let mine = |t: &Option<String>| match (t, &me) {
        (None, _) => true,
        (Some(t), Some(me)) => t == me || t.starts_with(&format!("{me}/")),
        (Some(_), None) => false,
    };
    let errors: Vec<_> = gpu
        .validation_errors()
        .into_iter()
        .filter(|m| mine(&m.thread))
        .collect();
    assert!(
        errors.is_empty(),
        "validation errors:\n{}",
        errors
            .iter()
            .map(|m| format!("[{}] {}", m.thread.as_deref().unwrap_or("unnamed thread"), m.text))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

pub fn rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

pub fn random_points(seed: u64, n: usize, scale: f32) -> Vec<Vec3> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            Vec3::new(
                r.gen_range(-scale..scale),
                r.gen_range(-scale..scale),
                r.gen_range(-scale..scale),
            )
        })
        .collect()
}

pub fn random_quat(r: &mut Pcg64) -> Quat {
    loop {
        let q = Quat::from_xyzw(
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
        );
        if q.length_squared() > 1e-3 && q.length_squared() <= 1.0 {
            return q.normalize();
        }
    }
}

/// A random affine matrix: rotation, non-uniform scale, translation.
pub fn random_affine(r: &mut Pcg64) -> Mat4 {
    let s = Vec3::new(
        r.gen_range(0.2..5.0),
        r.gen_range(0.2..5.0),
        r.gen_range(0.2..5.0),
    );
    let t = Vec3::new(
        r.gen_range(-100.0..100.0),
        r.gen_range(-100.0..100.0),
        r.gen_range(-100.0..100.0),
    );
    Mat4::from_scale_rotation_translation(s, random_quat(r), t)
}

/// Asserts `|got - want| <= bound` per component, printing the first violation.
#[track_caller]
pub fn assert_within(what: &str, i: usize, got: Vec3, want: glam::DVec3, bound: Vec3) {
    let diff = (got.as_dvec3() - want).abs();
    let b = bound.as_dvec3();
    assert!(
        diff.x <= b.x && diff.y <= b.y && diff.z <= b.z,
        "{what}[{i}]: got {got}, want {want}, |diff| {diff} exceeds allowed {b}"
    );
}

/// Largest |got - want| of each group of `per` points, relative to the group's extent (its
/// largest coordinate magnitude): how skinned positions are measured against the f64
/// references.
pub fn worst_of_extent(got: &[Vec3], want: &[glam::DVec3], per: usize) -> f64 {
    assert_eq!(got.len(), want.len());
    got.chunks(per.max(1))
        .zip(want.chunks(per.max(1)))
        .map(|(g, w)| {
            let extent = w.iter().fold(1e-30f64, |m, p| m.max(p.abs().max_element()));
            g.iter()
                .zip(w)
                .map(|(g, w)| (g.as_dvec3() - *w).abs().max_element())
                .fold(0.0, f64::max)
                / extent
        })
        .fold(0.0, f64::max)
}
