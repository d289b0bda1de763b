//! Running a call through the slots: for each chunk in turn, copy the inputs (and the
//! elements of constants streamed with the chunks) in, record and
//! submit; while the device works on one chunk, finish the previous one: wait (with the
//! timeout), read the status buffer for rejected items, copy the outputs out.
//!
//! Outputs of a chunk are written only after it succeeded; a failed call discards the rest.

use crate::context::Gpu;
use crate::error::{Error, Result, VkContext};
use crate::exec::call::{Call, ConstantData, Dst, Fault, RunResult, Src};
use crate::exec::constants::{copy_repeating, Uploaded};
use crate::exec::plan::{ChunkLayout, Plan};
use crate::exec::record::record_chunk;
use crate::exec::slots::Slot;
use crate::exec::spec::MAX_CHECKS;
use crate::mem::copy_bytes;
use crate::mem::retire::{Retired, Retiree};

/// A slot in use by one call, and the chunk it is working on.
struct InFlight {
    slot: Slot,
    /// `(first item, item count)` of the submitted chunk.
    pending: Option<(usize, usize)>,
}

/// What one call holds while it streams: slots, uploaded constants and the budget bytes
/// reserved for them. Dropping it gives everything back: after waiting for a chunk still on
/// the device, or, when a wait has timed out, through the retirement list, so nothing is
/// reused or freed while the device may still use it, even when a panic unwinds.
struct Working<'g> {
    gpu: &'g Gpu,
    slots: Vec<InFlight>,
    constants: Option<Uploaded>,
    /// Budget bytes reserved for the constants.
    reserved: u64,
    /// A wait of this call ran past the timeout: do not wait again.
    timed_out: bool,
}

impl Drop for Working<'_> {
    fn drop(&mut self) {
        let gpu = self.gpu;
        let mut stuck = Vec::new();
        for s in self.slots.drain(..) {
            let done = s.pending.is_none()
                || (!self.timed_out && gpu.wait_fence(s.slot.fence, "finishing after an error").is_ok());
            if done {
                gpu.pool().release(s.slot);
            } else {
                stuck.push(s.slot);
            }
        }
        let constants = self.constants.take();
        if stuck.is_empty() {
            if let Some(c) = constants {
                c.free(gpu);
            }
            gpu.pool().unreserve_bytes(self.reserved);
            return;
        }
        // The device may still use the slots and the constants: they wait together until the
        // slots' fences signal.
        let mut r = Retired {
            fences: stuck.iter().map(|s| s.fence).collect(),
            items: stuck.into_iter().map(|s| Retiree::Slot(Box::new(s))).collect(),
        };
        r.items.extend(
            constants
                .into_iter()
                .flat_map(Uploaded::into_buffers)
                .map(Retiree::Buffer),
        );
        r.items.push(Retiree::Budget(self.reserved));
        gpu.retire(r);
    }
}

impl Gpu {
    /// Runs `call` with every host stream going through the slots (no imports).
    pub(crate) fn run_streams(&self, call: &mut Call<'_>) -> RunResult {
        let n = call.items;
        if n == 0 {
            return Ok(());
        }
        // Creates the pipeline of a mode not used before, before anything else is touched.
        self.pipelines().get(self.device(), call.kernel, call.modes)?;
        debug_assert!(call.inputs.iter().all(|i| matches!(i.data, Src::Resident(_))
            || matches!(i.data, Src::Host(b) if b.len() == n * i.stride)));
        let Plan {
            chunk,
            chunks,
            layout,
            capacity,
            constant_bytes,
        } = self.plan(call)?;

        // The first slot and the constants are reserved together (no hold-and-wait).
        let first = self.pool().acquire(self, capacity, true, constant_bytes)?;
        let mut w = Working {
            gpu: self,
            slots: first
                .map(|slot| InFlight { slot, pending: None })
                .into_iter()
                .collect(),
            constants: None,
            reserved: constant_bytes,
            timed_out: false,
        };
        w.constants = Uploaded::new(self, &call.constants)?;
        if chunks > 1 {
            if let Some(slot) = self.pool().acquire(self, capacity, false, 0)? {
                w.slots.push(InFlight { slot, pending: None });
            }
        }
        // Resident buffers are borrowed for the whole call: one flush covers every chunk.
        for (_, _, resident) in call.streams() {
            if let Some(b) = resident.and_then(|r| r.memory) {
                self.flush(b)?;
            }
        }
        let result = self.stream(call, &layout, chunk, chunks, &mut w);
        if let Err(Fault::Error(Error::Timeout { .. })) = &result {
            w.timed_out = true;
        }
        result
    }

