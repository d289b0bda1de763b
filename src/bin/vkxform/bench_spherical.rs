//! The `spherical` scenario of `vkxform bench`: Cartesian to spherical coordinates on the
//! device against the same conversion written plainly with the standard library's f32
//! `atan2` and `sqrt` on one thread and on all cores.

use crate::bench::{host_vec, max_sampled, points, Measured, Row, ERR_SAMPLES};
use crate::CliResult;
use glam::Vec3;
use rayon::prelude::*;
use vkxform::cpu::coords::{bound::angle_diff, exact};
use vkxform::Gpu;

/// (r, theta, phi) as a user would write it with the standard library (same conventions at
/// the axes: phi = 0 on the z axis, +pi for the float -pi).
fn to_spherical_std(p: Vec3) -> Vec3 {
    let rho = (p.x * p.x + p.y * p.y).sqrt();
    let r = (rho * rho + p.z * p.z).sqrt();
    let theta = if r == 0.0 { 0.0 } else { rho.atan2(p.z) };
    let phi = if rho == 0.0 { 0.0 } else { p.y.atan2(p.x) };
    let phi = if phi == -std::f32::consts::PI { -phi } else { phi };
    Vec3::new(r, theta, phi)
}

/// The larger of the angle error (rad) and the relative error of r, over sampled items.
fn spherical_err(p: &[Vec3], got: &[Vec3]) -> f64 {
    max_sampled(p.len(), ERR_SAMPLES, |i| {
        let want = exact::to_spherical(p[i].as_dvec3());
        let g = got[i].as_dvec3();
        let r = (g.x - want.x).abs() / want.x.max(f64::MIN_POSITIVE);
        r.max((g.y - want.y).abs()).max(angle_diff(g.z, want.z))
    })
}

/// `spherical`: n points in [-100, 100)^3.
pub fn bench_spherical(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let p = points(n, 14, 100.0)?;
    let got = gpu.cartesian_to_spherical(&p)?;
    let err = spherical_err(&p, &got);
    drop(got);
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let src = gpu.buffer_from(&p)?;
    let mut dst = gpu.buffer::<Vec3>(n)?;
    let mut into = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "spherical", n, 24 * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.cartesian_to_spherical(&p)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.cartesian_to_spherical_into(&p, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.cartesian_to_spherical_buf(&src, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        for (o, q) in out.iter_mut().zip(&p) {
            *o = to_spherical_std(*q);
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<Vec3> = p.iter().map(|q| to_spherical_std(*q)).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_chunks_mut(1 << 14)
            .zip(p.par_chunks(1 << 14))
            .for_each(|(o, q)| {
                for (o, q) in o.iter_mut().zip(q) {
                    *o = to_spherical_std(*q);
                }
            });
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}
