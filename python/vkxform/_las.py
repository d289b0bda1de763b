"""LAS 1.0-1.4 point records as numpy arrays, and back (LAZ goes through the library's codec,
see :mod:`vkxform.io`).

Reading keeps the header, the VLRs and everything after the point records (EVLRs, waveform
data) as their bytes; writing patches only what the points decide (the counts, the
bounding box, the offset where the points need a new one, the offsets of what follows them)
and packs every field back bit for bit, so a read and a write of unchanged points give the
same records.
"""

from __future__ import annotations

import struct
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ._errors import FileFormatError, InvalidInputError

# Core record sizes of point formats 0-10.
CORE = {0: 20, 1: 28, 2: 26, 3: 34, 4: 57, 5: 63, 6: 30, 7: 36, 8: 38, 9: 59, 10: 67}
_GPS = [("gps_time", "<f8")]
_RGB = [("red", "<u2"), ("green", "<u2"), ("blue", "<u2")]
_NIR = [("nir", "<u2")]
_WAVE = [
    ("wavepacket_index", "u1"),
    ("wavepacket_offset", "<u8"),
    ("wavepacket_size", "<u4"),
    ("return_point_wave_location", "<f4"),
    ("x_t", "<f4"),
    ("y_t", "<f4"),
    ("z_t", "<f4"),
]
_LEGACY = [
    ("X", "<i4"),
    ("Y", "<i4"),
    ("Z", "<i4"),
    ("intensity", "<u2"),
    ("_returns", "u1"),
    ("_class", "u1"),
    ("scan_angle_rank", "i1"),
    ("user_data", "u1"),
    ("point_source_id", "<u2"),
]
_EXTENDED = [
    ("X", "<i4"),
    ("Y", "<i4"),
    ("Z", "<i4"),
    ("intensity", "<u2"),
    ("_returns", "u1"),
    ("_flags", "u1"),
    ("classification", "u1"),
    ("user_data", "u1"),
    ("scan_angle", "<i2"),
    ("point_source_id", "<u2"),
    ("gps_time", "<f8"),
]
FORMATS = {
    0: _LEGACY,
    1: _LEGACY + _GPS,
    2: _LEGACY + _RGB,
    3: _LEGACY + _GPS + _RGB,
    4: _LEGACY + _GPS + _WAVE,
    5: _LEGACY + _GPS + _RGB + _WAVE,
    6: _EXTENDED,
    7: _EXTENDED + _RGB,
    8: _EXTENDED + _RGB + _NIR,
    9: _EXTENDED + _WAVE,
    10: _EXTENDED + _RGB + _NIR + _WAVE,
}
# Bit fields: (packed field, name, shift, bits).
_BITS = {
    "legacy": [
        ("_returns", "return_number", 0, 3),
        ("_returns", "number_of_returns", 3, 3),
        ("_returns", "scan_direction_flag", 6, 1),
        ("_returns", "edge_of_flight_line", 7, 1),
        ("_class", "classification", 0, 5),
        ("_class", "synthetic", 5, 1),
        ("_class", "key_point", 6, 1),
        ("_class", "withheld", 7, 1),
    ],
    "extended": [
        ("_returns", "return_number", 0, 4),
        ("_returns", "number_of_returns", 4, 4),
        ("_flags", "synthetic", 0, 1),
        ("_flags", "key_point", 1, 1),
        ("_flags", "withheld", 2, 1),
        ("_flags", "overlap", 3, 1),
        ("_flags", "scanner_channel", 4, 2),
        ("_flags", "scan_direction_flag", 6, 1),
        ("_flags", "edge_of_flight_line", 7, 1),
    ],
}
# Extra Bytes VLR data types 1-10.
_EXTRA_TYPES = {1: "u1", 2: "i1", 3: "<u2", 4: "<i2", 5: "<u4", 6: "<i4", 7: "<u8", 8: "<i8", 9: "<f4", 10: "<f8"}


def _bad(path: str, what: str) -> FileFormatError:
    return FileFormatError(f"{path}: {what}", path)


