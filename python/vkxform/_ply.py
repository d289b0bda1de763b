"""PLY bodies (ASCII, binary little- and big-endian) as numpy arrays, and back. The header is
parsed by the library (``vkxform.io.inspect``); its text is kept, so a read and a write give
the same file where nothing changed (ASCII numbers are written in their shortest round-trip
form, which reads back to the same values)."""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ._errors import FileFormatError

_TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4", "float": "f4", "double": "f8"}
_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint", "f4": "float", "f8": "double"}

#: An element: its name, count and properties (name, item type, list count type or None).
Element = Tuple[str, int, List[Tuple[str, str, Optional[str]]]]


def _dt(t: str, endian: str) -> np.dtype:
    return np.dtype(endian + _TYPES[t])


def _binary_element(buf: memoryview, pos: int, el: Element, endian: str, path: str) -> Tuple[Dict[str, Any], int]:
    name, count, props = el
    if all(c is None for _, _, c in props):
        dt = np.dtype([(p, _dt(t, endian)) for p, t, _ in props])
        if pos + count * dt.itemsize > len(buf):
            raise FileFormatError(f"{path}: element `{name}` runs past the end of the file", path)
        rec = np.frombuffer(buf, dtype=dt, count=count, offset=pos)
        return {p: rec[p].astype(rec[p].dtype.newbyteorder("=")) for p, _, _ in props}, pos + count * dt.itemsize
    # A uniform list length (triangles): one structured read, checked.
    if count and sum(c is not None for _, _, c in props) == 1 and props[0][2] is not None:
        p0, t0, c0 = props[0]
        first = int(np.frombuffer(buf, dtype=_dt(c0, endian), count=1, offset=pos)[0])
        fields = [("_n", _dt(c0, endian)), (p0, _dt(t0, endian), (first,))] + [(p, _dt(t, endian)) for p, t, _ in props[1:]]
        dt = np.dtype(fields)
        if pos + count * dt.itemsize <= len(buf):
            rec = np.frombuffer(buf, dtype=dt, count=count, offset=pos)
            if (rec["_n"] == first).all():
                out = {p0: rec[p0].astype(rec[p0].dtype.newbyteorder("="))}
                out.update({p: rec[p].astype(rec[p].dtype.newbyteorder("=")) for p, _, _ in props[1:]})
                return out, pos + count * dt.itemsize
    values: Dict[str, List[Any]] = {p: [] for p, _, _ in props}
    for _ in range(count):
        for p, t, c in props:
            if c is None:
                d = _dt(t, endian)
                values[p].append(np.frombuffer(buf, dtype=d, count=1, offset=pos)[0])
                pos += d.itemsize
            else:
                cd, d = _dt(c, endian), _dt(t, endian)
                k = int(np.frombuffer(buf, dtype=cd, count=1, offset=pos)[0])
                pos += cd.itemsize
                values[p].append(np.frombuffer(buf, dtype=d, count=k, offset=pos).astype(d.newbyteorder("=")))
                pos += k * d.itemsize
    out: Dict[str, Any] = {}
    for p, t, c in props:
        out[p] = values[p] if c is not None else np.array(values[p], dtype=_TYPES[t])
    return out, pos


def _ascii_element(tokens: List[bytes], at: int, el: Element, path: str) -> Tuple[Dict[str, Any], int]:
    name, count, props = el
    if all(c is None for _, _, c in props):
        k = len(props)
        block = tokens[at : at + count * k]
        if len(block) < count * k:
            raise FileFormatError(f"{path}: element `{name}` runs past the end of the file", path)
        out = {}
        for j, (p, t, _) in enumerate(props):
            out[p] = np.array(block[j::k], dtype=_TYPES[t]) if count else np.zeros(0, _TYPES[t])
        return out, at + count * k
    values: Dict[str, List[Any]] = {p: [] for p, _, _ in props}
    for _ in range(count):
        for p, t, c in props:
            if c is None:
                values[p].append(tokens[at])
                at += 1
            else:
                n = int(tokens[at])
                values[p].append(np.array(tokens[at + 1 : at + 1 + n], dtype=_TYPES[t]))
                at += 1 + n
    out: Dict[str, Any] = {}
    for p, t, c in props:
        out[p] = values[p] if c is not None else np.array(values[p], dtype=_TYPES[t])
    return out, at


