//! [`BackgroundLog`]: a [`LogWriter`] on a thread of its own, so that compressing and
//! writing one batch of swings overlaps with simulating and encoding the next.

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use super::*;

/// A [`LogWriter`] fed through a bounded queue by the thread that encodes the swings.
///
/// The writer thread takes [`SwingEncoder`]s in the order they were sent and writes them with
/// [`LogWriter::write_encoded`], so the file is the one a [`LogWriter`] fed the same encoders
/// on the calling thread would write, byte for byte, whatever the thread count. At most
/// `capacity` encoders wait in the queue ([`write`](Self::write) blocks while it is full): the
/// memory held is bounded by `capacity` times the largest encoder. The first write error stops
/// the thread; the next [`write`](Self::write) or [`finish`](Self::finish) returns it. Dropped
/// without `finish`, the queue is closed, the thread joined, and the temporary file removed
/// (as for a dropped [`LogWriter`]).
pub struct BackgroundLog {
    path: PathBuf,
    queue: Option<SyncSender<SwingEncoder>>,
    thread: Option<JoinHandle<Result<LogWriter, LogError>>>,
}

impl std::fmt::Debug for BackgroundLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BackgroundLog")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

fn drain(mut log: LogWriter, queue: Receiver<SwingEncoder>) -> Result<LogWriter, LogError> {
    for enc in queue {
        log.write_encoded(&enc)?;
    }
    Ok(log)
}

impl BackgroundLog {
    /// Moves `log` onto a new thread that writes what [`write`](Self::write) queues; at most
    /// `capacity` (≥ 1) encoders wait at once.
    pub fn spawn(log: LogWriter, capacity: usize) -> Result<BackgroundLog, LogError> {
        let path = log.path().to_owned();
        let (queue, rx) = sync_channel(capacity.max(1));
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || drain(log, rx))
            .map_err(|source| LogError::Io {
                action: "start the writer thread of",
                path: path.clone(),
                source,
            })?;
        Ok(BackgroundLog {
            path,
            queue: Some(queue),
            thread: Some(thread),
        })
    }

    /// The final path of the log.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queues an encoder's messages for writing after those queued before; blocks while the
    /// queue is full. Returns the writer thread's error if it has stopped.
    pub fn write(&mut self, enc: SwingEncoder) -> Result<(), LogError> {
        let sent = match &self.queue {
            Some(q) => q.send(enc).is_ok(),
            None => false,
        };
        if sent {
            return Ok(());
        }
        // The thread stopped: it returns the error that stopped it.
        self.queue = None;
        match self.join()? {
            Err(e) => Err(e),
            Ok(_) => Err(self.stopped()),
        }
    }

    fn stopped(&self) -> LogError {
        LogError::Mcap {
            path: self.path.clone(),
            source: mcap::McapError::AttemptedWriteAfterFailure,
        }
    }

    /// Waits for the writer thread; `Err` if it is gone or panicked.
    fn join(&mut self) -> Result<Result<LogWriter, LogError>, LogError> {
        let thread = self.thread.take().ok_or_else(|| self.stopped())?;
        thread.join().map_err(|_| LogError::Invalid {
            channel: "(all)",
            problem: format!(
                "the thread writing {} panicked; the log is incomplete and was removed",
                self.path.display()
            ),
        })
    }

    /// Writes everything queued, then completes the file as [`LogWriter::finish`] does.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.queue = None;
        let log = self.join()??;
        log.finish()
    }
}

impl Drop for BackgroundLog {
    fn drop(&mut self) {
        // Closing the queue ends the thread; its LogWriter, dropped unfinished, removes the
        // temporary file.
        self.queue = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
