"""Point files as numpy arrays: ``read``, ``write``, ``inspect`` and ``transform_file``.

Formats, by extension: PLY (ASCII, binary little- and big-endian), NPY ((N, 3) float
arrays, C or Fortran order), xyz32 (raw little-endian float32 triples), LAS 1.0-1.4 and LAZ.

``read(path)`` gives a :class:`PointCloud`: ``xyz`` (N, 3) in the precision stored (float64
for LAS and LAZ, ``X * scale + offset``, and for PLY ``double`` and NPY float64 files;
float32 otherwise), every other per-point field in ``fields`` as a numpy array (PLY vertex
properties; LAS intensity, return_number, number_of_returns, classification and its flags,
scan angle, user data, point source id, GPS time, RGB, NIR, wave packet fields, extra bytes
and the extra dimensions an Extra Bytes VLR names), other PLY elements (faces...) in
``elements``, and the header in ``header`` (LAS: version, point format, scale, offset,
bounds, VLRs with their bytes). ``write(path, cloud)`` writes it back: to the same format,
everything is kept (LAS: the header, VLRs and EVLRs as they were but for the point counts,
the bounding box and, where moved points need one, a new offset; points left as read keep
their stored integers), so a read and a write give the same points and fields. LAZ is
(de)compressed by vkxform's library (the same codec as ``vkxform apply``).

``transform_file(src, dst, matrix)`` does what ``vkxform apply`` does, through the library:
the file is streamed in chunks (memory stays bounded), float files are transformed in
float32 on the device, double files and LAS/LAZ through the f64 path, normals by the inverse
transpose (renormalised), PLY camera poses along, faces re-wound when the matrix mirrors,
LAS records re-quantised with everything else kept; ``dst`` is replaced only on success.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, Dict, Optional, Union

import numpy as np

from . import _las, _ply, _vkxform
from ._errors import FileFormatError, InvalidInputError

__all__ = ["PointCloud", "read", "write", "inspect", "transform_file"]

PathLike = Union[str, "os.PathLike[str]"]
_FORMATS = ("ply", "npy", "xyz32", "las", "laz")


def _format(path: PathLike) -> str:
    ext = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    if ext not in _FORMATS:
        raise FileFormatError(f"{os.fspath(path)}: unknown extension `.{ext}`: expected .ply, .npy, .xyz32, .las or .laz", path)
    return ext


class PointCloud:
    """Points and their fields as read from a file (or built to write one).

    ``xyz``: (N, 3) float32 or float64. ``fields``: name -> (N, ...) array. ``elements``: PLY
    elements other than the vertices, name -> {property: array}. ``format`` and ``header``:
    what the file was and what its header says (kept, so that writing it back keeps it).
    """

    def __init__(
        self,
        xyz: Any,
        fields: Optional[Dict[str, Any]] = None,
        *,
        elements: Optional[Dict[str, Dict[str, Any]]] = None,
        format: Optional[str] = None,
        header: Optional[Dict[str, Any]] = None,
    ) -> None:
        self.xyz = np.asarray(xyz)
        if self.xyz.ndim != 2 or self.xyz.shape[1] != 3:
            raise InvalidInputError(f"invalid input: `xyz`: expected shape (N, 3), got {self.xyz.shape}", "xyz", None, "expected (N, 3)")
        self.fields = {k: np.asarray(v) for k, v in (fields or {}).items()}
        for k, v in self.fields.items():
            if len(v) != len(self.xyz):
                raise InvalidInputError(f"invalid input: `fields[{k!r}]`: {len(v)} values for {len(self.xyz)} points", f"fields[{k!r}]", None, "length differs from xyz")
        self.elements = dict(elements or {})
        self.format = format
        self.header = dict(header or {})

    def __len__(self) -> int:
        return len(self.xyz)

    @property
    def normals(self) -> Optional[np.ndarray]:
        """(N, 3) normals from the ``nx``, ``ny``, ``nz`` fields, where there are some."""
        if all(k in self.fields for k in ("nx", "ny", "nz")):
            return np.stack([self.fields[k] for k in ("nx", "ny", "nz")], axis=1)
        return None

    def __repr__(self) -> str:
        return f"PointCloud(points={len(self)}, dtype={self.xyz.dtype}, format={self.format!r}, fields={sorted(self.fields)})"

    def __reduce__(self):  # the header's bytes travel with it
        return (_rebuild, (self.xyz, self.fields, self.elements, self.format, self.header))


def _rebuild(xyz, fields, elements, fmt, header):
    return PointCloud(xyz, fields, elements=elements, format=fmt, header=header)


def inspect(path: PathLike) -> Dict[str, Any]:
    """What a point file's header says (format, points, precision, normals, data offset; PLY
    elements, NPY dtype, LAS version, point format, scale, offset, bounds), without reading
    its points; the file's size is checked against it."""
    return _vkxform.inspect(os.fspath(path))


