"""The README's Python example runs as written, and the stubs name what the module has."""

import ast
import inspect
import re
from pathlib import Path

import numpy as np

import vkxform

ROOT = Path(__file__).resolve().parents[2]


def test_readme_python_example_runs():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    env = {}
    exec(compile(code, "README.md", "exec"), env)
    assert env["moved"].shape == (1_000_000, 3)
    p, m = env["points"], env["M"]
    assert np.abs(env["moved"] - (p.astype(np.float64) @ m[:3, :3].T + m[:3, 3])).max() < 1e-5
    assert np.abs(env["turned"] - env["r"].apply(p)).max() < 1e-5


def test_stubs_match_the_module():
    from vkxform import _vkxform
    from vkxform._stubs import stubs

    stub = ast.parse((ROOT / "python" / "vkxform" / "_vkxform.pyi").read_text())
    classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}
    for name, cls in classes.items():
        real = getattr(_vkxform, name)
        for item in cls.body:
            if isinstance(item, ast.FunctionDef) and not item.name.startswith("__"):
                assert hasattr(real, item.name), f"{name}.{item.name} in the stubs but not in the module"
    for node in stub.body:
        if isinstance(node, ast.FunctionDef):
            assert hasattr(_vkxform, node.name), node.name
    # The operation methods' stubs are written from the table: the file is what it writes.
    generated = (ROOT / "python" / "vkxform" / "_gpu.pyi").read_text()
    assert generated == stubs(), "python/vkxform/_gpu.pyi is stale: python -m vkxform._stubs > python/vkxform/_gpu.pyi"
    gpu_stub = {n.name: n for n in ast.parse(generated).body if isinstance(n, ast.ClassDef)}["Gpu"]
    stubbed = {i.name for i in gpu_stub.body if isinstance(i, ast.FunctionDef)}
    stubbed |= {i.name for i in classes["_Gpu"].body if isinstance(i, ast.FunctionDef)}
    gpu_methods = {m for m in dir(vkxform.Gpu) if not m.startswith("_")}
    assert gpu_methods <= stubbed, gpu_methods - stubbed
    for name in vkxform.__all__:
        assert getattr(vkxform, name).__doc__ or name.isupper() or name.startswith("__"), name


def test_every_library_operation_has_a_method():
    from vkxform import _vkxform

    names = _vkxform.registry()
    assert len(names) >= 50
    missing = [n for n in names if not callable(getattr(vkxform.Gpu, n, None))]
    assert not missing, f"operations without a Gpu method: {missing}"
    listed = {op.name for op in vkxform.OPERATIONS}
    assert set(names) <= listed, set(names) - listed
    for op in vkxform.OPERATIONS:
        method = getattr(vkxform.Gpu, op.name)
        assert op.summary in method.__doc__ and op.formula in method.__doc__
        params = list(inspect.signature(method).parameters)
        assert params[1 : 1 + len(op.args)] == [a[0] for a in op.args], op.name
    for alias, name in vkxform.ALIASES.items():
        assert callable(getattr(vkxform.Gpu, alias)), alias
