//! Keyframe-track sampling on the device: rotations (SLERP, NLERP or step between keys) and
//! whole poses (T * R * S), from host tracks or tracks uploaded once as [`GpuTracks`].
//!
//! See [`crate::tracks`] for building tracks and [`crate::cpu::sample`] for the exact time
//! mapping (Clamp as glTF, Loop by floor-mod; a time equal to a key time returns that key
//! exactly, the last key included). Interpolation between two keys is the SLERP of
//! [`crate::ops::interpolate`].

use crate::context::Gpu;
use crate::cpu::sample::require_tangents;
use crate::error::{Error, Result};
use crate::exec::call::{Constant, Launch};
use crate::exec::spec::{constant, input, output, spirv, CheckSpec, KernelSpec, Modes};
use crate::ops::forms::forms;
use crate::resident::cache::{DeviceCopies, TrackCopy};
use crate::resident::GpuTracks;
use crate::tracks::{
    check_sample_times, Extrapolation, Interpolation, RotationTracks, SampleOptions, TransformTracks,
};
use glam::{Mat4, Quat, Vec4};
use std::sync::Arc;

/// Samples tracks: every track at every sample time (the grid), or one (track, time) pair per
/// item. Tracks are flat: track k owns `times[offsets[k] .. offsets[k + 1]]` and the same
/// range of `keys`.
pub(crate) const SAMPLE: KernelSpec = KernelSpec {
    name: "sample_tracks",
    spirv: spirv!("sample_tracks"),
    bindings: &[
        constant("offsets"),
        constant("times"),
        constant("keys"),
        constant("sample_times"),
        input("track", 4),
        input("time", 4),
        output("dst", 0),
    ],
    checks: &[
        CheckSpec {
            binding: "track",
            reason: "track index is out of range for these tracks",
            show: Some(show_u32),
        },
        CheckSpec {
            binding: "time",
            reason: "sample time is not finite",
            show: Some(show_f32),
        },
    ],
    wide_items: 1,
    params: 12,
};

fn show_u32(b: &[u8]) -> String {
    bytemuck::pod_read_unaligned::<u32>(&b[..4]).to_string()
}

fn show_f32(b: &[u8]) -> String {
    bytemuck::pod_read_unaligned::<f32>(&b[..4]).to_string()
}

/// Push parameters of the sampling kernel.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct SampleParams {
    pub(crate) ntracks: u32,
    /// Grid position of item 0 of the chunk: track and time.
    pub(crate) i0: u32,
    pub(crate) j0: u32,
}

/// The sampling kernel's modes.
pub(crate) struct SampleModes {
    pub(crate) opts: SampleOptions,
    /// T * R * S matrices out instead of quaternions.
    pub(crate) poses: bool,
    /// One (track, time) pair per item instead of the grid.
    pub(crate) per_item: bool,
    /// Each track's own interpolation, stored after the offsets (`opts.interpolation` is
    /// ignored): for animation clips whose channels interpolate differently.
    pub(crate) per_track: bool,
}

/// The kernel's code of an interpolation (also the per-track codes).
pub(crate) fn interpolation_code(i: Interpolation) -> u32 {
    match i {
        Interpolation::Slerp => 0,
        Interpolation::Nlerp => 1,
        Interpolation::Step => 2,
        Interpolation::CubicSpline => 3,
    }
}

impl Modes for SampleModes {
    fn values(&self) -> [u32; 4] {
        let interpolation = if self.per_track {
            4
        } else {
            interpolation_code(self.opts.interpolation)
        };
        let extrapolation = match self.opts.extrapolation {
            Extrapolation::Clamp => 0,
            Extrapolation::Loop => 1,
        };
        [
            interpolation,
            extrapolation,
            self.poses.into(),
            self.per_item.into(),
        ]
    }
}

/// The track arrays as the kernel's constant bindings: host bytes or uploaded buffers.
type TrackBindings<'a> = [Constant<'a>; 3];