def _read_ply(path: str) -> PointCloud:
    info = inspect(path)
    with open(path, "rb") as f:
        data = f.read()
    values = _ply.read(data, info, path)
    elements = info["ply"]["elements"]
    vertex = next(e for e in elements if e[0] == "vertex")
    v = values["vertex"]
    xyz = np.stack([v["x"], v["y"], v["z"]], axis=1)
    fields = {p: v[p] for p, _, c in vertex[2] if p not in ("x", "y", "z")}
    others = {e[0]: values[e[0]] for e in elements if e[0] != "vertex"}
    header = {
        "encoding": info["ply"]["encoding"],
        "comments": info["ply"]["comments"],
        "obj_info": info["ply"]["obj_info"],
        "_elements": elements,
        "_header_bytes": data[: info["data_offset"]],
    }
    return PointCloud(xyz, fields, elements=others, format="ply", header=header)


def _read_las(path: str, data: bytes, fmt: str) -> PointCloud:
    xyz, fields, header = _las.read(data, path)
    return PointCloud(xyz, fields, format=fmt, header=header)


def read(path: PathLike) -> PointCloud:
    """Reads a point file (format by extension) into a :class:`PointCloud`."""
    path = os.fspath(path)
    fmt = _format(path)
    if fmt == "ply":
        return _read_ply(path)
    if fmt == "npy":
        info = inspect(path)
        arr = np.load(path, allow_pickle=False)
        return PointCloud(arr, format="npy", header=dict(info.get("npy") or {}))
    if fmt == "xyz32":
        inspect(path)
        return PointCloud(np.fromfile(path, dtype="<f4").reshape(-1, 3).astype(np.float32), format="xyz32")
    if fmt == "las":
        with open(path, "rb") as f:
            return _read_las(path, f.read(), "las")
    # LAZ: decompressed by the library into a LAS file, read, removed.
    with tempfile.TemporaryDirectory(prefix="vkxform-laz-") as d:
        tmp = os.path.join(d, "points.las")
        _vkxform.transcode_file(path, tmp)
        with open(tmp, "rb") as f:
            return _read_las(path, f.read(), "laz")


