//! Validated keyframe-track storage in a flat, GPU-friendly layout.
//!
//! A set of tracks is stored as three flat arrays: `offsets` (`len + 1`
//! entries, `u32`), `times` and `keys`; track `i` owns
//! `times[offsets[i]..offsets[i + 1]]` and the same range of `keys`.
//!
//! Tracks built with tangents ([`RotationTracks::with_tangents`], [`Vec3Tracks::with_tangents`])
//! keep them after the keys in the same array: for key `k` of `n` in all, `in` at
//! `keys[n + 2k]` and `out` at `keys[n + 2k + 1]`, so the device binds one array either way.

use crate::resident::cache::DeviceCopies;
use glam::{Quat, Vec3, Vec4};
use std::sync::OnceLock;

use crate::Error;

/// How values between two keys are computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Interpolation {
    /// Spherical linear interpolation for rotations (constant angular speed);
    /// linear for translation and scale.
    #[default]
    Slerp,
    /// Normalised linear interpolation for rotations (cheaper, not constant
    /// speed); linear for translation and scale.
    Nlerp,
    /// Hold the value of the key at or before the sample time.
    Step,
    /// Cubic Hermite spline through the keys with each key's in- and out-tangents (glTF's
    /// `CUBICSPLINE`): between keys `k` and `k + 1`, `dt = t(k+1) - t(k)` and `u` in [0, 1),
    /// `(2u^3 - 3u^2 + 1) v(k) + dt (u^3 - 2u^2 + u) out(k) + (-2u^3 + 3u^2) v(k+1) +
    /// dt (u^3 - u^2) in(k+1)`, for rotations component-wise and then normalised. Needs tracks
    /// built with tangents ([`Tracks::with_tangents`]); others are an error.
    CubicSpline,
}

/// How sample times outside a track's key range are mapped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Extrapolation {
    /// Hold the first key before the first time and the last key after the
    /// last time (glTF behaviour).
    #[default]
    Clamp,
    /// Repeat the track with period `last time - first time`; the last key's
    /// time maps back onto the first key.
    Loop,
}

/// Interpolation and extrapolation modes used when sampling.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct SampleOptions {
    /// How values between keys are computed.
    pub interpolation: Interpolation,
    /// How times outside a track's key range are mapped.
    pub extrapolation: Extrapolation,
}

/// Keyframe tracks in flat layout: track `i` owns `times[offsets[i]..offsets[i + 1]]` and the
/// same range of `keys`. Built by [`RotationTracks::new`] or [`Vec3Tracks::new`], which
/// establish the invariants: every track has at least one key, its times are finite and strictly
/// increasing with a finite span, and its keys are valid for the channel.
///
/// Tracks never change once built. A [`crate::Gpu`] that samples rotation tracks through a
/// plain call ([`crate::Gpu::sample_tracks`], [`crate::Gpu::sample_tracks_at`] and their forms)
/// keeps their device copy for the next call with the same value; the copy is freed when the
/// last clone of the value is dropped (at the `Gpu`'s next use of its copies) or with the `Gpu`,
/// whichever comes first. Copies count against [`crate::GpuOptions::memory_budget`]; idle ones
/// are evicted when the budget is needed. Clones share those copies; a value built from
/// another (e.g. by an [`crate::AxisChange`] conversion) has its own. Equality compares
/// contents only.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracks<K> {
    offsets: Vec<u32>,
    times: Vec<f32>,
    /// The keys, then (with tangents) an in- and an out-tangent per key.
    keys: Vec<K>,
    tangents: TangentKind,
    /// Copies on the devices that sampled these tracks (shared by clones; never part of
    /// equality).
    device: DeviceCopies,
}

/// Which tracks of a set carry tangents.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TangentKind {
    /// No tangent storage.
    None,
    /// Every track (built with `with_tangents`).
    All,
    /// Storage for every key, authored for some tracks only (zero elsewhere): the tracks of
    /// an animation clip whose channels interpolate differently.
    Some,
}

/// Rotation tracks: keys are unit quaternions, and consecutive keys lie in the same hemisphere
/// (`dot >= 0`), so interpolation never takes the long arc.
pub type RotationTracks = Tracks<Quat>;

/// `Vec3` tracks (translation or scale): keys are any finite values, zero and negative included.
pub type Vec3Tracks = Tracks<Vec3>;

