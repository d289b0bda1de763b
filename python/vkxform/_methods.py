"""The ``Gpu`` operation methods, their docstrings and their stubs, written from the native
operation table (``vkxform._vkxform.table()``, one entry per library operation).

Every method has the library's arguments in the library's order, callable by the same
keyword names, then the keyword-only arguments of its options (``interpolation=``...) and
``out=``, ``strict=``, ``dtype=``. Its body passes the arguments to ``Gpu._call``, the one
native dispatcher. ``python -m vkxform._stubs`` prints their stubs (``vkxform/_gpu.pyi``); a
test checks that the file matches.
"""

from __future__ import annotations

import keyword
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Tuple

from . import _vkxform

#: The native table, one dict per operation.
TABLE: List[Dict[str, Any]] = _vkxform.table()

#: Names the next version of the library gives operations, already callable here.
ALIASES: Dict[str, str] = {
    "dot": "dot_each",
    "cross": "cross_each",
    "normalize": "normalize_each",
    "normalize_or_zero": "normalize_or_zero_each",
    "length": "length_each",
    "projection_length": "projection_length_each",
    "quat_mul": "quat_mul_each",
    "quat_normalize": "quat_normalize_each",
    "quat_inverse": "quat_inverse_each",
    "slerp": "slerp_each",
    "nlerp": "nlerp_each",
    "quat_from_axis_angle": "quats_from_axis_angle",
    "quat_to_mat4": "quats_to_mat4",
    "quat_to_mat3": "quats_to_mat3",
    "evaluate_uploaded_clip": "evaluate_clip",
    "evaluate_uploaded_clip_joints": "evaluate_clip_joints",
    "evaluate_uploaded_clip_model": "evaluate_clip_model",
}

#: Operations that also take uploaded tracks: (argument, the operation that samples those).
UPLOADED: Dict[str, Tuple[str, str]] = {
    "sample_tracks": ("tracks", "sample_uploaded_tracks"),
    "sample_poses": ("tracks", "sample_uploaded_poses"),
}


class Operation(NamedTuple):
    """One library operation as ``vkxform.OPERATIONS`` lists it."""

    name: str
    kind: str
    family: str
    summary: str
    formula: str
    args: Tuple[Tuple[str, str, str], ...]
    output: str
    f64: Optional[str]
    accuracy: str


def _arg_text(a: Dict[str, Any]) -> str:
    if a["role"] == "param":
        return f"{a['type']} ({a['python']})"
    return f"{a['type']} {a['shape']}"


def operations() -> Tuple[Operation, ...]:
    """Every operation of the table, in the library's order."""
    return tuple(
        Operation(
            e["name"],
            e["kind"],
            e["family"],
            e["summary"],
            e["formula"],
            tuple((a["name"], a["role"], a["type"]) for a in e["args"]),
            e["output"],
            e["f64"],
            e["accuracy"],
        )
        for e in TABLE
    )


def _by_name() -> Dict[str, Dict[str, Any]]:
    return {e["name"]: e for e in TABLE}


def _parameters(e: Dict[str, Any]) -> Tuple[List[str], List[str], List[str], List[Tuple[str, str]]]:
    """(positional parameters as written, the names passed on, keyword-only parameters as
    written, keyword-only (name, default) pairs passed in ``extra``)."""
    params: List[str] = []
    names: List[str] = []
    kwonly: List[Tuple[str, str]] = []
    for a in e["args"]:
        name = a["name"]
        assert name.isidentifier() and not keyword.iskeyword(name), name
        params.append(f"{name}=None" if a.get("optional") else name)
        names.append(name)
        for kw, default in a.get("keywords", []):
            if kw not in (k for k, _ in kwonly):
                kwonly.append((kw, default))
    written = [f"{k}={d}" for k, d in kwonly] + ["out=None", "strict=None", "dtype=None"]
    return params, names, written, kwonly


def docstring(e: Dict[str, Any]) -> str:
    """The method's docstring: what it does, the formula, arguments, result, precision."""
    lines = [e["summary"], "", f"    {e['formula']}", ""]
    lines.append("Arguments (the library's, in its order):")
    for a in e["args"]:
        lines.append(f"    {a['name']}: {_arg_text(a)}" + (", a number stands for all" if a.get("number_ok") else ""))
        for kw, default in a.get("keywords", []):
            lines.append(f"    {kw}= (keyword, default {default}): part of {a['name']}")
    if e["outputs"]:
        names = ", ".join(n for n, _ in e["outputs"])
        lines.append(f"Returns a tuple ({names}), each {e['output_dtype']} of shape {e['output_shape']}, "
                     f"or writes ``out``, a tuple of {len(e['outputs'])} arrays.")
    else:
        lines.append(f"Returns ({e['output']} elements) {e['output_dtype']} of shape {e['output_shape']}"
                     + ("" if e["generate"] else ", the leading shape of the inputs") + ", or writes ``out``.")
    lines.append("")
    if e["family"] == "f64":
        lines.append(f"Precision: {e['accuracy']}.")
    elif e["f64"]:
        lines.append(f"float32 input: {e['accuracy']}. float64 input (or dtype=numpy.float64) goes through "
                     f"the f64 path, ``{e['f64']}``, and returns float64.")
    elif e["output_dtype"] == "float32":
        lines.append(f"Precision: {e['accuracy']}. float64 input is computed in float32 and returned as "
                     "float64 (that is its accuracy, not float64's); dtype=numpy.float32 returns float32.")
    lines.append("")
    lines.append("out: a numpy array of the result's shape (its dtype chooses the precision) or a "
                 "GpuArray; strict: raise TypeError instead of converting an input; dtype: "
                 "numpy.float32 (the fast path) or numpy.float64.")
    return "\n".join(lines)


def source(e: Dict[str, Any], index_of: Dict[str, int], name: Optional[str] = None) -> str:
    """The method's Python source."""
    params, names, written, kwonly = _parameters(e)
    sig = ", ".join(["self", *params, "*", *written])
    extra = "{" + ", ".join(f"{k!r}: {k}" for k, _ in kwonly) + "}" if kwonly else "None"
    args = "(" + ", ".join(names) + ("," if len(names) == 1 else "") + ")"
    body = []
    if e["name"] in UPLOADED:
        arg, other = UPLOADED[e["name"]]
        body.append(f"    if isinstance({arg}, _GpuTracks):")
        body.append(f"        return self._call({index_of[other]}, {args}, out, strict, dtype, {extra})")
    body.append(f"    return self._call({e['index']}, {args}, out, strict, dtype, {extra})")
    return f"def {name or e['name']}({sig}):\n" + "\n".join(body) + "\n"


def _compile(e: Dict[str, Any], index_of: Dict[str, int], name: str) -> Callable[..., Any]:
    scope: Dict[str, Any] = {"_GpuTracks": _vkxform.GpuTracks}
    exec(compile(source(e, index_of, name), f"<vkxform.Gpu.{name}>", "exec"), scope)  # noqa: S102
    f = scope[name]
    f.__doc__ = docstring(e) if name == e["name"] else f"{docstring(e)}\n\nThe same as ``{e['name']}``."
    f.__qualname__ = f"Gpu.{name}"
    f.__module__ = "vkxform"
    return f


def install(cls: type) -> None:
    """Adds every operation (and its alias) to ``cls`` as a method."""
    index_of = {e["name"]: e["index"] for e in TABLE}
    for e in TABLE:
        setattr(cls, e["name"], _compile(e, index_of, e["name"]))
    by_name = _by_name()
    for alias, name in ALIASES.items():
        setattr(cls, alias, _compile(by_name[name], index_of, alias))
