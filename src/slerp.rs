//! SLERP, NLERP and keyframe-track sampling on the device.
//!
//! Conventions (the same in [`crate::cpu::slerp`] and [`crate::cpu::sample`]):
//! - SLERP(a, b, t) = sin((1-t)θ)/sin θ · a + sin(tθ)/sin θ · b, θ = arccos(a·b), along the
//!   shorter arc (b is negated when a·b < 0, decided bit for bit as
//!   [`crate::cpu::slerp::hemisphere_sign`] does), for any finite t: outside [0, 1] it
//!   extrapolates at constant angular speed. When θ < 1.41e-3 (a·b > 1 - 1e-6) the LERP weights
//!   are used, which differ from SLERP by less than 1e-10 there. Results are unit length for
//!   every finite t (tθ is reduced exactly), and within 1e-6 of f64 for t in
//!   [`crate::cpu::slerp::ACCURATE_T`]. arccos and sin are polynomial implementations accurate
//!   to ~2e-7 on every device (GLSL's `acos` on lavapipe is off by 1.6e-4).
//! - NLERP is normalised LERP along the shorter arc. It moves at constant speed along the
//!   chord, not the arc, so the rotation is slower near the keys and faster between them.
//! - Inputs need not be unit: they are normalised first. Zero or non-finite quaternions and
//!   non-finite parameters are [`Error::InvalidInput`] with the index.
//! - Track sampling: see [`crate::tracks`] for building tracks and [`crate::cpu::sample`] for the
//!   exact time mapping (Clamp as glTF, Loop by floor-mod; a time equal to a key time returns
//!   that key exactly, the last key included).

use crate::buffer::GpuBuffer;
use crate::dispatch::{BadItem, Constant, Input, Job, Output};
use crate::error::{check_len, Error, Result};
use crate::gpu::Gpu;
use crate::kernels::{Kernel, Modes};
use crate::tracks::{
    check_sample_times, Extrapolation, Interpolation, RotationTracks, SampleOptions, TransformTracks,
    Vec3Tracks,
};
use glam::{Mat4, Quat, Vec4};
use std::borrow::Cow;

/// `OP` codes of the `slerp` kernel.
pub(crate) const OP_SLERP: u32 = 0;
pub(crate) const OP_NLERP: u32 = 1;

/// Push parameters of the `sample_tracks` kernel (after the header).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SampleParams {
    ntracks: u32,
    i0: u32,
    j0: u32,
}

/// The `sample_tracks` kernel's modes: interpolation, extrapolation, pose output, and whether
/// each item names its own track and time.
fn sample_modes(opts: SampleOptions, poses: bool, at_mode: bool) -> Modes {
    let interpolation = match opts.interpolation {
        Interpolation::Slerp => 0,
        Interpolation::Nlerp => 1,
        Interpolation::Step => 2,
    };
    let extrapolation = match opts.extrapolation {
        Extrapolation::Clamp => 0,
        Extrapolation::Loop => 1,
    };
    [interpolation, extrapolation, u32::from(poses), u32::from(at_mode)]
}

fn sample_params(ntracks: usize) -> SampleParams {
    SampleParams {
        ntracks: ntracks as u32,
        i0: 0,
        j0: 0,
    }
}

/// Flat track arrays as the kernel reads them: borrowed from rotation tracks (a quaternion has
/// the layout of a vec4), concatenated for transform tracks.
pub(crate) struct PackedTracks<'a> {
    pub(crate) offsets: Cow<'a, [u32]>,
    pub(crate) times: Cow<'a, [f32]>,
    pub(crate) keys: Cow<'a, [Vec4]>,
}

impl<'a> PackedTracks<'a> {
    pub(crate) fn rotations(t: &'a RotationTracks) -> Self {
        let keys = match bytemuck::try_cast_slice::<Quat, Vec4>(t.keys()) {
            Ok(k) => Cow::Borrowed(k),
            Err(_) => Cow::Owned(t.keys().iter().map(|q| Vec4::from(*q)).collect()),
        };
        PackedTracks {
            offsets: Cow::Borrowed(t.offsets()),
            times: Cow::Borrowed(t.times()),
            keys,
        }
    }

