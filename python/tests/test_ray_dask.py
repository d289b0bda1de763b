"""Past one machine: Ray Data (a local 2-CPU cluster) and Dask, checked point by point."""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import affine_matrix, point_bound

import vkxform
from vkxform.ray import Transform, device_for_gpu_id

ROOT = Path(__file__).resolve().parents[2]


def reference(m, p):
    m64 = m.astype(np.float32).astype(np.float64)
    return p.astype(np.float64) @ m64[:3, :3].T + m64[:3, 3]


def test_gpu_ids_map_to_vulkan_uuids():
    smi = "0, GPU-6f1c2d3e-4a5b-6c7d-8e9f-0a1b2c3d4e5f, 00000000:3B:00.0\n1, GPU-11111111-2222-3333-4444-555555555555, 00000000:86:00.0\n"
    assert device_for_gpu_id(1, smi) == "uuid:GPU-11111111-2222-3333-4444-555555555555"
    assert device_for_gpu_id("0", smi) == "uuid:GPU-6f1c2d3e-4a5b-6c7d-8e9f-0a1b2c3d4e5f"
    assert device_for_gpu_id("GPU-abc", "") == "uuid:GPU-abc"
    assert device_for_gpu_id(7, smi) is None
    # The selector a Ray GPU maps to is one Gpu(device=...) parses.
    with pytest.raises(vkxform.NoDeviceError):
        vkxform.Gpu(device=device_for_gpu_id(1, smi))


def test_transform_on_plain_arrays_and_dict_batches(rng):
    m = affine_matrix(rng)
    p = rng.normal(size=(1000, 3)).astype(np.float32)
    t = Transform("transform_points", m=m)
    assert np.array_equal(t(p), vkxform.Gpu().transform_points(m, p))
    b = t({"points": p, "id": np.arange(1000)})
    assert np.array_equal(b["points"], t(p)) and (b["id"] == np.arange(1000)).all()
    xyz = Transform("transform_points", m=m, xyz=("x", "y", "z"))
    out = xyz({"x": p[:, 0].copy(), "y": p[:, 1].copy(), "z": p[:, 2].copy()})
    assert np.array_equal(np.stack([out["x"], out["y"], out["z"]], axis=1), t(p))
    q = Transform("rotate_vectors_each", column="n", columns={"qs": "rot"}, out_column="n_world")
    rot = np.tile([0.0, 0.0, 0.0, 1.0], (1000, 1)).astype(np.float32)
    assert np.array_equal(q({"n": p, "rot": rot})["n_world"], p)
    import pickle

    assert np.array_equal(pickle.loads(pickle.dumps(t))(p), t(p))
    with pytest.raises(vkxform.InvalidInputError) as e:
        Transform("explode")
    assert e.value.argument == "op"


def test_dask_map_blocks(rng):
    da = pytest.importorskip("dask.array")
    m = affine_matrix(rng)
    p = rng.normal(size=(300_000, 3)).astype(np.float32)
    arr = da.from_array(p, chunks=(70_000, 3))
    moved = arr.map_blocks(Transform("transform_points", m=m), dtype=np.float32).compute(scheduler="threads")
    assert moved.shape == p.shape
    assert (np.abs(moved - reference(m, p)) <= point_bound(m.astype(np.float32), p)).all()


def test_ray_example_parquet_shards(tmp_path):
    # The example starts and stops its own cluster (before the module's cluster starts).
    pytest.importorskip("ray")
    pytest.importorskip("pyarrow")
    env = dict(os.environ)
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "ray_points.py"), "--points", "400000", "--shards", "4", "--dir", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "checked 400000 points" in r.stdout, r.stdout


def ray_children():
    import psutil

    return [c for c in psutil.Process().children(recursive=True) if c.is_running()]


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.data")
    pytest.importorskip("psutil")
    before = {c.pid for c in ray_children()}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    started = [c for c in ray_children() if c.pid not in before]
    yield ray
    ray.shutdown()
    deadline = time.time() + 30
    while time.time() < deadline and any(c.is_running() and c.status() != "zombie" for c in started):
        time.sleep(0.2)
    left = [c for c in started if c.is_running() and c.status() != "zombie"]
    for c in left:  # report, then clean up what we started
        c.kill()
    assert not left, f"Ray left processes behind: {left}"


def test_ray_two_million_points_over_eight_blocks(ray_cluster, rng):
    ray = ray_cluster
    ctx = ray.data.DataContext.get_current()
    ctx.execution_options.preserve_order = True
    m = affine_matrix(rng)
    blocks = [rng.uniform(-500, 500, size=(250_000, 3)).astype(np.float32) for _ in range(8)]
    ds = ray.data.from_numpy(blocks)
    assert ds.num_blocks() == 8
    moved = ds.map_batches(
        Transform,
        fn_constructor_kwargs={"op": "transform_points", "m": m, "column": "data"},
        batch_format="numpy",
        batch_size=None,
        concurrency=2,
        num_cpus=0.5,  # two workers and the read tasks fit a 2-CPU cluster
    )
    got = np.concatenate([b["data"] for b in moved.iter_batches(batch_format="numpy", batch_size=None)])
    p = np.concatenate(blocks)
    assert got.shape == (2_000_000, 3) and got.dtype == np.float32
    assert (np.abs(got - reference(m, p)) <= point_bound(m.astype(np.float32), p)).all()
