//! Every operation, one file per family, and the registry that lists them.
//!
//! An operation lives in its family's file: the kernel's [`KernelSpec`] (shader, bindings,
//! checks), a launch function (host-side validation and parameters) and one `forms!`
//! declaration that generates its public forms. Its CPU reference lives in [`crate::cpu`].
//! [`OPERATIONS`] lists them all; pipelines, tests and the benchmark walk that list.

pub mod affine;
pub mod axes;
pub mod clip;
pub(crate) mod clip_plan;
pub(crate) mod clip_sequence;
pub mod coords;
pub(crate) mod forms;
pub mod hierarchy;
pub mod interpolate;
pub mod layouts;
pub mod local_origin;
pub mod quat;
pub mod sample;
pub mod skin;
pub mod vectors;

use crate::exec::spec::KernelSpec;
pub use forms::Operation;

/// Every operation, with its public forms.
pub const OPERATIONS: &[Operation] = &[
    affine::TRANSFORM_POINTS,
    affine::TRANSFORM_VECTORS,
    affine::TRANSFORM_NORMALS,
    affine::TRANSFORM_POINTS_EACH,
    quat::ROTATE_VECTORS,
    quat::ROTATE_VECTORS_EACH,
    quat::TRANSFORM_POINTS_RIGID_EACH,
    quat::QUAT_MUL_EACH,
    quat::QUAT_NORMALIZE_EACH,
    quat::QUAT_INVERSE_EACH,
    quat::QUATS_FROM_AXIS_ANGLE,
    quat::QUATS_TO_MAT4,
    quat::QUATS_TO_MAT3,
    layouts::TRANSFORM_POINTS_A,
    layouts::TRANSFORM_VECTORS_A,
    layouts::TRANSFORM_NORMALS_A,
    layouts::ROTATE_VECTORS_A,
    layouts::TRANSFORM_POINTS_SOA,
    layouts::TRANSFORM_VECTORS_SOA,
    layouts::TRANSFORM_NORMALS_SOA,
    layouts::ROTATE_VECTORS_SOA,
    interpolate::SLERP_EACH,
    interpolate::NLERP_EACH,
    sample::SAMPLE_TRACKS,
    sample::SAMPLE_POSES,
    sample::SAMPLE_UPLOADED_TRACKS,
    sample::SAMPLE_UPLOADED_POSES,
    sample::SAMPLE_TRACKS_AT,
    coords::CARTESIAN_TO_CYLINDRICAL,
    coords::CYLINDRICAL_TO_CARTESIAN,
    coords::CARTESIAN_TO_SPHERICAL,
    coords::SPHERICAL_TO_CARTESIAN,
    vectors::DOT_EACH,
    vectors::CROSS_EACH,
    vectors::NORMALIZE_EACH,
    vectors::NORMALIZE_OR_ZERO_EACH,
    vectors::LENGTH_EACH,
    vectors::PROJECTION_LENGTH_EACH,
    axes::CONVERT_AXES,
    axes::CONVERT_AXES_QUATS,
    axes::CONVERT_AXES_MAT4,
    local_origin::TRANSFORM_POINTS_F64,
    local_origin::TRANSFORM_POINTS_F64_EACH,
    local_origin::ROTATE_VECTORS_F64,
    local_origin::ROTATE_VECTORS_F64_EACH,
    local_origin::TRANSFORM_POINTS_RIGID_F64_EACH,
    hierarchy::LOCAL_TO_MODEL,
    hierarchy::LOCAL_TO_MODEL_TRS,
    skin::SKIN_POINTS,
    skin::SKIN_NORMALS,
    skin::SKIN_UPLOADED_POINTS,
    clip::EVALUATE_CLIP,
    clip::EVALUATE_CLIP_WITH_NORMALS,
    clip::EVALUATE_CLIP_JOINTS,
    clip::EVALUATE_CLIP_MODEL,
];

/// Every kernel the operations use, once each.
pub(crate) fn kernels() -> Vec<&'static KernelSpec> {
    let mut ks: Vec<&'static KernelSpec> = Vec::new();
    for op in OPERATIONS {
        if !ks.iter().any(|k| k.name == op.kernel.name) {
            ks.push(op.kernel);
        }
    }
    ks
}
