"""Skeletons, hierarchies, skinning (LBS and DQS), clips and glTF against float64 numpy and
scipy references; pickling of every host type."""

import pickle

import numpy as np
import pytest
from gltf_builder import Character, dqs, lbs
from scipy.spatial.transform import Rotation

import vkxform


def random_tree(rng, n):
    """Parents in a shuffled order (joints need not come after their parents)."""
    parents = [-1] + [int(rng.integers(0, j)) for j in range(1, n)]
    perm = rng.permutation(n)
    inv = np.argsort(perm)
    return [-1 if parents[perm[j]] < 0 else int(inv[parents[perm[j]]]) for j in range(n)]


def fk_levels(parents, local):
    """Forward kinematics as a numpy loop over depth levels (all poses at once)."""
    parents = np.asarray(parents)
    depth = np.zeros(len(parents), int)
    for j in range(len(parents)):
        k, d = j, 0
        while parents[k] >= 0:
            k, d = parents[k], d + 1
        depth[j] = d
    model = np.array(local, np.float64)
    for level in range(1, depth.max() + 1):
        js = np.flatnonzero(depth == level)
        model[..., js, :, :] = model[..., parents[js], :, :] @ local[..., js, :, :]
    return model


def random_locals(rng, shape, scale=True):
    n = int(np.prod(shape))
    m = np.zeros((n, 4, 4))
    s = rng.uniform(0.8, 1.25, size=(n, 3)) if scale else np.ones((n, 3))
    m[:, :3, :3] = Rotation.random(n, random_state=int(rng.integers(1 << 30))).as_matrix() * s[:, None, :]
    m[:, :3, 3] = rng.normal(size=(n, 3))
    m[:, 3, 3] = 1
    return m.reshape(shape + (4, 4))


def test_skeleton_and_local_to_model(gpu, rng):
    parents = random_tree(rng, 23)
    sk = vkxform.Skeleton(parents, names=[f"j{i}" for i in range(23)])
    assert len(sk) == 23 and sk.parents.tolist() == parents and sk.index("j5") == 5
    assert sorted(np.concatenate(sk.levels).tolist()) == list(range(23))
    local = random_locals(rng, (7, 5, 23))
    want = fk_levels(parents, local)
    got = gpu.local_to_model(sk, local.astype(np.float32))
    assert got.shape == (7, 5, 23, 4, 4) and got.dtype == np.float32
    assert np.abs(got - want).max() < 2e-5 * max(1.0, np.abs(want).max())
    # A parents list works as the skeleton; float64 locals come back float64.
    assert gpu.local_to_model(parents, local).dtype == np.float64
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.Skeleton([-1, 0, 5])
    assert (e.value.argument, e.value.index) == ("parents", 2)
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.Skeleton([1, 0])
    assert e.value.argument == "parents"
    bad = local.astype(np.float32).reshape(-1, 4, 4)
    bad[40, 3, 0] = 1
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.local_to_model(sk, bad)
    assert (e.value.argument, e.value.index) == ("locals", 40)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.local_to_model(sk, bad[:30])
    assert e.value.argument == "locals"


def test_local_to_model_trs(gpu, rng):
    parents = random_tree(rng, 9)
    t = rng.normal(size=(6, 9, 3)).astype(np.float32)
    r = Rotation.random(54, random_state=4).as_quat().reshape(6, 9, 4).astype(np.float32) * 3  # any length
    s = rng.uniform(0.5, 2, size=(6, 9, 3)).astype(np.float32)
    local = np.zeros((6, 9, 4, 4))
    local[..., :3, :3] = Rotation.from_quat(r.reshape(-1, 4)).as_matrix().reshape(6, 9, 3, 3) * s[..., None, :]
    local[..., :3, 3] = t
    local[..., 3, 3] = 1
    want = fk_levels(parents, local)
    got = gpu.local_to_model_trs(parents, (t, r, s))
    assert got.shape == (6, 9, 4, 4) and np.abs(got - want).max() < 2e-5 * np.abs(want).max()
    # The same as a dict, as a (..., 10) array, and with Rotation objects.
    assert np.array_equal(gpu.local_to_model_trs(parents, {"translation": t, "rotation": r, "scale": s}), got)
    packed = np.concatenate([t, r, s], axis=-1)
    assert np.array_equal(gpu.local_to_model_trs(parents, packed), got)
    unit = gpu.local_to_model_trs(parents, (t[0], Rotation.from_quat(r[0].astype(np.float64)), None))
    assert unit.shape == (9, 4, 4)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.local_to_model_trs(parents, (t, r[:, :5], s))
    assert e.value.argument == "locals.rotation"


