//! Output files and directories that are never seen half-written, and never replaced without
//! `--force`.
//!
//! A file is written to a temporary file in the same directory, synced, then moved onto its
//! final name. A result directory is assembled in a staging directory beside it and moved into
//! place once complete, so that a failed or interrupted run leaves either the complete result
//! or nothing (never a mix of old and new files).
//!
//! The final move ([`publish`]) is where an output could be lost, so:
//!
//! - without `--force` it never replaces anything: on Linux it is `renameat2` with
//!   `RENAME_NOREPLACE` (elsewhere, or on a file system without it, a hard link for a file and
//!   an exclusive `mkdir` then a rename over that empty directory for a directory). If the
//!   output appeared while the run was going (another run, the user), the run fails with
//!   [`OutputError::Appeared`], which names where the staged result was kept
//!   (`NAME.kept-PID` beside the output);
//! - with `--force` a file is renamed over the old one (atomic), a directory is swapped with
//!   the old one by `renameat2(RENAME_EXCHANGE)` (elsewhere: the old one is moved aside, the new
//!   one moved in, and the old one moved back if that fails) and only then deleted; a target
//!   that is not a regular file (for a file output) or a directory (for a directory output) —
//!   a device node, a socket, a FIFO, a symbolic link — is refused, even as root.
//!
//! Staging entries that a killed run (SIGKILL, a power cut) could not remove are removed by
//! the next run writing the same output ([`clean_stale`]). A run holds an `flock` on each of
//! its staging entries, so a live run's staging is told from an abandoned one by its lock, not
//! by its PID (which means nothing in another PID namespace sharing the disk).

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

mod stale;
use stale::hold_new;
pub use stale::{abandoned_staging, clean_stale, live_staging, try_hold};
mod names;
pub use names::in_user_terms;
use names::{register_staging, unregister_staging};
#[cfg(test)]
mod tests;

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output exists and `--force` was not given.
    #[error("{0} already exists; choose another --out or pass --force to replace it")]
    Exists(PathBuf),
    /// The output appeared while the run was writing it; nothing was replaced.
    #[error(
        "{} appeared while this run was writing it (another run or a user created it); it was \
         left untouched and the new result is kept as {}: move it into place yourself, or re-run \
         with --force to replace the output",
        target.display(),
        kept.display()
    )]
    Appeared {
        /// The output that appeared.
        target: PathBuf,
        /// Where the staged result is.
        kept: PathBuf,
    },
    /// The output is not something `--force` may replace.
    #[error(
        "{} is {what}, not {expected}; refusing to replace it even with --force: choose another \
         --out",
        path.display()
    )]
    NotReplaceable {
        /// The output.
        path: PathBuf,
        /// What it is ("a socket", "a symbolic link", …).
        what: &'static str,
        /// What an output of this kind must be.
        expected: &'static str,
    },
    /// The final move failed; nothing was replaced (with `--force`, the old output is in place
    /// again) and the staged result is kept.
    #[error(
        "cannot move the result onto {}: {source}; nothing was replaced and the new result is \
         kept as {}",
        target.display(),
        kept.display()
    )]
    MoveFailed {
        /// The output.
        target: PathBuf,
        /// Where the staged result is.
        kept: PathBuf,
        /// Why the move failed.
        source: io::Error,
    },
    /// An I/O error on a path.
    #[error("{path}: {source}")]
    Io {
        /// The path concerned.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What an output is: a file or a directory (what `--force` may replace).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A regular file.
    File,
    /// A directory.
    Dir,
}

impl Kind {
    fn expected(self) -> &'static str {
        match self {
            Kind::File => "a regular file",
            Kind::Dir => "a directory",
        }
    }
}

/// A temporary path beside `path` (same directory, so that rename is atomic).
pub fn temp_path(path: &Path) -> PathBuf {
    beside(path, ".", ".tmp")
}

/// A temporary path beside `path` that is not hidden, `<name>.tmp-<pid>`: for long writes (MCAP
/// logs) whose progress a user may want to see. [`clean_stale`] knows both forms.
pub fn visible_temp_path(path: &Path) -> PathBuf {
    beside(path, "", ".tmp")
}

