//! Small calls on the CPU reference (`GpuOptions::cpu_below`): off by default, a fixed item
//! count, or a crossover measured once per operation; the same results and the same errors.
mod common;

use common::*;
use glam::{Mat4, Quat, Vec3};
use vkxform::cpu::{quat as cq, slerp as csl};
use vkxform::{cpu, CpuBelow, Error, GpuOptions};

fn named(e: Error) -> (String, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

#[test]
fn below_a_fixed_count_calls_run_on_the_cpu_reference() {
    let Some(gpu) = gpu_with(GpuOptions {
        cpu_below: CpuBelow::Items(5000),
        ..test_options()
    }) else {
        return;
    };
    let mut r = rng(1);
    let m = random_affine(&mut r);
    let p = random_points(2, 4999, 50.0);
    let qs: Vec<Quat> = (0..p.len()).map(|_| random_quat(&mut r)).collect();
    // Bit for bit the reference's results, and the device never used.
    assert_eq!(
        gpu.transform_points(&m, &p).unwrap(),
        cpu::transform_points(&m, &p).unwrap()
    );
    let mut out = vec![Vec3::ZERO; p.len()];
    gpu.rotate_vectors_each_into(&qs, &p, &mut out).unwrap();
    assert_eq!(out, cq::rotate_vectors_each(&qs, &p).unwrap());
    let t = vec![0.3f32; p.len()];
    assert_eq!(
        gpu.slerp_each(&qs, &qs, &t).unwrap(),
        csl::slerp_each(&qs, &qs, &t).unwrap()
    );
    let mut d = p.clone();
    gpu.transform_points_in_place(&m, &mut d).unwrap();
    assert_eq!(d, cpu::transform_points(&m, &p).unwrap());
    assert_eq!(gpu.memory_stats().peak, 0, "the device was used below the count");
    // The same errors as the device.
    let mut bad = qs.clone();
    bad[77] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let on_cpu = named(gpu.rotate_vectors_each(&bad, &p).unwrap_err());
    let device = gpu_with(test_options()).unwrap();
    let on_device = named(device.rotate_vectors_each(&bad, &p).unwrap_err());
    assert_eq!(on_cpu, on_device);
    assert_eq!(on_cpu, ("qs".to_string(), Some(77)));
    let mut out = vec![Vec3::ONE; p.len()];
    assert!(gpu.rotate_vectors_each_into(&bad, &p, &mut out).is_err());
    assert!(
        out.iter().all(|v| *v == Vec3::ONE),
        "out changed by a failed call"
    );
    // From the count on, the device.
    let big = random_points(3, 5000, 50.0);
    let got = gpu.transform_points(&m, &big).unwrap();
    assert!(
        gpu.memory_stats().peak > 0,
        "5,000 items did not reach the device"
    );
    for (i, g) in got.iter().enumerate() {
        assert_within(
            "device",
            i,
            *g,
            cpu::exact::transform_point(&m, big[i]),
            cpu::bound::point(&m, big[i]),
        );
    }
    assert_no_validation_errors(&gpu);
}

#[test]
fn off_by_default_and_auto_measures_a_crossover_per_operation() {
    let Some(gpu) = gpu() else { return };
    assert_eq!(gpu.options().cpu_below, CpuBelow::Off);
    let before = gpu.memory_stats().peak;
    let m = Mat4::from_translation(Vec3::ONE);
    gpu.transform_points(&m, &[Vec3::ONE]).unwrap();
    assert!(
        gpu.memory_stats().peak > 0 || before > 0,
        "a one-item call did not reach the device"
    );
    assert_eq!(gpu.cpu_crossover("transform_points"), None);

    let auto = gpu_with(GpuOptions {
        cpu_below: CpuBelow::Auto,
        ..test_options()
    })
    .unwrap();
    let p = random_points(4, 10_000, 50.0);
    assert_eq!(auto.cpu_crossover("transform_points"), None);
    // The first call in the measuring range runs on the CPU and sets the crossover.
    assert_eq!(
        auto.transform_points(&m, &p).unwrap(),
        cpu::transform_points(&m, &p).unwrap()
    );
    let k = auto.cpu_crossover("transform_points").expect("measured");
    assert!(k >= 1, "{k}");
    assert_eq!(
        auto.cpu_crossover("rotate_vectors"),
        None,
        "measured per operation"
    );
    // Tiny calls before any measurement run on the CPU too.
    let q = Quat::from_rotation_z(0.4);
    assert_eq!(
        auto.rotate_vectors(q, &p[..10]).unwrap(),
        cq::rotate_vectors(q, &p[..10]).unwrap()
    );
    assert_no_validation_errors(&auto);
}

#[test]
fn the_environment_sets_it() {
    assert_eq!(CpuBelow::parse("auto"), Some(CpuBelow::Auto));
    assert_eq!(CpuBelow::parse("off"), Some(CpuBelow::Off));
    assert_eq!(CpuBelow::parse("20k"), Some(CpuBelow::Items(20_000)));
    assert_eq!(CpuBelow::parse("3M"), Some(CpuBelow::Items(3_000_000)));
    assert_eq!(CpuBelow::parse("lots"), None);
}
