//! Quaternion batch operations against glam, f64 and the listings of the row-vector text the
//! README cites (Fulmański, "Podstawy grafiki 3D").
mod common;

use common::*;
use glam::{DQuat, Mat3, Mat4, Quat, Vec3, Vec4};
use rand::Rng;
use std::f32::consts::{FRAC_PI_2, PI};
use vkxform::cpu::quat as cq;
use vkxform::{Error, Gpu, GpuOptions, ShaderVariant};

#[track_caller]
fn assert_quat_close(what: &str, i: usize, got: Quat, want: DQuat, bound: f32) {
    let d = (Vec4::from(got).as_dvec4() - glam::DVec4::new(want.x, want.y, want.z, want.w)).abs();
    assert!(
        d.max_element() <= f64::from(bound),
        "{what}[{i}]: got {got}, want {want:?}, |diff| {d} > {bound}"
    );
}

#[track_caller]
fn assert_vec_close(what: &str, i: usize, got: Vec3, want: glam::DVec3, bound: f32) {
    assert_within(what, i, got, want, Vec3::splat(bound));
}

fn random_quats(seed: u64, n: usize, nonunit: bool) -> Vec<Quat> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let q = random_quat(&mut r);
            if nonunit {
                q * r.gen_range(0.01..100.0)
            } else {
                q
            }
        })
        .collect()
}

