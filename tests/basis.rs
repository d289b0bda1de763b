//! Change of basis: `child_to_parent` maps child coordinates to parent ones, `parent_to_child`
//! inverts it (orthonormal fast path, general inverse, singular bases rejected), on the
//! device as on the CPU.
mod common;

use common::*;
use glam::{Mat3, Mat4, Quat, Vec3};
use vkxform::basis::{child_to_parent, is_orthonormal, parent_to_child};
use vkxform::{cpu, row_vector, Error};

fn max_abs(m: Mat4) -> f32 {
    m.to_cols_array().iter().fold(0.0f32, |a, x| a.max(x.abs()))
}

#[test]
fn child_to_parent_maps_the_child_axes_and_origin() {
    let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, -0.5).normalize(), 0.8);
    let (i, j, k) = (q * Vec3::X, q * Vec3::Y, q * Vec3::Z);
    let t = Vec3::new(10.0, -2.0, 0.5);
    let m = child_to_parent(i, j, k, t);
    // The child's origin and axes land on t and t + i, t + j, t + k.
    assert_eq!(m.transform_point3(Vec3::ZERO), t);
    for (e, axis) in [(Vec3::X, i), (Vec3::Y, j), (Vec3::Z, k)] {
        assert!((m.transform_point3(e) - (t + axis)).abs().max_element() < 1e-6);
    }
    // The row-vector text's p_P = p_C M_C->P with the same 16 numbers.
    let p = Vec3::new(0.3, -1.5, 2.0);
    let rows = row_vector::to_rows(&m);
    assert_eq!(rows[3], [t.x, t.y, t.z, 1.0]);
    assert!(
        (row_vector::transform_point(p, &rows) - m.transform_point3(p))
            .abs()
            .max_element()
            < 1e-6
    );
    // A frame whose axes are a rotation's columns is that rigid transform.
    assert!(max_abs(m - Mat4::from_rotation_translation(q, t)) < 1e-6);
}

#[test]
fn parent_to_child_inverts_orthonormal_general_and_left_handed_bases() {
    let q = Quat::from_axis_angle(Vec3::new(0.2, -1.0, 0.4).normalize(), 2.1);
    let t = Vec3::new(-3.0, 7.5, 1.25);
    let cases = [
        ("rotation", q * Vec3::X, q * Vec3::Y, q * Vec3::Z, true),
        ("mirrored", q * Vec3::X, q * Vec3::Y, -(q * Vec3::Z), true),
        (
            "scaled",
            q * Vec3::X * 2.0,
            q * Vec3::Y,
            q * Vec3::Z * 0.25,
            false,
        ),
        (
            "sheared",
            Vec3::X,
            Vec3::new(0.5, 1.0, 0.0),
            Vec3::new(0.1, 0.2, 3.0),
            false,
        ),
        (
            "nearly orthonormal",
            Vec3::new(1.0, 2e-7, 0.0),
            Vec3::Y,
            Vec3::Z,
            true,
        ),
    ];
    for (name, i, j, k, ortho) in cases {
        assert_eq!(is_orthonormal(i, j, k), ortho, "{name}");
        let to_parent = child_to_parent(i, j, k, t);
        let to_child = parent_to_child(i, j, k, t).unwrap();
        let d = max_abs(to_child * to_parent - Mat4::IDENTITY);
        assert!(d < 2e-6, "{name}: M_P->C M_C->P differs from I by {d:e}");
        let d = max_abs(to_child - to_parent.inverse());
        assert!(d < 2e-6, "{name}: differs from glam's inverse by {d:e}");
        if ortho {
            // The fast path is the transpose of the rotation block.
            let r = Mat3::from_mat4(to_child);
            assert_eq!(r, Mat3::from_cols(i, j, k).transpose(), "{name}");
        }
    }
}

#[test]
fn singular_and_non_finite_bases_are_errors() {
    let named = |e: Error| match e {
        Error::InvalidInput { argument, .. } => argument,
        other => panic!("{other}"),
    };
    let t = Vec3::ONE;
    let e = parent_to_child(Vec3::X, Vec3::Y, Vec3::X + Vec3::Y, t).unwrap_err();
    assert_eq!(named(e), "i, j, k");
    let e = parent_to_child(Vec3::X, Vec3::ZERO, Vec3::Z, t).unwrap_err();
    assert_eq!(named(e), "i, j, k");
    let e = parent_to_child(Vec3::X, Vec3::Y * 1e-9, Vec3::Z * 1e-9, t);
    assert!(e.is_ok(), "small but independent axes invert: {e:?}");
    let e = parent_to_child(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y, Vec3::Z, t).unwrap_err();
    assert_eq!(named(e), "i, j, k");
    let e = parent_to_child(Vec3::X, Vec3::Y, Vec3::Z, Vec3::splat(f32::INFINITY)).unwrap_err();
    assert_eq!(named(e), "t");
}

#[test]
fn basis_changes_on_the_device_round_trip() {
    let Some(gpu) = gpu() else { return };
    let q = Quat::from_axis_angle(Vec3::new(1.0, 1.0, 0.0).normalize(), -0.6);
    let (i, j, k, t) = (
        q * Vec3::X,
        q * Vec3::Y * 1.5,
        q * Vec3::Z,
        Vec3::new(4.0, 5.0, 6.0),
    );
    let (cp, pc) = (child_to_parent(i, j, k, t), parent_to_child(i, j, k, t).unwrap());
    let p = random_points(7, 10_001, 30.0);
    let parent = gpu.transform_points(&cp, &p).unwrap();
    let back = gpu.transform_points(&pc, &parent).unwrap();
    for (n, (a, b)) in p.iter().zip(&back).enumerate() {
        let bound = cpu::bound::point(&cp, *a) * 4.0 * 1.5 + Vec3::splat(1e-5);
        assert_within("child -> parent -> child", n, *b, a.as_dvec3(), bound);
    }
    assert_no_validation_errors(gpu);
}