def record_dtype(fmt: int, record_length: int, path: str = "") -> np.dtype:
    """The structured dtype of one record of point format ``fmt`` (extra bytes as ``_extra``)."""
    if fmt not in FORMATS:
        raise _bad(path, f"point data format {fmt} is not one of LAS 0-10")
    core = CORE[fmt]
    if record_length < core:
        raise _bad(path, f"point record length {record_length} is below the {core} bytes of point format {fmt}")
    fields = list(FORMATS[fmt])
    if record_length > core:
        fields.append(("_extra", "u1", (record_length - core,)))
    dt = np.dtype(fields)
    assert dt.itemsize == record_length
    return dt


def parse_header(b: bytes, path: str) -> Dict[str, Any]:
    """The header fields (and the header's own bytes) of a LAS file's bytes."""
    if len(b) < 227 or b[:4] != b"LASF":
        raise _bad(path, "not a LAS file (no LASF signature, or shorter than a LAS 1.0 header)")
    h: Dict[str, Any] = {}
    h["version"] = (b[24], b[25])
    (h["header_size"],) = struct.unpack_from("<H", b, 94)
    h["offset_to_points"], h["number_of_vlrs"] = struct.unpack_from("<II", b, 96)
    h["point_format"] = b[104] & 0x3F
    h["compressed"] = bool(b[104] & 0xC0)
    (h["record_length"],) = struct.unpack_from("<H", b, 105)
    (legacy,) = struct.unpack_from("<I", b, 107)
    h["scale"] = list(struct.unpack_from("<3d", b, 131))
    h["offset"] = list(struct.unpack_from("<3d", b, 155))
    mx, mn, my, nn, mz, nz = struct.unpack_from("<6d", b, 179)
    h["min"], h["max"] = [mn, nn, nz], [mx, my, mz]
    h["start_of_waveform"] = struct.unpack_from("<Q", b, 227)[0] if h["header_size"] >= 235 else 0
    if h["version"] >= (1, 4) and h["header_size"] >= 375:
        h["start_of_first_evlr"], h["number_of_evlrs"], count = struct.unpack_from("<QIQ", b, 235)
        h["points"] = count if count or not legacy else legacy
    else:
        h["start_of_first_evlr"], h["number_of_evlrs"], h["points"] = 0, 0, legacy
    (h["file_source_id"], h["global_encoding"]) = struct.unpack_from("<HH", b, 4)
    h["system_identifier"] = b[26:58].rstrip(b"\0").decode("latin-1")
    h["generating_software"] = b[58:90].rstrip(b"\0").decode("latin-1")
    h["creation"] = struct.unpack_from("<HH", b, 90)
    if h["header_size"] > len(b) or h["offset_to_points"] < h["header_size"]:
        raise _bad(path, "the header's sizes do not fit the file")
    return h


def parse_vlrs(b: bytes, h: Dict[str, Any], path: str) -> List[Dict[str, Any]]:
    """The VLRs between the header and the points."""
    vlrs, pos = [], h["header_size"]
    for i in range(h["number_of_vlrs"]):
        if pos + 54 > h["offset_to_points"]:
            raise _bad(path, f"VLR {i} runs past the start of the point data")
        user_id = b[pos + 2 : pos + 18].split(b"\0")[0].decode("latin-1")
        record_id, length = struct.unpack_from("<HH", b, pos + 18)
        description = b[pos + 22 : pos + 54].split(b"\0")[0].decode("latin-1")
        vlrs.append({"user_id": user_id, "record_id": record_id, "description": description, "data": b[pos + 54 : pos + 54 + length]})
        pos += 54 + length
    return vlrs


class Extra:
    """One extra dimension an Extra Bytes VLR describes."""

    def __init__(self, name: str, dtype: str, count: int, at: int, scale: Optional[np.ndarray], offset: Optional[np.ndarray]) -> None:
        self.name, self.dtype, self.count, self.at = name, np.dtype(dtype), count, at
        self.scale, self.offset = scale, offset
        self.size = self.dtype.itemsize * count


