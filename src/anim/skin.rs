//! Skins and skinned meshes: which joints deform a mesh and with what bind pose, and the
//! mesh's vertices with up to four joint influences each (glTF `JOINTS_0` / `WEIGHTS_0`).

use crate::affine::check_affine;
use crate::anim::Skeleton;
use crate::error::{check_len, Error, Result};
use glam::{Mat4, Vec3, Vec4};

/// How skinned vertices follow their joints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SkinMethod {
    /// Linear blend skinning: the vertex is moved by the weighted sum of its joint matrices
    /// (glTF's definition). Normals use the blended matrix's inverse transpose.
    #[default]
    Linear,
    /// Dual-quaternion skinning: the joints' rigid motions are blended as dual quaternions
    /// (with each vertex's rotations taken in one hemisphere), which keeps volume at twisting
    /// joints where linear blending collapses. Every joint matrix must be a rotation, a
    /// uniform scale and a translation (within [`RIGID_TOLERANCE`]); the vertex is scaled by
    /// the weighted mean of its joints' scales first. Anything else (non-uniform scale, shear,
    /// mirroring) is an error naming the joint matrix: use `Linear` there.
    DualQuaternion,
}

/// Relative tolerance of the dual-quaternion check: the axes of a joint matrix must be
/// orthogonal and of one length `s` within `RIGID_TOLERANCE * s`.
pub const RIGID_TOLERANCE: f32 = 1e-4;

/// Options of the skinning operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SkinOptions {
    /// Linear or dual-quaternion blending.
    pub method: SkinMethod,
    /// How many poses the joint matrices hold: `joint_matrices[instance * joints + j]`, and
    /// the result is `[instance * vertices + v]`. At least 1.
    pub instances: usize,
}

impl Default for SkinOptions {
    fn default() -> Self {
        SkinOptions {
            method: SkinMethod::Linear,
            instances: 1,
        }
    }
}

/// The joint indices of a mesh's vertices, four per vertex, as glTF stores them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointIndices<'a> {
    /// `JOINTS_0` as unsigned bytes.
    U8(&'a [[u8; 4]]),
    /// `JOINTS_0` as unsigned shorts.
    U16(&'a [[u16; 4]]),
}

impl<'a> From<&'a [[u8; 4]]> for JointIndices<'a> {
    fn from(v: &'a [[u8; 4]]) -> Self {
        JointIndices::U8(v)
    }
}

impl<'a> From<&'a [[u16; 4]]> for JointIndices<'a> {
    fn from(v: &'a [[u16; 4]]) -> Self {
        JointIndices::U16(v)
    }
}

impl<'a> From<&'a Vec<[u8; 4]>> for JointIndices<'a> {
    fn from(v: &'a Vec<[u8; 4]>) -> Self {
        JointIndices::U8(v)
    }
}

impl<'a> From<&'a Vec<[u16; 4]>> for JointIndices<'a> {
    fn from(v: &'a Vec<[u16; 4]>) -> Self {
        JointIndices::U16(v)
    }
}

impl<'a> JointIndices<'a> {
    /// Number of vertices.
    pub fn len(&self) -> usize {
        match self {
            JointIndices::U8(v) => v.len(),
            JointIndices::U16(v) => v.len(),
        }
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The four indices of vertex `v` (panics past the end, as slice indexing does).
    pub fn get(&self, v: usize) -> [u16; 4] {
        match self {
            JointIndices::U8(i) => i[v].map(u16::from),
            JointIndices::U16(i) => i[v],
        }
    }

    /// The indices as the device reads them (one or two 32-bit words per vertex).
    pub(crate) fn bytes(self) -> &'a [u8] {
        match self {
            JointIndices::U8(v) => bytemuck::cast_slice(v),
            JointIndices::U16(v) => bytemuck::cast_slice(v),
        }
    }

    /// Whether the indices are bytes.
    pub(crate) fn is_u8(&self) -> bool {
        matches!(self, JointIndices::U8(_))
    }
}