def _replace(path: str, data: bytes) -> None:
    """Writes ``data`` to a temporary file beside ``path`` and renames it over ``path``."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".vkxform-tmp", dir=d)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _new_property(name: str, values: Any):
    """The PLY property of a new element's values: a list (uchar counts) for rows of several
    items (faces), a scalar otherwise."""
    if isinstance(values, list):
        item = np.result_type(*[np.asarray(x).dtype for x in values]) if values else np.int32
        return (name, _ply.type_name(item), "uchar")
    a = np.asarray(values)
    return (name, _ply.type_name(a.dtype), "uchar" if a.ndim == 2 else None)


def _ply_bytes(cloud: PointCloud) -> bytes:
    h = cloud.header
    xyz = cloud.xyz
    n = len(xyz)
    old = h.get("_elements") if cloud.format == "ply" else None
    if old is not None:
        vertex_old = next(e for e in old if e[0] == "vertex")
        types = {p: (t, c) for p, t, c in vertex_old[2]}
    else:
        kind = "double" if xyz.dtype == np.float64 else "float"
        types = {"x": (kind, None), "y": (kind, None), "z": (kind, None)}
    props = [(p, *types[p]) for p in ("x", "y", "z")]
    order = [p for p, _, _ in (vertex_old[2] if old is not None else [])]
    names = [p for p in order if p in cloud.fields] + [p for p in cloud.fields if p not in order]
    for p in names:
        if p in ("x", "y", "z"):
            continue
        t, c = types.get(p, (_ply.type_name(cloud.fields[p].dtype), None))
        props.append((p, t, c))
    # The stored order: x, y, z where they were.
    if old is not None:
        rank = {p: i for i, p in enumerate(order)}
        props.sort(key=lambda q: rank.get(q[0], len(rank)))
    elements = [("vertex", n, props)]
    values: Dict[str, Dict[str, Any]] = {"vertex": {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], **cloud.fields}}
    for name, v in cloud.elements.items():
        src = next((e for e in (old or []) if e[0] == name), None)
        if src is None:
            props_e = [_new_property(p, a) for p, a in v.items()]
            count = len(next(iter(v.values()))) if v else 0
            src = (name, count, props_e)
        else:
            count = len(next(iter(v.values()))) if v else src[1]
            src = (name, count, src[2])
        elements.append(src)
        values[name] = v
    if old is not None:
        at = {e[0]: i for i, e in enumerate(old)}
        elements.sort(key=lambda e: at.get(e[0], len(at)))
    encoding = h.get("encoding", "binary_little_endian") if cloud.format == "ply" else "binary_little_endian"
    same = old is not None and [(e[0], e[1], [tuple(p) for p in e[2]]) for e in old] == [(e[0], e[1], [tuple(p) for p in e[2]]) for e in elements]
    head = h["_header_bytes"] if same else _ply.header_text(elements, encoding, h.get("comments", []), h.get("obj_info", []))
    return head + _ply.body(elements, values, encoding)


def _las_bytes(cloud: PointCloud, fields: Dict[str, np.ndarray]) -> bytes:
    if cloud.format in ("las", "laz") and "_header_bytes" in cloud.header:
        h = cloud.header
    else:
        h = _las.new_header(cloud.xyz, fields)
    return _las.write(cloud.xyz, fields, h)


def write(path: PathLike, data: Any, fields: Optional[Dict[str, Any]] = None) -> None:
    """Writes ``data`` (a :class:`PointCloud`, or an (N, 3) array with ``fields``) to ``path``
    (format by extension; replaced only once written). To the format it was read from,
    everything is kept; to another, the positions and the fields that format holds (PLY: any
    scalar field; LAS: its own fields)."""
    path = os.fspath(path)
    fmt = _format(path)
    cloud = data if isinstance(data, PointCloud) else PointCloud(data, fields)
    if fields is not None and isinstance(data, PointCloud):
        cloud = PointCloud(cloud.xyz, {**cloud.fields, **fields}, elements=cloud.elements, format=cloud.format, header=cloud.header)
    if fmt == "npy":
        import io as _io

        buf = _io.BytesIO()
        version = tuple(cloud.header.get("version", ())) or None if cloud.format == "npy" else None
        np.lib.format.write_array(buf, np.asanyarray(cloud.xyz), version=version, allow_pickle=False)
        _replace(path, buf.getvalue())
    elif fmt == "xyz32":
        _replace(path, np.ascontiguousarray(cloud.xyz, dtype="<f4").tobytes())
    elif fmt == "ply":
        _replace(path, _ply_bytes(cloud))
    elif fmt == "las":
        _replace(path, _las_bytes(cloud, cloud.fields))
    else:
        with tempfile.TemporaryDirectory(prefix="vkxform-laz-") as d:
            tmp = os.path.join(d, "points.las")
            with open(tmp, "wb") as f:
                f.write(_las_bytes(cloud, cloud.fields))
            _vkxform.transcode_file(tmp, path, True)


def transform_file(
    src: PathLike,
    dst: PathLike,
    matrix: Any = None,
    *,
    origin: Any = None,
    from_coords: Optional[str] = None,
    to_coords: Optional[str] = None,
    force: bool = False,
    chunk_points: int = 1_000_000,
    gpu: Any = None,
) -> Dict[str, Any]:
    """Transforms every point of ``src`` into ``dst`` as ``vkxform apply`` does.

    matrix: a (4, 4) affine matrix used as ``M @ p`` (or (3, 4), (3, 3), a Rotation), composed
    in float64. origin: the f64 path's local origin, ``"auto"`` (each block's centre, the
    default for double and LAS files), three numbers, or ``"none"``; given for a float file,
    it sends it through the f64 path too. from_coords / to_coords: ``"spherical"`` or
    ``"cylindrical"``, read ``src``'s columns as such before the transform / write ``dst``'s so
    after it. force: replace a read-only ``dst``. gpu: the ``vkxform.Gpu`` to use (default: a
    new one). Returns what ``dst``'s header says, with ``faces_reversed`` (PLY faces re-wound
    because the matrix mirrors) and ``offset_changed`` (LAS).
    """
    if gpu is None:
        from ._gpu import Gpu

        gpu = Gpu()
    return _vkxform.transform_file(gpu, os.fspath(src), os.fspath(dst), matrix, origin, from_coords, to_coords, force, chunk_points)
