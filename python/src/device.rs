//! The device path of the dispatcher: a call with a device array among its streams or as
//! `out=`. Host streams of a map operation are uploaded for the call; device arrays are
//! locked (reads, and a write on `out`) in address order for its duration.

use crate::call::{BufPtr, Call};
use crate::dispatch::{Op, OpKind, Read};
use crate::errors::{invalid, IntoPy};
use crate::gpu::PyGpu;
use crate::input::RawSlice;
use crate::kinds::{Item, Kind};
use crate::output::check_out_shape;
use crate::resident::{upload_raw, zeroed_kind, Buf, Device, GpuArray};
use pyo3::prelude::*;

/// Locks for one call: reads on every device input, a write on the device output.
enum Guard<'a> {
    Read(std::sync::RwLockReadGuard<'a, Buf>),
    Write(std::sync::RwLockWriteGuard<'a, Buf>),
}

/// Runs `f` with the buffers of `arrays` locked (reads) and `out` locked (write), in address
/// order so that calls in several threads never wait on each other in a cycle.
fn with_locks<R>(
    arrays: &[&GpuArray],
    out: Option<&GpuArray>,
    f: impl FnOnce(Vec<&Buf>, Option<&mut Buf>) -> R,
) -> R {
    let addr = |a: &GpuArray| a as *const GpuArray as usize;
    let mut order: Vec<(usize, &GpuArray, bool)> = arrays.iter().map(|a| (addr(a), *a, false)).collect();
    if let Some(o) = out {
        order.push((addr(o), o, true));
    }
    order.sort_by_key(|(a, _, write)| (*a, *write));
    order.dedup_by_key(|(a, _, _)| *a);
    let mut guards: Vec<(usize, Guard<'_>)> = order
        .iter()
        .map(|(a, arr, write)| {
            let g = if *write {
                Guard::Write(arr.write())
            } else {
                Guard::Read(arr.read())
            };
            (*a, g)
        })
        .collect();
    let out_addr = out.map(addr);
    let mut out_buf: Option<&mut Buf> = None;
    let mut reads: Vec<(usize, &Buf)> = Vec::new();
    for (a, g) in guards.iter_mut() {
        match g {
            Guard::Read(r) => reads.push((*a, &**r)),
            Guard::Write(w) if Some(*a) == out_addr => out_buf = Some(&mut **w),
            Guard::Write(_) => unreachable!("only the output is written"),
        }
    }
    let ins: Vec<&Buf> = arrays
        .iter()
        .map(|a| {
            reads
                .iter()
                .find(|(r, _)| *r == addr(a))
                .expect("every input is locked")
                .1
        })
        .collect();
    f(ins, out_buf)
}

/// The expected shape of a device `out` for a result of `lead` elements of `kind`.
fn check_dev_out(py: Python<'_>, o: &GpuArray, lead: &[usize], kind: Kind) -> PyResult<()> {
    let mut want = lead.to_vec();
    want.extend_from_slice(kind.item_shape());
    check_out_shape(py, &want, &o.full_shape())
}

impl<O: Item + Device> Op<O> {
    /// The device path: a device stream or a device `out`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run_device<'py>(
        &self,
        gpu: &PyGpu,
        py: Python<'py>,
        mut call: Call,
        reads: &[Option<Read<'py>>],
        lead: Vec<usize>,
        out_dev: Option<Py<GpuArray>>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let Some(buf) = self.buf else {
            return Err(invalid(
                py,
                "out",
                None,
                format!("{} has no device form: pass numpy arrays", self.spec.name),
            ));
        };
        if let Some(o) = &out_dev {
            check_dev_out(py, o.get(), &lead, O::KIND)?;
        }
        let generate = self.spec.kind == OpKind::Generate;
        let g = &*gpu.gpu;
        let n: usize = lead.iter().product();
        let kinds: Vec<Option<(RawSlice, bool)>> = reads
            .iter()
            .map(|r| match r {
                Some(Read::Host(h)) => Some((h.raw(), true)),
                _ => None,
            })
            .collect();
        let devs: Vec<&GpuArray> = reads
            .iter()
            .filter_map(|r| match r {
                Some(Read::Dev(d)) => Some(d.get()),
                _ => None,
            })
            .collect();
        let out_ref: Option<&GpuArray> = out_dev.as_ref().map(|o| o.get());
        let dev_slots: Vec<usize> = reads
            .iter()
            .enumerate()
            .filter_map(|(i, r)| matches!(r, Some(Read::Dev(_))).then_some(i))
            .collect();
        let result = crate::fork::detach(py, || -> vkxform::Result<Option<Buf>> {
            // Host streams of a map operation are uploaded for the call; a generating one
            // reads its host data as it is.
            let mut temps: Vec<Option<Buf>> = Vec::with_capacity(kinds.len());
            for k in &kinds {
                temps.push(match k {
                    // SAFETY: `gpu.gpu` outlives the temporary; `reads` keeps the slice alive.
                    Some((raw, _)) if !generate => {
                        Some(unsafe { upload_raw(g, *raw) }.expect("device kinds only")?)
                    }
                    _ => None,
                });
            }
            let aliased = out_ref.is_some_and(|o| devs.iter().any(|d| std::ptr::eq(*d, o)));
            let run = |ins: Vec<&Buf>, dst_buf: &mut Buf, call: &mut Call| {
                let mut it = ins.into_iter();
                for slot in &dev_slots {
                    call.bufs[*slot] = it.next().map(|b| BufPtr(b as *const Buf));
                }
                for (i, t) in temps.iter().enumerate() {
                    if let Some(t) = t {
                        call.bufs[i] = Some(BufPtr(t as *const Buf));
                    } else if let Some((raw, _)) = kinds[i] {
                        call.slices[i] = Some(raw);
                    }
                }
                let r = buf(
                    g,
                    call,
                    O::buf_mut(dst_buf).expect("the output's kind is checked"),
                );
                call.bufs.iter_mut().for_each(|b| *b = None);
                r
            };
            match out_ref {
                Some(o) if !aliased => with_locks(&devs, Some(o), |ins, d| {
                    run(ins, d.expect("out is locked"), &mut call)
                })?,
                Some(o) => {
                    // In place on a device array: into a temporary, then a device copy.
                    // SAFETY: `gpu.gpu` outlives the temporary.
                    let mut tmp = unsafe { zeroed_kind(g, O::KIND, n) }.expect("device kind")?;
                    with_locks(&devs, None, |ins, _| run(ins, &mut tmp, &mut call))?;
                    let mut w = o.write();
                    O::buf_mut(&mut w)
                        .expect("kind")
                        .copy_from(O::buf_mut(&mut tmp).expect("kind"))?;
                }
                None => {
                    // SAFETY: `gpu.gpu` outlives the buffer, which the new `GpuArray` holds
                    // next to an `Arc` of it.
                    let mut fresh = unsafe { zeroed_kind(g, O::KIND, n) }.expect("device kind")?;
                    with_locks(&devs, None, |ins, _| run(ins, &mut fresh, &mut call))?;
                    return Ok(Some(fresh));
                }
            }
            Ok(None)
        });
        match result.py(py)? {
            Some(b) => Ok(Bound::new(py, GpuArray::new(b, lead, gpu.gpu.clone()))?.into_any()),
            None => Ok(out.expect("device output given").clone()),
        }
    }
}
