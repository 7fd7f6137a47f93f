//! Progress bars on stderr, only when stderr is a terminal and `--quiet` is not given.
//!
//! Bars are drawn in blocks: a block is redrawn in place (the cursor moves up over it), so
//! nothing may be written to the terminal below a block while one of its bars still runs. Two
//! rules keep the screen right:
//!
//! - a line for stdout printed while bars run goes through [`Progress::println`], which clears
//!   the block, prints the line and redraws the block below it;
//! - once every bar of a block has finished, the block stays on the screen as it is and is
//!   never redrawn: the next [`Progress::bar`] starts a new block below whatever was printed
//!   since (before, a later bar joined the old block, whose redraw moved up over the lines
//!   printed in between: they vanished and the block appeared twice).
//!
//! Bars keep their position when they finish early ([`ProgressFinish::Abandon`], also when a
//! bar is dropped on an error path): an interrupted run shows where it stopped, not `len/len`.

use std::io::IsTerminal;
use std::sync::Mutex;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressFinish, ProgressStyle};

/// The bars of one block and the block's handle.
#[derive(Clone)]
struct Block {
    multi: MultiProgress,
    bars: Vec<ProgressBar>,
}

impl Block {
    fn running(&self) -> bool {
        self.bars.iter().any(|b| !b.is_finished())
    }
}

/// The block of the last bar made, for [`eprintln_above`] (the signal handler has no
/// [`Progress`] to hand).
static CURRENT: Mutex<Option<Block>> = Mutex::new(None);

/// Prints `msg` on stderr above the bars that still run (which are redrawn below it), or
/// directly when none runs; `msg` starts on a new line when no bar runs (after a `^C` echo).
pub fn eprintln_above(msg: &str) {
    let current = CURRENT.lock().unwrap_or_else(|e| e.into_inner());
    match current.as_ref().filter(|b| b.running()) {
        Some(b) => b.multi.suspend(|| eprintln!("{msg}")),
        None => eprintln!("\n{msg}"),
    }
}

/// A set of progress bars, or nothing.
pub struct Progress {
    show: bool,
    block: Mutex<Option<Block>>,
}

impl Progress {
    /// Bars on stderr unless `quiet` or stderr is not a terminal.
    pub fn new(quiet: bool) -> Self {
        Self::with_bars(!quiet && std::io::stderr().is_terminal())
    }

    fn with_bars(show: bool) -> Self {
        Progress {
            show,
            block: Mutex::new(None),
        }
    }

    /// A bar of `len` steps with a prefix; hidden when progress is off. It joins the current
    /// block while one of that block's bars runs, else it starts a new block.
    pub fn bar(&self, prefix: &str, len: u64) -> ProgressBar {
        if !self.show {
            return ProgressBar::hidden();
        }
        let mut block = self.block.lock().unwrap_or_else(|e| e.into_inner());
        if !block.as_ref().is_some_and(Block::running) {
            *block = Some(Block {
                multi: MultiProgress::with_draw_target(ProgressDrawTarget::stderr()),
                bars: Vec::new(),
            });
        }
        let block = block.as_mut().expect("a block was just made");
        let bar = block.multi.add(
            ProgressBar::new(len)
                .with_finish(ProgressFinish::Abandon)
                .with_style(
                    ProgressStyle::with_template(
                        "{prefix:>14.bold} [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                )
                .with_prefix(prefix.to_string()),
        );
        block.bars.push(bar.clone());
        *CURRENT.lock().unwrap_or_else(|e| e.into_inner()) = Some(block.clone());
        bar
    }

    /// Prints `line` on stdout, above the bars that still run (which are redrawn below it).
    pub fn println(&self, line: impl std::fmt::Display) {
        let block = self.block.lock().unwrap_or_else(|e| e.into_inner());
        match block.as_ref().filter(|b| b.running()) {
            Some(b) => b.multi.suspend(|| super::outln!("{line}")),
            None => super::outln!("{line}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bar_after_a_finished_block_starts_a_new_block() {
        let p = Progress::with_bars(true);
        let count = || p.block.lock().unwrap().as_ref().unwrap().bars.len();
        let a = p.bar("a", 2);
        let b = p.bar("b", 2);
        assert_eq!(count(), 2);
        a.finish();
        // b still runs: a new bar joins the block.
        let c = p.bar("c", 1);
        assert_eq!(count(), 3);
        b.abandon();
        c.finish();
        let _d = p.bar("d", 1);
        assert_eq!(count(), 1);
    }

    #[test]
    fn an_abandoned_bar_keeps_its_position() {
        let p = Progress::with_bars(true);
        let a = p.bar("a", 10);
        a.set_position(4);
        a.abandon();
        assert_eq!(a.position(), 4);
        assert!(a.is_finished());
    }

    #[test]
    fn no_bars_when_off() {
        let p = Progress::with_bars(false);
        assert!(p.bar("a", 3).is_hidden());
        assert!(p.block.lock().unwrap().is_none());
    }
}