fn host_tracks<'a>(offsets: &'a [u32], times: &'a [f32], keys: &'a [u8]) -> TrackBindings<'a> {
    [
        Constant::host(const { SAMPLE.binding("offsets") }, bytemuck::cast_slice(offsets)),
        Constant::host(const { SAMPLE.binding("times") }, bytemuck::cast_slice(times)),
        Constant::host(const { SAMPLE.binding("keys") }, keys),
    ]
}

/// The cached device copy as the kernel's constant bindings.
fn copy_tracks<'a>(c: &TrackCopy) -> TrackBindings<'a> {
    let [offsets, times, keys] = c.bindings();
    [
        Constant::held(const { SAMPLE.binding("offsets") }, offsets, 0),
        Constant::held(const { SAMPLE.binding("times") }, times, 0),
        Constant::held(const { SAMPLE.binding("keys") }, keys, c.bytes()),
    ]
}

/// Host tracks bound from this `Gpu`'s copy of them (made on first use), or uploaded for the
/// call where `cached` is false or the copy does not fit the cache; with the copy to hold.
fn cached_tracks<'a>(
    gpu: &Gpu,
    cached: bool,
    copies: &DeviceCopies,
    arrays: (&'a [u32], &'a [f32], &'a [Vec4]),
) -> Result<(TrackBindings<'a>, Option<Arc<TrackCopy>>)> {
    let copy = if cached {
        gpu.track_copy(copies, || arrays)?
    } else {
        None
    };
    Ok(match copy {
        Some(c) => (copy_tracks(&c), Some(c)),
        None => {
            let (offsets, times, keys) = arrays;
            (host_tracks(offsets, times, bytemuck::cast_slice(keys)), None)
        }
    })
}

fn rotation_tracks<'a>(
    gpu: &Gpu,
    cached: bool,
    t: &'a RotationTracks,
) -> Result<(TrackBindings<'a>, Option<Arc<TrackCopy>>)> {
    let keys: &[Vec4] = bytemuck::cast_slice::<Quat, Vec4>(t.storage());
    cached_tracks(gpu, cached, t.device_copies(), (t.offsets(), t.times(), keys))
}

fn transform_tracks<'a>(
    gpu: &Gpu,
    cached: bool,
    t: &'a TransformTracks,
) -> Result<(TrackBindings<'a>, Option<Arc<TrackCopy>>)> {
    if cached {
        // The packed set is built only where a copy is made from it.
        if let Some(c) = gpu.track_copy(t.device_copies(), || {
            let p = t.packed();
            (&p.offsets[..], &p.times[..], &p.keys[..])
        })? {
            return Ok((copy_tracks(&c), Some(c)));
        }
    }
    let p = t.packed();
    Ok((
        host_tracks(&p.offsets, &p.times, bytemuck::cast_slice(&p.keys)),
        None,
    ))
}

/// Whether a plain call of `items` items on `op` keeps the tracks on the device: not where it
/// runs on the CPU reference.
fn keeps_copy(gpu: &Gpu, op: &'static str, items: Option<usize>) -> bool {
    items.is_none_or(|n| gpu.cpu_path(op, n).is_none())
}

fn uploaded_tracks<'a>(gpu: &Gpu, t: &'a GpuTracks<'_>) -> Result<TrackBindings<'a>> {
    if !std::ptr::eq(t.gpu(), gpu) {
        return Err(Error::invalid(
            "tracks",
            None,
            "tracks were uploaded to another Gpu",
        ));
    }
    let [offsets, times, keys] = t.buffers();
    Ok([
        Constant::resident(const { SAMPLE.binding("offsets") }, offsets.0, offsets.1),
        Constant::resident(const { SAMPLE.binding("times") }, times.0, times.1),
        Constant::resident(const { SAMPLE.binding("keys") }, keys.0, keys.1),
    ])
}

