//! Cartesian, cylindrical and spherical coordinates on the device against f64 conversions of
//! the same f32 inputs: random points of every size and direction, the special points
//! (origin, axes, poles, phi = +-pi, negative zeros, NaN), round trips, both shader variants
//! and more than one chunk.
mod common;

use common::*;
use glam::{DVec3, Vec3};
use rand::Rng;
use std::f32::consts::{FRAC_PI_2, PI};
use vkxform::cpu::coords::{self as cc, bound, exact};
use vkxform::{Gpu, GpuOptions, ShaderVariant};

/// Points in every direction with magnitudes from 1e-30 to 1e30, some near the axes and the
/// xy-plane, some with components of very different sizes.
fn points(seed: u64, n: usize) -> Vec<Vec3> {
    let mut r = rng(seed);
    (0..n)
        .map(|i| {
            let mut v = Vec3::new(
                r.gen_range(-1.0..1.0),
                r.gen_range(-1.0..1.0),
                r.gen_range(-1.0..1.0),
            );
            match i % 5 {
                1 => v.x *= 1e-5,
                2 => v.y *= 1e-4,
                3 => v.z *= 1e-6,
                _ => {}
            }
            v * 10f32.powf(r.gen_range(-30.0..30.0))
        })
        .collect()
}

/// Contexts to run on: the shared one, and lane shaders with a budget small enough for
/// several chunks.
fn contexts() -> Vec<Gpu> {
    let mut out = Vec::new();
    for variant in [ShaderVariant::Wide, ShaderVariant::Lane] {
        if let Some(g) = gpu_with(GpuOptions {
            variant,
            memory_budget: 256 << 10,
            ..test_options()
        }) {
            out.push(g);
        }
    }
    out
}

/// Checks r, theta, phi of `got` against the f64 conversion of `p`; returns the largest angle
/// error.
#[track_caller]
fn check_spherical(i: usize, p: Vec3, got: Vec3) -> f64 {
    let want = exact::to_spherical(p.as_dvec3());
    let g = got.as_dvec3();
    assert!(
        (g.x - want.x).abs() <= bound::LENGTH * want.x,
        "r of p[{i}] = {p}: got {}, want {}",
        g.x,
        want.x
    );
    let dt = (g.y - want.y).abs();
    let dp = bound::angle_diff(g.z, want.z);
    assert!(
        dt <= bound::ANGLE && dp <= bound::ANGLE,
        "angles of p[{i}] = {p}: got {got}, want {want}, errors {dt:e} {dp:e}"
    );
    assert!((0.0..=PI).contains(&got.y), "theta of p[{i}] = {got}");
    assert!(got.z > -PI && got.z <= PI, "phi of p[{i}] = {got}");
    dt.max(dp)
}

#[test]
fn spherical_matches_f64_and_round_trips() {
    if gpu().is_none() {
        return;
    }
    let p = points(1, 200_003);
    for gpu in contexts() {
        let s = gpu.cartesian_to_spherical(&p).unwrap();
        let mut worst = 0.0f64;
        for (i, (p, s)) in p.iter().zip(&s).enumerate() {
            worst = worst.max(check_spherical(i, *p, *s));
        }
        eprintln!(
            "{:?}: spherical angles within {worst:.2e} rad of f64",
            gpu.shader_variant()
        );
        let back = gpu.spherical_to_cartesian(&s).unwrap();
        let mut trip = 0.0f64;
        for (i, (p, q)) in p.iter().zip(&back).enumerate() {
            let e = (q.as_dvec3() - p.as_dvec3()).abs().max_element() / p.as_dvec3().length();
            trip = trip.max(e);
            assert!(
                e <= bound::ROUND_TRIP,
                "round trip of p[{i}] = {p}: {q}, {e:e} of |p|"
            );
        }
        eprintln!(
            "{:?}: spherical round trip within {trip:.2e} of |p|",
            gpu.shader_variant()
        );
        // The f32 port of the shader's algorithm agrees with it.
        let cpu = cc::cartesian_to_spherical(&p).unwrap();
        for (i, (a, b)) in cpu.iter().zip(&s).enumerate() {
            let d = (a.y - b.y)
                .abs()
                .max(bound::angle_diff(f64::from(a.z), f64::from(b.z)) as f32);
            assert!(d <= 2.5e-7, "cpu {a} and gpu {b} differ for p[{i}]");
        }
        assert_no_validation_errors(&gpu);
    }
}

