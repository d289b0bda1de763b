"""The quaternion family against scipy.spatial.transform.Rotation (scalar-last quaternions)."""

import numpy as np
import pytest
from conftest import EPS, TINY, quat_close, random_quats
from scipy.spatial.transform import Rotation

import vkxform


def test_rotate_vectors_is_rotation_apply(gpu, rng):
    r = Rotation.random(random_state=5)
    v = rng.normal(size=(100_003, 3)).astype(np.float32)
    want = r.apply(v.astype(np.float64))
    bound = 16 * EPS * np.linalg.norm(v, axis=1, keepdims=True) + TINY
    q = r.as_quat().astype(np.float32)
    for rot in (r, q, q * 3.0, -q):  # a Rotation, its quaternion, any length, either sign
        got = gpu.rotate_vectors(rot, v)
        assert (np.abs(got - Rotation.from_quat(q).apply(v.astype(np.float64))) <= bound + 1e-7).all()
    assert np.abs(gpu.rotate_vectors(r, v) - want).max() < 1e-6 * np.abs(v).max() * 4


def test_rotate_vectors_needs_one_quaternion(gpu):
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.rotate_vectors(np.ones((5, 4)), np.ones((5, 3), np.float32))
    assert e.value.argument == "q" and "rotate_vectors_each" in e.value.reason
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.rotate_vectors(np.zeros(4), np.ones((5, 3), np.float32))
    assert e.value.argument == "q" and "zero" in e.value.reason


def test_rotate_vectors_each_is_apply_of_a_stack(gpu, rng):
    n = 200_000
    r = Rotation.random(n, random_state=9)
    v = rng.normal(size=(n, 3)).astype(np.float32)
    q32 = r.as_quat().astype(np.float32)
    want = Rotation.from_quat(q32.astype(np.float64)).apply(v.astype(np.float64))
    bound = 16 * EPS * np.linalg.norm(v, axis=1, keepdims=True) + TINY
    for qs in (q32, r):
        got = gpu.rotate_vectors_each(qs, v)
        assert (np.abs(got - want) <= bound + (0 if qs is q32 else 2e-7 * np.abs(v).max())).all()


def test_bad_quaternion_is_named_with_its_index(gpu, rng):
    qs = random_quats(rng, 1000)
    v = np.ones((1000, 3), np.float32)
    for bad in (0.0, np.nan, np.inf):
        q = qs.copy()
        q[417] = bad
        with pytest.raises(vkxform.InvalidInputError) as e:
            gpu.rotate_vectors_each(q, v)
        assert (e.value.argument, e.value.index) == ("qs", 417)


def test_rigid_each(gpu, rng):
    n = 10_000
    r = Rotation.random(n, random_state=2)
    t = rng.normal(size=(n, 3)).astype(np.float32)
    p = rng.normal(size=(n, 3)).astype(np.float32)
    q = r.as_quat().astype(np.float32)
    want = Rotation.from_quat(q.astype(np.float64)).apply(p.astype(np.float64)) + t
    assert np.abs(gpu.transform_points_rigid_each(q, t, p) - want).max() < 1e-5


def test_mul_is_rotation_mul(gpu):
    n = 20_000
    a, b = Rotation.random(n, random_state=3), Rotation.random(n, random_state=4)
    qa, qb = a.as_quat().astype(np.float32), b.as_quat().astype(np.float32)
    want = (Rotation.from_quat(qa.astype(np.float64)) * Rotation.from_quat(qb.astype(np.float64))).as_quat()
    got = gpu.quat_mul_each(qa, qb)
    assert quat_close(got, want) <= 8 * EPS * 2
    # Hamilton order: b first, then a.
    v = np.array([[1.0, 2.0, 3.0]] * n, np.float32)
    applied = gpu.rotate_vectors_each(got, v)
    assert np.abs(applied - a.apply(b.apply(v.astype(np.float64)))).max() < 1e-5
    assert quat_close(gpu.quat_mul_each(a, b), (a * b).as_quat()) < 1e-6


def test_normalize_inverse(gpu, rng):
    q = random_quats(rng, 5000) * rng.uniform(0.1, 10, size=(5000, 1)).astype(np.float32)
    u = gpu.quat_normalize_each(q)
    assert np.abs(np.linalg.norm(u, axis=1) - 1).max() <= 8 * EPS
    inv = gpu.quat_inverse_each(q)
    q64 = q.astype(np.float64)
    want = q64 * np.array([-1, -1, -1, 1]) / (q64**2).sum(axis=1, keepdims=True)
    assert np.abs(inv - want).max() <= 1e-6 * np.abs(want).max()
    r = Rotation.from_quat(u)
    assert quat_close(gpu.quat_inverse_each(u), r.inv().as_quat()) < 1e-6


def test_from_axis_angle_and_to_matrix(gpu, rng):
    n = 10_000
    axes = rng.normal(size=(n, 3)).astype(np.float32)
    angles = rng.uniform(-7, 7, size=n).astype(np.float32)
    q = gpu.quats_from_axis_angle(axes, angles)
    unit = axes.astype(np.float64) / np.linalg.norm(axes, axis=1, keepdims=True)
    want = Rotation.from_rotvec(unit * angles[:, None]).as_quat()
    assert quat_close(q, want) <= 5e-7 + 2 * EPS * 7 + 1e-7
    same = gpu.quats_from_axis_angle(axes, 0.5)  # one angle for all
    assert quat_close(same, Rotation.from_rotvec(unit * 0.5).as_quat()) < 1e-6
    m3 = gpu.quats_to_matrix(q)
    assert m3.shape == (n, 3, 3)
    assert np.abs(m3 - Rotation.from_quat(q.astype(np.float64)).as_matrix()).max() < 1e-6
    m4 = gpu.quats_to_matrix(q, dim=4)
    assert m4.shape == (n, 4, 4)
    assert np.abs(m4[:, :3, :3] - m3).max() == 0 and (m4[:, 3] == [0, 0, 0, 1]).all()
    assert (m4[:, :3, 3] == 0).all()
    # The matrices are used as M @ p, like the quaternions.
    v = rng.normal(size=(n, 3)).astype(np.float32)
    assert np.abs(np.einsum("nij,nj->ni", m3, v) - gpu.rotate_vectors_each(q, v)).max() < 1e-5
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.quats_from_axis_angle(np.zeros((3, 3), np.float32), np.ones(3, np.float32))
    assert (e.value.argument, e.value.index) == ("axes", 0)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.quats_to_matrix(q, dim=5)
    assert e.value.argument == "dim"