fn rotate_checks(gpu: &Gpu) {
    let mut r = rng(1);
    for (k, n) in [0usize, 1, 3, 255, 256, 257, 100_003].into_iter().enumerate() {
        let q = random_quat(&mut r) * r.gen_range(0.1..10.0);
        let v = random_points(10 + k as u64, n, 100.0);
        let got = gpu.rotate_vectors(q, &v).unwrap();
        let glam = cq::rotate_vectors(q, &v).unwrap();
        for i in 0..n {
            let b = cq::bound::rotate(v[i]);
            assert_vec_close("rotate vs f64", i, got[i], cq::exact::rotate(q, v[i]), b);
            assert_vec_close("rotate vs glam", i, got[i], glam[i].as_dvec3(), 2.0 * b);
        }
        let qs = random_quats(20 + k as u64, n, true);
        let got = gpu.rotate_vectors_each(&qs, &v).unwrap();
        let glam = cq::rotate_vectors_each(&qs, &v).unwrap();
        for i in 0..n {
            let b = cq::bound::rotate(v[i]);
            assert_vec_close("rotate_each vs f64", i, got[i], cq::exact::rotate(qs[i], v[i]), b);
            assert_vec_close("rotate_each vs glam", i, got[i], glam[i].as_dvec3(), 2.0 * b);
        }
        let t = random_points(30 + k as u64, n, 50.0);
        let got = gpu.transform_points_rigid_each(&qs, &t, &v).unwrap();
        let glam = cq::transform_points_rigid_each(&qs, &t, &v).unwrap();
        for i in 0..n {
            let b = cq::bound::rotate(v[i]) + 2.0 * f32::EPSILON * (t[i].abs().max_element() + v[i].length());
            let want = cq::exact::rotate(qs[i], v[i]) + t[i].as_dvec3();
            assert_vec_close("rigid vs f64", i, got[i], want, b);
            assert_vec_close("rigid vs glam", i, got[i], glam[i].as_dvec3(), 2.0 * b);
        }
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn rotations_random_all_sizes() {
    let Some(gpu) = gpu() else { return };
    rotate_checks(gpu);
}

#[test]
fn rotations_random_lane_variant() {
    let Some(gpu) = gpu_with(GpuOptions {
        variant: ShaderVariant::Lane,
        ..test_options()
    }) else {
        return;
    };
    rotate_checks(&gpu);
}

#[test]
fn rotation_edge_cases() {
    let Some(gpu) = gpu() else { return };
    let v = random_points(2, 1001, 10.0);
    let cases = [
        ("identity", Quat::IDENTITY),
        ("180 about X", Quat::from_rotation_x(PI)),
        ("180 about Y", Quat::from_rotation_y(PI)),
        ("180 about Z", Quat::from_rotation_z(PI)),
        (
            "180 about (1,1,1)",
            Quat::from_axis_angle(Vec3::ONE.normalize(), PI),
        ),
        ("90 about X", Quat::from_rotation_x(FRAC_PI_2)),
        (
            "tiny angle",
            Quat::from_axis_angle(Vec3::new(0.3, -0.2, 0.9).normalize(), 1e-6),
        ),
        ("w = 0", Quat::from_xyzw(0.0, 0.6, 0.8, 0.0)),
    ];
    for (name, q) in cases {
        let got = gpu.rotate_vectors(q, &v).unwrap();
        let neg = gpu.rotate_vectors(-q, &v).unwrap();
        let big = gpu.rotate_vectors(q * 1000.0, &v).unwrap();
        let small = gpu.rotate_vectors(q * 1e-3, &v).unwrap();
        let each = gpu.rotate_vectors_each(&vec![q * 7.5; v.len()], &v).unwrap();
        let each_neg = gpu.rotate_vectors_each(&vec![-q; v.len()], &v).unwrap();
        for i in 0..v.len() {
            let b = cq::bound::rotate(v[i]);
            let want = cq::exact::rotate(q, v[i]);
            for (what, g) in [
                ("q", got[i]),
                ("-q", neg[i]),
                ("1000 q", big[i]),
                ("q/1000", small[i]),
                ("each 7.5q", each[i]),
                ("each -q", each_neg[i]),
            ] {
                assert_vec_close(&format!("{name} {what}"), i, g, want, b);
            }
        }
    }
    // Exact cases: identity keeps vectors, 180 degrees about X flips y and z.
    let x180 = gpu
        .rotate_vectors(Quat::from_xyzw(1.0, 0.0, 0.0, 0.0), &[Vec3::new(1.0, 2.0, 3.0)])
        .unwrap();
    assert_eq!(x180[0], Vec3::new(1.0, -2.0, -3.0));
    let id = gpu.rotate_vectors(Quat::IDENTITY, &v).unwrap();
    assert_eq!(id, v);
    assert_no_validation_errors(gpu);
}

#[test]
fn invalid_quaternions_are_errors_with_index_and_keep_buffers() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 256 << 10,
        ..test_options()
    }) else {
        return;
    };
    let v = random_points(3, 30_000, 10.0);
    for q in [
        Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
        Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0),
        Quat::from_xyzw(0.0, f32::INFINITY, 0.0, 1.0),
    ] {
        let err = gpu.rotate_vectors(q, &v).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidInput { argument, index: None, .. } if argument == "q"),
            "{err}"
        );
        assert!(cq::rotate_vectors(q, &v).is_err());
        let mut out = vec![Vec3::splat(5.0); v.len()];
        assert!(gpu.rotate_vectors_into(q, &v, &mut out).is_err());
        assert!(out.iter().all(|x| *x == Vec3::splat(5.0)));
        for bad in [0usize, 7, 12_345, 29_999] {
            let mut qs = random_quats(4, v.len(), true);
            qs[bad] = q;
            if bad + 3 < v.len() {
                qs[bad + 3] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
            }
            for (op, err) in [
                ("rotate_each", gpu.rotate_vectors_each(&qs, &v).unwrap_err()),
                ("rigid", gpu.transform_points_rigid_each(&qs, &v, &v).unwrap_err()),
                ("normalize", gpu.quat_normalize_each(&qs).unwrap_err()),
                ("inverse", gpu.quat_inverse_each(&qs).unwrap_err()),
                ("to_mat4", gpu.quats_to_mat4(&qs).unwrap_err()),
                ("to_mat3", gpu.quats_to_mat3(&qs).unwrap_err()),
            ] {
                assert!(
                    matches!(&err, Error::InvalidInput { index: Some(i), .. } if *i == bad),
                    "{op} bad {bad}: {err}"
                );
            }
            let err = gpu.rotate_vectors_each(&qs, &v).unwrap_err();
            assert!(
                matches!(&err, Error::InvalidInput { argument, .. } if argument == "qs"),
                "{err}"
            );
            let err = gpu.transform_points_rigid_each(&qs, &v, &v).unwrap_err();
            assert!(
                matches!(&err, Error::InvalidInput { argument, .. } if argument == "rot"),
                "{err}"
            );
            let cpu_err = cq::rotate_vectors_each(&qs, &v).unwrap_err();
            assert!(matches!(cpu_err, Error::InvalidInput { index: Some(i), .. } if i == bad));
            let mut out = vec![Vec3::splat(5.0); v.len()];
            assert!(gpu.rotate_vectors_each_into(&qs, &v, &mut out).is_err());
            assert!(out.iter().all(|x| *x == Vec3::splat(5.0)));
            let mut p = v.clone();
            assert!(gpu.transform_points_rigid_each_in_place(&qs, &v, &mut p).is_err());
            assert_eq!(p, v);
        }
    }
    // Length mismatches name both lengths.
    let err = gpu
        .rotate_vectors_each(&[Quat::IDENTITY; 2], &v[..3])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("qs") && err.contains('2') && err.contains('3'),
        "{err}"
    );
    let err = gpu
        .transform_points_rigid_each(&[Quat::IDENTITY; 3], &v[..2], &v[..3])
        .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "trans"),
        "{err}"
    );
    let err = gpu
        .quat_mul_each(&[Quat::IDENTITY; 3], &[Quat::IDENTITY; 4])
        .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "b"),
        "{err}"
    );
    assert_no_validation_errors(&gpu);
}

