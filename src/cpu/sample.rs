//! CPU reference sampling of keyframe tracks.
//!
//! Time mapping for a track with key times `t0 < ... < t(k-1)`:
//! * [`Extrapolation::Clamp`]: `t <= t0` gives key 0, `t >= t(k-1)` the last key.
//! * [`Extrapolation::Loop`]: times inside `[t0, t(k-1))` are used as they are;
//!   others are mapped into that range by floor-mod with period `t(k-1) - t0`
//!   (so `t(k-1)` itself maps to key 0). A single-key track always gives key 0.
//!   Should rounding put a mapped time outside the range (only possible within
//!   one ulp of the seam), it is snapped to `t0`.
//!
//! Inside the range the segment `times[i] <= t < times[i + 1]` is found as on the device:
//! first guessed from the track's key spacing and checked against the two key times, and only
//! where the guess misses by a binary search (upper bound). Either way the segment is the
//! same. The local `u = (t - times[i]) / (times[i + 1] - times[i])` is in `[0, 1)`. `u == 0` (a time equal to a key time) returns that key bit for bit;
//! [`Interpolation::Step`] returns key `i`; Slerp / Nlerp interpolate rotations with
//! [`slerp_arc_f32`] / [`nlerp_arc_f32`] (the keys' hemispheres were fixed when the tracks
//! were built, with [`crate::cpu::slerp::hemisphere_sign`], so deciding again would never
//! flip one: the device does not either); translation and scale are always linear
//! (except with Step).
//!
//! Sample times must be finite: NaN or infinite times are rejected with
//! `Error::InvalidInput` naming the argument and the element index, before any
//! sampling is done.

use glam::{DQuat, DVec3, Mat4, Quat, Vec3};
use rayon::prelude::*;

use crate::cpu::slerp::{nlerp_arc_f32, nlerp_arc_f64, slerp_arc_f32, slerp_arc_f64};
use crate::tracks::{
    check_sample_times, Extrapolation, Interpolation, RotationTracks, SampleOptions, Tracks, TransformTracks,
    Vec3Tracks,
};
use crate::Error;

/// Largest `f32` below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

/// Samples every track at every time: `out[j * tracks.len() + i]` is track `i`
/// at `times[j]`. Single-threaded.
///
/// Errors: a non-finite `times[j]` (`argument` `"times"`, `index` `j`), or an
/// output too large to allocate (`argument` `"times"`).
pub fn sample_tracks(
    tracks: &RotationTracks,
    times: &[f32],
    opts: SampleOptions,
) -> Result<Vec<Quat>, Error> {
    check_sample_times("times", times)?;
    require_tangents(opts, tracks.has_tangents())?;
    let n = tracks.len();
    let mut out = alloc_output::<Quat>(n, times.len())?;
    for &t in times {
        for i in 0..n {
            out.push(sample_rotation(tracks, i, t, opts));
        }
    }
    Ok(out)
}

/// [`sample_tracks`] into `out` (`tracks.len() * times.len()` elements); on error `out` is
/// unchanged.
pub fn sample_tracks_into(
    tracks: &RotationTracks,
    times: &[f32],
    opts: SampleOptions,
    out: &mut [Quat],
) -> Result<(), Error> {
    check_sample_times("times", times)?;
    let n = tracks.len();
    crate::error::check_len("out", out.len(), "tracks x times", n.saturating_mul(times.len()))?;
    if n == 0 {
        return Ok(());
    }
    for (row, &t) in out.chunks_exact_mut(n).zip(times) {
        for (i, o) in row.iter_mut().enumerate() {
            *o = sample_rotation(tracks, i, t, opts);
        }
    }
    Ok(())
}

/// Same as [`sample_tracks`] (bit-for-bit identical output), parallelised with
/// rayon over blocks of sample times.
pub fn sample_tracks_rayon(
    tracks: &RotationTracks,
    times: &[f32],
    opts: SampleOptions,
) -> Result<Vec<Quat>, Error> {
    check_sample_times("times", times)?;
    require_tangents(opts, tracks.has_tangents())?;
    let n = tracks.len();
    let mut out = alloc_output::<Quat>(n, times.len())?;
    out.resize(n * times.len(), Quat::IDENTITY);
    if n == 0 || times.is_empty() {
        return Ok(out);
    }
    // About 4096 samples per task, at least one time per task.
    let rows = (4096 / n).max(1);
    out.par_chunks_mut(rows * n)
        .zip(times.par_chunks(rows))
        .for_each(|(block, ts)| {
            for (row, &t) in block.chunks_mut(n).zip(ts) {
                for (i, q) in row.iter_mut().enumerate() {
                    *q = sample_rotation(tracks, i, t, opts);
                }
            }
        });
    Ok(out)
}

