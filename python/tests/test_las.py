"""`vkxform apply` on real LAS, LAZ and COPC files, checked with an independent reader.

The files are laspy 2.7.0's test data (`scripts/testdata.sh` fetches them from PyPI into
`~/.cache/vkxform/laspy-2.7.0`, or `$VKXFORM_LAS_DATA`). Every file goes through the
command line with an identity and with a rigid transform, LAS -> LAS, LAS -> LAZ, LAZ -> LAS
and LAZ -> LAZ; laspy (lazrs backend) then reads input and output and checks that every
byte of every point record but X, Y, Z is the same, that the header fields, VLRs and EVLRs
are (but for the bounding box, the offset where a new one was chosen, and the COPC records,
which a transformed file drops), and that x, y, z are numpy's f64 transform of the input
within half a quantum of the output's scale (and f64 rounding).
"""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

# scripts/python.sh installs laspy and lazrs; without them this module fails to import.
import laspy  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(
    os.environ.get(
        "VKXFORM_LAS_DATA",
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vkxform" / "laspy-2.7.0",
    )
)
BIN = Path(os.environ.get("VKXFORM_BIN", ROOT / "target" / "release" / "vkxform"))

RIGID = ["--rotate-axis", "0.2,0.3,1", "--angle", "33", "--translate", "1250.5,-730.25,12.125"]


def rigid_matrix():
    axis = np.array([0.2, 0.3, 1.0])
    axis /= np.linalg.norm(axis)
    a = np.radians(33.0)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)
    m[:3, 3] = (1250.5, -730.25, 12.125)
    return m


def files():
    if not (DATA / ".complete").exists():
        pytest.fail(f"the LAS test files are missing from {DATA}: run scripts/testdata.sh")
    found = sorted(p for p in DATA.iterdir() if p.suffix in (".las", ".laz"))
    assert len(found) >= 21, f"expected laspy's 21 LAS/LAZ files in {DATA}, found {len(found)}"
    return found


def names():
    if not (DATA / ".complete").exists():
        return ["missing-test-data"]
    return sorted(p.name for p in DATA.iterdir() if p.suffix in (".las", ".laz"))


def vlr_list(vlrs):
    """(user id, record id, description, data) of each VLR or EVLR but COPC's and LASzip's."""
    out = []
    for v in vlrs:
        if v.user_id == "copc" or v.user_id == "laszip encoded":
            continue
        out.append((v.user_id, v.record_id, v.description, bytes(v.record_data_bytes())))
    return out


HEADER_FIELDS = [
    "file_source_id",
    "uuid",
    "system_identifier",
    "generating_software",
    "creation_date",
    "point_count",
    "scales",
]


