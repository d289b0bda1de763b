"""`vkxform apply` on a multi-million-point LAS and LAZ file against laspy + numpy doing the
same job (read, transform in f64, write), in one run.

Run through the Python environment: `scripts/python.sh las-bench [--points N] [--repeat R]`.
The input is laspy's autzen_trim.laz (110,000 real points, point format 3) tiled side by
side until it holds N points (default 5,000,000), written once as LAS and as LAZ (by laspy
with its lazrs backend) into ~/.cache/vkxform/las-bench. The job is a rigid transform about
the tile's centre (30 degrees about z, then a shift), so that the old offset still fits and
both sides write the same offset:

* vkxform: `target/release/vkxform apply IN OUT --matrix ...`, timed from start to exit
  (process start, device set-up, read, f64 path, write);
* laspy + numpy: `laspy.read`, `p @ R.T + t` on the f64 x, y, z, assignment back (laspy
  re-quantises), `write`; LAZ through lazrs (`LazrsParallel`, all cores).

The runs of the two alternate (each round starts with the other), and the median and best of
R runs of each are printed as a Markdown table, in million points per second of the whole job.
"""

import argparse
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

import laspy
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(os.environ.get("VKXFORM_BIN", ROOT / "target" / "release" / "vkxform"))
CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vkxform"
DATA = Path(os.environ.get("VKXFORM_LAS_DATA", CACHE / "laspy-2.7.0"))


def make_inputs(points, folder):
    """The tiled file as LAS and LAZ (built once per point count)."""
    las_path = folder / f"tiled-{points}.las"
    laz_path = folder / f"tiled-{points}.laz"
    if las_path.exists() and laz_path.exists():
        return las_path, laz_path
    folder.mkdir(parents=True, exist_ok=True)
    src = laspy.read(DATA / "autzen_trim.laz")
    rec = src.points.array
    n = len(rec)
    tiles = -(-points // n)
    side = int(np.ceil(np.sqrt(tiles)))
    span_x = int(rec["X"].max() - rec["X"].min()) + 1
    span_y = int(rec["Y"].max() - rec["Y"].min()) + 1
    parts = []
    for t in range(tiles):
        r = rec.copy()
        r["X"] += (t % side) * span_x
        r["Y"] += (t // side) * span_y
        parts.append(r)
    allrec = np.concatenate(parts)[:points]
    header = laspy.LasHeader(point_format=src.header.point_format, version=src.header.version)
    header.scales = src.header.scales
    header.offsets = src.header.offsets
    out = laspy.LasData(header)
    out.points = laspy.ScaleAwarePointRecord(allrec, src.header.point_format, header.scales, header.offsets)
    out.update_header()
    out.write(las_path)
    out.write(laz_path, laz_backend=laspy.LazBackend.LazrsParallel)
    return las_path, laz_path


def rigid(centre):
    """30 degrees about z about `centre`, then a shift: (4x4, as numpy's M @ p)."""
    a = np.radians(30.0)
    r = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = centre - r @ centre + np.array([12.5, -7.25, 1.0])
    return m


def run_vkxform(src, dst, m):
    """Seconds from start to exit, and the streaming part the summary line reports (after
    the device's start-up)."""
    # --matrix takes the rows of M (p' = M p), as numpy holds it.
    rows = ",".join(repr(float(v)) for v in m.reshape(-1))
    t = time.perf_counter()
    r = subprocess.run(
        [str(BIN), "apply", "-q", str(src), str(dst), "--matrix", rows], check=True, capture_output=True, text=True
    )
    total = time.perf_counter() - t
    streaming = float(re.search(r" in ([0-9.]+) s", r.stdout).group(1))
    return total, streaming


def run_laspy(src, dst, m):
    t = time.perf_counter()
    las = laspy.read(src, laz_backend=laspy.LazBackend.LazrsParallel) if src.suffix == ".laz" else laspy.read(src)
    p = np.stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)], axis=1)
    q = p @ m[:3, :3].T + m[:3, 3]
    las.x = q[:, 0]
    las.y = q[:, 1]
    las.z = q[:, 2]
    if dst.suffix == ".laz":
        las.write(dst, laz_backend=laspy.LazBackend.LazrsParallel)
    else:
        las.write(dst)
    t = time.perf_counter() - t
    return t, t


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=5_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    if not BIN.exists():
        sys.exit(f"{BIN} is missing: cargo build --release")
    folder = CACHE / "las-bench"
    t = time.perf_counter()
    las_in, laz_in = make_inputs(args.points, folder)
    print(f"inputs ready in {time.perf_counter() - t:.1f} s: {las_in} ({las_in.stat().st_size / 1e6:.0f} MB), "
          f"{laz_in} ({laz_in.stat().st_size / 1e6:.0f} MB)", file=sys.stderr)
    h = laspy.open(las_in).header
    n = h.point_count
    centre = (np.asarray(h.mins) + np.asarray(h.maxs)) / 2
    m = rigid(centre)
    rows = []
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    for kind, src in [("LAS", las_in), ("LAZ", laz_in)]:
        tools = [("vkxform apply", run_vkxform), ("laspy + numpy", run_laspy)]
        runs = {who: [] for who, _ in tools}
        # Interleaved, each round starting with the other tool, so that load from elsewhere
        # slows both alike.
        for r in range(args.repeat):
            for who, fn in tools[r % 2 :] + tools[: r % 2]:
                runs[who].append(fn(src, folder / f"out-{who.split()[0]}{src.suffix}", m))
        times = {}
        for who, ts in runs.items():
            total = [a for a, _ in ts]
            times[who] = (float(np.median(total)), float(np.min(total)), float(np.median([b for _, b in ts])))
            out = laspy.read(folder / f"out-{who.split()[0]}{src.suffix}")
            assert len(out.points) == n
        ratio = times["laspy + numpy"][0] / times["vkxform apply"][0]
        for who, (med, best, streaming) in times.items():
            rows.append((kind, who, med, best, streaming, ratio if who.startswith("vkxform") else 1.0))
        # The two outputs agree.
        a = laspy.read(folder / f"out-vkxform{src.suffix}")
        b = laspy.read(folder / f"out-laspy{src.suffix}")
        d = max(float(np.abs(np.asarray(a.x) - np.asarray(b.x)).max()), float(np.abs(np.asarray(a.y) - np.asarray(b.y)).max()))
        print(f"{kind}: largest x/y difference between the two outputs {d:.4f} (scale {h.scales[0]})", file=sys.stderr)
    print(f"\n{n} points, {args.repeat} runs each; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, load average {load:.2f} at the start; laspy {laspy.__version__} "
          f"(lazrs {lazrs_version()}), numpy {np.__version__}\n")
    print("| file | tool | median s | best s | Mpts/s (median) | vs laspy | streaming Mpts/s |")
    print("|------|------|---------:|-------:|----------------:|---------:|-----------------:|")
    for kind, who, med, best, streaming, ratio in rows:
        print(f"| {kind} | {who} | {med:.3f} | {best:.3f} | {n / med / 1e6:.2f} | {ratio:.2f}x | {n / streaming / 1e6:.2f} |")
    print("\nstreaming: vkxform's summary line, the run after the device's start-up (laspy: the whole job)")


def lazrs_version():
    try:
        from importlib.metadata import version

        return version("lazrs")
    except Exception:
        return "?"


if __name__ == "__main__":
    main()
