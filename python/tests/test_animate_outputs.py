"""`vkxform animate --out` as other tools read it: the `.ply` frames with plyfile (the reader
of MeshLab-style binary PLY), the `.glb` with pygltflib, both against the `.npy` of the same
run and against numpy's own linear blend skinning of a two-joint rig written here.

The model: a strip of quads along y, joint 0 at the origin, joint 1 at (0, 1, 0) turning
about z from 0 to 90 degrees over one second (LINEAR); vertices below y = 1 follow joint 0,
above it joint 1, with a blend band around it.
"""

import json
import os
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

# scripts/python.sh installs both; without them this module fails to import.
import plyfile  # noqa: E402
import pygltflib  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("VKXFORM_BIN", ROOT / "target" / "release" / "vkxform"))


def rig():
    """Positions, normals, joints, weights and triangles of the strip."""
    rows = 9
    ys = np.linspace(0.0, 2.0, rows)
    pos = np.array([[x, y, 0.0] for y in ys for x in (-0.25, 0.25)], dtype=np.float32)
    nrm = np.tile(np.array([0.0, 0.0, 1.0], dtype=np.float32), (len(pos), 1))
    w1 = np.clip((pos[:, 1] - 0.75) / 0.5, 0.0, 1.0).astype(np.float32)
    weights = np.stack([1.0 - w1, w1, np.zeros_like(w1), np.zeros_like(w1)], axis=1).astype(np.float32)
    joints = np.tile(np.array([0, 1, 0, 0], dtype=np.uint16), (len(pos), 1))
    tris = []
    for r in range(rows - 1):
        a, b, c, d = 2 * r, 2 * r + 1, 2 * r + 2, 2 * r + 3
        tris += [[a, b, d], [a, d, c]]
    return pos, nrm, joints, weights, np.array(tris, dtype=np.uint16)


def write_glb(path):
    pos, nrm, joints, weights, tris = rig()
    ibm = np.stack([np.eye(4), np.eye(4)]).astype(np.float32)
    ibm[1][:3, 3] = (0.0, -1.0, 0.0)
    times = np.array([0.0, 1.0], dtype=np.float32)
    s = np.sin(np.radians(45.0))
    quats = np.array([[0, 0, 0, 1], [0, 0, s, s]], dtype=np.float32)
    # glTF stores matrices column-major.
    ibm_cols = np.ascontiguousarray(ibm.transpose(0, 2, 1))
    parts = [pos, nrm, joints, weights, tris.reshape(-1), ibm_cols, times, quats]
    blob, views = b"", []
    for p in parts:
        blob += b"\0" * (-len(blob) % 4)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": p.nbytes})
        blob += p.tobytes()
    n = len(pos)
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
         "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
        {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5123, "count": n, "type": "VEC4"},
        {"bufferView": 3, "componentType": 5126, "count": n, "type": "VEC4"},
        {"bufferView": 4, "componentType": 5123, "count": tris.size, "type": "SCALAR"},
        {"bufferView": 5, "componentType": 5126, "count": 2, "type": "MAT4"},
        {"bufferView": 6, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
        {"bufferView": 7, "componentType": 5126, "count": 2, "type": "VEC4"},
    ]
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"name": "root", "children": [1]},
            {"name": "tip", "translation": [0.0, 1.0, 0.0]},
            {"name": "strip", "mesh": 0, "skin": 0},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "JOINTS_0": 2, "WEIGHTS_0": 3},
                                    "indices": 4}]}],
        "skins": [{"joints": [0, 1], "inverseBindMatrices": 5}],
        "animations": [{"name": "bend", "samplers": [{"input": 6, "output": 7}],
                        "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
    }
    j = json.dumps(doc).encode()
    j += b" " * (-len(j) % 4)
    blob += b"\0" * (-len(blob) % 4)
    total = 12 + 8 + len(j) + 8 + len(blob)
    data = struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(j), b"JSON") + j
    data += struct.pack("<I4s", len(blob), b"BIN\0") + blob
    path.write_bytes(data)
    return tris


