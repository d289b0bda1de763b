//! What clip evaluation keeps on the device between frames: a clip's tracks ([`GpuClip`]) and a
//! skeleton with its skin and mesh ([`GpuSkin`]), uploaded once.

use crate::anim::skin::check_character;
use crate::anim::{Clip, JointIndices, Skeleton, Skin, SkinnedMesh};
use crate::context::Gpu;
use crate::error::Result;
use crate::ops::clip_sequence::ClipScratch;
use crate::ops::sample::interpolation_code;
use crate::resident::{GpuBuffer, GpuTracks};
use crate::tracks::Interpolation;
use glam::{Mat4, Vec3, Vec4};
use std::sync::Mutex;

/// An animation clip on the device, made by [`Gpu::upload_clip`] and evaluated by
/// [`Gpu::evaluate_clip`] and its relatives without uploading its keys again.
pub struct GpuClip<'g> {
    tracks: GpuTracks<'g>,
    /// The interpolation every animated track shares; `None` when they differ (the kernel
    /// then reads each track's own).
    shared: Option<Interpolation>,
    start: f32,
    end: f32,
    name: Option<String>,
}

impl std::fmt::Debug for GpuClip<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuClip")
            .field("name", &self.name)
            .field("joints", &self.tracks.len())
            .field("shared_interpolation", &self.shared)
            .finish()
    }
}

impl<'g> GpuClip<'g> {
    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.tracks.len()
    }

    /// First key time.
    pub fn start(&self) -> f32 {
        self.start
    }

    /// Last key time.
    pub fn end(&self) -> f32 {
        self.end
    }

    /// The clip's name.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// The `Gpu` it lives on.
    pub fn gpu(&self) -> &'g Gpu {
        self.tracks.gpu()
    }

    pub(crate) fn tracks(&self) -> &GpuTracks<'g> {
        &self.tracks
    }

    pub(crate) fn shared_interpolation(&self) -> Option<Interpolation> {
        self.shared
    }
}

impl Gpu {
    /// Uploads a clip once: its tracks, tangents and each track's interpolation.
    pub fn upload_clip(&self, clip: &Clip) -> Result<GpuClip<'_>> {
        let p = clip.tracks().packed();
        let n = clip.joints();
        // Tracks of one key sample alike in every mode: only animated ones decide.
        let mut animated = (0..3 * n).filter(|&k| p.offsets[k + 1] - p.offsets[k] > 1);
        let first = animated.next().map(|k| clip.interpolations()[k]);
        let shared = match first {
            None => Some(Interpolation::Step),
            Some(i) if animated.all(|k| clip.interpolations()[k] == i) => Some(i),
            Some(_) => None,
        };
        let mut offsets = p.offsets.clone();
        if shared.is_none() {
            offsets.extend(clip.interpolations().iter().map(|i| interpolation_code(*i)));
        }
        let tracks = self.upload_flat((&offsets, &p.times, &p.keys), n, true, false)?;
        Ok(GpuClip {
            tracks,
            shared,
            start: clip.start(),
            end: clip.end(),
            name: clip.name().map(str::to_string),
        })
    }

    /// Uploads a skeleton with its skin and mesh once, for [`Gpu::evaluate_clip`]. The mesh's
    /// influences are checked against the skin's joints (errors as [`SkinnedMesh::new`]), and
    /// the skin's joints against the skeleton (`skin`).
    pub fn upload_skin(&self, skeleton: &Skeleton, skin: &Skin, mesh: &SkinnedMesh) -> Result<GpuSkin<'_>> {
        check_character(skeleton, skin, Some(mesh))?;
        let words: Vec<u32> = match mesh.joint_indices() {
            JointIndices::U8(v) => v.iter().map(|i| u32::from_le_bytes(*i)).collect(),
            JointIndices::U16(v) => v
                .iter()
                .flat_map(|i| {
                    [
                        u32::from(i[0]) | u32::from(i[1]) << 16,
                        u32::from(i[2]) | u32::from(i[3]) << 16,
                    ]
                })
                .collect(),
        };
        Ok(GpuSkin {
            skeleton: skeleton.clone(),
            joints: skin.len(),
            vertices: mesh.len(),
            parents: self.buffer_from(skeleton.table())?,
            order: self.buffer_from(skeleton.order())?,
            joint_nodes: self.buffer_from(skin.joints())?,
            inverse_bind: self.buffer_from(skin.inverse_bind())?,
            positions: self.buffer_from(mesh.positions())?,
            normals: mesh.normals().map(|n| self.buffer_from(n)).transpose()?,
            joint_indices: self.buffer_from(&words)?,
            u8_indices: matches!(mesh.joint_indices(), JointIndices::U8(_)),
            weights: self.buffer_from(mesh.weights())?,
            scratch: Mutex::new(None),
        })
    }
}

/// A skeleton, a skin and a skinned mesh on the device, made by [`Gpu::upload_skin`]. It also
/// keeps the working memory of clip evaluation (joint matrices and intermediate results for
/// as many instances as the largest call so far), so that calls after the first allocate
/// nothing. Calls on one `GpuSkin` from several threads take turns.
pub struct GpuSkin<'g> {
    pub(crate) skeleton: Skeleton,
    pub(crate) joints: usize,
    pub(crate) vertices: usize,
    pub(crate) parents: GpuBuffer<'g, u32>,
    pub(crate) order: GpuBuffer<'g, u32>,
    pub(crate) joint_nodes: GpuBuffer<'g, u32>,
    pub(crate) inverse_bind: GpuBuffer<'g, Mat4>,
    pub(crate) positions: GpuBuffer<'g, Vec3>,
    pub(crate) normals: Option<GpuBuffer<'g, Vec3>>,
    pub(crate) joint_indices: GpuBuffer<'g, u32>,
    pub(crate) u8_indices: bool,
    pub(crate) weights: GpuBuffer<'g, Vec4>,
    pub(crate) scratch: Mutex<Option<ClipScratch<'g>>>,
}

impl std::fmt::Debug for GpuSkin<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuSkin")
            .field("nodes", &self.skeleton.len())
            .field("joints", &self.joints)
            .field("vertices", &self.vertices)
            .finish()
    }
}

impl<'g> GpuSkin<'g> {
    /// The skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Number of skin joints.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Number of mesh vertices.
    pub fn vertices(&self) -> usize {
        self.vertices
    }

    /// Whether the mesh has normals.
    pub fn has_normals(&self) -> bool {
        self.normals.is_some()
    }

    /// The `Gpu` it lives on.
    pub fn gpu(&self) -> &'g Gpu {
        self.positions.gpu()
    }
}
