"""The README's Python example runs as written, and the stubs name what the module has."""

import ast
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
    stub = ast.parse((ROOT / "python" / "vkxform" / "_vkxform.pyi").read_text())
    classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}
    for name, cls in classes.items():
        real = getattr(vkxform, name)
        for item in cls.body:
            if isinstance(item, ast.FunctionDef) and not item.name.startswith("__"):
                assert hasattr(real, item.name), f"{name}.{item.name} in the stubs but not in the module"
    gpu_methods = {m for m in dir(vkxform.Gpu) if not m.startswith("_")}
    stubbed = {i.name for i in classes["Gpu"].body if isinstance(i, ast.FunctionDef)}
    assert gpu_methods <= stubbed, gpu_methods - stubbed
    for name in vkxform.__all__:
        assert getattr(vkxform, name).__doc__ or name.isupper() or name.startswith("__"), name