#[test]
fn products_match_glam_and_f64_and_compose_rotations() {
    let Some(gpu) = gpu() else { return };
    for n in [0usize, 1, 257, 50_001] {
        let a = random_quats(5, n, true);
        let b = random_quats(6, n, true);
        let got = gpu.quat_mul_each(&a, &b).unwrap();
        let glam = cq::quat_mul_each(&a, &b).unwrap();
        for i in 0..n {
            let bound = cq::bound::mul(a[i], b[i]);
            assert_quat_close("mul vs f64", i, got[i], cq::exact::mul(a[i], b[i]), bound);
            assert_quat_close("mul vs glam", i, got[i], glam[i].as_dquat(), 2.0 * bound);
        }
    }
    // q3 q2 q1 rotates like q1, then q2, then q3.
    let n = 10_000;
    let (q1, q2, q3) = (
        random_quats(7, n, false),
        random_quats(8, n, false),
        random_quats(9, n, false),
    );
    let v = random_points(10, n, 10.0);
    let q21 = gpu.quat_mul_each(&q2, &q1).unwrap();
    let comp = gpu.quat_mul_each(&q3, &q21).unwrap();
    let at_once = gpu.rotate_vectors_each(&comp, &v).unwrap();
    let step = gpu
        .rotate_vectors_each(
            &q3,
            &gpu.rotate_vectors_each(&q2, &gpu.rotate_vectors_each(&q1, &v).unwrap())
                .unwrap(),
        )
        .unwrap();
    for i in 0..n {
        assert_vec_close(
            "q3 q2 q1",
            i,
            at_once[i],
            step[i].as_dvec3(),
            6.0 * cq::bound::rotate(v[i]),
        );
    }
    // A non-finite input names the argument it is in.
    let mut a = random_quats(11, 100, false);
    let mut b = random_quats(12, 100, false);
    b[40].w = f32::NAN;
    let err = gpu.quat_mul_each(&a, &b).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(40), .. } if argument == "b"),
        "{err}"
    );
    a[20].x = f32::INFINITY;
    let err = gpu.quat_mul_each(&a, &b).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(20), .. } if argument == "a"),
        "{err}"
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn inverse_and_conjugate_of_products() {
    let Some(gpu) = gpu() else { return };
    let n = 20_000;
    let p = random_quats(13, n, true);
    let q = random_quats(14, n, true);
    let pq = gpu.quat_mul_each(&p, &q).unwrap();
    let inv_pq = gpu.quat_inverse_each(&pq).unwrap();
    let qinv_pinv = gpu
        .quat_mul_each(
            &gpu.quat_inverse_each(&q).unwrap(),
            &gpu.quat_inverse_each(&p).unwrap(),
        )
        .unwrap();
    for i in 0..n {
        let scale = 1.0 / (p[i].length() * q[i].length());
        assert_quat_close(
            "(pq)^-1 = q^-1 p^-1",
            i,
            inv_pq[i],
            qinv_pinv[i].as_dquat(),
            32.0 * f32::EPSILON * scale,
        );
        assert_quat_close(
            "inverse vs f64",
            i,
            gpu.quat_inverse_each(&p[i..=i]).unwrap()[0],
            cq::exact::inverse(p[i]),
            cq::bound::inverse(p[i]),
        );
    }
    // For unit quaternions the inverse is the conjugate: conj(pq) = conj(q) conj(p).
    let pu = gpu.quat_normalize_each(&p).unwrap();
    let qu = gpu.quat_normalize_each(&q).unwrap();
    let conj_pq = gpu
        .quat_inverse_each(&gpu.quat_mul_each(&pu, &qu).unwrap())
        .unwrap();
    let conjs: Vec<Quat> = gpu
        .quat_mul_each(
            &qu.iter().map(|x| x.conjugate()).collect::<Vec<_>>(),
            &pu.iter().map(|x| x.conjugate()).collect::<Vec<_>>(),
        )
        .unwrap();
    let ident = gpu
        .quat_mul_each(&p, &gpu.quat_inverse_each(&p).unwrap())
        .unwrap();
    for i in 0..n {
        assert_quat_close(
            "conj(pq)",
            i,
            conj_pq[i],
            conjs[i].as_dquat(),
            32.0 * f32::EPSILON,
        );
        assert_quat_close("p p^-1 = 1", i, ident[i], DQuat::IDENTITY, 32.0 * f32::EPSILON);
        assert!(
            (pu[i].length() - 1.0).abs() <= 4.0 * f32::EPSILON,
            "unit length {i}"
        );
        assert_quat_close(
            "normalize vs f64",
            i,
            pu[i],
            cq::exact::unit(p[i]),
            cq::bound::UNIT,
        );
    }
    let glam = cq::quat_normalize_each(&p).unwrap();
    for i in 0..n {
        assert_quat_close(
            "normalize vs glam",
            i,
            pu[i],
            glam[i].as_dquat(),
            2.0 * cq::bound::UNIT,
        );
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn axis_angle_and_matrices() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(15);
    let n = 30_001;
    let mut axes: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                r.gen_range(-5.0..5.0),
                r.gen_range(-5.0..5.0),
                r.gen_range(-5.0..5.0),
            )
        })
        .collect();
    let mut angles: Vec<f32> = (0..n).map(|_| r.gen_range(-2.0 * PI..2.0 * PI)).collect();
    axes[0] = Vec3::X;
    axes[1] = Vec3::Y;
    axes[2] = Vec3::Z;
    angles[3] = 1e-7;
    angles[4] = PI;
    angles[5] = 100.0;
    angles[6] = -1000.0;
    // Large angles are reduced exactly (see tests/math_accuracy.rs for every binade).
    angles[7] = 1e7;
    angles[8] = f32::MAX;
    angles[10] = -0.0;
    angles[11] = 3.5e7;
    let got = gpu.quats_from_axis_angle(&axes, &angles).unwrap();
    let glam = cq::quats_from_axis_angle(&axes, &angles).unwrap();
    for i in 0..n {
        let b = cq::bound::from_axis_angle(angles[i]);
        assert_quat_close(
            "axis-angle vs f64",
            i,
            got[i],
            cq::exact::from_axis_angle(axes[i], angles[i]),
            b,
        );
        assert_quat_close("axis-angle vs glam", i, got[i], glam[i].as_dquat(), 2.0 * b);
    }
    let m4 = gpu.quats_to_mat4(&got).unwrap();
    let m3 = gpu.quats_to_mat3(&got).unwrap();
    let nonunit: Vec<Quat> = got.iter().map(|q| *q * 3.0).collect();
    let m4_nonunit = gpu.quats_to_mat4(&nonunit).unwrap();
    for i in 0..n {
        let want = Mat4::from_quat(got[i].normalize());
        let d = (m4[i] - want)
            .abs()
            .to_cols_array()
            .into_iter()
            .fold(0.0f32, f32::max);
        assert!(d <= 2.0 * cq::bound::UNIT, "mat4[{i}] differs from glam by {d}");
        let d = (m4_nonunit[i] - want)
            .abs()
            .to_cols_array()
            .into_iter()
            .fold(0.0f32, f32::max);
        assert!(d <= 2.0 * cq::bound::UNIT, "mat4 of 3q [{i}] differs by {d}");
        let d = (m3[i] - Mat3::from_quat(got[i].normalize()))
            .abs()
            .to_cols_array()
            .into_iter()
            .fold(0.0f32, f32::max);
        assert!(d <= 2.0 * cq::bound::UNIT, "mat3[{i}] differs from glam by {d}");
        assert_eq!(m4[i].w_axis, Vec4::W);
    }
    // Errors: zero axis, NaN axis, NaN angle.
    let mut bad_axes = axes.clone();
    bad_axes[17] = Vec3::ZERO;
    let err = gpu.quats_from_axis_angle(&bad_axes, &angles).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(17), .. } if argument == "axes"),
        "{err}"
    );
    bad_axes[17] = Vec3::X;
    bad_axes[9] = Vec3::new(f32::NAN, 0.0, 1.0);
    let err = gpu.quats_from_axis_angle(&bad_axes, &angles).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(9), .. } if argument == "axes"),
        "{err}"
    );
    let mut bad_angles = angles.clone();
    bad_angles[5] = f32::INFINITY;
    let err = gpu.quats_from_axis_angle(&axes, &bad_angles).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(5), .. } if argument == "angles"),
        "{err}"
    );
    let err = gpu.quats_from_axis_angle(&axes, &angles[..10]).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "angles"),
        "{err}"
    );
    assert_no_validation_errors(gpu);
}

