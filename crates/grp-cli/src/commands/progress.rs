//! Progress on stderr: bars when stderr is a terminal, a line per stage (when it starts, when
//! it ends, and at most every 10 s while it runs) when it is not, nothing with `--quiet`. Every
//! bar line fits 80 columns (`tests/tests/terminal.rs` checks it).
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
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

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

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Bars redrawn in place (stderr is a terminal).
    Bars,
    /// A line on stderr when a bar starts, when it ends, and at most every [`LINE_EVERY`]
    /// while it runs (stderr is not a terminal: a log, CI, a pipe).
    Lines,
    /// Nothing (`--quiet`).
    Off,
}

/// The longest a running bar stays silent in [`Mode::Lines`] when it is updated.
const LINE_EVERY: Duration = Duration::from_secs(10);

/// The width of a bar's prefix column: the longest stage name, `demonstrations`.
pub const PREFIX_WIDTH: usize = 14;

/// The template of a bar of known length: prefix, bar, count, time and estimate, message.
/// With a message of at most 23 columns it fits 80 columns (counts up to `9999/9999`, times of
/// up to 3 characters: `tests::the_widest_bar_line_fits_80_columns`).
const BAR_TEMPLATE: &str = "{prefix:>14.bold} [{bar:14}] {pos}/{len} ({elapsed}, eta {eta}) {msg}";

/// The template of a bar whose steps are too few or too uneven for an estimate (a sweep's
/// cells), redrawn every 200 ms.
const SLOW_TEMPLATE: &str = "{prefix:>14.bold} [{bar:14}] {pos}/{len} ({elapsed}) {msg}";

/// The template of a spinner (a stage whose work is not known in advance).
const SPINNER_TEMPLATE: &str = "{prefix:>14.bold} {spinner} ({elapsed}) {msg}";

/// How often a spinner (and a bar that asks for it) is redrawn while nothing else happens.
const TICK: Duration = Duration::from_millis(200);

/// A set of progress bars, progress lines, or nothing.
pub struct Progress {
    mode: Mode,
    block: Mutex<Option<Block>>,
}

impl Progress {
    /// Bars on stderr when it is a terminal, lines when it is not, nothing when `quiet`.
    pub fn new(quiet: bool) -> Self {
        Self::with_mode(if quiet {
            Mode::Off
        } else if std::io::stderr().is_terminal() {
            Mode::Bars
        } else {
            Mode::Lines
        })
    }

    fn with_mode(mode: Mode) -> Self {
        Progress {
            mode,
            block: Mutex::new(None),
        }
    }

    /// A bar of `len` steps with a prefix (right-aligned in [`PREFIX_WIDTH`] columns; a longer
    /// one, e.g. `grp reproduce`'s `per_step/knee-3`, widens its line). In a terminal it joins
    /// the current block while one of that block's bars runs, else it starts a new block;
    /// without one it prints its first line.
    pub fn bar(&self, prefix: &str, len: u64) -> Bar {
        self.make(prefix, Some(len), BAR_TEMPLATE, "")
    }

    /// [`Progress::bar`] with a first message.
    pub fn bar_with(&self, prefix: &str, len: u64, msg: &str) -> Bar {
        self.make(prefix, Some(len), BAR_TEMPLATE, msg)
    }

    /// A bar of `len` slow, uneven steps: no time estimate, redrawn every 200 ms (its elapsed
    /// time moves while no step ends).
    pub fn slow_bar(&self, prefix: &str, len: u64) -> Bar {
        let bar = self.make(prefix, Some(len), SLOW_TEMPLATE, "");
        bar.tick_steadily();
        bar
    }

    /// A spinner: a stage whose amount of work is not known, redrawn every 200 ms.
    pub fn spinner(&self, prefix: &str, msg: &str) -> Bar {
        self.make(prefix, None, SPINNER_TEMPLATE, msg)
    }