/// Samples one `(track[j], time[j])` pair per output element.
///
/// Errors (checked before sampling): `track` and `time` lengths differ
/// (`argument` is the longer one, `index` the first element without a partner);
/// `track[j] >= tracks.len()` (`argument` `"track"`, `index` `j`); non-finite
/// `time[j]` (`argument` `"time"`, `index` `j`).
pub fn sample_tracks_at(
    tracks: &RotationTracks,
    track: &[u32],
    time: &[f32],
    opts: SampleOptions,
) -> Result<Vec<Quat>, Error> {
    require_tangents(opts, tracks.has_tangents())?;
    if track.len() != time.len() {
        let (longer, m) = if track.len() > time.len() {
            ("track", time.len())
        } else {
            ("time", track.len())
        };
        return Err(Error::invalid(
            longer,
            Some(m),
            format!("track has {} entries but time has {}", track.len(), time.len()),
        ));
    }
    let n = tracks.len();
    for (j, (&i, &t)) in track.iter().zip(time).enumerate() {
        if i as usize >= n {
            return Err(Error::invalid(
                "track",
                Some(j),
                format!("track index {i} out of range for {n} tracks"),
            ));
        }
        if !t.is_finite() {
            return Err(Error::invalid("time", Some(j), format!("time {t} is not finite")));
        }
    }
    let mut out = alloc_output::<Quat>(1, time.len())?;
    out.extend(
        track
            .iter()
            .zip(time)
            .map(|(&i, &t)| sample_rotation(tracks, i as usize, t, opts)),
    );
    Ok(out)
}

/// Samples full transforms: `out[j * tracks.len() + i]` is `T * R * S` of track
/// `i` at `times[j]` (`Mat4::from_scale_rotation_translation`). Rotation is
/// interpolated as `opts` says; translation and scale linearly (held with
/// [`Interpolation::Step`]); each channel uses its own key times.
///
/// Errors as for [`sample_tracks`].
pub fn sample_poses(
    tracks: &TransformTracks,
    times: &[f32],
    opts: SampleOptions,
) -> Result<Vec<Mat4>, Error> {
    check_sample_times("times", times)?;
    require_tangents(opts, tracks.has_tangents())?;
    let n = tracks.len();
    let mut out = alloc_output::<Mat4>(n, times.len())?;
    for &t in times {
        for i in 0..n {
            let r = sample_rotation(tracks.rotations(), i, t, opts);
            let tr = sample_vec3(tracks.translations(), i, t, opts);
            let s = sample_vec3(tracks.scales(), i, t, opts);
            out.push(Mat4::from_scale_rotation_translation(s, r, tr));
        }
    }
    Ok(out)
}

/// `f64` reference for [`sample_tracks`]: same layout and conventions, with the
/// time mapping, local parameter and interpolation ([`slerp_arc_f64`] /
/// [`nlerp_arc_f64`]) all done in `f64` on the stored keys. The keys' hemispheres were fixed
/// when the tracks were built, with the decision the samplers make, so the `f64` reference
/// follows the stored arc rather than deciding again.
pub fn sample_tracks_f64(
    tracks: &RotationTracks,
    times: &[f32],
    opts: SampleOptions,
) -> Result<Vec<DQuat>, Error> {
    check_sample_times("times", times)?;
    require_tangents(opts, tracks.has_tangents())?;
    let n = tracks.len();
    let mut out = alloc_output::<DQuat>(n, times.len())?;
    for &t in times {
        for i in 0..n {
            out.push(rotation_at_f64(
                tracks,
                i,
                t,
                opts.interpolation,
                opts.extrapolation,
            ));
        }
    }
    Ok(out)
}

/// [`Interpolation::CubicSpline`] needs tangents on every track.
pub(crate) fn require_tangents(opts: SampleOptions, has_tangents: bool) -> Result<(), Error> {
    if opts.interpolation == Interpolation::CubicSpline && !has_tangents {
        return Err(Error::invalid(
            "tracks",
            None,
            "CubicSpline needs tangents on every track: build the tracks with with_tangents",
        ));
    }
    Ok(())
}

/// The cubic Hermite basis at `u` applied to two keys and their tangents over a segment of
/// `dt`, in the association order of the device: `p0 h00 + m0 h10 dt + p1 h01 + m1 h11 dt`.
#[inline]
pub(crate) fn hermite<T>(p0: T, m0: T, p1: T, m1: T, u: f32, dt: f32) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    let v = 1.0 - u;
    let u2 = u * u;
    let h00 = (1.0 + 2.0 * u) * (v * v);
    let h10 = u * (v * v);
    let h01 = u2 * (3.0 - 2.0 * u);
    let h11 = u2 * (u - 1.0);
    p0 * h00 + m0 * (h10 * dt) + p1 * h01 + m1 * (h11 * dt)
}

/// [`hermite`] in f64.
pub(crate) fn hermite_f64<T>(p0: T, m0: T, p1: T, m1: T, u: f64, dt: f64) -> T
where
    T: std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    let v = 1.0 - u;
    let u2 = u * u;
    p0 * ((1.0 + 2.0 * u) * v * v)
        + m0 * (u * v * v * dt)
        + p1 * (u2 * (3.0 - 2.0 * u))
        + m1 * (u2 * (u - 1.0) * dt)
}