/// Checks the influences of every vertex: a joint index at or past `joints` (named
/// `joint_indices`) or a negative or non-finite weight (named `weights`), at the first such
/// vertex, the index before the weight for one vertex (as the device reports them).
pub(crate) fn check_influences(
    joint_indices: JointIndices<'_>,
    weights: &[Vec4],
    joints: usize,
) -> Result<()> {
    for (v, w) in weights.iter().enumerate().take(joint_indices.len()) {
        check_vertex(joint_indices.get(v), *w, joints, v)?;
    }
    Ok(())
}

/// The check of one vertex's influences.
#[inline]
pub(crate) fn check_vertex(idx: [u16; 4], w: Vec4, joints: usize, v: usize) -> Result<()> {
    if let Some(j) = idx.iter().find(|j| usize::from(**j) >= joints) {
        return Err(Error::invalid(
            "joint_indices",
            Some(v),
            format!("joint index {j} is past the skin's {joints} joints"),
        ));
    }
    if !w.is_finite() || w.cmplt(Vec4::ZERO).any() {
        return Err(Error::invalid(
            "weights",
            Some(v),
            format!("weights {w} are negative or not finite"),
        ));
    }
    Ok(())
}

/// Checks that a skin's joints lie in `skeleton` (named `skin`, the skin joint) and, with a
/// mesh, that its influences index the skin's joints.
pub(crate) fn check_character(skeleton: &Skeleton, skin: &Skin, mesh: Option<&SkinnedMesh>) -> Result<()> {
    if let Some(k) = skin.joints().iter().position(|j| *j as usize >= skeleton.len()) {
        return Err(Error::invalid(
            "skin",
            Some(k),
            format!(
                "joint {} is past the skeleton's {} joints",
                skin.joints()[k],
                skeleton.len()
            ),
        ));
    }
    if let Some(mesh) = mesh {
        check_influences(mesh.joint_indices(), mesh.weights(), skin.len())?;
    }
    Ok(())
}

/// Checks that a clip animates the joints of a skeleton of `joints` joints (named `clip`).
pub(crate) fn check_clip_joints(clip_joints: usize, joints: usize) -> Result<()> {
    if clip_joints != joints {
        return Err(Error::invalid(
            "clip",
            None,
            format!("animates {clip_joints} joints but the skin's skeleton has {joints}"),
        ));
    }
    Ok(())
}

/// Checks that `m` is a rotation times a positive uniform scale with a translation, as
/// dual-quaternion skinning needs; `argument` and `index` name it in the error.
pub(crate) fn check_rigid(m: &Mat4, argument: &str, index: Option<usize>) -> Result<()> {
    check_affine(m, argument, index)?;
    let axes = [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()];
    let s = axes.iter().map(|a| a.length()).sum::<f32>() / 3.0;
    let tol = RIGID_TOLERANCE * s;
    let orthogonal = axes[0].dot(axes[1]).abs() <= tol * s
        && axes[1].dot(axes[2]).abs() <= tol * s
        && axes[2].dot(axes[0]).abs() <= tol * s;
    let uniform = axes.iter().all(|a| (a.length() - s).abs() <= tol);
    let det = axes[0].dot(axes[1].cross(axes[2]));
    if s > 0.0 && s.is_finite() && orthogonal && uniform && det > 0.0 {
        return Ok(());
    }
    Err(Error::invalid(
        argument,
        index,
        "matrix is not a rotation, a uniform scale and a translation (it shears, scales \
         non-uniformly or mirrors): dual-quaternion skinning cannot follow it; use SkinMethod::Linear",
    ))
}

/// Which joints of a [`Skeleton`] deform a mesh, and the inverse of each one's bind pose: the
/// skinning matrix of skin joint `k` is `model(joints[k]) * inverse_bind[k]` (glTF's skin).
#[derive(Clone, Debug, PartialEq)]
pub struct Skin {
    joints: Vec<u32>,
    inverse_bind: Vec<Mat4>,
}