    fn stream(
        &self,
        call: &mut Call<'_>,
        layout: &ChunkLayout,
        chunk: usize,
        chunks: usize,
        w: &mut Working<'_>,
    ) -> RunResult {
        let n = call.items;
        let nslots = w.slots.len();
        for c in 0..chunks {
            let s = c % nslots;
            if w.slots[s].pending.is_some() {
                self.finish(call, layout, &mut w.slots[s])?;
            }
            let start = c * chunk;
            let len = chunk.min(n - start);
            self.submit(call, layout, &w.slots[s].slot, start, len, w.constants.as_mut())?;
            w.slots[s].pending = Some((start, len));
            #[cfg(test)]
            tests::maybe_panic();
        }
        // Finish in submission order so the lowest bad index is the one reported.
        for k in 0..nslots {
            let s = (chunks + k) % nslots;
            if w.slots[s].pending.is_some() {
                self.finish(call, layout, &mut w.slots[s])?;
            }
        }
        Ok(())
    }

    /// Copies the inputs of items `start..start + len` in, records and submits the chunk.
    fn submit(
        &self,
        call: &Call<'_>,
        layout: &ChunkLayout,
        slot: &Slot,
        start: usize,
        len: usize,
        constants: Option<&mut Uploaded>,
    ) -> Result<()> {
        let during = "submitting a chunk";
        let host = slot.staging.as_ref().unwrap_or(&slot.device);
        let Some(host_ptr) = host.mapped() else {
            return Err(Error::Unsupported {
                what: "mapped streaming memory".into(),
            });
        };
        for input in &call.inputs {
            let Src::Host(bytes) = input.data else { continue };
            let src = &bytes[start * input.stride..(start + len) * input.stride];
            // SAFETY: the slot's mapping spans `capacity` bytes and the layout keeps every
            // binding inside it; this call holds the slot exclusively and its previous work has
            // finished.
            unsafe {
                copy_bytes(
                    src.as_ptr(),
                    host_ptr.as_ptr().add(layout.offset(input.binding)),
                    src.len(),
                )
            };
        }
        for c in &call.constants {
            let (ConstantData::Host(bytes), Some(rep)) = (c.data, c.repeat) else {
                continue;
            };
            // SAFETY: as for the inputs: the layout holds `len * stride` bytes of this binding
            // inside the slot's mapping, which this call holds exclusively.
            unsafe {
                copy_repeating(
                    bytes,
                    &rep,
                    start,
                    len,
                    host_ptr.as_ptr().add(layout.offset(c.binding)),
                )
            };
        }
        self.flush(host)?;
        let status = slot.status.mapped().ok_or_else(|| Error::Unsupported {
            what: "host-visible memory for the status buffer".into(),
        })?;
        // SAFETY: the status buffer holds at least MAX_CHECKS u32 and is this slot's alone.
        unsafe { std::slice::from_raw_parts_mut(status.as_ptr().cast::<u32>(), MAX_CHECKS).fill(u32::MAX) };
        self.flush(&slot.status)?;
        record_chunk(self, call, layout, slot, start, len, constants)?;
        // SAFETY: the fence is the slot's, not in use (its last wait succeeded or it is new).
        unsafe { self.device().reset_fences(&[slot.fence]) }.ctx("vkResetFences", during)?;
        self.submit_commands(slot.cmd, slot.fence, during)
    }