/// Out-tangent of key `k` and in-tangent of key `k + 1` of track `i`, and the segment length.
#[inline]
fn cubic_tangents<K: Copy>(tracks: &Tracks<K>, i: usize, k: usize) -> (K, K, f32) {
    let g = tracks.offsets()[i] as usize + k;
    let tangents = tracks.tangents().expect("cubic tracks have tangent storage");
    let times = tracks.times();
    (tangents[2 * g + 1], tangents[2 * g + 2], times[g + 1] - times[g])
}

/// Rotation of track `i` at time `t` in f64 (`i` in range, `t` finite; cubic tracks with
/// tangent storage).
pub(crate) fn rotation_at_f64(
    tracks: &RotationTracks,
    i: usize,
    t: f32,
    interpolation: Interpolation,
    extrapolation: Extrapolation,
) -> DQuat {
    let (ts, ks) = tracks.track(i).expect("track index in range");
    let (k, u) = locate_f64(ts, t as f64, extrapolation);
    let a = ks[k].as_dquat();
    if u == 0.0 || interpolation == Interpolation::Step {
        return a;
    }
    let b = ks[k + 1].as_dquat();
    match interpolation {
        // The keys' hemispheres were fixed when the tracks were built.
        Interpolation::Nlerp => nlerp_arc_f64(a, b, u),
        Interpolation::CubicSpline => {
            let (m0, m1, _) = cubic_tangents(tracks, i, k);
            let dt = ts[k + 1] as f64 - ts[k] as f64;
            hermite_f64(a, m0.as_dquat(), b, m1.as_dquat(), u, dt).normalize()
        }
        _ => slerp_arc_f64(a, b, u),
    }
}

/// Value of `Vec3` track `i` at time `t` in f64.
pub(crate) fn vec3_at_f64(
    tracks: &Vec3Tracks,
    i: usize,
    t: f32,
    interpolation: Interpolation,
    extrapolation: Extrapolation,
) -> DVec3 {
    let (ts, ks) = tracks.track(i).expect("track index in range");
    let (k, u) = locate_f64(ts, t as f64, extrapolation);
    let a = ks[k].as_dvec3();
    if u == 0.0 || interpolation == Interpolation::Step {
        return a;
    }
    let b = ks[k + 1].as_dvec3();
    match interpolation {
        Interpolation::CubicSpline => {
            let (m0, m1, _) = cubic_tangents(tracks, i, k);
            let dt = ts[k + 1] as f64 - ts[k] as f64;
            hermite_f64(a, m0.as_dvec3(), b, m1.as_dvec3(), u, dt)
        }
        _ => a * (1.0 - u) + b * u,
    }
}

/// Rotation of track `i` at time `t` (`i` in range, `t` finite).
#[inline]
fn sample_rotation(tracks: &RotationTracks, i: usize, t: f32, opts: SampleOptions) -> Quat {
    rotation_at(tracks, i, t, opts.interpolation, opts.extrapolation)
}

/// Rotation of track `i` at time `t` with the given modes (cubic tracks with tangent storage).
#[inline]
pub(crate) fn rotation_at(
    tracks: &RotationTracks,
    i: usize,
    t: f32,
    interpolation: Interpolation,
    extrapolation: Extrapolation,
) -> Quat {
    let (ts, ks) = tracks.track(i).expect("track index in range");
    let (k, u) = locate(ts, t, extrapolation);
    if u == 0.0 {
        return ks[k];
    }
    match interpolation {
        Interpolation::Step => ks[k],
        // The keys' hemispheres were fixed when the tracks were built.
        Interpolation::Nlerp => nlerp_arc_f32(ks[k], ks[k + 1], u),
        Interpolation::Slerp => slerp_arc_f32(ks[k], ks[k + 1], u),
        Interpolation::CubicSpline => {
            let (m0, m1, dt) = cubic_tangents(tracks, i, k);
            hermite(ks[k], m0, ks[k + 1], m1, u, dt).normalize()
        }
    }
}

/// Value of `Vec3` track `i` at time `t`: linear, or held with Step.
#[inline]
fn sample_vec3(tracks: &Vec3Tracks, i: usize, t: f32, opts: SampleOptions) -> Vec3 {
    vec3_at(tracks, i, t, opts.interpolation, opts.extrapolation)
}

/// Value of `Vec3` track `i` at time `t` with the given modes.
#[inline]
pub(crate) fn vec3_at(
    tracks: &Vec3Tracks,
    i: usize,
    t: f32,
    interpolation: Interpolation,
    extrapolation: Extrapolation,
) -> Vec3 {
    let (ts, ks) = tracks.track(i).expect("track index in range");
    let (k, u) = locate(ts, t, extrapolation);
    if u == 0.0 || interpolation == Interpolation::Step {
        return ks[k];
    }
    if interpolation == Interpolation::CubicSpline {
        let (m0, m1, dt) = cubic_tangents(tracks, i, k);
        return hermite(ks[k], m0, ks[k + 1], m1, u, dt);
    }
    // Convex form: cannot overflow for finite keys, exact at u = 0.
    ks[k] * (1.0 - u) + ks[k + 1] * u
}

