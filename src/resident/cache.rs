//! Device copies of host tracks, kept between plain calls: the second
//! [`crate::Gpu::sample_tracks`] (or `sample_poses`, `sample_tracks_at`, and their `_into` and
//! `_buf` forms) with the same tracks value binds the copy the first call made instead of
//! packing and uploading the keys again.
//!
//! Soundness rests on three facts:
//! - tracks values never change after construction (no `&mut` access), so a copy never goes
//!   stale; a value made from another (an axis conversion, say) is a new value with its own
//!   identity. A clone has the same contents and shares the original's identity, hence its
//!   copies.
//! - the `Gpu` owns every copy and is the only one to free it. A tracks value holds only weak
//!   references to the caches of the `Gpu`s it was sampled on; when its last clone is dropped
//!   it hands its copies back, and the `Gpu` frees them on its next use of the cache (any
//!   sampling call on host tracks, or [`crate::Gpu::memory_stats`]) or when it is dropped. A
//!   dropped `Gpu` frees all its copies; the tracks keep nothing of it but a dead weak
//!   reference.
//! - a call holds its copy by a reference count for as long as it runs, so a copy evicted or
//!   handed back meanwhile is freed only once no call uses it (and, after a timeout, once the
//!   device is idle).
//!
//! A copy counts against [`crate::GpuOptions::memory_budget`] like the streaming working set:
//! it reserves its bytes when made and gives them back when freed. To make room, a new copy
//! evicts the least recently used copies no call is using; a call whose working set does not
//! fit evicts every copy no call is using before it waits. Where even that leaves no room, the
//! call uploads the keys itself, as without the cache.

use crate::context::Gpu;
use crate::error::Result;
use crate::mem::DeviceBuffer;
use crate::resident::buffer::capacity_bytes;
use ash::vk;
use glam::Vec4;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError, Weak};

/// Source of the identities of tracks values.
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// The identity of a tracks value and the caches holding a copy of it; shared by its clones.
#[derive(Clone)]
pub(crate) struct DeviceCopies(Arc<Owner>);

struct Owner {
    id: u64,
    /// The caches (of live or dropped `Gpu`s) that were given a copy.
    caches: Mutex<Vec<Weak<Shared>>>,
}

impl DeviceCopies {
    /// A new identity, with no copies yet.
    pub(crate) fn new() -> Self {
        DeviceCopies(Arc::new(Owner {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            caches: Mutex::new(Vec::new()),
        }))
    }

    fn register(&self, shared: &Arc<Shared>) {
        let mut caches = self.0.caches.lock().unwrap_or_else(PoisonError::into_inner);
        caches.retain(|w| w.strong_count() > 0);
        if !caches
            .iter()
            .any(|w| std::ptr::eq(w.as_ptr(), Arc::as_ptr(shared)))
        {
            caches.push(Arc::downgrade(shared));
        }
    }
}

impl Default for DeviceCopies {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for DeviceCopies {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "DeviceCopies({})", self.0.id)
    }
}

/// Identity is not content: two equal tracks values compare equal whatever their copies.
impl PartialEq for DeviceCopies {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Drop for Owner {
    fn drop(&mut self) {
        let caches = std::mem::take(self.caches.get_mut().unwrap_or_else(PoisonError::into_inner));
        for shared in caches.iter().filter_map(Weak::upgrade) {
            let mut st = shared.lock();
            if let Some(e) = st.entries.remove(&self.id) {
                st.bytes -= e.copy.bytes;
                st.unused.push(e.copy);
            }
        }
    }
}

/// The offsets, times and keys of one tracks value on the device.
pub(crate) struct TrackCopy {
    offsets: DeviceBuffer,
    times: DeviceBuffer,
    keys: DeviceBuffer,
    /// Bytes of the three arrays as bound.
    lens: [u64; 3],
    bytes: u64,
}

impl TrackCopy {
    /// Budget bytes the copy holds.
    pub(crate) fn bytes(&self) -> u64 {
        self.bytes
    }

    /// `(buffer, address, bytes)` of the offsets, times and keys, in that order.
    pub(crate) fn bindings(&self) -> [(vk::Buffer, u64, u64); 3] {
        let b = [&self.offsets, &self.times, &self.keys];
        [0, 1, 2].map(|k| (b[k].handle(), b[k].address(), self.lens[k]))
    }
}

struct Entry {
    copy: Arc<TrackCopy>,
    last_use: u64,
}

#[derive(Default)]
struct State {
    entries: HashMap<u64, Entry>,
    /// Copies no longer in the cache, freed once no call holds them.
    unused: Vec<Arc<TrackCopy>>,
    /// Bytes of the copies in `entries`.
    bytes: u64,
    clock: u64,
}

#[derive(Default)]
struct Shared {
    state: Mutex<State>,
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Which cached copies [`Gpu::free_idle_copies`] evicts.
#[derive(Clone, Copy)]
enum Evict {
    None,
    Oldest,
    All,
}

/// The copies one `Gpu` keeps.
#[derive(Default)]
pub(crate) struct TrackCache {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for TrackCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let st = self.shared.lock();
        f.debug_struct("TrackCache")
            .field("copies", &st.entries.len())
            .field("bytes", &st.bytes)
            .finish()
    }
}

impl TrackCache {
    /// Every copy, cached or not; for the `Gpu`'s drop, when nothing runs any more.
    pub(crate) fn destroy(&self, gpu: &Gpu) {
        let mut st = self.shared.lock();
        let mut all: Vec<Arc<TrackCopy>> = std::mem::take(&mut st.unused);
        all.extend(st.entries.drain().map(|(_, e)| e.copy));
        st.bytes = 0;
        drop(st);
        for c in all {
            match Arc::try_unwrap(c) {
                Ok(c) => free(gpu, c),
                Err(_) => unreachable!("no call runs while the Gpu is dropped"),
            }
        }
    }
}

/// Frees a copy and gives its budget back.
fn free(gpu: &Gpu, c: TrackCopy) {
    gpu.free_buffer(c.offsets);
    gpu.free_buffer(c.times);
    gpu.free_buffer(c.keys);
    gpu.pool().unreserve_bytes(c.bytes);
}

impl Gpu {
    /// Frees the copies that left the cache and that no call holds any more.
    pub(crate) fn collect_track_copies(&self) {
        self.free_idle_copies(Evict::None);
    }

