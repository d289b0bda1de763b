"""float64 kept as float64 (the f64 path at UTM scale), and the families not covered elsewhere
against numpy: coordinates, vectors, axis conventions, layouts; the new names."""

import numpy as np
import pytest
from conftest import EPS, affine_matrix, random_quats
from scipy.spatial.transform import Rotation

import vkxform

MM = 1e-3


def utm_points(rng, n):
    """A 200 m tile at UTM coordinates (x ~ 6e5 m, y ~ 5e6 m) on a 1 mm grid."""
    base = np.array([600_123.0, 5_000_456.0, 120.0])
    return base + np.round(rng.uniform(-100, 100, size=(n, 3)), 3)


def rigid(rng):
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("zyx", [0.7, 0.01, -0.02]).as_matrix()
    m[:3, 3] = (-600_000.5, -4_999_900.25, 3.0)
    return m


def test_float64_points_take_the_f64_path_at_utm_scale(gpu, rng):
    p = utm_points(rng, 200_003)
    m = rigid(rng)
    want = p @ m[:3, :3].T + m[:3, 3]
    got = gpu.transform_points(m, p)
    assert got.dtype == np.float64 and got.shape == p.shape
    assert np.abs(got - want).max() < 0.05 * MM
    # The float32 path loses far more there (forced with dtype=float32).
    fast = gpu.transform_points(m, p, dtype=np.float32)
    assert fast.dtype == np.float32 and np.abs(fast - want).max() > 10 * MM
    # Per-point matrices, one rotation, per-point rotations, rigid transforms.
    ms = np.broadcast_to(m, (len(p), 4, 4))
    assert np.abs(gpu.transform_points_each(ms, p) - want).max() < 0.05 * MM
    r = Rotation.from_euler("z", 0.3)
    assert np.abs(gpu.rotate_vectors(r, p) - r.apply(p)).max() < 0.05 * MM
    rs = Rotation.random(len(p), random_state=1)
    q = rs.as_quat()
    got = gpu.rotate_vectors_each(q, p)
    assert got.dtype == np.float64 and np.abs(got - rs.apply(p)).max() < 0.05 * MM
    # Sensor-frame points (within 10 m), world poses at UTM scale: the error follows the
    # sensor-frame offsets (18 eps |d|), not the poses.
    local = rng.uniform(-10, 10, size=(len(p), 3))
    got = gpu.transform_points_rigid_each(q, p, local)
    err = np.abs(got - (rs.apply(local) + p))
    assert err.max() < 0.05 * MM
    assert (err.max(axis=1) <= 18 * EPS * np.linalg.norm(local, axis=1) + 1e-9).all()
    # Into a float64 out, in place of the input.
    out = np.empty_like(p)
    assert gpu.transform_points(m, p, out=out) is out and np.abs(out - want).max() < 0.05 * MM
    # dtype=float64 widens float32 input onto the f64 path.
    p32 = rng.normal(size=(1000, 3)).astype(np.float32)
    wide = gpu.transform_points(m, p32, dtype=np.float64)
    assert wide.dtype == np.float64
    assert np.abs(wide - (p32.astype(np.float64) @ m[:3, :3].T + m[:3, 3])).max() < 1e-6


def test_float64_without_an_f64_path_is_computed_in_float32_and_widened(gpu, rng):
    q = random_quats(rng, 5000, np.float64)
    got = gpu.quat_normalize_each(q * 3)
    assert got.dtype == np.float64
    assert np.array_equal(got, gpu.quat_normalize_each((q * 3).astype(np.float32)).astype(np.float64))
    assert gpu.quat_normalize_each(q * 3, dtype=np.float32).dtype == np.float32
    assert "computed in float32 and returned as float64" in vkxform.Gpu.quat_normalize_each.__doc__
    assert "f64 path" in vkxform.Gpu.transform_points.__doc__
    # Rotation objects and numbers do not make a call float64.
    assert gpu.slerp_each(Rotation.random(10), Rotation.random(10), 0.5).dtype == np.float32
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_points(np.eye(4), gpu.array(np.ones((3, 3), np.float32)), dtype=np.float64)
    assert e.value.argument == "dtype"
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_points(np.eye(4), np.ones((3, 3)), dtype=np.int32)
    assert e.value.argument == "dtype"


