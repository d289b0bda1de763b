//! The bookkeeping of an in-process fuzz run: each case under `catch_unwind`, timed and with
//! its largest allocation measured; a watchdog that ends the process when a case blocks; a
//! tally of outcomes and mutations; the failing cases' bytes written to `VKXFORM_FUZZ_DUMP`.
#![allow(dead_code)]

use crate::largest_alloc::largest_during;
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A case that takes this long fails.
const SLOW: Duration = Duration::from_secs(1);
/// A case that takes this long is blocked: the watchdog ends the process.
const BLOCKED_MS: u64 = 20_000;

/// The panic hook in place before a run.
type Hook = Box<dyn Fn(&std::panic::PanicHookInfo<'_>) + Sync + Send + 'static>;

/// One fuzz run.
pub struct Run {
    started: Arc<AtomicU64>,
    epoch: Instant,
    ok: u64,
    errors: BTreeMap<&'static str, u64>,
    mutations: BTreeMap<&'static str, u64>,
    worst: (Duration, String),
    failures: Vec<String>,
    hook: Option<Hook>,
}

impl Run {
    /// Starts a run: panics are caught and reported per case (the panic hook is silenced
    /// until [`Run::finish`]), and a watchdog thread watches for a blocked case.
    pub fn start() -> Run {
        let started = Arc::new(AtomicU64::new(u64::MAX));
        let epoch = Instant::now();
        let watched = started.clone();
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_secs(1));
            let s = watched.load(Ordering::SeqCst);
            if s != u64::MAX && epoch.elapsed().as_millis() as u64 > s + BLOCKED_MS {
                eprintln!("fuzz: a case has run for {} s: blocked", BLOCKED_MS / 1000);
                std::process::exit(3);
            }
        });
        let hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        Run {
            started,
            epoch,
            ok: 0,
            errors: BTreeMap::new(),
            mutations: BTreeMap::new(),
            worst: (Duration::ZERO, String::new()),
            failures: Vec::new(),
            hook: Some(hook),
        }
    }

    /// Runs one case: `f` gives `Ok(())` for a valid result or `Err(kind)` for a typed error,
    /// and panics where the result breaks a contract. The case fails on a panic, on one
    /// allocation larger than `allowed` bytes, or when it takes 1 s or more. `what` names it
    /// in the report, `file` in the dump folder.
    pub fn case(
        &mut self,
        what: String,
        how: &'static str,
        file: &str,
        bytes: &[u8],
        allowed: usize,
        f: impl FnOnce() -> Result<(), &'static str>,
    ) {
        *self.mutations.entry(how).or_default() += 1;
        self.started
            .store(self.epoch.elapsed().as_millis() as u64, Ordering::SeqCst);
        let t = Instant::now();
        let (result, largest) = largest_during(|| catch_unwind(AssertUnwindSafe(f)));
        let took = t.elapsed();
        self.started.store(u64::MAX, Ordering::SeqCst);
        if took > self.worst.0 {
            self.worst = (took, what.clone());
        }
        let failure = match result {
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                Some(format!("{what}: panicked: {msg}"))
            }
            Ok(_) if largest > allowed => Some(format!("{what}: allocated {largest} bytes at once")),
            Ok(_) if took >= SLOW => Some(format!("{what}: took {took:?}")),
            Ok(Ok(())) => {
                self.ok += 1;
                None
            }
            Ok(Err(kind)) => {
                *self.errors.entry(kind).or_default() += 1;
                None
            }
        };
        if let Some(f) = failure {
            if let Some(d) = std::env::var_os("VKXFORM_FUZZ_DUMP") {
                // The failing case's bytes, to run again by hand.
                let _ = std::fs::write(Path::new(&d).join(file), bytes);
            }
            self.failures.push(f);
        }
    }

    /// Prints the tally as `name: ...` (valid results counted as `ok_word`) and fails the
    /// test if any case failed.
    pub fn finish(mut self, name: &str, ok_word: &str) {
        if let Some(hook) = self.hook.take() {
            std::panic::set_hook(hook);
        }
        let cases = self.ok + self.errors.values().sum::<u64>() + self.failures.len() as u64;
        eprintln!(
            "{name}: {cases} cases in {:.1} s: {} {ok_word}, {} errors {:?}; mutations {:?}; worst {:.1} ms ({})",
            self.epoch.elapsed().as_secs_f64(),
            self.ok,
            self.errors.values().sum::<u64>(),
            self.errors,
            self.mutations,
            self.worst.0.as_secs_f64() * 1e3,
            self.worst.1
        );
        assert!(
            self.failures.is_empty(),
            "{} failures, the first 20:\n{}",
            self.failures.len(),
            self.failures[..self.failures.len().min(20)].join("\n")
        );
    }
}
