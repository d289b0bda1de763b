//! Vector operations, batched: dot and cross products, normalisation, length, and the length
//! of the projection of v onto a direction u.
//!
//! Conventions (the same in [`crate::cpu::vectors`]):
//! - `cross_each(a, b)` is the right-hand-rule product: x × y = z, in any right-handed basis.
//!   Its components do not depend on the handedness of the basis, so in a left-handed one the
//!   same numbers follow the left-hand rule (see [`crate::axes`]).
//! - A direction must exist where one is needed: a zero vector, or one with a NaN or infinite
//!   component, is [`crate::Error::InvalidInput`] naming the argument (`v`, `u`) and the index
//!   in [`Gpu::normalize_each`] and [`Gpu::projection_length_each`].
//!   [`Gpu::normalize_or_zero_each`] returns the zero vector for those instead.
//! - Lengths and normalisation scale by the largest |component| first, so vectors of any
//!   finite size work: a vector of length 1e-30 normalises to a unit vector (glam's
//!   `normalize_or_zero` returns zero for it) and a length of 1e30 does not overflow.
//!   Subnormal components (below 1.2e-38) count as zero in normalisation, lengths and
//!   projections, on every device: many GPUs flush them, so their direction would otherwise
//!   depend on the device.
//! - Dot products, cross products and lengths of vectors with NaN or infinity follow IEEE
//!   arithmetic: point clouds use NaN for missing samples.
//!
//! Accuracy: a dot of three terms is within `3 eps sum |a_k b_k|` of the exact value, a cross
//! product component within `2 eps (|a_i b_j| + |a_j b_i|)`, lengths and unit vectors within a
//! few ulp (see [`crate::cpu::vectors::bound`]).

use crate::context::Gpu;
use crate::error::Result;
use crate::exec::call::Launch;
use crate::exec::spec::{check, input, output, spirv, KernelSpec, Modes};
use crate::ops::forms::forms;
use glam::Vec3;

/// Why a vector without direction is rejected.
pub(crate) const NO_DIRECTION: &str =
    "vector is zero or has a NaN or infinite component: it has no direction";

/// One vector operation on packed xyz items (a mode); the output is a float or an xyz item.
pub(crate) const VECTORS: KernelSpec = KernelSpec {
    name: "vectors",
    spirv: spirv!("vectors"),
    bindings: &[input("a", 12), input("b", 12), output("dst", 0)],
    checks: &[check("a", NO_DIRECTION), check("b", NO_DIRECTION)],
    wide_items: 4,
    params: 0,
};

/// Modes of [`VECTORS`].
#[derive(Clone, Copy)]
enum VectorOp {
    Dot,
    Cross,
    Normalize,
    NormalizeOrZero,
    Length,
    ProjectionLength,
}

impl Modes for VectorOp {
    fn values(&self) -> [u32; 4] {
        [*self as u32, 0, 0, 0]
    }
}

fn dot_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(VectorOp::Dot))
}

fn cross_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(VectorOp::Cross))
}

fn normalize_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(VectorOp::Normalize))
}

fn normalize_or_zero_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(VectorOp::NormalizeOrZero))
}

fn length_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(VectorOp::Length))
}

fn projection_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(VectorOp::ProjectionLength))
}

forms! {
    /// Dot products a_i · b_i. The lengths must match.
    map DOT_EACH: dot_each, dot_each_into, dot_each_buf;
    kernel VECTORS, launch dot_launch();
    [a: Vec3 => "a", b: Vec3 => "b"] () -> f32 => "dst"; cpu crate::cpu::vectors::dot_each
}

forms! {
    /// Cross products a_i × b_i (x × y = z; anti-commutative: b × a = -(a × b)). The lengths
    /// must match.
    inout CROSS_EACH: cross_each, cross_each_into, cross_each_in_place, cross_each_buf;
    kernel VECTORS, launch cross_launch();
    [] [a: Vec3 => "a"] [b: Vec3 => "b"] -> "dst"; cpu crate::cpu::vectors::cross_each
}

forms! {
    /// Unit vectors v_i / |v_i|. A zero or non-finite v_i is an error naming `v` and the index
    /// (see [`Gpu::normalize_or_zero_each`] for a zero result instead).
    inout NORMALIZE_EACH: normalize_each, normalize_each_into, normalize_each_in_place, normalize_each_buf;
    kernel VECTORS, launch normalize_launch();
    [] [v: Vec3 => "a"] [] -> "dst"; cpu crate::cpu::vectors::normalize_each
}

forms! {
    /// Unit vectors v_i / |v_i|, or the zero vector where v_i is zero or not finite (glam's
    /// `normalize_or_zero`, except that tiny normal vectors are normalised, not zeroed).
    inout NORMALIZE_OR_ZERO_EACH: normalize_or_zero_each, normalize_or_zero_each_into, normalize_or_zero_each_in_place, normalize_or_zero_each_buf;
    kernel VECTORS, launch normalize_or_zero_launch();
    [] [v: Vec3 => "a"] [] -> "dst"; cpu crate::cpu::vectors::normalize_or_zero_each
}

forms! {
    /// Lengths |v_i|, without overflow or underflow in the squares.
    map LENGTH_EACH: length_each, length_each_into, length_each_buf;
    kernel VECTORS, launch length_launch();
    [v: Vec3 => "a"] () -> f32 => "dst"; cpu crate::cpu::vectors::length_each
}

forms! {
    /// Signed lengths of the projections of v_i onto the directions u_i: v_i · u_i / |u_i|,
    /// which is v_i · u_i for unit u_i (the component of v_i along u_i). A zero or non-finite
    /// u_i is an error naming `u` and the index. The lengths must match.
    map PROJECTION_LENGTH_EACH: projection_length_each, projection_length_each_into, projection_length_each_buf;
    kernel VECTORS, launch projection_launch();
    [v: Vec3 => "a", u: Vec3 => "b"] () -> f32 => "dst"; cpu crate::cpu::vectors::projection_length_each
}
