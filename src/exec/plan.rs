//! Cutting a call into chunks: each binding of a chunk stays within `maxStorageBufferRange`,
//! two slots plus the call's constant data fit the memory budget, and chunks are whole kernel
//! units (and, for buffers bound in place, whole offset-alignment units).

use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::exec::call::{Call, ConstantData};
use crate::exec::slots::{Slot, STATUS_BYTES};
use crate::exec::spec::UNIFORM_BASE;
use crate::mem::align_up;
use ash::vk;

/// Byte layout of one chunk inside a slot.
#[derive(Debug, Clone)]
pub(crate) struct ChunkLayout {
    /// Offset of each binding, by binding number minus one.
    pub(crate) offsets: Vec<u64>,
    /// Bytes per item of each binding held in the slot (0: not in the slot).
    pub(crate) strides: Vec<u64>,
}

impl ChunkLayout {
    fn new(strides: &[u64], items: u64, align: u64) -> (Self, u64) {
        let mut offsets = Vec::with_capacity(strides.len());
        let mut end = 0;
        for s in strides {
            let off = align_up(end, align);
            offsets.push(off);
            end = off + s * items;
        }
        (
            ChunkLayout {
                offsets,
                strides: strides.to_vec(),
            },
            align_up(end.max(1), align),
        )
    }

    /// Copies of the first `len` items of each binding in `bindings`, between the same offsets
    /// of the slot's staging and device buffers.
    pub(crate) fn copy_regions(
        &self,
        bindings: impl Iterator<Item = u32>,
        len: usize,
    ) -> Vec<vk::BufferCopy> {
        bindings
            .map(|b| {
                let k = b as usize - 1;
                vk::BufferCopy::default()
                    .src_offset(self.offsets[k])
                    .dst_offset(self.offsets[k])
                    .size(self.strides[k] * len as u64)
            })
            .collect()
    }

    /// Byte offset of binding `b` in the slot.
    pub(crate) fn offset(&self, b: u32) -> usize {
        self.offsets[b as usize - 1] as usize
    }
}

/// How a call is cut into chunks.
pub(crate) struct Plan {
    pub(crate) chunk: usize,
    pub(crate) chunks: usize,
    pub(crate) layout: ChunkLayout,
    /// Bytes of a slot that holds one chunk.
    pub(crate) capacity: u64,
    /// Device bytes of the call's uploaded constants.
    pub(crate) constant_bytes: u64,
}

/// Greatest common divisor (1 for `a = b = 0`).
pub(crate) fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a.max(1)
    } else {
        gcd(b, a % b)
    }
}

/// Least common multiple.
pub(crate) fn lcm(a: u64, b: u64) -> u64 {
    a / gcd(a, b) * b
}

impl Gpu {
    /// Chunk size in items for a call with these strides: the largest multiple of `unit` such
    /// that every binding fits `maxStorageBufferRange` and `slots` slots fit the budget.
    fn chunk_items(
        &self,
        strides: &[u64],
        host_strides: &[u64],
        unit: u64,
        slots: u64,
        constant_bytes: u64,
    ) -> u64 {
        let limits = self.limits();
        let by_binding = strides
            .iter()
            .filter(|s| **s > 0)
            .map(|s| limits.max_binding_bytes / s)
            .min()
            .unwrap_or(0);
        let host_bytes: u64 = host_strides.iter().sum();
        if host_bytes == 0 {
            return by_binding.min(1 << 28) / unit * unit;
        }
        let per_slot = self.options().memory_budget.saturating_sub(constant_bytes) / slots;
        let status_and_slack = STATUS_BYTES + limits.offset_align * (strides.len() as u64 + 1);
        let capacity = if self.memory().direct() {
            per_slot
        } else {
            per_slot / 2
        };
        // One slot is one allocation: keep it within maxMemoryAllocationSize.
        let capacity = capacity.min(limits.max_allocation);
        let by_budget = capacity.saturating_sub(status_and_slack) / host_bytes;
        let items = by_binding.min(by_budget).min(1 << 28);
        items / unit * unit
    }

    /// Device bytes the host constants of a call take (twice that when staged).
    pub(crate) fn constant_bytes(&self, call: &Call<'_>) -> u64 {
        let bytes: u64 = call
            .constants
            .iter()
            .filter(|c| c.is_whole())
            .filter_map(|c| match c.data {
                ConstantData::Host(b) => Some(align_up(b.len().max(4) as u64, self.limits().offset_align)),
                ConstantData::Resident(..) => None,
            })
            .sum();
        if self.memory().direct() {
            bytes
        } else {
            2 * bytes
        }
    }