def skin_case(rng, joints, vertices, instances, index_type, rigid):
    idx = rng.integers(0, joints, size=(vertices, 4)).astype(index_type)
    w = rng.uniform(0, 1, size=(vertices, 4)).astype(np.float32)
    w[::7, 2:] = 0
    p = rng.normal(size=(vertices, 3)).astype(np.float32)
    n = rng.normal(size=(vertices, 3)).astype(np.float32)
    m = np.zeros((instances, joints, 4, 4))
    # Rotations within 60 degrees of each other, so that any hemisphere rule agrees.
    rot = Rotation.from_rotvec(rng.normal(size=(instances * joints, 3)) * 0.3)
    s = rng.uniform(0.8, 1.2, size=(instances * joints, 1 if rigid else 3)) * np.ones((1, 3))
    m.reshape(-1, 4, 4)[:, :3, :3] = rot.as_matrix() * s[:, None, :]
    m[..., :3, 3] = rng.normal(size=(instances, joints, 3)) * 2
    m[..., 3, 3] = 1
    return idx, w, p, n, m.astype(np.float32)


@pytest.mark.parametrize("index_type", [np.uint8, np.uint16])
def test_linear_blend_skinning_against_einsum(gpu, rng, index_type):
    idx, w, p, n, m = skin_case(rng, 20, 3001, 5, index_type, rigid=False)
    got = gpu.skin_points(p, idx, w, m)
    assert got.shape == (5, 3001, 3)
    want = lbs(m, idx, w, p)
    assert np.abs(got - want).max() < 4e-5 * np.abs(want).max()
    # One instance, an explicit instance count over a flat stack, float64 matrices.
    assert np.abs(gpu.skin_points(p, idx, w, m[2]) - want[2]).max() < 4e-5 * np.abs(want).max()
    flat = gpu.skin_points(p, idx, w, m.reshape(-1, 4, 4), instances=5)
    assert flat.shape == (5, 3001, 3) and np.array_equal(flat, got)
    assert gpu.skin_points(p, idx, w, m.astype(np.float64)).dtype == np.float64
    normals = gpu.skin_normals(n, idx, w, m)
    b = np.einsum("vk,cvkij->cvij", w / w.sum(1, keepdims=True), m[:, idx.astype(int)].astype(np.float64))
    nw = np.einsum("cvji,vj->cvi", np.linalg.inv(b[..., :3, :3]), n)  # inverse transpose
    nw /= np.linalg.norm(nw, axis=-1, keepdims=True)
    assert np.abs(normals - nw).max() < 1e-4
    bad = idx.copy()
    bad[77, 1] = 20
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.skin_points(p, bad, w, m)
    assert (e.value.argument, e.value.index) == ("joint_indices", 77)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.skin_points(p, idx, w, m, instances=4)
    assert e.value.argument == "instances"


def test_dual_quaternion_skinning_against_numpy(gpu, rng):
    idx, w, p, _, m = skin_case(rng, 12, 2000, 1, np.uint16, rigid=True)
    got = gpu.skin_points(p, idx, w, m[0], method="dual_quaternion")
    want = dqs(m[0], idx, w, p)
    assert np.abs(got - want).max() < 1e-4 * np.abs(want).max()
    lin = gpu.skin_points(p, idx, w, m[0])
    assert np.abs(got - lin).max() > 1e-3  # it is another blend
    shear = m[0].copy()
    shear[3, 0, 1] += 0.5
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.skin_points(p, idx, w, shear, opts="dqs")
    assert (e.value.argument, e.value.index) == ("joint_matrices", 3)


