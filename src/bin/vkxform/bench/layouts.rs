//! Benchmark scenarios of the uniform transforms on the layouts users hold besides packed
//! `Vec3`: 16-byte items (`affine_vec4`, `rotate_vec4`) and three columns (`affine_soa`,
//! `rotate_soa`), with the same paths as the packed scenarios.

use super::accuracy::{affine_rel_err, rotate_rel_err};
use super::elementwise::{measure, Case, Forms};
use super::inputs::{host_vec, matrix, points, quaternion};
use super::measure::{Measured, Row};
use crate::CliResult;
use glam::{Vec3, Vec3A};
use rayon::prelude::*;
use vkxform::Gpu;

/// The largest error of 16-byte results, through the packed checks.
fn vec4_err(p: &[Vec3A], got: &[Vec3A], err: impl Fn(&[Vec3], &[Vec3]) -> f64) -> f64 {
    let cap = p.len().min(1_000_000);
    let packed = |v: &[Vec3A]| -> Vec<Vec3> { v[..cap].iter().map(|a| Vec3::from(*a)).collect() };
    err(&packed(p), &packed(got))
}

/// `transform_points_a` on n 16-byte points.
pub(crate) fn affine_vec4(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let m = matrix();
    let p: Vec<Vec3A> = points(n, 1, 100.0)?.into_iter().map(Vec3A::from).collect();
    let got = gpu.transform_points_a(&m, &p)?;
    let err = vec4_err(&p, &got, |p, g| affine_rel_err(&m, p, g));
    drop(got);
    let forms = Forms {
        plain: &|p| gpu.transform_points_a(&m, p),
        into: &|p, o| gpu.transform_points_a_into(&m, p, o),
        buf: &|s, d| gpu.transform_points_a_buf(&m, s, d),
    };
    let case = Case {
        name: "affine_vec4",
        input: &p,
        err,
        bytes: 32 * n as u64,
    };
    measure(gpu, case, runs, rows, forms, |q| m.transform_point3a(q))
}

/// `rotate_vectors_a` on n 16-byte vectors.
pub(crate) fn rotate_vec4(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let q = quaternion();
    let p: Vec<Vec3A> = points(n, 2, 100.0)?.into_iter().map(Vec3A::from).collect();
    let got = gpu.rotate_vectors_a(q, &p)?;
    let err = vec4_err(&p, &got, |p, g| rotate_rel_err(&[q], None, p, g));
    drop(got);
    let forms = Forms {
        plain: &|p| gpu.rotate_vectors_a(q, p),
        into: &|p, o| gpu.rotate_vectors_a_into(q, p, o),
        buf: &|s, d| gpu.rotate_vectors_a_buf(q, s, d),
    };
    let case = Case {
        name: "rotate_vec4",
        input: &p,
        err,
        bytes: 32 * n as u64,
    };
    measure(gpu, case, runs, rows, forms, |v| q * v)
}

/// Columns of n points, and the packed points for the error checks.
fn columns(n: usize, seed: u64) -> CliResult<([Vec<f32>; 3], Vec<Vec3>)> {
    let p = points(n, seed, 100.0)?;
    let cols = [0, 1, 2].map(|k| p.iter().map(|v| v[k]).collect::<Vec<f32>>());
    Ok((cols, p))
}

fn packed(cols: &[Vec<f32>; 3]) -> Vec<Vec3> {
    let cap = cols[0].len().min(1_000_000);
    (0..cap)
        .map(|i| Vec3::new(cols[0][i], cols[1][i], cols[2][i]))
        .collect()
}