/// Every one of `ntracks` tracks at every time: `out[j * ntracks + i]` is track `i` at
/// `times[j]`.
fn grid<'a>(
    ntracks: usize,
    (tracks, has_tangents): (TrackBindings<'a>, bool),
    times: &'a [f32],
    opts: SampleOptions,
    poses: bool,
) -> Result<Launch<'a>> {
    check_sample_times("times", times)?;
    require_tangents(opts, has_tangents)?;
    if u32::try_from(times.len()).is_err() {
        return Err(Error::invalid("times", None, "more than u32::MAX sample times"));
    }
    let items = ntracks
        .checked_mul(times.len())
        .ok_or_else(|| Error::invalid("times", None, "tracks x times overflows"))?;
    let params = SampleParams {
        ntracks: ntracks as u32,
        i0: 0,
        j0: 0,
    };
    let mut constants = tracks.to_vec();
    constants.push(Constant::host(
        const { SAMPLE.binding("sample_times") },
        bytemuck::cast_slice(times),
    ));
    let hook = move |start: usize, p: &mut [u8]| {
        let chunk = SampleParams {
            i0: (start % ntracks) as u32,
            j0: (start / ntracks) as u32,
            ..params
        };
        let bytes = bytemuck::bytes_of(&chunk);
        p[..bytes.len()].copy_from_slice(bytes);
    };
    Ok(Launch {
        constants,
        per_chunk: Some(Box::new(hook)),
        items: Some(items),
        ..Launch::plain().params(&params).modes(SampleModes {
            opts,
            poses,
            per_item: false,
            per_track: false,
        })
    })
}

fn tracks_launch<'a>(
    gpu: &Gpu,
    tracks: &'a RotationTracks,
    times: &'a [f32],
    opts: SampleOptions,
) -> Result<Launch<'a>> {
    // Validated before anything is uploaded.
    check_sample_times("times", times)?;
    require_tangents(opts, tracks.has_tangents())?;
    let cached = keeps_copy(gpu, "sample_tracks", tracks.len().checked_mul(times.len()));
    let (bindings, hold) = rotation_tracks(gpu, cached, tracks)?;
    let launch = grid(
        tracks.len(),
        (bindings, tracks.has_tangents()),
        times,
        opts,
        false,
    )?;
    Ok(Launch { hold, ..launch })
}

fn poses_launch<'a>(
    gpu: &Gpu,
    tracks: &'a TransformTracks,
    times: &'a [f32],
    opts: SampleOptions,
) -> Result<Launch<'a>> {
    check_sample_times("times", times)?;
    require_tangents(opts, tracks.has_tangents())?;
    let cached = keeps_copy(gpu, "sample_poses", tracks.len().checked_mul(times.len()));
    let (bindings, hold) = transform_tracks(gpu, cached, tracks)?;
    let launch = grid(tracks.len(), (bindings, tracks.has_tangents()), times, opts, true)?;
    Ok(Launch { hold, ..launch })
}

fn uploaded_launch<'a>(
    gpu: &Gpu,
    tracks: &'a GpuTracks<'_>,
    times: &'a [f32],
    opts: SampleOptions,
) -> Result<Launch<'a>> {
    grid(
        tracks.len(),
        (uploaded_tracks(gpu, tracks)?, tracks.has_tangents()),
        times,
        opts,
        false,
    )
}

fn uploaded_poses_launch<'a>(
    gpu: &Gpu,
    tracks: &'a GpuTracks<'_>,
    times: &'a [f32],
    opts: SampleOptions,
) -> Result<Launch<'a>> {
    if !tracks.has_poses() {
        return Err(Error::invalid(
            "tracks",
            None,
            "rotation tracks have no translation or scale: upload them with upload_transform_tracks",
        ));
    }
    grid(
        tracks.len(),
        (uploaded_tracks(gpu, tracks)?, tracks.has_tangents()),
        times,
        opts,
        true,
    )
}

