//! `os.fork()`: a Vulkan device (and rayon's worker threads) do not survive into the child.
//!
//! A forked child shares the parent's device memory mappings but none of its driver threads,
//! so a `Gpu` made before the fork would wait out its timeout on the first call there. Every
//! object that holds device state records the process it was made in; used in another one, it
//! raises at once ([`Owner::check`]), and dropped in another one, it is leaked instead of
//! freed ([`ForkSafe`]): freeing would call into the parent's driver state. A new `Gpu` made
//! in the child works as in any process.

use crate::errors;
use pyo3::prelude::*;
use std::mem::ManuallyDrop;
use std::sync::OnceLock;

/// The process the module was loaded in.
static LOADED_IN: OnceLock<u32> = OnceLock::new();

/// Records the process the module is loaded in (called once, at import).
pub fn init() {
    LOADED_IN.get_or_init(std::process::id);
}

/// Whether this is a process forked from the one the module was loaded in (whose rayon
/// threads, if any, it does not have).
pub fn forked() -> bool {
    LOADED_IN.get().is_some_and(|p| *p != std::process::id())
}

/// A thread pool made in this process, for a forked child: rayon's global pool was started
/// in the parent, and its threads do not exist here (a parallel loop would wait forever).
static CHILD_POOL: std::sync::Mutex<Option<(u32, &'static rayon::ThreadPool)>> = std::sync::Mutex::new(None);

fn child_pool() -> Option<&'static rayon::ThreadPool> {
    let mut g = CHILD_POOL.lock().unwrap_or_else(|e| e.into_inner());
    let pid = std::process::id();
    if let Some((p, pool)) = *g {
        if p == pid {
            return Some(pool);
        }
    }
    // A pool of an earlier process (forked again) is leaked with its dead threads.
    let pool = rayon::ThreadPoolBuilder::new().build().ok()?;
    let pool: &'static rayon::ThreadPool = Box::leak(Box::new(pool));
    *g = Some((pid, pool));
    Some(pool)
}

/// Runs library work `f`: as it is, or in a forked child on a pool of the child's own, so
/// that the library's parallel loops (large copies, result allocation, LAZ) find threads.
pub fn run<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    match forked().then(child_pool).flatten() {
        Some(pool) => pool.install(f),
        None => f(),
    }
}

/// `py.detach(f)` with `f` run as [`run`] runs it.
pub fn detach<R: Send>(py: Python<'_>, f: impl FnOnce() -> R + Send) -> R {
    py.detach(|| run(f))
}

/// The process an object with device state belongs to.
#[derive(Clone, Copy, Debug)]
pub struct Owner {
    pid: u32,
}

impl Owner {
    /// The current process.
    pub fn here() -> Owner {
        Owner {
            pid: std::process::id(),
        }
    }

    /// Whether this is still the owning process.
    pub fn is_here(&self) -> bool {
        self.pid == std::process::id()
    }

    /// Fails unless this is still the owning process; `what` names the object
    /// (`"Gpu"`, `"GpuArray"`...).
    pub fn check(&self, py: Python<'_>, what: &str) -> PyResult<()> {
        if self.is_here() {
            return Ok(());
        }
        Err(errors::base(
            py,
            format!(
                "this {what} was made in process {} and cannot be used after os.fork() (this is process {}): \
                 a Vulkan device does not survive a fork; create a new vkxform.Gpu() in the child \
                 (or start workers with the \"spawn\" or \"forkserver\" method)",
                self.pid,
                std::process::id()
            ),
        ))
    }
}

/// A value holding device state: dropped normally in its own process, leaked in a forked child.
pub struct ForkSafe<T> {
    value: ManuallyDrop<T>,
    owner: Owner,
}

impl<T> ForkSafe<T> {
    /// Wraps `value`, owned by the current process.
    pub fn new(value: T) -> Self {
        ForkSafe {
            value: ManuallyDrop::new(value),
            owner: Owner::here(),
        }
    }

    /// The owning process.
    pub fn owner(&self) -> Owner {
        self.owner
    }
}

impl<T> std::ops::Deref for ForkSafe<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T> std::ops::DerefMut for ForkSafe<T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.value
    }
}

impl<T> Drop for ForkSafe<T> {
    fn drop(&mut self) {
        if self.owner.is_here() {
            // SAFETY: dropped once, here; the value is never used again.
            unsafe { ManuallyDrop::drop(&mut self.value) }
        }
    }
}
