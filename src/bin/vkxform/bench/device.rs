//! The device's own ceilings: `copy` (its copy bandwidth between two buffers) and `submit`
//! (the floor of every call).

use super::inputs::{host_vec, points};
use super::measure::{Measured, Row};
use crate::CliResult;
use glam::Vec3;
use rayon::prelude::*;
use vkxform::Gpu;

/// `copy`: n points from one resident buffer into another (`gpu_resident`), against a
/// one-thread and an all-core copy of the same slice on the CPU.
pub(crate) fn copy(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let p = points(n, 11, 100.0)?;
    let src = gpu.buffer_from(&p)?;
    let mut dst = gpu.buffer::<Vec3>(n)?;
    dst.copy_from(&src)?;
    if dst.read()? != p {
        return Err("copy: the device copy differs from its source".into());
    }
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "copy", n, 24 * n as u64, runs);
    ms.add("gpu_resident", Some(0.0), || Ok(dst.copy_from(&src)?));
    ms.add("glam_1t", None, || {
        out.copy_from_slice(&p);
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_chunks_mut(1 << 14)
            .zip(p.par_chunks(1 << 14))
            .for_each(|(o, q)| o.copy_from_slice(q));
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}

/// `submit`: one workgroup of a kernel that does nothing, submitted and waited for (`n` is
/// ignored: nothing moves). Read every operation's time at small n against it.
pub(crate) fn submit(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    gpu.round_trip()?;
    let mut ms = Measured::new(rows, "submit", n, 0, runs);
    ms.add("gpu_resident", None, || Ok(gpu.round_trip()?));
    ms.finish()
}