fn at_launch<'a>(gpu: &Gpu, tracks: &'a RotationTracks, opts: SampleOptions) -> Result<Launch<'a>> {
    require_tangents(opts, tracks.has_tangents())?;
    // The item count is not known here: a call on the CPU reference under `CpuBelow` may
    // still make the copy.
    let (bindings, hold) = rotation_tracks(gpu, keeps_copy(gpu, "sample_tracks_at", None), tracks)?;
    let params = SampleParams {
        ntracks: tracks.len() as u32,
        i0: 0,
        j0: 0,
    };
    Ok(Launch {
        constants: bindings.to_vec(),
        hold,
        ..Launch::plain().params(&params).modes(SampleModes {
            opts,
            poses: false,
            per_item: true,
            per_track: false,
        })
    })
}

/// `track` and `time` pair up; as the CPU reference, a mismatch names the longer argument at
/// its first element without a partner. A non-empty call needs at least one track.
fn at_lengths(launch: &Launch<'_>, lens: &[(&'static str, usize)]) -> Result<usize> {
    let (track, time) = (lens[0].1, lens[1].1);
    if time != track {
        let (argument, other) = if time > track {
            ("time", "track")
        } else {
            ("track", "time")
        };
        let n = time.min(track);
        return Err(Error::invalid(
            argument,
            Some(n),
            format!("`track` has {track} elements and `time` has {time}: element {n} has no `{other}`"),
        ));
    }
    let params: SampleParams = bytemuck::pod_read_unaligned(&launch.params.bytes()[..12]);
    if track > 0 && params.ntracks == 0 {
        return Err(Error::invalid("track", Some(0), "there are no tracks to sample"));
    }
    Ok(track)
}

forms! {
    /// Samples every track at every time: `out[j * tracks.len() + i]` is track `i` at
    /// `times[j]` (one pose per time). Non-finite times are an error naming the index.
    generate SAMPLE_TRACKS: sample_tracks, sample_tracks_into, sample_tracks_buf;
    kernel SAMPLE, launch tracks_launch(tracks: &RotationTracks, times: &[f32], opts: SampleOptions);
    -> Quat => "dst"; cpu crate::cpu::sample::sample_tracks
}

forms! {
    /// Samples whole poses: for every time and track, T * R * S with translation and scale
    /// LERPed (held with `Step`) and rotation as `opts` say, composed on the device in one pass
    /// (glam's `Mat4::from_scale_rotation_translation`). Layout as [`Gpu::sample_tracks`].
    generate SAMPLE_POSES: sample_poses, sample_poses_into, sample_poses_buf;
    kernel SAMPLE, launch poses_launch(tracks: &TransformTracks, times: &[f32], opts: SampleOptions);
    -> Mat4 => "dst"; cpu crate::cpu::sample::sample_poses
}

forms! {
    /// [`Gpu::sample_tracks`] on uploaded tracks (the rotations of transform tracks), without
    /// uploading their keys again.
    generate SAMPLE_UPLOADED_TRACKS: sample_uploaded_tracks, sample_uploaded_tracks_into, sample_uploaded_tracks_buf;
    kernel SAMPLE, launch uploaded_launch(tracks: &GpuTracks<'_>, times: &[f32], opts: SampleOptions);
    -> Quat => "dst"
}

forms! {
    /// [`Gpu::sample_poses`] on uploaded transform tracks.
    generate SAMPLE_UPLOADED_POSES: sample_uploaded_poses, sample_uploaded_poses_into, sample_uploaded_poses_buf;
    kernel SAMPLE, launch uploaded_poses_launch(tracks: &GpuTracks<'_>, times: &[f32], opts: SampleOptions);
    -> Mat4 => "dst"
}

forms! {
    /// Samples one (track, time) pair per output: `out[i]` is track `track[i]` at `time[i]`.
    /// An out-of-range track index or a non-finite time is an error naming the element.
    map SAMPLE_TRACKS_AT: sample_tracks_at, sample_tracks_at_into, sample_tracks_at_buf;
    kernel SAMPLE, launch at_launch(tracks: &RotationTracks);
    [track: u32 => "track", time: f32 => "time"] (opts: SampleOptions)
    -> Quat => "dst"; validate at_lengths; cpu crate::cpu::sample::sample_tracks_at
}
