//! Characters: a [`Skeleton`] (joint hierarchy), local joint transforms ([`Trs`]), skins and
//! skinned meshes, and the operations on them: [`crate::hierarchy`] (local to model space) and
//! [`crate::skin`] (vertices moved by their joints).

pub(crate) mod clip;
pub(crate) mod skeleton;
pub(crate) mod skin;
mod transform;

pub use clip::{Channel, ChannelData, Clip};
pub use skeleton::Skeleton;
pub use skin::{JointIndices, JointStorage, Skin, SkinMethod, SkinOptions, SkinnedMesh, RIGID_TOLERANCE};
pub use transform::Trs;
