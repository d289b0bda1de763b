"""vkxform: bulk transforms of 3D points, vectors and quaternions on any Vulkan device.

numpy in, numpy out::

    import numpy as np, vkxform
    gpu = vkxform.Gpu()
    M = np.eye(4); M[:3, 3] = (1, 2, 3)            # used as M @ p, translation in M[:3, 3]
    p = np.random.rand(1_000_000, 3).astype(np.float32)
    moved = gpu.transform_points(M, p)             # == p @ M[:3, :3].T + M[:3, 3]

Conventions
    * A 4x4 matrix is the numpy array you would use as ``M @ p`` (translation in ``M[:3, 3]``,
      as Open3D and trimesh use it). Matrix results (``quats_to_matrix``, ``sample_poses``)
      come back in that sense too, stored column-major per matrix (their own memory order
      on the device); ``numpy.ascontiguousarray`` gives C order.
    * Quaternions are scalar-last ``(x, y, z, w)``, as ``scipy.spatial.transform.Rotation``'s
      ``as_quat()``; a ``Rotation`` object is accepted wherever quaternions are (and as a
      matrix ``m``).
    * Arrays may have any leading shape: ``(..., 3)`` points, ``(..., 4)`` quaternions,
      ``(..., 4, 4)`` matrices; results keep it.

dtype
    The result's dtype is the input's, as in numpy: float64 points, vectors and matrices (and
    lists, and 32- or 64-bit integers: numpy's ``result_type`` with float32) give float64.
    Operations with an f64 path (``transform_points``, ``transform_points_each``,
    ``rotate_vectors``, ``rotate_vectors_each``, ``transform_points_rigid_each``) compute it
    there: relative to a local origin per block, so UTM coordinates keep their tenths of a
    millimetre. The others compute float64 input in float32 and return float64, with the
    float32 accuracy their docstrings state. ``dtype=numpy.float32`` forces the fast float32
    path, ``dtype=numpy.float64`` the float64 one; a numpy ``out=`` decides by its dtype.
    ``Rotation`` objects and plain numbers do not decide. Device arrays are float32.

Zero-copy rule
    C-contiguous, aligned, native input of the call's dtype (float32, or float64 on the f64
    path) is read in place (borrowed, never copied; large float32 arrays are even read by the
    device directly where it supports ``VK_EXT_external_memory_host``). Other dtypes, integer,
    Fortran-ordered, strided or misaligned input, lists and ``Rotation`` objects are converted
    once; ``strict=True`` (per call, or ``Gpu(strict=True)``) makes that a ``TypeError``
    instead. Matrix stacks are read in place when stored column-major per matrix (as vkxform
    returns them); C-ordered stacks are converted once. Results are new arrays that own the
    library's output without a copy, or are written into ``out=`` (an array of the result's
    shape, or a ``GpuArray``), which is returned.

Errors
    :class:`InvalidInputError` (a ``ValueError`` with ``.argument``, ``.index``, ``.reason``),
    :class:`NoDeviceError` (with the install hint), :class:`TimeoutError` (a ``TimeoutError``),
    :class:`OutOfMemoryError` (a ``MemoryError``), :class:`FileFormatError` (a
    ``ValueError`` naming the file), all :class:`VkxformError`. No Rust panic reaches Python:
    an internal error is a ``VkxformError`` too.

Characters, files
    :class:`Skeleton`, :class:`Skin`, :class:`SkinnedMesh`, :class:`Clip` (and the tracks)
    are host types that pickle; ``vkxform.gltf.load`` reads them from glTF, ``vkxform.io``
    reads and writes point files.

Threads and processes
    Every device call releases the GIL; one ``Gpu`` may be shared by many threads. A ``Gpu``
    (and its device arrays) belongs to the process that made it: after ``os.fork()`` use
    raises at once; create a new ``Gpu`` in the child.
"""

from ._errors import (
    DeviceLostError,
    FileFormatError,
    InvalidInputError,
    NoDeviceError,
    OutOfMemoryError,
    TimeoutError,
    UnsupportedError,
    VkxformError,
)
from ._vkxform import (
    INSTALL_HINT,
    Clip,
    GpuArray,
    GpuClip,
    GpuSkin,
    GpuTracks,
    RotationTracks,
    Skeleton,
    Skin,
    SkinnedMesh,
    TransformTracks,
    Vec3Tracks,
    __version__,
    devices,
)
from . import gltf, io
from ._gpu import Gpu
from ._methods import ALIASES, Operation, operations

#: Every library operation, in the library's order: each is a ``Gpu`` method of its name.
OPERATIONS = operations()

__all__ = [
    "Gpu",
    "GpuArray",
    "GpuTracks",
    "GpuSkin",
    "GpuClip",
    "RotationTracks",
    "Vec3Tracks",
    "TransformTracks",
    "Skeleton",
    "Skin",
    "SkinnedMesh",
    "Clip",
    "OPERATIONS",
    "Operation",
    "ALIASES",
    "devices",
    "INSTALL_HINT",
    "VkxformError",
    "InvalidInputError",
    "NoDeviceError",
    "TimeoutError",
    "OutOfMemoryError",
    "UnsupportedError",
    "DeviceLostError",
    "FileFormatError",
    "gltf",
    "io",
    "__version__",
]
