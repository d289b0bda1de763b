//! Animation clips: for every joint of a skeleton, translation, rotation and scale channels
//! with their own key times and interpolation (glTF's animation samplers); a joint property
//! without a channel holds its rest value.

use crate::anim::Trs;
use crate::error::{Error, Result};
use crate::tracks::{build_cubic, normalize_robust, TangentKind, TrackParts, Tracks, TransformTracks};
use crate::Interpolation;
use glam::{Quat, Vec3};

/// The keys of one animated property: times (seconds, strictly increasing), values, how to
/// interpolate between them, and for [`Interpolation::CubicSpline`] each key's in- and
/// out-tangents. For rotations `Slerp` is glTF's `LINEAR`.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel<K> {
    /// Key times.
    pub times: Vec<f32>,
    /// One value per key.
    pub values: Vec<K>,
    /// Interpolation between the keys.
    pub interpolation: Interpolation,
    /// In- and out-tangents, one each per key: needed with, and only with, `CubicSpline`.
    pub tangents: Option<(Vec<K>, Vec<K>)>,
}

impl<K> Channel<K> {
    /// A channel without tangents.
    pub fn new(times: Vec<f32>, values: Vec<K>, interpolation: Interpolation) -> Self {
        Channel {
            times,
            values,
            interpolation,
            tangents: None,
        }
    }

    /// A `CubicSpline` channel.
    pub fn cubic(times: Vec<f32>, values: Vec<K>, in_tangents: Vec<K>, out_tangents: Vec<K>) -> Self {
        Channel {
            times,
            values,
            interpolation: Interpolation::CubicSpline,
            tangents: Some((in_tangents, out_tangents)),
        }
    }
}

/// The property a channel animates, with its keys.
#[derive(Clone, Debug, PartialEq)]
pub enum ChannelData {
    /// Translation.
    Translation(Channel<Vec3>),
    /// Rotation (any finite non-zero quaternions; normalised).
    Rotation(Channel<Quat>),
    /// Scale.
    Scale(Channel<Vec3>),
}

impl ChannelData {
    fn property(&self) -> usize {
        match self {
            ChannelData::Rotation(_) => 0,
            ChannelData::Translation(_) => 1,
            ChannelData::Scale(_) => 2,
        }
    }
}

/// A validated clip for a skeleton of `joints` joints, sampled as T * R * S per joint.
#[derive(Clone, Debug)]
pub struct Clip {
    name: Option<String>,
    tracks: TransformTracks,
    /// Interpolation of every track: rotations, then translations, then scales (joint order).
    interpolation: Vec<Interpolation>,
    start: f32,
    end: f32,
    /// What the clip was built from, for [`Clip::source`].
    source: std::sync::Arc<ClipSource>,
}

/// The rest pose and channels a [`Clip`] was built from.
type ClipSource = (Vec<Trs>, Vec<(usize, ChannelData)>);

const PROPERTIES: [&str; 3] = ["rotation", "translation", "scale"];

