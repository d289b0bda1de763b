"""Past one machine: vkxform inside Ray Data (and Dask).

:class:`Transform` is a callable class for ``Dataset.map_batches``. Each Ray worker that runs
it opens one :class:`vkxform.Gpu` and keeps it for every batch. It takes numpy batches (Ray hands
them over read-only and C-contiguous, so float32 columns are read in place, without a copy) and
transforms one column of points (or quaternions...) or the x/y/z columns with any operation::

    import ray, numpy as np
    from vkxform.ray import Transform

    M = np.eye(4); M[:3, 3] = (10, 0, 0)
    ds = ray.data.read_parquet("shards/")                      # columns x, y, z (float32)
    ds = ds.map_batches(
        Transform, fn_constructor_kwargs=dict(op="transform_points", m=M, xyz=("x", "y", "z")),
        batch_format="numpy", concurrency=2,
        num_cpus=0.5,      # a fraction: on a 2-CPU cluster, 1 CPU per worker leaves none for
                           # the read and write tasks, and the pipeline hangs
        # num_gpus=1,      # on GPU nodes: each worker gets a GPU, and Transform opens the
                           # Vulkan device with that GPU's UUID (see ray_gpu_device)
    )
    ds.write_parquet("moved/")

The same object works on plain arrays, which is the Dask recipe::

    import dask.array as da
    t = Transform(op="transform_points", m=M)
    moved = da.from_array(points, chunks=(1_000_000, 3)).map_blocks(t, dtype=np.float32)

Neither Ray nor Dask is imported by this module until a function needs it.
"""

from __future__ import annotations

import shutil
import subprocess
import threading
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

import vkxform

__all__ = ["Transform", "ray_gpu_device", "device_for_gpu_id", "STREAMS"]

#: Every operation ``Transform`` can run: its streamed arguments, the one that ``column`` (or
#: ``xyz``) feeds first. Other streamed arguments come from ``columns={name: column}``; the
#: operation's other arguments (``m``, ``q``, ``t`` as a number, ``dim``) are keywords.
STREAMS: Dict[str, Tuple[str, ...]] = {
    "transform_points": ("points",),
    "transform_vectors": ("v",),
    "transform_normals": ("n",),
    "transform_points_each": ("points", "ms"),
    "rotate_vectors": ("v",),
    "rotate_vectors_each": ("v", "qs"),
    "transform_points_rigid_each": ("p", "rot", "trans"),
    "quat_mul_each": ("b", "a"),
    "quat_normalize_each": ("q",),
    "quat_inverse_each": ("q",),
    "quats_from_axis_angle": ("axes", "angles"),
    "quats_to_matrix": ("q",),
    "slerp_each": ("a", "b", "t"),
    "nlerp_each": ("a", "b", "t"),
}

_GPUS: Dict[Optional[str], vkxform.Gpu] = {}
_GPUS_LOCK = threading.Lock()


def _gpu(device: Optional[str]) -> vkxform.Gpu:
    """One Gpu per process and device, opened on first use and kept."""
    with _GPUS_LOCK:
        g = _GPUS.get(device)
        if g is None:
            g = vkxform.Gpu(device=device)
            _GPUS[device] = g
        return g


def device_for_gpu_id(gpu_id: Any, nvidia_smi: Optional[str] = None) -> Optional[str]:
    """The vkxform device selector for a CUDA/Ray GPU id.

    A UUID id (``GPU-...``, as ``CUDA_VISIBLE_DEVICES`` may hold) maps to ``uuid:`` directly.
    An index is looked up in ``nvidia-smi --query-gpu=index,uuid,pci.bus_id`` (NVML's order,
    the one Ray counts GPUs in) and mapped to that GPU's UUID, which is the Vulkan
    ``deviceUUID`` of the same GPU. ``nvidia_smi`` may hold that command's CSV output (tests);
    ``None`` runs it. Returns ``None`` when the GPU cannot be identified (no ``nvidia-smi``):
    vkxform then picks its preferred device.
    """
    s = str(gpu_id).strip()
    if s.upper().startswith("GPU-"):
        return "uuid:" + s
    if nvidia_smi is None:
        exe = shutil.which("nvidia-smi")
        if exe is None:
            return None
        try:
            nvidia_smi = subprocess.run(
                [exe, "--query-gpu=index,uuid,pci.bus_id", "--format=csv,noheader"],
                capture_output=True,
                text=True,
                timeout=30,
                check=True,
            ).stdout
        except (OSError, subprocess.SubprocessError):
            return None
    for line in nvidia_smi.splitlines():
        parts = [p.strip() for p in line.split(",")]
        if len(parts) >= 2 and parts[0] == s:
            return "uuid:" + parts[1]
    return None


