//! Axis conversions on the device: points, vectors and normals, quaternions and matrices
//! converted by the signed permutation of an [`AxisChange`] (see [`crate::axes`] for the
//! conventions and the host-side conversions of single values, tracks and poses).
//!
//! Every result is exact: a signed permutation only moves and negates components, so NaN,
//! infinity and -0 come through as they are, and converting there and back returns the input
//! bit for bit. Quaternions follow the rule for every quaternion argument (finite, not zero).

use crate::axes::AxisChange;
use crate::context::Gpu;
use crate::error::Result;
use crate::exec::call::Launch;
use crate::exec::spec::{check, input, output, spirv, KernelSpec, Modes};
use crate::ops::forms::forms;
use crate::ops::quat::BAD_QUAT;
use glam::{Mat4, Quat, Vec3};

/// A signed permutation of xyz items, quaternions or 4x4 matrices (a mode).
pub(crate) const AXES: KernelSpec = KernelSpec {
    name: "axes",
    spirv: spirv!("axes"),
    bindings: &[input("src", 0), output("dst", 0)],
    checks: &[check("src", BAD_QUAT)],
    wide_items: 4,
    params: std::mem::size_of::<AxisParams>(),
};

/// Modes of [`AXES`]: what an item is.
#[derive(Clone, Copy)]
enum Item {
    Vec3,
    Quat,
    Mat4,
}

impl Modes for Item {
    fn values(&self) -> [u32; 4] {
        [*self as u32, 0, 0, 0]
    }
}

/// The pushed permutation and signs (for quaternions the signs times det P).
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct AxisParams {
    perm: [u32; 4],
    sign: [f32; 4],
}

fn launch(change: &AxisChange, item: Item) -> Result<Launch<'static>> {
    let p = change.permutation();
    let mut s = change.signs();
    if matches!(item, Item::Quat) {
        s = s.map(|x| x * change.determinant());
    }
    let params = AxisParams {
        perm: [p[0] as u32, p[1] as u32, p[2] as u32, 3],
        sign: [s[0], s[1], s[2], change.determinant()],
    };
    Ok(Launch::plain().modes(item).params(&params))
}

fn vec3_launch(_: &Gpu, change: &AxisChange) -> Result<Launch<'static>> {
    launch(change, Item::Vec3)
}

fn quat_launch(_: &Gpu, change: &AxisChange) -> Result<Launch<'static>> {
    launch(change, Item::Quat)
}

fn mat4_launch(_: &Gpu, change: &AxisChange) -> Result<Launch<'static>> {
    launch(change, Item::Mat4)
}

forms! {
    /// Points, vectors or normals in another axis convention: P c (all three convert alike,
    /// P being orthogonal). Exact.
    inout CONVERT_AXES: convert_axes, convert_axes_into, convert_axes_in_place, convert_axes_buf;
    kernel AXES, launch vec3_launch(change: &AxisChange);
    [] [c: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::axes::convert_axes
}

forms! {
    /// Quaternions in another axis convention: (det P · P v, w) for q = (v, w), the rotation
    /// whose matrix is P R P^T. Exact; zero or non-finite quaternions are an error naming `q`.
    inout CONVERT_AXES_QUATS: convert_axes_quats, convert_axes_quats_into, convert_axes_quats_in_place, convert_axes_quats_buf;
    kernel AXES, launch quat_launch(change: &AxisChange);
    [] [q: Quat => "src"] [] -> "dst"; cpu crate::cpu::axes::convert_axes_quats
}

forms! {
    /// Matrices (transforms, poses) in another axis convention: P M P^-1 = P M P^T, for any
    /// 4x4 matrix in the column-vector convention. Exact.
    inout CONVERT_AXES_MAT4: convert_axes_mat4, convert_axes_mat4_into, convert_axes_mat4_in_place, convert_axes_mat4_buf;
    kernel AXES, launch mat4_launch(change: &AxisChange);
    [] [m: Mat4 => "src"] [] -> "dst"; cpu crate::cpu::axes::convert_axes_mat4
}
