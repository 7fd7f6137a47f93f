//! Ctrl-C, and the signals that ask a process to end: SIGINT, SIGTERM (what `timeout`,
//! systemd and batch schedulers send) and SIGHUP (the terminal closed) are handled alike
//! (`ctrlc`'s `termination` feature; the handler is not told which one came, so every one
//! ends with code 130). In a long job ([`install`], `grp train`, `grp reproduce`) the first
//! signal asks the job to stop at the next consistent point (the end of a training episode)
//! and the second one exits at once with code 130; in a short one ([`install_immediate`],
//! `grp eval` and `grp simulate`) the first one exits at once. Outputs are staged (see
//! `grp_jobs::output`), so nothing half-written is ever left under an output name; before the
//! immediate exit the handler also removes the staging directories registered with
//! [`remove_on_exit`], so that no temporary files are left behind either.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};

/// Set when the user pressed Ctrl-C (or a SIGTERM / SIGHUP came).
pub static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Set by the handler once it has decided to exit (it then removes the staging paths).
static EXITING: AtomicBool = AtomicBool::new(false);

/// Set by [`install_immediate`]: the first press exits.
static IMMEDIATE: AtomicBool = AtomicBool::new(false);

/// Staging paths to delete if the process exits from the handler.
static CLEANUP: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Whether Ctrl-C has been pressed (or a SIGTERM / SIGHUP came).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Blocks for good if the handler is exiting the process: the job's own outcome (often an
/// error, its staging directory having just been removed) must not race the handler's exit
/// with 130.
pub fn wait_if_exiting() {
    if EXITING.load(Ordering::SeqCst) {
        loop {
            std::thread::park();
        }
    }
}

/// Registers a temporary path (file or directory) to remove on an immediate exit (second
/// signal, or the first in a short job). Unregister it with [`keep`] once it has been renamed into place.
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

/// Removes `path` (file or directory) although the job may still be writing into it: a file
/// created in a directory while `remove_dir_all` empties it makes the directory removal fail,
/// so it is tried again (for at most a second); once the directory is gone, nothing can be
/// created in it any more.
fn remove_while_written(path: &Path) {
    for _ in 0..100 {
        let _ = if path.is_dir() {
            std::fs::remove_dir_all(path)
        } else {
            std::fs::remove_file(path)
        };
        if std::fs::symlink_metadata(path).is_err() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// Installs the handler for a short job: the first signal removes the registered temporary
/// files and exits with 130 at once.
pub fn install_immediate() {
    IMMEDIATE.store(true, Ordering::SeqCst);
    install();
}

/// What the first signal of a long job prints (set by [`install_with`]).
static FIRST: Mutex<&str> = Mutex::new(
    "\ninterrupt: stopping after the current episode (press Ctrl-C again, or send another \
     SIGTERM, to quit now)",
);

/// [`install`] for a long job that stops elsewhere than at the end of an episode: the first
/// signal prints `first` (a line saying where the job stops and that a second signal quits).
pub fn install_with(first: &'static str) {
    if let Ok(mut m) = FIRST.lock() {
        *m = first;
    }
    install();
}

/// Installs the handler of SIGINT, SIGTERM and SIGHUP (once per process).
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if REQUESTED.swap(true, Ordering::SeqCst) || IMMEDIATE.load(Ordering::SeqCst) {
                EXITING.store(true, Ordering::SeqCst);
                if let Ok(v) = CLEANUP.lock() {
                    for p in v.iter() {
                        remove_while_written(p);
                    }
                }
                super::progress::eprintln_above("interrupted: exiting now; no output was written");
                std::process::exit(130);
            }
            if let Ok(m) = FIRST.lock() {
                super::progress::eprintln_above(&m);
            }
        });
    });
}
