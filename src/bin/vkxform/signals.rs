//! SIGINT and SIGTERM as a flag that the streaming loop checks, so that an interrupted run
//! removes its temporary file and exits with 128 + the signal number (130, 143). A second
//! signal ends the process at once; the next run into the folder removes what it left.

use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The flag the handlers set and the signal that set it.
pub struct Stop {
    /// Set by the first SIGINT or SIGTERM.
    pub flag: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

/// The error of a run stopped by a signal; `main` exits with [`Interrupted::exit_code`].
#[derive(Debug)]
pub struct Interrupted(pub usize);

impl Interrupted {
    /// 128 + the signal number, as a shell reports a process killed by it.
    pub fn exit_code(&self) -> u8 {
        u8::try_from(128 + self.0).unwrap_or(u8::MAX)
    }
}

impl fmt::Display for Interrupted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self.0 {
            2 => "SIGINT",
            15 => "SIGTERM",
            _ => "a signal",
        };
        write!(f, "interrupted by {name}: the output was not written")
    }
}

impl std::error::Error for Interrupted {}

impl Stop {
    /// Installs the handlers.
    pub fn install() -> std::io::Result<Stop> {
        let stop = Stop {
            flag: Arc::new(AtomicBool::new(false)),
            signal: Arc::new(AtomicUsize::new(0)),
        };
        #[cfg(unix)]
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let code = 128 + sig;
            // Registered first, so that it sees the flag of an earlier signal only.
            signal_hook::flag::register_conditional_shutdown(sig, code, Arc::clone(&stop.flag))?;
            signal_hook::flag::register_usize(sig, Arc::clone(&stop.signal), sig as usize)?;
            signal_hook::flag::register(sig, Arc::clone(&stop.flag))?;
        }
        Ok(stop)
    }

    /// The error for a run that was stopped.
    pub fn interrupted(&self) -> Interrupted {
        Interrupted(self.signal.load(Ordering::SeqCst))
    }
}
