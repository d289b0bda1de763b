//! The executor's job model: one [`Call`] runs one kernel over `items` items, with streamed
//! inputs and outputs (host slices or device buffers) and constant data bound whole. Nothing
//! here knows which operation it runs.

use crate::error::Error;
use crate::exec::pipelines::{PUSH_BYTES, PUSH_HEADER_BYTES};
use crate::exec::spec::{KernelSpec, Modes};
use crate::mem::DeviceBuffer;
use ash::vk;

/// Bytes of kernel parameters a call may push (after the header).
pub(crate) const PARAM_BYTES: usize = PUSH_BYTES - PUSH_HEADER_BYTES;

/// Kernel parameters (push constants after the header), by value.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Params {
    bytes: [u8; PARAM_BYTES],
    len: usize,
}

impl Params {
    /// No parameters.
    pub(crate) const NONE: Params = Params {
        bytes: [0; PARAM_BYTES],
        len: 0,
    };

    /// The bytes of `value` (at most [`PARAM_BYTES`]; more is an internal error).
    pub(crate) fn of<T: bytemuck::Pod>(value: &T) -> Params {
        let b = bytemuck::bytes_of(value);
        assert!(
            b.len() <= PARAM_BYTES,
            "kernel parameters of {} bytes exceed the {PARAM_BYTES} push-constant bytes",
            b.len()
        );
        let mut bytes = [0; PARAM_BYTES];
        bytes[..b.len()].copy_from_slice(b);
        Params { bytes, len: b.len() }
    }

    /// The parameter bytes.
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// A device buffer bound in place: the buffer, its device address (0 without device
/// addresses), the byte offset of item 0, and (where it is vkxform's own memory) the buffer to
/// flush and invalidate.
#[derive(Clone, Copy)]
pub(crate) struct Resident<'a> {
    pub(crate) buffer: vk::Buffer,
    pub(crate) address: u64,
    pub(crate) offset: u64,
    pub(crate) memory: Option<&'a DeviceBuffer>,
}

impl<'a> Resident<'a> {
    /// `b` from its start.
    pub(crate) fn of(b: &'a DeviceBuffer) -> Self {
        Resident {
            buffer: b.handle(),
            address: b.address(),
            offset: 0,
            memory: Some(b),
        }
    }

    /// The same buffer `bytes` further on.
    pub(crate) fn advanced(self, bytes: u64) -> Self {
        Resident {
            offset: self.offset + bytes,
            ..self
        }
    }
}

/// Where a streamed input comes from.
#[derive(Clone, Copy)]
pub(crate) enum Src<'a> {
    /// The caller's bytes, `items * stride` long.
    Host(&'a [u8]),
    /// A device buffer.
    Resident(Resident<'a>),
}

/// Where a streamed output goes.
pub(crate) enum Dst<'a> {
    /// The caller's bytes, `items * stride` long.
    Host(&'a mut [u8]),
    /// A device buffer.
    Resident(Resident<'a>),
}

/// A streamed input at a binding.
#[derive(Clone, Copy)]
pub(crate) struct Input<'a> {
    /// The argument it came from, as the public signature spells it.
    pub(crate) name: &'static str,
    pub(crate) binding: u32,
    pub(crate) stride: usize,
    pub(crate) data: Src<'a>,
}

/// A streamed output at a binding.
pub(crate) struct Output<'a> {
    pub(crate) binding: u32,
    pub(crate) stride: usize,
    pub(crate) data: Dst<'a>,
}

/// Data every item may read (e.g. keyframe tracks), bound whole for the whole call; or, with
/// [`Constant::repeating`], per-item data of a pattern that repeats (a mesh's vertices, once
/// per instance), streamed with the chunks.
#[derive(Clone, Copy)]
pub(crate) struct Constant<'a> {
    pub(crate) binding: u32,
    pub(crate) data: ConstantData<'a>,
    /// Budget bytes the bound buffer holds outside the call (a kept copy of tracks), which
    /// the call's working set must leave room for.
    pub(crate) held: u64,
    /// Streamed per chunk rather than bound whole (see [`Repeat`]).
    pub(crate) repeat: Option<Repeat>,
}

/// A constant of `period` elements of `stride` bytes that item `q` of the call reads at
/// element `(first + q) % period`. The executor streams it like an input: the kernel finds
/// the element of chunk item `i` at element `i` of the binding, so no binding spans more
/// than one chunk, whatever the period. Where the call never wraps (`first + items <=
/// period`) a resident one is bound in place; otherwise the chunk's elements are copied
/// (from the host, or on the device) into the slot, wrapping round at the period.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Repeat {
    pub(crate) period: usize,
    pub(crate) stride: usize,
    /// Element of call item 0.
    pub(crate) first: usize,
}

