"""Threads (the GIL is released), errors as Python exceptions, device listing and selection."""

import pickle
import threading
import time

import numpy as np
import pytest
from conftest import affine_matrix, random_quats

import vkxform


def test_eight_threads_share_one_gpu(gpu):
    m = affine_matrix(np.random.default_rng(0))
    results = {}
    errors = []

    def work(k):
        try:
            rng = np.random.default_rng(k)
            for it in range(6):
                p = rng.normal(size=(200_000 + 1000 * k, 3)).astype(np.float32)
                q = random_quats(rng, len(p))
                r = gpu.rotate_vectors_each(q, gpu.transform_points(m, p))
                want = gpu.rotate_vectors_each(q, p @ m[:3, :3].T.astype(np.float32) + m[:3, 3].astype(np.float32))
                assert np.abs(r - want).max() < 1e-3
                d = gpu.array(p)
                assert np.array_equal(gpu.transform_points(m, d).numpy(), gpu.transform_points(m, p))
            results[k] = True
        except Exception as e:  # noqa: BLE001 (reported below)
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert len(results) == 8


def test_the_gil_is_released_during_a_call(gpu):
    p = np.ones((16_000_000, 3), np.float32)
    gpu.transform_points(np.eye(4), p[:10])
    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1
            time.sleep(0)

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.01)
    before = ticks
    for _ in range(3):
        gpu.transform_points(np.eye(4), p)
    during = ticks - before
    stop.set()
    t.join()
    assert during > 100, during  # the other thread ran while the device worked


def test_timeout_is_a_timeout_error():
    g = vkxform.Gpu(timeout=1e-6)
    with pytest.raises(vkxform.TimeoutError) as e:
        g.transform_points(np.eye(4), np.ones((8_000_000, 3), np.float32))
    assert isinstance(e.value, TimeoutError) and e.value.timeout == pytest.approx(1e-6)


def test_out_of_memory_is_a_memory_error(gpu):
    with pytest.raises((vkxform.OutOfMemoryError, vkxform.UnsupportedError, vkxform.InvalidInputError)) as e:
        gpu.zeros(1 << 40, "mat4")
    if isinstance(e.value, vkxform.OutOfMemoryError):
        assert isinstance(e.value, MemoryError)


def test_no_device_error_has_the_hint():
    with pytest.raises(vkxform.NoDeviceError) as e:
        vkxform.Gpu(device="no such device")
    assert "no such device" in e.value.reason and "VKXFORM_DEVICE" in e.value.hint
    assert isinstance(e.value, vkxform.VkxformError)
    assert "apt-get install" in vkxform.INSTALL_HINT


def test_errors_pickle_with_their_fields(gpu):
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.rotate_vectors_each(np.zeros((3, 4)), np.ones((3, 3)))
    e2 = pickle.loads(pickle.dumps(e.value))
    assert (type(e2), e2.argument, e2.index, e2.reason, str(e2)) == (
        vkxform.InvalidInputError,
        "qs",
        0,
        e.value.reason,
        str(e.value),
    )
    t = pickle.loads(pickle.dumps(vkxform.TimeoutError("m", 2.0, "waiting")))
    assert (t.timeout, t.during) == (2.0, "waiting")


def test_devices_and_selection_by_uuid():
    devs = vkxform.devices()
    assert devs and sum(d["chosen"] for d in devs) == 1
    d = next(d for d in devs if d["chosen"])
    assert {"name", "device_type", "uuid", "pci", "external_memory_host", "reason"} <= set(d)
    assert len(d["uuid"]) == 32
    g = vkxform.Gpu(device=f"uuid:{d['uuid']}")
    assert g.device["uuid"] == d["uuid"]
    dashed = d["uuid"][:8] + "-" + d["uuid"][8:12] + "-" + d["uuid"][12:16] + "-" + d["uuid"][16:20] + "-" + d["uuid"][20:]
    assert vkxform.Gpu(device="uuid:GPU-" + dashed.upper()).device["index"] == d["index"]
    assert vkxform.Gpu(device=d["index"]).device["uuid"] == d["uuid"]
    with pytest.raises(vkxform.NoDeviceError):
        vkxform.Gpu(device="uuid:" + "0" * 31 + "1")
    with pytest.raises(vkxform.NoDeviceError):
        vkxform.Gpu(device="pci:0000:ff:1f.7")
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.Gpu(device="uuid:1234")
    assert e.value.argument == "device"
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.Gpu(device="pci:zz")
    assert e.value.argument == "device"
    sel = vkxform.devices(device="no such device")
    assert not any(x["chosen"] for x in sel)


def test_options(gpu):
    g = vkxform.Gpu(memory_budget="64M", zero_copy=False, validation=False)
    assert not g.zero_copy and not g.validation
    r = g.transform_points(np.eye(4), np.ones((3_000_000, 3), np.float32))
    assert g.stats()["imported"] == 0 and r[-1].tolist() == [1, 1, 1]
    for kw, arg in [({"memory_budget": "lots"}, "memory_budget"), ({"timeout": -1.0}, "timeout"), ({"device": 1.5}, "device")]:
        with pytest.raises(vkxform.InvalidInputError) as e:
            vkxform.Gpu(**kw)
        assert e.value.argument == arg