impl Tracks<Quat> {
    /// Validates and packs `(times, keys)` pairs, one per track.
    ///
    /// Keys are normalised (any finite non-zero quaternion is accepted,
    /// however small or large) and each key is negated when its dot product
    /// with the previous (already fixed) key is negative (decided as
    /// [`crate::cpu::slerp::hemisphere_sign`] does).
    ///
    /// Errors (`Error::InvalidInput`, `argument` is `"tracks[i].times"` or
    /// `"tracks[i].keys"`, `index` the key index where there is one): length
    /// mismatch, no keys, non-finite time, times not strictly increasing, time
    /// span overflowing `f32`, non-finite key, zero key, more than `u32::MAX`
    /// keys in total (`argument` `"tracks"`, `index` the track).
    pub fn new<'a, I>(tracks: I) -> Result<Self, Error>
    where
        I: IntoIterator<Item = (&'a [f32], &'a [Quat])>,
    {
        let (offsets, times, keys) = build_flat(tracks, |k, prev: Option<Quat>| {
            if !k.is_finite() {
                return Err(format!("key {k:?} is not finite"));
            }
            let q = normalize_robust(k).ok_or_else(|| format!("key {k:?} has zero length"))?;
            // The samplers' own decision, so that they never flip a stored key again.
            Ok(match prev {
                Some(p) => q * crate::cpu::slerp::hemisphere_sign(p, q),
                None => q,
            })
        })?;
        Ok(Self {
            offsets,
            times,
            keys,
            tangents: TangentKind::None,
            device: DeviceCopies::new(),
        })
    }

    /// Validates and packs `(times, keys, in_tangents, out_tangents)`, one per track, for
    /// [`Interpolation::CubicSpline`] (glTF `CUBICSPLINE` rotations).
    ///
    /// Keys are normalised but not hemisphere-fixed: the spline runs through the components as
    /// authored, and negating a key without its tangents would bend it. Errors as for
    /// [`RotationTracks::new`], and for tangents (`tracks[i].in_tangents`,
    /// `tracks[i].out_tangents`): a length other than the keys', a non-finite component.
    pub fn with_tangents<'a, I>(tracks: I) -> Result<Self, Error>
    where
        I: IntoIterator<Item = (&'a [f32], &'a [Quat], &'a [Quat], &'a [Quat])>,
    {
        let parts = tracks.into_iter().map(|(t, k, a, b)| (t, k, Some((a, b))));
        build_cubic(parts, TangentKind::All, rotation_key)
    }
}

/// A cubic rotation key: finite and non-zero, normalised.
fn rotation_key(k: Quat) -> Result<Quat, String> {
    if !k.is_finite() {
        return Err(format!("key {k:?} is not finite"));
    }
    normalize_robust(k).ok_or_else(|| format!("key {k:?} has zero length"))
}

/// A translation or scale key: finite.
fn vec3_key(v: Vec3) -> Result<Vec3, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("value {v:?} is not finite"))
    }
}

/// A track's times, keys and, for cubic tracks, in- and out-tangents.
pub(crate) type TrackParts<'a, K> = (&'a [f32], &'a [K], Option<(&'a [K], &'a [K])>);

/// Validates and packs tracks with tangent storage for every key (zero for tracks without
/// authored tangents); `fix_key` validates one key.
pub(crate) fn build_cubic<'a, K, I>(
    tracks: I,
    kind: TangentKind,
    fix_key: fn(K) -> Result<K, String>,
) -> Result<Tracks<K>, Error>
where
    K: Copy + Default + TangentValue + 'a,
    I: IntoIterator<Item = TrackParts<'a, K>>,
{
    let parts: Vec<TrackParts<'a, K>> = tracks.into_iter().collect();
    let (offsets, times, mut keys) = build_flat(parts.iter().map(|(t, k, _)| (*t, *k)), |k, _| fix_key(k))?;
    keys.reserve(2 * keys.len());
    for (i, (_, ks, tangents)) in parts.iter().enumerate() {
        match tangents {
            Some((a, b)) => {
                for (name, t) in [("in_tangents", a), ("out_tangents", b)] {
                    if t.len() != ks.len() {
                        return Err(Error::invalid(
                            format!("tracks[{i}].{name}"),
                            None,
                            format!("{} tangents but {} keys", t.len(), ks.len()),
                        ));
                    }
                    if let Some(k) = t.iter().position(|t| !t.finite()) {
                        return Err(Error::invalid(
                            format!("tracks[{i}].{name}"),
                            Some(k),
                            "tangent is not finite",
                        ));
                    }
                }
                for k in 0..ks.len() {
                    keys.push(a[k]);
                    keys.push(b[k]);
                }
            }
            None => keys.extend(std::iter::repeat_n(K::default(), 2 * ks.len())),
        }
    }
    Ok(Tracks {
        offsets,
        times,
        keys,
        tangents: kind,
        device: DeviceCopies::new(),
    })
}

