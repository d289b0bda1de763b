//! SLERP and NLERP of quaternion pairs.
//!
//! Conventions (the same in [`crate::cpu::slerp`]):
//! - SLERP(a, b, t) = sin((1-t)θ)/sin θ · a + sin(tθ)/sin θ · b, θ = arccos(a·b), along the
//!   shorter arc (b is negated when a·b < 0, decided bit for bit as
//!   [`crate::cpu::slerp::hemisphere_sign`] does), for any finite t: outside [0, 1] it
//!   extrapolates at constant angular speed. When θ < 1.41e-3 (a·b > 1 - 1e-6) the LERP weights
//!   are used, which differ from SLERP by less than 1e-10 there. Results are unit length for
//!   every finite t (tθ is reduced exactly), and within 1e-6 of f64 for t in
//!   [`crate::cpu::slerp::ACCURATE_T`]. arccos and sin are polynomial implementations accurate
//!   to ~2e-7 on every device (GLSL's `acos` on lavapipe is off by 1.6e-4).
//! - NLERP is normalised LERP along the shorter arc. It moves at constant speed along the
//!   chord, not the arc, so the rotation is slower near the keys and faster between them.
//! - Inputs need not be unit: they are normalised first. Zero or non-finite quaternions (see
//!   [`crate::quat`]) and non-finite parameters are [`crate::Error::InvalidInput`] naming `a`,
//!   `b` or `t` and the index.

use crate::context::Gpu;
use crate::error::Result;
use crate::exec::call::Launch;
use crate::exec::spec::{check, input, output, spirv, KernelSpec, Modes};
use crate::ops::forms::forms;
use crate::ops::quat::BAD_QUAT;
use glam::Quat;

/// SLERP or NLERP of quaternion pairs.
pub(crate) const INTERPOLATE: KernelSpec = KernelSpec {
    name: "slerp",
    spirv: spirv!("slerp"),
    bindings: &[
        input("qa", 16),
        input("qb", 16),
        input("ts", 4),
        output("dst", 16),
    ],
    checks: &[
        check("qa", BAD_QUAT),
        check("qb", BAD_QUAT),
        check("ts", "interpolation parameter is NaN or infinite"),
    ],
    wide_items: 1,
    params: 0,
};

/// Modes of [`INTERPOLATE`].
enum Interpolate {
    Slerp,
    Nlerp,
}

impl Modes for Interpolate {
    fn values(&self) -> [u32; 4] {
        [matches!(self, Interpolate::Nlerp).into(), 0, 0, 0]
    }
}

fn slerp_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(Interpolate::Slerp))
}

fn nlerp_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(Interpolate::Nlerp))
}

forms! {
    /// SLERP of each pair: `out[i] = slerp(a[i], b[i], t[i])`, shorter arc, any t, unit output
    /// (see the module doc). All three lengths must match.
    inout SLERP_EACH: slerp_each, slerp_each_into, slerp_each_in_place, slerp_each_buf;
    kernel INTERPOLATE, launch slerp_launch();
    [] [a: Quat => "qa"] [b: Quat => "qb", t: f32 => "ts"] -> "dst"; cpu crate::cpu::slerp::slerp_each
}

forms! {
    /// Normalised LERP of each pair, shorter arc. Cheaper than SLERP but not constant speed.
    inout NLERP_EACH: nlerp_each, nlerp_each_into, nlerp_each_in_place, nlerp_each_buf;
    kernel INTERPOLATE, launch nlerp_launch();
    [] [a: Quat => "qa"] [b: Quat => "qb", t: f32 => "ts"] -> "dst"; cpu crate::cpu::slerp::nlerp_each
}
