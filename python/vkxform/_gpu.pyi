"""Stubs of the Gpu operation methods, written by ``python -m vkxform._stubs`` from the
operation table; do not edit by hand."""

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._vkxform import Clip, GpuArray, GpuClip, GpuSkin, GpuTracks, RotationTracks, Skeleton, Skin, SkinnedMesh, TransformTracks, _Gpu

ArrayLike = Union[npt.ArrayLike, GpuArray]
QuatLike = Any  # (..., 4) array-like (x, y, z, w) or a scipy Rotation
MatrixLike = Any  # (4, 4), (3, 4), (3, 3) array-like used as M @ p, or a scipy Rotation
AxisChangeLike = Any  # (from, to) axis conventions, e.g. ("blender", "gltf"), or a signed permutation matrix
Result = Union[npt.NDArray[Any], GpuArray]

class Gpu(_Gpu):
    def quats_to_matrix(self, q: QuatLike, dim: int = 3, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result: ...
    def transform_points(self, m: MatrixLike, points: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Points moved by one matrix."""

    def transform_vectors(self, m: MatrixLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Direction vectors moved by one matrix (no translation)."""

    def transform_normals(self, m: MatrixLike, n: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Surface normals moved by the inverse transpose of M's upper 3x3 (not renormalised; a singular M is an error)."""

    def transform_points_each(self, ms: ArrayLike, points: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Each point moved by its own matrix (each used as M @ p)."""

    def rotate_vectors(self, q: QuatLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Vectors rotated by one quaternion (x, y, z, w) of any non-zero length, or a single Rotation."""

    def rotate_vectors_each(self, qs: QuatLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Each vector rotated by its own quaternion (or a Rotation stack)."""

    def transform_points_rigid_each(self, rot: QuatLike, trans: ArrayLike, p: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """A rigid transform per point: rotation, then translation."""

    def quat_mul_each(self, a: QuatLike, b: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Hamilton products: rotation b_i first, then a_i."""

    def quat_normalize_each(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Unit quaternions (a zero or non-finite one is an error naming its index)."""

    def quat_inverse_each(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Inverses, valid for non-unit quaternions too."""

    def quats_from_axis_angle(self, axes: ArrayLike, angles: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Quaternions from axes (normalised first) and angles in radians; a number applies to every axis."""

    def quats_to_mat4(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Homogeneous rotation matrices of the normalised quaternions (column-major per matrix)."""

    def quats_to_mat3(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Rotation matrices of the normalised quaternions (column-major per matrix)."""

    def transform_points_a(self, m: MatrixLike, points: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """transform_points on points padded to 16 bytes (read in place from a (N, 4) array's [:, :3])."""

    def transform_vectors_a(self, m: MatrixLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """transform_vectors on vectors padded to 16 bytes."""

    def transform_normals_a(self, m: MatrixLike, n: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """transform_normals on normals padded to 16 bytes."""

    def rotate_vectors_a(self, q: QuatLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """rotate_vectors on vectors padded to 16 bytes."""

    def transform_points_soa(self, m: MatrixLike, xs: Union[ArrayLike, float], ys: Union[ArrayLike, float], zs: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Tuple[Result, Result, Result]:
        """transform_points on three columns (structure of arrays): returns (xs, ys, zs)."""

    def transform_vectors_soa(self, m: MatrixLike, xs: Union[ArrayLike, float], ys: Union[ArrayLike, float], zs: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Tuple[Result, Result, Result]:
        """transform_vectors on three columns: returns (xs, ys, zs)."""

    def transform_normals_soa(self, m: MatrixLike, xs: Union[ArrayLike, float], ys: Union[ArrayLike, float], zs: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Tuple[Result, Result, Result]:
        """transform_normals on three columns: returns (xs, ys, zs)."""

    def rotate_vectors_soa(self, q: QuatLike, xs: Union[ArrayLike, float], ys: Union[ArrayLike, float], zs: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Tuple[Result, Result, Result]:
        """rotate_vectors on three columns: returns (xs, ys, zs)."""

    def slerp_each(self, a: QuatLike, b: QuatLike, t: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """SLERP of each pair along the shorter arc, any t (extrapolates outside [0, 1]); t may be one number."""

    def nlerp_each(self, a: QuatLike, b: QuatLike, t: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Normalised LERP of each pair along the shorter arc (cheaper than SLERP, not constant speed)."""

    def sample_tracks(self, tracks: Union[Union[RotationTracks, TransformTracks], GpuTracks], times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, interpolation: Any = 'slerp', extrapolation: Any = 'clamp', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Every rotation track at every time: shape times.shape + (len(tracks), 4)."""

    def sample_poses(self, tracks: Union[TransformTracks, GpuTracks], times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, interpolation: Any = 'slerp', extrapolation: Any = 'clamp', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Whole poses T R S of transform tracks at every time: times.shape + (len(tracks), 4, 4)."""

    def sample_uploaded_tracks(self, tracks: GpuTracks, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, interpolation: Any = 'slerp', extrapolation: Any = 'clamp', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """sample_tracks of tracks uploaded once with Gpu.upload_tracks."""

    def sample_uploaded_poses(self, tracks: GpuTracks, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, interpolation: Any = 'slerp', extrapolation: Any = 'clamp', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """sample_poses of transform tracks uploaded once with Gpu.upload_tracks."""

    def sample_tracks_at(self, tracks: Union[RotationTracks, TransformTracks], track: ArrayLike, time: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, interpolation: Any = 'slerp', extrapolation: Any = 'clamp', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """One (track, time) pair per output; time may be one number."""

    def cartesian_to_cylindrical(self, p: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Cylindrical coordinates (rho, phi, z), phi in (-pi, pi] (ISO 80000-2)."""

    def cylindrical_to_cartesian(self, c: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Cartesian coordinates of (rho, phi, z)."""

    def cartesian_to_spherical(self, p: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Spherical coordinates (r, theta, phi): theta the polar angle from +z in [0, pi], phi the azimuth in (-pi, pi] (ISO 80000-2)."""

    def spherical_to_cartesian(self, s: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Cartesian coordinates of (r, theta, phi)."""

    def dot_each(self, a: ArrayLike, b: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Dot products."""

    def cross_each(self, a: ArrayLike, b: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Cross products."""

    def normalize_each(self, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Unit vectors (a zero or non-finite vector is an error naming its index)."""

    def normalize_or_zero_each(self, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Unit vectors, zero where a vector has no direction."""

    def length_each(self, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Lengths (overflow-safe)."""

    def projection_length_each(self, v: ArrayLike, u: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Signed length of v along u (u need not be unit; a zero u is an error)."""

    def convert_axes(self, change: AxisChangeLike, c: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Points, vectors or normals in another axis convention; change is (from, to), e.g. ("blender", "gltf")."""

    def convert_axes_quats(self, change: AxisChangeLike, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Rotations in another axis convention."""

    def convert_axes_mat4(self, change: AxisChangeLike, m: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Matrices in another axis convention."""

    def transform_points_f64(self, m: MatrixLike, points: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """transform_points for float64 points (UTM-sized coordinates) without losing millimetres."""

    def transform_points_f64_each(self, ms: ArrayLike, points: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """transform_points_each for float64 points and matrices."""

    def rotate_vectors_f64(self, q: QuatLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """rotate_vectors for float64 vectors."""

    def rotate_vectors_f64_each(self, qs: ArrayLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """rotate_vectors_each for float64 vectors and quaternions."""

    def transform_points_rigid_f64_each(self, rot: ArrayLike, trans: ArrayLike, p: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """transform_points_rigid_each for float64 points and translations (sensor points, world poses)."""

    def local_to_model(self, skeleton: Union[Skeleton, npt.ArrayLike], locals: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Model-space matrices of many poses down a skeleton; locals (..., joints, 4, 4), parents composed first."""

    def local_to_model_trs(self, skeleton: Union[Skeleton, npt.ArrayLike], locals: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """local_to_model from (translation, rotation, scale) arrays: T R S per joint, rotations normalised."""

    def skin_points(self, bind_positions: ArrayLike, joint_indices: ArrayLike, weights: ArrayLike, joint_matrices: ArrayLike, opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', instances: Any = None, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Skinned positions of many instances: joint_matrices (..., joints, 4, 4) gives a result (..., vertices, 3)."""

    def skin_normals(self, bind_normals: ArrayLike, joint_indices: ArrayLike, weights: ArrayLike, joint_matrices: ArrayLike, opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', instances: Any = None, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Skinned normals, renormalised (the blended matrix's inverse transpose, or the blended rotation)."""

    def skin_uploaded_points(self, skin: GpuSkin, joint_matrices: GpuArray, opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', instances: Any = None, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """skin_points of a mesh uploaded with Gpu.upload_skin, joint matrices already on the device."""

    def evaluate_clip(self, clip: GpuClip, skin: GpuSkin, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', extrapolation: Any = 'clamp', hierarchy: Any = 'auto', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Skinned positions of the mesh posed by the clip at each time: times.shape + (vertices, 3)."""

    def evaluate_clip_with_normals(self, clip: GpuClip, skin: GpuSkin, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', extrapolation: Any = 'clamp', hierarchy: Any = 'auto', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Tuple[Result, Result]:
        """Skinned positions and normals (renormalised) at each time, in one pass: returns (positions, normals), each times.shape + (vertices, 3)."""

    def evaluate_clip_joints(self, clip: GpuClip, skin: GpuSkin, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', extrapolation: Any = 'clamp', hierarchy: Any = 'auto', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Skinning matrices (joint model matrix times inverse bind) at each time: times.shape + (joints, 4, 4)."""

    def evaluate_clip_model(self, clip: GpuClip, skin: GpuSkin, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', extrapolation: Any = 'clamp', hierarchy: Any = 'auto', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Model-space matrices of every skeleton joint at each time: times.shape + (nodes, 4, 4)."""

    def dot(self, a: ArrayLike, b: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Dot products."""

    def cross(self, a: ArrayLike, b: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Cross products."""

    def normalize(self, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Unit vectors (a zero or non-finite vector is an error naming its index)."""

    def normalize_or_zero(self, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Unit vectors, zero where a vector has no direction."""

    def length(self, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Lengths (overflow-safe)."""

    def projection_length(self, v: ArrayLike, u: ArrayLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Signed length of v along u (u need not be unit; a zero u is an error)."""

    def quat_mul(self, a: QuatLike, b: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Hamilton products: rotation b_i first, then a_i."""

    def quat_normalize(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Unit quaternions (a zero or non-finite one is an error naming its index)."""

    def quat_inverse(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Inverses, valid for non-unit quaternions too."""

    def slerp(self, a: QuatLike, b: QuatLike, t: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """SLERP of each pair along the shorter arc, any t (extrapolates outside [0, 1]); t may be one number."""

    def nlerp(self, a: QuatLike, b: QuatLike, t: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Normalised LERP of each pair along the shorter arc (cheaper than SLERP, not constant speed)."""

    def quat_from_axis_angle(self, axes: ArrayLike, angles: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Quaternions from axes (normalised first) and angles in radians; a number applies to every axis."""

    def quat_to_mat4(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Homogeneous rotation matrices of the normalised quaternions (column-major per matrix)."""

    def quat_to_mat3(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Rotation matrices of the normalised quaternions (column-major per matrix)."""

    def evaluate_uploaded_clip(self, clip: GpuClip, skin: GpuSkin, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', extrapolation: Any = 'clamp', hierarchy: Any = 'auto', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Skinned positions of the mesh posed by the clip at each time: times.shape + (vertices, 3)."""

    def evaluate_uploaded_clip_joints(self, clip: GpuClip, skin: GpuSkin, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', extrapolation: Any = 'clamp', hierarchy: Any = 'auto', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Skinning matrices (joint model matrix times inverse bind) at each time: times.shape + (joints, 4, 4)."""

    def evaluate_uploaded_clip_model(self, clip: GpuClip, skin: GpuSkin, times: Union[ArrayLike, float], opts: Optional[Union[str, Dict[str, Any]]] = None, *, method: Any = 'linear', extrapolation: Any = 'clamp', hierarchy: Any = 'auto', out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result:
        """Model-space matrices of every skeleton joint at each time: times.shape + (nodes, 4, 4)."""
