"""Past one machine: vkxform inside Ray Data (and Dask).

:func:`transform` runs any operation over a Ray Dataset (or numpy arrays) on a pool of
actors, each holding one :class:`vkxform.Gpu` for all its batches, with the input split into
enough blocks for every actor (two per actor unless told otherwise: one block per actor
leaves actors idle whenever blocks differ in size, and one block in all keeps every actor but
one idle)::

    import ray, numpy as np, vkxform.ray
    ray.init()                                         # or ray.init(address="auto")
    M = np.eye(4); M[:3, 3] = (10, 0, 0)
    ds = ray.data.read_parquet("shards/")              # columns x, y, z (float32)
    moved = vkxform.ray.transform(ds, "transform_points", m=M, xyz=("x", "y", "z"), actors=4)
    moved.write_parquet("moved/")

Sizing actors:

- On GPU nodes give each actor one GPU: ``transform(..., actors=N, gpus_per_actor=1)`` with N
  the number of GPUs in the cluster. Ray then sets ``CUDA_VISIBLE_DEVICES`` for each actor and
  :class:`Transform` (``device="auto"``) opens the Vulkan device with that GPU's UUID
  (:func:`ray_gpu_device`, through ``nvidia-smi``), not the node's first GPU. A fraction
  (``gpus_per_actor=0.5``) puts two actors on one GPU, which helps only when the copies to
  and from the device, not the device itself, are what takes the time.
- Without GPUs (Mesa lavapipe, a CPU device) ask for a fraction of a CPU per actor
  (``cpus_per_actor``, default 0.5): lavapipe runs on all cores itself, and on a small
  cluster actors asking for whole CPUs take every CPU, the read and write tasks never get
  one, and the pipeline hangs without an error.
- Actors are spread over the nodes (Ray's ``SPREAD`` scheduling) unless ``spread=False``.

It uses Ray Data's current arguments (``compute=ray.data.ActorPoolStrategy(size=N)``; the
``concurrency`` argument is deprecated since Ray 2.51). :class:`Transform` is the callable
class behind it, for your own ``map_batches`` calls, and for Dask, block by block::

    import dask.array as da
    t = Transform(op="transform_points", m=M)
    moved = da.from_array(points, chunks=(1_000_000, 3)).map_blocks(t, dtype=points.dtype)

Neither Ray nor Dask is imported by this module until a function needs it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import threading
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

import vkxform

__all__ = ["Transform", "transform", "split", "ray_gpu_device", "device_for_gpu_id", "STREAMS"]


def _streams() -> Dict[str, Tuple[str, ...]]:
    """Every operation's streamed arguments, in its order."""
    out: Dict[str, Tuple[str, ...]] = {}
    for op in vkxform.OPERATIONS:
        out[op.name] = tuple(name for name, role, _ in op.args if role == "stream")
    for alias, name in vkxform.ALIASES.items():
        out[alias] = out[name]
    return out


#: Every operation ``Transform`` can run and its streamed arguments, in order.
STREAMS: Dict[str, Tuple[str, ...]] = _streams()

#: The argument a ``column`` feeds where it is not the operation's first stream: the data
#: (points, vectors), the per-item transforms coming from ``columns``.
PRIMARY: Dict[str, str] = {
    "transform_points_each": "points",
    "rotate_vectors_each": "v",
    "transform_points_rigid_each": "p",
    "quat_mul_each": "b",
    "transform_points_f64_each": "points",
    "rotate_vectors_f64_each": "v",
    "transform_points_rigid_f64_each": "p",
    "quat_mul": "b",
}

_GPUS: Dict[Optional[str], vkxform.Gpu] = {}
_GPUS_LOCK = threading.Lock()


def _gpu(device: Optional[str]) -> vkxform.Gpu:
    """One Gpu per process and device, opened on first use and kept (a new one after a fork)."""
    with _GPUS_LOCK:
        key = (os.getpid(), device)
        g = _GPUS.get(key)  # type: ignore[call-overload]
        if g is None:
            g = vkxform.Gpu(device=device)
            _GPUS[key] = g  # type: ignore[index]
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


def _invalid(argument: str, reason: str) -> vkxform.InvalidInputError:
    return vkxform.InvalidInputError(f"invalid input: `{argument}`: {reason}", argument, None, reason)