    /// Rotation, translation and scale tracks, one after the other.
    pub(crate) fn transforms(t: &'a TransformTracks) -> Result<Self> {
        let mut packed = PackedTracks::rotations(t.rotations());
        packed.append_vec3(t.translations())?;
        packed.append_vec3(t.scales())?;
        Ok(packed)
    }

    /// The track arrays as the kernel's constant bindings 1-3.
    fn constants(&self) -> Vec<Constant<'_>> {
        vec![
            Constant::host(1, bytemuck::cast_slice(&self.offsets)),
            Constant::host(2, bytemuck::cast_slice(&self.times)),
            Constant::host(3, bytemuck::cast_slice(&self.keys)),
        ]
    }

    /// Appends translation or scale tracks after the ones already packed.
    fn append_vec3(&mut self, t: &Vec3Tracks) -> Result<()> {
        let base = u32::try_from(self.keys.len())
            .map_err(|_| Error::invalid("tracks", None, "more than u32::MAX keys in all"))?;
        let offsets = self.offsets.to_mut();
        offsets.pop();
        for o in t.offsets() {
            let o = o
                .checked_add(base)
                .ok_or_else(|| Error::invalid("tracks", None, "more than u32::MAX keys in all"))?;
            offsets.push(o);
        }
        self.times.to_mut().extend_from_slice(t.times());
        self.keys.to_mut().extend(t.keys().iter().map(|v| v.extend(0.0)));
        Ok(())
    }
}

/// The SLERP/NLERP kernel ([`OP_SLERP`] or [`OP_NLERP`]): a, b, t at bindings 1-3, output at 4.
pub(crate) fn interpolate_job<'a>(op: u32, items: usize, inputs: [Input<'a>; 3], out: Output<'a>) -> Job<'a> {
    Job {
        kernel: Kernel::Slerp,
        modes: [op, 0, 0, 0],
        params: &[],
        items,
        inputs: inputs.into(),
        outputs: vec![out],
        constants: Vec::new(),
        per_chunk: None,
        bad_item: Some(BadItem {
            argument: "a, b or t",
            reason: "zero or non-finite quaternion, or non-finite t",
        }),
    }
}

impl Gpu {
    fn interpolate_each(&self, op: u32, a: &[Quat], b: &[Quat], t: &[f32]) -> Result<Vec<Quat>> {
        check_len("b", b.len(), "a", a.len())?;
        check_len("t", t.len(), "a", a.len())?;
        let mut out = crate::memory::output_vec(a.len());
        self.run(interpolate_job(
            op,
            a.len(),
            [Input::host(1, a), Input::host(2, b), Input::host(3, t)],
            Output::host(4, &mut out),
        ))
        .map_err(|e| match e {
            Error::InvalidInput { index: Some(i), .. } => {
                // As the kernel's quat_bad: non-finite, or every component zero (a tiny
                // quaternion, whose squared length underflows, is valid).
                let bad = |q: Quat| !q.is_finite() || q == Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
                let (argument, reason) = if bad(a[i]) {
                    ("a", crate::quat::BAD_QUAT)
                } else if bad(b[i]) {
                    ("b", crate::quat::BAD_QUAT)
                } else {
                    ("t", "interpolation parameter is NaN or infinite")
                };
                Error::invalid(argument, Some(i), reason)
            }
            e => e,
        })?;
        Ok(out)
    }

    /// SLERP of each pair: `out[i] = slerp(a[i], b[i], t[i])`, shorter arc, any t, unit output
    /// (see the module doc). All three lengths must match.
    pub fn slerp_each(&self, a: &[Quat], b: &[Quat], t: &[f32]) -> Result<Vec<Quat>> {
        self.interpolate_each(OP_SLERP, a, b, t)
    }

