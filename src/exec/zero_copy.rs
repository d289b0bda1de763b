//! Zero-copy: where `VK_EXT_external_memory_host` is available, large host slices of a call are
//! imported and read or written in place instead of being copied. The items that fill whole
//! kernel units run on the imported memory; the remaining tail (fewer than one unit) runs
//! through the copy path, so no kernel touches caller memory past the slice.

use crate::context::Gpu;
use crate::exec::call::{Call, Dst, Input, Output, Resident, RunResult, Src};
use crate::mem::import::ImportedBuffer;

/// The imports of one call. Dropping it frees them, and first waits for the device unless the
/// call's waits all finished in time: however the call ends (an error, a timeout, a panic
/// unwinding), the device is done with the caller's memory before the borrow ends.
struct Imports<'g> {
    gpu: &'g Gpu,
    /// Per stream (inputs, then outputs): the import and the slice's offset inside it.
    buffers: Vec<Option<(ImportedBuffer, u64)>>,
    /// Set once the call's work is known to be finished.
    settled: bool,
}

impl Drop for Imports<'_> {
    fn drop(&mut self) {
        if !self.settled {
            #[cfg(test)]
            tests::WAITS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            self.gpu.wait_queue_idle();
        }
        for (b, _) in self.buffers.drain(..).flatten() {
            b.free(self.gpu.device());
        }
    }
}

impl Imports<'_> {
    /// The import of stream `k` as a resident binding.
    fn resident(&self, k: usize) -> Option<Resident<'static>> {
        self.buffers[k].as_ref().map(|(b, off)| Resident {
            buffer: b.handle(),
            address: b.address(),
            offset: *off,
            memory: None,
        })
    }
}

impl Gpu {
    /// Runs `call`, importing large host slices where the device allows; `import_outputs:
    /// false` keeps outputs on the copy path (where they are the caller's and must stay
    /// untouched if the call fails).
    pub(crate) fn run_imported(&self, call: &mut Call<'_>, import_outputs: bool) -> RunResult {
        let Some(import) = self.host_import() else {
            return self.run_streams(call);
        };
        let unit = call.unit(self) as usize;
        let items = call.items;
        let main = items / unit * unit;
        let min = self.options().zero_copy_min_bytes.max(1);
        let wanted_in = |i: &Input<'_>| matches!(i.data, Src::Host(b) if b.len() >= min);
        let wanted_out = |o: &Output<'_>| import_outputs && matches!(&o.data, Dst::Host(b) if b.len() >= min);
        // A per-chunk hook needs chunk starts counted from item 0, which a separate tail call
        // does not have; outputs imported before a tail that may still fail would be written
        // early.
        if main == 0
            || (call.per_chunk.is_some() && main < items)
            || !(call.inputs.iter().any(wanted_in) || call.outputs.iter().any(wanted_out))
            || (!import_outputs && main < items)
        {
            return self.run_streams(call);
        }
        let align = self.limits().storage_align.max(16);
        let mut imports = Imports {
            gpu: self,
            buffers: Vec::new(),
            settled: true,
        };
        let props = self.memory().properties();
        let try_import = |ptr: *const u8, len: usize| -> crate::Result<Option<(ImportedBuffer, u64)>> {
            // SAFETY: the slice is borrowed for the whole call, and `imports` waits until the
            // device no longer uses the import before it frees it.
            match unsafe { import.import(self.device(), props, ptr, len) }? {
                Some((b, off)) if off % align == 0 => Ok(Some((b, off))),
                Some((b, _)) => {
                    b.free(self.device());
                    Ok(None)
                }
                None => Ok(None),
            }
        };
        for i in &call.inputs {
            let Src::Host(bytes) = i.data else {
                imports.buffers.push(None);
                continue;
            };
            let got = if wanted_in(i) {
                try_import(bytes.as_ptr(), main * i.stride)?
            } else {
                None
            };
            imports.buffers.push(got);
        }
        for o in &call.outputs {
            let got = match &o.data {
                Dst::Host(bytes) if wanted_out(o) => try_import(bytes.as_ptr(), main * o.stride)?,
                _ => None,
            };
            imports.buffers.push(got);
        }
        if imports.buffers.iter().all(Option::is_none) {
            drop(imports);
            return self.run_streams(call);
        }
        self.memory()
            .count_imported(imports.buffers.iter().flatten().map(|(b, _)| b.size()).sum());

        let nin = call.inputs.len();
        let mut main_inputs = Vec::with_capacity(nin);
        let mut tail_inputs = Vec::with_capacity(nin);
        for (k, i) in call.inputs.iter().enumerate() {
            let (head, tail) = match i.data {
                Src::Host(b) => {
                    let (h, t) = b.split_at(main * i.stride);
                    (Src::Host(h), Src::Host(t))
                }
                Src::Resident(r) => (
                    Src::Resident(r),
                    Src::Resident(r.advanced((main * i.stride) as u64)),
                ),
            };
            let head = imports.resident(k).map_or(head, Src::Resident);
            main_inputs.push(Input { data: head, ..*i });
            tail_inputs.push(Input { data: tail, ..*i });
        }
        let mut main_outputs = Vec::with_capacity(call.outputs.len());
        let mut tail_outputs = Vec::with_capacity(call.outputs.len());
        for (k, o) in call.outputs.iter_mut().enumerate() {
            let (binding, stride) = (o.binding, o.stride);
            let (head, tail) = match &mut o.data {
                Dst::Host(b) => {
                    let (h, t) = b.split_at_mut(main * stride);
                    (Dst::Host(h), Dst::Host(t))
                }
                Dst::Resident(r) => (
                    Dst::Resident(*r),
                    Dst::Resident(r.advanced((main * stride) as u64)),
                ),
            };
            let head = imports.resident(nin + k).map_or(head, Dst::Resident);
            main_outputs.push(Output {
                binding,
                stride,
                data: head,
            });
            tail_outputs.push(Output {
                binding,
                stride,
                data: tail,
            });
        }
        let timeouts_before = self.timeouts();
        imports.settled = false;
        let mut head = Call {
            kernel: call.kernel,
            modes: call.modes,
            params: call.params,
            items: main,
            inputs: main_inputs,
            outputs: main_outputs,
            constants: call.constants.clone(),
            per_chunk: call.per_chunk,
            unit: call.unit,
        };
        let mut result = self.run_streams(&mut head);
        drop(head);
        // A wait that timed out (here or in another thread) may leave work on the device that
        // still reads or writes the caller's memory: `imports` then waits for it.
        imports.settled = self.timeouts() == timeouts_before;
        drop(imports);
        if result.is_ok() && main < items {
            let mut tail = Call {
                kernel: call.kernel,
                modes: call.modes,
                params: call.params,
                items: items - main,
                inputs: tail_inputs,
                outputs: tail_outputs,
                // Its item 0 is item `main` of the call.
                constants: call.constants.iter().map(|c| c.shifted(main)).collect(),
                per_chunk: None,
                unit: call.unit,
            };
            result = self.run_streams(&mut tail).map_err(|f| f.shifted(main));
        }
        result
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// How often an import guard waited for the device before freeing.
    pub(crate) static WAITS: AtomicUsize = AtomicUsize::new(0);

    pub(crate) fn import_waits() -> usize {
        WAITS.load(Ordering::SeqCst)
    }
}
