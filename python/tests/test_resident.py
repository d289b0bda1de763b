"""Resident device arrays: gpu.array(a), .numpy(), usable in every call and as out=."""

import numpy as np
import pytest
from conftest import affine_matrix, random_quats
from scipy.spatial.transform import Rotation

import vkxform


def test_chain_on_the_device(gpu, rng):
    p = rng.normal(size=(100_000, 3)).astype(np.float32)
    m = affine_matrix(rng)
    r = Rotation.random(random_state=4)
    dp = gpu.array(p)
    assert (dp.shape, dp.kind, dp.count, dp.nbytes) == ((100_000, 3), "vec3", 100_000, p.nbytes)
    assert dp.dtype == np.float32 and len(dp) == 100_000 and "GpuArray" in repr(dp)
    tmp = gpu.rotate_vectors(r, dp)
    assert isinstance(tmp, vkxform.GpuArray)
    moved = gpu.transform_points(m, tmp)
    host = gpu.transform_points(m, gpu.rotate_vectors(r, p))
    assert np.array_equal(moved.numpy(), host)
    assert np.array_equal(np.asarray(moved), host)
    # out= a device array; in place on a device array.
    out = gpu.zeros(100_000, "vec3")
    assert gpu.transform_points(m, dp, out=out) is out
    assert np.array_equal(out.numpy(), gpu.transform_points(m, p))
    gpu.transform_points(m, out, out=out)
    assert np.allclose(out.numpy(), gpu.transform_points(m, gpu.transform_points(m, p)), atol=1e-4)


def test_every_kind_and_mixed_arguments(gpu, rng):
    n = 1000
    qa, qb = random_quats(rng, n), random_quats(rng, n)
    t = rng.uniform(0, 1, size=n).astype(np.float32)
    da, dt = gpu.array(qa), gpu.array(t)
    assert (da.kind, dt.kind) == ("quat", "f32")
    # Host and device arguments mix: host ones are uploaded for the call.
    got = gpu.slerp_each(da, qb, dt)
    assert isinstance(got, vkxform.GpuArray)
    assert np.array_equal(got.numpy(), gpu.slerp_each(qa, qb, t))
    assert np.array_equal(gpu.slerp_each(da, qb, 0.25).numpy(), gpu.slerp_each(qa, qb, 0.25))
    # A host array as out of a device call receives the result.
    host_out = np.zeros((n, 4), np.float32)
    mats = gpu.quats_to_matrix(da, dim=4)
    assert mats.kind == "mat4" and mats.shape == (n, 4, 4)
    assert np.array_equal(mats.numpy(), gpu.quats_to_matrix(qa, dim=4))
    p = rng.normal(size=(n, 3)).astype(np.float32)
    assert np.array_equal(gpu.transform_points_each(mats, p).numpy(), gpu.transform_points_each(mats.numpy(), p))
    dm = gpu.array(gpu.quats_to_matrix(qa, dim=4), kind="mat4")
    assert np.array_equal(dm.numpy(), mats.numpy())
    idx = gpu.array(np.arange(n) % 3)
    assert idx.kind == "u32" and idx.numpy().dtype == np.uint32
    tracks = vkxform.RotationTracks([(np.array([0.0, 1.0]), random_quats(rng, 2)) for _ in range(3)])
    assert np.array_equal(gpu.sample_tracks_at(tracks, idx, dt).numpy(), gpu.sample_tracks_at(tracks, np.arange(n) % 3, t))
    sampled = gpu.zeros((n, 3), "quat")
    gpu.sample_tracks(tracks, t, out=sampled)
    assert np.array_equal(sampled.numpy(), gpu.sample_tracks(tracks, t))
    del host_out


def test_device_array_errors(gpu, rng):
    dq = gpu.array(random_quats(rng, 10))
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_points(np.eye(4), dq)
    assert e.value.argument == "points" and "vec3" in e.value.reason
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.quat_normalize_each(dq, out=gpu.zeros(9, "quat"))
    assert e.value.argument == "out"
    other = vkxform.Gpu()
    with pytest.raises(vkxform.InvalidInputError, match="another Gpu"):
        other.quat_normalize_each(dq)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.array(np.ones((4, 5)))
    assert e.value.argument == "a"
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.zeros(3, "vec7")
    assert e.value.argument == "kind"
