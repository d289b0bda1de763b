//! Device memory: buffers sub-allocated from blocks ([`device`]), caller memory imported in
//! place ([`import`]), and the one list of what waits for the device before it is freed
//! ([`retire`]).
//!
//! Where device memory is host-visible and cached (CPU devices, integrated GPUs) buffers are
//! mapped once and used in place. Elsewhere (discrete GPUs) storage buffers live in device-local
//! memory and data moves through host-visible staging buffers. Host-visible memory that is not
//! coherent is flushed after host writes and invalidated before host reads.

pub(crate) mod device;
pub(crate) mod import;
pub(crate) mod retire;

pub(crate) use device::{DeviceBuffer, MappedPtr, Memory, Placement};

/// Rounds `x` up to a multiple of `a` (any positive number).
pub(crate) fn align_up(x: u64, a: u64) -> u64 {
    x.div_ceil(a) * a
}

/// A zero-filled `Vec` of `n` elements for results, or [`crate::Error::OutOfMemory`] when the
/// host cannot hold it. Large ones are faulted in on all cores before the device writes them:
/// faults taken while the device writes the results (lavapipe's worker threads, when the `Vec`
/// is imported) cost far more (256 MB of sampled quaternions: 590 ms for the call against
/// 380 ms). Transparent huge pages are not asked for: where the system compacts memory for
/// them on demand (`defrag = madvise`, the default), a first call of that size took 3-4.7 s
/// with them against 1.2 s without, and later calls were no faster.
pub(crate) fn output_vec<T: bytemuck::Zeroable + bytemuck::Pod>(n: usize) -> crate::Result<Vec<T>> {
    let out_of_memory = || crate::Error::OutOfMemory {
        kind: "host",
        during: format!(
            "allocating a result of {n} elements of {} bytes",
            std::mem::size_of::<T>()
        ),
    };
    let layout = std::alloc::Layout::array::<T>(n).map_err(|_| out_of_memory())?;
    if layout.size() == 0 {
        return Ok(bytemuck::zeroed_vec(n));
    }
    // SAFETY: the layout has a non-zero size. Zeroed pages come from the OS lazily, so a huge
    // result costs no memset here.
    let p = unsafe { std::alloc::alloc_zeroed(layout) };
    if p.is_null() {
        return Err(out_of_memory());
    }
    // SAFETY: `p` was allocated by the global allocator with the layout of `n` elements of `T`,
    // all zero, which is a valid `T` (`Zeroable`).
    let mut v = unsafe { Vec::from_raw_parts(p.cast::<T>(), n, n) };
    const PREFAULT_FROM: usize = 4 << 20;
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(v.as_mut_slice());
    if bytes.len() >= PREFAULT_FROM {
        use rayon::prelude::*;
        bytes.par_chunks_mut(2 << 20).for_each(|c| {
            for i in (0..c.len()).step_by(4096) {
                // SAFETY: `i` is inside `c`; a volatile write of the zero already there makes
                // sure the page is really faulted in.
                unsafe { std::ptr::write_volatile(&mut c[i], 0) };
            }
        });
    }
    Ok(v)
}

/// Copies `len` bytes; large copies are split across threads, since one core cannot saturate
/// memory bandwidth.
///
/// # Safety
/// `src` must be readable and `dst` writable for `len` bytes, and the two ranges must not
/// overlap or be accessed by anything else during the copy.
pub(crate) unsafe fn copy_bytes(src: *const u8, dst: *mut u8, len: usize) {
    const PARALLEL_FROM: usize = 8 << 20;
    if len < PARALLEL_FROM {
        // SAFETY: as the caller vouched.
        unsafe { std::ptr::copy_nonoverlapping(src, dst, len) };
        return;
    }
    let (src, dst) = (src as usize, dst as usize);
    let pieces = rayon::current_num_threads().max(1);
    let piece = len.div_ceil(pieces).next_multiple_of(4096);
    rayon::scope(|sc| {
        let mut off = 0;
        while off < len {
            let this = piece.min(len - off);
            // SAFETY: the pieces are disjoint sub-ranges of the two ranges the caller vouched for.
            sc.spawn(move |_| unsafe {
                std::ptr::copy_nonoverlapping((src + off) as *const u8, (dst + off) as *mut u8, this)
            });
            off += this;
        }
    });
}