    /// Normalised LERP of each pair, shorter arc. Cheaper than SLERP but not constant speed.
    pub fn nlerp_each(&self, a: &[Quat], b: &[Quat], t: &[f32]) -> Result<Vec<Quat>> {
        self.interpolate_each(OP_NLERP, a, b, t)
    }

    /// Number of samples of `ntracks` tracks at `times`, after checking the times.
    fn sample_count(ntracks: usize, times: &[f32]) -> Result<usize> {
        check_sample_times("times", times)?;
        if u32::try_from(times.len()).is_err() {
            return Err(Error::invalid("times", None, "more than u32::MAX sample times"));
        }
        ntracks
            .checked_mul(times.len())
            .ok_or_else(|| Error::invalid("times", None, "tracks x times overflows"))
    }

    /// Checks the times and that a device buffer `dst` of this `Gpu` holds `ntracks` x
    /// `times.len()` samples.
    pub(crate) fn check_sample_dst(
        &self,
        ntracks: usize,
        times: &[f32],
        dst_len: usize,
        dst_gpu: &Gpu,
    ) -> Result<()> {
        let items = Self::sample_count(ntracks, times)?;
        check_len("dst", dst_len, "tracks x times", items)?;
        if !std::ptr::eq(dst_gpu, self) {
            return Err(Error::invalid("dst", None, "buffer belongs to another Gpu"));
        }
        Ok(())
    }

