//! The executor: runs one kernel over streamed data, whatever the operation. It plans chunks
//! ([`plan`]), imports caller memory where it can ([`zero_copy`]), records and submits chunks
//! through the slot pool ([`stream`], [`record`], [`slots`]) and turns a rejected item into an
//! error naming the argument. Operations describe themselves in [`spec`] terms and build a
//! [`call::Call`]; the executor never knows which operation it runs. [`sequence`] runs several
//! kernels in one submission over device-resident buffers, for fused operations.

pub(crate) mod call;
pub(crate) mod constants;
pub(crate) mod one_off;
pub(crate) mod pipelines;
pub(crate) mod plan;
pub(crate) mod record;
pub(crate) mod round_trip;
pub(crate) mod sequence;
pub(crate) mod slots;
pub(crate) mod spec;
pub(crate) mod stream;
pub(crate) mod zero_copy;

use crate::context::Gpu;
use crate::error::{Error, Result};
use call::{Call, Dst, Fault, Output, Src};

impl Gpu {
    /// Runs `call` to completion. With `atomic`, the caller's host outputs are written only if
    /// no item is rejected: for a kernel with per-item checks, a call of several chunks streams
    /// into temporary buffers that are copied out at the end (a rejected item may sit in the
    /// last chunk). A kernel without checks can only fail on a timeout, a lost device or
    /// exhausted memory, so it writes the outputs directly (importing them where it can);
    /// outputs of chunks that finished before such an error stay written.
    pub(crate) fn execute(&self, mut call: Call<'_>, atomic: bool) -> Result<()> {
        if call.items == 0 {
            return Ok(());
        }
        let atomic = atomic && !call.kernel.checks.is_empty();
        self.reclaim();
        let has_host_outputs = call.outputs.iter().any(|o| matches!(o.data, Dst::Host(_)));
        let result = if atomic && has_host_outputs && self.plan(&call)?.chunks > 1 {
            self.run_into_temporaries(&mut call)
        } else {
            self.run_imported(&mut call, !atomic)
        };
        result.map_err(|f| self.describe(&call, f))
    }

    /// [`Gpu::execute`]'s atomic path: host outputs go to temporaries first.
    fn run_into_temporaries(&self, call: &mut Call<'_>) -> call::RunResult {
        let mut temps = Vec::with_capacity(call.outputs.len());
        for o in &call.outputs {
            let len = match &o.data {
                Dst::Host(b) => b.len(),
                Dst::Resident(_) => 0,
            };
            temps.push(crate::mem::output_vec::<u8>(len)?);
        }
        let outputs = std::mem::take(&mut call.outputs);
        let mut staged = Call {
            kernel: call.kernel,
            modes: call.modes,
            params: call.params,
            items: call.items,
            inputs: call.inputs.clone(),
            outputs: Vec::with_capacity(outputs.len()),
            constants: call.constants.clone(),
            per_chunk: call.per_chunk,
            unit: call.unit,
        };
        for (o, t) in outputs.iter().zip(temps.iter_mut()) {
            staged.outputs.push(Output {
                binding: o.binding,
                stride: o.stride,
                data: match &o.data {
                    Dst::Host(_) => Dst::Host(t.as_mut_slice()),
                    Dst::Resident(r) => Dst::Resident(*r),
                },
            });
        }
        let result = self.run_imported(&mut staged, true);
        drop(staged);
        call.outputs = outputs;
        result?;
        for (o, t) in call.outputs.iter_mut().zip(temps) {
            if let Dst::Host(b) = &mut o.data {
                b.copy_from_slice(&t);
            }
        }
        Ok(())
    }

    /// The error of a failed call; a rejected item names the argument bound where the check
    /// looks, the item's index and, where the check shows it, its value.
    fn describe(&self, call: &Call<'_>, fault: Fault) -> Error {
        let (check, index) = match fault {
            Fault::Error(e) => return e,
            Fault::Bad { check, index } => (check, index),
        };
        let kernel = call.kernel;
        let spec = kernel.checks.get(check);
        let binding = kernel.check_binding(check);
        let input = call.inputs.iter().find(|i| Some(i.binding) == binding);
        let name = input.map_or_else(
            || spec.map_or("input", |c| c.binding).to_string(),
            |i| i.name.to_string(),
        );
        let reason = spec.map_or("rejected by the device", |c| c.reason);
        let shown = spec
            .and_then(|c| c.show)
            .zip(input)
            .and_then(|(show, i)| self.item_bytes(i, index).map(|b| show(&b)));
        match shown {
            Some(v) => Error::invalid(name, Some(index), format!("{reason}: {v}")),
            None => Error::invalid(name, Some(index), reason),
        }
    }

    /// The bytes of item `index` of `input`, where the host can read them.
    fn item_bytes(&self, input: &call::Input<'_>, index: usize) -> Option<Vec<u8>> {
        let range = index.checked_mul(input.stride)?..(index + 1).checked_mul(input.stride)?;
        match input.data {
            Src::Host(b) => b.get(range).map(<[u8]>::to_vec),
            Src::Resident(r) => {
                let b = r.memory?;
                let p = b.mapped()?;
                let at = r.offset as usize + range.start;
                if at + input.stride > b.size() as usize {
                    return None;
                }
                self.invalidate(b).ok()?;
                // SAFETY: the range lies inside the mapped buffer, which the call borrows and
                // no device work writes any more (the call has finished).
                Some(unsafe { std::slice::from_raw_parts(p.as_ptr().add(at), input.stride) }.to_vec())
            }
        }
    }
}
