//! The row-vector convention (p' = p M, translation in the bottom row) in terms of glam's
//! column-vector `Mat4`: same 16 numbers, same order in memory.

use glam::{Mat4, Vec3, Vec4};

/// The glam matrix of a row-vector matrix given by its rows, as a text prints them.
/// Byte-identical: `from_rows(r)` stores `r[0], r[1], r[2], r[3]` in that order.
pub fn from_rows(rows: [[f32; 4]; 4]) -> Mat4 {
    Mat4::from_cols_array_2d(&rows)
}

/// The rows of the row-vector form of `m` (the inverse of [`from_rows`]).
pub fn to_rows(m: &Mat4) -> [[f32; 4]; 4] {
    m.to_cols_array_2d()
}

/// `[p 1] M` computed literally as a row vector times the matrix given by rows, in f32:
/// component j is `sum_k p_k * rows[k][j]`. The result's w is dropped.
pub fn transform_point(p: Vec3, rows: &[[f32; 4]; 4]) -> Vec3 {
    let v = Vec4::from((p, 1.0));
    let col = |j: usize| v.x * rows[0][j] + v.y * rows[1][j] + v.z * rows[2][j] + v.w * rows[3][j];
    Vec3::new(col(0), col(1), col(2))
}

/// The product `A B` of two row-vector matrices given by rows (apply A, then B).
pub fn multiply_rows(a: &[[f32; 4]; 4], b: &[[f32; 4]; 4]) -> [[f32; 4]; 4] {
    let mut out = [[0.0f32; 4]; 4];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}