/// That text's listings, re-typed: QUATERNION, AxisToQuaternion, QuaternionRotationX, the
/// product, norm, conjugate, inverse, rotate = q v_q q^-1 and the matrix formula.
mod listings {
    #[derive(Clone, Copy, Debug)]
    pub struct Quaternion {
        pub x: f32,
        pub y: f32,
        pub z: f32,
        pub w: f32,
    }

    pub fn axis_to_quaternion(axis: [f32; 3], mut angle: f32) -> Quaternion {
        angle *= 0.5;
        let sin = angle.sin();
        Quaternion {
            x: sin * axis[0],
            y: sin * axis[1],
            z: sin * axis[2],
            w: angle.cos(),
        }
    }

    pub fn quaternion_rotation_x(mut a: f32) -> Quaternion {
        a *= 0.5;
        Quaternion {
            x: a.sin(),
            y: 0.0,
            z: 0.0,
            w: a.cos(),
        }
    }

    /// (r1, v1)(r2, v2) = (r1 r2 - v1.v2, r1 v2 + r2 v1 + v1 x v2)
    pub fn product(p: Quaternion, q: Quaternion) -> Quaternion {
        let (r1, v1, r2, v2) = (p.w, [p.x, p.y, p.z], q.w, [q.x, q.y, q.z]);
        let dot = v1[0] * v2[0] + v1[1] * v2[1] + v1[2] * v2[2];
        let cross = [
            v1[1] * v2[2] - v1[2] * v2[1],
            v1[2] * v2[0] - v1[0] * v2[2],
            v1[0] * v2[1] - v1[1] * v2[0],
        ];
        Quaternion {
            x: r1 * v2[0] + r2 * v1[0] + cross[0],
            y: r1 * v2[1] + r2 * v1[1] + cross[1],
            z: r1 * v2[2] + r2 * v1[2] + cross[2],
            w: r1 * r2 - dot,
        }
    }