/// Finiteness of a key or tangent value.
pub(crate) trait TangentValue {
    /// Whether every component is finite.
    fn finite(&self) -> bool;
}

impl TangentValue for Quat {
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

impl TangentValue for Vec3 {
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

impl Tracks<Vec3> {
    /// Validates and packs `(times, values)` pairs, one per track.
    ///
    /// Errors as for [`RotationTracks::new`] (`"tracks[i].times"`,
    /// `"tracks[i].keys"`), except that values only need to be finite.
    pub fn new<'a, I>(tracks: I) -> Result<Self, Error>
    where
        I: IntoIterator<Item = (&'a [f32], &'a [Vec3])>,
    {
        let (offsets, times, keys) = build_flat(tracks, |v: Vec3, _prev| vec3_key(v))?;
        Ok(Self {
            offsets,
            times,
            keys,
            tangents: TangentKind::None,
            device: DeviceCopies::new(),
        })
    }

    /// Validates and packs `(times, values, in_tangents, out_tangents)`, one per track, for
    /// [`Interpolation::CubicSpline`]. Errors as for [`Vec3Tracks::new`] and
    /// [`RotationTracks::with_tangents`].
    pub fn with_tangents<'a, I>(tracks: I) -> Result<Self, Error>
    where
        I: IntoIterator<Item = (&'a [f32], &'a [Vec3], &'a [Vec3], &'a [Vec3])>,
    {
        let parts = tracks.into_iter().map(|(t, k, a, b)| (t, k, Some((a, b))));
        build_cubic(parts, TangentKind::All, vec3_key)
    }
}

impl<K: Copy> Tracks<K> {
    /// The same tracks with every key (and tangent) replaced by `f(key)`, times unchanged. For
    /// linear maps that keep the channel's invariants (finite keys; unit quaternions with
    /// neighbours in the same hemisphere, as an axis conversion does).
    pub(crate) fn map_keys(&self, f: impl FnMut(&K) -> K) -> Self {
        Self {
            offsets: self.offsets.clone(),
            times: self.times.clone(),
            keys: self.keys.iter().map(f).collect(),
            tangents: self.tangents,
            device: DeviceCopies::new(),
        }
    }
}

impl<K> Tracks<K> {
    /// Number of tracks.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Whether there are no tracks.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of keys over all tracks.
    pub fn key_count(&self) -> usize {
        self.times.len()
    }

    /// Whether every track has tangents, as [`Interpolation::CubicSpline`] needs.
    pub fn has_tangents(&self) -> bool {
        self.tangents == TangentKind::All
    }

    /// Which tracks carry tangents.
    pub(crate) fn tangent_kind(&self) -> TangentKind {
        self.tangents
    }

    /// The in- and out-tangents of every key, interleaved (`[2k]` in, `[2k + 1]` out), where
    /// the tracks have tangent storage.
    pub fn tangents(&self) -> Option<&[K]> {
        (self.tangents != TangentKind::None).then(|| &self.keys[self.times.len()..])
    }

    /// The identity under which `Gpu`s keep their copies of these tracks.
    pub(crate) fn device_copies(&self) -> &DeviceCopies {
        &self.device
    }

    /// Keys, then tangents: the array the device binds.
    pub(crate) fn storage(&self) -> &[K] {
        &self.keys
    }

    /// Start offset of each track into [`times`](Self::times) and
    /// [`keys`](Self::keys), plus the total key count at the end (`len + 1` entries).
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// Key times of all tracks, concatenated.
    pub fn times(&self) -> &[f32] {
        &self.times
    }