/// Maps finite `t` onto a non-empty, strictly increasing, finite-span key
/// time array: returns `(i, u)` with `u` in `[0, 1)`; `u > 0` implies
/// `i + 1 < times.len()`.
#[inline]
fn locate(times: &[f32], t: f32, ext: Extrapolation) -> (usize, f32) {
    let last_i = times.len() - 1;
    let first = times[0];
    let last = times[last_i];
    let t = match ext {
        Extrapolation::Clamp => t,
        Extrapolation::Loop => {
            if last_i == 0 || (t >= first && t < last) {
                t
            } else {
                let period = last - first;
                let rel = t - first;
                let m = rel - period * (rel / period).floor();
                // Guard the seam against rounding (m == period, tiny negative m,
                // or NaN when `rel` overflowed): all of these are `first`.
                let m = if m >= 0.0 && m < period { m } else { 0.0 };
                let mapped = first + m;
                if mapped < last {
                    mapped
                } else {
                    first
                }
            }
        }
    };
    if t <= first {
        return (0, 0.0);
    }
    if t >= last {
        return (last_i, 0.0);
    }
    // first < t < last, so last_i >= 1. Guess the segment from the key spacing (exact for
    // evenly spaced keys) and check it; else binary search: the upper bound is in 1..=last_i.
    // The same segment either way, as on the device.
    let guess = ((t - first) * (last_i as f32 / (last - first))) as usize;
    let g = guess.min(last_i - 1);
    let i = if times[g] <= t && t < times[g + 1] {
        g
    } else {
        times.partition_point(|&x| x <= t) - 1
    };
    let u = (t - times[i]) / (times[i + 1] - times[i]);
    (i, u.min(ONE_BELOW))
}

/// `f64` version of [`locate`] (same conventions).
fn locate_f64(times: &[f32], t: f64, ext: Extrapolation) -> (usize, f64) {
    let last_i = times.len() - 1;
    let first = times[0] as f64;
    let last = times[last_i] as f64;
    let t = match ext {
        Extrapolation::Clamp => t,
        Extrapolation::Loop => {
            if last_i == 0 || (t >= first && t < last) {
                t
            } else {
                let mapped = first + (t - first).rem_euclid(last - first);
                if mapped < last {
                    mapped
                } else {
                    first
                }
            }
        }
    };
    if t <= first {
        return (0, 0.0);
    }
    if t >= last {
        return (last_i, 0.0);
    }
    let i = times.partition_point(|&x| (x as f64) <= t) - 1;
    let (a, b) = (times[i] as f64, times[i + 1] as f64);
    (i, (t - a) / (b - a))
}