impl Skin {
    /// A skin of `joints` (skeleton joint indices) with their inverse bind matrices.
    ///
    /// Errors: lengths differ (`inverse_bind`), a joint index past the skeleton (`joints`, its
    /// position), an inverse bind matrix that is not finite and affine (`inverse_bind`, its
    /// position).
    pub fn new(skeleton: &Skeleton, joints: &[usize], inverse_bind: &[Mat4]) -> Result<Skin> {
        check_len("inverse_bind", inverse_bind.len(), "joints", joints.len())?;
        let n = skeleton.len();
        for (k, j) in joints.iter().enumerate() {
            if *j >= n {
                return Err(Error::invalid(
                    "joints",
                    Some(k),
                    format!("joint {j} is past the skeleton's {n} joints"),
                ));
            }
        }
        for (k, m) in inverse_bind.iter().enumerate() {
            check_affine(m, "inverse_bind", Some(k))?;
        }
        Ok(Skin {
            joints: joints.iter().map(|j| *j as u32).collect(),
            inverse_bind: inverse_bind.to_vec(),
        })
    }

    /// Number of skin joints.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Whether the skin has no joints.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The skeleton joint of each skin joint.
    pub fn joints(&self) -> &[u32] {
        &self.joints
    }

    /// The inverse bind matrix of each skin joint.
    pub fn inverse_bind(&self) -> &[Mat4] {
        &self.inverse_bind
    }
}

/// The joint indices a [`SkinnedMesh`] owns.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum JointStorage {
    /// Bytes.
    U8(Vec<[u8; 4]>),
    /// Shorts.
    U16(Vec<[u16; 4]>),
}

impl JointStorage {
    /// Borrowed.
    pub fn as_indices(&self) -> JointIndices<'_> {
        match self {
            JointStorage::U8(v) => JointIndices::U8(v),
            JointStorage::U16(v) => JointIndices::U16(v),
        }
    }
}

/// A mesh in its bind pose with up to four joint influences per vertex, validated once
/// against the number of skin joints, so that every later skinning of it is checked already.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinnedMesh {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    joints: JointStorage,
    weights: Vec<Vec4>,
}

impl SkinnedMesh {
    /// Validates a mesh whose influences index `skin_joints` joints.
    ///
    /// Errors: a length that differs from `positions` (`normals`, `joint_indices` or
    /// `weights`), and the influence errors of [`crate::Gpu::skin_points`] naming the vertex.
    /// Weights need not sum to 1 (they are divided by their sum); all-zero weights keep the
    /// vertex in its bind pose. NaN positions are not errors: they propagate.
    pub fn new(
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        joint_indices: JointStorage,
        weights: Vec<Vec4>,
        skin_joints: usize,
    ) -> Result<SkinnedMesh> {
        let n = positions.len();
        if let Some(normals) = &normals {
            check_len("normals", normals.len(), "positions", n)?;
        }
        check_len("joint_indices", joint_indices.as_indices().len(), "positions", n)?;
        check_len("weights", weights.len(), "positions", n)?;
        check_influences(joint_indices.as_indices(), &weights, skin_joints)?;
        Ok(SkinnedMesh {
            positions,
            normals,
            joints: joint_indices,
            weights,
        })
    }

    /// A mesh of no vertices (for evaluating joint matrices alone).
    pub fn empty() -> SkinnedMesh {
        SkinnedMesh {
            positions: Vec::new(),
            normals: None,
            joints: JointStorage::U16(Vec::new()),
            weights: Vec::new(),
        }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Bind-pose positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Bind-pose normals, where the mesh has them.
    pub fn normals(&self) -> Option<&[Vec3]> {
        self.normals.as_deref()
    }

    /// Joint indices.
    pub fn joint_indices(&self) -> JointIndices<'_> {
        self.joints.as_indices()
    }

    /// Weights, as given.
    pub fn weights(&self) -> &[Vec4] {
        &self.weights
    }
}