    /// Keys of all tracks, concatenated (for rotations: normalised and, without tangents,
    /// hemisphere-fixed).
    pub fn keys(&self) -> &[K] {
        &self.keys[..self.times.len()]
    }

    /// Times and keys of track `i`, or `None` when `i >= len()`.
    pub fn track(&self, i: usize) -> Option<(&[f32], &[K])> {
        let r = track_range(&self.offsets, i)?;
        Some((&self.times[r.clone()], &self.keys[r]))
    }
}

/// Rotation, translation and scale channels for the same set of tracks
/// (e.g. joints); each channel has its own key times.
///
/// As [`Tracks`], immutable, and kept on the device between plain calls
/// ([`crate::Gpu::sample_poses`] and its forms); clones share the device copies.
#[derive(Clone, Debug)]
pub struct TransformTracks {
    rotations: RotationTracks,
    translations: Vec3Tracks,
    scales: Vec3Tracks,
    /// The three channels in one flat set, built on first use by the device.
    packed: OnceLock<PackedTransforms>,
    /// Copies of the packed set on the devices that sampled it (shared by clones).
    device: DeviceCopies,
}

impl PartialEq for TransformTracks {
    fn eq(&self, other: &Self) -> bool {
        self.rotations == other.rotations
            && self.translations == other.translations
            && self.scales == other.scales
    }
}

/// The channels of transform tracks in one flat set, as the sampling kernel reads them:
/// rotation tracks `0..n`, then translation tracks `n..2n`, then scale tracks `2n..3n`, every
/// key a `Vec4` (quaternion, or xyz and 0).
#[derive(Clone, Debug)]
pub(crate) struct PackedTransforms {
    pub(crate) offsets: Vec<u32>,
    pub(crate) times: Vec<f32>,
    pub(crate) keys: Vec<Vec4>,
}

impl TransformTracks {
    /// Combines the three channels; all must have the same number of tracks.
    ///
    /// Errors: `argument` `"translations"` or `"scales"` when its track count
    /// differs from that of `rotations` (the reason names both counts).
    pub fn new(
        rotations: RotationTracks,
        translations: Vec3Tracks,
        scales: Vec3Tracks,
    ) -> Result<Self, Error> {
        for (name, n) in [("translations", translations.len()), ("scales", scales.len())] {
            if n != rotations.len() {
                return Err(Error::InvalidInput {
                    argument: name.to_string(),
                    index: None,
                    reason: format!(
                        "{name} has {n} tracks but rotations has {} tracks",
                        rotations.len()
                    ),
                });
            }
        }
        let total = rotations.key_count() + translations.key_count() + scales.key_count();
        if u32::try_from(total).is_err() {
            return Err(Error::invalid(
                "tracks",
                None,
                format!("{total} keys in all three channels exceed u32::MAX"),
            ));
        }
        Ok(Self {
            rotations,
            translations,
            scales,
            packed: OnceLock::new(),
            device: DeviceCopies::new(),
        })
    }

    /// The channels in one flat set (built once; the key total fits `u32`, checked in `new`).
    /// Where any channel has tangent storage, the tangents of all three follow the keys in the
    /// same order (zero for a channel without), as the device expects.
    pub(crate) fn packed(&self) -> &PackedTransforms {
        self.packed.get_or_init(|| {
            let rot: Vec<Vec4> = self.rotations.storage().iter().map(|q| Vec4::from(*q)).collect();
            let tr: Vec<Vec4> = self
                .translations
                .storage()
                .iter()
                .map(|v| v.extend(0.0))
                .collect();
            let sc: Vec<Vec4> = self.scales.storage().iter().map(|v| v.extend(0.0)).collect();
            let channels: [(&[u32], &[f32], &[Vec4]); 3] = [
                (self.rotations.offsets(), self.rotations.times(), &rot),
                (self.translations.offsets(), self.translations.times(), &tr),
                (self.scales.offsets(), self.scales.times(), &sc),
            ];
            let mut packed = PackedTransforms {
                offsets: vec![0],
                times: Vec::new(),
                keys: Vec::new(),
            };
            for (offsets, times, keys) in channels {
                let base = packed.keys.len() as u32;
                packed.offsets.extend(offsets[1..].iter().map(|o| o + base));
                packed.times.extend_from_slice(times);
                packed.keys.extend_from_slice(&keys[..times.len()]);
            }
            if self.tangent_storage() {
                for (_, times, keys) in channels {
                    match keys.get(times.len()..).filter(|t| !t.is_empty()) {
                        Some(t) => packed.keys.extend_from_slice(t),
                        None => packed
                            .keys
                            .extend(std::iter::repeat_n(Vec4::ZERO, 2 * times.len())),
                    }
                }
            }
            packed
        })
    }

