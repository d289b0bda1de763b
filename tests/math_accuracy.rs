//! Accuracy of the shaders' own trigonometry at the edges of the f32 range: axis-angle
//! quaternions for every finite angle.
mod common;

use common::*;
use glam::{DQuat, Quat, Vec3, Vec4};
use rand::Rng;
use rand_pcg::Pcg64;
use std::f32::consts::{FRAC_PI_2, TAU};
use vkxform::cpu::quat as cq;

/// Component-wise difference, sign included.
fn diff(a: Quat, b: DQuat) -> f64 {
    (Vec4::from(a).as_dvec4() - glam::DVec4::new(b.x, b.y, b.z, b.w))
        .abs()
        .max_element()
}

fn unit_error(q: Quat) -> f64 {
    (q.as_dquat().length() - 1.0).abs()
}

/// A float with a random mantissa in the binade [2^e, 2^(e+1)).
fn in_binade(r: &mut Pcg64, e: i32) -> f32 {
    let biased = (e + 127) as u32;
    f32::from_bits((biased << 23) | r.gen_range(0..0x0080_0000u32))
}

/// Angles that stress the reduction: zero, both signs of zero, multiples of pi/2 and 2 pi (as
/// f32, so not exact multiples), the ends of the fast path, the magnitudes where the reduction
/// by pi/2 in f32 used to fail, the largest finite floats, and every binade from 2^-30 up.
fn hard_angles(r: &mut Pcg64) -> Vec<f32> {
    let mut v = vec![
        0.0,
        -0.0,
        f32::MIN_POSITIVE,
        1e-45,
        f32::MAX,
        -f32::MAX,
        f32::from_bits(f32::MAX.to_bits() - 1),
        8191.999,
        8192.0,
        16384.0,
        -16384.0,
        7.7e5,
        1e6,
        -1e6,
        1e7,
        3.5e7,
        1e10,
        1e13,
        -1e13,
        1e20,
        1e30,
        // The f32 nearest a multiple of pi/2 that the fast path sees last and the slow path
        // sees first.
        5215.0 * FRAC_PI_2,
        5216.0 * FRAC_PI_2,
    ];
    for k in -16i32..=16 {
        v.push(k as f32 * FRAC_PI_2);
        v.push(k as f32 * TAU);
    }
    for k in [1e3f64, 1e5, 1e7, 1e9, 1e12, 1e15, 1e20, 1e30] {
        v.push((k * std::f64::consts::FRAC_PI_2) as f32);
        v.push((k * std::f64::consts::TAU) as f32);
    }
    for e in -30..=127 {
        for _ in 0..64 {
            let x = in_binade(r, e);
            v.push(x);
            v.push(-x);
        }
    }
    v
}

/// Largest difference of the device and the CPU reference from the f64 axis-angle quaternion,
/// checking every item against `bound` and unit length.
fn check_axis_angle(axes: &[Vec3], angles: &[f32], bound: f64) -> (f64, f64) {
    let gpu = gpu().expect("checked by the caller");
    let got = gpu.quats_from_axis_angle(axes, angles).unwrap();
    let cpu = cq::quats_from_axis_angle(axes, angles).unwrap();
    let (mut worst_gpu, mut worst_cpu) = (0.0f64, 0.0f64);
    for i in 0..angles.len() {
        let want = cq::exact::from_axis_angle(axes[i], angles[i]);
        let (dg, dc) = (diff(got[i], want), diff(cpu[i], want));
        assert!(
            got[i].is_finite() && dg <= bound && unit_error(got[i]) <= 1e-6,
            "device axis-angle[{i}] angle {:e}: got {}, want {want:?}, |diff| {dg:e} > {bound:e} \
             or |q| = {}",
            angles[i],
            got[i],
            got[i].length()
        );
        assert!(
            dc <= bound,
            "CPU axis-angle[{i}] angle {:e}: got {}, want {want:?}, |diff| {dc:e}",
            angles[i],
            cpu[i]
        );
        worst_gpu = worst_gpu.max(dg);
        worst_cpu = worst_cpu.max(dc);
    }
    (worst_gpu, worst_cpu)
}

#[test]
fn axis_angle_is_accurate_for_every_finite_angle() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(71);
    let angles = hard_angles(&mut r);
    let n = angles.len();
    let mut axes: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
            )
        })
        .collect();
    // Every third item on a unit axis: the quaternion is then (sin(a/2), 0, 0, cos(a/2)) and
    // checks sin and cos themselves.
    for a in axes.iter_mut().step_by(3) {
        *a = Vec3::X;
    }
    let (g, c) = check_axis_angle(&axes, &angles, 1e-6);
    eprintln!("axis-angle, {n} hard angles up to f32::MAX: max |diff| device {g:.2e}, CPU {c:.2e}");
    assert_no_validation_errors(gpu);
}

#[test]
fn axis_angle_is_accurate_up_to_a_million_radians() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(72);
    let n = 1 << 20;
    let angles: Vec<f32> = (0..n).map(|_| r.gen_range(-1e6f32..1e6)).collect();
    let axes: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
            )
        })
        .collect();
    let (g, c) = check_axis_angle(&axes, &angles, 1e-6);
    eprintln!("axis-angle, {n} angles in [-1e6, 1e6]: max |diff| device {g:.2e}, CPU {c:.2e}");
    assert_no_validation_errors(gpu);
}