#[test]
fn cylindrical_matches_f64_and_round_trips() {
    if gpu().is_none() {
        return;
    }
    let p = points(2, 100_001);
    for gpu in contexts() {
        let c = gpu.cartesian_to_cylindrical(&p).unwrap();
        for (i, (p, c)) in p.iter().zip(&c).enumerate() {
            let want = exact::to_cylindrical(p.as_dvec3());
            let g = c.as_dvec3();
            assert!(
                (g.x - want.x).abs() <= bound::LENGTH * want.x,
                "rho of p[{i}] = {p}: {c}"
            );
            assert!(
                bound::angle_diff(g.y, want.y) <= bound::ANGLE,
                "phi of p[{i}] = {p}: {c} vs {want}"
            );
            assert_eq!(c.z.to_bits(), p.z.to_bits(), "z of p[{i}] is copied");
        }
        let back = gpu.cylindrical_to_cartesian(&c).unwrap();
        for (i, (p, q)) in p.iter().zip(&back).enumerate() {
            let e = (q.as_dvec3() - p.as_dvec3()).abs().max_element() / p.as_dvec3().length();
            assert!(e <= bound::ROUND_TRIP, "round trip of p[{i}] = {p}: {q}");
        }
        assert_no_validation_errors(&gpu);
    }
}

/// Conversions back to Cartesian of arbitrary coordinates (negative radii, angles outside
/// their ranges) follow the formulas.
#[test]
fn to_cartesian_matches_f64_for_any_coordinates() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(3);
    let s: Vec<Vec3> = (0..50_001)
        .map(|_| {
            Vec3::new(
                r.gen_range(-1e3..1e3),
                r.gen_range(-7.0..7.0),
                r.gen_range(-20.0..20.0),
            )
        })
        .collect();
    for (what, got, f) in [
        (
            "spherical",
            gpu.spherical_to_cartesian(&s).unwrap(),
            exact::from_spherical as fn(DVec3) -> DVec3,
        ),
        (
            "cylindrical",
            gpu.cylindrical_to_cartesian(&s).unwrap(),
            exact::from_cylindrical,
        ),
    ] {
        for (s, g) in s.iter().zip(&got) {
            let want = f(s.as_dvec3());
            let scale = f64::from(s.x.abs().max(1e-30))
                + if what == "cylindrical" {
                    f64::from(s.z.abs())
                } else {
                    0.0
                };
            let e = (g.as_dvec3() - want).abs().max_element() / scale;
            assert!(e <= 5e-7, "{what} {s} -> {g}, want {want} ({e:e})");
        }
    }
    assert_no_validation_errors(gpu);
}

/// Bits of each component, so that -0 and +0 differ.
fn bits(v: Vec3) -> [u32; 3] {
    v.to_array().map(f32::to_bits)
}