    /// The identity under which `Gpu`s keep their copies of the packed set.
    pub(crate) fn device_copies(&self) -> &DeviceCopies {
        &self.device
    }

    /// Whether any channel has tangent storage.
    fn tangent_storage(&self) -> bool {
        [
            self.rotations.tangent_kind(),
            self.translations.tangent_kind(),
            self.scales.tangent_kind(),
        ]
        .iter()
        .any(|k| *k != TangentKind::None)
    }

    /// Whether all three channels have tangents, as [`Interpolation::CubicSpline`] needs.
    pub fn has_tangents(&self) -> bool {
        self.rotations.has_tangents() && self.translations.has_tangents() && self.scales.has_tangents()
    }

    /// Number of tracks (equal in all channels).
    pub fn len(&self) -> usize {
        self.rotations.len()
    }

    /// Whether there are no tracks.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The rotation channel.
    pub fn rotations(&self) -> &RotationTracks {
        &self.rotations
    }

    /// The translation channel.
    pub fn translations(&self) -> &Vec3Tracks {
        &self.translations
    }

    /// The scale channel.
    pub fn scales(&self) -> &Vec3Tracks {
        &self.scales
    }
}

/// Range of track `i` in the flat arrays.
fn track_range(offsets: &[u32], i: usize) -> Option<std::ops::Range<usize>> {
    let start = *offsets.get(i)? as usize;
    let end = *offsets.get(i.checked_add(1)?)? as usize;
    Some(start..end)
}

/// Rejects the first non-finite sample time in `times`, naming `argument` and its index.
pub(crate) fn check_sample_times(argument: &str, times: &[f32]) -> Result<(), Error> {
    match times.iter().position(|t| !t.is_finite()) {
        Some(j) => Err(Error::invalid(
            argument,
            Some(j),
            format!("sample time {} is not finite", times[j]),
        )),
        None => Ok(()),
    }
}

/// Shared validation and packing; `fix_key(key, previous_fixed_key)` validates
/// and transforms one key or returns the reason it is invalid.
fn build_flat<'a, K, I, F>(tracks: I, mut fix_key: F) -> Result<FlatParts<K>, Error>
where
    K: Copy + 'a,
    I: IntoIterator<Item = (&'a [f32], &'a [K])>,
    F: FnMut(K, Option<K>) -> Result<K, String>,
{
    let mut offsets = vec![0u32];
    let mut times: Vec<f32> = Vec::new();
    let mut keys: Vec<K> = Vec::new();
    for (i, (ts, ks)) in tracks.into_iter().enumerate() {
        let times_arg = || format!("tracks[{i}].times");
        let keys_arg = || format!("tracks[{i}].keys");
        if ts.len() != ks.len() {
            return Err(Error::invalid(
                keys_arg(),
                None,
                format!("{} times but {} keys", ts.len(), ks.len()),
            ));
        }
        if ts.is_empty() {
            return Err(Error::invalid(times_arg(), None, "track has no keys"));
        }
        for (k, &t) in ts.iter().enumerate() {
            if !t.is_finite() {
                return Err(Error::invalid(
                    times_arg(),
                    Some(k),
                    format!("time {t} is not finite"),
                ));
            }
            if k > 0 && t <= ts[k - 1] {
                return Err(Error::invalid(
                    times_arg(),
                    Some(k),
                    format!("time {t} is not greater than the previous time {}", ts[k - 1]),
                ));
            }
        }
        let last = ts.len() - 1;
        if !(ts[last] - ts[0]).is_finite() {
            return Err(Error::invalid(
                times_arg(),
                Some(last),
                format!("time span {} .. {} overflows f32", ts[0], ts[last]),
            ));
        }
        let base = keys.len();
        let end = offset_u32(base + ks.len(), i)?;
        keys.reserve(ks.len());
        for (k, &key) in ks.iter().enumerate() {
            let prev = if k > 0 { Some(keys[base + k - 1]) } else { None };
            match fix_key(key, prev) {
                Ok(fixed) => keys.push(fixed),
                Err(reason) => return Err(Error::invalid(keys_arg(), Some(k), reason)),
            }
        }
        times.extend_from_slice(ts);
        offsets.push(end);
    }
    Ok((offsets, times, keys))
}

/// `(offsets, times, keys)` of a flat track set.
type FlatParts<K> = (Vec<u32>, Vec<f32>, Vec<K>);

/// Converts the running key total after track `track` into a `u32` offset.
fn offset_u32(total: usize, track: usize) -> Result<u32, Error> {
    u32::try_from(total).map_err(|_| {
        Error::invalid(
            "tracks",
            Some(track),
            format!("total key count {total} exceeds u32::MAX"),
        )
    })
}

/// Normalises a finite quaternion of any magnitude; `None` for zero.
///
/// Dividing by the largest component first keeps `|q|^2` in `[1, 4]`, so
/// neither tiny (subnormal) nor huge components under- or overflow.
pub(crate) fn normalize_robust(q: Quat) -> Option<Quat> {
    let v = glam::Vec4::from(q);
    let m = v.abs().max_element();
    if m.is_nan() || m <= 0.0 {
        return None;
    }
    let s = v / m;
    let n = s / s.length();
    n.is_finite().then(|| Quat::from_vec4(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::error::test_parts as parts;

    fn q(x: f32, y: f32, z: f32, w: f32) -> Quat {
        Quat::from_xyzw(x, y, z, w)
    }

    fn rot_err(tracks: &[(&[f32], &[Quat])]) -> (String, Option<usize>, String) {
        parts(RotationTracks::new(tracks.iter().copied()).unwrap_err())
    }

    fn vec_err(tracks: &[(&[f32], &[Vec3])]) -> (String, Option<usize>, String) {
        parts(Vec3Tracks::new(tracks.iter().copied()).unwrap_err())
    }

    const ID: Quat = Quat::IDENTITY;
    const GOOD_T: &[f32] = &[0.0, 1.0];
    const GOOD_Q: &[Quat] = &[Quat::IDENTITY, Quat::IDENTITY];

    #[test]
    fn builds_flat_layout() {
        let t0 = [0.0f32];
        let k0 = [q(0.0, 0.0, 0.0, 2.0)];
        let t1 = [0.0f32, 0.5, 2.0];
        let k1 = [ID, q(1.0, 0.0, 0.0, 1.0), q(0.0, 1.0, 0.0, 0.0)];
        let tr = RotationTracks::new([(&t0[..], &k0[..]), (&t1[..], &k1[..])]).unwrap();
        assert_eq!(tr.len(), 2);
        assert!(!tr.is_empty());
        assert_eq!(tr.key_count(), 4);
        assert_eq!(tr.offsets(), &[0, 1, 4]);
        assert_eq!(tr.times(), &[0.0, 0.0, 0.5, 2.0]);
        assert_eq!(tr.keys()[0], ID);
        let (ts, ks) = tr.track(1).unwrap();
        assert_eq!(ts, &t1);
        assert!((ks[1].length() - 1.0).abs() < 1e-6);
        assert!(tr.track(2).is_none());
        assert!(tr.track(usize::MAX).is_none());
        // Keys are Pod and can be uploaded as a flat f32 array.
        let flat: &[f32] = bytemuck::cast_slice(tr.keys());
        assert_eq!(flat.len(), 16);
        assert_eq!(&flat[..4], &[0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn empty_set_is_valid() {
        let tr = RotationTracks::new(std::iter::empty()).unwrap();
        assert!(tr.is_empty());
        assert_eq!(tr.offsets(), &[0]);
        assert_eq!(tr.key_count(), 0);
    }

    #[test]
    fn hemisphere_fixed_at_build_time() {
        let a = q(0.0, 0.0, 0.0, 1.0);
        let b = q(0.0, 0.0, 0.3, -0.9).normalize(); // dot with a < 0
        let c = q(0.0, 0.0, -0.8, -0.2).normalize(); // dot with -b < 0
        let t = [0.0f32, 1.0, 2.0];
        let tr = RotationTracks::new([(&t[..], &[a, b, c][..])]).unwrap();
        let k = tr.keys();
        assert_eq!(k[0], a);
        assert!(k[1].abs_diff_eq(-b, 1e-7), "{:?}", k[1]);
        assert!(k[2].abs_diff_eq(c, 1e-7), "{:?}", k[2]); // -b . c > 0: c keeps its sign
        assert!(k[0].dot(k[1]) >= 0.0 && k[1].dot(k[2]) >= 0.0);
    }

    #[test]
    fn tiny_and_huge_keys_normalise() {
        let t = [0.0f32, 1.0, 2.0];
        let k = [
            q(1e-30, 0.0, 0.0, 1e-30),
            q(f32::from_bits(1), 0.0, 0.0, 0.0),
            q(3e38, 3e38, 3e38, 3e38),
        ];
        let tr = RotationTracks::new([(&t[..], &k[..])]).unwrap();
        for key in tr.keys() {
            assert!((key.length() - 1.0).abs() < 1e-6, "{key:?}");
        }
    }

    #[test]
    fn error_length_mismatch() {
        let (a, i, r) = rot_err(&[(GOOD_T, GOOD_Q), (&[0.0, 1.0, 2.0], GOOD_Q)]);
        assert_eq!((a.as_str(), i), ("tracks[1].keys", None));
        assert!(r.contains("3 times but 2 keys"), "{r}");
    }

    #[test]
    fn error_zero_keys() {
        let (a, i, r) = rot_err(&[(GOOD_T, GOOD_Q), (GOOD_T, GOOD_Q), (&[], &[])]);
        assert_eq!((a.as_str(), i), ("tracks[2].times", None));
        assert!(r.contains("no keys"), "{r}");
    }

    #[test]
    fn error_nan_time() {
        let (a, i, r) = rot_err(&[(&[0.0, f32::NAN], GOOD_Q)]);
        assert_eq!((a.as_str(), i), ("tracks[0].times", Some(1)));
        assert!(r.contains("not finite"), "{r}");
    }

    #[test]
    fn error_infinite_time() {
        let (a, i, r) = rot_err(&[(GOOD_T, GOOD_Q), (&[f32::NEG_INFINITY, 0.0], GOOD_Q)]);
        assert_eq!((a.as_str(), i), ("tracks[1].times", Some(0)));
        assert!(r.contains("not finite"), "{r}");
    }

    #[test]
    fn error_equal_times() {
        let (a, i, r) = rot_err(&[(&[0.0, 1.0, 1.0], &[ID; 3])]);
        assert_eq!((a.as_str(), i), ("tracks[0].times", Some(2)));
        assert!(r.contains("not greater"), "{r}");
    }

    #[test]
    fn error_decreasing_times() {
        let (a, i, r) = rot_err(&[(&[0.0, 2.0, 1.0, 3.0], &[ID; 4])]);
        assert_eq!((a.as_str(), i), ("tracks[0].times", Some(2)));
        assert!(r.contains("not greater"), "{r}");
    }

    #[test]
    fn error_time_span_overflow() {
        let (a, i, r) = rot_err(&[(&[-3e38, 3e38], GOOD_Q)]);
        assert_eq!((a.as_str(), i), ("tracks[0].times", Some(1)));
        assert!(r.contains("overflows"), "{r}");
    }

    #[test]
    fn error_nan_key() {
        let (a, i, r) = rot_err(&[(GOOD_T, &[ID, q(0.0, f32::NAN, 0.0, 1.0)])]);
        assert_eq!((a.as_str(), i), ("tracks[0].keys", Some(1)));
        assert!(r.contains("not finite"), "{r}");
    }

    #[test]
    fn error_infinite_key() {
        let (a, i, r) = rot_err(&[(GOOD_T, &[q(f32::INFINITY, 0.0, 0.0, 1.0), ID])]);
        assert_eq!((a.as_str(), i), ("tracks[0].keys", Some(0)));
        assert!(r.contains("not finite"), "{r}");
    }

    #[test]
    fn error_zero_key() {
        let (a, i, r) = rot_err(&[(GOOD_T, GOOD_Q), (GOOD_T, &[ID, q(0.0, -0.0, 0.0, 0.0)])]);
        assert_eq!((a.as_str(), i), ("tracks[1].keys", Some(1)));
        assert!(r.contains("zero length"), "{r}");
    }

    #[test]
    #[cfg(target_pointer_width = "64")]
    fn error_total_keys_exceed_u32() {
        assert_eq!(offset_u32(u32::MAX as usize, 3).unwrap(), u32::MAX);
        let (a, i, r) = parts(offset_u32(u32::MAX as usize + 1, 3).unwrap_err());
        assert_eq!((a.as_str(), i), ("tracks", Some(3)));
        assert!(r.contains("u32::MAX"), "{r}");
    }

    const V: Vec3 = Vec3::ZERO;

    #[test]
    fn vec3_builds_and_accepts_any_finite_scale() {
        let t = [0.0f32, 1.0];
        let v = [Vec3::new(-2.0, 0.0, 1e30), Vec3::ZERO];
        let tr = Vec3Tracks::new([(&t[..], &v[..]), (&t[..1], &v[1..])]).unwrap();
        assert_eq!(tr.len(), 2);
        assert_eq!(tr.key_count(), 3);
        assert_eq!(tr.offsets(), &[0, 2, 3]);
        assert_eq!(tr.keys(), &[v[0], v[1], v[1]]);
        assert_eq!(tr.times(), &[0.0, 1.0, 0.0]);
        assert_eq!(tr.track(0).unwrap().1, &v);
        assert!(tr.track(2).is_none());
    }

    #[test]
    fn vec3_error_length_mismatch() {
        let (a, i, _) = vec_err(&[(&[0.0], &[V, V])]);
        assert_eq!((a.as_str(), i), ("tracks[0].keys", None));
    }

    #[test]
    fn vec3_error_zero_keys() {
        let (a, i, r) = vec_err(&[(&[0.0], &[V]), (&[], &[])]);
        assert_eq!((a.as_str(), i), ("tracks[1].times", None));
        assert!(r.contains("no keys"), "{r}");
    }

    #[test]
    fn vec3_error_non_finite_time() {
        let (a, i, _) = vec_err(&[(&[0.0, f32::INFINITY], &[V, V])]);
        assert_eq!((a.as_str(), i), ("tracks[0].times", Some(1)));
    }

    #[test]
    fn vec3_error_not_increasing() {
        let (a, i, _) = vec_err(&[(&[1.0, 0.5], &[V, V])]);
        assert_eq!((a.as_str(), i), ("tracks[0].times", Some(1)));
    }

    #[test]
    fn vec3_error_non_finite_value() {
        let (a, i, r) = vec_err(&[(&[0.0, 1.0], &[V, Vec3::new(0.0, 0.0, f32::NAN)])]);
        assert_eq!((a.as_str(), i), ("tracks[0].keys", Some(1)));
        assert!(r.contains("not finite"), "{r}");
    }

    fn rot(n: usize) -> RotationTracks {
        let t = [0.0f32];
        RotationTracks::new((0..n).map(|_| (&t[..], &[ID][..]))).unwrap()
    }

    fn vec(n: usize) -> Vec3Tracks {
        let t = [0.0f32];
        Vec3Tracks::new((0..n).map(|_| (&t[..], &[V][..]))).unwrap()
    }

    #[test]
    fn transform_tracks_build() {
        let tt = TransformTracks::new(rot(3), vec(3), vec(3)).unwrap();
        assert_eq!(tt.len(), 3);
        assert!(!tt.is_empty());
        assert_eq!(tt.rotations().len(), 3);
        assert_eq!(tt.translations().len(), 3);
        assert_eq!(tt.scales().len(), 3);
    }

    #[test]
    fn transform_error_translation_count() {
        let (a, i, r) = parts(TransformTracks::new(rot(3), vec(2), vec(3)).unwrap_err());
        assert_eq!((a.as_str(), i), ("translations", None));
        assert!(
            r.contains("translations has 2") && r.contains("rotations has 3"),
            "{r}"
        );
    }

    #[test]
    fn transform_error_scale_count() {
        let (a, i, r) = parts(TransformTracks::new(rot(3), vec(3), vec(4)).unwrap_err());
        assert_eq!((a.as_str(), i), ("scales", None));
        assert!(r.contains("scales has 4") && r.contains("rotations has 3"), "{r}");
    }

    #[test]
    fn error_display() {
        let e = RotationTracks::new([(&[0.0f32, 0.0][..], GOOD_Q)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid input: `tracks[0].times` at index 1: time 0 is not greater than the previous time 0"
        );
    }
}
