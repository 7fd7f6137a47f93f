//! Which staging entries belong to a live run: each run holds an `flock` on what it stages,
//! so an abandoned entry (its run killed) is one whose lock can be taken.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::what_is;

/// Takes the exclusive `flock` of `path` (a staging directory or temporary file, opened
/// read-only) without waiting: the lock that tells a live run's staging from an abandoned one.
/// The kernel releases it when the last descriptor closes, however the process ends (SIGKILL
/// included), and every process that shares the file system sees it, whatever its PID
/// namespace (a container), where a PID test would take a live run for a dead one. An
/// [`io::ErrorKind::WouldBlock`] error means another descriptor (another run) holds it.
pub fn try_hold(path: &Path) -> io::Result<fs::File> {
    let f = fs::File::open(path)?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(fs::TryLockError::WouldBlock) => Err(io::Error::new(
            io::ErrorKind::WouldBlock,
            format!("{} is held by a running process", path.display()),
        )),
        Err(fs::TryLockError::Error(e)) => Err(e),
    }
}

/// Holds `path`'s lock once it was just created by this process: `None` on a file system
/// without `flock` (the entry is then never taken for abandoned, see [`clean_stale`]).
pub(super) fn hold_new(path: &Path) -> io::Result<Option<fs::File>> {
    match try_hold(path) {
        Ok(f) => {
            // A cleaner could have taken the new entry's lock before this process did and
            // removed it: the entry under the name must be the one locked.
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                let (a, b) = (f.metadata()?, fs::symlink_metadata(path)?);
                if (a.dev(), a.ino()) != (b.dev(), b.ino()) {
                    return Err(io::Error::other(format!(
                        "{} was replaced while it was being created",
                        path.display()
                    )));
                }
            }
            Ok(Some(f))
        }
        Err(e) if e.kind() == io::ErrorKind::WouldBlock => Err(e),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Err(e),
        Err(_) => Ok(None),
    }
}

/// The staging entries of `path`'s output that no live run holds (see [`try_hold`]), each with
/// its lock, which the caller keeps while it looks at the entry or removes it: `.NAME.tmp-PID`
/// and `NAME.tmp-PID` for any PID but this process's, directories and regular files only.
pub fn abandoned_staging(path: &Path) -> Vec<(PathBuf, fs::File)> {
    staging_entries(path)
        .into_iter()
        .filter_map(|p| try_hold(&p).ok().map(|lock| (p, lock)))
        .collect()
}

/// The staging entries of `path`'s output that a live run holds (its lock is taken).
pub fn live_staging(path: &Path) -> Vec<PathBuf> {
    staging_entries(path)
        .into_iter()
        .filter(|p| matches!(try_hold(p), Err(e) if e.kind() == io::ErrorKind::WouldBlock))
        .collect()
}

fn staging_entries(path: &Path) -> Vec<PathBuf> {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return Vec::new();
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let prefixes = [format!(".{name}.tmp-"), format!("{name}.tmp-")];
    let mut found = Vec::new();
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(entry_name) = file_name.to_str() else {
            continue;
        };
        let pid = prefixes
            .iter()
            .find_map(|p| entry_name.strip_prefix(p.as_str()))
            .filter(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<u32>().ok());
        if pid.is_none_or(|p| p == std::process::id()) {
            continue;
        }
        let p = entry.path();
        if matches!(what_is(&p), Ok(Some(t)) if t.is_dir() || t.is_file()) {
            found.push(p);
        }
    }
    found.sort();
    found
}

/// Removes what runs that no longer exist (killed by SIGKILL, a power cut) left beside `path`:
/// its staging directory or temporary file `.NAME.tmp-PID` and an MCAP's `NAME.tmp-PID` whose
/// lock no process holds ([`try_hold`]; every writer here holds the lock of what it stages
/// until it is done). An entry whose lock cannot be tried (no `flock` on the file system, no
/// permission) is left alone, as are kept results (`NAME.kept-PID`) and anything else.
/// Returns what was removed.
pub fn clean_stale(path: &Path) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    for (p, _lock) in abandoned_staging(path) {
        // Removed while this process holds its lock, so no run can take it meanwhile.
        let gone = match what_is(&p) {
            Ok(Some(t)) if t.is_dir() => fs::remove_dir_all(&p),
            Ok(Some(_)) => fs::remove_file(&p),
            _ => continue,
        };
        if gone.is_ok() {
            removed.push(p);
        }
    }
    removed
}
