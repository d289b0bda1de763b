//! The bad-input contract of the coordinate, vector, axis and f64 operations (see the parent
//! module for the properties every operation keeps).

use super::{check, lengths, mat, mat_cmp, quat, run, vec3, vec3_cmp, worst, worst_quat};
use glam::{DVec3, Vec3};
use proptest::prelude::*;
use vkxform::cpu::{axes as ca, coords as cc, local_origin as clo, vectors as cv};
use vkxform::{Axes, Gpu};

/// Angles compare on the circle (the float -pi is returned as +pi), everything else as
/// [`worst`].
fn angles_cmp(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .flat_map(|(g, w)| [(g.x, w.x), (g.y, w.y), (g.z, w.z)])
        .filter(|(_, w)| w.is_finite())
        .map(|(g, w)| {
            let d = (g - w).abs();
            let d = if d > 3.0 {
                (d - std::f32::consts::TAU).abs()
            } else {
                d
            };
            if d.is_nan() {
                f32::INFINITY
            } else {
                d / w.abs().max(1.0)
            }
        })
        .fold(0.0, f32::max)
}

pub fn coordinate_properties(gpu: &Gpu, cases: u32, covered: &mut Vec<&'static str>) {
    macro_rules! conversion {
        ($op:ident, $into:ident, $cpu:path, $cmp:expr) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                r.run(&prop::collection::vec(vec3(), 0..300), |p| {
                    check(
                        stringify!($op),
                        || gpu.$op(&p),
                        |o| gpu.$into(&p, o),
                        || $cpu(&p),
                        $cmp,
                        1e-5,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    conversion!(
        cartesian_to_spherical,
        cartesian_to_spherical_into,
        cc::cartesian_to_spherical,
        angles_cmp
    );
    conversion!(
        cartesian_to_cylindrical,
        cartesian_to_cylindrical_into,
        cc::cartesian_to_cylindrical,
        angles_cmp
    );
    conversion!(
        spherical_to_cartesian,
        spherical_to_cartesian_into,
        cc::spherical_to_cartesian,
        vec3_cmp
    );
    conversion!(
        cylindrical_to_cartesian,
        cylindrical_to_cartesian_into,
        cc::cylindrical_to_cartesian,
        vec3_cmp
    );
}

pub fn vector_properties(gpu: &Gpu, cases: u32, covered: &mut Vec<&'static str>) {
    let pairs = || {
        lengths(2).prop_flat_map(|n| {
            (
                prop::collection::vec(vec3(), n[0]),
                prop::collection::vec(vec3(), n[1]),
            )
        })
    };
    macro_rules! two {
        ($op:ident, $into:ident, $cpu:path, $cmp:expr) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                r.run(&pairs(), |(a, b)| {
                    check(
                        stringify!($op),
                        || gpu.$op(&a, &b),
                        |o| gpu.$into(&a, &b, o),
                        || $cpu(&a, &b),
                        $cmp,
                        1e-5,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    two!(dot_each, dot_each_into, cv::dot_each, worst);
    two!(cross_each, cross_each_into, cv::cross_each, vec3_cmp);
    two!(
        projection_length_each,
        projection_length_each_into,
        cv::projection_length_each,
        worst
    );
    macro_rules! one {
        ($op:ident, $into:ident, $cpu:path, $cmp:expr) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                r.run(&prop::collection::vec(vec3(), 0..300), |v| {
                    check(
                        stringify!($op),
                        || gpu.$op(&v),
                        |o| gpu.$into(&v, o),
                        || $cpu(&v),
                        $cmp,
                        1e-5,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    one!(normalize_each, normalize_each_into, cv::normalize_each, vec3_cmp);
    one!(
        normalize_or_zero_each,
        normalize_or_zero_each_into,
        cv::normalize_or_zero_each,
        vec3_cmp
    );
    one!(length_each, length_each_into, cv::length_each, worst);
}

pub fn axes_properties(gpu: &Gpu, cases: u32, covered: &mut Vec<&'static str>) {
    let presets: Vec<Axes> = Axes::presets().map(|(_, a)| a).collect();
    let change = || (0..presets.len(), 0..presets.len()).prop_map(|(a, b)| (a, b));
    covered.push("convert_axes");
    run(gpu, "convert_axes", cases, |gpu, r| {
        r.run(
            &(change(), prop::collection::vec(vec3(), 0..300)),
            |((a, b), c)| {
                let ch = presets[a].to(&presets[b]);
                check(
                    "convert_axes",
                    || gpu.convert_axes(&ch, &c),
                    |o| gpu.convert_axes_into(&ch, &c, o),
                    || ca::convert_axes(&ch, &c),
                    vec3_cmp,
                    0.0,
                )
            },
        )
        .map_err(|e| e.to_string())
    });
    covered.push("convert_axes_quats");
    run(gpu, "convert_axes_quats", cases, |gpu, r| {
        r.run(
            &(change(), prop::collection::vec(quat(), 0..300)),
            |((a, b), q)| {
                let ch = presets[a].to(&presets[b]);
                check(
                    "convert_axes_quats",
                    || gpu.convert_axes_quats(&ch, &q),
                    |o| gpu.convert_axes_quats_into(&ch, &q, o),
                    || ca::convert_axes_quats(&ch, &q),
                    worst_quat,
                    0.0,
                )
            },
        )
        .map_err(|e| e.to_string())
    });
    covered.push("convert_axes_mat4");
    run(gpu, "convert_axes_mat4", cases, |gpu, r| {
        r.run(
            &(change(), prop::collection::vec(mat(), 0..100)),
            |((a, b), m)| {
                let ch = presets[a].to(&presets[b]);
                check(
                    "convert_axes_mat4",
                    || gpu.convert_axes_mat4(&ch, &m),
                    |o| gpu.convert_axes_mat4_into(&ch, &m, o),
                    || ca::convert_axes_mat4(&ch, &m),
                    mat_cmp,
                    0.0,
                )
            },
        )
        .map_err(|e| e.to_string())
    });
}

/// Largest difference where the reference is finite, relative to the largest finite
/// reference magnitude (at least 1): the f64 path's error follows each block's extent.
fn dvec3_cmp(a: &[DVec3], b: &[DVec3]) -> f32 {
    let scale = b
        .iter()
        .flat_map(|w| w.to_array())
        .filter(|w| w.is_finite())
        .fold(1.0f64, |m, w| m.max(w.abs()));
    a.iter()
        .zip(b)
        .flat_map(|(g, w)| [(g.x, w.x), (g.y, w.y), (g.z, w.z)])
        .filter(|(_, w)| w.is_finite())
        .map(|(g, w)| {
            let d = (g - w).abs();
            if d.is_nan() {
                f32::INFINITY
            } else {
                (d / scale) as f32
            }
        })
        .fold(0.0, f32::max)
}

fn dvec3s(n: usize) -> impl Strategy<Value = Vec<DVec3>> {
    prop::collection::vec(
        vec3().prop_map(|v| v.as_dvec3() + DVec3::new(637_000.0, 5_200_000.0, 0.0)),
        n,
    )
}

pub fn f64_properties(gpu: &Gpu, cases: u32, covered: &mut Vec<&'static str>) {
    // The device call (plain and `_into`) against the f64 reference on the same arguments.
    macro_rules! f64_case {
        ($op:ident, $into:ident, $cpu:path, $strategy:expr, |$pat:pat_param| ($($arg:expr),*)) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                r.run(&$strategy, |$pat| {
                    check(
                        stringify!($op),
                        || gpu.$op($($arg),*),
                        |o| gpu.$into($($arg,)* o),
                        || $cpu($($arg),*),
                        dvec3_cmp,
                        1e-5,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    let dmat = || mat().prop_map(|m| m.as_dmat4());
    let dquat = || quat().prop_map(|q| q.as_dquat());
    f64_case!(
        transform_points_f64,
        transform_points_f64_into,
        clo::batch::transform_points_f64,
        (dmat(), lengths(1).prop_flat_map(|n| dvec3s(n[0]))),
        |(m, p)| (&m, &p)
    );
    f64_case!(
        transform_points_f64_each,
        transform_points_f64_each_into,
        clo::batch::transform_points_f64_each,
        lengths(2).prop_flat_map(move |n| (prop::collection::vec(dmat(), n[0]), dvec3s(n[1]))),
        |(ms, p)| (&ms, &p)
    );
    f64_case!(
        rotate_vectors_f64,
        rotate_vectors_f64_into,
        clo::batch::rotate_vectors_f64,
        (dquat(), lengths(1).prop_flat_map(|n| dvec3s(n[0]))),
        |(q, v)| (q, &v)
    );
    f64_case!(
        rotate_vectors_f64_each,
        rotate_vectors_f64_each_into,
        clo::batch::rotate_vectors_f64_each,
        lengths(2).prop_flat_map(move |n| (prop::collection::vec(dquat(), n[0]), dvec3s(n[1]))),
        |(qs, v)| (&qs, &v)
    );
    f64_case!(
        transform_points_rigid_f64_each,
        transform_points_rigid_f64_each_into,
        clo::batch::transform_points_rigid_f64_each,
        lengths(3).prop_flat_map(move |n| (prop::collection::vec(dquat(), n[0]), dvec3s(n[1]), dvec3s(n[2]))),
        |(qs, t, p)| (&qs, &t, &p)
    );
}