class Transform:
    """Runs one vkxform operation on numpy batches (``Dataset.map_batches``) or blocks (Dask).

    op: any ``Gpu`` method of ``vkxform.OPERATIONS`` (or its new name), e.g.
    ``"transform_points"`` or ``"skin_points"``.
    column: the batch column that feeds ``arg`` (default ``"points"``): an ``(N, 3)``,
    ``(N, 4)``, ``(N, J, 4, 4)``... tensor column.
    arg: the streamed argument the column feeds (default: the data one, e.g. ``points``, or
    ``v`` of ``rotate_vectors_each``, see :data:`PRIMARY`; ``"joint_matrices"`` for
    ``skin_points`` over a column of poses).
    xyz: instead of ``column``, three scalar columns (e.g. ``("x", "y", "z")``) stacked into
    points; the results are written back to them (or to ``out_xyz``).
    columns: the operation's other streamed arguments from columns, ``{argument: column}``.
    out_column: where the result goes (default: over ``column``).
    worker_column: a column to write ``"<node id>:<pid>"`` of the process that did each row
    into (to see how the work was spread).
    device: a ``Gpu(device=...)`` selector; ``"auto"`` (default) uses the GPU Ray assigned to
    the worker where there is one (:func:`ray_gpu_device`), else vkxform's preferred device.
    params: the operation's other arguments (``m=``, ``q=``, ``t=``, constant streams such as
    ``bind_positions=``, ``method=``, ``dtype=``, ``strict=``).

    Each process opens one ``Gpu`` per device and keeps it; the object pickles without it.
    """

    def __init__(
        self,
        op: str = "transform_points",
        *,
        column: Optional[str] = None,
        arg: Optional[str] = None,
        xyz: Optional[Sequence[str]] = None,
        columns: Optional[Mapping[str, str]] = None,
        out_column: Optional[str] = None,
        out_xyz: Optional[Sequence[str]] = None,
        worker_column: Optional[str] = None,
        device: Optional[str] = "auto",
        _open: bool = True,
        **params: Any,
    ) -> None:
        if op not in STREAMS:
            raise vkxform.InvalidInputError(
                f"invalid input: `op`: {op!r} is not a vkxform operation", "op", None, f"{op!r} is not an operation Transform runs"
            )
        streams = STREAMS[op]
        if xyz is not None and column is not None:
            raise _invalid("xyz", "give xyz or column, not both")
        if xyz is not None and len(xyz) != 3:
            raise _invalid("xyz", "expected three column names")
        self.arg = arg if arg is not None else PRIMARY.get(op, streams[0] if streams else None)
        if self.arg not in streams:
            raise _invalid("arg", f"{op} streams {streams}, not {arg!r}")
        self.op = op
        self.column = column if column is not None or xyz is not None else "points"
        self.xyz = tuple(xyz) if xyz is not None else None
        self.out_xyz = tuple(out_xyz) if out_xyz is not None else self.xyz
        self.columns = dict(columns or {})
        self.out_column = out_column
        self.worker_column = worker_column
        self.device = ray_gpu_device() if device == "auto" else device
        self.params = params
        unknown = set(self.columns) - (set(streams) - {self.arg})
        if unknown:
            raise _invalid("columns", f"{sorted(unknown)} are not other streamed arguments of {op} ({streams})")
        if _open:
            self.gpu  # noqa: B018 (the device opens with the worker, before any batch)

    @property
    def gpu(self) -> vkxform.Gpu:
        """This process's ``Gpu`` for the device (opened on first use, then kept)."""
        return _gpu(self.device)

    def _run(self, first: np.ndarray, others: Mapping[str, Any]) -> Any:
        kwargs = dict(self.params)
        kwargs[self.arg] = first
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
        others = {a: batch[c] for a, c in self.columns.items()}
        result = self._run(first, others)
        if self.xyz is not None and self.out_column is None:
            for k, c in enumerate(self.out_xyz):
                batch[c] = np.ascontiguousarray(result[:, k])
        else:
            batch[self.out_column or self.column] = result
        if self.worker_column is not None:
            n = len(result)
            batch[self.worker_column] = np.array([_worker()] * n, dtype=object)
        return batch


def _worker() -> str:
    """``"<node id>:<pid>"`` of this process."""
    node = "local"
    try:
        import ray

        if ray.is_initialized():
            node = ray.get_runtime_context().get_node_id()
    except Exception:  # noqa: BLE001 (outside Ray)
        pass
    return f"{node}:{os.getpid()}"