    /// Samples the tracks bound by `tracks` (bindings 1-3) at every time into `out` (`items` =
    /// tracks x times, already checked).
    pub(crate) fn sample_into<'a>(
        &self,
        mut tracks: Vec<Constant<'a>>,
        ntracks: usize,
        times: &'a [f32],
        opts: SampleOptions,
        poses: bool,
        out: Output<'_>,
    ) -> Result<()> {
        let items = ntracks * times.len();
        if items == 0 {
            return Ok(());
        }
        tracks.push(Constant::host(4, bytemuck::cast_slice(times)));
        let params = sample_params(ntracks);
        let hook = move |start: usize, p: &mut [u8]| {
            let chunk = SampleParams {
                i0: (start % ntracks) as u32,
                j0: (start / ntracks) as u32,
                ..params
            };
            let bytes = bytemuck::bytes_of(&chunk);
            p[..bytes.len()].copy_from_slice(bytes);
        };
        self.run(Job {
            kernel: Kernel::SampleTracks,
            modes: sample_modes(opts, poses, false),
            params: bytemuck::bytes_of(&params),
            items,
            inputs: Vec::new(),
            outputs: vec![out],
            constants: tracks,
            per_chunk: Some(&hook),
            bad_item: None,
        })
    }

    fn sample_packed<T: bytemuck::Pod>(
        &self,
        packed: &PackedTracks,
        ntracks: usize,
        times: &[f32],
        opts: SampleOptions,
        poses: bool,
    ) -> Result<Vec<T>> {
        let items = Self::sample_count(ntracks, times)?;
        // A failed allocation is an error, not an abort; the probe is freed before the real one.
        Vec::<T>::new()
            .try_reserve_exact(items)
            .map_err(|_| Error::OutOfMemory {
                kind: "host",
                during: "allocating the sampled output".into(),
            })?;
        let mut out = crate::memory::output_vec(items);
        self.sample_into(
            packed.constants(),
            ntracks,
            times,
            opts,
            poses,
            Output::host(6, &mut out),
        )?;
        Ok(out)
    }

    /// [`Gpu::sample_tracks`] into a device buffer of `tracks.len() * times.len()` elements.
    pub fn sample_tracks_buf(
        &self,
        tracks: &RotationTracks,
        times: &[f32],
        opts: SampleOptions,
        dst: &mut GpuBuffer<'_, Quat>,
    ) -> Result<()> {
        self.check_sample_dst(tracks.len(), times, dst.len(), dst.gpu())?;
        let packed = PackedTracks::rotations(tracks);
        self.sample_into(
            packed.constants(),
            tracks.len(),
            times,
            opts,
            false,
            Output::buffer(6, dst),
        )
    }

    /// [`Gpu::sample_poses`] into a device buffer of `tracks.len() * times.len()` matrices.
    pub fn sample_poses_buf(
        &self,
        tracks: &TransformTracks,
        times: &[f32],
        opts: SampleOptions,
        dst: &mut GpuBuffer<'_, Mat4>,
    ) -> Result<()> {
        self.check_sample_dst(tracks.len(), times, dst.len(), dst.gpu())?;
        let packed = PackedTracks::transforms(tracks)?;
        self.sample_into(
            packed.constants(),
            tracks.len(),
            times,
            opts,
            true,
            Output::buffer(6, dst),
        )
    }

    /// Samples every track at every time: `out[j * tracks.len() + i]` is track `i` at
    /// `times[j]` (one pose per time). Non-finite times are an error naming the index.
    pub fn sample_tracks(
        &self,
        tracks: &RotationTracks,
        times: &[f32],
        opts: SampleOptions,
    ) -> Result<Vec<Quat>> {
        let packed = PackedTracks::rotations(tracks);
        self.sample_packed(&packed, tracks.len(), times, opts, false)
    }

    /// Samples one (track, time) pair per output: `out[i]` is track `track[i]` at `time[i]`.
    /// An out-of-range track index or a non-finite time is an error naming the element.
    pub fn sample_tracks_at(
        &self,
        tracks: &RotationTracks,
        track: &[u32],
        time: &[f32],
        opts: SampleOptions,
    ) -> Result<Vec<Quat>> {
        if time.len() != track.len() {
            // As the CPU reference: the longer argument, at its first element without a partner.
            let (argument, other) = if time.len() > track.len() {
                ("time", "track")
            } else {
                ("track", "time")
            };
            let n = time.len().min(track.len());
            return Err(Error::invalid(
                argument,
                Some(n),
                format!(
                    "`track` has {} elements and `time` has {}: element {n} has no `{other}`",
                    track.len(),
                    time.len()
                ),
            ));
        }
        if track.is_empty() {
            return Ok(Vec::new());
        }
        if tracks.is_empty() {
            return Err(Error::invalid("track", Some(0), "there are no tracks to sample"));
        }
        let packed = PackedTracks::rotations(tracks);
        let mut out = crate::memory::output_vec(track.len());
        let params = sample_params(tracks.len());
        let ntracks = tracks.len();
        self.run(Job {
            kernel: Kernel::SampleTracks,
            modes: sample_modes(opts, false, true),
            params: bytemuck::bytes_of(&params),
            items: track.len(),
            inputs: vec![Input::host(4, time), Input::host(5, track)],
            outputs: vec![Output::host(6, &mut out)],
            constants: packed.constants(),
            per_chunk: None,
            bad_item: Some(BadItem {
                argument: "track",
                reason: "",
            }),
        })
        .map_err(|e| match e {
            Error::InvalidInput { index: Some(i), .. } if (track[i] as usize) >= ntracks => Error::invalid(
                "track",
                Some(i),
                format!(
                    "track index {} is out of range (there are {ntracks} tracks)",
                    track[i]
                ),
            ),
            Error::InvalidInput { index: Some(i), .. } => {
                Error::invalid("time", Some(i), format!("sample time {} is not finite", time[i]))
            }
            e => e,
        })?;
        Ok(out)
    }

    /// Samples whole poses: for every time and track, T * R * S with translation and scale
    /// LERPed (held with `Step`) and rotation as `opts` say, composed on the device in one pass
    /// (glam's `Mat4::from_scale_rotation_translation`). Layout as [`Gpu::sample_tracks`].
    pub fn sample_poses(
        &self,
        tracks: &TransformTracks,
        times: &[f32],
        opts: SampleOptions,
    ) -> Result<Vec<Mat4>> {
        let packed = PackedTracks::transforms(tracks)?;
        self.sample_packed(&packed, tracks.len(), times, opts, true)
    }
}
