"""Past one machine: Ray Data (a local 2-CPU cluster) and Dask, checked point by point."""

import json
import os
import shutil
import subprocess
import sys
import tempfile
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
    assert moved.shape == p.shape and moved.dtype == np.float32
    assert (np.abs(moved - reference(m, p)) <= point_bound(m.astype(np.float32), p)).all()
    # A float64 block comes back float64, through the f64 path.
    utm = p.astype(np.float64) + [6e5, 5e6, 0]
    lazy = da.from_array(utm, chunks=(70_000, 3)).map_blocks(Transform("transform_points", m=m), dtype=np.float64)
    got = lazy.compute(scheduler="threads")
    assert lazy.dtype == np.float64 and got.dtype == np.float64
    assert np.abs(got - (utm @ m[:3, :3].T + m[:3, 3])).max() < 1e-5


def test_transform_runs_any_operation_and_checks_its_arguments(rng):
    from gltf_builder import lbs

    j = 5
    mats = np.tile(np.eye(4, dtype=np.float32), (3, j, 1, 1))
    mats[..., :3, 3] = rng.normal(size=(3, j, 3))
    idx = rng.integers(0, j, size=(100, 4)).astype(np.uint16)
    w = rng.uniform(0, 1, size=(100, 4)).astype(np.float32)
    bind = rng.normal(size=(100, 3)).astype(np.float32)
    t = Transform("skin_points", arg="joint_matrices", column="poses", out_column="skinned", bind_positions=bind, joint_indices=idx, weights=w, worker_column="who")
    out = t({"poses": mats})
    assert np.abs(out["skinned"] - lbs(mats, idx, w, bind)).max() < 1e-4
    assert out["who"][0].endswith(f":{os.getpid()}")
    assert Transform("dot", column="a", columns={"b": "b"})({"a": np.ones((4, 3)), "b": np.ones((4, 3))})["a"].tolist() == [3.0] * 4
    for kw, arg in [({"arg": "nothing"}, "arg"), ({"columns": {"x": "y"}}, "columns"), ({"xyz": ("x", "y")}, "xyz")]:
        with pytest.raises(vkxform.InvalidInputError) as e:
            Transform("transform_points", **kw)
        assert e.value.argument == arg


def test_ray_two_node_cluster_uses_both_actors(tmp_path):
    """Two Ray nodes on this machine (ray start --head, ray start --address) in a network
    namespace of their own with only loopback (Ray binds to the host's address otherwise):
    points and skinning spread over both actors, results checked, nothing left running."""
    pytest.importorskip("ray")
    psutil = pytest.importorskip("psutil")
    if shutil.which("unshare") is None or os.geteuid() != 0:
        pytest.skip("needs `unshare -n` (root) for a loopback-only network namespace")
    tmp = tempfile.mkdtemp(prefix="vkxr-", dir="/tmp")
    job = Path(__file__).with_name("ray_cluster_job.py")
    cmd = ["unshare", "-n", "sh", "-c", f'ip link set lo up && exec "{sys.executable}" "{job}" "{tmp}"']
    env = dict(os.environ, PYTHONPATH=str(job.parent))
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    finally:
        # Whatever happened, no process of that cluster may outlive the test.
        left = [p for p in psutil.process_iter(["pid", "cmdline"]) if any(tmp in a for a in (p.info["cmdline"] or []))]
        for p in left:
            p.kill()
        shutil.rmtree(tmp, ignore_errors=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    report = json.loads(r.stdout.strip().splitlines()[-1])
    assert report["nodes"] == 2, report
    assert report["points_error"] < 1e-4 and report["skin_error"] < 1e-4, report
    assert report["skin_shape"] == [24, 2000, 3], report
    for key in ("points_workers", "skin_workers"):
        workers = report[key]
        assert len(workers) == 2 and len({w.split(":")[0] for w in workers}) == 2, (key, report)
    assert report["points_blocks"] >= 4, report  # at least two blocks per actor
    assert not report["warnings"] and not report["deprecated_logs"], report
    assert not report["left"] and not left, report


def test_ray_example_parquet_shards(tmp_path):
    # The example starts and stops its own cluster (before the module's cluster starts). Its
    # temporary folder (no --dir) must be gone afterwards.
    pytest.importorskip("ray")
    pytest.importorskip("pyarrow")
    # A short TMPDIR: Ray puts its sockets there too (at most 107 bytes a path).
    tmp = Path(tempfile.mkdtemp(prefix="vkxt-", dir="/tmp"))
    try:
        env = dict(os.environ, TMPDIR=str(tmp))
        r = subprocess.run(
            [sys.executable, str(ROOT / "examples" / "ray_points.py"), "--points", "400000", "--shards", "4"],
            capture_output=True,
            text=True,
            timeout=300,
            env=env,
        )
        assert r.returncode == 0, r.stdout + r.stderr
        assert "checked 400000 points" in r.stdout, r.stdout
        assert not list(tmp.glob("vkxform-ray-*")), list(tmp.iterdir())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def test_ray_example_removes_its_folder_when_stopped(tmp_path):
    pytest.importorskip("ray")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    # Stopped by SIGTERM while it writes its shards.
    p = subprocess.Popen(
        [sys.executable, str(ROOT / "examples" / "ray_points.py"), "--points", "60000000", "--shards", "64", "--format", "npy"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.time() + 120
    while time.time() < deadline and not list(tmp.glob("vkxform-ray-*/in/*.npy")):
        time.sleep(0.05)
    p.terminate()
    p.wait(timeout=60)
    assert p.returncode != 0
    assert not list(tmp.glob("vkxform-ray-*")), list(tmp.iterdir())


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
        compute=ray.data.ActorPoolStrategy(size=2),
        num_cpus=0.5,  # two workers and the read tasks fit a 2-CPU cluster
    )
    got = np.concatenate([b["data"] for b in moved.iter_batches(batch_format="numpy", batch_size=None)])
    p = np.concatenate(blocks)
    assert got.shape == (2_000_000, 3) and got.dtype == np.float32
    assert (np.abs(got - reference(m, p)) <= point_bound(m.astype(np.float32), p)).all()