impl Repeat {
    /// The element runs `(element, count)` that hold items `start..start + len`, in order.
    pub(crate) fn runs(&self, start: usize, len: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let mut at = if self.period == 0 {
            0
        } else {
            (self.first + start % self.period) % self.period
        };
        let mut left = if self.period == 0 { 0 } else { len };
        std::iter::from_fn(move || {
            if left == 0 {
                return None;
            }
            let run = left.min(self.period - at);
            let out = (at, run);
            left -= run;
            at = 0;
            Some(out)
        })
    }
}

/// The bytes of a constant binding.
#[derive(Clone, Copy)]
pub(crate) enum ConstantData<'a> {
    /// Uploaded for the call.
    Host(&'a [u8]),
    /// A device buffer bound in place, and the bytes of it to bind.
    Resident(Resident<'a>, u64),
}

impl<'a> Constant<'a> {
    /// Host bytes at `binding`, uploaded for the call.
    pub(crate) fn host(binding: u32, bytes: &'a [u8]) -> Self {
        Constant {
            binding,
            data: ConstantData::Host(bytes),
            held: 0,
            repeat: None,
        }
    }

    /// The first `bytes` of `buffer`, bound in place at `binding`.
    pub(crate) fn resident(binding: u32, buffer: &'a DeviceBuffer, bytes: u64) -> Self {
        Constant {
            binding,
            data: ConstantData::Resident(Resident::of(buffer), bytes),
            held: 0,
            repeat: None,
        }
    }

    /// The first `bytes` of a device buffer that the call holds by other means (see
    /// [`Launch::hold`]) and that holds `held` bytes of the memory budget, bound in place at
    /// `binding`.
    pub(crate) fn held(binding: u32, (buffer, address, bytes): (vk::Buffer, u64, u64), held: u64) -> Self {
        Constant {
            held,
            binding,
            data: ConstantData::Resident(
                Resident {
                    buffer,
                    address,
                    offset: 0,
                    memory: None,
                },
                bytes,
            ),
            repeat: None,
        }
    }

    /// The same data as per-item data of `period` elements of `stride` bytes, streamed with
    /// the chunks (see [`Repeat`]).
    pub(crate) fn repeating(self, period: usize, stride: usize) -> Self {
        Constant {
            repeat: Some(Repeat {
                period,
                stride,
                first: 0,
            }),
            ..self
        }
    }

    /// The same constant for a call whose item 0 is item `by` of this one.
    pub(crate) fn shifted(self, by: usize) -> Self {
        Constant {
            repeat: self.repeat.map(|r| Repeat {
                first: if r.period == 0 {
                    0
                } else {
                    (r.first + by % r.period) % r.period
                },
                ..r
            }),
            ..self
        }
    }

    /// Whether it is bound whole (not streamed with the chunks).
    pub(crate) fn is_whole(&self) -> bool {
        self.repeat.is_none()
    }

    /// Where a call of `items` items binds this streamed constant in place: a resident one
    /// whose items never wrap round its period and whose first element lies at a multiple of
    /// `align` bytes. Its stride then joins the alignment of the chunk starts, as for resident
    /// streams.
    pub(crate) fn in_place(&self, items: usize, align: u64) -> Option<(Resident<'a>, Repeat)> {
        match (self.data, self.repeat) {
            (ConstantData::Resident(r, _), Some(rep))
                if rep.first + items <= rep.period && (rep.first * rep.stride) as u64 % align == 0 =>
            {
                Some((r, rep))
            }
            _ => None,
        }
    }

    /// Bytes the binding spans.
    pub(crate) fn len(&self) -> u64 {
        match self.data {
            ConstantData::Host(b) => b.len() as u64,
            ConstantData::Resident(_, len) => len,
        }
    }
}

/// Rewrites the kernel parameters for the chunk that starts at the given item.
pub(crate) type ChunkHook<'a> = dyn Fn(usize, &mut [u8]) + Sync + 'a;

/// A borrowed [`ChunkHook`].
pub(crate) type PerChunk<'a> = &'a ChunkHook<'a>;

/// What an operation adds to a call beyond its streams: modes, parameters, constant data and
/// a per-chunk parameter hook; for operations without input streams, the item count.
pub(crate) struct Launch<'a> {
    pub(crate) modes: [u32; 4],
    pub(crate) params: Params,
    pub(crate) constants: Vec<Constant<'a>>,
    pub(crate) per_chunk: Option<Box<ChunkHook<'a>>>,
    /// Items of an operation whose output count does not follow an input's length.
    pub(crate) items: Option<usize>,
    /// Items one invocation handles in this call, where the call decides it rather than the
    /// kernel (0: the kernel's own). A kernel that walks a whole group of items (one pose of a
    /// skeleton's joints) sets the group size, so that chunks and imports cut whole groups.
    pub(crate) unit: u32,
    /// Device copies of host data that `constants` bind, kept alive for the call (held, never
    /// read).
    #[allow(dead_code)]
    pub(crate) hold: Option<std::sync::Arc<crate::resident::cache::TrackCopy>>,
}

