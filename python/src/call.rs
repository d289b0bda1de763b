//! The converted arguments of one call, as the table entries' functions read them: `c.s(i)`
//! host stream `i`, `c.b(i)` device stream `i`, `c.mat4(i)` and the like parameter `i`.

use crate::input::RawSlice;
use crate::kinds::{Item, Kind};
use crate::params::Param;
use crate::resident::{Buf, Device, GpuArray};
use crate::trs::TrsArg;
use vkxform::anim::JointIndices;
use vkxform::glam::{DMat4, DQuat, Mat4, Quat};
use vkxform::GpuBuffer;

/// A device buffer locked for the duration of a call.
#[derive(Clone, Copy)]
pub struct BufPtr(pub(crate) *const Buf);

// SAFETY: the pointer is only dereferenced while the dispatcher holds the buffer (locked or
// owned) for the call; `Buf` itself is `Sync`.
unsafe impl Send for BufPtr {}
// SAFETY: as above.
unsafe impl Sync for BufPtr {}

/// The converted arguments of one call, by argument position; read by the entries' functions.
#[derive(Default)]
pub struct Call {
    /// Converted parameters.
    pub params: Vec<Option<Param>>,
    /// Host streams.
    pub slices: Vec<Option<RawSlice>>,
    /// Device streams.
    pub bufs: Vec<Option<BufPtr>>,
    /// Local transforms.
    pub trs: Vec<Option<TrsArg>>,
    /// Leading shapes of the host streams.
    pub leads: Vec<Option<Vec<usize>>>,
}

macro_rules! param_access {
    ($($f:ident -> $t:ty: $v:ident;)*) => {
        $(
            #[doc = concat!("Parameter `i` as ", stringify!($t), ".")]
            pub fn $f(&self, i: usize) -> $t {
                match &self.params[i] {
                    Some(Param::$v(x)) => x,
                    _ => panic!("argument {i} is not a {}", stringify!($v)),
                }
            }
        )*
    };
}

impl Call {
    param_access! {
        mat4 -> &Mat4: Mat4;
        dmat4 -> &DMat4: DMat4;
        axes -> &vkxform::AxisChange: AxisChange;
        skeleton -> &vkxform::Skeleton: Skeleton;
        rotation_tracks -> &vkxform::RotationTracks: RotationTracks;
        transform_tracks -> &vkxform::TransformTracks: TransformTracks;
    }

    /// Parameter `i` as a quaternion.
    pub fn quat(&self, i: usize) -> Quat {
        match &self.params[i] {
            Some(Param::Quat(q)) => *q,
            _ => panic!("argument {i} is not a Quat"),
        }
    }

    /// Parameter `i` as a double-precision quaternion.
    pub fn dquat(&self, i: usize) -> DQuat {
        match &self.params[i] {
            Some(Param::DQuat(q)) => *q,
            _ => panic!("argument {i} is not a DQuat"),
        }
    }

    /// Parameter `i` as sampling options.
    pub fn sample(&self, i: usize) -> vkxform::SampleOptions {
        match &self.params[i] {
            Some(Param::SampleOptions(o)) => *o,
            _ => panic!("argument {i} is not SampleOptions"),
        }
    }

    /// Parameter `i` as skinning options.
    pub fn skin_options(&self, i: usize) -> vkxform::SkinOptions {
        match &self.params[i] {
            Some(Param::SkinOptions(o)) => *o,
            _ => panic!("argument {i} is not SkinOptions"),
        }
    }

    /// Parameter `i` as clip options.
    pub fn clip_options(&self, i: usize) -> vkxform::ClipOptions {
        match &self.params[i] {
            Some(Param::ClipOptions(o)) => *o,
            _ => panic!("argument {i} is not ClipOptions"),
        }
    }

    /// Parameter `i` as uploaded tracks.
    pub fn gpu_tracks(&self, i: usize) -> &vkxform::GpuTracks<'static> {
        match &self.params[i] {
            Some(Param::GpuTracks(t)) => &t.get().tracks,
            _ => panic!("argument {i} is not GpuTracks"),
        }
    }

    /// Parameter `i` as an uploaded skin.
    pub fn gpu_skin(&self, i: usize) -> &vkxform::GpuSkin<'static> {
        match &self.params[i] {
            Some(Param::GpuSkin(t)) => &t.get().skin,
            _ => panic!("argument {i} is not a GpuSkin"),
        }
    }

    /// Parameter `i` as an uploaded clip.
    pub fn gpu_clip(&self, i: usize) -> &vkxform::GpuClip<'static> {
        match &self.params[i] {
            Some(Param::GpuClip(t)) => &t.get().clip,
            _ => panic!("argument {i} is not a GpuClip"),
        }
    }

    /// Parameter `i` as a device array of matrices (locked for reading for the call).
    pub fn gpu_mat4(&self, i: usize) -> &GpuArray {
        match &self.params[i] {
            Some(Param::GpuMat4(a)) => a.get(),
            _ => panic!("argument {i} is not a GpuArray of matrices"),
        }
    }

    /// Host stream `i`.
    pub fn s<T: Item>(&self, i: usize) -> &[T] {
        let s = self.slices[i].unwrap_or_else(|| panic!("argument {i} is not a host stream"));
        assert_eq!(s.kind, T::KIND, "argument {i} is read as another kind");
        // SAFETY: the kind matches `T`; the dispatcher keeps the memory alive and unchanged in
        // size for as long as the `Call` exists.
        unsafe { s.get::<T>() }
    }

    /// Device stream `i`.
    pub fn b<T: Device>(&self, i: usize) -> &GpuBuffer<'static, T> {
        let p = self.bufs[i].unwrap_or_else(|| panic!("argument {i} is not a device stream"));
        // SAFETY: the dispatcher holds the buffer (locked for reading, or a temporary it owns)
        // until the call returns, and clears the pointer then.
        let b = unsafe { &*p.0 };
        T::buf(b).expect("stream kinds are checked before the call")
    }

    /// Joint indices `i`, as given (bytes or shorts).
    pub fn joints(&self, i: usize) -> JointIndices<'_> {
        let s = self.slices[i].unwrap_or_else(|| panic!("argument {i} is not a host stream"));
        // SAFETY: as in `s`; the kind says which element type the memory holds.
        unsafe {
            match s.kind {
                Kind::U8x4 => JointIndices::U8(s.get::<[u8; 4]>()),
                _ => JointIndices::U16(s.get::<[u16; 4]>()),
            }
        }
    }

    /// Local transforms `i`.
    pub fn trs(&self, i: usize) -> &[vkxform::Trs] {
        &self.trs[i].as_ref().expect("a Trs argument").0
    }

    /// The leading shape of host stream `i`.
    pub fn lead(&self, i: usize) -> &[usize] {
        self.leads[i].as_deref().unwrap_or(&[])
    }
}