def read(data: bytes, info: Dict[str, Any], path: str) -> Dict[str, Dict[str, Any]]:
    """Every element of a PLY file's bytes, by name: a dict of property arrays (a list of
    arrays for a list property whose lengths vary)."""
    ply = info["ply"]
    elements: List[Element] = ply["elements"]
    pos = info["data_offset"]
    out: Dict[str, Dict[str, Any]] = {}
    if ply["encoding"] == "ascii":
        tokens = data[pos:].split()
        at = 0
        for el in elements:
            out[el[0]], at = _ascii_element(tokens, at, el, path)
    else:
        endian = "<" if ply["encoding"] == "binary_little_endian" else ">"
        buf = memoryview(data)
        for el in elements:
            out[el[0]], pos = _binary_element(buf, pos, el, endian, path)
    return out


def _text(v: Any) -> str:
    if isinstance(v, (np.floating, float)):
        s = str(v)
        return s[:-2] if s.endswith(".0") else s
    return str(int(v))


def header_text(elements: List[Element], encoding: str, comments: List[str], obj_info: List[str]) -> bytes:
    """A PLY header for ``elements``."""
    lines = ["ply", f"format {encoding} 1.0"]
    lines += [f"comment {c}" for c in comments]
    lines += [f"obj_info {c}" for c in obj_info]
    for name, count, props in elements:
        lines.append(f"element {name} {count}")
        for p, t, c in props:
            lines.append(f"property list {c} {t} {p}" if c else f"property {t} {p}")
    lines.append("end_header")
    return ("\n".join(lines) + "\n").encode("ascii")


def body(elements: List[Element], values: Dict[str, Dict[str, Any]], encoding: str) -> bytes:
    """The body of ``elements`` with the property values given."""
    parts: List[bytes] = []
    for name, count, props in elements:
        v = values[name]
        if encoding == "ascii":
            lines = []
            for i in range(count):
                toks: List[str] = []
                for p, t, c in props:
                    x = v[p][i]
                    if c is None:
                        toks.append(_text(np.asarray(x, _TYPES[t])[()]))
                    else:
                        arr = np.asarray(x, _TYPES[t]).reshape(-1)
                        toks.append(str(len(arr)))
                        toks += [_text(a) for a in arr]
                lines.append(" ".join(toks))
            parts.append(("\n".join(lines) + ("\n" if lines else "")).encode("ascii"))
            continue
        endian = "<" if encoding == "binary_little_endian" else ">"
        lists = [p for p, _, c in props if c is not None]
        uniform = all(isinstance(v[p], np.ndarray) and v[p].ndim == 2 for p in lists)
        if uniform:
            fields = []
            for p, t, c in props:
                if c is None:
                    fields.append((p, _dt(t, endian)))
                else:
                    fields.append((f"_n_{p}", _dt(c, endian)))
                    fields.append((p, _dt(t, endian), (v[p].shape[1],)))
            rec = np.empty(count, np.dtype(fields))
            for p, _, c in props:
                if c is not None:
                    rec[f"_n_{p}"] = v[p].shape[1]
                rec[p] = v[p]
            parts.append(rec.tobytes())
            continue
        chunk = bytearray()
        for i in range(count):
            for p, t, c in props:
                if c is None:
                    chunk += np.asarray(v[p][i], _dt(t, endian)).tobytes()
                else:
                    arr = np.asarray(v[p][i], _dt(t, endian)).reshape(-1)
                    chunk += np.asarray(len(arr), _dt(c, endian)).tobytes() + arr.tobytes()
        parts.append(bytes(chunk))
    return b"".join(parts)


def type_name(dtype: np.dtype) -> str:
    """The PLY type of a numpy dtype (int64 and the like as the nearest PLY type that holds it)."""
    d = np.dtype(dtype)
    key = d.kind + str(d.itemsize)
    table = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint", "f4": "float", "f8": "double",
             "i8": "int", "u8": "uint", "b1": "uchar", "f2": "float"}
    return table.get(key, "double")
