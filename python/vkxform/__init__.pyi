from . import gltf as gltf, io as io
from ._errors import (
    DeviceLostError as DeviceLostError,
    FileFormatError as FileFormatError,
    InvalidInputError as InvalidInputError,
    NoDeviceError as NoDeviceError,
    OutOfMemoryError as OutOfMemoryError,
    TimeoutError as TimeoutError,
    UnsupportedError as UnsupportedError,
    VkxformError as VkxformError,
)
from ._gpu import Gpu as Gpu
from ._methods import ALIASES as ALIASES, Operation as Operation
from ._vkxform import (
    INSTALL_HINT as INSTALL_HINT,
    Clip as Clip,
    GpuArray as GpuArray,
    GpuClip as GpuClip,
    GpuSkin as GpuSkin,
    GpuTracks as GpuTracks,
    RotationTracks as RotationTracks,
    Skeleton as Skeleton,
    Skin as Skin,
    SkinnedMesh as SkinnedMesh,
    TransformTracks as TransformTracks,
    Vec3Tracks as Vec3Tracks,
    __version__ as __version__,
    devices as devices,
)

OPERATIONS: tuple[Operation, ...]
__all__: list[str]
