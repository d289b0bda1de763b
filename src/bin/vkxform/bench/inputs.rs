//! Inputs of the scenarios, the same every run: pseudo-random points and rotations, the
//! uniform transforms, and host buffers that report a shortage of memory as an error.

use crate::CliResult;
use glam::{Mat4, Quat, Vec3};

/// A host vector of `n` copies of `v`, or an error instead of an abort when memory is short.
pub(crate) fn host_vec<T: Clone>(n: usize, v: T) -> CliResult<Vec<T>> {
    let mut out = Vec::new();
    out.try_reserve_exact(n).map_err(|e| {
        format!(
            "out of host memory for {n} items of {} bytes: {e}",
            std::mem::size_of::<T>()
        )
    })?;
    out.resize(n, v);
    Ok(out)
}

/// Deterministic pseudo-random points in [-scale, scale)^3 (xorshift; no dependency).
pub(crate) fn points(n: usize, seed: u64, scale: f32) -> CliResult<Vec<Vec3>> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    };
    let mut out = Vec::new();
    out.try_reserve_exact(n)
        .map_err(|e| format!("out of host memory for {n} points: {e}"))?;
    out.extend((0..n).map(|_| Vec3::new(next(), next(), next()) * scale));
    Ok(out)
}

/// `n` unit quaternions about pseudo-random axes by angles up to 3 rad.
pub(crate) fn unit_quats(n: usize, seed: u64) -> CliResult<Vec<Quat>> {
    let axes = points(n, seed, 1.0)?;
    let angles = points(n, seed + 1, 3.0)?;
    Ok(axes
        .iter()
        .zip(&angles)
        .map(|(a, g)| Quat::from_axis_angle((*a + Vec3::new(0.0, 0.0, 1.01)).normalize(), g.x))
        .collect())
}

/// The matrix of the uniform affine scenarios: scale, rotation and translation.
pub(crate) fn matrix() -> Mat4 {
    Mat4::from_scale_rotation_translation(
        Vec3::new(1.5, 0.5, 2.0),
        Quat::from_rotation_y(0.7),
        Vec3::new(10.0, -5.0, 2.5),
    )
}

/// The rotation of the uniform rotation scenarios.
pub(crate) fn quaternion() -> Quat {
    Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.9)
}
