"""The exceptions of vkxform. Every one is a :class:`VkxformError` and also the built-in
exception a Python user would catch for it (``ValueError``, ``TimeoutError``, ``MemoryError``...).

They survive pickling (Ray and multiprocessing send them between processes) with their fields.
"""

import builtins
from typing import Optional

__all__ = [
    "VkxformError",
    "InvalidInputError",
    "NoDeviceError",
    "TimeoutError",
    "OutOfMemoryError",
    "UnsupportedError",
    "DeviceLostError",
    "FileFormatError",
]


class VkxformError(Exception):
    """Base class of every vkxform error."""

    def __init__(self, message: str, *fields: object) -> None:
        super().__init__(message)
        self.message = message
        self._fields = fields

    def __str__(self) -> str:
        return self.message

    def __reduce__(self):  # keeps the fields across pickling
        return (type(self), (self.message, *self._fields))


class InvalidInputError(VkxformError, ValueError):
    """An argument was rejected before any result was written.

    ``argument`` names it as the signature does (``"points"``, ``"m"``, ``"out"``,
    ``"tracks[3].times"``); ``index`` is the offending element (a flat index over the leading
    dimensions, in C order) where one element is at fault, else ``None``; ``reason`` says what
    is wrong. Wrong shapes and dtypes are this error too, naming the shape received.
    """

    def __init__(self, message: str, argument: str = "", index: Optional[int] = None, reason: str = "") -> None:
        super().__init__(message, argument, index, reason)
        self.argument = argument
        self.index = index
        self.reason = reason


class NoDeviceError(VkxformError, RuntimeError):
    """No usable Vulkan device (no loader, no driver, or none matches the selector).

    ``hint`` says how to install one (``apt-get install libvulkan1 mesa-vulkan-drivers``).
    """

    def __init__(self, message: str, reason: str = "", hint: str = "") -> None:
        super().__init__(message, reason, hint)
        self.reason = reason
        self.hint = hint


class TimeoutError(VkxformError, builtins.TimeoutError):
    """A wait for the device ran past ``Gpu(timeout=...)`` (seconds in ``timeout``)."""

    def __init__(self, message: str, timeout: float = 0.0, during: str = "") -> None:
        super().__init__(message, timeout, during)
        self.timeout = timeout
        self.during = during


class OutOfMemoryError(VkxformError, MemoryError):
    """Device or host memory ran out (``kind`` is ``"device"`` or ``"host"``)."""

    def __init__(self, message: str, kind: str = "", during: str = "") -> None:
        super().__init__(message, kind, during)
        self.kind = kind
        self.during = during


class UnsupportedError(VkxformError, RuntimeError):
    """The device lacks something the call needs (``what`` names it)."""

    def __init__(self, message: str, what: str = "") -> None:
        super().__init__(message, what)
        self.what = what


class DeviceLostError(VkxformError, RuntimeError):
    """The device was lost (driver reset or crash); create a new ``Gpu``."""

    def __init__(self, message: str, during: str = "") -> None:
        super().__init__(message, during)
        self.during = during


class FileFormatError(VkxformError, ValueError):
    """A file is not what its format says (or what vkxform reads): ``path`` names it and the
    message the byte offset, line or object at fault and what was expected."""

    def __init__(self, message: str, path: object = "") -> None:
        super().__init__(message, path)
        self.path = str(path)
