"""Point shards transformed in parallel with Ray Data and vkxform, written back, and checked.

    python examples/ray_points.py                         # 2M points, 8 Parquet shards, 2 CPUs
    python examples/ray_points.py --format npy --points 10000000 --shards 16
    python examples/ray_points.py --gpus 1                # one worker per GPU, on GPU nodes

It writes shards of random points (Parquet with float32 columns x, y, z, or .npy files of
(N, 3) float32), reads them with Ray Data, moves every point with one 4x4 matrix in
`vkxform.ray.Transform` workers (each opens one Vulkan device and keeps it), writes the
results, reads them back and compares every point with numpy.

It runs through `vkxform.ray.transform`, which splits the input into at least two blocks per
worker and starts a fixed pool of workers (`compute=ray.data.ActorPoolStrategy`). Two
things to get right on a small cluster and on GPU nodes:
- Ask for a fraction of a CPU per worker (`cpus_per_actor=0.5`, the default). On a 2-CPU
  machine two workers asking for a whole CPU each take every CPU, the read and write tasks
  never get one, and the pipeline hangs without an error.
- With `--gpus N`, N workers ask for one GPU each (`gpus_per_actor=1`); Ray then sets
  CUDA_VISIBLE_DEVICES for each, and `Transform(device="auto")` opens the Vulkan device whose
  UUID is that GPU's (`vkxform.ray.ray_gpu_device`, via nvidia-smi), not the node's first GPU.

A temporary working folder (without --dir) is removed on every way out: success, a failed
check, an error, Ctrl-C or SIGTERM.
"""

import argparse
import os
import shutil
import signal
import sys
import tempfile
import time

import numpy as np


def write_shards(d, n, shards, fmt, seed=1):
    rng = np.random.default_rng(seed)
    os.makedirs(d, exist_ok=True)
    parts = []
    for k, size in enumerate(np.diff(np.linspace(0, n, shards + 1).astype(int))):
        p = rng.uniform(-1000, 1000, size=(size, 3)).astype(np.float32)
        parts.append(p)
        if fmt == "npy":
            np.save(os.path.join(d, f"shard-{k:04d}.npy"), p)
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            ids = np.arange(sum(len(x) for x in parts[:-1]), sum(len(x) for x in parts), dtype=np.int64)
            pq.write_table(pa.table({"id": ids, "x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}), os.path.join(d, f"shard-{k:04d}.parquet"))
    return np.concatenate(parts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2_000_000)
    ap.add_argument("--shards", type=int, default=8)
    ap.add_argument("--format", choices=["parquet", "npy"], default="parquet")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cpus", type=int, default=2, help="CPUs of the local cluster")
    ap.add_argument("--gpus", type=int, default=0, help="GPUs: one worker per GPU, one GPU each")
    ap.add_argument("--dir", default=None, help="working folder (kept; default: a temporary one, removed)")
    a = ap.parse_args(argv)

    temporary = a.dir is None
    work = a.dir or tempfile.mkdtemp(prefix="vkxform-ray-")

    def terminated(signum, frame):
        raise SystemExit(128 + signum)  # unwinds through the finally below

    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        return run(a, work)
    finally:
        signal.signal(signal.SIGTERM, previous)
        if temporary:
            shutil.rmtree(work, ignore_errors=True)


def run(a, work):
    import ray

    import vkxform.ray

    src, dst = os.path.join(work, "in"), os.path.join(work, "out")
    points = write_shards(src, a.points, a.shards, a.format)

    m = np.eye(4)
    c, s = np.cos(0.3), np.sin(0.3)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    m[:3, 3] = (100.0, -50.0, 2.5)  # used as M @ p

    ray.init(num_cpus=a.cpus, num_gpus=a.gpus or None, include_dashboard=False, log_to_driver=False)
    try:
        t0 = time.perf_counter()
        if a.format == "npy":
            ds = ray.data.read_numpy(src)  # one (N, 3) tensor column, "data"
            kwargs = {"m": m, "column": "data"}
        else:
            ds = ray.data.read_parquet(src)  # columns id, x, y, z
            kwargs = {"m": m, "xyz": ("x", "y", "z")}
        ds = vkxform.ray.transform(
            ds,
            "transform_points",
            actors=a.gpus or a.workers,
            gpus_per_actor=1 if a.gpus else 0,
            spread=False,
            **kwargs,
        )
        if a.format == "npy":
            ds.write_numpy(dst, column="data")
        else:
            ds.write_parquet(dst)
        elapsed = time.perf_counter() - t0
    finally:
        ray.shutdown()

    # Read the results back and check every point against numpy.
    if a.format == "npy":
        # Row order across shards is not kept; compare as sorted sets of rows.
        got = np.concatenate([np.load(os.path.join(dst, f)) for f in sorted(os.listdir(dst)) if f.endswith(".npy")])
        want = (points.astype(np.float64) @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
        got, want = got[np.lexsort(got.T)], want[np.lexsort(want.T)]
    else:
        import pyarrow.parquet as pq

        tab = pq.read_table(dst).sort_by("id")
        got = np.stack([tab[c].to_numpy() for c in "xyz"], axis=1)
        want = points.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
    bound = 4 * np.finfo(np.float32).eps * (np.abs(points).max() * 2 + 100) + 1e-3 * (a.format == "npy")
    err = float(np.abs(got - want).max())
    if got.shape != points.shape or err > bound:
        print(f"MISMATCH: shape {got.shape}, max error {err} > {bound}", file=sys.stderr)
        return 1
    print(f"checked {len(got)} points in {a.shards} {a.format} shards: max error {err:.3g}; Ray pipeline {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