def ray_gpu_device() -> Optional[str]:
    """The device selector for the GPU Ray assigned to this worker (``num_gpus=1``), or
    ``None`` outside Ray or without a GPU."""
    try:
        import ray
    except ImportError:
        return None
    if not ray.is_initialized():
        return None
    try:
        ids = ray.get_gpu_ids()
    except Exception:  # noqa: BLE001 (not in a worker)
        return None
    if not ids:
        return None
    return device_for_gpu_id(ids[0])


class Transform:
    """Runs one vkxform operation on numpy batches (``Dataset.map_batches``) or blocks (Dask).

    op: a ``Gpu`` method named in :data:`STREAMS`, e.g. ``"transform_points"``.
    column: the batch column that feeds the operation's first streamed argument (points,
    vectors, quaternions), an ``(N, 3)`` / ``(N, 4)`` tensor column. Default ``"points"``.
    xyz: instead of ``column``, three scalar columns (e.g. ``("x", "y", "z")``) stacked into
    points; the results are written back to them (or to ``out_xyz``).
    columns: the operation's other streamed arguments, ``{argument: column}``.
    out_column: where the result goes (default: over ``column``).
    device: a ``Gpu(device=...)`` selector; ``"auto"`` (default) uses the GPU Ray assigned to
    the worker where there is one (:func:`ray_gpu_device`), else vkxform's preferred device.
    params: the operation's other arguments (``m=``, ``q=``, ``t=``, ``dim=``, ``strict=``).

    Each process opens one ``Gpu`` per device and keeps it; the object pickles without it.
    """

    def __init__(
        self,
        op: str = "transform_points",
        *,
        column: Optional[str] = None,
        xyz: Optional[Sequence[str]] = None,
        columns: Optional[Mapping[str, str]] = None,
        out_column: Optional[str] = None,
        out_xyz: Optional[Sequence[str]] = None,
        device: Optional[str] = "auto",
        **params: Any,
    ) -> None:
        if op not in STREAMS:
            raise vkxform.InvalidInputError(
                f"invalid input: `op`: {op!r} is not one of {', '.join(STREAMS)}",
                "op",
                None,
                f"{op!r} is not an operation Transform runs",
            )
        if xyz is not None and column is not None:
            raise vkxform.InvalidInputError(
                "invalid input: `xyz`: give xyz or column, not both", "xyz", None, "give xyz or column, not both"
            )
        if xyz is not None and len(xyz) != 3:
            raise vkxform.InvalidInputError(
                "invalid input: `xyz`: expected three column names", "xyz", None, "expected three column names"
            )
        self.op = op
        self.column = column if column is not None or xyz is not None else "points"
        self.xyz = tuple(xyz) if xyz is not None else None
        self.out_xyz = tuple(out_xyz) if out_xyz is not None else self.xyz
        self.columns = dict(columns or {})
        self.out_column = out_column
        self.device = ray_gpu_device() if device == "auto" else device
        self.params = params
        unknown = set(self.columns) - set(STREAMS[op][1:])
        if unknown:
            raise vkxform.InvalidInputError(
                f"invalid input: `columns`: {sorted(unknown)} are not streamed arguments of {op}",
                "columns",
                None,
                f"{op} streams {STREAMS[op]}",
            )
        self.gpu = _gpu(self.device)

    def __getstate__(self) -> Dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("gpu", None)
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.gpu = _gpu(self.device)

    def _run(self, first: np.ndarray, others: Mapping[str, Any]) -> np.ndarray:
        names = STREAMS[self.op]
        kwargs = dict(self.params)
        kwargs[names[0]] = first
        kwargs.update(others)
        return getattr(self.gpu, self.op)(**kwargs)

    def __call__(self, batch: Any) -> Any:
        """A dict of numpy columns (Ray's ``batch_format="numpy"``): returns the batch with the
        result column; a plain array (a Dask block): returns the result."""
        if not isinstance(batch, Mapping):
            return self._run(batch, {})
        batch = dict(batch)
        if self.xyz is not None:
            cols = [np.asarray(batch[c]) for c in self.xyz]
            dtype = np.float32 if all(c.dtype == np.float32 for c in cols) else np.float64
            first = np.stack(cols, axis=1).astype(dtype, copy=False)
        else:
            first = batch[self.column]
        others = {arg: batch[col] for arg, col in self.columns.items()}
        result = self._run(first, others)
        if self.xyz is not None and self.out_column is None:
            for k, c in enumerate(self.out_xyz):
                batch[c] = np.ascontiguousarray(result[:, k])
        else:
            batch[self.out_column or self.column] = result
        return batch
