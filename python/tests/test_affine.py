"""The affine family against numpy: M @ p with translation in M[:3, 3]."""

import numpy as np
import pytest
from conftest import EPS, TINY, affine_matrix, point_bound
from scipy.spatial.transform import Rotation

import vkxform


def reference(m, p, w=1.0):
    m64 = m.astype(np.float32).astype(np.float64)
    r = p.astype(np.float64) @ m64[:3, :3].T
    return r + w * m64[:3, 3]


@pytest.mark.parametrize("n", [0, 1, 2, 3, 5, 1000, 300_001])
def test_transform_points_matches_numpy(gpu, rng, n):
    m = affine_matrix(rng)
    p = rng.uniform(-100, 100, size=(n, 3)).astype(np.float32)
    r = gpu.transform_points(m, p)
    assert r.dtype == np.float32 and r.shape == (n, 3) and r.flags.c_contiguous
    err = np.abs(r - reference(m, p))
    assert (err <= point_bound(m.astype(np.float32), p)).all()


def test_translation_is_in_last_column_as_open3d(gpu):
    m = np.eye(4)
    m[:3, 3] = (1, 2, 3)
    assert gpu.transform_points(m, np.zeros((1, 3), np.float32)).tolist() == [[1, 2, 3]]
    # The same numbers in the bottom row are not an affine matrix in this convention.
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_points(m.T, np.zeros((1, 3), np.float32))
    assert e.value.argument == "m" and "not affine" in e.value.reason


def test_vectors_ignore_translation_and_normals_use_inverse_transpose(gpu, rng):
    m = affine_matrix(rng)
    m3 = m.astype(np.float32).astype(np.float64)[:3, :3]
    v = rng.normal(size=(10_000, 3)).astype(np.float32)
    r = gpu.transform_vectors(m, v)
    assert (np.abs(r - reference(m, v, w=0.0)) <= 3 * EPS * (np.abs(v) @ np.abs(m3).T) + TINY).all()
    n = gpu.transform_normals(m, v)
    want = v.astype(np.float64) @ np.linalg.inv(m3)  # rows of (M3^-1)^T n
    assert np.abs(n - want).max() <= 1e-5 * np.abs(want).max()


def test_singular_normals_matrix_names_m(gpu):
    m = np.eye(4)
    m[2, 2] = 0
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_normals(m, np.ones((4, 3), np.float32))
    assert e.value.argument == "m" and "singular" in e.value.reason


def test_small_matrices_and_rotations_as_m(gpu, rng):
    p = rng.normal(size=(100, 3)).astype(np.float32)
    r = Rotation.random(random_state=3)
    want = r.apply(p.astype(np.float64))
    for m in (r, r.as_matrix(), np.hstack([r.as_matrix(), np.zeros((3, 1))])):
        assert np.abs(gpu.transform_points(m, p) - want).max() < 1e-5


def test_bad_matrices(gpu):
    p = np.ones((3, 3), np.float32)
    for bad, why in [(np.eye(3)[:2], "expected one (4, 4)"), (np.full((4, 4), np.nan), "NaN")]:
        with pytest.raises(vkxform.InvalidInputError) as e:
            gpu.transform_points(bad, p)
        assert e.value.argument == "m" and why in str(e.value)
    with pytest.raises(ValueError):  # InvalidInputError is a ValueError
        gpu.transform_points(np.eye(5), p)


def test_nan_points_propagate(gpu):
    p = np.array([[np.nan, 0, 0], [1, 2, 3]], np.float32)
    r = gpu.transform_points(np.eye(4), p)
    assert np.isnan(r[0, 0]) and r[1].tolist() == [1, 2, 3]


def test_leading_shape_is_kept(gpu, rng):
    m = affine_matrix(rng)
    img = rng.normal(size=(48, 64, 3)).astype(np.float32)  # e.g. a depth image's points
    r = gpu.transform_points(m, img)
    assert r.shape == (48, 64, 3)
    assert np.abs(r - reference(m, img.reshape(-1, 3)).reshape(img.shape)).max() < 1e-4
    one = gpu.transform_points(m, np.array([1.0, 2.0, 3.0], np.float32))
    assert one.shape == (3,)


def test_transform_points_each(gpu, rng):
    n = 50_000
    ms = np.stack([np.eye(4)] * n)
    ms[:, :3, :3] = Rotation.random(n, random_state=1).as_matrix()
    ms[:, :3, 3] = rng.normal(size=(n, 3))
    p = rng.normal(size=(n, 3)).astype(np.float32)
    want = np.einsum("nij,nj->ni", ms[:, :3, :3].astype(np.float32).astype(np.float64), p) + ms[:, :3, 3].astype(
        np.float32
    )
    got = gpu.transform_points_each(ms, p, dtype=np.float32)  # the float32 path
    assert got.dtype == np.float32 and np.abs(got - want).max() < 1e-5
    # Column-major stacks (as vkxform returns matrices) are read in place.
    col = np.ascontiguousarray(ms.astype(np.float32).transpose(0, 2, 1)).transpose(0, 2, 1)
    before = gpu.stats()["converted_arrays"]
    assert np.array_equal(gpu.transform_points_each(col, p), got)
    assert gpu.stats()["converted_arrays"] == before
    bad = ms.copy()
    bad[1234, 3, 0] = 0.5
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_points_each(bad, p)
    assert (e.value.argument, e.value.index) == ("ms", 1234)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_points_each(ms[:10], p)
    assert e.value.argument in ("ms", "points") and "10" in str(e.value)


def test_16m_points(gpu, rng):
    n = 16_000_000
    m = affine_matrix(rng)
    p = rng.uniform(-1, 1, size=(n, 3)).astype(np.float32)
    r = gpu.transform_points(m, p)
    assert r.shape == (n, 3)
    idx = rng.integers(0, n, size=200_000)
    err = np.abs(r[idx] - reference(m, p[idx]))
    assert (err <= point_bound(m.astype(np.float32), p[idx])).all()
    assert (np.abs(r[-5:] - reference(m, p[-5:])) <= point_bound(m.astype(np.float32), p[-5:])).all()
