//! SIGINT and SIGTERM in the `vpm` binary: the first asks the running command to stop after
//! its current step (or optimiser iteration), which it does as an interruption: a checkpoint
//! (`vpm resume` continues), `run.json` at `"interrupted"` with its end time, the lock
//! released, exit status 128 + the signal (130 for Ctrl-C, 143 for SIGTERM). A second signal
//! ends the process at once with that status.
//!
//! Only the binary installs the handlers ([`install`]); the Python package keeps Python's own
//! Ctrl-C handling (its progress callback stops a run the same way).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

use signal_hook::consts::{SIGINT, SIGTERM};

/// The signal received (0: none), once [`install`] has run.
static RECEIVED: OnceLock<Arc<AtomicUsize>> = OnceLock::new();

/// Install the handlers (once per process; later calls do nothing).
pub fn install() -> std::io::Result<()> {
    if RECEIVED.get().is_some() {
        return Ok(());
    }
    let stop = Arc::new(AtomicBool::new(false));
    let received = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM] {
        // A signal's actions run in the order registered: the shutdown (only when a first
        // signal already set `stop`), then setting `stop`, then recording which signal.
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, stop.clone())?;
        signal_hook::flag::register(sig, stop.clone())?;
        signal_hook::flag::register_usize(sig, received.clone(), sig as usize)?;
    }
    let _ = RECEIVED.set(received);
    Ok(())
}

/// The signal that asked for a stop, if one did.
pub fn received() -> Option<i32> {
    let s = RECEIVED.get()?.load(Ordering::Relaxed);
    (s != 0).then_some(s as i32)
}

/// The name of signal `s`, for messages.
pub fn name(s: i32) -> &'static str {
    match s {
        SIGINT => "SIGINT (Ctrl-C)",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