    /// Waits for the slot's chunk, checks its status and copies its outputs out.
    fn finish(&self, call: &mut Call<'_>, layout: &ChunkLayout, s: &mut InFlight) -> RunResult {
        let Some((start, len)) = s.pending else {
            return Ok(());
        };
        self.wait_fence(s.slot.fence, "waiting for a chunk")?;
        s.pending = None;
        if !call.kernel.checks.is_empty() {
            self.invalidate(&s.slot.status)?;
            if let Some(p) = s.slot.status.mapped() {
                // SAFETY: the chunk has finished and the status buffer is this slot's alone.
                let firsts = unsafe { std::slice::from_raw_parts(p.as_ptr().cast::<u32>(), MAX_CHECKS) };
                let bad = firsts[..call.kernel.checks.len()]
                    .iter()
                    .enumerate()
                    .filter(|(_, i)| **i != u32::MAX)
                    .min_by_key(|(k, i)| (**i, *k));
                if let Some((check, i)) = bad {
                    return Err(Fault::Bad {
                        check,
                        index: start + *i as usize,
                    });
                }
            }
        }
        let host = s.slot.staging.as_ref().unwrap_or(&s.slot.device);
        self.invalidate(host)?;
        let Some(host_ptr) = host.mapped() else {
            return Err(Error::Unsupported {
                what: "mapped streaming memory".into(),
            }
            .into());
        };
        for out in call.outputs.iter_mut() {
            let dst = match &mut out.data {
                Dst::Resident(r) => {
                    if let Some(b) = r.memory {
                        self.invalidate(b)?;
                    }
                    continue;
                }
                Dst::Host(bytes) => &mut bytes[start * out.stride..(start + len) * out.stride],
            };
            // SAFETY: as in `submit`; the fence wait above made the device writes available and
            // the barrier recorded after the dispatch made them visible to the host.
            unsafe {
                copy_bytes(
                    host_ptr.as_ptr().add(layout.offset(out.binding)),
                    dst.as_mut_ptr(),
                    dst.len(),
                )
            };
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::context::{Gpu, GpuOptions};
    use std::cell::Cell;

    thread_local! {
        /// Panic right after the next chunk is submitted (fault injection for the guards).
        static PANIC_AFTER_SUBMIT: Cell<bool> = const { Cell::new(false) };
    }

    pub(crate) fn maybe_panic() {
        if PANIC_AFTER_SUBMIT.with(|p| p.replace(false)) {
            panic!("injected after a submission");
        }
    }

    /// A panic while chunks are on the device unwinds through the guards: the slots come back
    /// after their fences, the imports wait for the device before they are freed, and the
    /// context stays usable.
    #[test]
    fn a_panic_mid_call_leaves_nothing_the_device_still_uses() {
        let gpu = Gpu::with_options(GpuOptions {
            validation: true,
            zero_copy_min_bytes: 0,
            ..GpuOptions::default()
        })
        .expect("a Vulkan device for the tests");
        let n = 3_000_001;
        let p: Vec<glam::Vec3> = (0..n).map(|i| glam::Vec3::splat(i as f32)).collect();
        let m = glam::Mat4::from_translation(glam::Vec3::ONE);
        let want = gpu.transform_points(&m, &p).unwrap();
        let waits = super::super::zero_copy::tests::import_waits();
        PANIC_AFTER_SUBMIT.with(|f| f.set(true));
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| gpu.transform_points(&m, &p)));
        assert!(caught.is_err(), "the injected panic did not happen");
        if gpu.uses_zero_copy() {
            assert_eq!(
                super::super::zero_copy::tests::import_waits(),
                waits + 1,
                "the imports were freed without waiting for the device"
            );
        }
        assert!(!gpu.has_retired(), "a slot was left with work on the device");
        assert_eq!(gpu.transform_points(&m, &p).unwrap(), want);
        assert!(
            gpu.validation_errors().is_empty(),
            "{:?}",
            gpu.validation_errors()
        );
    }
}
