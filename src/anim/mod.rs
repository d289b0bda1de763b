//! Characters: a [`Skeleton`] (joint hierarchy), local joint transforms ([`Trs`]), and the
//! operations that turn them into model-space matrices ([`crate::hierarchy`]).

mod skeleton;
mod transform;

pub use skeleton::Skeleton;
pub(crate) use skeleton::NO_PARENT;
pub use transform::Trs;