def numpy_skin(t):
    """Skinned positions at time t, in f64, as glTF's linear blend skinning defines them."""
    pos, _, _, weights, _ = rig()
    a = np.radians(90.0 * min(max(t, 0.0), 1.0))
    rz = np.array([[np.cos(a), -np.sin(a), 0, 0], [np.sin(a), np.cos(a), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    world1 = np.eye(4)
    world1[:3, 3] = (0.0, 1.0, 0.0)
    world1 = world1 @ rz
    ibm1 = np.eye(4)
    ibm1[:3, 3] = (0.0, -1.0, 0.0)
    p = np.c_[pos.astype(np.float64), np.ones(len(pos))]
    m1 = p @ (world1 @ ibm1).T
    return (weights[:, :1] * p + weights[:, 1:2] * m1)[:, :3]


def animate(*args):
    r = subprocess.run([str(BIN), "animate", *map(str, args), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    d = tmp_path_factory.mktemp("animate")
    tris = write_glb(d / "strip.glb")
    return d, d / "strip.glb", tris


FPS = 8


def test_ply_frames_open_in_plyfile_with_faces(model):
    d, glb, tris = model
    animate(glb, "--out", d / "ref.npy", "--normals", d / "ref_n.npy", "--fps", FPS)
    ref = np.load(d / "ref.npy")
    ref_n = np.load(d / "ref_n.npy")
    frames, n = ref.shape[0], ref.shape[1]
    assert frames == FPS + 1
    animate(glb, "--out", d / "f_%04d.ply", "--normals", "--fps", FPS)
    for f in range(frames):
        ply = plyfile.PlyData.read(str(d / f"f_{f:04d}.ply"))
        assert not ply.text and ply.byte_order == "<"
        assert [e.name for e in ply.elements] == ["vertex", "face"]
        v = ply["vertex"].data
        assert v.dtype.names == ("x", "y", "z", "nx", "ny", "nz")
        assert all(v.dtype[k] == np.float32 for k in v.dtype.names)
        xyz = np.stack([v["x"], v["y"], v["z"]], axis=1)
        np.testing.assert_array_equal(xyz, ref[f])
        np.testing.assert_array_equal(np.stack([v["nx"], v["ny"], v["nz"]], axis=1), ref_n[f])
        # The device's f32 skinning against numpy's f64 one.
        np.testing.assert_allclose(xyz, numpy_skin(f / FPS), atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(ref_n[f], axis=1), 1.0, atol=1e-6)
        # MeshLab's face property: `list uchar int vertex_indices`.
        prop = ply["face"].properties[0]
        assert prop.name == "vertex_indices"
        assert (np.dtype(prop.len_dtype), np.dtype(prop.val_dtype)) == (np.dtype("u1"), np.dtype("i4"))
        faces = np.stack(ply["face"].data["vertex_indices"])
        np.testing.assert_array_equal(faces, tris)
        assert faces.max() < n
    assert not (d / f"f_{frames:04d}.ply").exists()


def test_instances_share_one_ply_per_frame(model):
    d, glb, tris = model
    animate(glb, "--out", d / "i.npy", "--instances", 3, "--fps", 4)
    ref = np.load(d / "i.npy")
    animate(glb, "--out", d / "i_%d.ply", "--instances", 3, "--fps", 4)
    n = ref.shape[2]
    for f in range(ref.shape[0]):
        ply = plyfile.PlyData.read(str(d / f"i_{f}.ply"))
        v = ply["vertex"].data
        assert v.dtype.names == ("x", "y", "z")
        np.testing.assert_array_equal(np.stack([v["x"], v["y"], v["z"]], axis=1), ref[f].reshape(-1, 3))
        faces = np.stack(ply["face"].data["vertex_indices"])
        np.testing.assert_array_equal(faces, np.concatenate([tris + k * n for k in range(3)]))


def test_glb_opens_in_pygltflib_with_a_mesh_per_frame(model):
    d, glb, tris = model
    animate(glb, "--out", d / "ref.npy", "--normals", d / "ref_n.npy", "--fps", FPS)
    ref = np.load(d / "ref.npy")
    ref_n = np.load(d / "ref_n.npy")
    animate(glb, "--out", d / "clip.glb", "--normals", "--fps", FPS)
    g = pygltflib.GLTF2().load(str(d / "clip.glb"))
    blob = g.binary_blob()

    def read(i, dtype, width):
        a = g.accessors[i]
        view = g.bufferViews[a.bufferView]
        start = (view.byteOffset or 0) + (a.byteOffset or 0)
        out = np.frombuffer(blob, dtype=dtype, count=a.count * width, offset=start)
        return out.reshape(a.count, width) if width > 1 else out

    frames = ref.shape[0]
    assert len(g.scenes[g.scene].nodes) == frames
    assert len(g.meshes) == frames
    assert len(g.skins) == 0
    for f, node in enumerate(g.nodes):
        prim = g.meshes[node.mesh].primitives[0]
        assert prim.mode == 4 and prim.targets in (None, [])
        np.testing.assert_array_equal(read(prim.attributes.POSITION, "<f4", 3), ref[f])
        np.testing.assert_array_equal(read(prim.attributes.NORMAL, "<f4", 3), ref_n[f])
        np.testing.assert_array_equal(read(prim.indices, "<u4", 1).reshape(-1, 3), tris)
        pa = g.accessors[prim.attributes.POSITION]
        np.testing.assert_array_equal(np.float32(pa.min), ref[f].min(0))
        np.testing.assert_array_equal(np.float32(pa.max), ref[f].max(0))
    # One node shown at each frame's time: STEP keys on the nodes' scale.
    anim = g.animations[0]
    for f in range(frames):
        t = np.float32(f / FPS)
        shown = []
        for c in anim.channels:
            s = anim.samplers[c.sampler]
            assert s.interpolation == "STEP" and c.target.path == "scale"
            times = read(s.input, "<f4", 1)
            scales = read(s.output, "<f4", 3)
            k = np.searchsorted(times, t, side="right") - 1
            if scales[k][0] == 1.0:
                shown.append(c.target.node)
        assert shown == [f]