    pub fn norm(q: Quaternion) -> f32 {
        (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt()
    }

    pub fn conjugate(q: Quaternion) -> Quaternion {
        Quaternion {
            x: -q.x,
            y: -q.y,
            z: -q.z,
            w: q.w,
        }
    }

    pub fn inverse(q: Quaternion) -> Quaternion {
        let c = conjugate(q);
        let n2 = norm(q) * norm(q);
        Quaternion {
            x: c.x / n2,
            y: c.y / n2,
            z: c.z / n2,
            w: c.w / n2,
        }
    }

    /// v' = q v_q q^-1 with v_q = (0, v).
    pub fn rotate(v: [f32; 3], q: Quaternion) -> [f32; 3] {
        let vq = Quaternion {
            x: v[0],
            y: v[1],
            z: v[2],
            w: 0.0,
        };
        let r = product(product(q, vq), inverse(q));
        [r.x, r.y, r.z]
    }

    /// The text's matrix M (row-vector form), rows as printed.
    pub fn matrix(q: Quaternion) -> [[f32; 3]; 3] {
        let Quaternion { x, y, z, w } = q;
        [
            [
                1.0 - 2.0 * y * y - 2.0 * z * z,
                2.0 * x * y + 2.0 * z * w,
                2.0 * x * z - 2.0 * y * w,
            ],
            [
                2.0 * x * y - 2.0 * z * w,
                1.0 - 2.0 * x * x - 2.0 * z * z,
                2.0 * y * z + 2.0 * x * w,
            ],
            [
                2.0 * x * z + 2.0 * y * w,
                2.0 * y * z - 2.0 * x * w,
                1.0 - 2.0 * x * x - 2.0 * y * y,
            ],
        ]
    }
}

fn to_glam(q: listings::Quaternion) -> Quat {
    Quat::from_xyzw(q.x, q.y, q.z, q.w)
}

#[test]
fn row_vector_listings_match_the_gpu() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(16);
    let n = 5_000;
    let axes: Vec<Vec3> = (0..n).map(|_| random_quat(&mut r).xyz().normalize()).collect();
    let angles: Vec<f32> = (0..n).map(|_| r.gen_range(-PI..PI)).collect();
    let gpu_q = gpu.quats_from_axis_angle(&axes, &angles).unwrap();
    let lq: Vec<listings::Quaternion> = (0..n)
        .map(|i| listings::axis_to_quaternion(axes[i].to_array(), angles[i]))
        .collect();
    for i in 0..n {
        assert_quat_close(
            "AxisToQuaternion",
            i,
            gpu_q[i],
            to_glam(lq[i]).as_dquat(),
            2.0 * cq::bound::from_axis_angle(angles[i]),
        );
    }
    // The X-axis special case is the general listing with axis (1, 0, 0).
    let xq = gpu.quats_from_axis_angle(&vec![Vec3::X; n], &angles).unwrap();
    for i in 0..n {
        assert_quat_close(
            "QuaternionRotationX",
            i,
            xq[i],
            to_glam(listings::quaternion_rotation_x(angles[i])).as_dquat(),
            2.0 * cq::bound::from_axis_angle(angles[i]),
        );
    }
    let q: Vec<Quat> = lq.iter().map(|q| to_glam(*q)).collect();
    let p: Vec<Quat> = random_quats(17, n, true);
    let prod = gpu.quat_mul_each(&p, &q).unwrap();
    let inv = gpu.quat_inverse_each(&p).unwrap();
    let norm = gpu.quat_normalize_each(&p).unwrap();
    let v = random_points(18, n, 10.0);
    let rotated = gpu.rotate_vectors_each(&q, &v).unwrap();
    let mats = gpu.quats_to_mat3(&q).unwrap();
    for i in 0..n {
        let lp = listings::Quaternion {
            x: p[i].x,
            y: p[i].y,
            z: p[i].z,
            w: p[i].w,
        };
        let b = cq::bound::mul(p[i], q[i]);
        assert_quat_close(
            "product formula",
            i,
            prod[i],
            to_glam(listings::product(lp, lq[i])).as_dquat(),
            2.0 * b,
        );
        assert_quat_close(
            "inverse = conj / |q|^2",
            i,
            inv[i],
            to_glam(listings::inverse(lp)).as_dquat(),
            4.0 * cq::bound::inverse(p[i]),
        );
        let ln = listings::norm(lp);
        assert_quat_close(
            "normalize = q / |q|",
            i,
            norm[i],
            Quat::from_xyzw(lp.x / ln, lp.y / ln, lp.z / ln, lp.w / ln).as_dquat(),
            2.0 * cq::bound::UNIT,
        );
        let lr = listings::rotate(v[i].to_array(), lq[i]);
        assert_vec_close(
            "q v_q q^-1",
            i,
            rotated[i],
            Vec3::from(lr).as_dvec3(),
            4.0 * cq::bound::rotate(v[i]),
        );
        // The text's rows are glam's columns.
        let lm = listings::matrix(lq[i]);
        for (c, col) in [mats[i].x_axis, mats[i].y_axis, mats[i].z_axis]
            .into_iter()
            .enumerate()
        {
            let d = (col - Vec3::from(lm[c])).abs().max_element();
            assert!(
                d <= 4.0 * cq::bound::UNIT,
                "matrix formula [{i}] row {c}: {col} vs {:?}",
                lm[c]
            );
        }
        let mv = mats[i] * v[i];
        assert_vec_close(
            "M p = q p q^-1",
            i,
            mv,
            rotated[i].as_dvec3(),
            4.0 * cq::bound::rotate(v[i]),
        );
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn chunked_and_threaded() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 1 << 20,
        ..test_options()
    }) else {
        return;
    };
    std::thread::scope(|s| {
        for t in 0..8u64 {
            let gpu = &gpu;
            s.spawn(move || {
                let n = 60_000 + t as usize * 1_001;
                let qs = random_quats(100 + t, n, true);
                let v = random_points(200 + t, n, 10.0);
                let got = gpu.rotate_vectors_each(&qs, &v).unwrap();
                for i in 0..n {
                    assert_vec_close(
                        "threaded rotate_each",
                        i,
                        got[i],
                        cq::exact::rotate(qs[i], v[i]),
                        cq::bound::rotate(v[i]),
                    );
                }
                let one = gpu.rotate_vectors(qs[0], &v).unwrap();
                for i in 0..n {
                    assert_vec_close(
                        "threaded rotate",
                        i,
                        one[i],
                        cq::exact::rotate(qs[0], v[i]),
                        cq::bound::rotate(v[i]),
                    );
                }
            });
        }
    });
    assert!(gpu.memory_stats().peak <= 1 << 20, "{:?}", gpu.memory_stats());
    assert_no_validation_errors(&gpu);
}

