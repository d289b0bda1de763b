"""``vkxform.Gpu``: the native device class with every operation as a method (written from the
operation table by :mod:`vkxform._methods`)."""

from __future__ import annotations

from typing import Any, Optional

from . import _methods
from ._vkxform import _Gpu

__all__ = ["Gpu"]


class Gpu(_Gpu):
    """A Vulkan device ready to transform numpy arrays. Thread-safe; every call releases the GIL.

    ``Gpu(device=None, validation=None, memory_budget=None, timeout=None, zero_copy=None,
    strict=False)``. Arguments left as ``None`` come from the environment
    (``VKXFORM_DEVICE``, ``VKXFORM_VALIDATION``, ``VKXFORM_MEMORY_BUDGET``,
    ``VKXFORM_TIMEOUT_MS``, ``VKXFORM_ZERO_COPY``) or the defaults: the preferred device
    (discrete > integrated > virtual > CPU), no validation, 256 MiB of streaming memory, a 60 s
    limit on every wait (``timeout=float("inf")`` waits without one), zero-copy on.

    device: an index, a name substring, ``"uuid:<32 hex digits>"`` or
    ``"pci:DOMAIN:BUS:DEVICE.FUNCTION"`` (see ``vkxform.devices()``). memory_budget: bytes, or a
    size such as ``"256M"``. timeout: seconds. strict: the default of every call's ``strict=``.

    Every operation of ``vkxform.OPERATIONS`` is a method of the same name, with the library's
    arguments in its order, and ``out=``, ``strict=`` and ``dtype=``. A ``Gpu`` belongs to the
    process that made it: after ``os.fork()`` create a new one in the child.
    """

    def quats_to_matrix(self, q: Any, dim: int = 3, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Any:
        """Rotation matrices of the normalised quaternions: ``(..., 3, 3)``
        (= ``Rotation.as_matrix()``), or with ``dim=4`` ``(..., 4, 4)`` homogeneous matrices,
        column-major per matrix (``quats_to_mat3`` and ``quats_to_mat4``)."""
        if dim == 3:
            return self.quats_to_mat3(q, out=out, strict=strict, dtype=dtype)
        if dim == 4:
            return self.quats_to_mat4(q, out=out, strict=strict, dtype=dtype)
        from ._errors import InvalidInputError

        raise InvalidInputError(f"invalid input: `dim`: expected 3 or 4, got {dim!r}", "dim", None, f"expected 3 or 4, got {dim!r}")


_methods.install(Gpu)