def test_coordinates_against_numpy(gpu, rng):
    p = rng.normal(size=(10_001, 3)).astype(np.float32) * 10
    s = gpu.cartesian_to_spherical(p)
    x, y, z = p.astype(np.float64).T
    r = np.sqrt(x * x + y * y + z * z)
    assert np.abs(s[:, 0] - r).max() <= 2 * EPS * r.max()
    assert np.abs(s[:, 1] - np.arccos(z / r)).max() < 2e-7 * 4
    assert np.abs(s[:, 2] - np.arctan2(y, x)).max() < 2e-7 * 4
    back = gpu.spherical_to_cartesian(s)
    assert np.abs(back - p).max() < 1e-6 * np.abs(p).max() * 4
    c = gpu.cartesian_to_cylindrical(p)
    assert np.abs(c[:, 0] - np.hypot(x, y)).max() <= 2 * EPS * np.hypot(x, y).max()
    assert np.abs(c[:, 1] - np.arctan2(y, x)).max() < 1e-6 and np.array_equal(c[:, 2], p[:, 2])
    assert np.abs(gpu.cylindrical_to_cartesian(c) - p).max() < 1e-5


def test_vectors_against_numpy(gpu, rng):
    a = rng.normal(size=(5000, 3)).astype(np.float32)
    b = rng.normal(size=(5000, 3)).astype(np.float32)
    a64, b64 = a.astype(np.float64), b.astype(np.float64)
    assert np.abs(gpu.dot_each(a, b) - (a64 * b64).sum(1)).max() < 1e-5
    assert np.abs(gpu.cross(a, b) - np.cross(a64, b64)).max() < 1e-5  # the new name
    assert np.abs(gpu.length_each(a) - np.linalg.norm(a64, axis=1)).max() < 1e-6
    unit = gpu.normalize(a)
    assert np.abs(unit - a64 / np.linalg.norm(a64, axis=1, keepdims=True)).max() < 4 * EPS
    proj = gpu.projection_length_each(a, b)
    assert np.abs(proj - (a64 * b64).sum(1) / np.linalg.norm(b64, axis=1)).max() < 1e-5
    zero = a.copy()
    zero[17] = 0
    assert (gpu.normalize_or_zero_each(zero)[17] == 0).all()
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.normalize_each(zero)
    assert (e.value.argument, e.value.index) == ("v", 17)
    # Leading shapes are kept.
    assert gpu.dot_each(a.reshape(50, 100, 3), b.reshape(50, 100, 3)).shape == (50, 100)


def test_axis_conventions(gpu, rng):
    p = rng.normal(size=(1000, 3)).astype(np.float32)
    got = gpu.convert_axes(("blender", "gltf"), p)
    assert np.array_equal(got, np.stack([p[:, 0], p[:, 2], -p[:, 1]], axis=1))
    perm = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], np.float64)
    assert np.array_equal(gpu.convert_axes(perm, p), got)
    q = random_quats(rng, 100)
    qc = gpu.convert_axes_quats(("blender", "gltf"), q)
    r = Rotation.from_quat(q.astype(np.float64)).as_matrix()
    want = perm @ r @ perm.T
    assert np.abs(Rotation.from_quat(qc.astype(np.float64)).as_matrix() - want).max() < 1e-6
    m = np.broadcast_to(affine_matrix(rng), (100, 4, 4)).astype(np.float32)
    mc = gpu.convert_axes_mat4(("blender", "gltf"), m)
    p4 = np.eye(4)
    p4[:3, :3] = perm
    assert np.abs(mc - p4 @ m @ p4.T).max() < 1e-6
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.convert_axes(("blender", "sideways"), p)
    assert e.value.argument == "change"


def test_layouts(gpu, rng):
    m = affine_matrix(rng)
    p = rng.normal(size=(4097, 3)).astype(np.float32)
    want = gpu.transform_points(m, p, dtype=np.float32)
    padded = np.zeros((4097, 4), np.float32)
    padded[:, :3] = p
    got = gpu.transform_points_a(m, padded[:, :3])  # read in place: rows of 16 bytes
    assert got.shape == (4097, 3) and np.abs(got - want).max() < 1e-5
    xs, ys, zs = gpu.transform_points_soa(m, p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy())
    assert np.abs(np.stack([xs, ys, zs], 1) - want).max() < 1e-5
    outs = (np.empty(4097, np.float32), np.empty(4097, np.float32), np.empty(4097, np.float32))
    assert gpu.rotate_vectors_soa([0, 0, 0, 1], p[:, 0], p[:, 1], p[:, 2], out=outs)[0] is outs[0]
    assert np.array_equal(outs[2], p[:, 2])


def test_operations_list_and_docs():
    names = [op.name for op in vkxform.OPERATIONS]
    assert "transform_points" in names and "evaluate_clip_with_normals" in names
    op = next(o for o in vkxform.OPERATIONS if o.name == "rotate_vectors_each")
    assert op.f64 == "rotate_vectors_f64_each" and op.args[0][:2] == ("qs", "stream")
    doc = vkxform.Gpu.slerp_each.__doc__
    assert "A * (A.inv() * B) ** t" in doc and "1e-6" in doc