def split(data: Any, blocks: int) -> Any:
    """``data`` as a Ray Dataset of at least ``blocks`` blocks: numpy arrays (or a list of
    them, or a dict of equally long columns) are cut into that many; a Dataset is
    repartitioned into that many (without a shuffle) unless it has more already."""
    import ray.data

    if blocks < 1:
        raise _invalid("blocks", "must be at least 1")
    if isinstance(data, np.ndarray):
        return ray.data.from_numpy([c for c in np.array_split(data, blocks) if len(c)])
    if isinstance(data, (list, tuple)) and data and all(isinstance(a, np.ndarray) for a in data):
        return split(np.concatenate(data), blocks)
    if isinstance(data, Mapping):
        n = len(next(iter(data.values())))
        edges = np.linspace(0, n, blocks + 1).astype(int)
        parts = [{k: np.asarray(v)[a:b] for k, v in data.items()} for a, b in zip(edges[:-1], edges[1:]) if b > a]
        return ray.data.from_arrow([_arrow(p) for p in parts])
    ds = data
    try:
        have = ds.num_blocks()
    except Exception:  # noqa: BLE001 (lazy datasets do not know before they run)
        have = 0
    return ds if have >= blocks else ds.repartition(blocks)


def _arrow(columns: Dict[str, np.ndarray]) -> Any:
    """A pyarrow table of numpy columns (tensor columns as Ray's tensor extension)."""
    import pyarrow as pa
    from ray.data.extensions import ArrowTensorArray

    return pa.table({k: (ArrowTensorArray.from_numpy(v) if v.ndim > 1 else pa.array(v)) for k, v in columns.items()})


def transform(
    data: Any,
    op: str = "transform_points",
    *,
    actors: int = 2,
    blocks_per_actor: int = 2,
    gpus_per_actor: float = 0.0,
    cpus_per_actor: Optional[float] = None,
    spread: bool = True,
    batch_size: Union[int, None, str] = None,
    **kwargs: Any,
) -> Any:
    """Runs ``op`` over ``data`` (a Ray Dataset, or numpy arrays) on ``actors`` actors, each
    with its own ``Gpu``; returns the (lazy) Dataset of results.

    The input is split into ``actors * blocks_per_actor`` blocks first (a Dataset with more
    keeps them); blocks are handed out one at a time per actor, once every actor has started
    (the returned dataset's context waits up to 600 s for them, and with ``spread`` ignores
    where a block lies when choosing an actor).
    ``gpus_per_actor=1`` gives each actor one GPU (see the module doc);
    otherwise each asks for ``cpus_per_actor`` (default 0.5) CPUs. ``batch_size=None`` hands
    every block over as one batch. The other keywords go to :class:`Transform` (``column=``,
    ``xyz=``, ``arg=``, ``columns=``, the operation's arguments such as ``m=``).
    """
    import ray.data

    if actors < 1:
        raise _invalid("actors", "must be at least 1")
    if blocks_per_actor < 1:
        raise _invalid("blocks_per_actor", "must be at least 1")
    if isinstance(data, np.ndarray) and "column" not in kwargs and "xyz" not in kwargs:
        kwargs["column"] = "data"  # the column ray.data.from_numpy names
    Transform(op, _open=False, **kwargs)  # checks the arguments here, before any worker starts
    ds = split(data, actors * blocks_per_actor)
    remote: Dict[str, Any] = {}
    if gpus_per_actor:
        remote["num_gpus"] = gpus_per_actor
    else:
        remote["num_cpus"] = 0.5 if cpus_per_actor is None else cpus_per_actor
    if spread:
        remote["scheduling_strategy"] = "SPREAD"
    out = ds.map_batches(
        Transform,
        fn_constructor_kwargs={"op": op, **kwargs},
        batch_format="numpy",
        batch_size=batch_size,
        compute=ray.data.ActorPoolStrategy(size=actors, max_tasks_in_flight_per_actor=1),
        **remote,
    )
    # Blocks go out once every actor has started (its Gpu open), one at a time per actor and
    # wherever an actor is free: the first actor up, or the one beside the data, does not take
    # them all. (The dataset's own context: the caller's global one is left as it is.)
    ctx = out.context
    if ctx.wait_for_min_actors_s <= 0:
        ctx.wait_for_min_actors_s = 600
    if spread:
        ctx.execution_options.actor_locality_enabled = False
    return out
