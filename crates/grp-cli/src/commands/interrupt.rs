//! Ctrl-C: the first press asks the running job to stop at the next consistent point (the end
//! of a training episode); the second one exits at once (outputs are staged, so nothing
//! half-written is left under the output name).

use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set when the user pressed Ctrl-C.
pub static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once per process).
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if REQUESTED.swap(true, Ordering::SeqCst) {
                eprintln!("\ninterrupted again: exiting now");
                std::process::exit(130);
            }
            eprintln!(
                "\ninterrupt: stopping after the current episode (press Ctrl-C again to quit now)"
            );
        });
    });
}
