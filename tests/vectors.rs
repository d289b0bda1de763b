//! Dot, cross, normalise, length and projection length on the device: against f64 on random
//! vectors of every size, the cross-product identities (i x j = k, anti-commutativity,
//! orthogonality, Lagrange's identity), and the vectors without direction.
mod common;

use common::*;
use glam::Vec3;
use rand::Rng;
use vkxform::cpu::vectors::{self as cv, bound, exact};
use vkxform::{Error, GpuOptions, ShaderVariant};

fn vectors(seed: u64, n: usize) -> Vec<Vec3> {
    vectors_within(seed, n, 15.0)
}

/// Random vectors with lengths from 10^-decades to 10^decades.
fn vectors_within(seed: u64, n: usize, decades: f32) -> Vec<Vec3> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let v = Vec3::new(
                r.gen_range(-1.0..1.0),
                r.gen_range(-1.0..1.0),
                r.gen_range(-1.0..1.0),
            );
            v * 10f32.powf(r.gen_range(-decades..decades))
        })
        .collect()
}

fn named(e: Error) -> (String, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

#[test]
fn products_lengths_and_units_match_f64() {
    if gpu().is_none() {
        return;
    }
    let a = vectors(1, 100_003);
    let b = vectors(2, 100_003);
    for variant in [ShaderVariant::Wide, ShaderVariant::Lane] {
        let gpu = gpu_with(GpuOptions {
            variant,
            memory_budget: 256 << 10,
            ..test_options()
        })
        .unwrap();
        let dot = gpu.dot_each(&a, &b).unwrap();
        let cross = gpu.cross_each(&a, &b).unwrap();
        let unit = gpu.normalize_each(&a).unwrap();
        let len = gpu.length_each(&a).unwrap();
        let proj = gpu.projection_length_each(&a, &b).unwrap();
        for i in 0..a.len() {
            let (x, y) = (a[i], b[i]);
            let d = (f64::from(dot[i]) - exact::dot(x, y)).abs();
            assert!(
                d <= bound::dot(x, y),
                "{variant:?} dot[{i}] of {x}, {y}: {} vs {}",
                dot[i],
                exact::dot(x, y)
            );
            let c = (cross[i].as_dvec3() - exact::cross(x, y)).abs();
            assert!(
                c.cmple(bound::cross(x, y)).all(),
                "{variant:?} cross[{i}] of {x}, {y}: {}",
                cross[i]
            );
            let u = (unit[i].as_dvec3() - exact::normalize(x)).abs().max_element();
            assert!(
                u <= bound::UNIT,
                "{variant:?} normalize[{i}] of {x}: {} ({u:e})",
                unit[i]
            );
            let l = exact::length(x);
            assert!(
                (f64::from(len[i]) - l).abs() <= bound::LENGTH * l,
                "{variant:?} length[{i}] of {x}: {}",
                len[i]
            );
            let p = (f64::from(proj[i]) - exact::projection_length(x, y)).abs();
            assert!(
                p <= bound::projection_length(x, y),
                "{variant:?} projection[{i}] of {x} on {y}: {}",
                proj[i]
            );
        }
        // The f32 references agree within the same bounds.
        let cpu_dot = cv::dot_each(&a, &b).unwrap();
        assert!(cpu_dot
            .iter()
            .zip(&a)
            .zip(&b)
            .all(|((d, x), y)| (f64::from(*d) - exact::dot(*x, *y)).abs() <= bound::dot(*x, *y)));
        assert_no_validation_errors(&gpu);
    }
}

#[test]
fn cross_product_identities_of_the_basis_and_of_random_vectors() {
    let Some(gpu) = gpu() else { return };
    let (i, j, k) = (Vec3::X, Vec3::Y, Vec3::Z);
    let got = gpu
        .cross_each(&[i, j, k, j, k, i, i], &[j, k, i, i, j, k, i])
        .unwrap();
    assert_eq!(
        got,
        [k, i, j, -k, -i, -j, Vec3::ZERO],
        "i x j = k, j x k = i, k x i = j, reversed negated, i x i = 0"
    );
    // Products of three vectors stay within f32.
    let a = vectors_within(3, 20_001, 8.0);
    let b = vectors_within(4, 20_001, 8.0);
    let ab = gpu.cross_each(&a, &b).unwrap();
    let ba = gpu.cross_each(&b, &a).unwrap();
    let a_dot_ab = gpu.dot_each(&a, &ab).unwrap();
    let ab_len = gpu.length_each(&ab).unwrap();
    let dots = gpu.dot_each(&a, &b).unwrap();
    for n in 0..a.len() {
        let bnd = bound::cross(a[n], b[n]);
        // Anti-commutativity: b x a = -(a x b).
        let s = (ab[n].as_dvec3() + ba[n].as_dvec3()).abs();
        assert!(
            s.cmple(bnd * 2.0).all(),
            "a x b + b x a = {s} for {}, {}",
            a[n],
            b[n]
        );
        // a . (a x b) = 0, within the error of the cross product and the rounding of the dot.
        let la = a[n].as_dvec3().length();
        let allowed =
            la * bnd.length() + 3.0 * f64::from(f32::EPSILON) * la * ab[n].as_dvec3().length() + 1e-37;
        assert!(
            f64::from(a_dot_ab[n]).abs() <= allowed,
            "a.(a x b) = {} for {n}",
            a_dot_ab[n]
        );
        // Lagrange: |a x b|^2 = |a|^2 |b|^2 - (a.b)^2, relative to |a|^2 |b|^2.
        let lb = b[n].as_dvec3().length();
        let lhs = f64::from(ab_len[n]).powi(2);
        let rhs = la * la * lb * lb - f64::from(dots[n]).powi(2);
        assert!(
            (lhs - rhs).abs() <= 1e-5 * la * la * lb * lb,
            "Lagrange's identity for {n}: {lhs} vs {rhs}"
        );
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn vectors_without_direction() {
    let Some(gpu) = gpu() else { return };
    let mut v = vectors(5, 1_003);
    v[3] = Vec3::ZERO;
    assert_eq!(named(gpu.normalize_each(&v).unwrap_err()), ("v".into(), Some(3)));
    v[3] = Vec3::X;
    v[1_001] = Vec3::new(f32::NAN, 1.0, 0.0);
    assert_eq!(
        named(gpu.normalize_each(&v).unwrap_err()),
        ("v".into(), Some(1_001))
    );
    let mut out = vec![Vec3::ONE; v.len()];
    assert_eq!(
        named(gpu.normalize_each_into(&v, &mut out).unwrap_err()),
        ("v".into(), Some(1_001))
    );
    assert!(out.iter().all(|o| *o == Vec3::ONE), "out unchanged");
    let u = vec![Vec3::Z; v.len()];
    let mut bad_u = u.clone();
    bad_u[7] = Vec3::new(0.0, -0.0, 0.0);
    assert_eq!(
        named(gpu.projection_length_each(&v, &bad_u).unwrap_err()),
        ("u".into(), Some(7))
    );
    assert_eq!(named(gpu.dot_each(&v, &u[1..]).unwrap_err()), ("b".into(), None));
    // The zero-returning form, tiny and huge vectors, and lengths without overflow.
    let odd = [
        Vec3::ZERO,
        Vec3::new(f32::INFINITY, 0.0, 0.0),
        Vec3::new(3e-30, 0.0, 4e-30),
        Vec3::new(-3e30, 4e30, 0.0),
        Vec3::new(0.0, 0.0, -2.0),
    ];
    let z = gpu.normalize_or_zero_each(&odd).unwrap();
    assert_eq!(z[0], Vec3::ZERO);
    assert_eq!(z[1], Vec3::ZERO);
    for (g, w) in z[2..]
        .iter()
        .zip([Vec3::new(0.6, 0.0, 0.8), Vec3::new(-0.6, 0.8, 0.0), Vec3::NEG_Z])
    {
        assert!((*g - w).abs().max_element() <= 4.0 * f32::EPSILON, "{g} vs {w}");
    }
    let l = gpu.length_each(&odd).unwrap();
    assert_eq!(l[0], 0.0);
    assert_eq!(l[1], f32::INFINITY);
    assert!((l[2] / 5e-30 - 1.0).abs() <= 3.0 * f32::EPSILON, "{}", l[2]);
    assert!((l[3] / 5e30 - 1.0).abs() <= 3.0 * f32::EPSILON, "{}", l[3]);
    // The projection length onto a non-unit direction is the component along it.
    let p = gpu
        .projection_length_each(&[Vec3::new(3.0, 4.0, 5.0)], &[Vec3::new(0.0, 10.0, 0.0)])
        .unwrap();
    assert_eq!(p, [4.0]);
    assert_no_validation_errors(gpu);
}
