//! # vkxform
//!
//! Bulk transforms of 3D points, vectors and normals on any Vulkan device, Mesa lavapipe
//! (software Vulkan on the CPU) included, each checked against a glam reference in [`cpu`].
//!
//! ```no_run
//! use glam::{Mat4, Quat, Vec3};
//! let gpu = vkxform::Gpu::new()?;
//! let m = Mat4::from_rotation_translation(Quat::from_rotation_z(0.5), Vec3::new(1.0, 2.0, 3.0));
//! let points = vec![Vec3::X; 1_000_000];
//! let moved = gpu.transform_points(&m, &points)?;
//! assert_eq!(moved.len(), points.len());
//! # Ok::<(), vkxform::Error>(())
//! ```
//!
//! ## Convention
//! vkxform uses glam's column-vector convention: **p' = M p**, translation in the last column
//! (`m.w_axis`), matrices composed right to left (`A * B` applies B first). Texts that use row
//! vectors (p' = p M, translation in the bottom row, as DirectXMath and many game-math texts
//! write it) print the transpose of that matrix, so a row-vector matrix written out row by row
//! is *byte-identical* to glam's column-major `Mat4`: its first printed row is glam's `x_axis`,
//! its bottom row (the translation) is glam's `w_axis`. [`row_vector::from_rows`] takes the rows
//! as printed. A row-vector chain `p A B` (A first) is glam's `B * A`. The test
//! `tests/seed_matrices.rs` proves this on a row-vector text's own T, S, Rx, Ry, Rz and
//! basis-change matrices. Quaternions are (x, y, z, w) in both.
//!
//! ## What is here
//! - [`affine`]: points, vectors, normals, one matrix or one per point; [`layouts`]: the same
//!   (and rotations) on 16-byte items and on columns (structure of arrays).
//! - [`quat`]: rotations, rigid transforms, products, inverses, axis-angle, matrices.
//! - [`interpolate`], [`sample`] and [`tracks`]: SLERP/NLERP of pairs and sampling of keyframe
//!   tracks and poses.
//! - [`coords`]: Cartesian, cylindrical and spherical coordinates (ISO 80000-2).
//! - [`vectors`]: dot and cross products, normalisation, lengths, projections.
//! - [`axes`] and the `convert_axes*` operations: axis conventions (glTF, Blender, Unity,
//!   Unreal, ROS...) and handedness; [`basis`]: change of basis between child and parent.
//! - [`local_origin`]: f64 points (UTM-sized coordinates) through the f32 device without
//!   losing millimetres.
//! - [`anim`], [`hierarchy`], [`skin`] and [`clip`]: skeletons, local joint transforms to
//!   model space, skinning (linear and dual-quaternion) of many instances at once, and the
//!   fused evaluation of animation clips into skinned vertices ([`GpuClip`], [`GpuSkin`]).
//! - [`gltf`] (feature `gltf`): characters from glTF files, for the above.
//! - [`GpuBuffer`]: data that stays on the device; every operation has a `_buf` form.
//!   [`GpuTracks`] keeps keyframe tracks on the device between samplings.
//! - [`cpu`]: the same operations with glam (one thread and rayon), f64 references and bounds.
//! - [`OPERATIONS`]: every operation and its forms (`op`, `op_into`, `op_in_place` where an
//!   argument has the output's type, `op_buf`), all generated from one declaration each; the
//!   f64 operations of [`local_origin`] work on host slices and have no `_buf` form.
//!
//! Input of any size streams through a bounded working set ([`GpuOptions::memory_budget`]),
//! within the device's binding and dispatch limits. Large slices are read and written in place
//! where the device has `VK_EXT_external_memory_host`.
//!
//! ## Errors
//! Every call validates its input and returns [`Error::InvalidInput`] naming the argument and
//! element index; a failed call leaves the caller's slices as they were (for `_buf` calls see
//! [`GpuBuffer`]).

#![warn(missing_docs)]

pub mod anim;
pub mod axes;
pub mod basis;
mod context;
pub mod cpu;
mod error;
mod exec;
#[cfg(feature = "gltf")]
pub mod gltf;
#[cfg(feature = "io")]
pub mod io;
mod mem;
mod ops;
mod resident;
pub mod row_vector;
pub mod tracks;

pub use anim::{
    Channel, ChannelData, Clip, JointIndices, JointStorage, Skeleton, Skin, SkinMethod, SkinOptions,
    SkinnedMesh, Trs,
};
pub use axes::{Axes, AxisChange, Handedness};
pub use context::{
    access_rule, choose_device, enumerate_devices, parse_size, AccessPath, Choice, CpuBelow, DeviceInfo,
    DeviceSelector, Gpu, GpuOptions, HeapInfo, MemoryStats, MemoryStrategy, PciAddress, Severity,
    ShaderVariant, ValidationMessage, DEFAULT_LOCAL_SIZE, DEFAULT_MEMORY_BUDGET, DEFAULT_TIMEOUT,
    DEFAULT_ZERO_COPY_MIN_BYTES,
};
pub use error::{Error, Result, INSTALL_HINT};
pub use ops::affine::AFFINE_TOLERANCE;
pub use ops::clip::{ClipOptions, HierarchyScheme};
pub use ops::local_origin::{LocalOrigin, LocalOriginTransform};
pub use ops::{
    affine, clip, coords, hierarchy, interpolate, layouts, local_origin, quat, sample, skin, vectors,
    Operation, OPERATIONS,
};
pub use resident::{
    GpuBuffer, GpuClip, GpuSkin, GpuTracks, Sequence, SequenceBuilder, SequenceTimes, SequenceValue,
};
pub use tracks::{
    Extrapolation, Interpolation, RotationTracks, SampleOptions, Tracks, TransformTracks, Vec3Tracks,
};

pub use glam;
