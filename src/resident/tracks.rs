//! Keyframe tracks kept on the device: uploaded once, sampled many times (every frame of an
//! animation, say) without packing and copying their keys again on each call.

use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::mem::DeviceBuffer;
use crate::resident::GpuBuffer;
use crate::tracks::{RotationTracks, TransformTracks};
use glam::{Quat, Vec4};

/// Rotation tracks, or whole transform tracks, in device buffers: made by
/// [`Gpu::upload_tracks`] or [`Gpu::upload_transform_tracks`], sampled by
/// [`Gpu::sample_uploaded_tracks`] and [`Gpu::sample_uploaded_poses`] (and their `_into` and
/// `_buf` forms).
pub struct GpuTracks<'g> {
    offsets: GpuBuffer<'g, u32>,
    times: GpuBuffer<'g, f32>,
    keys: GpuBuffer<'g, Vec4>,
    ntracks: usize,
    poses: bool,
    /// Every track (every channel, for poses) has tangents.
    tangents: bool,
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

impl<'g> GpuTracks<'g> {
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

    /// True when every track has tangents, as [`crate::Interpolation::CubicSpline`] needs.
    pub fn has_tangents(&self) -> bool {
        self.tangents
    }

    /// The `Gpu` the tracks were uploaded to.
    pub fn gpu(&self) -> &'g Gpu {
        self.keys.gpu()
    }

    /// `(buffer, bytes)` of the offsets, times and keys, in that order.
    pub(crate) fn buffers(&self) -> [(&DeviceBuffer, u64); 3] {
        [
            (self.offsets.raw(), 4 * self.offsets.len() as u64),
            (self.times.raw(), 4 * self.times.len() as u64),
            (self.keys.raw(), 16 * self.keys.len() as u64),
        ]
    }
}

impl Gpu {
    /// Uploads rotation tracks to the device once, for [`Gpu::sample_uploaded_tracks`].
    /// Each array must fit one storage binding (`maxStorageBufferRange`: 8M keys on lavapipe).
    pub fn upload_tracks(&self, tracks: &RotationTracks) -> Result<GpuTracks<'_>> {
        let keys: &[Vec4] = bytemuck::cast_slice::<Quat, Vec4>(tracks.storage());
        self.upload_flat(
            (tracks.offsets(), tracks.times(), keys),
            tracks.len(),
            false,
            tracks.has_tangents(),
        )
    }

    /// Uploads transform tracks (rotation, translation, scale) to the device once, for
    /// [`Gpu::sample_uploaded_poses`] (and [`Gpu::sample_uploaded_tracks`] for their rotations
    /// alone).
    pub fn upload_transform_tracks(&self, tracks: &TransformTracks) -> Result<GpuTracks<'_>> {
        let p = tracks.packed();
        self.upload_flat(
            (&p.offsets, &p.times, &p.keys),
            tracks.len(),
            true,
            tracks.has_tangents(),
        )
    }

    /// Uploads flat track arrays (keys followed by their tangents, where there are any).
    pub(crate) fn upload_flat(
        &self,
        (offsets, times, keys): (&[u32], &[f32], &[Vec4]),
        ntracks: usize,
        poses: bool,
        tangents: bool,
    ) -> Result<GpuTracks<'_>> {
        let bytes = 16 * keys.len() as u64;
        let max = self.limits().max_binding_bytes;
        if bytes > max {
            return Err(Error::Unsupported {
                what: format!(
                    "{} keys ({bytes} bytes) exceed the device's maxStorageBufferRange of {max} bytes",
                    keys.len()
                ),
            });
        }
        Ok(GpuTracks {
            offsets: self.buffer_from(offsets)?,
            times: self.buffer_from(times)?,
            keys: self.buffer_from(keys)?,
            ntracks,
            poses,
            tangents,
        })
    }
}