#[test]
fn very_large_and_very_small_quaternions_and_axes() {
    let Some(gpu) = gpu() else { return };
    let v = vec![Vec3::new(1.0, 2.0, 3.0); 4];
    let base = Quat::from_axis_angle(Vec3::new(1.0, -2.0, 0.5).normalize(), 0.8);
    for s in [1e-30f32, 1e-20, 1e20, 1e30, 1e38] {
        let q = Quat::from_vec4(Vec4::from(base) * s);
        let qs = vec![q; 4];
        let want = cq::exact::rotate(base, v[0]);
        let got = gpu.rotate_vectors_each(&qs, &v).unwrap();
        let one = gpu.rotate_vectors(q, &v).unwrap();
        for i in 0..4 {
            assert_vec_close(
                &format!("rotate_each scale {s}"),
                i,
                got[i],
                want,
                cq::bound::rotate(v[i]),
            );
            assert_vec_close(
                &format!("rotate scale {s}"),
                i,
                one[i],
                want,
                cq::bound::rotate(v[i]),
            );
        }
        let n = gpu.quat_normalize_each(&qs).unwrap();
        assert_quat_close(
            &format!("normalize scale {s}"),
            0,
            n[0],
            base.as_dquat(),
            cq::bound::UNIT,
        );
        let m = gpu.quats_to_mat4(&qs).unwrap();
        let d = (m[0] - Mat4::from_quat(base))
            .abs()
            .to_cols_array()
            .into_iter()
            .fold(0.0f32, f32::max);
        assert!(d <= 2.0 * cq::bound::UNIT, "to_mat4 scale {s}: {d}");
        let inv = gpu.quat_inverse_each(&qs).unwrap();
        let cpu_inv = cq::quat_inverse_each(&qs).unwrap();
        let w = cq::exact::inverse(q);
        let w = glam::DVec4::new(w.x, w.y, w.z, w.w);
        for (what, got) in [("gpu", inv[0]), ("cpu", cpu_inv[0])] {
            // Below the f32 normal range (|q| >= 1e20 gives |q^-1| <= 1e-20, normal; 1e38 gives
            // denormal results) bits are lost; the relative bound holds where results are normal.
            if w.abs().max_element() > 1e-36 {
                let rel = (Vec4::from(got).as_dvec4() - w).abs().max_element() / w.abs().max_element();
                assert!(rel <= 1e-6, "{what} inverse scale {s}: relative error {rel}");
            }
        }
        let sl = gpu
            .slerp_each(&qs, &[Quat::from_vec4(Vec4::W * s); 4], &[0.0; 4])
            .unwrap();
        assert!(sl[0].dot(base).abs() > 1.0 - 1e-6, "slerp scale {s}: {}", sl[0]);
        let axes = vec![Vec3::new(s, -2.0 * s, 0.5 * s); 4];
        let aa = gpu.quats_from_axis_angle(&axes, &[0.8; 4]).unwrap();
        let cpu_aa = cq::quats_from_axis_angle(&axes, &[0.8; 4]).unwrap();
        let b = cq::bound::from_axis_angle(0.8);
        assert_quat_close(&format!("axis-angle scale {s}"), 0, aa[0], base.as_dquat(), b);
        assert_quat_close(
            &format!("cpu axis-angle scale {s}"),
            0,
            cpu_aa[0],
            base.as_dquat(),
            b,
        );
    }
    // Bad axis and bad angle at the same index: the axis is named, on both sides.
    let err = gpu.quats_from_axis_angle(&[Vec3::ZERO], &[f32::NAN]).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "axes"),
        "{err}"
    );
    let err = cq::quats_from_axis_angle(&[Vec3::ZERO], &[f32::NAN]).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "axes"),
        "{err}"
    );
    assert_no_validation_errors(gpu);
}
