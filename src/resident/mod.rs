//! Data that stays on the device between calls: [`GpuBuffer`]s, uploaded [`GpuTracks`], and
//! characters ([`GpuClip`], [`GpuSkin`]).

mod buffer;
pub(crate) mod cache;
mod character;
mod tracks;

pub use buffer::GpuBuffer;
pub use character::{GpuClip, GpuSkin};
pub use tracks::GpuTracks;
