"""Type stubs of the native module (see ``vkxform`` for the conventions; the ``Gpu`` operation
methods are in ``_gpu.pyi``, written from the operation table)."""

from pathlib import Path
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

QuatLike = Any  # (..., 4) array-like (x, y, z, w) or a scipy Rotation
Kind = Literal["vec3", "quat", "f32", "u32", "mat4", "mat3", "vec4", "vec3a"]
PathLike = Union[str, Path]

INSTALL_HINT: str
__version__: str

def devices(device: Optional[Union[int, str]] = None) -> List[Dict[str, Any]]:
    """Every Vulkan device as ``vkxform info`` lists it (name, type, driver, limits, ``uuid``,
    ``pci``), each with ``chosen`` and ``reason`` for the selector given (or ``VKXFORM_DEVICE``)."""

def table() -> List[Dict[str, Any]]:
    """The operation table: one dict per library operation."""

def registry() -> List[str]:
    """The names of the library's operations (``vkxform::OPERATIONS``)."""

def load_gltf(path: PathLike, ignore_unsupported: bool = False) -> Dict[str, Any]:
    """A glTF character's parts (see ``vkxform.gltf.load``)."""

def inspect(path: PathLike) -> Dict[str, Any]:
    """A point file's header (see ``vkxform.io.inspect``)."""

def transcode_file(src: PathLike, dst: PathLike, force: bool = False) -> Dict[str, Any]:
    """``src`` into ``dst`` with the coordinates as they are (LAZ to LAS and back)."""

def transform_file(
    gpu: "_Gpu",
    src: PathLike,
    dst: PathLike,
    matrix: Any = None,
    origin: Any = None,
    from_coords: Optional[str] = None,
    to_coords: Optional[str] = None,
    force: bool = False,
    chunk_points: int = 1_000_000,
) -> Dict[str, Any]:
    """What ``vkxform apply`` does (see ``vkxform.io.transform_file``)."""

class GpuArray:
    """An array kept on the device (``Gpu.array``, ``Gpu.zeros``, or the result of a call
    whose inputs were device arrays). Usable wherever an array is, and as ``out=``. Does not
    pickle: pickle ``numpy()``."""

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

class GpuSkin:
    """A skeleton, skin and mesh uploaded once by ``Gpu.upload_skin``."""

    @property
    def joints(self) -> int: ...
    @property
    def vertices(self) -> int: ...
    @property
    def nodes(self) -> int: ...
    @property
    def has_normals(self) -> bool: ...

class GpuClip:
    """A clip uploaded once by ``Gpu.upload_clip``."""

    @property
    def joints(self) -> int: ...
    @property
    def start(self) -> float: ...
    @property
    def end(self) -> float: ...
    @property
    def name(self) -> Optional[str]: ...

class RotationTracks:
    """Rotation keyframe tracks, validated once (times finite and strictly increasing, keys
    finite and non-zero), keys normalised and hemisphere-fixed. Pickles."""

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
    """Translation or scale keyframe tracks (finite values). Pickles."""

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

class Skeleton:
    """A joint hierarchy: ``parents[j]`` (-1 or None for roots), optional names. Pickles."""

    def __init__(self, parents: Sequence[Optional[int]], names: Optional[Sequence[Optional[str]]] = None) -> None: ...
    @property
    def parents(self) -> npt.NDArray[np.int64]: ...
    @property
    def names(self) -> Optional[List[Optional[str]]]: ...
    @property
    def order(self) -> npt.NDArray[np.uint32]: ...
    @property
    def depth(self) -> int: ...
    @property
    def levels(self) -> List[npt.NDArray[np.uint32]]: ...
    def index(self, name: str) -> int: ...
    def __len__(self) -> int: ...

class Skin:
    """Skin joints (skeleton indices) and their inverse bind matrices (used as M @ p)."""

    def __init__(self, skeleton: Skeleton, joints: npt.ArrayLike, inverse_bind: npt.ArrayLike) -> None: ...
    @property
    def joints(self) -> npt.NDArray[np.uint32]: ...
    @property
    def inverse_bind(self) -> npt.NDArray[np.float32]: ...
    @property
    def skeleton(self) -> Skeleton: ...
    def __len__(self) -> int: ...

class SkinnedMesh:
    """A bind-pose mesh with four joint influences per vertex (uint8 or uint16 indices)."""

    def __init__(
        self,
        positions: npt.ArrayLike,
        joint_indices: npt.ArrayLike,
        weights: npt.ArrayLike,
        normals: Optional[npt.ArrayLike] = None,
        joints: Optional[Union[int, Skin]] = None,
    ) -> None: ...
    @property
    def positions(self) -> npt.NDArray[np.float32]: ...
    @property
    def normals(self) -> Optional[npt.NDArray[np.float32]]: ...
    @property
    def joint_indices(self) -> npt.NDArray[Any]: ...
    @property
    def weights(self) -> npt.NDArray[np.float32]: ...
    @property
    def joints(self) -> int: ...
    def __len__(self) -> int: ...

class Clip:
    """An animation clip: translation, rotation and scale channels over a rest pose."""

    def __init__(self, rest: Any, channels: Sequence[Any], name: Optional[str] = None) -> None: ...
    @property
    def name(self) -> Optional[str]: ...
    @property
    def joints(self) -> int: ...
    @property
    def start(self) -> float: ...
    @property
    def end(self) -> float: ...
    @property
    def duration(self) -> float: ...
    @property
    def tracks(self) -> TransformTracks: ...
    @property
    def interpolations(self) -> List[str]: ...
    @property
    def rest(self) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    @property
    def channels(self) -> List[Dict[str, Any]]: ...

class _Gpu:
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
        or ``"256M"``; timeout: seconds (``inf``: no limit)."""
    @property
    def device(self) -> Dict[str, Any]: ...
    @property
    def zero_copy(self) -> bool: ...
    @property
    def validation(self) -> bool: ...
    @property
    def strict(self) -> bool: ...
    def stats(self) -> Dict[str, int]:
        """Device memory (current, peak, imported, blocks) and the arrays borrowed or converted."""
    def validation_errors(self) -> List[str]: ...
    def array(self, a: Any, kind: Optional[Kind] = None) -> GpuArray: ...
    def zeros(self, count: Union[int, Sequence[int]], kind: Kind = "vec3") -> GpuArray: ...
    def upload_tracks(self, tracks: Union[RotationTracks, TransformTracks]) -> GpuTracks: ...
    def upload_skin(self, skeleton: Skeleton, skin: Skin, mesh: SkinnedMesh) -> GpuSkin: ...
    def upload_clip(self, clip: Clip) -> GpuClip: ...
    def _call(
        self,
        index: int,
        args: Tuple[Any, ...],
        out: Any = None,
        strict: Optional[bool] = None,
        dtype: Any = None,
        extra: Optional[Dict[str, Any]] = None,
    ) -> Any: ...
