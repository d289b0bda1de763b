//! Data that stays on the device between calls: [`GpuBuffer`]s, uploaded [`GpuTracks`],
//! characters ([`GpuClip`], [`GpuSkin`]) and recorded [`Sequence`]s over them.

mod buffer;
pub(crate) mod cache;
mod character;
pub(crate) mod sequence;
mod tracks;

pub use buffer::GpuBuffer;
pub use character::{GpuClip, GpuSkin};
pub use sequence::{Sequence, SequenceBuilder, SequenceTimes, SequenceValue};
pub use tracks::GpuTracks;
