from ._errors import (
    DeviceLostError as DeviceLostError,
    InvalidInputError as InvalidInputError,
    NoDeviceError as NoDeviceError,
    OutOfMemoryError as OutOfMemoryError,
    TimeoutError as TimeoutError,
    UnsupportedError as UnsupportedError,
    VkxformError as VkxformError,
)
from ._vkxform import (
    INSTALL_HINT as INSTALL_HINT,
    Gpu as Gpu,
    GpuArray as GpuArray,
    GpuTracks as GpuTracks,
    RotationTracks as RotationTracks,
    TransformTracks as TransformTracks,
    Vec3Tracks as Vec3Tracks,
    __version__ as __version__,
    devices as devices,
)

__all__: list[str]
