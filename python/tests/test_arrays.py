"""The zero-copy rule: what is borrowed, what is converted once, strict=True, out=."""

import gc
import os

import numpy as np
import pytest
from conftest import affine_matrix, random_quats

import vkxform


def stats_delta(gpu, f):
    before = gpu.stats()
    r = f()
    after = gpu.stats()
    return r, {k: after[k] - before[k] for k in after if k in ("borrowed_arrays", "converted_arrays", "converted_bytes", "imported")}


def test_float32_c_order_is_borrowed_and_read_in_place(gpu, rng):
    n = 4_000_000
    p = rng.normal(size=(n, 3)).astype(np.float32)
    m = affine_matrix(rng)
    r, d = stats_delta(gpu, lambda: gpu.transform_points(m, p))
    assert d["borrowed_arrays"] == 1 and d["converted_arrays"] == 0
    if gpu.zero_copy:
        # The device imported the caller's memory: the input (and the result) read in place.
        assert d["imported"] >= p.nbytes * 0.99
    # The result owns its memory (no copy into a numpy allocation): its base is vkxform's.
    assert type(r.base).__name__ == "ResultMemory" and r.flags.writeable and r.flags.owndata is False
    r[0] = 0  # writable


def peak_rss_kib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    raise RuntimeError("no VmHWM")


def reset_peak_rss():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def test_no_copy_of_a_large_input_by_peak_rss(gpu, rng):
    n = 16_000_000  # 192 MB of float32 points
    p = np.ones((n, 3), np.float32)
    m = np.eye(4)
    gpu.transform_points(m, p[:1000])  # pipelines created
    gc.collect()
    if not reset_peak_rss():
        pytest.skip("cannot reset the peak RSS here")
    base = peak_rss_kib()
    r = gpu.transform_points(m, p)
    grown = (peak_rss_kib() - base) * 1024
    # The result (192 MB) must exist; a copy of the input would add another 192 MB.
    assert grown < p.nbytes * 1.5, grown
    assert r[-1].tolist() == [1, 1, 1]


def test_fortran_order_is_converted_not_scrambled(gpu, rng):
    p = np.asfortranarray(rng.normal(size=(1000, 3)).astype(np.float32))
    assert p.flags.f_contiguous and not p.flags.c_contiguous
    m = affine_matrix(rng)
    r, d = stats_delta(gpu, lambda: gpu.transform_points(m, p))
    assert d["converted_arrays"] == 1
    assert np.allclose(r, gpu.transform_points(m, np.ascontiguousarray(p)), atol=0, rtol=0)
    with pytest.raises(TypeError, match="not C-contiguous"):
        gpu.transform_points(m, p, strict=True)


@pytest.mark.parametrize(
    "make",
    [
        lambda p: p.astype(np.float16),
        lambda p: p.astype(">f4"),
        lambda p: np.repeat(p, 2, axis=0)[::2],
    ],
    ids=["float16", "big-endian", "strided"],
)
def test_other_inputs_are_converted_once(gpu, rng, make):
    p = rng.normal(size=(999, 3)).astype(np.float32)
    x = make(p)
    want = np.asarray(x, np.float64)
    r, d = stats_delta(gpu, lambda: gpu.transform_points(np.eye(4), x))
    assert d["converted_arrays"] == 1 and d["borrowed_arrays"] == 0
    assert r.dtype == np.float32
    assert np.array_equal(r, want.astype(np.float32))
    with pytest.raises(TypeError):
        gpu.transform_points(np.eye(4), x, strict=True)


@pytest.mark.parametrize(
    "make, converted",
    [
        (lambda p: p.astype(np.float64), 0),
        (lambda p: (p * 100).astype(np.int32), 1),
        (lambda p: p.astype(np.float64).tolist(), 1),
    ],
    ids=["float64", "int32", "list"],
)
def test_float64_inputs_keep_float64(gpu, rng, make, converted):
    # numpy's rule: what float32 promotes with to float64 gives float64, through the f64 path;
    # C-ordered float64 is read there in place.
    p = rng.normal(size=(999, 3)).astype(np.float32)
    x = make(p)
    want = np.asarray(x, np.float64)
    r, d = stats_delta(gpu, lambda: gpu.transform_points(np.eye(4), x))
    assert d["converted_arrays"] == converted and d["borrowed_arrays"] == 1 - converted
    assert r.dtype == np.float64
    assert np.array_equal(r, want)
    assert gpu.transform_points(np.eye(4), x, dtype=np.float32).dtype == np.float32
    if converted:
        with pytest.raises(TypeError):
            gpu.transform_points(np.eye(4), x, strict=True)


def test_strict_gpu_default(gpu):
    g = vkxform.Gpu(strict=True)
    with pytest.raises(TypeError, match="dtype"):
        g.rotate_vectors([0, 0, 0, 1], np.ones((3, 3), np.float16))
    assert g.rotate_vectors([0, 0, 0, 1], np.ones((3, 3), np.float16), strict=False).shape == (3, 3)
    # float64 is read in place by the f64 path: nothing to refuse.
    assert g.rotate_vectors([0, 0, 0, 1], np.ones((3, 3))).dtype == np.float64
    assert g.rotate_vectors([0, 0, 0, 1], np.ones((3, 3), np.float32)).shape == (3, 3)


