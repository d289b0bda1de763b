//! The `spherical` scenario of `vkxform bench`: Cartesian to spherical coordinates on the
//! device against the same conversion written plainly with the standard library's f32
//! `atan2` and `sqrt` on one thread and on all cores.

use super::accuracy::{max_sampled, ERR_SAMPLES};
use super::elementwise::{measure, Case, Forms};
use super::inputs::points;
use super::measure::Row;
use crate::CliResult;
use glam::Vec3;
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
pub(crate) fn spherical(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let p = points(n, 14, 100.0)?;
    let got = gpu.cartesian_to_spherical(&p)?;
    let err = spherical_err(&p, &got);
    drop(got);
    let forms = Forms {
        plain: &|p| gpu.cartesian_to_spherical(p),
        into: &|p, o| gpu.cartesian_to_spherical_into(p, o),
        buf: &|s, d| gpu.cartesian_to_spherical_buf(s, d),
    };
    let case = Case {
        name: "spherical",
        input: &p,
        err,
        bytes: 24 * n as u64,
    };
    measure(gpu, case, runs, rows, forms, to_spherical_std)
}