/// `<dir>/<prefix><name><suffix>-<pid>`.
fn beside(path: &Path, prefix: &str, suffix: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!("{prefix}{name}{suffix}-{}", std::process::id()))
}

/// What is at `path` (without following a symbolic link), if anything.
fn what_is(path: &Path) -> io::Result<Option<fs::FileType>> {
    match fs::symlink_metadata(path) {
        Ok(m) => Ok(Some(m.file_type())),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    }
}

fn describe(t: fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_socket() {
            return "a socket";
        }
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
    }
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_file() {
        "a regular file"
    } else {
        "a special file"
    }
}

/// Longest file name most file systems take (Linux `NAME_MAX`), bytes.
const NAME_MAX: usize = 255;
/// What the temporary and kept names add to an output's name at most: `.` and `.tmp-` or
/// `.kept-`, then a PID of up to 10 digits.
const NAME_EXTRA: usize = 1 + 6 + 10;

/// Refuses a file name too long for its temporary file (`.NAME.tmp-PID`) before any work, so
/// that the error names the output, not a temporary file the user never asked for.
fn check_name_length(path: &Path) -> Result<(), OutputError> {
    let len = path.file_name().map_or(0, |n| n.as_encoded_bytes().len());
    if len + NAME_EXTRA > NAME_MAX {
        return Err(OutputError::Io {
            path: path.to_path_buf(),
            source: io::Error::new(
                io::ErrorKind::InvalidFilename,
                format!(
                    "the file name is {len} bytes; outputs are written to a temporary file beside \
                     them first, so their names may have at most {} bytes: choose a shorter name",
                    NAME_MAX - NAME_EXTRA
                ),
            ),
        });
    }
    Ok(())
}

/// Refuses an existing output unless `force`, and with `force` an output that is not of
/// `kind` (a device node, a socket, a symbolic link, …).
pub fn check_target(path: &Path, force: bool, kind: Kind) -> Result<(), OutputError> {
    check_name_length(path)?;
    let Some(t) = what_is(path).map_err(io_err(path))? else {
        return Ok(());
    };
    if !force {
        return Err(OutputError::Exists(path.to_path_buf()));
    }
    let ok = match kind {
        Kind::File => t.is_file(),
        Kind::Dir => t.is_dir(),
    };
    if !ok {
        return Err(OutputError::NotReplaceable {
            path: path.to_path_buf(),
            what: describe(t),
            expected: kind.expected(),
        });
    }
    Ok(())
}

/// Refuses an existing output file unless `force` ([`check_target`] for a file), then removes
/// the stale temporary files of `path` ([`clean_stale`]).
pub fn check_absent(path: &Path, force: bool) -> Result<(), OutputError> {
    check_target(path, force, Kind::File)?;
    clean_stale(path);
    Ok(())
}

/// Where `path` resolves to: the canonical path when it exists (symbolic links followed),
/// else its canonical directory joined with its file name; None when not even its directory
/// exists.
fn resolve(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = fs::canonicalize(path) {
        return Some(p);
    }
    let name = path.file_name()?;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let dir = fs::canonicalize(dir.unwrap_or(Path::new("."))).ok()?;
    Some(dir.join(name))
}

/// Whether `a` and `b` name the same file: the same resolved path (`x.mcap`, `./x.mcap`, a
/// symbolic link to it) or, when both exist, the same file (a hard link).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    if let (Ok(ma), Ok(mb)) = (fs::metadata(a), fs::metadata(b)) {
        use std::os::unix::fs::MetadataExt;
        if (ma.dev(), ma.ino()) == (mb.dev(), mb.ino()) {
            return true;
        }
    }
    match (resolve(a), resolve(b)) {
        (Some(ra), Some(rb)) => ra == rb,
        _ => a == b,
    }
}

