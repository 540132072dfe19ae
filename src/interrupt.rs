//! Ctrl-C (SIGINT) and SIGTERM end a run cleanly: the loops see the request at their
//! next tick and return an error, so what was already written — finished dataset
//! episodes, the recording with its footer — is kept.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once, at start-up). Failing to install it is not fatal.
pub fn install() {
    let _ = ctrlc::set_handler(|| REQUESTED.store(true, Ordering::Relaxed));
}

/// An error if an interruption was requested.
pub fn check() -> anyhow::Result<()> {
    if REQUESTED.load(Ordering::Relaxed) {
        anyhow::bail!("interrupted: stopped at the request of a signal (finished output is kept)");
    }
    Ok(())
}
