//! The paths of a scenario that maps each item of one array to one item of another with the
//! same operation (affine, rotate, spherical and their 16-byte layouts): the device's plain,
//! `_into` and `_buf` forms, and glam into a buffer, into a new `Vec` and on all cores.

use super::inputs::host_vec;
use super::measure::{Measured, Row};
use crate::CliResult;
use rayon::prelude::*;
use vkxform::{Gpu, GpuBuffer};

/// A device operation's plain form: host items in, a new `Vec` out.
type PlainForm<'a, T> = &'a dyn Fn(&[T]) -> vkxform::Result<Vec<T>>;
/// Its `_into` form: into the caller's slice.
type IntoForm<'a, T> = &'a dyn Fn(&[T], &mut [T]) -> vkxform::Result<()>;
/// Its `_buf` form: from one device buffer into another.
type BufForm<'a, T> = &'a dyn Fn(&GpuBuffer<'_, T>, &mut GpuBuffer<'_, T>) -> vkxform::Result<()>;

/// The plain, `_into` and `_buf` forms of one device operation on `T` items.
pub(crate) struct Forms<'a, T: bytemuck::Pod> {
    pub(crate) plain: PlainForm<'a, T>,
    pub(crate) into: IntoForm<'a, T>,
    pub(crate) buf: BufForm<'a, T>,
}

/// What one element-wise scenario measures: its name, the inputs, the largest error of the
/// device's result, and the bytes one call reads and writes.
pub(crate) struct Case<'a, T> {
    pub(crate) name: &'static str,
    pub(crate) input: &'a [T],
    pub(crate) err: f64,
    pub(crate) bytes: u64,
}

/// Times `forms` and `f` (the CPU's operation on one item) on `case`'s inputs.
pub(crate) fn measure<T: bytemuck::Pod + Default + Send + Sync>(
    gpu: &Gpu,
    case: Case<'_, T>,
    runs: usize,
    rows: &mut Vec<Row>,
    forms: Forms<'_, T>,
    f: impl Fn(T) -> T + Sync,
) -> CliResult {
    let (p, n, err) = (case.input, case.input.len(), case.err);
    let src = gpu.buffer_from(p)?;
    let mut dst = gpu.buffer::<T>(n)?;
    let mut out = host_vec(n, T::default())?;
    let mut out_into = host_vec(n, T::default())?;
    let mut out_par = host_vec(n, T::default())?;
    let mut ms = Measured::new(rows, case.name, n, case.bytes, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box((forms.plain)(p)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || Ok((forms.into)(p, &mut out_into)?));
    ms.add("gpu_resident", Some(err), || Ok((forms.buf)(&src, &mut dst)?));
    ms.add("glam_1t", None, || {
        for (o, q) in out.iter_mut().zip(p) {
            *o = f(*q);
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<T> = p.iter().map(|q| f(*q)).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_chunks_mut(1 << 14)
            .zip(p.par_chunks(1 << 14))
            .for_each(|(o, q)| {
                for (o, q) in o.iter_mut().zip(q) {
                    *o = f(*q);
                }
            });
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}
