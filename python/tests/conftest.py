"""Shared fixtures: one Gpu for the session (validation on where VKXFORM_VALIDATION=1, as
`make test` sets it), and a check after every test that validation reported nothing."""

import os

import numpy as np
import pytest

import vkxform

EPS = float(np.finfo(np.float32).eps)
TINY = float(np.finfo(np.float32).tiny)


@pytest.fixture(scope="session")
def gpu():
    try:
        g = vkxform.Gpu()
    except vkxform.NoDeviceError:
        if os.environ.get("VKXFORM_ALLOW_NO_GPU") == "1":
            pytest.skip("no Vulkan device (VKXFORM_ALLOW_NO_GPU=1)")
        raise
    yield g
    assert g.validation_errors() == []


@pytest.fixture(autouse=True)
def _no_validation_errors(request):
    yield
    if "gpu" in request.fixturenames:
        g = request.getfixturevalue("gpu")
        assert g.validation_errors() == [], "validation errors"


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_quats(rng, n, dtype=np.float32):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.astype(dtype)


def affine_matrix(rng):
    """A random rotation-scale-translation as used as M @ p."""
    from scipy.spatial.transform import Rotation

    m = np.eye(4)
    m[:3, :3] = Rotation.random(random_state=7).as_matrix() @ np.diag([1.5, 0.5, 2.0])
    m[:3, 3] = (10.0, -3.0, 0.25)
    return m


def point_bound(m32, p32):
    """vkxform's per-component bound of M p against f64 (4 eps times the sum of the terms)."""
    m = m32.astype(np.float64)
    return 4 * EPS * (np.abs(p32.astype(np.float64)) @ np.abs(m[:3, :3]).T + np.abs(m[:3, 3])) + TINY


def quat_close(a, b):
    """Largest distance between quaternions up to sign (q and -q are one rotation)."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    d1 = np.abs(a - b).max(axis=-1)
    d2 = np.abs(a + b).max(axis=-1)
    return float(np.minimum(d1, d2).max(initial=0.0))
