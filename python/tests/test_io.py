"""vkxform.io: read and write PLY, NPY, xyz32, LAS and LAZ as numpy arrays (laspy reads what
is written and checks every field), and transform_file against numpy."""

import os
from pathlib import Path

import laspy
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import vkxform

DATA = Path(
    os.environ.get(
        "VKXFORM_LAS_DATA",
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vkxform" / "laspy-2.7.0",
    )
)
LAS_FILES = sorted(p.name for p in DATA.glob("*.la[sz]")) if DATA.is_dir() else []


def laspy_xyz(f):
    return np.stack([f.x, f.y, f.z], axis=1)


@pytest.mark.parametrize("name", LAS_FILES or ["missing"])
def test_las_read_and_write_keep_every_field(tmp_path, name):
    path = DATA / name
    if not path.exists():
        pytest.fail(f"no LAS test data in {DATA}: run scripts/testdata.sh")
    cloud = vkxform.io.read(path)
    ref = laspy.read(path)
    assert cloud.xyz.dtype == np.float64 and np.array_equal(cloud.xyz, laspy_xyz(ref))
    assert cloud.header["point_format"] == ref.header.point_format.id
    assert cloud.header["version"] == (ref.header.version.major, ref.header.version.minor)
    # The LASzip VLR is the codec's, and a COPC index no longer holds once written as LAS.
    kept = [(v.user_id, v.record_id) for v in ref.header.vlrs if v.user_id not in ("laszip encoded", "copc")]
    assert [(v["user_id"], v["record_id"]) for v in cloud.header["vlrs"]] == kept
    for dim in ref.point_format.dimension_names:
        if dim in ("X", "Y", "Z") or dim not in cloud.fields:
            continue
        assert np.array_equal(np.asarray(ref[dim], np.float64), np.asarray(cloud.fields[dim], np.float64)), dim
    for ext in (".las", ".laz"):
        out = tmp_path / f"out{ext}"
        vkxform.io.write(out, cloud)
        back = laspy.read(out)
        assert np.array_equal(back.points.array, ref.points.array), ext
        assert back.header.point_format.id == ref.header.point_format.id
        assert np.array_equal(back.header.scales, ref.header.scales) and np.array_equal(back.header.offsets, ref.header.offsets)
        again = vkxform.io.read(out)
        assert [(v["user_id"], v["record_id"], v["data"]) for v in again.header["vlrs"]] == [
            (v["user_id"], v["record_id"], v["data"]) for v in cloud.header["vlrs"]
        ]
        assert again.header["_trailer"] == cloud.header["_trailer"]
    if path.suffix == ".las" and "1_3" not in name and name != "test1_4.las":
        # Files whose header agrees with their points come back byte for byte.
        vkxform.io.write(tmp_path / "same.las", cloud)
        assert (tmp_path / "same.las").read_bytes() == path.read_bytes()


def test_las_moved_points_and_new_files(tmp_path, rng):
    cloud = vkxform.io.read(DATA / "simple.las")
    ref = laspy.read(DATA / "simple.las")
    cloud.xyz = cloud.xyz @ Rotation.from_euler("z", 0.4).as_matrix().T + [4e6, -2e5, 7.25]
    vkxform.io.write(tmp_path / "moved.laz", cloud)
    back = laspy.read(tmp_path / "moved.laz")
    scale = np.array(back.header.scales)
    assert (np.abs(laspy_xyz(back) - cloud.xyz) <= scale / 2 + 1e-9).all()
    assert np.array_equal(back.intensity, ref.intensity) and np.array_equal(back.classification, ref.classification)
    assert np.allclose(back.header.mins, laspy_xyz(back).min(axis=0)) and np.allclose(back.header.maxs, laspy_xyz(back).max(axis=0))
    # A new file from points and fields (LAS 1.4, point format 6/7, 1 mm).
    xyz = np.c_[rng.uniform(6e5, 6.01e5, 777), rng.uniform(5e6, 5.001e6, 777), rng.uniform(0, 50, 777)]
    fields = {"intensity": np.arange(777, dtype=np.uint16), "classification": np.full(777, 6, np.uint8), "red": np.arange(777, dtype=np.uint16), "green": np.zeros(777, np.uint16), "blue": np.ones(777, np.uint16)}
    vkxform.io.write(tmp_path / "new.las", xyz, fields)
    new = laspy.read(tmp_path / "new.las")
    assert new.header.point_format.id == 7 and np.abs(laspy_xyz(new) - xyz).max() <= 0.0005 + 1e-9
    assert np.array_equal(new.red, fields["red"]) and (new.classification == 6).all()
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.io.write(tmp_path / "bad.las", np.array([[0, 0, np.nan]]))
    assert e.value.argument == "xyz"


def write_ply(path, encoding, v, extra, faces):
    n = len(v)
    head = f"ply\nformat {encoding} 1.0\ncomment made by a test\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty double quality\nelement face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    if encoding == "ascii":
        lines = [f"{a!r} {b!r} {c!r} {r} {float(q)!r}" for (a, b, c), r, q in zip(v.astype(np.float64).tolist(), extra["red"], extra["quality"])]
        lines += [f"{len(f)} " + " ".join(map(str, f)) for f in faces]
        data = head.encode() + ("\n".join(lines) + "\n").encode()
    else:
        e = "<" if "little" in encoding else ">"
        rec = np.empty(n, [("x", e + "f4"), ("y", e + "f4"), ("z", e + "f4"), ("red", "u1"), ("quality", e + "f8")])
        rec["x"], rec["y"], rec["z"] = v.T
        rec["red"], rec["quality"] = extra["red"], extra["quality"]
        body = bytearray(rec.tobytes())
        for f in faces:
            body += np.uint8(len(f)).tobytes() + np.asarray(f, e + "i4").tobytes()
        data = head.encode() + bytes(body)
    path.write_bytes(data)
    return data