/// Moves `staged` (a complete file or directory in `target`'s directory) onto `target`.
///
/// Without `force`, nothing is ever replaced: an existing `target` gives
/// [`OutputError::Appeared`] and the staged result is kept (renamed to `NAME.kept-PID` beside
/// `target` when possible; the error names where). With `force`, an existing `target` of
/// `kind` is replaced as a whole (anything else is refused), and a failed move leaves the old
/// one in place ([`OutputError::MoveFailed`], which also names where the result was kept).
pub fn publish(staged: &Path, target: &Path, force: bool, kind: Kind) -> Result<(), OutputError> {
    if !force {
        return match rename_noreplace(staged, target, kind) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Err(OutputError::Appeared {
                target: target.to_path_buf(),
                kept: keep_aside(staged, target, kind),
            }),
            Err(source) => Err(OutputError::MoveFailed {
                target: target.to_path_buf(),
                kept: keep_aside(staged, target, kind),
                source,
            }),
        };
    }
    check_target(target, true, kind)?;
    let replaced = match kind {
        Kind::File => fs::rename(staged, target),
        Kind::Dir => match what_is(target) {
            Ok(None) => rename_noreplace(staged, target, kind),
            Ok(Some(_)) => replace_dir(staged, target),
            Err(e) => Err(e),
        },
    };
    replaced.map_err(|source| OutputError::MoveFailed {
        target: target.to_path_buf(),
        kept: keep_aside(staged, target, kind),
        source,
    })
}

/// Moves a staged result that could not be published to `NAME.kept-PID` beside its target
/// (never replacing anything) and returns where it is; if even that fails it stays where it
/// was.
fn keep_aside(staged: &Path, target: &Path, kind: Kind) -> PathBuf {
    if what_is(staged).ok().flatten().is_none() {
        return staged.to_path_buf();
    }
    let kept = beside(target, "", ".kept");
    match rename_noreplace(staged, &kept, kind) {
        Ok(()) => kept,
        Err(_) => staged.to_path_buf(),
    }
}

/// Whether an error from `renameat2` means "this file system (or kernel) cannot do that".
#[cfg(target_os = "linux")]
fn unsupported(e: &rustix::io::Errno) -> bool {
    use rustix::io::Errno;
    *e == Errno::INVAL || *e == Errno::NOSYS || *e == Errno::NOTSUP || *e == Errno::OPNOTSUPP
}

/// Renames `from` onto `to` only if `to` does not exist (`AlreadyExists` otherwise).
pub fn rename_noreplace(from: &Path, to: &Path, kind: Kind) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, from, CWD, to, RenameFlags::NOREPLACE) {
            Ok(()) => return Ok(()),
            Err(e) if unsupported(&e) => {}
            Err(e) => return Err(e.into()),
        }
    }
    rename_noreplace_portable(from, to, kind)
}

/// [`rename_noreplace`] without `renameat2`: a hard link for a file (fails if `to` exists),
/// an exclusive `mkdir` then a rename over that empty directory for a directory (a rename
/// replaces only an empty directory, so a directory someone filled meanwhile is kept).
fn rename_noreplace_portable(from: &Path, to: &Path, kind: Kind) -> io::Result<()> {
    match kind {
        Kind::File => {
            fs::hard_link(from, to)?;
            fs::remove_file(from)
        }
        Kind::Dir => {
            fs::create_dir(to)?;
            fs::rename(from, to).inspect_err(|_| {
                let _ = fs::remove_dir(to);
            })
        }
    }
}

/// Replaces the directory `target` with `staged` as a whole, then deletes the old one.
fn replace_dir(staged: &Path, target: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, staged, CWD, target, RenameFlags::EXCHANGE) {
            Ok(()) => {
                // `staged` now holds the old directory.
                let _ = fs::remove_dir_all(staged);
                return Ok(());
            }
            Err(e) if unsupported(&e) => {}
            Err(e) => return Err(e.into()),
        }
    }
    replace_by_moving_aside(staged, target)
}