impl<'a> Launch<'a> {
    /// Default modes, no parameters.
    pub(crate) fn plain() -> Self {
        Launch {
            modes: [0; 4],
            params: Params::NONE,
            constants: Vec::new(),
            per_chunk: None,
            items: None,
            unit: 0,
            hold: None,
        }
    }

    /// With `params` pushed.
    pub(crate) fn params<T: bytemuck::Pod>(mut self, params: &T) -> Self {
        self.params = Params::of(params);
        self
    }

    /// In `modes`.
    pub(crate) fn modes(mut self, modes: impl Modes) -> Self {
        self.modes = modes.values();
        self
    }
}

/// One run of a kernel over `items` items.
pub(crate) struct Call<'a> {
    pub(crate) kernel: &'static KernelSpec,
    pub(crate) modes: [u32; 4],
    pub(crate) params: Params,
    pub(crate) items: usize,
    pub(crate) inputs: Vec<Input<'a>>,
    pub(crate) outputs: Vec<Output<'a>>,
    /// Whole buffers bound for every chunk.
    pub(crate) constants: Vec<Constant<'a>>,
    /// Per-chunk parameter hook (after `params` are copied in).
    pub(crate) per_chunk: Option<PerChunk<'a>>,
    /// Items per invocation decided by the call (0: the kernel's; see [`Launch::unit`]).
    pub(crate) unit: u32,
}

impl Call<'_> {
    /// Items one invocation handles: the call's own unit, or the kernel's for `gpu`'s variant.
    pub(crate) fn unit(&self, gpu: &crate::context::Gpu) -> u32 {
        if self.unit > 0 {
            self.unit
        } else {
            gpu.pipelines().items_per_invocation(self.kernel)
        }
    }

    /// `(binding, stride, resident)` of every streamed binding.
    pub(crate) fn streams(&self) -> impl Iterator<Item = (u32, usize, Option<Resident<'_>>)> + '_ {
        let ins = self.inputs.iter().map(|i| {
            let r = match i.data {
                Src::Resident(r) => Some(r),
                Src::Host(_) => None,
            };
            (i.binding, i.stride, r)
        });
        let outs = self.outputs.iter().map(|o| {
            let r = match &o.data {
                Dst::Resident(r) => Some(*r),
                Dst::Host(_) => None,
            };
            (o.binding, o.stride, r)
        });
        ins.chain(outs)
    }

    /// Whether any stream is bound in place.
    pub(crate) fn has_resident(&self) -> bool {
        self.streams().any(|s| s.2.is_some())
    }

    /// Highest binding number the call uses.
    pub(crate) fn max_binding(&self) -> u32 {
        self.streams()
            .map(|s| s.0)
            .chain(self.constants.iter().map(|c| c.binding))
            .max()
            .unwrap_or(0)
    }
}

/// How a run failed: an error, or an item the kernel rejected (check slot, item index within
/// the run), which the top of the executor turns into [`Error::InvalidInput`] naming the
/// argument.
#[derive(Debug)]
pub(crate) enum Fault {
    Error(Error),
    Bad { check: usize, index: usize },
}

impl From<Error> for Fault {
    fn from(e: Error) -> Self {
        Fault::Error(e)
    }
}

impl Fault {
    /// The same fault with item indices `by` further on.
    pub(crate) fn shifted(self, by: usize) -> Self {
        match self {
            Fault::Bad { check, index } => Fault::Bad {
                check,
                index: index + by,
            },
            e => e,
        }
    }
}

/// Result of the executor's internal steps.
pub(crate) type RunResult<T = ()> = std::result::Result<T, Fault>;