    fn make(&self, prefix: &str, len: Option<u64>, template: &str, msg: &str) -> Bar {
        let hidden = || {
            let b = ProgressBar::hidden().with_message(msg.to_string());
            if let Some(len) = len {
                b.set_length(len);
            }
            b
        };
        match self.mode {
            Mode::Off => Bar {
                bar: hidden(),
                lines: None,
            },
            Mode::Lines => {
                let bar = hidden().with_prefix(prefix.to_string());
                let lines = Arc::new(Mutex::new(Lines {
                    last: Instant::now(),
                    ended: false,
                }));
                let b = Bar {
                    bar,
                    lines: Some(lines),
                };
                b.print_line(false);
                b
            }
            Mode::Bars => {
                let mut block = self.block.lock().unwrap_or_else(|e| e.into_inner());
                if !block.as_ref().is_some_and(Block::running) {
                    *block = Some(Block {
                        multi: MultiProgress::with_draw_target(ProgressDrawTarget::stderr()),
                        bars: Vec::new(),
                    });
                }
                let block = block.as_mut().expect("a block was just made");
                let bar = match len {
                    Some(len) => ProgressBar::new(len),
                    None => ProgressBar::new_spinner(),
                };
                let bar = block.multi.add(
                    bar.with_finish(ProgressFinish::Abandon)
                        .with_style(
                            ProgressStyle::with_template(template)
                                .expect("valid template")
                                .progress_chars("=> ")
                                // A spinner that has ended shows `=`, as a full bar.
                                .tick_chars("⠁⠂⠄⡀⢀⠠⠐⠈="),
                        )
                        .with_prefix(prefix.to_string())
                        .with_message(msg.to_string()),
                );
                if len.is_none() {
                    bar.enable_steady_tick(TICK);
                }
                block.bars.push(bar.clone());
                *CURRENT.lock().unwrap_or_else(|e| e.into_inner()) = Some(block.clone());
                Bar { bar, lines: None }
            }
        }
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

/// What a bar of [`Mode::Lines`] remembers of the lines it printed.
struct Lines {
    last: Instant,
    ended: bool,
}

/// One progress bar or spinner: drawn in a terminal, a few lines on stderr otherwise, or
/// nothing.
#[derive(Clone)]
pub struct Bar {
    bar: ProgressBar,
    lines: Option<Arc<Mutex<Lines>>>,
}

impl Bar {
    /// Sets the position.
    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
        self.line_if_due();
    }

    /// Advances the position by `by`.
    pub fn inc(&self, by: u64) {
        self.bar.inc(by);
        self.line_if_due();
    }

    /// Sets the position and the message together (one line for both without a terminal).
    pub fn set(&self, pos: u64, msg: impl Into<std::borrow::Cow<'static, str>>) {
        self.bar.set_message(msg);
        self.bar.set_position(pos);
        self.line_if_due();
    }

    /// Sets the message shown after the counts (at most 23 columns to fit 80).
    pub fn set_message(&self, msg: impl Into<std::borrow::Cow<'static, str>>) {
        self.bar.set_message(msg);
        self.line_if_due();
    }

    /// Starts the estimate of the time left afresh (after a pause in which the bar did not
    /// move, which would otherwise make it absurd).
    pub fn reset_eta(&self) {
        self.bar.reset_eta();
    }

    /// Redraws the bar every 200 ms even when nothing changes (the elapsed time moves).
    pub fn tick_steadily(&self) {
        if !self.bar.is_hidden() {
            self.bar.enable_steady_tick(TICK);
        }
    }

    /// The position.
    pub fn position(&self) -> u64 {
        self.bar.position()
    }

    /// The length (`None` for a spinner).
    pub fn length(&self) -> Option<u64> {
        self.bar.length()
    }

    /// Whether nothing is drawn (no terminal, or `--quiet`).
    #[cfg(test)]
    pub fn is_hidden(&self) -> bool {
        self.bar.is_hidden()
    }

    /// Whether the bar has ended.
    #[cfg(test)]
    pub fn is_finished(&self) -> bool {
        self.bar.is_finished()
    }

    /// Ends the bar at its full length.
    pub fn finish(&self) {
        if let Some(len) = self.bar.length() {
            self.bar.set_position(len);
        }
        self.end(true);
    }

    /// Ends the bar where it is (an interrupted or failed stage shows where it stopped).
    pub fn abandon(&self) {
        self.end(false);
    }

    fn end(&self, full: bool) {
        if full {
            self.bar.finish();
        } else {
            self.bar.abandon();
        }
        if let Some(lines) = &self.lines {
            let mut l = lines.lock().unwrap_or_else(|e| e.into_inner());
            if !l.ended {
                l.ended = true;
                drop(l);
                self.print_line(true);
            }
        }
    }

    fn line_if_due(&self) {
        let Some(lines) = &self.lines else { return };
        let mut l = lines.lock().unwrap_or_else(|e| e.into_inner());
        if l.ended || l.last.elapsed() < LINE_EVERY {
            return;
        }
        l.last = Instant::now();
        drop(l);
        self.print_line(true);
    }

    /// The line of [`Mode::Lines`]: `prefix pos/len message (t s)` (a spinner: without the
    /// counts; the first line: without the time).
    fn print_line(&self, timed: bool) {
        let mut line = format!("{:>PREFIX_WIDTH$}", self.bar.prefix());
        if let Some(len) = self.bar.length() {
            line += &format!(" {}/{len}", self.bar.position());
        } else if !timed {
            line += " started";
        }
        let msg = self.bar.message();
        if !msg.is_empty() {
            line += &format!(" {msg}");
        }
        if timed {
            line += &format!(" ({:.1} s)", self.bar.elapsed().as_secs_f64());
        }
        super::eoutln!("{line}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bar_after_a_finished_block_starts_a_new_block() {
        let p = Progress::with_mode(Mode::Bars);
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
        let p = Progress::with_mode(Mode::Bars);
        let a = p.bar("a", 10);
        a.set_position(4);
        a.abandon();
        assert_eq!(a.position(), 4);
        assert!(a.is_finished());
    }

    #[test]
    fn no_bars_when_off_or_without_a_terminal() {
        for mode in [Mode::Off, Mode::Lines] {
            let p = Progress::with_mode(mode);
            let a = p.bar("a", 3);
            assert!(a.is_hidden());
            a.inc(2);
            assert_eq!(a.position(), 2);
            a.finish();
            assert_eq!(a.position(), 3);
            assert!(p.block.lock().unwrap().is_none());
        }
    }

    /// The widest message [`BAR_TEMPLATE`] has room for in 80 columns.
    const MESSAGE_WIDTH: usize = 23;

    #[test]
    fn the_widest_bar_line_fits_80_columns() {
        // The fixed part of BAR_TEMPLATE at its widest (four-digit counts, three-character
        // times) and a message of MESSAGE_WIDTH columns.
        assert!(BAR_TEMPLATE.contains("{bar:14}") && BAR_TEMPLATE.starts_with("{prefix:>14"));
        let line = format!(
            "{:>14} [{}] {}/{} ({}, eta {}) {}",
            "demonstrations",
            "=".repeat(14),
            9999,
            9999,
            "59m",
            "59m",
            "x".repeat(MESSAGE_WIDTH)
        );
        assert_eq!(line.chars().count(), 80, "{line}");
    }
}
