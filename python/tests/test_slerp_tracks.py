"""SLERP and keyframe tracks against scipy's Slerp (one Slerp per pair or track, as scipy
users must)."""

import numpy as np
import pytest
from conftest import quat_close, random_quats
from scipy.spatial.transform import Rotation, Slerp

import vkxform


def test_slerp_pairs_match_scipy(gpu, rng):
    n = 2000
    a, b = random_quats(rng, n), random_quats(rng, n)
    t = rng.uniform(0, 1, size=n).astype(np.float32)
    got = gpu.slerp_each(a, b, t)
    for i in range(0, n, 7):
        s = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([a[i], b[i]]).astype(np.float64)))
        assert quat_close(got[i], s(float(t[i])).as_quat()) < 1e-6, i
    assert np.abs(np.linalg.norm(got, axis=1) - 1).max() < 1e-6


def test_slerp_scalar_t_extrapolation_and_rotations(gpu, rng):
    a, b = Rotation.random(100, random_state=1), Rotation.random(100, random_state=2)
    mid = gpu.slerp_each(a, b, 0.5)
    assert mid.shape == (100, 4)
    qa, qb = a.as_quat(), b.as_quat()
    # Extrapolation past b continues at the same angular speed: angle(a, slerp(2)) = 2 angle(a, b)
    # (mod the half turn), shorter arc.
    far = gpu.slerp_each(qa, qb, np.full(100, 2.0, np.float32))
    ang_ab = (Rotation.from_quat(qa).inv() * Rotation.from_quat(qb)).magnitude()
    ang_far = (Rotation.from_quat(qa).inv() * Rotation.from_quat(far.astype(np.float64))).magnitude()
    want = np.where(2 * ang_ab <= np.pi, 2 * ang_ab, 2 * np.pi - 2 * ang_ab)
    assert np.abs(ang_far - want).max() < 1e-5
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.slerp_each(qa, qb, np.r_[np.zeros(50), np.nan, np.zeros(49)])
    assert (e.value.argument, e.value.index) == ("t", 50)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.slerp_each(qa, qb[:99], 0.5)
    assert e.value.argument == "b" and "99" in e.value.reason


def test_nlerp_is_normalised_lerp(gpu, rng):
    a, b = random_quats(rng, 1000), random_quats(rng, 1000)
    t = rng.uniform(0, 1, size=1000).astype(np.float32)
    got = gpu.nlerp_each(a, b, t)
    a64, b64 = a.astype(np.float64), b.astype(np.float64)
    b64 = np.where((a64 * b64).sum(axis=1, keepdims=True) < 0, -b64, b64)
    want = a64 + t[:, None] * (b64 - a64)
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    assert quat_close(got, want) < 1e-6


def make_tracks(rng, ntracks=20, nkeys=12):
    pairs = []
    for k in range(ntracks):
        times = np.cumsum(rng.uniform(0.1, 1.0, size=nkeys)).astype(np.float32)
        keys = random_quats(rng, nkeys)
        pairs.append((times, keys))
    return pairs


def test_sample_tracks_match_scipy_slerp(gpu, rng):
    pairs = make_tracks(rng)
    tracks = vkxform.RotationTracks(pairs)
    assert len(tracks) == 20 and tracks.key_count == 240
    times = np.linspace(-1, 14, 301).astype(np.float32)
    got = gpu.sample_tracks(tracks, times)
    assert got.shape == (301, 20, 4)
    for i, (kt, kq) in enumerate(pairs):
        s = Slerp(kt.astype(np.float64), Rotation.from_quat(kq.astype(np.float64)))
        clamped = np.clip(times, kt[0], kt[-1]).astype(np.float64)
        assert quat_close(got[:, i], s(clamped).as_quat()) < 2e-6, i
    # Uploaded once, sampled again: the same result.
    up = gpu.upload_tracks(tracks)
    assert np.array_equal(gpu.sample_tracks(up, times), got)
    # A key time returns that key exactly (normalised, hemisphere fixed).
    t0, k0 = tracks.track(3)
    at = gpu.sample_tracks(tracks, t0)
    assert np.array_equal(at[:, 3], k0)