#[test]
fn special_points_are_exact() {
    if gpu().is_none() {
        return;
    }
    let (o, z) = (0.0f32, -0.0f32);
    // (point, spherical, cylindrical), compared bit for bit.
    let cases = [
        (Vec3::new(o, o, o), Vec3::ZERO, Vec3::ZERO),
        (Vec3::new(z, z, z), Vec3::ZERO, Vec3::new(0.0, 0.0, z)),
        (Vec3::new(z, o, z), Vec3::ZERO, Vec3::new(0.0, 0.0, z)),
        (Vec3::X, Vec3::new(1.0, FRAC_PI_2, 0.0), Vec3::new(1.0, 0.0, 0.0)),
        (
            Vec3::new(1.0, z, 0.0),
            Vec3::new(1.0, FRAC_PI_2, z),
            Vec3::new(1.0, z, 0.0),
        ),
        (
            Vec3::NEG_X,
            Vec3::new(1.0, FRAC_PI_2, PI),
            Vec3::new(1.0, PI, 0.0),
        ),
        (
            Vec3::new(-1.0, z, 0.0),
            Vec3::new(1.0, FRAC_PI_2, PI),
            Vec3::new(1.0, PI, 0.0),
        ),
        (
            Vec3::new(-2.0, -1e-30, 0.0),
            Vec3::new(2.0, FRAC_PI_2, PI),
            Vec3::new(2.0, PI, 0.0),
        ),
        (
            Vec3::Y,
            Vec3::new(1.0, FRAC_PI_2, FRAC_PI_2),
            Vec3::new(1.0, FRAC_PI_2, 0.0),
        ),
        (
            Vec3::NEG_Y,
            Vec3::new(1.0, FRAC_PI_2, -FRAC_PI_2),
            Vec3::new(1.0, -FRAC_PI_2, 0.0),
        ),
        (
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 5.0),
        ),
        (
            Vec3::new(z, 0.0, 5.0),
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 5.0),
        ),
        (
            Vec3::new(0.0, z, -5.0),
            Vec3::new(5.0, PI, 0.0),
            Vec3::new(0.0, 0.0, -5.0),
        ),
        (
            Vec3::new(z, z, -5.0),
            Vec3::new(5.0, PI, 0.0),
            Vec3::new(0.0, 0.0, -5.0),
        ),
        (
            Vec3::new(3.0, 0.0, z),
            Vec3::new(3.0, FRAC_PI_2, 0.0),
            Vec3::new(3.0, 0.0, z),
        ),
        // Squares that would vanish without scaling.
        (
            Vec3::new(0.0, 1e-30, 0.0),
            Vec3::new(1e-30, FRAC_PI_2, FRAC_PI_2),
            Vec3::new(1e-30, FRAC_PI_2, 0.0),
        ),
        (
            Vec3::new(0.0, 0.0, -3e30),
            Vec3::new(3e30, PI, 0.0),
            Vec3::new(0.0, 0.0, -3e30),
        ),
    ];
    let p: Vec<Vec3> = cases.iter().map(|c| c.0).collect();
    for variant in [ShaderVariant::Wide, ShaderVariant::Lane] {
        let g = gpu_with(GpuOptions {
            variant,
            ..test_options()
        })
        .unwrap();
        let s = g.cartesian_to_spherical(&p).unwrap();
        let c = g.cartesian_to_cylindrical(&p).unwrap();
        for (k, (p, ws, wc)) in cases.iter().enumerate() {
            assert_eq!(
                bits(s[k]),
                bits(*ws),
                "{variant:?}: spherical of {p} is {}, want {ws}",
                s[k]
            );
            assert_eq!(
                bits(c[k]),
                bits(*wc),
                "{variant:?}: cylindrical of {p} is {}, want {wc}",
                c[k]
            );
        }
        // Back: the axes come back exactly where the angles are exact floats, and a y of -0
        // survives.
        let back = g.cylindrical_to_cartesian(&c).unwrap();
        assert_eq!(bits(back[4]), bits(Vec3::new(1.0, z, 0.0)));
        let sb = g
            .spherical_to_cartesian(&[Vec3::new(2.0, 0.0, 0.0), Vec3::new(1.0, FRAC_PI_2, z)])
            .unwrap();
        assert_eq!(bits(sb[0]), bits(Vec3::new(0.0, 0.0, 2.0)));
        assert_eq!(sb[1].y.to_bits(), z.to_bits(), "phi = -0 gives y = -0: {}", sb[1]);
        // NaN propagates to everything it touches; infinity gives an infinite radius.
        let odd = g
            .cartesian_to_spherical(&[Vec3::new(f32::NAN, 1.0, 1.0), Vec3::new(f32::INFINITY, 0.0, 0.0)])
            .unwrap();
        assert!(odd[0].x.is_nan() && odd[0].z.is_nan(), "{}", odd[0]);
        assert_eq!(odd[1], Vec3::new(f32::INFINITY, FRAC_PI_2, 0.0));
        assert_no_validation_errors(&g);
    }
}

#[test]
fn every_form_and_edge_size() {
    let Some(gpu) = gpu() else { return };
    for n in [0usize, 1, 2, 3, 4, 5, 7, 1_027] {
        let p = points(10 + n as u64, n);
        let s = gpu.cartesian_to_spherical(&p).unwrap();
        assert_eq!(s.len(), n);
        let mut out = vec![Vec3::ZERO; n];
        gpu.cartesian_to_spherical_into(&p, &mut out).unwrap();
        assert_eq!(out, s);
        let mut q = p.clone();
        gpu.cartesian_to_spherical_in_place(&mut q).unwrap();
        assert_eq!(q, s);
        gpu.spherical_to_cartesian_in_place(&mut q).unwrap();
        for (a, b) in p.iter().zip(&q) {
            let e = (a.as_dvec3() - b.as_dvec3()).abs().max_element();
            assert!(e <= 1e-6 * a.as_dvec3().length(), "{a} -> {b}");
        }
    }
    let mut short = vec![Vec3::ZERO; 2];
    let e = gpu
        .cartesian_to_spherical_into(&[Vec3::X; 3], &mut short)
        .unwrap_err();
    assert!(
        matches!(e, vkxform::Error::InvalidInput { ref argument, .. } if argument == "out"),
        "{e}"
    );
    assert_no_validation_errors(gpu);
}
