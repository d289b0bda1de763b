//! Data that stays on the device between calls: [`GpuBuffer`]s and uploaded [`GpuTracks`].

mod buffer;
mod tracks;

pub use buffer::GpuBuffer;
pub use tracks::GpuTracks;
