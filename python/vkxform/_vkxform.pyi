"""Type stubs of the native module (see ``vkxform`` for the conventions)."""

from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.ArrayLike, "GpuArray"]
QuatLike = Any  # (..., 4) array-like (x, y, z, w) or a scipy Rotation
MatrixLike = Any  # (4, 4), (3, 4), (3, 3) array-like used as M @ p, or a scipy Rotation
Result = Union[npt.NDArray[np.float32], "GpuArray"]
Interpolation = Literal["slerp", "nlerp", "step"]
Extrapolation = Literal["clamp", "loop"]
Kind = Literal["vec3", "quat", "f32", "u32", "mat4", "mat3"]

INSTALL_HINT: str
__version__: str

def devices(device: Optional[Union[int, str]] = None) -> List[Dict[str, Any]]:
    """Every Vulkan device as ``vkxform info`` lists it (name, type, driver, limits, ``uuid``,
    ``pci``), each with ``chosen`` and ``reason`` for the selector given (or ``VKXFORM_DEVICE``)."""

class GpuArray:
    """An array kept on the device (``Gpu.array``, ``Gpu.zeros``, or the result of a call
    whose inputs were device arrays). Usable wherever an array is, and as ``out=``."""

    @property
    def shape(self) -> Tuple[int, ...]: ...
    @property
    def dtype(self) -> np.dtype[Any]: ...
    @property
    def kind(self) -> Kind: ...
    @property
    def ndim(self) -> int: ...
    @property
    def count(self) -> int:
        """Elements (points, quaternions, matrices), not floats."""
    @property
    def nbytes(self) -> int: ...
    def __len__(self) -> int: ...
    def numpy(self) -> npt.NDArray[Any]:
        """A copy in a new numpy array (matrices column-major per matrix, as every result)."""
    def __array__(self, dtype: Any = None, copy: Optional[bool] = None) -> npt.NDArray[Any]: ...

class GpuTracks:
    """Tracks uploaded once by ``Gpu.upload_tracks``; sampled without copying keys again."""

    @property
    def has_poses(self) -> bool: ...
    def __len__(self) -> int: ...

class RotationTracks:
    """Rotation keyframe tracks, validated once (times finite and strictly increasing, keys
    finite and non-zero), keys normalised and hemisphere-fixed."""

    def __init__(self, tracks: Sequence[Tuple[npt.ArrayLike, QuatLike]]) -> None:
        """``tracks``: one ``(times (K,), keys (K, 4) or Rotation)`` pair per track."""
    @staticmethod
    def from_arrays(times: npt.ArrayLike, keys: QuatLike) -> "RotationTracks":
        """``times`` (K,) shared or (T, K); ``keys`` (T, K, 4)."""
    @property
    def key_count(self) -> int: ...
    def track(self, i: int) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def __len__(self) -> int: ...

class Vec3Tracks:
    """Translation or scale keyframe tracks (finite values)."""

    def __init__(self, tracks: Sequence[Tuple[npt.ArrayLike, npt.ArrayLike]]) -> None: ...
    @staticmethod
    def from_arrays(times: npt.ArrayLike, values: npt.ArrayLike) -> "Vec3Tracks": ...
    @property
    def key_count(self) -> int: ...
    def track(self, i: int) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def __len__(self) -> int: ...

class TransformTracks:
    """Rotation, translation and scale channels of the same tracks, for ``sample_poses``."""

    def __init__(self, rotations: RotationTracks, translations: Vec3Tracks, scales: Vec3Tracks) -> None: ...
    @property
    def rotations(self) -> RotationTracks: ...
    def __len__(self) -> int: ...

