//! The matrices of the row-vector text the README cites (Fulmański, "Podstawy grafiki 3D"),
//! typed in exactly as it prints them (row-vector form, p' = p M,
//! translation in the bottom row), give the same points as glam's constructors and the GPU.
mod common;

use common::*;
use glam::{Mat4, Vec3};
use vkxform::{basis, cpu, row_vector};

fn t_matrix(tx: f32, ty: f32, tz: f32) -> [[f32; 4]; 4] {
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [tx, ty, tz, 1.0],
    ]
}

fn s_matrix(sx: f32, sy: f32, sz: f32) -> [[f32; 4]; 4] {
    [
        [sx, 0.0, 0.0, 0.0],
        [0.0, sy, 0.0, 0.0],
        [0.0, 0.0, sz, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn rx_matrix(phi: f32) -> [[f32; 4]; 4] {
    let (s, c) = phi.sin_cos();
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, c, s, 0.0],
        [0.0, -s, c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn ry_matrix(theta: f32) -> [[f32; 4]; 4] {
    let (s, c) = theta.sin_cos();
    [
        [c, 0.0, -s, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [s, 0.0, c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn rz_matrix(gamma: f32) -> [[f32; 4]; 4] {
    let (s, c) = gamma.sin_cos();
    [
        [c, s, 0.0, 0.0],
        [-s, c, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// Each of the text's matrices with the glam constructor that must equal it byte for byte.
fn cases() -> Vec<(&'static str, [[f32; 4]; 4], Mat4)> {
    let (i, j, k) = (
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
    );
    let t = Vec3::new(10.0, -2.0, 0.5);
    vec![
        (
            "T",
            t_matrix(1.5, -2.0, 3.25),
            Mat4::from_translation(Vec3::new(1.5, -2.0, 3.25)),
        ),
        (
            "S",
            s_matrix(2.0, 0.5, -3.0),
            Mat4::from_scale(Vec3::new(2.0, 0.5, -3.0)),
        ),
        ("Rx", rx_matrix(0.7), Mat4::from_rotation_x(0.7)),
        ("Ry", ry_matrix(-1.1), Mat4::from_rotation_y(-1.1)),
        ("Rz", rz_matrix(2.3), Mat4::from_rotation_z(2.3)),
        // M_C->P = [i_C 0; j_C 0; k_C 0; t_C 1], as the text prints it, against the library's.
        (
            "M_C->P",
            [
                [i.x, i.y, i.z, 0.0],
                [j.x, j.y, j.z, 0.0],
                [k.x, k.y, k.z, 0.0],
                [t.x, t.y, t.z, 1.0],
            ],
            basis::child_to_parent(i, j, k, t),
        ),
    ]
}

#[test]
fn row_vector_matrices_are_byte_identical_to_glam() {
    for (name, rows, glam_m) in cases() {
        let from_rows = row_vector::from_rows(rows);
        assert_eq!(
            bytemuck::bytes_of(&rows),
            bytemuck::bytes_of(&from_rows),
            "{name}: from_rows is a reinterpretation"
        );
        let diff = (from_rows - glam_m)
            .abs()
            .to_cols_array()
            .into_iter()
            .fold(0.0f32, f32::max);
        assert!(
            diff <= 1e-7,
            "{name}: the row-vector matrix differs from glam's constructor by {diff}\n{from_rows}\n{glam_m}"
        );
        assert_eq!(row_vector::to_rows(&from_rows), rows);
    }
}

#[test]
fn row_vector_products_match_glam_and_gpu() {
    let Some(gpu) = gpu() else { return };
    let points = random_points(5, 10_001, 20.0);
    for (name, rows, glam_m) in cases() {
        let m = row_vector::from_rows(rows);
        let on_gpu = gpu.transform_points(&m, &points).unwrap();
        for (n, p) in points.iter().enumerate() {
            let row_form = row_vector::transform_point(*p, &rows);
            let b = cpu::bound::point(&m, *p);
            assert_within(name, n, row_form, glam_m.transform_point3(*p).as_dvec3(), 2.0 * b);
            assert_within(name, n, on_gpu[n], row_form.as_dvec3(), 2.0 * b);
        }
    }
    // Concatenation: p (A B) applies A first; in glam that is B * A.
    let a = rx_matrix(0.4);
    let b = t_matrix(1.0, 2.0, 3.0);
    let ab = row_vector::multiply_rows(&a, &b);
    let glam_ba = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)) * Mat4::from_rotation_x(0.4);
    let composed = gpu.transform_points(&row_vector::from_rows(ab), &points).unwrap();
    for (n, p) in points.iter().enumerate() {
        let bound = cpu::bound::point(&glam_ba, *p) * 4.0;
        let seq = row_vector::transform_point(row_vector::transform_point(*p, &a), &b);
        assert_within("p A B", n, composed[n], seq.as_dvec3(), bound);
        assert_within(
            "B*A",
            n,
            composed[n],
            glam_ba.transform_point3(*p).as_dvec3(),
            bound,
        );
    }
    assert_no_validation_errors(gpu);
}
