//! Ctrl-C. In a long job ([`install`], `grp train`) the first press asks the job to stop at the
//! next consistent point (the end of a training episode) and the second one exits at once with
//! code 130; in a short one ([`install_immediate`], `grp eval` and `grp simulate`) the first
//! press exits at once. Outputs are staged (see
//! `grp_cli::output`), so nothing half-written is ever left under an output name; before the
//! immediate exit the handler also removes the staging directories registered with
//! [`remove_on_exit`], so that no temporary files are left behind either.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};

/// Set when the user pressed Ctrl-C.
pub static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Set by [`install_immediate`]: the first press exits.
static IMMEDIATE: AtomicBool = AtomicBool::new(false);

/// Staging paths to delete if the process exits from the handler.
static CLEANUP: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Whether Ctrl-C has been pressed.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Registers a temporary path (file or directory) to remove on an immediate exit (second
/// Ctrl-C). Unregister it with [`keep`] once it has been renamed into place.
pub fn remove_on_exit(path: &Path) {
    if let Ok(mut v) = CLEANUP.lock() {
        v.push(path.to_path_buf());
    }
}

/// Forgets a path registered with [`remove_on_exit`].
pub fn keep(path: &Path) {
    if let Ok(mut v) = CLEANUP.lock() {
        v.retain(|p| p != path);
    }
}

/// Installs the handler for a short job: Ctrl-C removes the registered temporary files and
/// exits with 130 at once.
pub fn install_immediate() {
    IMMEDIATE.store(true, Ordering::SeqCst);
    install();
}

/// Installs the handler (once per process).
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if REQUESTED.swap(true, Ordering::SeqCst) || IMMEDIATE.load(Ordering::SeqCst) {
                if let Ok(v) = CLEANUP.lock() {
                    for p in v.iter() {
                        let _ = if p.is_dir() {
                            std::fs::remove_dir_all(p)
                        } else {
                            std::fs::remove_file(p)
                        };
                    }
                }
                eprintln!("\ninterrupted: exiting now; no output was written");
                std::process::exit(130);
            }
            eprintln!(
                "\ninterrupt: stopping after the current episode (press Ctrl-C again to quit now)"
            );
        });
    });
}