type SoaPlain<'a> = &'a dyn Fn(&[f32], &[f32], &[f32]) -> vkxform::Result<[Vec<f32>; 3]>;
type SoaInto<'a> = &'a dyn Fn([&[f32]; 3], [&mut [f32]; 3]) -> vkxform::Result<()>;
type SoaBuf<'a> = &'a dyn Fn(
    [&vkxform::GpuBuffer<'_, f32>; 3],
    [&mut vkxform::GpuBuffer<'_, f32>; 3],
) -> vkxform::Result<()>;

/// One column scenario: the device forms and the glam transform of one point.
#[allow(clippy::too_many_arguments)]
fn soa_scenario(
    gpu: &Gpu,
    name: &'static str,
    n: usize,
    runs: usize,
    rows: &mut Vec<Row>,
    err: f64,
    cols: &[Vec<f32>; 3],
    (plain, into, buf): (SoaPlain<'_>, SoaInto<'_>, SoaBuf<'_>),
    f: impl Fn(Vec3) -> Vec3 + Sync,
) -> CliResult {
    let [xs, ys, zs] = cols;
    let (bx, by, bz) = (gpu.buffer_from(xs)?, gpu.buffer_from(ys)?, gpu.buffer_from(zs)?);
    let (mut dx, mut dy, mut dz) = (
        gpu.buffer::<f32>(n)?,
        gpu.buffer::<f32>(n)?,
        gpu.buffer::<f32>(n)?,
    );
    let mut out = [host_vec(n, 0.0f32)?, host_vec(n, 0.0f32)?, host_vec(n, 0.0f32)?];
    let mut into_out = [host_vec(n, 0.0f32)?, host_vec(n, 0.0f32)?, host_vec(n, 0.0f32)?];
    let mut par = [host_vec(n, 0.0f32)?, host_vec(n, 0.0f32)?, host_vec(n, 0.0f32)?];
    let mut ms = Measured::new(rows, name, n, 24 * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(plain(xs, ys, zs)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        let [a, b, c] = &mut into_out;
        Ok(into([xs, ys, zs], [a, b, c])?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(buf([&bx, &by, &bz], [&mut dx, &mut dy, &mut dz])?)
    });
    ms.add("glam_1t", None, || {
        let [a, b, c] = &mut out;
        for i in 0..xs.len() {
            let r = f(Vec3::new(xs[i], ys[i], zs[i]));
            (a[i], b[i], c[i]) = (r.x, r.y, r.z);
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let (mut a, mut b, mut c) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for i in 0..xs.len() {
            let r = f(Vec3::new(xs[i], ys[i], zs[i]));
            a.push(r.x);
            b.push(r.y);
            c.push(r.z);
        }
        std::hint::black_box((a, b, c));
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        let [a, b, c] = &mut par;
        a.par_chunks_mut(1 << 14)
            .zip(b.par_chunks_mut(1 << 14))
            .zip(c.par_chunks_mut(1 << 14))
            .enumerate()
            .for_each(|(k, ((a, b), c))| {
                let base = k << 14;
                for j in 0..a.len() {
                    let i = base + j;
                    let r = f(Vec3::new(xs[i], ys[i], zs[i]));
                    (a[j], b[j], c[j]) = (r.x, r.y, r.z);
                }
            });
        std::hint::black_box(&mut par);
        Ok(())
    });
    ms.finish()
}

/// `transform_points_soa` on n points in three columns.
pub(crate) fn affine_soa(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let m = matrix();
    let (cols, p) = columns(n, 1)?;
    let got = gpu.transform_points_soa(&m, &cols[0], &cols[1], &cols[2])?;
    let err = affine_rel_err(&m, &p[..got[0].len().min(1_000_000)], &packed(&got));
    drop(got);
    let plain = |x: &[f32], y: &[f32], z: &[f32]| gpu.transform_points_soa(&m, x, y, z);
    let into = |[x, y, z]: [&[f32]; 3], [a, b, c]: [&mut [f32]; 3]| {
        gpu.transform_points_soa_into(&m, x, y, z, a, b, c)
    };
    let buf = |[x, y, z]: [&vkxform::GpuBuffer<'_, f32>; 3],
               [a, b, c]: [&mut vkxform::GpuBuffer<'_, f32>; 3]| {
        gpu.transform_points_soa_buf(&m, x, y, z, a, b, c)
    };
    soa_scenario(
        gpu,
        "affine_soa",
        n,
        runs,
        rows,
        err,
        &cols,
        (&plain, &into, &buf),
        |v| m.transform_point3(v),
    )
}

/// `rotate_vectors_soa` on n vectors in three columns.
pub(crate) fn rotate_soa(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let q = quaternion();
    let (cols, p) = columns(n, 2)?;
    let got = gpu.rotate_vectors_soa(q, &cols[0], &cols[1], &cols[2])?;
    let err = rotate_rel_err(&[q], None, &p[..got[0].len().min(1_000_000)], &packed(&got));
    drop(got);
    let plain = |x: &[f32], y: &[f32], z: &[f32]| gpu.rotate_vectors_soa(q, x, y, z);
    let into =
        |[x, y, z]: [&[f32]; 3], [a, b, c]: [&mut [f32]; 3]| gpu.rotate_vectors_soa_into(q, x, y, z, a, b, c);
    let buf = |[x, y, z]: [&vkxform::GpuBuffer<'_, f32>; 3],
               [a, b, c]: [&mut vkxform::GpuBuffer<'_, f32>; 3]| {
        gpu.rotate_vectors_soa_buf(q, x, y, z, a, b, c)
    };
    soa_scenario(
        gpu,
        "rotate_soa",
        n,
        runs,
        rows,
        err,
        &cols,
        (&plain, &into, &buf),
        |v| q * v,
    )
}
