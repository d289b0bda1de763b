//! One retirement list per `Gpu`: work that ran past its timeout may still use what it was
//! given, so those things wait here, each entry with the fences of its submissions, and are
//! freed (or, for slots, returned to the pool) once all of its fences have signalled. Entries
//! are independent: memory of finished work is freed even while other work is still running.

use crate::exec::slots::Slot;
use crate::mem::DeviceBuffer;
use ash::vk;
use std::sync::{Mutex, PoisonError};

/// One thing the device may still be using.
#[derive(Debug)]
pub(crate) enum Retiree {
    /// A streaming slot: back to the pool when done.
    Slot(Box<Slot>),
    /// A buffer: freed.
    Buffer(DeviceBuffer),
    /// A fence owned by the entry: destroyed.
    Fence(vk::Fence),
    /// A command pool of a one-off submission: destroyed.
    CommandPool(vk::CommandPool),
    /// A descriptor pool of a command sequence: destroyed.
    DescriptorPool(vk::DescriptorPool),
    /// Working-set budget bytes held for the entry's buffers: given back.
    Budget(u64),
}

/// What one timed-out call leaves behind, and the fences that say when it is done.
#[derive(Debug, Default)]
pub(crate) struct Retired {
    /// Every fence must have signalled before the items are released.
    pub(crate) fences: Vec<vk::Fence>,
    /// What to release.
    pub(crate) items: Vec<Retiree>,
}

/// The entries of one `Gpu`.
#[derive(Debug, Default)]
pub(crate) struct Retirement {
    entries: Mutex<Vec<Retired>>,
}

impl Retirement {
    /// Adds an entry (nothing to do for an empty one).
    pub(crate) fn push(&self, r: Retired) {
        if r.items.is_empty() {
            return;
        }
        self.entries
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(r);
    }

    /// Whether any entry is still waiting.
    pub(crate) fn is_empty(&self) -> bool {
        self.entries
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_empty()
    }

    /// Removes and returns the entries whose fences have all signalled. A fence whose status
    /// cannot be read (device lost) never counts as signalled; such entries wait for
    /// [`Retirement::take_all`] when the `Gpu` is dropped.
    pub(crate) fn take_done(&self, device: &ash::Device) -> Vec<Retired> {
        let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        let (done, waiting): (Vec<Retired>, Vec<Retired>) =
            std::mem::take(&mut *entries).into_iter().partition(|r| {
                r.fences
                    .iter()
                    // SAFETY: every fence of an entry stays alive until the entry is released.
                    .all(|f| matches!(unsafe { device.get_fence_status(*f) }, Ok(true)))
            });
        *entries = waiting;
        done
    }

    /// Removes and returns every entry (the device must be idle).
    pub(crate) fn take_all(&self) -> Vec<Retired> {
        std::mem::take(&mut *self.entries.lock().unwrap_or_else(PoisonError::into_inner))
    }
}
