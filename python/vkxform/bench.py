"""vkxform against numpy and scipy, in one process, interleaved: ``python -m vkxform.bench``.

Every run times each contender of each case once, in turn, so load from elsewhere on the
machine slows them alike; the medians over the runs are compared. Contenders:

- affine: ``gpu.transform_points(M, p)`` against numpy's ``p @ R.T + t`` in float32 and float64
  (and vkxform given float64, which it converts once);
- one rotation: ``gpu.rotate_vectors(r, v)`` against ``Rotation.apply`` with one rotation;
- one rotation per vector: ``gpu.rotate_vectors_each(qs, v)`` against ``Rotation.apply`` of a
  stack (the ``Rotation`` built beforehand, as a user holds it);
- SLERP pairs: ``gpu.slerp_each(a, b, t)`` against one ``scipy Slerp`` per pair (scipy's
  ``Slerp`` takes one trajectory), timed on a subset and compared per pair;
- tracks: ``gpu.sample_tracks`` (and uploaded ``GpuTracks``) against one ``Slerp`` per track
  (built beforehand) evaluated at every sample time (clamped to the track's range).

Targets (lavapipe, this repository's CI machine): affine >= 2x numpy float32, per-vector
rotation >= 5x scipy, SLERP pairs >= 20x scipy, track sampling >= 20x scipy.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from typing import Callable, Dict, List, Tuple

import numpy as np

import vkxform

TARGETS = {
    "affine": ("numpy_f32", 2.0),
    "rotate_each": ("scipy", 5.0),
    "slerp_pairs": ("scipy", 20.0),
    "tracks": ("scipy", 20.0),
}


def _cases(gpu: vkxform.Gpu, n: int, pairs_scipy: int, ntracks: int, nkeys: int, nsamples: int):
    from scipy.spatial.transform import Rotation, Slerp

    rng = np.random.default_rng(42)
    cases: List[Tuple[str, int, Dict[str, Tuple[Callable[[], object], int]], str]] = []

    p32 = rng.uniform(-100, 100, size=(n, 3)).astype(np.float32)
    p64 = p32.astype(np.float64)
    m = np.eye(4)
    m[:3, :3] = Rotation.random(random_state=1).as_matrix() * 1.5
    m[:3, 3] = (1.0, -2.0, 3.0)
    r32, t32 = m[:3, :3].astype(np.float32), m[:3, 3].astype(np.float32)
    r64, t64 = m[:3, :3], m[:3, 3]
    out = np.empty_like(p32)
    one_thread = _blas_one_thread()

    def numpy_f32_1t():
        with one_thread():
            return p32 @ r32.T + t32

    def numpy_f64_1t():
        with one_thread():
            return p64 @ r64.T + t64

    cases.append(
        (
            "affine",
            n,
            {
                "vkxform": (lambda: gpu.transform_points(m, p32), n),
                "vkxform_out": (lambda: gpu.transform_points(m, p32, out=out), n),
                "vkxform_f64_in": (lambda: gpu.transform_points(m, p64), n),
                "numpy_f32": (lambda: p32 @ r32.T + t32, n),
                "numpy_f32_blas1t": (numpy_f32_1t, n),
                "numpy_f64": (lambda: p64 @ r64.T + t64, n),
                "numpy_f64_blas1t": (numpy_f64_1t, n),
            },
            "numpy_f32",
        )
    )

    rot = Rotation.random(random_state=2)
    cases.append(
        (
            "rotate_one",
            n,
            {
                "vkxform": (lambda: gpu.rotate_vectors(rot, p32), n),
                "scipy": (lambda: rot.apply(p32), n),
            },
            "scipy",
        )
    )

    qs = Rotation.random(n, random_state=3).as_quat().astype(np.float32)
    stack = Rotation.from_quat(qs)
    cases.append(
        (
            "rotate_each",
            n,
            {
                "vkxform": (lambda: gpu.rotate_vectors_each(qs, p32), n),
                "scipy": (lambda: stack.apply(p32), n),
            },
            "scipy",
        )
    )

    a = Rotation.random(n, random_state=4).as_quat().astype(np.float32)
    b = Rotation.random(n, random_state=5).as_quat().astype(np.float32)
    t = rng.uniform(0, 1, size=n).astype(np.float32)
    k = pairs_scipy
    pair_rots = [Rotation.from_quat(np.stack([a[i], b[i]]).astype(np.float64)) for i in range(k)]
    tk = t[:k].astype(np.float64)

    def scipy_pairs():
        return [Slerp([0.0, 1.0], pair_rots[i])(tk[i]) for i in range(k)]

    cases.append(
        (
            "slerp_pairs",
            n,
            {
                "vkxform": (lambda: gpu.slerp_each(a, b, t), n),
                "scipy": (scipy_pairs, k),
            },
            "scipy",
        )
    )

    times = np.linspace(0.0, 10.0, nkeys).astype(np.float32)
    keys = Rotation.random(ntracks * nkeys, random_state=6).as_quat().reshape(ntracks, nkeys, 4).astype(np.float32)
    tracks = vkxform.RotationTracks.from_arrays(times, keys)
    uploaded = gpu.upload_tracks(tracks)
    sample_t = rng.uniform(-1.0, 11.0, size=nsamples).astype(np.float32)
    slerps = [Slerp(times.astype(np.float64), Rotation.from_quat(keys[i].astype(np.float64))) for i in range(ntracks)]
    clamped = np.clip(sample_t, times[0], times[-1]).astype(np.float64)
    total = ntracks * nsamples

    def scipy_tracks():
        return [s(clamped) for s in slerps]

    cases.append(
        (
            "tracks",
            total,
            {
                "vkxform": (lambda: gpu.sample_tracks(tracks, sample_t), total),
                "vkxform_uploaded": (lambda: gpu.sample_tracks(uploaded, sample_t), total),
                "scipy": (scipy_tracks, total),
            },
            "scipy",
        )
    )
    return cases


def run(
    n: int = 4_000_000,
    runs: int = 5,
    pairs_scipy: int = 2_000,
    ntracks: int = 1_000,
    nkeys: int = 1_000,
    nsamples: int = 1_000,
    device=None,
    out=sys.stdout,
) -> Dict[str, object]:
    """Runs the benchmark; returns the medians (ms per item count) and ratios."""
    load = os.getloadavg()
    gpu = vkxform.Gpu(device=device)
    cases = _cases(gpu, n, pairs_scipy, ntracks, nkeys, nsamples)
    for _, _, contenders, _ in cases:  # warm up: pipelines, page faults
        for f, _ in contenders.values():
            f()
    samples: Dict[Tuple[str, str], List[float]] = {}
    for _ in range(runs):
        for name, _, contenders, _ in cases:
            for who, (f, _) in contenders.items():
                t0 = time.perf_counter()
                f()
                samples.setdefault((name, who), []).append(time.perf_counter() - t0)
    results = {}
    for name, items, contenders, ref in cases:
        per_item = {}
        for who, (_, count) in contenders.items():
            med = statistics.median(samples[(name, who)])
            per_item[who] = med / count
        rows = []
        for who, (_, count) in contenders.items():
            s = samples[(name, who)]
            rows.append(
                {
                    "contender": who,
                    "items": count,
                    "median_ms": 1e3 * statistics.median(s),
                    "min_ms": 1e3 * min(s),
                    "max_ms": 1e3 * max(s),
                    "mitems_per_s": count / statistics.median(s) / 1e6,
                    "speedup_vs_" + ref: per_item[ref] / per_item[who],
                }
            )
        results[name] = {"items": items, "reference": ref, "rows": rows}
    report = {
        "device": gpu.device["name"],
        "driver": gpu.device.get("driver_info"),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "numpy": np.__version__,
        "blas": _blas(),
        "python": platform.python_version(),
        "runs": runs,
        "load_before": load[0],
        "cases": results,
        "targets": {},
    }
    for name, (ref, target) in TARGETS.items():
        rows = {r["contender"]: r for r in results[name]["rows"]}
        # Against the fastest variant of the reference (numpy on 1 or all BLAS threads).
        refs = [k for k in rows if k == ref or k.startswith(ref + "_blas")]
        best = min(refs, key=lambda k: rows[k]["median_ms"] / rows[k]["items"])
        ratio = rows["vkxform"]["speedup_vs_" + ref] / rows[best]["speedup_vs_" + ref]
        report["targets"][name] = {"vs": best, "target": target, "ratio": ratio, "met": ratio >= target}
    _print(report, out)
    return report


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


def _blas() -> str:
    try:
        info = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return f"{info.get('name')} {info.get('version', '')}".strip()
    except Exception:  # noqa: BLE001 (older numpy)
        return "unknown"


def _print(report, out) -> None:
    import scipy

    print(f"device: {report['device']} ({report['driver']})", file=out)
    print(
        f"cpu:    {report['cpu']} ({report['cores']} threads); numpy {report['numpy']} ({report['blas']}), "
        f"scipy {scipy.__version__}, "
        f"python {report['python']}; {report['runs']} interleaved runs, medians; load average "
        f"{report['load_before']:.1f} at the start",
        file=out,
    )
    print(file=out)
    print("| case | contender | items | median ms | range ms | M items/s | speed-up |", file=out)
    print("|---|---|---|---|---|---|---|", file=out)
    for name, c in report["cases"].items():
        for r in c["rows"]:
            ratio = r["speedup_vs_" + c["reference"]]
            print(
                f"| {name} | {r['contender']} | {r['items']} | {r['median_ms']:.2f} | "
                f"{r['min_ms']:.1f}-{r['max_ms']:.1f} | {r['mitems_per_s']:.1f} | {ratio:.2f}x vs {c['reference']} |",
                file=out,
            )
    print(file=out)
    for name, t in report["targets"].items():
        mark = "met" if t["met"] else "NOT met"
        print(f"target {name}: {t['ratio']:.1f}x vs {t['vs']} (target {t['target']:.0f}x): {mark}", file=out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vkxform.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4_000_000, help="points, vectors and pairs (default 4M)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--pairs-scipy", type=int, default=2_000, help="pairs timed with scipy (per-pair cost)")
    ap.add_argument("--tracks", type=int, default=1_000)
    ap.add_argument("--keys", type=int, default=1_000)
    ap.add_argument("--samples", type=int, default=1_000, help="sample times per track")
    ap.add_argument("--device", default=None)
    ap.add_argument("--json", default=None, help="also write the results to this file")
    a = ap.parse_args(argv)
    if a.runs < 1:
        ap.error("--runs must be at least 1")
    report = run(a.n, a.runs, a.pairs_scipy, a.tracks, a.keys, a.samples, a.device)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
