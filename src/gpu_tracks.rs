//! Keyframe tracks kept on the device: uploaded once, sampled many times (every frame of an
//! animation, say) without packing and copying their keys again on each call.

use crate::buffer::GpuBuffer;
use crate::dispatch::{Constant, Output};
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::slerp::PackedTracks;
use crate::tracks::{RotationTracks, SampleOptions, TransformTracks};
use glam::{Mat4, Quat, Vec4};

/// Rotation tracks, or whole transform tracks, in device buffers: made by
/// [`Gpu::upload_tracks`] or [`Gpu::upload_transform_tracks`], sampled by
/// [`Gpu::sample_uploaded_tracks_buf`] and [`Gpu::sample_uploaded_poses_buf`].
pub struct GpuTracks<'g> {
    offsets: GpuBuffer<'g, u32>,
    times: GpuBuffer<'g, f32>,
    keys: GpuBuffer<'g, Vec4>,
    ntracks: usize,
    poses: bool,
}

impl std::fmt::Debug for GpuTracks<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuTracks")
            .field("tracks", &self.ntracks)
            .field("keys", &self.keys.len())
            .field("poses", &self.poses)
            .finish()
    }
}

impl GpuTracks<'_> {
    /// Number of tracks (of rotations; for transform tracks, of whole transforms).
    pub fn len(&self) -> usize {
        self.ntracks
    }

    /// True when there are no tracks.
    pub fn is_empty(&self) -> bool {
        self.ntracks == 0
    }

    /// True for transform tracks (translation and scale with the rotation), which can be
    /// sampled as poses.
    pub fn has_poses(&self) -> bool {
        self.poses
    }

    /// The three track arrays as the sampling kernel's bindings 1-3.
    fn constants(&self) -> Vec<Constant<'_>> {
        let bound = |binding, alloc, bytes: usize| Constant {
            binding,
            bytes: &[],
            resident: Some((alloc, bytes as u64)),
        };
        vec![
            bound(1, &self.offsets.alloc, 4 * self.offsets.len()),
            bound(2, &self.times.alloc, 4 * self.times.len()),
            bound(3, &self.keys.alloc, 16 * self.keys.len()),
        ]
    }
}

impl Gpu {
    /// Uploads rotation tracks to the device once, for [`Gpu::sample_uploaded_tracks_buf`].
    /// Each array must fit one storage binding (`maxStorageBufferRange`: 8M keys on lavapipe).
    pub fn upload_tracks(&self, tracks: &RotationTracks) -> Result<GpuTracks<'_>> {
        self.upload_packed(&PackedTracks::rotations(tracks), tracks.len(), false)
    }

    /// Uploads transform tracks (rotation, translation, scale) to the device once, for
    /// [`Gpu::sample_uploaded_poses_buf`] (and [`Gpu::sample_uploaded_tracks_buf`] for their
    /// rotations alone).
    pub fn upload_transform_tracks(&self, tracks: &TransformTracks) -> Result<GpuTracks<'_>> {
        self.upload_packed(&PackedTracks::transforms(tracks)?, tracks.len(), true)
    }

    fn upload_packed(&self, packed: &PackedTracks, ntracks: usize, poses: bool) -> Result<GpuTracks<'_>> {
        let bytes = 16 * packed.keys.len() as u64;
        if bytes > self.limits.max_binding_bytes {
            return Err(Error::Unsupported {
                what: format!(
                    "{} keys ({bytes} bytes) exceed the device's maxStorageBufferRange of {} bytes",
                    packed.keys.len(),
                    self.limits.max_binding_bytes
                ),
            });
        }
        Ok(GpuTracks {
            offsets: self.buffer_from(&packed.offsets)?,
            times: self.buffer_from(&packed.times)?,
            keys: self.buffer_from(&packed.keys)?,
            ntracks,
            poses,
        })
    }

    /// [`Gpu::sample_tracks_buf`] on uploaded tracks (the rotations of transform tracks):
    /// `dst[j * tracks.len() + i]` is track `i` at `times[j]`.
    pub fn sample_uploaded_tracks_buf(
        &self,
        tracks: &GpuTracks<'_>,
        times: &[f32],
        opts: SampleOptions,
        dst: &mut GpuBuffer<'_, Quat>,
    ) -> Result<()> {
        self.check_uploaded(tracks, times, dst.len(), dst.gpu())?;
        let out = Output::buffer(6, dst);
        self.sample_into(tracks.constants(), tracks.len(), times, opts, false, out)
    }

    /// [`Gpu::sample_poses_buf`] on uploaded transform tracks: T * R * S for every time and
    /// track, laid out as [`Gpu::sample_uploaded_tracks_buf`].
    pub fn sample_uploaded_poses_buf(
        &self,
        tracks: &GpuTracks<'_>,
        times: &[f32],
        opts: SampleOptions,
        dst: &mut GpuBuffer<'_, Mat4>,
    ) -> Result<()> {
        if !tracks.poses {
            return Err(Error::invalid(
                "tracks",
                None,
                "rotation tracks have no translation or scale: upload them with upload_transform_tracks",
            ));
        }
        self.check_uploaded(tracks, times, dst.len(), dst.gpu())?;
        let out = Output::buffer(6, dst);
        self.sample_into(tracks.constants(), tracks.len(), times, opts, true, out)
    }

    fn check_uploaded(
        &self,
        tracks: &GpuTracks<'_>,
        times: &[f32],
        dst_len: usize,
        dst_gpu: &Gpu,
    ) -> Result<()> {
        if !std::ptr::eq(tracks.keys.gpu(), self) {
            return Err(Error::invalid(
                "tracks",
                None,
                "tracks were uploaded to another Gpu",
            ));
        }
        self.check_sample_dst(tracks.len(), times, dst_len, dst_gpu)
    }
}