class Gpu:
    """A Vulkan device ready to transform numpy arrays. Thread-safe; every call releases the GIL.

    Every call takes ``out=`` (a float32 array of the result's shape, or a ``GpuArray``; it is
    written and returned) and ``strict=`` (``True``: an input that would be converted raises
    ``TypeError``; default: the ``Gpu``'s ``strict``). Inputs that are ``GpuArray`` s give a
    ``GpuArray`` result.
    """

    def __init__(
        self,
        device: Optional[Union[int, str]] = None,
        validation: Optional[bool] = None,
        memory_budget: Optional[Union[int, str]] = None,
        timeout: Optional[float] = None,
        zero_copy: Optional[bool] = None,
        strict: bool = False,
    ) -> None:
        """``None`` arguments come from ``VKXFORM_*`` or the defaults. device: index, name
        substring, ``"uuid:..."`` or ``"pci:DOMAIN:BUS:DEVICE.FUNCTION"``; memory_budget: bytes
        or ``"256M"``; timeout: seconds."""
    @property
    def device(self) -> Dict[str, Any]: ...
    @property
    def zero_copy(self) -> bool: ...
    @property
    def validation(self) -> bool: ...
    def stats(self) -> Dict[str, int]:
        """Device memory (current, peak, imported, blocks) and the arrays borrowed or converted."""
    def validation_errors(self) -> List[str]: ...
    def array(self, a: Any, kind: Optional[Kind] = None) -> GpuArray: ...
    def zeros(self, count: Union[int, Sequence[int]], kind: Kind = "vec3") -> GpuArray: ...
    def upload_tracks(self, tracks: Union[RotationTracks, TransformTracks]) -> GpuTracks: ...
    def transform_points(self, m: MatrixLike, points: ArrayLike, *, out: Any = None, strict: Optional[bool] = None) -> Result:
        """``p' = M p`` (w = 1): ``points @ M[:3, :3].T + M[:3, 3]``."""
    def transform_vectors(self, m: MatrixLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None) -> Result:
        """``v' = M v`` (w = 0, no translation)."""
    def transform_normals(self, m: MatrixLike, n: ArrayLike, *, out: Any = None, strict: Optional[bool] = None) -> Result:
        """Normals by the inverse transpose of M's upper 3x3 (not renormalised)."""
    def transform_points_each(self, ms: ArrayLike, points: ArrayLike, *, out: Any = None, strict: Optional[bool] = None) -> Result:
        """``p'_i = M_i p_i``, ``ms`` (..., 4, 4)."""
    def rotate_vectors(self, q: QuatLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None) -> Result:
        """``v' = q v q^-1`` = ``Rotation.apply``, one quaternion (x, y, z, w) or Rotation."""
    def rotate_vectors_each(self, qs: QuatLike, v: ArrayLike, *, out: Any = None, strict: Optional[bool] = None) -> Result: ...
    def transform_points_rigid_each(
        self, rot: QuatLike, trans: ArrayLike, p: ArrayLike, *, out: Any = None, strict: Optional[bool] = None
    ) -> Result:
        """``p'_i = q_i p_i q_i^-1 + t_i``."""
    def quat_mul_each(self, a: QuatLike, b: QuatLike, *, out: Any = None, strict: Optional[bool] = None) -> Result:
        """``a_i b_i`` (b first) = scipy's ``Ra * Rb``."""
    def quat_normalize_each(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None) -> Result: ...
    def quat_inverse_each(self, q: QuatLike, *, out: Any = None, strict: Optional[bool] = None) -> Result: ...
    def quats_from_axis_angle(
        self, axes: ArrayLike, angles: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None
    ) -> Result: ...
    def quats_to_matrix(self, q: QuatLike, dim: Literal[3, 4] = 3, *, out: Any = None, strict: Optional[bool] = None) -> Result:
        """(..., 3, 3) = ``Rotation.as_matrix()``, or (..., 4, 4) with ``dim=4``."""
    def slerp_each(
        self, a: QuatLike, b: QuatLike, t: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None
    ) -> Result: ...
    def nlerp_each(
        self, a: QuatLike, b: QuatLike, t: Union[ArrayLike, float], *, out: Any = None, strict: Optional[bool] = None
    ) -> Result: ...
    def sample_tracks(
        self,
        tracks: Union[RotationTracks, TransformTracks, GpuTracks],
        times: ArrayLike,
        *,
        interpolation: Interpolation = "slerp",
        extrapolation: Extrapolation = "clamp",
        out: Any = None,
        strict: Optional[bool] = None,
    ) -> Result:
        """``times.shape + (len(tracks), 4)``: result ``[j, i]`` is track i at ``times[j]``."""
    def sample_poses(
        self,
        tracks: Union[TransformTracks, GpuTracks],
        times: ArrayLike,
        *,
        interpolation: Interpolation = "slerp",
        extrapolation: Extrapolation = "clamp",
        out: Any = None,
        strict: Optional[bool] = None,
    ) -> Result:
        """``times.shape + (len(tracks), 4, 4)`` matrices T R S used as ``M @ p``."""
    def sample_tracks_at(
        self,
        tracks: Union[RotationTracks, TransformTracks],
        track: ArrayLike,
        time: Union[ArrayLike, float],
        *,
        interpolation: Interpolation = "slerp",
        extrapolation: Extrapolation = "clamp",
        out: Any = None,
        strict: Optional[bool] = None,
    ) -> Result: ...