def test_misaligned_quaternions_are_copied(gpu, rng):
    q = random_quats(rng, 100)
    buf = np.zeros(100 * 4 + 1, np.float32)
    mis = buf[1:].reshape(100, 4)
    mis[:] = q
    assert mis.ctypes.data % 16 != 0
    r, d = stats_delta(gpu, lambda: gpu.quat_normalize_each(mis))
    assert d["converted_arrays"] == 1
    assert np.array_equal(r, gpu.quat_normalize_each(q))


def test_read_only_input_is_borrowed(gpu, rng):
    p = rng.normal(size=(5000, 3)).astype(np.float32)
    p.flags.writeable = False  # as Ray hands batches over
    r, d = stats_delta(gpu, lambda: gpu.rotate_vectors([0, 0, 0, 1], p))
    assert d["borrowed_arrays"] == 1 and np.array_equal(r, p)


def test_wrong_shapes_and_dtypes_name_the_argument(gpu):
    cases = [
        (lambda: gpu.transform_points(np.eye(4), np.ones((5, 2), np.float32)), "points", "(5, 2)"),
        (lambda: gpu.transform_points(np.eye(4), np.ones(7, np.float32)), "points", "(7,)"),
        (lambda: gpu.rotate_vectors_each(np.ones((5, 3)), np.ones((5, 3))), "qs", "(5, 3)"),
        (lambda: gpu.transform_points(np.eye(4), np.ones((5, 3), complex)), "points", "complex128"),
        (lambda: gpu.transform_points(np.eye(4), np.array([["a", "b", "c"]])), "points", "<U1"),
        (lambda: gpu.quat_mul_each(np.ones((6, 4)), np.ones((2, 3, 4))), "b", "(2, 3)"),
        (lambda: gpu.transform_points_each(np.ones((5, 3, 3)), np.ones((5, 3))), "ms", "(5, 3, 3)"),
    ]
    for f, arg, shape in cases:
        with pytest.raises(vkxform.InvalidInputError) as e:
            f()
        assert e.value.argument == arg, e.value
        assert shape in str(e.value), e.value
        assert isinstance(e.value, ValueError)


def test_empty_and_single_inputs(gpu):
    for f in (
        lambda a: gpu.transform_points(np.eye(4), a),
        lambda a: gpu.rotate_vectors([0, 0, 0, 1], a),
        lambda a: gpu.transform_normals(np.eye(4), a),
    ):
        e = f(np.zeros((0, 3), np.float32))
        assert e.shape == (0, 3) and e.dtype == np.float32
        assert f(np.ones((1, 3), np.float32)).tolist() == [[1, 1, 1]]
    assert gpu.slerp_each(np.zeros((0, 4)), np.zeros((0, 4)), np.zeros(0)).shape == (0, 4)
    assert gpu.quats_to_matrix(np.zeros((0, 4)), dim=4).shape == (0, 4, 4)


def test_out_arrays(gpu, rng):
    p = rng.normal(size=(3000, 3)).astype(np.float32)
    m = affine_matrix(rng)
    want = gpu.transform_points(m, p)
    out = np.empty_like(p)
    assert gpu.transform_points(m, p, out=out) is out and np.array_equal(out, want)
    # A strided out is assigned, as numpy does.
    big = np.zeros((3000, 6), np.float32)
    gpu.transform_points(m, p, out=big[:, ::2])
    assert np.array_equal(big[:, ::2], want) and (big[:, 1::2] == 0).all()
    # In place: out is the input.
    q = p.copy()
    gpu.transform_points(m, q, out=q)
    assert np.array_equal(q, want)
    # C-ordered matrices as out.
    qs = random_quats(rng, 100)
    mats = np.zeros((100, 4, 4), np.float32)
    gpu.quats_to_matrix(qs, dim=4, out=mats)
    assert mats.flags.c_contiguous and np.array_equal(mats, gpu.quats_to_matrix(qs, dim=4))
    # A float64 out asks for the float64 result.
    out64 = np.empty((3000, 3))
    assert gpu.transform_points(m, p, out=out64) is out64
    assert np.abs(out64 - want).max() < 1e-4
    for bad, why in [
        (np.empty((3000, 3), np.int32), "float32"),
        (np.empty((2999, 3), np.float32), "(3000, 3)"),
        ([[0.0] * 3] * 3000, "numpy array"),
    ]:
        with pytest.raises(vkxform.InvalidInputError) as e:
            gpu.transform_points(m, p, out=bad)
        assert e.value.argument == "out" and why in str(e.value)
    ro = np.empty_like(p)
    ro.flags.writeable = False
    with pytest.raises(vkxform.InvalidInputError, match="read-only"):
        gpu.transform_points(m, p, out=ro)


def test_out_is_unchanged_when_the_call_fails(gpu, rng):
    qs = random_quats(rng, 10_000)
    qs[5000] = 0
    out = np.full((10_000, 3), 7.0, np.float32)
    with pytest.raises(vkxform.InvalidInputError):
        gpu.rotate_vectors_each(qs, np.ones((10_000, 3), np.float32), out=out)
    assert (out == 7).all()


def test_env_device_selection(monkeypatch):
    monkeypatch.setenv("VKXFORM_DEVICE", "no such device")
    with pytest.raises(vkxform.NoDeviceError) as e:
        vkxform.Gpu()
    assert "no such device" in str(e.value)
    monkeypatch.setenv("VKXFORM_DEVICE", "0")
    assert vkxform.Gpu().device["index"] == 0
    assert os.environ["VKXFORM_DEVICE"] == "0"
