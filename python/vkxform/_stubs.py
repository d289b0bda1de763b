"""Writes ``vkxform/_gpu.pyi``, the stubs of the ``Gpu`` operation methods, from the operation
table: ``python -m vkxform._stubs > python/vkxform/_gpu.pyi``."""

from __future__ import annotations

from typing import Any, Dict

from ._methods import ALIASES, TABLE, UPLOADED, _by_name


def _stub(e: Dict[str, Any], name: str) -> str:
    args = []
    for a in e["args"]:
        t = a["python"] if a["role"] == "param" else ("Union[ArrayLike, float]" if a.get("number_ok") else "ArrayLike")
        if a["role"] == "stream" and a["type"] == "Quat":
            t = "QuatLike"
        if e["name"] in UPLOADED and a["name"] == UPLOADED[e["name"]][0]:
            t = f"Union[{t}, GpuTracks]"
        args.append(f"{a['name']}: {t}" + (" = None" if a.get("optional") else ""))
    for a in e["args"]:
        for kw, default in a.get("keywords", []):
            args.append(f"{kw}: Any = {default}")
    head = ", ".join(["self", *args[: len(e["args"])], "*", *args[len(e["args"]):],
                      "out: Any = None", "strict: Optional[bool] = None", "dtype: Any = None"])
    doc = e["summary"].replace('"""', "'")
    result = "Tuple[" + ", ".join(["Result"] * len(e["outputs"])) + "]" if e["outputs"] else "Result"
    return f"    def {name}({head}) -> {result}:\n        \"\"\"{doc}\"\"\"\n"


def stubs() -> str:
    """The text of ``vkxform/_gpu.pyi``."""
    out = [
        '"""Stubs of the Gpu operation methods, written by ``python -m vkxform._stubs`` from the',
        'operation table; do not edit by hand."""',
        "",
        "from typing import Any, Dict, List, Optional, Sequence, Tuple, Union",
        "",
        "import numpy as np",
        "import numpy.typing as npt",
        "",
        "from ._vkxform import Clip, GpuArray, GpuClip, GpuSkin, GpuTracks, RotationTracks, Skeleton, Skin, SkinnedMesh, TransformTracks, _Gpu",
        "",
        "ArrayLike = Union[npt.ArrayLike, GpuArray]",
        "QuatLike = Any  # (..., 4) array-like (x, y, z, w) or a scipy Rotation",
        "MatrixLike = Any  # (4, 4), (3, 4), (3, 3) array-like used as M @ p, or a scipy Rotation",
        "AxisChangeLike = Any  # (from, to) axis conventions, e.g. (\"blender\", \"gltf\"), or a signed permutation matrix",
        "Result = Union[npt.NDArray[Any], GpuArray]",
        "",
        "class Gpu(_Gpu):",
        "    def quats_to_matrix(self, q: QuatLike, dim: int = 3, *, out: Any = None, strict: Optional[bool] = None, dtype: Any = None) -> Result: ...",
    ]
    for e in TABLE:
        out.append(_stub(e, e["name"]))
    by_name = _by_name()
    for alias, name in ALIASES.items():
        out.append(_stub(by_name[name], alias))
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    print(stubs(), end="")
