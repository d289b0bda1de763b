//! The transform scenarios of packed items: `affine` (one matrix), `rotate` (one rotation),
//! `rigid` (a rotation and a translation per point) and `slerp` (one interpolation per pair).

use super::accuracy::{affine_rel_err, quat_err, rotate_rel_err};
use super::elementwise::{measure, Case, Forms};
use super::inputs::{host_vec, matrix, points, quaternion, unit_quats};
use super::measure::{Measured, Row};
use crate::CliResult;
use glam::{Quat, Vec3};
use rayon::prelude::*;
use vkxform::{cpu, Gpu};

/// `affine`: n points in [-100, 100)^3 by one affine matrix.
pub(crate) fn affine(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let m = matrix();
    let p = points(n, 1, 100.0)?;
    let got = gpu.transform_points(&m, &p)?;
    let err = affine_rel_err(&m, &p, &got);
    drop(got);
    let forms = Forms {
        plain: &|p| gpu.transform_points(&m, p),
        into: &|p, o| gpu.transform_points_into(&m, p, o),
        buf: &|s, d| gpu.transform_points_buf(&m, s, d),
    };
    let case = Case {
        name: "affine",
        input: &p,
        err,
        bytes: 24 * n as u64,
    };
    measure(gpu, case, runs, rows, forms, |q| m.transform_point3(q))
}

/// `rotate`: n vectors by one unit quaternion.
pub(crate) fn rotate(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let q = quaternion();
    let p = points(n, 2, 100.0)?;
    let got = gpu.rotate_vectors(q, &p)?;
    let err = rotate_rel_err(&[q], None, &p, &got);
    drop(got);
    let forms = Forms {
        plain: &|p| gpu.rotate_vectors(q, p),
        into: &|p, o| gpu.rotate_vectors_into(q, p, o),
        buf: &|s, d| gpu.rotate_vectors_buf(q, s, d),
    };
    let case = Case {
        name: "rotate",
        input: &p,
        err,
        bytes: 24 * n as u64,
    };
    measure(gpu, case, runs, rows, forms, |v| q * v)
}

/// `rigid`: n points, each by its own rotation and translation.
pub(crate) fn rigid(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let p = points(n, 3, 100.0)?;
    let t = points(n, 4, 10.0)?;
    let q: Vec<Quat> = points(n, 5, 1.0)?
        .iter()
        .map(|v| Quat::from_axis_angle((*v + Vec3::new(0.0, 0.0, 1.5)).normalize(), v.x * 3.0))
        .collect();
    let got = gpu.transform_points_rigid_each(&q, &t, &p)?;
    let err = rotate_rel_err(&q, Some(&t), &p, &got);
    drop(got);
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let (qb, tb, pb) = (gpu.buffer_from(&q)?, gpu.buffer_from(&t)?, gpu.buffer_from(&p)?);
    let mut dst = gpu.buffer::<Vec3>(n)?;
    let mut into = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "rigid", n, (12 + 16 + 12 + 12) * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.transform_points_rigid_each(&q, &t, &p)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.transform_points_rigid_each_into(&q, &t, &p, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.transform_points_rigid_each_buf(&qb, &tb, &pb, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        for i in 0..n {
            out[i] = q[i] * p[i] + t[i];
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<Vec3> = (0..n).map(|i| q[i] * p[i] + t[i]).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_iter_mut()
            .enumerate()
            .with_min_len(1 << 14)
            .for_each(|(i, o)| {
                *o = q[i] * p[i] + t[i];
            });
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}

/// `slerp`: n pairs of unit quaternions, each interpolated at its own parameter in [0, 1).
pub(crate) fn slerp(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let a = unit_quats(n, 6)?;
    let b = unit_quats(n, 8)?;
    let t: Vec<f32> = points(n, 10, 0.5)?.iter().map(|v| v.x + 0.5).collect();
    let got = gpu.slerp_each(&a, &b, &t)?;
    let err = quat_err(&got, |i| {
        cpu::slerp::slerp_f64(a[i].as_dquat(), b[i].as_dquat(), f64::from(t[i]))
    });
    drop(got);
    let mut out = host_vec(n, Quat::IDENTITY)?;
    let mut out_par = host_vec(n, Quat::IDENTITY)?;
    let (ab, bb, tb) = (gpu.buffer_from(&a)?, gpu.buffer_from(&b)?, gpu.buffer_from(&t)?);
    let mut dst = gpu.buffer::<Quat>(n)?;
    let mut into = host_vec(n, Quat::IDENTITY)?;
    let mut ms = Measured::new(rows, "slerp", n, (16 + 16 + 4 + 16) * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.slerp_each(&a, &b, &t)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.slerp_each_into(&a, &b, &t, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.slerp_each_buf(&ab, &bb, &tb, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        for i in 0..n {
            out[i] = a[i].slerp(b[i], t[i]);
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<Quat> = (0..n).map(|i| a[i].slerp(b[i], t[i])).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_iter_mut()
            .enumerate()
            .with_min_len(1 << 14)
            .for_each(|(i, o)| *o = a[i].slerp(b[i], t[i]));
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}