@pytest.mark.parametrize("encoding", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("mixed", [False, True])
def test_ply_round_trip(tmp_path, rng, encoding, mixed):
    n = 101
    v = rng.normal(size=(n, 3)).astype(np.float32)
    extra = {"red": rng.integers(0, 256, n).astype(np.uint8), "quality": rng.normal(size=n)}
    faces = [list(rng.integers(0, n, 4 if mixed and k % 3 == 0 else 3)) for k in range(40)]
    data = write_ply(tmp_path / "in.ply", encoding, v, extra, faces)
    cloud = vkxform.io.read(tmp_path / "in.ply")
    assert cloud.xyz.dtype == np.float32 and np.array_equal(cloud.xyz, v)
    assert np.array_equal(cloud.fields["red"], extra["red"]) and np.array_equal(cloud.fields["quality"], extra["quality"])
    got = cloud.elements["face"]["vertex_indices"]
    assert [list(map(int, f)) for f in got] == [list(map(int, f)) for f in faces]
    vkxform.io.write(tmp_path / "out.ply", cloud)
    if encoding != "ascii":
        assert (tmp_path / "out.ply").read_bytes() == data
    again = vkxform.io.read(tmp_path / "out.ply")
    assert np.array_equal(again.xyz, v) and np.array_equal(again.fields["quality"], extra["quality"])
    # A changed cloud (new field, fewer vertices) gets a new header.
    cloud2 = vkxform.io.PointCloud(v[:10].astype(np.float64), {"label": np.arange(10, dtype=np.int32)})
    vkxform.io.write(tmp_path / "new.ply", cloud2)
    back = vkxform.io.read(tmp_path / "new.ply")
    assert back.xyz.dtype == np.float64 and np.array_equal(back.fields["label"], np.arange(10))


def test_npy_and_xyz32(tmp_path, rng):
    p = rng.normal(size=(500, 3))
    for arr in (p, p.astype(np.float32), np.asfortranarray(p)):
        np.save(tmp_path / "a.npy", arr)
        c = vkxform.io.read(tmp_path / "a.npy")
        assert c.xyz.dtype == arr.dtype and np.array_equal(c.xyz, arr)
        vkxform.io.write(tmp_path / "b.npy", c)
        assert (tmp_path / "b.npy").read_bytes() == (tmp_path / "a.npy").read_bytes()
    vkxform.io.write(tmp_path / "a.xyz32", p)
    assert np.array_equal(vkxform.io.read(tmp_path / "a.xyz32").xyz, p.astype(np.float32))
    with pytest.raises(vkxform.FileFormatError):
        (tmp_path / "bad.xyz32").write_bytes(b"\0" * 13)
        vkxform.io.read(tmp_path / "bad.xyz32")
    with pytest.raises(vkxform.FileFormatError):
        vkxform.io.read(tmp_path / "a.txt")


def test_transform_file_does_what_apply_does(gpu, tmp_path, rng):
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", [0.1, -0.2, 0.3]).as_matrix()
    m[:3, 3] = (-600_000.0, 12.5, 3.0)
    # LAS: f64 path, every other field kept.
    info = vkxform.io.transform_file(DATA / "simple.las", tmp_path / "t.laz", m, gpu=gpu)
    assert info["format"] == "laz" and info["points"] == 1065
    ref = laspy.read(DATA / "simple.las")
    out = laspy.read(tmp_path / "t.laz")
    want = laspy_xyz(ref) @ m[:3, :3].T + m[:3, 3]
    assert (np.abs(laspy_xyz(out) - want) <= np.array(out.header.scales) / 2 + 1e-7).all()
    assert np.array_equal(out.intensity, ref.intensity)
    # A double PLY through the f64 path; a mirror re-winds the faces.
    v = rng.normal(size=(50, 3)) * 10 + [6e5, 5e6, 0]
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    vkxform.io.write(tmp_path / "d.ply", vkxform.io.PointCloud(v, elements={"face": {"vertex_indices": faces}}))
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    info = vkxform.io.transform_file(tmp_path / "d.ply", tmp_path / "e.ply", mirror, gpu=gpu)
    assert info["faces_reversed"] == 2
    e = vkxform.io.read(tmp_path / "e.ply")
    assert e.xyz.dtype == np.float64 and np.abs(e.xyz - v * [-1, 1, 1]).max() == 0
    assert np.array_equal(np.asarray(e.elements["face"]["vertex_indices"]), faces[:, ::-1])
    # float32 NPY on the device; coordinate conversions.
    p = rng.normal(size=(1000, 3)).astype(np.float32)
    np.save(tmp_path / "p.npy", p)
    vkxform.io.transform_file(tmp_path / "p.npy", tmp_path / "s.npy", None, to_coords="spherical", gpu=gpu)
    s = np.load(tmp_path / "s.npy")
    assert np.abs(s[:, 0] - np.linalg.norm(p.astype(np.float64), axis=1)).max() < 1e-5
    with pytest.raises(vkxform.InvalidInputError) as err:
        vkxform.io.transform_file(tmp_path / "p.npy", tmp_path / "x.npy", np.ones((4, 4)), gpu=gpu)
    assert err.value.argument == "matrix"
    with pytest.raises(FileNotFoundError):
        vkxform.io.transform_file(tmp_path / "nothing.npy", tmp_path / "x.npy", m, gpu=gpu)
    assert not (tmp_path / "x.npy").exists()
