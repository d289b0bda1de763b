"""Hostile input: shapes whose products overflow, misaligned arrays, timeouts no Duration
holds, a Gpu used after os.fork(). None may crash the interpreter, raise a Rust panic, or
hang."""

import os
import time

import numpy as np
import pytest
from conftest import random_quats

import vkxform


@pytest.mark.parametrize("shape", [[2**62 + 1, 4], [2**32, 2**32], [2**64 - 1], (3, 2**63)])
def test_shape_products_are_checked(gpu, shape):
    with pytest.raises((vkxform.InvalidInputError, OverflowError)) as e:
        gpu.zeros(shape, "quat")
    if isinstance(e.value, vkxform.InvalidInputError):
        assert e.value.argument == "count"


def test_huge_views_are_refused_not_crashed(gpu):
    one = np.ones(3, np.float32)
    # 2^59 points padded to 16 bytes: numpy holds the view, the padded bytes overflow isize.
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.transform_points_a(np.eye(4), np.broadcast_to(one, (2**59, 3)))
    assert e.value.argument == "points" and "address" in e.value.reason
    # 2^40 points (12 TB): the conversion cannot set the memory aside.
    with pytest.raises(MemoryError):
        gpu.transform_points(np.eye(4), np.broadcast_to(one, (2**40, 3)))
    # Sampling: times x tracks overflows.
    tracks = vkxform.RotationTracks([(np.array([0.0, 1.0]), random_quats(np.random.default_rng(1), 2))] * 16)
    with pytest.raises((vkxform.InvalidInputError, MemoryError)):
        gpu.sample_tracks(tracks, np.broadcast_to(np.float32(0.5), (2**60,)))
    out = np.broadcast_to(np.zeros(3, np.float32), (2**40, 3))
    with pytest.raises((vkxform.InvalidInputError, MemoryError)):
        gpu.transform_points(np.eye(4), np.ones((5, 3), np.float32), out=out)


def misaligned(a):
    raw = np.zeros(a.nbytes + 1, np.uint8)
    v = np.frombuffer(raw.data, dtype=a.dtype, count=a.size, offset=1).reshape(a.shape)
    raw[1:] = a.view(np.uint8).ravel()
    assert not v.flags.aligned and v.flags.c_contiguous
    return v


def test_misaligned_float32_is_converted_once(gpu, rng):
    p = rng.normal(size=(3001, 3)).astype(np.float32)
    q = random_quats(rng, 3001)
    mp, mq = misaligned(p), misaligned(q)
    m = np.eye(4)
    m[:3, 3] = (1, 2, 3)
    assert np.array_equal(gpu.transform_points(m, mp), gpu.transform_points(m, p))
    assert np.array_equal(gpu.rotate_vectors_each(mq, mp), gpu.rotate_vectors_each(q, p))
    assert np.array_equal(gpu.array(mp).numpy(), p)
    tracks = vkxform.RotationTracks([(misaligned(np.array([0.0, 1.0, 2.5], np.float32)), misaligned(random_quats(rng, 3)))])
    t = rng.uniform(0, 3, 1001).astype(np.float32)
    assert np.array_equal(gpu.sample_tracks(tracks, misaligned(t)), gpu.sample_tracks(tracks, t))
    with pytest.raises(TypeError, match="aligned"):
        gpu.transform_points(m, mp, strict=True)
    # float64 misaligned, on the f64 path.
    p64 = p.astype(np.float64)
    assert np.array_equal(gpu.transform_points(m, misaligned(p64)), gpu.transform_points(m, p64))


@pytest.mark.parametrize("timeout", [float("nan"), -1.0, 0.0, float("-inf")])
def test_bad_timeouts_are_invalid_input(timeout):
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.Gpu(timeout=timeout)
    assert e.value.argument == "timeout"


@pytest.mark.parametrize("timeout", [1e20, float("inf"), 1e300])
def test_timeouts_beyond_a_duration_wait_without_limit(timeout):
    g = vkxform.Gpu(timeout=timeout)
    assert g.transform_points(np.eye(4), np.ones((10, 3), np.float32)).shape == (10, 3)


def test_a_gpu_from_before_fork_raises_at_once_in_the_child(gpu):
    g = vkxform.Gpu(timeout=3)
    p = np.ones((2_000_000, 3), np.float32)
    g.transform_points(np.eye(4), p)  # the device (and rayon's threads) started in the parent
    d = g.array(p[:10])
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: report through the pipe, never return into pytest
        os.close(r)
        code = 1
        try:
            t = time.perf_counter()
            msgs = []
            for call in (lambda: g.transform_points(np.eye(4), p), lambda: d.numpy(), lambda: g.array(p)):
                try:
                    call()
                    msgs.append("no error")
                except vkxform.VkxformError as e:
                    msgs.append("new vkxform.Gpu()" in str(e) and "fork" in str(e))
            fast = time.perf_counter() - t < 1.0
            g2 = vkxform.Gpu(timeout=3)
            out = g2.transform_points(np.eye(4), p)  # 2M points, zero-copy, in the child
            ok = all(m is True for m in msgs) and fast and out.shape == p.shape and (out[-1] == 1).all()
            os.write(w, f"{ok} {msgs} {fast}".encode())
            code = 0 if ok else 1
        finally:
            os._exit(code)
    os.close(w)
    deadline = time.time() + 60
    while time.time() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.05)
    else:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        pytest.fail("the forked child hung")
    report = os.read(r, 4096).decode()
    os.close(r)
    assert os.waitstatus_to_exitcode(status) == 0, report
    # The parent's Gpu is untouched.
    assert (g.transform_points(np.eye(4), p[:5]) == 1).all() and (d.numpy() == 1).all()