def run_apply(src, dst, transform):
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: build it with `cargo build --release`")
    r = subprocess.run(
        [str(BIN), "apply", str(src), str(dst), "-q", *transform],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    return r


@pytest.mark.parametrize("out_ext", [".las", ".laz"])
@pytest.mark.parametrize("kind", ["identity", "rigid"])
@pytest.mark.parametrize("name", names())
def test_real_file_round_trip(tmp_path, name, kind, out_ext):
    assert name in [p.name for p in files()]
    src = DATA / name
    dst = tmp_path / (Path(name).stem.replace(".copc", "") + out_ext)
    m = np.eye(4) if kind == "identity" else rigid_matrix()
    transform = ["--translate", "0,0,0"] if kind == "identity" else RIGID
    r = run_apply(src, dst, transform)

    a = laspy.read(src)
    b = laspy.read(dst)
    ha, hb = a.header, b.header
    assert hb.version == ha.version
    assert hb.point_format.id == ha.point_format.id
    assert hb.point_format.num_extra_bytes == ha.point_format.num_extra_bytes
    for f in HEADER_FIELDS:
        va, vb = getattr(ha, f), getattr(hb, f)
        assert np.all(va == vb), (f, va, vb)
    assert list(hb.number_of_points_by_return) == list(ha.number_of_points_by_return)
    assert hb.global_encoding.value == ha.global_encoding.value
    assert vlr_list(hb.vlrs) == vlr_list(ha.vlrs)
    assert vlr_list(getattr(b, "evlrs", None) or []) == vlr_list(getattr(a, "evlrs", None) or [])
    assert not any(v.user_id == "copc" for v in hb.vlrs)
    if "copc" in name:
        assert "COPC" in r.stderr
    changed = not np.array_equal(ha.offsets, hb.offsets)
    if kind == "identity":
        assert not changed
    if changed:
        assert "new LAS offset" in r.stderr

    # Every byte of every record but X, Y, Z.
    ra, rb = a.points.array.copy(), b.points.array.copy()
    assert ra.dtype == rb.dtype
    for f in ("X", "Y", "Z"):
        ra[f] = 0
        rb[f] = 0
    assert ra.tobytes() == rb.tobytes()

    # x, y, z: numpy's f64 transform within half a quantum.
    p = np.stack([np.asarray(a.x), np.asarray(a.y), np.asarray(a.z)], axis=1).astype(np.float64)
    want = p @ m[:3, :3].T + m[:3, 3]
    got = np.stack([np.asarray(b.x), np.asarray(b.y), np.asarray(b.z)], axis=1)
    err = np.abs(got - want)
    if len(p):
        tol = np.asarray(hb.scales) / 2 + 1e-12 * (1 + np.abs(want).max())
        assert np.all(err <= tol), (err.max(axis=0), (err - tol).max(axis=0))
        # The header's box is the box of the written points.
        assert np.allclose(hb.mins, got.min(axis=0), rtol=0, atol=1e-9 * (1 + np.abs(got).max()))
        assert np.allclose(hb.maxs, got.max(axis=0), rtol=0, atol=1e-9 * (1 + np.abs(got).max()))
    if kind == "identity":
        assert np.array_equal(
            np.stack([a.X, a.Y, a.Z]), np.stack([b.X, b.Y, b.Z])
        ), "identity changed the stored integers"


def test_laz_round_trip_through_las_keeps_every_byte(tmp_path):
    """LAZ -> LAS -> LAZ -> LAS with an identity: the two LAS files are the same bytes."""
    src = DATA / "autzen_trim.laz"
    files()
    run_apply(src, tmp_path / "a.las", ["--translate", "0,0,0"])
    run_apply(tmp_path / "a.las", tmp_path / "b.laz", ["--translate", "0,0,0"])
    run_apply(tmp_path / "b.laz", tmp_path / "c.las", ["--translate", "0,0,0"])
    assert (tmp_path / "a.las").read_bytes() == (tmp_path / "c.las").read_bytes()
    assert len(laspy.read(tmp_path / "b.laz").points) == 110_000


def apply_raw(src, dst, transform):
    return subprocess.run(
        [str(BIN), "apply", str(src), str(dst), "-q", *transform], capture_output=True, text=True, timeout=300
    )


def test_las_1_4_counts_that_disagree(tmp_path):
    """LAS 1.4 headers whose counts disagree are refused, naming the field and the value, and
    leave nothing at OUT; a legacy count alone is written consistently, and laspy reads it."""
    files()
    src = (DATA / "test1_4.las").read_bytes()
    assert src[25] == 4
    n = int.from_bytes(src[247:255], "little")
    cases = {
        # One EVLR said to start at byte 0.
        "evlr.las": (235, (0).to_bytes(8, "little") + (1).to_bytes(4, "little"), "235", "found 0"),
        # A 64-bit count of 2^40 beside the legacy count.
        "count.las": (247, (2**40).to_bytes(8, "little"), "247", str(2**40)),
    }
    for name, (at, value, offset, found) in cases.items():
        b = bytearray(src)
        b[at : at + len(value)] = value
        if name == "count.las":
            b[107:111] = n.to_bytes(4, "little")
        (tmp_path / name).write_bytes(bytes(b))
        for ext in (".las", ".laz"):
            out = tmp_path / ("out" + ext)
            r = apply_raw(tmp_path / name, out, ["--translate", "1,0,0"])
            assert r.returncode == 1, r.stderr
            assert name in r.stderr and offset in r.stderr and found in r.stderr, r.stderr
            assert not out.exists()
    # The 64-bit count left 0 beside a legacy count: read, and written in both.
    b = bytearray(src)
    b[107:111] = n.to_bytes(4, "little")
    b[247:255] = bytes(8)
    (tmp_path / "legacy.las").write_bytes(bytes(b))
    for ext in (".las", ".laz"):
        out = tmp_path / ("legacy-out" + ext)
        run_apply(tmp_path / "legacy.las", out, ["--translate", "1,0,0"])
        assert laspy.read(out).header.point_count == n


def test_laz_point_count_lowered_is_an_error(tmp_path):
    """simple.laz (1065 points) with its count lowered to 1064 or 0, or raised: an error
    naming the file and a byte offset, nothing at OUT."""
    files()
    src = (DATA / "simple.laz").read_bytes()
    assert int.from_bytes(src[107:111], "little") == 1065
    for n in (1064, 0, 1066):
        b = bytearray(src)
        b[107:111] = n.to_bytes(4, "little")
        name = f"simple-{n}.laz"
        (tmp_path / name).write_bytes(bytes(b))
        out = tmp_path / "out.las"
        r = apply_raw(tmp_path / name, out, ["--translate", "1,0,0"])
        assert r.returncode == 1, (n, r.stderr)
        assert name in r.stderr and "byte offset" in r.stderr, r.stderr
        assert not out.exists()


def test_zeroed_box_is_transformed_exactly(tmp_path):
    """autzen_trim.laz with its header box zeroed: every X, Y, Z is the integer nearest to
    numpy's f64 transform, and the written box is the points' own."""
    files()
    a = laspy.read(DATA / "autzen_trim.laz")
    raw = bytearray((DATA / "autzen_trim.laz").read_bytes())
    raw[179 : 179 + 48] = bytes(48)
    src = tmp_path / "zeroed.laz"
    src.write_bytes(bytes(raw))
    o = np.asarray(a.header.offsets)
    m = rigid_matrix()
    # About the file's offset, so that the old offset still fits.
    m[:3, 3] = o + np.array([12.5, -7.25, 1.0]) - m[:3, :3] @ o
    # --matrix takes the rows of M (p' = M p), as numpy holds it.
    rows = ",".join(repr(float(v)) for v in m.reshape(-1))
    for ext in (".las", ".laz"):
        dst = tmp_path / ("out" + ext)
        run_apply(src, dst, ["--matrix", rows])
        b = laspy.read(dst)
        p = np.stack([np.asarray(a.x), np.asarray(a.y), np.asarray(a.z)], axis=1)
        want = p @ m[:3, :3].T + m[:3, 3]
        s, ob = np.asarray(b.header.scales), np.asarray(b.header.offsets)
        nearest = np.round((want - ob) / s)
        got = np.stack([b.X, b.Y, b.Z], axis=1)
        assert np.array_equal(got, nearest), int((got != nearest).sum())
        xyz = got * s + ob
        assert np.array_equal(b.header.mins, xyz.min(axis=0))
        assert np.array_equal(b.header.maxs, xyz.max(axis=0))