    /// Frees every copy that no call uses, cached or not; whether there was any.
    pub(crate) fn evict_idle_track_copies(&self) -> bool {
        self.free_idle_copies(Evict::All)
    }

    /// Frees the copies that left the cache and, as `evict` says, cached ones, wherever no
    /// call holds them; whether any was freed.
    fn free_idle_copies(&self, evict: Evict) -> bool {
        let cache = self.track_cache();
        let done: Vec<Arc<TrackCopy>> = {
            let mut st = cache.shared.lock();
            let idle = |e: &Entry| Arc::strong_count(&e.copy) == 1;
            let victims: Vec<u64> = match evict {
                Evict::None => Vec::new(),
                Evict::All => st
                    .entries
                    .iter()
                    .filter(|(_, e)| idle(e))
                    .map(|(k, _)| *k)
                    .collect(),
                Evict::Oldest => st
                    .entries
                    .iter()
                    .filter(|(_, e)| idle(e))
                    .min_by_key(|(_, e)| e.last_use)
                    .map(|(k, _)| vec![*k])
                    .unwrap_or_default(),
            };
            for k in victims {
                let e = st.entries.remove(&k).expect("just found");
                st.bytes -= e.copy.bytes;
                st.unused.push(e.copy);
            }
            if st.unused.is_empty() {
                return false;
            }
            let (done, keep): (Vec<_>, Vec<_>) = std::mem::take(&mut st.unused)
                .into_iter()
                .partition(|c| Arc::strong_count(c) == 1);
            st.unused = keep;
            done
        };
        if done.is_empty() {
            return false;
        }
        // A call that timed out may still read a copy on the device.
        self.settle_after_timeout();
        for c in done {
            if let Ok(c) = Arc::try_unwrap(c) {
                free(self, c);
            }
        }
        true
    }

    /// This `Gpu`'s copy of the tracks `owner` identifies, made from `arrays` if there is none
    /// yet; `None` where the copy would not fit the cache's allowance (the call then uploads
    /// the keys itself).
    pub(crate) fn track_copy<'t>(
        &self,
        owner: &DeviceCopies,
        arrays: impl FnOnce() -> (&'t [u32], &'t [f32], &'t [Vec4]),
    ) -> Result<Option<Arc<TrackCopy>>> {
        self.collect_track_copies();
        let cache = self.track_cache();
        let id = owner.0.id;
        {
            let mut st = cache.shared.lock();
            st.clock += 1;
            let now = st.clock;
            if let Some(e) = st.entries.get_mut(&id) {
                e.last_use = now;
                return Ok(Some(e.copy.clone()));
            }
        }
        let (offsets, times, keys) = arrays();
        let lens = [
            4 * offsets.len() as u64,
            4 * times.len() as u64,
            16 * keys.len() as u64,
        ];
        let capacity = |len: usize, size: usize| capacity_bytes(len, size).map_or(u64::MAX, |b| b as u64);
        let bytes = capacity(offsets.len(), 4)
            .saturating_add(capacity(times.len(), 4))
            .saturating_add(capacity(keys.len(), 16));
        if bytes > self.options().memory_budget || lens[2] > self.limits().max_binding_bytes {
            return Ok(None);
        }
        // Room in the budget: evict idle copies, oldest first, until there is.
        while !self.pool().try_reserve_bytes(self, bytes) {
            if !self.free_idle_copies(Evict::Oldest) {
                return Ok(None);
            }
        }
        let copy = match self.upload_copy((offsets, times, keys), lens) {
            Ok(c) => c,
            Err(e) => {
                self.pool().unreserve_bytes(bytes);
                return Err(e);
            }
        };
        debug_assert_eq!(copy.bytes, bytes, "the reserved bytes are the buffers' sizes");
        let copy = {
            let mut st = cache.shared.lock();
            if let Some(e) = st.entries.get(&id) {
                // Another thread made one meanwhile: use it; this one is freed next time.
                let theirs = e.copy.clone();
                st.unused.push(Arc::new(copy));
                theirs
            } else {
                let copy = Arc::new(copy);
                st.bytes += bytes;
                let last_use = st.clock;
                st.entries.insert(
                    id,
                    Entry {
                        copy: copy.clone(),
                        last_use,
                    },
                );
                copy
            }
        };
        owner.register(&cache.shared);
        Ok(Some(copy))
    }

    fn upload_copy(
        &self,
        (offsets, times, keys): (&[u32], &[f32], &[Vec4]),
        lens: [u64; 3],
    ) -> Result<TrackCopy> {
        // Held as `GpuBuffer`s until all three exist, so that a failure frees the others.
        let (o, t, k) = (
            self.buffer_from(offsets)?,
            self.buffer_from(times)?,
            self.buffer_from(keys)?,
        );
        let (offsets, times, keys) = (o.into_raw(), t.into_raw(), k.into_raw());
        let bytes = offsets.size() + times.size() + keys.size();
        Ok(TrackCopy {
            offsets,
            times,
            keys,
            lens,
            bytes,
        })
    }
}
