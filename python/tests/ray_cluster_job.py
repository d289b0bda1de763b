"""A two-node Ray cluster on this machine, loopback only (run inside `unshare -n`, see
test_ray_dask.py): `ray start --head` and a second `ray start --address`, then
vkxform.ray.transform with two actors on a points workload and a skinning workload. Prints
one JSON line with what it saw; stops only the processes of its own cluster (found by the
cluster's own temporary folder), never other Ray processes on the machine.

    python ray_cluster_job.py TMPDIR
"""

import json
import logging
import os
import subprocess
import sys
import time
import warnings

import numpy as np

PORT = 6391


def cluster_processes(tmp):
    import psutil

    found = []
    for p in psutil.process_iter(["pid", "cmdline"]):
        try:
            if any(tmp in part for part in (p.info["cmdline"] or [])):
                found.append(p)
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass
    return found


def stop(tmp):
    import psutil

    mine = {os.getpid()} | {p.pid for p in psutil.Process().parents()}
    procs = [p for p in cluster_processes(tmp) if p.pid not in mine]
    for p in procs:
        try:
            p.terminate()
        except psutil.NoSuchProcess:
            pass
    _, alive = psutil.wait_procs(procs, timeout=15)
    for p in alive:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass
    psutil.wait_procs(alive, timeout=10)


def main(tmp):
    # The CLI of this interpreter (not whatever `ray` is first on PATH or its shebang names).
    ray_cli = [sys.executable, "-m", "ray.scripts.scripts"]
    # The node address given: inside the namespace there is only loopback, and looking an
    # address up (the hostname through DNS) would only wait for a timeout.
    common = ["--num-cpus=1", f"--temp-dir={tmp}", "--disable-usage-stats", "--node-ip-address=127.0.0.1"]
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    t0 = time.time()
    report = {}
    try:
        subprocess.run([*ray_cli, "start", "--head", f"--port={PORT}", "--include-dashboard=false", *common], check=True, env=env, capture_output=True)
        subprocess.run([*ray_cli, "start", f"--address=127.0.0.1:{PORT}", *common], check=True, env=env, capture_output=True)
        report["start_s"] = round(time.time() - t0, 1)
        import ray

        import vkxform
        import vkxform.ray
        from gltf_builder import lbs

        ray.init(address=f"127.0.0.1:{PORT}", _node_ip_address="127.0.0.1", log_to_driver=False, configure_logging=False)
        report["init_s"] = round(time.time() - t0, 1)
        deadline = time.time() + 60
        while len([n for n in ray.nodes() if n["Alive"]]) < 2 and time.time() < deadline:
            time.sleep(0.5)
        report["nodes"] = len([n for n in ray.nodes() if n["Alive"]])
        ctx = ray.data.DataContext.get_current()
        ctx.execution_options.preserve_order = True

        messages = []

        class Catch(logging.Handler):
            def emit(self, record):
                messages.append(record.getMessage())

        logging.getLogger("ray").addHandler(Catch())
        rng = np.random.default_rng(7)
        m = np.eye(4)
        m[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
        m[:3, 3] = (1.5, -2.0, 0.25)
        points = rng.uniform(-100, 100, size=(400_000, 3)).astype(np.float32)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ds = vkxform.ray.transform(points, "transform_points", m=m, actors=2, worker_column="worker")
            rows = list(ds.iter_batches(batch_format="numpy", batch_size=None))
        report["points_s"] = round(time.time() - t0, 1)
        got = np.concatenate([b["data"] for b in rows])
        want = points.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
        report["points_error"] = float(np.abs(got - want).max())
        report["points_blocks"] = len(rows)
        report["points_workers"] = sorted({w for b in rows for w in b["worker"]})
        # Skinning: every row is one instance's joint matrices; the mesh is constant data.
        joints, verts, instances = 6, 2000, 24
        idx = rng.integers(0, joints, size=(verts, 4)).astype(np.uint8)
        w = rng.uniform(0, 1, size=(verts, 4)).astype(np.float32)
        bind = rng.normal(size=(verts, 3)).astype(np.float32)
        mats = np.tile(np.eye(4, dtype=np.float32), (instances, joints, 1, 1))
        mats[..., :3, 3] = rng.normal(size=(instances, joints, 3))
        with warnings.catch_warnings(record=True) as caught2:
            warnings.simplefilter("always")
            ds = vkxform.ray.transform(
                {"joint_matrices": mats, "frame": np.arange(instances)},
                "skin_points",
                arg="joint_matrices",
                column="joint_matrices",
                out_column="skinned",
                bind_positions=bind,
                joint_indices=idx,
                weights=w,
                actors=2,
                worker_column="worker",
            )
            rows = list(ds.iter_batches(batch_format="numpy", batch_size=None))
        skinned = np.concatenate([b["skinned"] for b in rows])
        frames = np.concatenate([b["frame"] for b in rows])
        want = lbs(mats[frames], idx, w, bind)
        report["skin_shape"] = list(skinned.shape)
        report["skin_error"] = float(np.abs(skinned - want).max())
        report["skin_workers"] = sorted({x for b in rows for x in b["worker"]})
        report["warnings"] = [str(c.message) for c in caught + caught2 if "deprecat" in str(c.message).lower() and ("concurrency" in str(c.message) or "map_batches" in str(c.message))]
        report["deprecated_logs"] = [x for x in messages if "deprecated" in x.lower()]
        ray.shutdown()
    finally:
        stop(tmp)
    import psutil

    mine = {os.getpid()} | {p.pid for p in psutil.Process().parents()}
    report["left"] = [p.pid for p in cluster_processes(tmp) if p.pid not in mine]
    report["total_s"] = round(time.time() - t0, 1)
    print(json.dumps(report))


if __name__ == "__main__":
    main(sys.argv[1])
