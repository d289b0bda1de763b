//! A joint's local transform as translation, rotation and scale, laid out for the device.

use glam::{Mat4, Quat, Vec3};

/// Translation, rotation and scale of a joint, the matrix T * R * S (glam's
/// `Mat4::from_scale_rotation_translation`, glTF's node TRS). 48 bytes with padding, so that the
/// device reads it as three 16-byte vectors.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Trs {
    /// Translation.
    pub translation: Vec3,
    _pad0: f32,
    /// Rotation; any finite non-zero quaternion (it is normalised).
    pub rotation: Quat,
    /// Scale along the joint's axes, applied first.
    pub scale: Vec3,
    _pad1: f32,
}

impl Default for Trs {
    fn default() -> Self {
        Trs::IDENTITY
    }
}

impl Trs {
    /// No translation, no rotation, unit scale.
    pub const IDENTITY: Trs = Trs::new(Vec3::ZERO, Quat::IDENTITY, Vec3::ONE);

    /// The transform T * R * S.
    pub const fn new(translation: Vec3, rotation: Quat, scale: Vec3) -> Trs {
        Trs {
            translation,
            _pad0: 0.0,
            rotation,
            scale,
            _pad1: 0.0,
        }
    }

    /// T * R * S with the normalised rotation.
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation.normalize(), self.translation)
    }
}

impl From<Trs> for Mat4 {
    fn from(t: Trs) -> Mat4 {
        t.to_mat4()
    }
}

const _: () = assert!(std::mem::size_of::<Trs>() == 48);