def character_types(ch):
    sk = vkxform.Skeleton(ch.parents)
    skin = vkxform.Skin(sk, np.arange(ch.joints), ch.inverse_bind)
    mesh = vkxform.SkinnedMesh(ch.positions, ch.indices, ch.weights, normals=ch.normals, joints=skin)
    rest = (ch.rest_t, ch.rest_r, ch.rest_s)
    channels = [
        {"joint": 1, "path": "rotation", "times": ch.times, "values": ch.rot_keys, "interpolation": "linear"},
        {"joint": 2, "path": "translation", "times": ch.times, "values": ch.step_keys, "interpolation": "step"},
        (0, "scale", ch.times, ch.scale_keys, "cubicspline", ch.scale_in, ch.scale_out),
    ]
    clip = vkxform.Clip(rest, channels, name="wave")
    return sk, skin, mesh, clip


def test_clips_uploaded_and_on_the_host(gpu, rng):
    ch = Character(rng, joints=5, vertices=700)
    sk, skin, mesh, clip = character_types(ch)
    assert (clip.start, clip.end, clip.name, clip.joints) == (0.0, 2.0, "wave", 5)
    assert sorted(clip.interpolations) == ["cubicspline", "linear", "step"]
    times = np.array([[-0.5, 0.0, 0.3], [0.5, 1.7, 3.0]], np.float32)
    up_skin, up_clip = gpu.upload_skin(sk, skin, mesh), gpu.upload_clip(clip)
    assert (up_skin.joints, up_skin.vertices, up_skin.nodes, up_skin.has_normals) == (5, 700, 5, True)
    frames = gpu.evaluate_clip(up_clip, up_skin, times)
    assert frames.shape == (2, 3, 700, 3)
    for i, t in np.ndenumerate(times):
        want = ch.skinned(t)
        assert np.abs(frames[i] - want).max() < 5e-5 * np.abs(want).max(), t
    jm = gpu.evaluate_clip_joints(up_clip, up_skin, times)
    assert jm.shape == (2, 3, 5, 4, 4)
    assert np.abs(jm[1, 1] - ch.joint_matrices(1.7)).max() < 5e-5
    model = gpu.evaluate_clip_model(up_clip, up_skin, times.ravel())
    assert np.abs(model[3] - ch.world(ch.local(*ch.pose(0.5)))).max() < 5e-5
    pos, nrm = gpu.evaluate_clip_with_normals(up_clip, up_skin, times.ravel())
    assert np.array_equal(pos, frames.reshape(6, 700, 3)) and nrm.shape == pos.shape
    assert np.abs(np.linalg.norm(nrm, axis=-1) - 1).max() < 1e-5
    # Looping wraps the times over the clip.
    looped = gpu.evaluate_clip(up_clip, up_skin, [2.3], extrapolation="loop")
    assert np.abs(looped[0] - ch.skinned(0.3)).max() < 5e-5 * np.abs(looped).max()
    # The same step by step for a clip of one interpolation (sample_poses takes one for all
    # tracks): sample the poses, compose, skin.
    lin = vkxform.Clip((ch.rest_t, ch.rest_r, ch.rest_s), [clip.channels[0]])
    up_lin = gpu.upload_clip(lin)
    local = gpu.sample_poses(lin.tracks, times.ravel())
    model_host = gpu.local_to_model(sk, local)
    assert np.abs(model_host - gpu.evaluate_clip_model(up_lin, up_skin, times.ravel())).max() < 5e-5
    joint = model_host[:, skin.joints] @ skin.inverse_bind
    host = gpu.skin_points(mesh.positions, mesh.joint_indices, mesh.weights, joint)
    assert np.abs(host - gpu.evaluate_clip(up_lin, up_skin, times.ravel())).max() < 1e-4
    # Device matrices skin an uploaded mesh.
    dev = gpu.array(jm.reshape(6, 5, 4, 4), kind="mat4")
    assert np.abs(gpu.skin_uploaded_points(up_skin, dev) - frames.reshape(6, 700, 3)).max() < 1e-4


