"""vkxform against numpy and scipy, in one process, interleaved: ``python -m vkxform.bench``.

Every run times each contender of each case once, in turn, so that load from elsewhere on
the machine slows them alike; the medians over the runs are compared. Each case runs at
several sizes (default 1e3, 1e5 and 4e6 items), because a device call has a fixed cost
(tens of microseconds to milliseconds) that only large calls amortise. The contenders are the
vectorised numpy/scipy forms a user would write:

- affine: ``gpu.transform_points(M, p)`` against ``p @ R.T + t`` (float32 and float64; numpy
  also on one BLAS thread), and the f64 path (float64 UTM-sized points, ``vkxform_f64``)
  against float32 (its cost) and numpy float64;
- rotate_one / rotate_each: ``rotate_vectors`` (one quaternion) and ``rotate_vectors_each``
  against ``Rotation.apply`` (the ``Rotation`` built beforehand);
- slerp_pairs: ``gpu.slerp_each(a, b, t)`` against scipy's vectorised ``A * (A.inv() * B) ** t``
  on one ``Rotation`` of all pairs;
- tracks: ``gpu.sample_tracks`` (and uploaded ``GpuTracks``) against one ``Slerp`` per track
  (scipy's ``Slerp`` takes one trajectory), built beforehand;
- skinning: ``gpu.skin_points`` (linear blend, 4 influences, 64 joints) against numpy's LBS
  (``einsum`` of the weighted joint matrices);
- hierarchy: ``gpu.local_to_model`` (64-joint skeletons of depth 8) against numpy's loop over
  depth levels (``model[:, level] = model[:, parents] @ local[:, level]``);
- spherical: ``gpu.cartesian_to_spherical`` against numpy (``sqrt``, ``arccos``, ``arctan2``).

``--json`` writes every number; the printed table gives medians and speed-ups per size.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

import vkxform

Contenders = Dict[str, Callable[[], object]]

#: Targets at the largest size: (case, the reference contender, speed-up).
TARGETS = {
    "affine": ("numpy_f32", 2.0),
    "rotate_each": ("scipy", 5.0),
    "tracks": ("scipy", 20.0),
}


def _blas_one_thread():
    """A context that runs BLAS on one thread (threadpoolctl), or does nothing without it.

    On a loaded 2-core machine OpenBLAS's threads spin against each other: ``p @ R.T`` of 4M
    points took 1.4 s on two BLAS threads against 86 ms on one. Both are measured, and the
    targets are judged against the faster."""
    import contextlib

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext
    return lambda: threadpool_limits(limits=1, user_api="blas")


def _affine(gpu: vkxform.Gpu, n: int, rng: np.random.Generator) -> Tuple[Contenders, str]:
    from scipy.spatial.transform import Rotation

    p32 = rng.uniform(-100, 100, size=(n, 3)).astype(np.float32)
    p64 = p32.astype(np.float64) + [600_000.0, 5_000_000.0, 0.0]  # UTM-sized, for the f64 path
    m = np.eye(4)
    m[:3, :3] = Rotation.random(random_state=1).as_matrix() * 1.5
    m[:3, 3] = (1.0, -2.0, 3.0)
    r32, t32 = m[:3, :3].astype(np.float32), m[:3, 3].astype(np.float32)
    r64, t64 = m[:3, :3], m[:3, 3]
    out = np.empty_like(p32)
    one = _blas_one_thread()

    def numpy_f32_1t():
        with one():
            return p32 @ r32.T + t32

    def numpy_f64_1t():
        with one():
            return p64 @ r64.T + t64

    return {
        "vkxform": lambda: gpu.transform_points(m, p32),
        "vkxform_out": lambda: gpu.transform_points(m, p32, out=out),
        "vkxform_f64": lambda: gpu.transform_points(m, p64),
        "numpy_f32": lambda: p32 @ r32.T + t32,
        "numpy_f32_blas1t": numpy_f32_1t,
        "numpy_f64": lambda: p64 @ r64.T + t64,
        "numpy_f64_blas1t": numpy_f64_1t,
    }, "numpy_f32"


def _rotate_one(gpu, n, rng):
    from scipy.spatial.transform import Rotation

    v = rng.normal(size=(n, 3)).astype(np.float32)
    rot = Rotation.random(random_state=2)
    return {"vkxform": lambda: gpu.rotate_vectors(rot, v), "scipy": lambda: rot.apply(v)}, "scipy"


def _rotate_each(gpu, n, rng):
    from scipy.spatial.transform import Rotation

    v = rng.normal(size=(n, 3)).astype(np.float32)
    qs = Rotation.random(n, random_state=3).as_quat().astype(np.float32)
    stack = Rotation.from_quat(qs)
    return {"vkxform": lambda: gpu.rotate_vectors_each(qs, v), "scipy": lambda: stack.apply(v)}, "scipy"


def _slerp_pairs(gpu, n, rng):
    from scipy.spatial.transform import Rotation

    a = Rotation.random(n, random_state=4)
    b = Rotation.random(n, random_state=5)
    qa, qb = a.as_quat().astype(np.float32), b.as_quat().astype(np.float32)
    t = 0.37
    return {
        "vkxform": lambda: gpu.slerp_each(qa, qb, t),
        "scipy": lambda: (a * (a.inv() * b) ** t).as_quat(),
    }, "scipy"


def _tracks(gpu, n, rng):
    from scipy.spatial.transform import Rotation, Slerp

    nkeys = 64
    ntracks = max(1, int(round(np.sqrt(n))))
    nsamples = max(1, n // ntracks)
    times = np.linspace(0.0, 10.0, nkeys).astype(np.float32)
    keys = Rotation.random(ntracks * nkeys, random_state=6).as_quat().reshape(ntracks, nkeys, 4).astype(np.float32)
    tracks = vkxform.RotationTracks.from_arrays(times, keys)
    uploaded = gpu.upload_tracks(tracks)
    sample_t = rng.uniform(-1.0, 11.0, size=nsamples).astype(np.float32)
    slerps = [Slerp(times.astype(np.float64), Rotation.from_quat(keys[i].astype(np.float64))) for i in range(ntracks)]
    clamped = np.clip(sample_t, times[0], times[-1]).astype(np.float64)
    return {
        "vkxform": lambda: gpu.sample_tracks(tracks, sample_t),
        "vkxform_uploaded": lambda: gpu.sample_tracks(uploaded, sample_t),
        "scipy": lambda: [s(clamped) for s in slerps],
    }, "scipy"


def _skinning(gpu, n, rng):
    joints, verts = 64, min(n, 10_000)
    instances = max(1, n // verts)
    idx = rng.integers(0, joints, size=(verts, 4)).astype(np.uint8)
    w = rng.uniform(0, 1, size=(verts, 4)).astype(np.float32)
    w /= w.sum(axis=1, keepdims=True)
    bind = rng.normal(size=(verts, 3)).astype(np.float32)
    mats = np.tile(np.eye(4, dtype=np.float32), (instances, joints, 1, 1))
    mats[..., :3, :3] += rng.normal(size=(instances, joints, 3, 3)).astype(np.float32) * 0.1
    mats[..., :3, 3] = rng.normal(size=(instances, joints, 3)).astype(np.float32)
    ii = idx.astype(np.intp)

    def numpy_lbs():
        blended = np.einsum("vk,ivkab->ivab", w, mats[:, ii, :3, :])
        return np.einsum("ivab,vb->iva", blended[..., :3], bind) + blended[..., 3]

    return {"vkxform": lambda: gpu.skin_points(bind, idx, w, mats), "numpy": numpy_lbs}, "numpy"


def _hierarchy(gpu, n, rng):
    joints = 64
    poses = max(1, n // joints)
    depth = 8
    # A skeleton of `depth` levels: joint j's parent sits one level up.
    level = np.minimum(np.arange(joints) * depth // joints, depth - 1)
    parents = [-1 if level[j] == 0 else int(rng.choice(np.flatnonzero(level == level[j] - 1))) for j in range(joints)]
    sk = vkxform.Skeleton(parents)
    local = np.tile(np.eye(4, dtype=np.float32), (poses, joints, 1, 1))
    local[..., :3, 3] = rng.normal(size=(poses, joints, 3)).astype(np.float32)
    par = np.asarray(parents)
    levels = [np.flatnonzero(level == k) for k in range(depth)]

    def numpy_levels():
        model = local.copy()
        for js in levels[1:]:
            model[:, js] = model[:, par[js]] @ local[:, js]
        return model

    return {"vkxform": lambda: gpu.local_to_model(sk, local), "numpy": numpy_levels}, "numpy"


def _spherical(gpu, n, rng):
    p = rng.normal(size=(n, 3)).astype(np.float32)

    def numpy_spherical():
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        r = np.sqrt(x * x + y * y + z * z)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.stack([r, np.arccos(z / r), np.arctan2(y, x)], axis=1)

    return {"vkxform": lambda: gpu.cartesian_to_spherical(p), "numpy": numpy_spherical}, "numpy"


#: Every case: its builder (gpu, items, rng) -> (contenders, reference).
CASES = {
    "affine": _affine,
    "rotate_one": _rotate_one,
    "rotate_each": _rotate_each,
    "slerp_pairs": _slerp_pairs,
    "tracks": _tracks,
    "skinning": _skinning,
    "hierarchy": _hierarchy,
    "spherical": _spherical,
}


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _blas() -> str:
    try:
        info = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return f"{info.get('name')} {info.get('version', '')}".strip()
    except Exception:  # noqa: BLE001 (older numpy)
        return "unknown"


def run(
    sizes: Sequence[int] = (1_000, 100_000, 4_000_000),
    runs: int = 5,
    cases: Optional[Sequence[str]] = None,
    device: Optional[str] = None,
    out: Any = sys.stdout,
) -> Dict[str, Any]:
    """Runs the benchmark; returns every median and speed-up (and prints the table)."""
    load = os.getloadavg()
    gpu = vkxform.Gpu(device=device)
    rng = np.random.default_rng(42)
    names = list(cases or CASES)
    results: Dict[str, Dict[str, Any]] = {}
    for size in sizes:
        built = {name: CASES[name](gpu, size, rng) for name in names}
        for contenders, _ in built.values():  # warm up: pipelines, page faults
            for f in contenders.values():
                f()
        samples: Dict[Tuple[str, str], List[float]] = {}
        for _ in range(runs):
            for name, (contenders, _) in built.items():
                for who, f in contenders.items():
                    t0 = time.perf_counter()
                    f()
                    samples.setdefault((name, who), []).append(time.perf_counter() - t0)
        for name, (contenders, ref) in built.items():
            med = {who: statistics.median(samples[(name, who)]) for who in contenders}
            rows = [
                {
                    "contender": who,
                    "median_ms": 1e3 * med[who],
                    "min_ms": 1e3 * min(samples[(name, who)]),
                    "max_ms": 1e3 * max(samples[(name, who)]),
                    "mitems_per_s": size / med[who] / 1e6,
                    "speedup": med[ref] / med[who],
                }
                for who in contenders
            ]
            results.setdefault(name, {"reference": ref, "sizes": {}})["sizes"][str(size)] = rows
        del built
    report = {
        "device": gpu.device["name"],
        "driver": gpu.device.get("driver_info"),
        "cpu": _cpu_name(),
        "cores": os.cpu_count(),
        "numpy": np.__version__,
        "blas": _blas(),
        "python": platform.python_version(),
        "runs": runs,
        "sizes": list(sizes),
        "load_before": load[0],
        "load_after": os.getloadavg()[0],
        "cases": results,
        "targets": {},
    }
    largest = str(max(sizes))
    for name, (ref, target) in TARGETS.items():
        if name not in results:
            continue
        rows = {r["contender"]: r for r in results[name]["sizes"][largest]}
        refs = [k for k in rows if k == ref or k.startswith(ref + "_blas")]
        best = min(refs, key=lambda k: rows[k]["median_ms"])
        ratio = rows[best]["median_ms"] / rows["vkxform"]["median_ms"]
        report["targets"][name] = {"vs": best, "target": target, "ratio": ratio, "met": ratio >= target, "items": int(largest)}
    _print(report, out)
    return report


def _print(report: Dict[str, Any], out: Any) -> None:
    import scipy

    print(f"device: {report['device']} ({report['driver']})", file=out)
    print(
        f"cpu:    {report['cpu']} ({report['cores']} threads); numpy {report['numpy']} ({report['blas']}), "
        f"scipy {scipy.__version__}, python {report['python']}; {report['runs']} interleaved runs, medians; "
        f"load average {report['load_before']:.1f} at the start, {report['load_after']:.1f} at the end"
        + (" (a shared machine: other work ran meanwhile)" if report["load_before"] > 1.5 else ""),
        file=out,
    )
    print(file=out)
    print("| case | items | contender | median ms | range ms | M items/s | speed-up |", file=out)
    print("|---|---|---|---|---|---|---|", file=out)
    for name, c in report["cases"].items():
        for size, rows in c["sizes"].items():
            for r in rows:
                print(
                    f"| {name} | {int(size):,} | {r['contender']} | {r['median_ms']:.3f} | "
                    f"{r['min_ms']:.2f}-{r['max_ms']:.2f} | {r['mitems_per_s']:.2f} | {r['speedup']:.2f}x vs {c['reference']} |",
                    file=out,
                )
    print(file=out)
    for name, t in report["targets"].items():
        mark = "met" if t["met"] else "NOT met"
        print(f"target {name} at {t['items']:,}: {t['ratio']:.1f}x vs {t['vs']} (target {t['target']:.0f}x): {mark}", file=out)


def _size(s: str) -> int:
    return int(float(s))


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vkxform.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e3,1e5,4e6", help="items per call, comma-separated (default 1e3,1e5,4e6)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--cases", default=None, help=f"comma-separated, of {', '.join(CASES)} (default: all)")
    ap.add_argument("--device", default=None)
    ap.add_argument("--json", default=None, help="also write the results to this file")
    a = ap.parse_args(argv)
    if a.runs < 1:
        ap.error("--runs must be at least 1")
    cases = a.cases.split(",") if a.cases else None
    for c in cases or []:
        if c not in CASES:
            ap.error(f"unknown case {c!r}: expected one of {', '.join(CASES)}")
    report = run([_size(s) for s in a.sizes.split(",")], a.runs, cases, a.device)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