def test_loop_step_and_per_item_sampling(gpu, rng):
    pairs = make_tracks(rng, ntracks=5, nkeys=6)
    tracks = vkxform.RotationTracks(pairs)
    kt, kq = pairs[2]
    period = float(kt[-1] - kt[0])
    t = np.float32(kt[0] + 0.3 * period)
    looped = gpu.sample_tracks(tracks, np.array([t + 3 * period], np.float32), extrapolation="loop")
    plain = gpu.sample_tracks(tracks, np.array([t], np.float32))
    assert quat_close(looped[0, 2], plain[0, 2]) < 1e-4
    step = gpu.sample_tracks(tracks, np.array([kt[1] + 1e-3], np.float32), interpolation="step")
    assert quat_close(step[0, 2], tracks.track(2)[1][1]) == 0
    track = rng.integers(0, 5, size=1000).astype(np.uint32)
    time = rng.uniform(0, 5, size=1000).astype(np.float32)
    at = gpu.sample_tracks_at(tracks, track, time)
    grid = gpu.sample_tracks(tracks, time)
    assert np.array_equal(at, grid[np.arange(1000), track])
    assert np.array_equal(gpu.sample_tracks_at(tracks, track.astype(np.int64), time), at)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.sample_tracks_at(tracks, np.r_[track[:9], 5], time[:10])
    assert (e.value.argument, e.value.index) == ("track", 9)
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.sample_tracks(tracks, time, interpolation="cubic")
    assert e.value.argument == "interpolation"


def test_track_errors_name_track_and_key(rng):
    good = (np.array([0.0, 1.0], np.float32), random_quats(rng, 2))
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.RotationTracks([good, (np.array([0.0, 0.0], np.float32), random_quats(rng, 2))])
    assert (e.value.argument, e.value.index) == ("tracks[1].times", 1)
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.RotationTracks([good, (np.array([0.0, 1.0]), np.zeros((2, 4)))])
    assert (e.value.argument, e.value.index) == ("tracks[1].keys", 0)
    with pytest.raises(vkxform.InvalidInputError) as e:
        vkxform.RotationTracks([good, (np.array([0.0, 1.0]), np.zeros((2, 3)))])
    assert e.value.argument == "tracks[1].keys" and "(2, 3)" in e.value.reason
    # Rotation objects as keys.
    t = vkxform.RotationTracks([(np.array([0.0, 1.0]), Rotation.random(2, random_state=0))])
    assert len(t) == 1


def test_from_arrays_and_poses(gpu, rng):
    ntracks, nkeys = 7, 9
    times = np.linspace(0, 2, nkeys).astype(np.float32)
    rots = np.stack([random_quats(rng, nkeys) for _ in range(ntracks)])
    trans = rng.normal(size=(ntracks, nkeys, 3)).astype(np.float32)
    scales = rng.uniform(0.5, 2, size=(ntracks, nkeys, 3)).astype(np.float32)
    tt = vkxform.TransformTracks(
        vkxform.RotationTracks.from_arrays(times, rots),
        vkxform.Vec3Tracks.from_arrays(times, trans),
        vkxform.Vec3Tracks.from_arrays(np.tile(times, (ntracks, 1)), scales),
    )
    st = rng.uniform(-0.5, 2.5, size=40).astype(np.float32)
    poses = gpu.sample_poses(tt, st)
    assert poses.shape == (40, ntracks, 4, 4)
    up = gpu.upload_tracks(tt)
    assert up.has_poses and np.array_equal(gpu.sample_poses(up, st), poses)
    rq = gpu.sample_tracks(tt, st)
    for i in range(ntracks):
        c = np.clip(st, times[0], times[-1]).astype(np.float64)
        tr = np.stack([np.interp(c, times, trans[i, :, k]) for k in range(3)], axis=1)
        sc = np.stack([np.interp(c, times, scales[i, :, k]) for k in range(3)], axis=1)
        r = Rotation.from_quat(rq[:, i].astype(np.float64)).as_matrix()
        want = np.zeros((40, 4, 4))
        want[:, :3, :3] = r * sc[:, None, :]
        want[:, :3, 3] = tr
        want[:, 3, 3] = 1
        assert np.abs(poses[:, i] - want).max() < 1e-5, i
    # Poses feed transform_points_each as they are (column-major per matrix: read in place).
    p = rng.normal(size=(40, 3)).astype(np.float32)
    moved = gpu.transform_points_each(poses[:, 0], p)
    assert np.abs(moved - (np.einsum("nij,nj->ni", poses[:, 0, :3, :3], p) + poses[:, 0, :3, 3])).max() < 1e-5
    with pytest.raises(vkxform.InvalidInputError) as e:
        gpu.sample_poses(gpu.upload_tracks(tt.rotations), st)
    assert e.value.argument == "tracks"