    /// Byte alignment of a streamed resident constant bound in place: the storage offset
    /// alignment, and whole vec4s (the wide kernels read them as vec4).
    pub(crate) fn repeat_align(&self) -> u64 {
        self.limits().storage_align.max(16)
    }

    /// Chunking of `call`: chunk size, chunk count and the layout of one chunk in a slot.
    pub(crate) fn plan(&self, call: &Call<'_>) -> Result<Plan> {
        let limits = *self.limits();
        let n = call.items;
        let nbind = call.max_binding() as usize;
        // The tables are the kernels' own; a call outside its kernel's table is a defect.
        debug_assert!(
            call.streams()
                .map(|s| s.0)
                .chain(call.constants.iter().map(|c| c.binding))
                .all(|b| call.kernel.binding_spec(b).is_some()),
            "`{}`: a binding is outside the kernel's table",
            call.kernel.name
        );
        for c in call.constants.iter().filter(|c| c.is_whole()) {
            if c.binding >= UNIFORM_BASE && c.len() > limits.max_uniform_bytes {
                return Err(Error::Unsupported {
                    what: format!(
                        "`{}`: {} bytes of uniform data exceed the device's maxUniformBufferRange of {} bytes",
                        call.kernel.name,
                        c.len(),
                        limits.max_uniform_bytes
                    ),
                });
            }
            if c.len() > limits.max_binding_bytes {
                return Err(Error::Unsupported {
                    what: format!(
                        "`{}`: {} bytes of constant data exceed the device's maxStorageBufferRange of {} bytes",
                        call.kernel.name,
                        c.len(),
                        limits.max_binding_bytes
                    ),
                });
            }
        }
        let mut strides = vec![0u64; nbind];
        for (b, stride, _) in call.streams() {
            let s = &mut strides[b as usize - 1];
            debug_assert!(
                *s == 0 && stride > 0,
                "`{}`: binding {b} used twice",
                call.kernel.name
            );
            *s = stride as u64;
        }
        // Constants streamed with the chunks take slot room like inputs, except resident ones
        // bound in place.
        for c in &call.constants {
            if let Some(rep) = c.repeat {
                debug_assert!(
                    c.binding < UNIFORM_BASE && rep.stride > 0,
                    "`{}`: streamed constant at binding {}",
                    call.kernel.name,
                    c.binding
                );
                strides[c.binding as usize - 1] = rep.stride as u64;
            }
        }
        // Resident buffers are bound at `chunk start * stride`, which must be a multiple of
        // minStorageBufferOffsetAlignment: make chunks a multiple of the items that takes.
        let mut unit = u64::from(call.unit(self));
        let mut host_strides = strides.clone();
        for (b, stride, resident) in call.streams() {
            if resident.is_some() {
                let a = limits.storage_align;
                unit = lcm(unit, a / gcd(a, stride as u64));
                host_strides[b as usize - 1] = 0;
            }
        }
        let repeat_align = self.repeat_align();
        for c in &call.constants {
            if let Some((_, rep)) = c.in_place(n, repeat_align) {
                let stride = rep.stride as u64;
                unit = lcm(unit, repeat_align / gcd(repeat_align, stride));
                host_strides[c.binding as usize - 1] = 0;
            }
        }
        let constant_bytes = self.constant_bytes(call);
        // Kept copies bound in place hold their budget already; the slots fit beside them.
        let held: u64 = call.constants.iter().map(|c| c.held).sum();
        let mut chunk = self.chunk_items(&strides, &host_strides, unit, 2, constant_bytes + held);
        if chunk == 0 {
            chunk = self.chunk_items(&strides, &host_strides, unit, 1, constant_bytes + held);
        }
        let too_small = || {
            let budget = self.options().memory_budget;
            let per_item: u64 = strides.iter().sum();
            let reason = if constant_bytes > 0 {
                format!(
                    "{budget} bytes cannot hold the call's {constant_bytes} bytes of constant data \
                     (keyframe tracks and sample times) besides one chunk of {unit} items \
                     ({per_item} bytes per item): upload the tracks once with upload_tracks, or \
                     raise the budget"
                )
            } else {
                format!("{budget} bytes cannot hold one chunk of {unit} items ({per_item} bytes per item)")
            };
            Error::invalid("memory_budget", None, reason)
        };
        if chunk == 0 {
            return Err(too_small());
        }
        let chunk = chunk.min(align_up(n.max(1) as u64, unit)) as usize;
        let (layout, capacity) = ChunkLayout::new(&host_strides, chunk as u64, limits.offset_align);
        if Slot::cost_of(capacity, self.memory().direct()) + constant_bytes + held
            > self.options().memory_budget
        {
            return Err(too_small());
        }
        Ok(Plan {
            chunk,
            chunks: n.div_ceil(chunk),
            layout,
            capacity,
            constant_bytes,
        })
    }
}