impl Clip {
    /// Builds a clip from the rest pose of every joint and `channels`, each `(joint, data)`.
    ///
    /// Errors ([`Error::InvalidInput`]): a rest transform that is not finite or has a zero
    /// rotation (`rest`, the joint); a channel's joint past the rest pose (`channels`, its
    /// position); a second channel for the same joint and property (`channels`); a channel's
    /// keys as the track builders reject them (`channels[i].times`, `.keys`,
    /// `.in_tangents`, `.out_tangents`); `CubicSpline` without tangents or tangents without it
    /// (`channels[i].tangents`).
    pub fn new(name: Option<String>, rest: &[Trs], channels: &[(usize, ChannelData)]) -> Result<Clip> {
        let n = rest.len();
        for (j, r) in rest.iter().enumerate() {
            let bad_rotation = !r.rotation.is_finite() || glam::Vec4::from(r.rotation) == glam::Vec4::ZERO;
            if !r.translation.is_finite() || !r.scale.is_finite() || bad_rotation {
                return Err(Error::invalid(
                    "rest",
                    Some(j),
                    "rest transform has a NaN or infinite component or a zero rotation",
                ));
            }
        }
        // The channel of every (property, joint), by position in `channels`.
        let mut of = vec![[None::<usize>; 3]; n];
        for (i, (joint, data)) in channels.iter().enumerate() {
            if *joint >= n {
                return Err(Error::invalid(
                    "channels",
                    Some(i),
                    format!("joint {joint} is past the {n} joints of the rest pose"),
                ));
            }
            let slot = &mut of[*joint][data.property()];
            if let Some(first) = slot {
                return Err(Error::invalid(
                    "channels",
                    Some(i),
                    format!(
                        "joint {joint} already has a {} channel (channels[{first}])",
                        PROPERTIES[data.property()]
                    ),
                ));
            }
            *slot = Some(i);
            let (interp, tangents) = match data {
                ChannelData::Rotation(c) => (c.interpolation, c.tangents.is_some()),
                ChannelData::Translation(c) | ChannelData::Scale(c) => {
                    (c.interpolation, c.tangents.is_some())
                }
            };
            if (interp == Interpolation::CubicSpline) != tangents {
                return Err(Error::invalid(
                    format!("channels[{i}].tangents"),
                    None,
                    "tangents go with CubicSpline interpolation, and only with it",
                ));
            }
        }
        let rename = |property: usize| {
            let of = &of;
            move |e: Error| match e {
                Error::InvalidInput {
                    argument,
                    index,
                    reason,
                } => {
                    // `tracks[j].field` of the property's tracks is `channels[i].field`.
                    let renamed = argument
                        .strip_prefix("tracks[")
                        .and_then(|rest| rest.split_once(']'))
                        .and_then(|(j, field)| Some((of.get(j.parse::<usize>().ok()?)?[property]?, field)))
                        .map(|(i, field)| format!("channels[{i}]{field}"));
                    Error::InvalidInput {
                        argument: renamed.unwrap_or(argument),
                        index,
                        reason,
                    }
                }
                other => other,
            }
        };
        let mut interpolation = vec![Interpolation::Step; 3 * n];
        let rotations = {
            let fixed: Vec<Option<Vec<Quat>>> = (0..n)
                .map(|j| match of[j][0].map(|i| &channels[i].1) {
                    Some(ChannelData::Rotation(c)) if c.tangents.is_none() => {
                        Some(hemisphere_fixed(&c.values))
                    }
                    _ => None,
                })
                .collect();
            let rest_q: Vec<[Quat; 1]> = rest.iter().map(|r| [r.rotation]).collect();
            let parts = (0..n).map(|j| match of[j][0].map(|i| &channels[i].1) {
                Some(ChannelData::Rotation(c)) => {
                    interpolation[j] = c.interpolation;
                    let keys = fixed[j].as_deref().unwrap_or(&c.values);
                    (
                        &c.times[..],
                        keys,
                        c.tangents.as_ref().map(|(a, b)| (&a[..], &b[..])),
                    )
                }
                _ => (&REST_TIME[..], &rest_q[j][..], None),
            });
            build_tracks::<Quat>(parts.collect(), rotation_key).map_err(rename(0))?
        };
        let vec3_channel = |property: usize, rest_v: &[[Vec3; 1]], interpolation: &mut [Interpolation]| {
            let parts: Vec<TrackParts<'_, Vec3>> = (0..n)
                .map(|j| match of[j][property].map(|i| &channels[i].1) {
                    Some(ChannelData::Translation(c)) | Some(ChannelData::Scale(c)) => {
                        interpolation[j] = c.interpolation;
                        (
                            &c.times[..],
                            &c.values[..],
                            c.tangents.as_ref().map(|(a, b)| (&a[..], &b[..])),
                        )
                    }
                    _ => (&REST_TIME[..], &rest_v[j][..], None),
                })
                .collect();
            build_tracks::<Vec3>(parts, vec3_key).map_err(rename(property))
        };
        let rest_t: Vec<[Vec3; 1]> = rest.iter().map(|r| [r.translation]).collect();
        let rest_s: Vec<[Vec3; 1]> = rest.iter().map(|r| [r.scale]).collect();
        let translations = vec3_channel(1, &rest_t, &mut interpolation[n..2 * n])?;
        let scales = vec3_channel(2, &rest_s, &mut interpolation[2 * n..])?;
        let (mut start, mut end) = (f32::INFINITY, f32::NEG_INFINITY);
        for (_, data) in channels {
            let times = match data {
                ChannelData::Rotation(c) => &c.times,
                ChannelData::Translation(c) | ChannelData::Scale(c) => &c.times,
            };
            start = start.min(times[0]);
            end = end.max(times[times.len() - 1]);
        }
        if channels.is_empty() {
            (start, end) = (0.0, 0.0);
        }
        Ok(Clip {
            name,
            tracks: TransformTracks::new(rotations, translations, scales)?,
            interpolation,
            start,
            end,
            source: std::sync::Arc::new((rest.to_vec(), channels.to_vec())),
        })
    }