def _extra_fields(vlrs: List[Dict[str, Any]], extra: int) -> List[Extra]:
    """Named extra dimensions from an Extra Bytes VLR (types 1-10 and the older arrays of two
    or three of them, 11-30), with their scale and offset where the options give them."""
    out: List[Extra] = []
    at = 0
    for v in vlrs:
        if v["user_id"] != "LASF_Spec" or v["record_id"] != 4:
            continue
        data = v["data"]
        for k in range(len(data) // 192):
            d = data[k * 192 : (k + 1) * 192]
            code, options = d[2], d[3]
            name = d[4:36].split(b"\0")[0].decode("latin-1")
            if code == 0:
                # Undocumented bytes: their count is in the options.
                if name and options and at + options <= extra:
                    out.append(Extra(name, "u1", options, at, None, None))
                at += options
                continue
            if not 1 <= code <= 30:
                return out
            base, count = _EXTRA_TYPES[(code - 1) % 10 + 1], (code - 1) // 10 + 1
            scale = np.frombuffer(d[112:136], "<f8")[:count].copy() if options & 8 else None
            offset = np.frombuffer(d[136:160], "<f8")[:count].copy() if options & 16 else None
            e = Extra(name, base, count, at, scale, offset)
            if at + e.size <= extra and name:
                out.append(e)
            at += e.size
    return out


def _decode_extra(raw: np.ndarray, e: Extra) -> np.ndarray:
    n = len(raw)
    v = np.ascontiguousarray(raw[:, e.at : e.at + e.size]).view(e.dtype).reshape((n, e.count) if e.count > 1 else n)
    if e.scale is None and e.offset is None:
        return v
    scale = e.scale if e.scale is not None else np.ones(e.count)
    offset = e.offset if e.offset is not None else np.zeros(e.count)
    if e.count == 1:
        return v * scale[0] + offset[0]
    return v * scale + offset


def _encode_extra(values: np.ndarray, e: Extra, n: int) -> np.ndarray:
    v = np.asarray(values, np.float64 if (e.scale is not None or e.offset is not None) else e.dtype)
    if e.scale is not None or e.offset is not None:
        scale = e.scale if e.scale is not None else np.ones(e.count)
        offset = e.offset if e.offset is not None else np.zeros(e.count)
        v = (v - (offset[0] if e.count == 1 else offset)) / (scale[0] if e.count == 1 else scale)
        v = np.rint(v) if e.dtype.kind in "iu" else v
    return np.ascontiguousarray(v.astype(e.dtype)).view(np.uint8).reshape(n, e.size)


def read(b: bytes, path: str) -> Tuple[np.ndarray, Dict[str, np.ndarray], Dict[str, Any]]:
    """(xyz float64 (N, 3), every other field, header) of a LAS file's bytes."""
    h = parse_header(b, path)
    if h["compressed"]:
        raise _bad(path, "compressed points (LAZ) reached the LAS reader")
    vlrs = parse_vlrs(b, h, path)
    dt = record_dtype(h["point_format"], h["record_length"], path)
    n, start = h["points"], h["offset_to_points"]
    end = start + n * dt.itemsize
    if end > len(b):
        raise _bad(path, f"the header claims {n} points of {dt.itemsize} bytes, more than the file holds")
    rec = np.frombuffer(b, dtype=dt, count=n, offset=start)
    scale, offset = np.array(h["scale"]), np.array(h["offset"])
    xyz = np.empty((n, 3))
    for k, c in enumerate("XYZ"):
        xyz[:, k] = rec[c] * scale[k] + offset[k]
    fields: Dict[str, np.ndarray] = {}
    bits = _BITS["extended" if h["point_format"] >= 6 else "legacy"]
    for name in dt.names:
        if name in ("X", "Y", "Z") or name.startswith("_"):
            continue
        fields[name] = rec[name].copy()
    for packed, name, shift, width in bits:
        fields[name] = ((rec[packed] >> shift) & ((1 << width) - 1)).astype(np.uint8)
    if "_extra" in dt.names:
        raw = np.ascontiguousarray(rec["_extra"])
        fields["extra_bytes"] = raw
        for e in _extra_fields(vlrs, raw.shape[1]):
            fields[e.name] = _decode_extra(raw, e)
    header = dict(h)
    header["vlrs"] = vlrs
    header["_header_bytes"] = b[: h["header_size"]]
    header["_vlr_bytes"] = b[h["header_size"] : start]
    header["_trailer"] = b[end:]
    header["_integers"] = np.stack([rec["X"], rec["Y"], rec["Z"]], axis=1)
    header["_xyz"] = xyz.copy()
    return xyz, fields, header


def _quantise(xyz: np.ndarray, h: Dict[str, Any]) -> Tuple[np.ndarray, List[float]]:
    """The i32 coordinates of ``xyz`` with the header's scale (a new offset, the box's centre
    rounded to 1000 scale steps, on an axis whose points do not fit the old one); points the
    caller left as read keep their integers."""
    scale = np.array(h["scale"], np.float64)
    offset = np.array(h["offset"], np.float64)
    ints = np.empty(xyz.shape, np.int64)
    kept = h.get("_integers")
    same = None
    if kept is not None and h.get("_xyz") is not None and h["_xyz"].shape == xyz.shape:
        same = h["_xyz"] == xyz
    for k in range(3):
        col = xyz[:, k]
        if len(col) and not np.isfinite(col).all():
            i = int(np.flatnonzero(~np.isfinite(col))[0])
            raise InvalidInputError(f"invalid input: `xyz` at index {i}: coordinate is not finite", "xyz", i, "coordinate is not finite")
        q = np.rint((col - offset[k]) / scale[k])
        if len(col) and (q.min() < -(2**31) or q.max() > 2**31 - 1):
            lo, hi = col.min(), col.max()
            step = 1000 * scale[k]
            offset[k] = np.round((lo + hi) / 2 / step) * step
            q = np.rint((col - offset[k]) / scale[k])
            if q.min() < -(2**31) or q.max() > 2**31 - 1:
                raise InvalidInputError(
                    f"invalid input: `xyz`: the {'xyz'[k]} coordinates span more than the i32 range of the scale {scale[k]}",
                    "xyz",
                    None,
                    "coordinates do not fit the file's scale",
                )
        ints[:, k] = q
        if same is not None and offset[k] == h["offset"][k]:
            keep = same[:, k]
            ints[keep, k] = kept[keep, k]
    return ints.astype(np.int32), offset.tolist()


def write(xyz: np.ndarray, fields: Dict[str, np.ndarray], h: Dict[str, Any]) -> bytes:
    """The bytes of a LAS file of ``xyz`` and ``fields`` with header ``h`` (as :func:`read` gives)."""
    fmt, reclen = h["point_format"], h["record_length"]
    dt = record_dtype(fmt, reclen)
    n = len(xyz)
    rec = np.zeros(n, dt)
    ints, offset = _quantise(np.asarray(xyz, np.float64), h)
    for k, c in enumerate("XYZ"):
        rec[c] = ints[:, k]
    for name in dt.names:
        if name in ("X", "Y", "Z") or name.startswith("_"):
            continue
        if name in fields:
            rec[name] = fields[name]
    packed: Dict[str, np.ndarray] = {}
    for p, name, shift, width in _BITS["extended" if fmt >= 6 else "legacy"]:
        v = np.asarray(fields.get(name, np.zeros(n, np.uint8))).astype(np.uint16)
        if (v >> width).any():
            raise InvalidInputError(f"invalid input: `{name}`: values need at most {width} bits", name, None, f"values need at most {width} bits")
        packed[p] = packed.get(p, np.zeros(n, np.uint16)) | (v << shift)
    for p, v in packed.items():
        rec[p] = v.astype(np.uint8)
    if "_extra" in dt.names:
        raw = np.zeros((n, reclen - CORE[fmt]), np.uint8)
        if "extra_bytes" in fields:
            raw[:] = fields["extra_bytes"]
        for e in _extra_fields(h.get("vlrs", []), raw.shape[1]):
            # A named dimension changed from what the raw bytes hold is written over them.
            if e.name in fields and not np.array_equal(_decode_extra(raw, e), np.asarray(fields[e.name])):
                raw[:, e.at : e.at + e.size] = _encode_extra(fields[e.name], e, n)
        rec["_extra"] = raw
    header = bytearray(h["_header_bytes"])
    vlr_bytes = h["_vlr_bytes"]
    trailer = h["_trailer"]
    start = len(header) + len(vlr_bytes)
    end = start + n * reclen
    old_end = h["offset_to_points"] + h["points"] * reclen
    struct.pack_into("<I", header, 96, start)
    header[104] = fmt
    scale = np.array(h["scale"])
    struct.pack_into("<3d", header, 155, *offset)
    if n:
        lo = ints.min(axis=0) * scale + np.array(offset)
        hi = ints.max(axis=0) * scale + np.array(offset)
    else:
        lo = hi = np.zeros(3)
    struct.pack_into("<6d", header, 179, hi[0], lo[0], hi[1], lo[1], hi[2], lo[2])
    # The counts: as they were when the points are as many (the library keeps them so too),
    # else counted.
    recount = n != h["points"]
    returns = np.asarray(fields.get("return_number", np.zeros(n, np.uint8))).astype(np.int64)
    by_return = np.bincount(returns, minlength=16)[1:16]
    legacy_ok = fmt < 6 and n <= 0xFFFFFFFF
    if recount:
        struct.pack_into("<I", header, 107, n if legacy_ok else 0)
        struct.pack_into("<5I", header, 111, *[int(x) if legacy_ok else 0 for x in by_return[:5]])
    shift = end - old_end
    if len(header) >= 235 and h["start_of_waveform"]:
        struct.pack_into("<Q", header, 227, h["start_of_waveform"] + shift if h["start_of_waveform"] >= old_end else h["start_of_waveform"])
    if h["version"] >= (1, 4) and len(header) >= 375:
        evlr = h["start_of_first_evlr"]
        struct.pack_into("<Q", header, 235, evlr + shift if evlr else 0)
        struct.pack_into("<Q", header, 247, n)
        if recount:
            struct.pack_into("<15Q", header, 255, *[int(x) for x in by_return])
    elif fmt >= 6 or n > 0xFFFFFFFF:
        raise InvalidInputError("invalid input: `xyz`: this LAS version cannot hold the points (LAS 1.4 can)", "xyz", None, "needs LAS 1.4")
    return bytes(header) + vlr_bytes + rec.tobytes() + trailer


def new_header(xyz: np.ndarray, fields: Dict[str, np.ndarray], point_format: Optional[int] = None) -> Dict[str, Any]:
    """A LAS 1.4 header for points that were not read from a LAS file: point format 6 (7
    with RGB, 1 before LAS 1.4's formats are needed: never), scale 1 mm (or coarser where the
    points span more than the i32 range of it), offset the box's centre."""
    if point_format is None:
        point_format = 7 if all(c in fields for c in ("red", "green", "blue")) else 6
    xyz = np.asarray(xyz, np.float64)
    lo = xyz.min(axis=0) if len(xyz) else np.zeros(3)
    hi = xyz.max(axis=0) if len(xyz) else np.zeros(3)
    scale = []
    for k in range(3):
        s = 0.001
        while (hi[k] - lo[k]) / s >= 2**31 - 2000:
            s *= 10
        scale.append(s)
    offset = [float(np.round((lo[k] + hi[k]) / 2 / (1000 * scale[k])) * 1000 * scale[k]) for k in range(3)]
    header = bytearray(375)
    header[:4] = b"LASF"
    header[24:26] = bytes([1, 4])
    header[26:58] = b"vkxform".ljust(32, b"\0")
    header[58:90] = b"vkxform".ljust(32, b"\0")
    struct.pack_into("<HHI", header, 94, 375, 375, 0)
    header[104] = point_format
    struct.pack_into("<H", header, 105, CORE[point_format])
    struct.pack_into("<3d", header, 131, *scale)
    struct.pack_into("<3d", header, 155, *offset)
    h = parse_header(bytes(header), "<new>")
    h.update({"vlrs": [], "_header_bytes": bytes(header), "_vlr_bytes": b"", "_trailer": b"", "points": 0})
    return h
