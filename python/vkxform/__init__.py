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

Zero-copy rule
    C-contiguous, aligned, native float32 input is read in place (borrowed, never copied;
    large arrays are even read by the device directly where it supports
    ``VK_EXT_external_memory_host``). float64, integer, Fortran-ordered or strided input, lists
    and ``Rotation`` objects are converted once to float32; ``strict=True`` (per call, or
    ``Gpu(strict=True)``) makes that a ``TypeError`` instead. Matrix stacks are read in place
    when stored column-major per matrix (as vkxform returns them); C-ordered stacks are
    converted once. Results are new float32 arrays that own the device's output without a
    copy, or are written into ``out=`` (a float32 array of the result's shape, or a
    ``GpuArray``), which is returned.

Errors
    :class:`InvalidInputError` (a ``ValueError`` with ``.argument``, ``.index``, ``.reason``),
    :class:`NoDeviceError` (with the install hint), :class:`TimeoutError` (a ``TimeoutError``),
    :class:`OutOfMemoryError` (a ``MemoryError``), all :class:`VkxformError`.

Threads
    Every device call releases the GIL; one ``Gpu`` may be shared by many threads.
"""

from ._errors import (
    DeviceLostError,
    InvalidInputError,
    NoDeviceError,
    OutOfMemoryError,
    TimeoutError,
    UnsupportedError,
    VkxformError,
)
from ._vkxform import (
    INSTALL_HINT,
    Gpu,
    GpuArray,
    GpuTracks,
    RotationTracks,
    TransformTracks,
    Vec3Tracks,
    __version__,
    devices,
)

__all__ = [
    "Gpu",
    "GpuArray",
    "GpuTracks",
    "RotationTracks",
    "Vec3Tracks",
    "TransformTracks",
    "devices",
    "INSTALL_HINT",
    "VkxformError",
    "InvalidInputError",
    "NoDeviceError",
    "TimeoutError",
    "OutOfMemoryError",
    "UnsupportedError",
    "DeviceLostError",
    "__version__",
]