/// Empty vector with room for `tracks * times` elements, or an error instead
/// of a capacity overflow / allocation abort.
fn alloc_output<T>(tracks: usize, times: usize) -> Result<Vec<T>, Error> {
    let too_large = || {
        Error::invalid(
            "times",
            None,
            format!("{times} times x {tracks} tracks is too large an output"),
        )
    };
    let total = tracks.checked_mul(times).ok_or_else(too_large)?;
    let mut v = Vec::new();
    v.try_reserve_exact(total).map_err(|_| too_large())?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::test_parts as parts;
    use glam::DVec3;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    const CLAMP_SLERP: SampleOptions = SampleOptions {
        interpolation: Interpolation::Slerp,
        extrapolation: Extrapolation::Clamp,
    };

    fn opts(interpolation: Interpolation, extrapolation: Extrapolation) -> SampleOptions {
        SampleOptions {
            interpolation,
            extrapolation,
        }
    }

    fn all_opts() -> Vec<SampleOptions> {
        let mut v = Vec::new();
        for i in [Interpolation::Slerp, Interpolation::Nlerp, Interpolation::Step] {
            for e in [Extrapolation::Clamp, Extrapolation::Loop] {
                v.push(opts(i, e));
            }
        }
        v
    }

    fn rand_quat(rng: &mut Pcg64) -> Quat {
        loop {
            let v = glam::Vec4::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            let n2 = v.length_squared();
            if n2 > 1e-3 && n2 <= 1.0 {
                return Quat::from_vec4(v / n2.sqrt());
            }
        }
    }

    /// Random track: `n` keys, random increasing times, random sign flips,
    /// and steps between consecutive rotations of at most ~1 rad.
    fn rand_track(rng: &mut Pcg64, n: usize) -> (Vec<f32>, Vec<Quat>) {
        let mut t = rng.gen_range(-5.0f32..5.0);
        let mut q = rand_quat(rng);
        let mut times = Vec::with_capacity(n);
        let mut keys = Vec::with_capacity(n);
        for _ in 0..n {
            times.push(t);
            keys.push(if rng.gen_bool(0.5) { -q } else { q });
            t += rng.gen_range(0.01f32..0.5);
            let axis = DVec3::new(rng.gen(), rng.gen(), rng.gen()).normalize_or_zero();
            let step = glam::DQuat::from_axis_angle(axis, rng.gen_range(0.0..2.0)).as_quat();
            q = (q * step).normalize();
        }
        (times, keys)
    }

    fn build(tracks: &[(Vec<f32>, Vec<Quat>)]) -> RotationTracks {
        RotationTracks::new(tracks.iter().map(|(t, k)| (&t[..], &k[..]))).unwrap()
    }

    fn s3_angle(p: DQuat, q: DQuat) -> f64 {
        let q = if p.dot(q) < 0.0 { -q } else { q };
        2.0 * ((p - q).length() * 0.5).min(1.0).asin()
    }

    fn bits(q: &[Quat]) -> Vec<[u32; 4]> {
        q.iter().map(|q| q.to_array().map(f32::to_bits)).collect()
    }

    /// One structure holding tracks of 1, 2, 1000 and a few random lengths.
    fn mixed_tracks(rng: &mut Pcg64) -> Vec<(Vec<f32>, Vec<Quat>)> {
        let mut lens = vec![1, 2, 1000, 1, 2];
        lens.extend((0..20).map(|_| rng.gen_range(1..60)));
        lens.iter().map(|&n| rand_track(rng, n)).collect()
    }

    #[test]
    fn hemisphere_fixed_and_never_long_arc() {
        let mut rng = Pcg64::seed_from_u64(1);
        let raw = mixed_tracks(&mut rng);
        let tr = build(&raw);
        for (i, (rt, rk)) in raw.iter().enumerate() {
            let (ts, ks) = tr.track(i).unwrap();
            assert_eq!(ts, &rt[..]);
            for k in 0..ks.len() {
                // Same rotation as the input key, unit length.
                let d = ks[k].dot(rk[k].normalize()).abs();
                assert!((d - 1.0).abs() < 1e-6);
                assert!((ks[k].length() - 1.0).abs() < 1e-6);
                if k > 0 {
                    assert!(ks[k - 1].dot(ks[k]) >= 0.0, "track {i} key {k} not fixed");
                }
            }
        }
        // Sampling stays on the short arc: angle(a, s) + angle(s, b) == angle(a, b).
        for &interp in &[Interpolation::Slerp, Interpolation::Nlerp] {
            for (i, (rt, _)) in raw.iter().enumerate() {
                let (_, ks) = tr.track(i).unwrap();
                for k in 0..rt.len().saturating_sub(1) {
                    let tm = [rt[k] + 0.3 * (rt[k + 1] - rt[k])];
                    let s = sample_tracks_at(&tr, &[i as u32], &tm, opts(interp, Extrapolation::Clamp))
                        .unwrap()[0]
                        .as_dquat();
                    let (a, b) = (ks[k].as_dquat(), ks[k + 1].as_dquat());
                    let sum = s3_angle(a, s) + s3_angle(s, b);
                    assert!(
                        (sum - s3_angle(a, b)).abs() < 2e-6,
                        "long arc at track {i} key {k}"
                    );
                    // And the sample is in the keys' hemisphere, not negated.
                    assert!(s.dot(a) > 0.0 && s.dot(b) > 0.0);
                }
            }
        }
    }

    #[test]
    fn exact_key_times_return_exact_keys() {
        let mut rng = Pcg64::seed_from_u64(2);
        let tr = build(&mixed_tracks(&mut rng));
        for o in all_opts() {
            for i in 0..tr.len() {
                let (ts, ks) = tr.track(i).unwrap();
                let got = sample_tracks_at(&tr, &vec![i as u32; ts.len()], ts, o).unwrap();
                for k in 0..ts.len() {
                    let expect = if o.extrapolation == Extrapolation::Loop && k == ts.len() - 1 && k > 0 {
                        ks[0] // the last key time is the loop seam
                    } else {
                        ks[k]
                    };
                    assert_eq!(bits(&[got[k]]), bits(&[expect]), "{o:?} track {i} key {k}");
                }
            }
        }
    }

    #[test]
    fn clamp_outside_range() {
        let mut rng = Pcg64::seed_from_u64(3);
        let tr = build(&mixed_tracks(&mut rng));
        for interp in [Interpolation::Slerp, Interpolation::Nlerp, Interpolation::Step] {
            let o = opts(interp, Extrapolation::Clamp);
            for i in 0..tr.len() {
                let (ts, ks) = tr.track(i).unwrap();
                let (t0, t1) = (ts[0], *ts.last().unwrap());
                let before = [-3e38, t0 - 100.0, t0 - 1e-3, t0];
                let after = [t1, t1 + 1e-3, t1 + 1000.0, 3e38];
                let times: Vec<f32> = before.iter().chain(&after).copied().collect();
                let out = sample_tracks_at(&tr, &[i as u32; 8], &times, o).unwrap();
                assert!(out[..4].iter().all(|&q| q == ks[0]), "{o:?} track {i}");
                assert!(out[4..].iter().all(|&q| q == ks[ks.len() - 1]), "{o:?} track {i}");
            }
        }
    }

    #[test]
    fn loop_outside_range_is_periodic() {
        let mut rng = Pcg64::seed_from_u64(4);
        let tr = build(&mixed_tracks(&mut rng));
        let mut checked = 0;
        for interp in [Interpolation::Slerp, Interpolation::Nlerp, Interpolation::Step] {
            let o = opts(interp, Extrapolation::Loop);
            for i in 0..tr.len() {
                let (ts, ks) = tr.track(i).unwrap();
                let (t0, t1) = (ts[0], *ts.last().unwrap());
                let at = |t: f32| sample_tracks_at(&tr, &[i as u32], &[t], o).unwrap()[0];
                // The first and the last key time both give key 0 (the seam).
                assert_eq!(at(t0), ks[0]);
                assert_eq!(at(t1), ks[0]);
                if ts.len() == 1 {
                    assert_eq!(at(t0 - 7.0), ks[0]);
                    assert_eq!(at(t0 + 1e6), ks[0]);
                    continue;
                }
                let p = (t1 - t0) as f64;
                // Fastest angular speed on S^3 in this track (rad / s).
                let speed = ts
                    .windows(2)
                    .zip(ks.windows(2))
                    .map(|(t, k)| s3_angle(k[0].as_dquat(), k[1].as_dquat()) / (t[1] - t[0]) as f64)
                    .fold(0.0, f64::max);
                for _ in 0..50 {
                    let n = [-3, -2, -1, 1, 2, 3][rng.gen_range(0..6)];
                    let outside = (rng.gen_range(t0 as f64..t1 as f64) + n as f64 * p) as f32;
                    let got = at(outside);
                    // f64 reference maps the same f32 time in f64; the f32 mapping
                    // is off by a few ulps of |t - t0|.
                    let reference = sample_tracks_f64(&tr, &[outside], o).unwrap()[i];
                    let time_err = 4.0 * f32::EPSILON as f64 * ((outside - t0) as f64).abs().max(p);
                    if interp == Interpolation::Step {
                        let mapped = t0 as f64 + (outside as f64 - t0 as f64).rem_euclid(p);
                        if ts.iter().any(|&k| (k as f64 - mapped).abs() <= time_err) {
                            continue; // rounding may legitimately pick the neighbouring key
                        }
                        assert_eq!(got.as_dquat(), reference, "{o:?} track {i} t={outside}");
                    } else {
                        let e = s3_angle(got.as_dquat(), reference);
                        assert!(e <= speed * time_err + 2e-6, "{o:?} track {i} t={outside}: {e:e}");
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 2000);
        // Hand-checked loop mapping on a 3-key track with period 2.
        let t = [1.0f32, 2.0, 3.0];
        let k = [
            Quat::IDENTITY,
            Quat::from_rotation_z(1.0),
            Quat::from_rotation_z(2.0),
        ];
        let tr = RotationTracks::new([(&t[..], &k[..])]).unwrap();
        let o = opts(Interpolation::Slerp, Extrapolation::Loop);
        let got = sample_tracks(&tr, &[-0.5, 3.0, 5.5, 0.0, -1.0], o).unwrap();
        let expect = [0.5f32, 0.0, 0.5, 1.0, 0.0].map(Quat::from_rotation_z);
        for (g, e) in got.iter().zip(expect) {
            assert!(g.abs_diff_eq(e, 1e-6), "{g:?} vs {e:?}");
        }
    }

    #[test]
    fn single_key_tracks() {
        let q = Quat::from_rotation_y(0.7);
        let tr = RotationTracks::new([(&[2.5f32][..], &[q][..])]).unwrap();
        for o in all_opts() {
            let out = sample_tracks(&tr, &[-1e30, 0.0, 2.5, 2.50001, 1e30], o).unwrap();
            for g in out {
                assert_eq!(g, tr.keys()[0]);
            }
        }
    }

    #[test]
    fn step_holds_previous_key() {
        let t = [0.0f32, 1.0, 3.0];
        let k = [
            Quat::IDENTITY,
            Quat::from_rotation_x(1.0),
            Quat::from_rotation_x(2.0),
        ];
        let tr = RotationTracks::new([(&t[..], &k[..])]).unwrap();
        let ks = tr.keys();
        let o = opts(Interpolation::Step, Extrapolation::Clamp);
        let out = sample_tracks(&tr, &[0.0, 0.5, 0.999_999, 1.0, 2.9, 3.0, 9.0], o).unwrap();
        assert_eq!(out, vec![ks[0], ks[0], ks[0], ks[1], ks[1], ks[2], ks[2]]);
    }

    #[test]
    fn interpolation_matches_math_functions() {
        let t = [0.0f32, 2.0];
        let (a, b) = (Quat::from_rotation_x(0.2), Quat::from_rotation_y(2.5));
        let tr = RotationTracks::new([(&t[..], &[a, b][..])]).unwrap();
        let (ka, kb) = (tr.keys()[0], tr.keys()[1]);
        let s = sample_tracks(&tr, &[0.5], CLAMP_SLERP).unwrap()[0];
        // The deciding forms agree: the stored keys are in one hemisphere.
        assert_eq!(s, crate::cpu::slerp::slerp_f32(ka, kb, 0.25));
        let n = sample_tracks(&tr, &[0.5], opts(Interpolation::Nlerp, Extrapolation::Clamp)).unwrap()[0];
        assert_eq!(n, crate::cpu::slerp::nlerp_f32(ka, kb, 0.25));
        assert!(s3_angle(s.as_dquat(), n.as_dquat()) > 1e-3);
        assert_eq!(SampleOptions::default(), CLAMP_SLERP);
    }

    #[test]
    fn mixed_lengths_match_f64_reference() {
        let mut rng = Pcg64::seed_from_u64(5);
        let tr = build(&mixed_tracks(&mut rng));
        // Clamp only: Loop far outside the range adds f32 time-mapping error
        // (checked separately in `loop_outside_range_is_periodic`).
        let times: Vec<f32> = (0..400).map(|_| rng.gen_range(-10.0f32..260.0)).collect();
        let mut worst = 0.0f64;
        for interp in [Interpolation::Slerp, Interpolation::Nlerp] {
            let o = opts(interp, Extrapolation::Clamp);
            let got = sample_tracks(&tr, &times, o).unwrap();
            let reference = sample_tracks_f64(&tr, &times, o).unwrap();
            assert_eq!(got.len(), times.len() * tr.len());
            for (g, r) in got.iter().zip(&reference) {
                worst = worst.max(s3_angle(g.as_dquat(), *r));
                assert!((g.length() - 1.0).abs() < 1e-6);
            }
        }
        println!("sample_tracks vs sample_tracks_f64: max S^3 angle {worst:e}");
        assert!(worst < 2e-5, "{worst:e}");
    }

    #[test]
    fn rayon_matches_single_thread_bit_for_bit() {
        let mut rng = Pcg64::seed_from_u64(6);
        let tr = build(&mixed_tracks(&mut rng));
        let times: Vec<f32> = (0..3000).map(|_| rng.gen_range(-10.0f32..260.0)).collect();
        for o in all_opts() {
            let a = sample_tracks(&tr, &times, o).unwrap();
            let b = sample_tracks_rayon(&tr, &times, o).unwrap();
            assert_eq!(bits(&a), bits(&b), "{o:?}");
        }
        // Degenerate shapes.
        let empty = RotationTracks::new(std::iter::empty()).unwrap();
        assert!(sample_tracks_rayon(&empty, &times, CLAMP_SLERP)
            .unwrap()
            .is_empty());
        assert!(sample_tracks_rayon(&tr, &[], CLAMP_SLERP).unwrap().is_empty());
        assert!(sample_tracks(&empty, &times, CLAMP_SLERP).unwrap().is_empty());
        let one = build(&[rand_track(&mut rng, 5)]);
        assert_eq!(
            bits(&sample_tracks(&one, &times, CLAMP_SLERP).unwrap()),
            bits(&sample_tracks_rayon(&one, &times, CLAMP_SLERP).unwrap())
        );
    }

    #[test]
    fn sample_tracks_at_matches_grid() {
        let mut rng = Pcg64::seed_from_u64(7);
        let tr = build(&mixed_tracks(&mut rng));
        let times: Vec<f32> = (0..50).map(|_| rng.gen_range(-10.0f32..60.0)).collect();
        let grid = sample_tracks(&tr, &times, CLAMP_SLERP).unwrap();
        let (mut ti, mut tt) = (Vec::new(), Vec::new());
        for &t in &times {
            for i in 0..tr.len() {
                ti.push(i as u32);
                tt.push(t);
            }
        }
        let at = sample_tracks_at(&tr, &ti, &tt, CLAMP_SLERP).unwrap();
        assert_eq!(bits(&at), bits(&grid));
    }

    fn small() -> RotationTracks {
        RotationTracks::new([(&[0.0f32, 1.0][..], &[Quat::IDENTITY; 2][..]); 3]).unwrap()
    }

    #[test]
    fn error_sample_times_not_finite() {
        for f in [sample_tracks, sample_tracks_rayon] {
            let (a, i, r) = parts(f(&small(), &[0.0, 1.0, f32::NAN], CLAMP_SLERP).unwrap_err());
            assert_eq!((a.as_str(), i), ("times", Some(2)));
            assert!(r.contains("not finite"));
            let (a, i, _) = parts(f(&small(), &[f32::INFINITY], CLAMP_SLERP).unwrap_err());
            assert_eq!((a.as_str(), i), ("times", Some(0)));
        }
        let (a, i, _) = parts(sample_tracks_f64(&small(), &[0.0, f32::NAN], CLAMP_SLERP).unwrap_err());
        assert_eq!((a.as_str(), i), ("times", Some(1)));
    }

    #[test]
    fn error_at_length_mismatch() {
        let (a, i, r) = parts(sample_tracks_at(&small(), &[0, 1, 2], &[0.0], CLAMP_SLERP).unwrap_err());
        assert_eq!((a.as_str(), i), ("track", Some(1)));
        assert!(r.contains("3 entries") && r.contains("has 1"), "{r}");
        let (a, i, _) = parts(sample_tracks_at(&small(), &[0], &[0.0, 0.5], CLAMP_SLERP).unwrap_err());
        assert_eq!((a.as_str(), i), ("time", Some(1)));
    }

    #[test]
    fn error_at_track_out_of_range() {
        let (a, i, r) = parts(sample_tracks_at(&small(), &[0, 2, 3, 0], &[0.0; 4], CLAMP_SLERP).unwrap_err());
        assert_eq!((a.as_str(), i), ("track", Some(2)));
        assert!(r.contains("out of range"), "{r}");
        let (a, i, _) = parts(sample_tracks_at(&small(), &[u32::MAX], &[0.0], CLAMP_SLERP).unwrap_err());
        assert_eq!((a.as_str(), i), ("track", Some(0)));
    }

    #[test]
    fn error_at_time_not_finite() {
        let (a, i, _) =
            parts(sample_tracks_at(&small(), &[0, 1], &[0.0, f32::NEG_INFINITY], CLAMP_SLERP).unwrap_err());
        assert_eq!((a.as_str(), i), ("time", Some(1)));
    }

    #[test]
    fn error_output_too_large() {
        let (a, i, r) = parts(alloc_output::<Quat>(usize::MAX, 2).unwrap_err());
        assert_eq!((a.as_str(), i), ("times", None));
        assert!(r.contains("too large"));
        assert!(alloc_output::<Quat>(usize::MAX / 64, 1).is_err());
    }

    #[test]
    fn poses_trs_with_separate_channel_times() {
        let rt = [0.0f32, 2.0];
        let rk = [Quat::IDENTITY, Quat::from_rotation_z(1.0)];
        let tt = [0.0f32, 1.0, 4.0];
        let tk = [Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0), Vec3::new(4.0, 2.0, 0.0)];
        let st = [1.0f32];
        let sk = [Vec3::new(2.0, -1.0, 0.5)];
        let rot = RotationTracks::new([(&rt[..], &rk[..]), (&st[..], &rk[..1])]).unwrap();
        let tr = Vec3Tracks::new([(&tt[..], &tk[..]), (&st[..], &tk[1..2])]).unwrap();
        let sc = Vec3Tracks::new([(&st[..], &sk[..]), (&st[..], &sk[..])]).unwrap();
        let poses = TransformTracks::new(rot, tr, sc).unwrap();
        let times = [-1.0f32, 0.5, 1.0, 2.5, 10.0];
        for o in all_opts() {
            let out = sample_poses(&poses, &times, o).unwrap();
            assert_eq!(out.len(), 10);
            for (j, &t) in times.iter().enumerate() {
                let r = sample_tracks(poses.rotations(), &[t], o).unwrap()[0];
                let (k, u) = locate(&tt, t, o.extrapolation);
                let trans = if u == 0.0 || o.interpolation == Interpolation::Step {
                    tk[k]
                } else {
                    tk[k].lerp(tk[k + 1], u)
                };
                let expect = Mat4::from_scale_rotation_translation(sk[0], r, trans);
                assert!(out[j * 2].abs_diff_eq(expect, 1e-6), "{o:?} t={t}");
                // Track 1 is constant.
                let c = Mat4::from_scale_rotation_translation(sk[0], Quat::IDENTITY, tk[1]);
                assert_eq!(out[j * 2 + 1], c);
            }
        }
        // Hand-checked values, Clamp + Slerp at t = 0.5 and 2.5.
        let out = sample_poses(&poses, &[0.5, 2.5], CLAMP_SLERP).unwrap();
        let m = Mat4::from_scale_rotation_translation(
            sk[0],
            Quat::from_rotation_z(0.25),
            Vec3::new(0.5, 1.0, 1.5),
        );
        assert!(out[0].abs_diff_eq(m, 1e-6));
        let m = Mat4::from_scale_rotation_translation(
            sk[0],
            Quat::from_rotation_z(1.0),
            Vec3::new(2.5, 2.0, 1.5),
        );
        assert!(out[2].abs_diff_eq(m, 1e-6));
        let step = sample_poses(&poses, &[0.5], opts(Interpolation::Step, Extrapolation::Clamp)).unwrap();
        assert_eq!(
            step[0],
            Mat4::from_scale_rotation_translation(sk[0], Quat::IDENTITY, Vec3::ZERO)
        );
        let (a, i, _) = parts(sample_poses(&poses, &[f32::NAN], CLAMP_SLERP).unwrap_err());
        assert_eq!((a.as_str(), i), ("times", Some(0)));
    }

    #[test]
    fn locate_guards() {
        // u stays below 1 and the seam is snapped to key 0.
        let ts = [0.0f32, 1.0, 1.0 + f32::EPSILON];
        let (i, u) = locate(&ts, 1.0, Extrapolation::Clamp);
        assert_eq!((i, u), (1, 0.0));
        for t in [
            -f32::MIN_POSITIVE,
            -1e-30,
            1.0 + f32::EPSILON,
            -(1.0 + f32::EPSILON),
        ] {
            let (i, u) = locate(&ts, t, Extrapolation::Loop);
            assert!((0.0..1.0).contains(&u) && i < 2, "{t}: {i} {u}");
        }
        let wide = [-1e38f32, 1e38];
        let (i, u) = locate(&wide, 3e38, Extrapolation::Loop);
        assert!(i == 0 && (0.0..1.0).contains(&u));
        let (i, u) = locate(&wide, -3.4e38, Extrapolation::Loop);
        assert!(i == 0 && (0.0..1.0).contains(&u));
    }
}