    /// The rest pose and channels the clip was built from: [`Clip::new`] of them (with the
    /// clip's name) builds the same clip, bit for bit, which is how a clip is serialised.
    pub fn source(&self) -> (&[Trs], &[(usize, ChannelData)]) {
        (&self.source.0, &self.source.1)
    }

    /// The clip's name, where it has one.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.tracks.len()
    }

    /// The first key time of any channel (0 without channels).
    pub fn start(&self) -> f32 {
        self.start
    }

    /// The last key time of any channel (0 without channels).
    pub fn end(&self) -> f32 {
        self.end
    }

    /// `end - start`.
    pub fn duration(&self) -> f32 {
        self.end - self.start
    }

    /// The tracks: joint `j`'s rotation, translation and scale are track `j` of each channel.
    pub fn tracks(&self) -> &TransformTracks {
        &self.tracks
    }

    /// The interpolations of the animated tracks (those of more than one key), each once.
    pub fn interpolations_used(&self) -> Vec<Interpolation> {
        let n = self.joints();
        let offsets = [
            self.tracks.rotations().offsets(),
            self.tracks.translations().offsets(),
            self.tracks.scales().offsets(),
        ];
        let mut used = Vec::new();
        for (p, o) in offsets.iter().enumerate() {
            for j in 0..n {
                let i = self.interpolation[p * n + j];
                if o[j + 1] - o[j] > 1 && !used.contains(&i) {
                    used.push(i);
                }
            }
        }
        used
    }

    /// The interpolation of track `j` of `property` (0 rotation, 1 translation, 2 scale).
    pub(crate) fn interpolation(&self, property: usize, j: usize) -> Interpolation {
        self.interpolation[property * self.joints() + j]
    }

    /// Every track's interpolation, rotations then translations then scales.
    pub(crate) fn interpolations(&self) -> &[Interpolation] {
        &self.interpolation
    }
}

/// The one key time of a joint property without a channel.
const REST_TIME: [f32; 1] = [0.0];

/// Tracks with tangent storage where any track is cubic, plain ones otherwise.
fn build_tracks<K>(
    parts: Vec<TrackParts<'_, K>>,
    key: fn(K) -> std::result::Result<K, String>,
) -> Result<Tracks<K>>
where
    K: Copy + Default + crate::tracks::TangentValue,
{
    let kind = if parts.iter().any(|p| p.2.is_some()) {
        TangentKind::Some
    } else {
        TangentKind::None
    };
    build_cubic(parts, kind, key)
}

/// A rotation key for clips: checked and normalised (hemispheres are fixed beforehand for
/// non-cubic channels).
fn rotation_key(k: Quat) -> std::result::Result<Quat, String> {
    if !k.is_finite() {
        return Err(format!("key {k:?} is not finite"));
    }
    normalize_robust(k).ok_or_else(|| format!("key {k:?} has zero length"))
}

fn vec3_key(v: Vec3) -> std::result::Result<Vec3, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("value {v:?} is not finite"))
    }
}

/// Keys normalised and each in the hemisphere of the one before, as [`crate::RotationTracks::new`]
/// stores them (keys that cannot be normalised are left for the validation to name).
fn hemisphere_fixed(keys: &[Quat]) -> Vec<Quat> {
    let mut out: Vec<Quat> = Vec::with_capacity(keys.len());
    for &k in keys {
        let q = normalize_robust(k).unwrap_or(k);
        out.push(match out.last() {
            Some(p) if p.dot(q) < 0.0 => -q,
            _ => q,
        });
    }
    out
}