def test_host_types_pickle_and_sample_identically(gpu, rng):
    ch = Character(rng, joints=4, vertices=200, index_type=np.uint16)
    sk, skin, mesh, clip = character_types(ch)
    times = np.linspace(-0.2, 2.4, 37).astype(np.float32)
    pairs = [(np.cumsum(rng.uniform(0.1, 1, 6)).astype(np.float32), rng.normal(size=(6, 4)).astype(np.float32) * 7) for _ in range(3)]
    rt = vkxform.RotationTracks(pairs)
    vt = vkxform.Vec3Tracks([(p[0], rng.normal(size=(6, 3))) for p in pairs])
    tt = vkxform.TransformTracks(rt, vt, vt)
    for obj in (sk, skin, mesh, clip, rt, vt, tt, clip.tracks):
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj)
    r2, t2, c2 = (pickle.loads(pickle.dumps(x)) for x in (rt, tt, clip))
    assert np.array_equal(gpu.sample_tracks(r2, times), gpu.sample_tracks(rt, times))
    assert np.array_equal(gpu.sample_poses(t2, times), gpu.sample_poses(tt, times))
    assert np.array_equal(gpu.sample_poses(c2.tracks, times), gpu.sample_poses(clip.tracks, times))
    s2, k2, m2 = (pickle.loads(pickle.dumps(x)) for x in (sk, skin, mesh))
    assert s2.parents.tolist() == sk.parents.tolist() and np.array_equal(k2.inverse_bind, skin.inverse_bind)
    assert m2.joint_indices.dtype == np.uint16 and np.array_equal(m2.weights, mesh.weights)
    a = gpu.evaluate_clip(gpu.upload_clip(c2), gpu.upload_skin(s2, k2, m2), times)
    b = gpu.evaluate_clip(gpu.upload_clip(clip), gpu.upload_skin(sk, skin, mesh), times)
    assert np.array_equal(a, b)
    for device_obj, hint in (
        (gpu.array(np.ones((3, 3), np.float32)), "numpy()"),
        (gpu.upload_tracks(rt), "RotationTracks"),
        (gpu.upload_skin(sk, skin, mesh), "Skeleton"),
        (gpu.upload_clip(clip), "Clip"),
        (gpu, "each process"),
    ):
        with pytest.raises(TypeError, match="pickle") as e:
            pickle.dumps(device_obj)
        assert hint in str(e.value)


@pytest.mark.parametrize("index_type", [np.uint8, np.uint16])
def test_gltf_load(gpu, rng, tmp_path, index_type):
    ch = Character(rng, joints=4, vertices=300, index_type=index_type)
    path = tmp_path / "character.glb"
    path.write_bytes(ch.glb())
    model = vkxform.gltf.load(path)
    assert len(model.skeleton) == 4 and model.skeleton.names[:4] == ["joint0", "joint1", "joint2", "joint3"]
    assert model.mesh.joint_indices.dtype == index_type and len(model.mesh) == 300
    assert np.array_equal(model.mesh.positions, ch.positions)
    assert np.abs(model.skin.inverse_bind - ch.inverse_bind).max() < 1e-6
    t, r, s = model.rest
    assert np.allclose(t, ch.rest_t) and np.allclose(np.abs((r * ch.rest_r).sum(1)), 1, atol=1e-6)
    assert [c.name for c in model.clips] == ["wave"] and model.clip("wave") is model.clips[0]
    up_skin = gpu.upload_skin(model.skeleton, model.skin, model.mesh)
    up_clip = gpu.upload_clip(model.clip(0))
    frames = gpu.evaluate_clip(up_clip, up_skin, [0.0, 0.7, 1.9])
    for k, tt in enumerate((0.0, 0.7, 1.9)):
        want = ch.skinned(tt)
        assert np.abs(frames[k] - want).max() < 5e-5 * np.abs(want).max(), tt
    back = pickle.loads(pickle.dumps(model))
    assert np.array_equal(gpu.evaluate_clip(gpu.upload_clip(back.clips[0]), up_skin, [0.7])[0], frames[1])
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF" + b"\0" * 20)
    with pytest.raises(vkxform.FileFormatError) as e:
        vkxform.gltf.load(bad)
    assert "bad.glb" in str(e.value)
    with pytest.raises(FileNotFoundError):
        vkxform.gltf.load(tmp_path / "missing.glb")