/// [`replace_dir`] without `RENAME_EXCHANGE`: the old directory is moved aside, the new one
/// moved in; if that fails the old one is moved back.
fn replace_by_moving_aside(staged: &Path, target: &Path) -> io::Result<()> {
    let old = beside(target, ".", ".old");
    rename_noreplace(target, &old, Kind::Dir)?;
    match rename_noreplace(staged, target, Kind::Dir) {
        Ok(()) => {
            let _ = fs::remove_dir_all(&old);
            Ok(())
        }
        Err(e) => {
            // Best effort: if this fails too, the old output is at `old`; say so.
            rename_noreplace(&old, target, Kind::Dir).map_err(|_| {
                io::Error::other(format!(
                    "{e}; the old output could not be moved back and is at {}",
                    old.display()
                ))
            })?;
            Err(e)
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename), replacing an existing
/// regular file (never anything else): for files whose directory the caller owns (a staging
/// directory) or that the user asked to replace. [`write_file`] with `force`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_file(path, bytes, true)
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, [`publish`]): without `force`
/// an existing `path` is never replaced.
pub fn write_file(path: &Path, bytes: &[u8], force: bool) -> Result<(), OutputError> {
    let mut staged = StagedFile::new(path, force);
    let written = (|| {
        let mut f = staged.create()?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    written.map_err(io_err(path))?;
    staged.persist()
}

/// A file under construction beside its target, the one way every writer of the workspace
/// stages a file: [`StagedFile::persist`] moves it onto the target with [`publish`] (never
/// replacing anything unless `force`, and then only a regular file). Dropped without
/// persisting — an error, a panic, an early return — it removes itself; a result that could
/// not be moved into place is kept, and the error says where.
#[derive(Debug)]
pub struct StagedFile {
    staged: PathBuf,
    target: PathBuf,
    force: bool,
    done: bool,
    /// The staged file's lock while it is written ([`try_hold`]).
    lock: Option<fs::File>,
}

impl StagedFile {
    /// Stages `target` at [`temp_path`] (hidden, `.NAME.tmp-PID`). Nothing is created yet: write
    /// [`path`](Self::path) (or [`create`](Self::create) it) before persisting.
    pub fn new(target: &Path, force: bool) -> Self {
        Self::at(temp_path(target), target, force)
    }

    /// Stages `target` at [`visible_temp_path`] (`NAME.tmp-PID`).
    pub fn visible(target: &Path, force: bool) -> Self {
        Self::at(visible_temp_path(target), target, force)
    }

    /// Stages `target` at a hidden name unique within the process that ends like the target
    /// (`.NAME.PID-N.tmp.png`), for writers that choose the format from the extension (the
    /// PNG encoder) or that several threads may stage at once.
    pub fn keeping_extension(target: &Path, force: bool) -> Self {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let name = target
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let ext = target
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        let staged = target.with_file_name(format!(".{name}.{}-{n}.tmp{ext}", std::process::id()));
        Self::at(staged, target, force)
    }

    fn at(staged: PathBuf, target: &Path, force: bool) -> Self {
        StagedFile {
            staged,
            target: target.to_path_buf(),
            force,
            done: false,
            lock: None,
        }
    }

    /// Where to write the file.
    pub fn path(&self) -> &Path {
        &self.staged
    }

    /// Where it goes.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Whether [`persist`](Self::persist) may replace a regular file at the target.
    pub fn set_force(&mut self, force: bool) {
        self.force = force;
    }

    /// Creates the staged file for writing. An existing one (another writer of the same target
    /// in this process) is an error, never truncated, and not removed when this is dropped.
    pub fn create(&mut self) -> io::Result<fs::File> {
        let f = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&self.staged)
            .inspect_err(|e| {
                if e.kind() == io::ErrorKind::AlreadyExists {
                    self.done = true;
                }
            })?;
        self.hold(&f)?;
        Ok(f)
    }

    /// Takes the lock of the staged file, which this writer created and opened as `file`, so
    /// that [`clean_stale`] of another run leaves it alone until it is persisted or dropped.
    pub fn hold(&mut self, file: &fs::File) -> io::Result<()> {
        let lock = file.try_clone()?;
        match lock.try_lock() {
            Ok(()) => self.lock = Some(lock),
            Err(fs::TryLockError::WouldBlock) => {
                return Err(io::Error::new(
                    io::ErrorKind::WouldBlock,
                    format!("{} is held by another process", self.staged.display()),
                ));
            }
            // No flock here: never taken for abandoned either (clean_stale cannot lock it).
            Err(fs::TryLockError::Error(_)) => {}
        }
        Ok(())
    }

    /// Moves the complete file onto the target ([`publish`]).
    pub fn persist(mut self) -> Result<(), OutputError> {
        let published = publish(&self.staged, &self.target, self.force, Kind::File);
        // Published, or kept and named in the error: either way not ours to delete.
        self.done = !matches!(
            published,
            Err(OutputError::Io { .. } | OutputError::NotReplaceable { .. })
        );
        published
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if !self.done {
            // Best effort: the file may never have been created.
            let _ = fs::remove_file(&self.staged);
        }
    }
}

/// A result directory under construction; [`StagingDir::commit`] moves it into place.
/// Dropped without commit, it removes itself.
#[derive(Debug)]
pub struct StagingDir {
    staging: PathBuf,
    target: PathBuf,
    force: bool,
    committed: bool,
    /// Left in place when dropped uncommitted: an adopted staging holds a killed run's results.
    keep_on_drop: bool,
    /// The staging directory's lock while the run is alive ([`try_hold`]).
    _lock: Option<fs::File>,
}

impl StagingDir {
    /// Starts a result directory at `target`: refuses an existing one unless `force` (and
    /// anything but a directory even then).
    pub fn new(target: &Path, force: bool) -> Result<Self, OutputError> {
        check_target(target, force, Kind::Dir)?;
        if let Some(parent) = target.parent().filter(|p| !p.as_os_str().is_empty()) {
            fs::create_dir_all(parent).map_err(io_err(parent))?;
        }
        clean_stale(target);
        let staging = temp_path(target);
        if staging.exists() {
            fs::remove_dir_all(&staging).map_err(io_err(&staging))?;
        }
        fs::create_dir(&staging).map_err(io_err(&staging))?;
        let lock = hold_new(&staging).map_err(io_err(&staging))?;
        register_staging(&staging, target);
        Ok(StagingDir {
            staging,
            target: target.to_path_buf(),
            force,
            committed: false,
            keep_on_drop: false,
            _lock: lock,
        })
    }

    /// Takes over `abandoned`, the staging directory of a run that was killed (found by
    /// [`abandoned_staging`], whose lock `lock` is), as this run's staging of `target`: it is
    /// renamed to this process's staging name, its files kept, and left in place (under this
    /// process's name, unlocked once this run ends) if this run does not commit it, since it
    /// holds what the killed run had finished.
    pub fn adopt(
        abandoned: &Path,
        lock: fs::File,
        target: &Path,
        force: bool,
    ) -> Result<Self, OutputError> {
        check_target(target, force, Kind::Dir)?;
        let staging = temp_path(target);
        if staging != abandoned {
            rename_noreplace(abandoned, &staging, Kind::Dir).map_err(io_err(abandoned))?;
        }
        register_staging(&staging, target);
        Ok(StagingDir {
            staging,
            target: target.to_path_buf(),
            force,
            committed: false,
            keep_on_drop: true,
            _lock: Some(lock),
        })
    }

    /// Where to write a file of the result.
    pub fn path(&self, name: &str) -> PathBuf {
        self.staging.join(name)
    }

    /// The staging directory itself.
    pub fn dir(&self) -> &Path {
        &self.staging
    }

    /// The final directory.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Moves the complete result into place ([`publish`]: replacing an existing directory
    /// only when forced). When it cannot, the result is kept and the error says where.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let published = publish(&self.staging, &self.target, self.force, Kind::Dir);
        unregister_staging(&self.staging);
        // Published, or kept and named in the error: either way not ours to delete.
        self.committed = !matches!(
            published,
            Err(OutputError::Io { .. } | OutputError::NotReplaceable { .. })
        );
        published.map(|()| self.target.clone())
    }
}

impl Drop for StagingDir {
    fn drop(&mut self) {
        if !self.committed && !self.keep_on_drop {
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}
