//! `grp train` in a terminal: the built binary runs on a pseudo-terminal (so its progress bars
//! are drawn), and what it writes is replayed on a small model of a terminal screen (cursor
//! movement and line clearing, the control sequences progress bars use). The final screen must
//! hold the summary lines, each progress bar exactly once, and, after Ctrl-C, bars that stopped
//! at the episode counts the interruption message gives.

mod common;

use std::io::Read as _;
use std::os::fd::OwnedFd;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use common::{SMALL_CONFIG, grp_bin, s};
use rustix::pty::{OpenptFlags, grantpt, openpt, ptsname, unlockpt};
use rustix::termios::{Winsize, tcsetwinsize};

/// Columns of the pseudo-terminal (and of the screen model).
const WIDTH: usize = 160;

/// A child process on a pseudo-terminal (its stdin, stdout and stderr), and everything it
/// wrote there, collected by a thread.
struct OnPty {
    child: Child,
    output: Arc<Mutex<Vec<u8>>>,
    reader: JoinHandle<()>,
}

fn spawn_on_pty(dir: &Path, args: &[&str]) -> OnPty {
    let master = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY).expect("open a pty");
    grantpt(&master).expect("grantpt");
    unlockpt(&master).expect("unlockpt");
    tcsetwinsize(
        &master,
        Winsize {
            ws_row: 50,
            ws_col: WIDTH as u16,
            ws_xpixel: 0,
            ws_ypixel: 0,
        },
    )
    .expect("set the pty's size");
    let name = ptsname(&master, Vec::new()).expect("ptsname");
    let slave: OwnedFd = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(name.to_str().expect("utf-8 pty name"))
        .expect("open the pty's slave")
        .into();
    let mut cmd = Command::new(grp_bin());
    cmd.args(args)
        .current_dir(dir)
        .env("TERM", "xterm")
        .env_remove("NO_COLOR")
        .stdin(Stdio::from(slave.try_clone().unwrap()))
        .stdout(Stdio::from(slave.try_clone().unwrap()))
        .stderr(Stdio::from(slave));
    let child = cmd.spawn().expect("start grp");
    // The parent's copies of the slave must be closed, or reading the master never ends.
    drop(cmd);
    let output = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&output);
    let mut master = std::fs::File::from(master);
    let reader = std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        // Once the child and every copy of the slave are gone, read fails (EIO) or gives 0.
        while let Ok(n @ 1..) = master.read(&mut buf) {
            sink.lock().unwrap().extend_from_slice(&buf[..n]);
        }
    });
    OnPty {
        child,
        output,
        reader,
    }
}

impl OnPty {
    fn screen(&self) -> Vec<String> {
        render(&String::from_utf8_lossy(&self.output.lock().unwrap()))
    }

    /// Waits (at most 180 s) for the exit; the exit code and the final screen.
    fn finish(mut self) -> (Option<i32>, Vec<String>) {
        let started = Instant::now();
        let status = loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                break st;
            }
            if started.elapsed() > Duration::from_secs(180) {
                let _ = self.child.kill();
                panic!(
                    "grp did not exit within 180 s:\n{}",
                    self.screen().join("\n")
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let screen = || render(&String::from_utf8_lossy(&self.output.lock().unwrap()));
        self.reader.join().unwrap();
        (status.code(), screen())
    }
}

/// The screen (rows, trailing blanks trimmed) after `text` was written to an empty terminal
/// [`WIDTH`] columns wide, of unbounded height: printable characters (a character after the
/// last column goes to the start of the next row, as with a terminal's automatic wrap, which
/// progress bars rely on: they pad their last line to the full width), `\r`, `\n`, and the CSI
/// sequences `A` (up), `B`
/// (down), `C` (right), `D` (left), `G` (column), `K` (erase in line), `J` (erase below);
/// others (colours, cursor visibility) change nothing on the screen.
fn render(text: &str) -> Vec<String> {
    let mut rows: Vec<Vec<char>> = vec![Vec::new()];
    let (mut row, mut col) = (0usize, 0usize);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\r' => col = 0,
            '\n' => {
                row += 1;
                col = 0;
            }
            '\x1b' if chars.peek() == Some(&'[') => {
                chars.next();
                let mut params = String::new();
                let mut fin = ' ';
                for p in chars.by_ref() {
                    if ('@'..='~').contains(&p) {
                        fin = p;
                        break;
                    }
                    params.push(p);
                }
                let n = params.parse::<usize>().ok();
                match fin {
                    'A' => row = row.saturating_sub(n.unwrap_or(1).max(1)),
                    'B' => row += n.unwrap_or(1).max(1),
                    'C' => col += n.unwrap_or(1).max(1),
                    'D' => col = col.saturating_sub(n.unwrap_or(1).max(1)),
                    'G' => col = n.unwrap_or(1).max(1) - 1,
                    'K' | 'J' => {
                        if rows.len() <= row {
                            rows.resize(row + 1, Vec::new());
                        }
                        let line = &mut rows[row];
                        match n.unwrap_or(0) {
                            0 => line.truncate(col),
                            1 => line.iter_mut().take(col + 1).for_each(|x| *x = ' '),
                            _ => line.clear(),
                        }
                        if fin == 'J' && n.unwrap_or(0) == 0 {
                            rows.truncate(row + 1);
                        }
                    }
                    _ => {}
                }
            }
            '\x1b' => {
                chars.next();
            }
            c if c.is_control() => {}
            c => {
                if col >= WIDTH {
                    row += 1;
                    col = 0;
                }
                if rows.len() <= row {
                    rows.resize(row + 1, Vec::new());
                }
                let line = &mut rows[row];
                if line.len() <= col {
                    line.resize(col + 1, ' ');
                }
                line[col] = c;
                col += 1;
            }
        }
    }
    let mut out: Vec<String> = rows
        .into_iter()
        .map(|l| l.into_iter().collect::<String>().trim_end().to_string())
        .collect();
    while out.last().is_some_and(String::is_empty) {
        out.pop();
    }
    out
}

fn count(screen: &[String], part: &str) -> usize {
    screen.iter().filter(|l| l.contains(part)).count()
}

/// `pos/len` of the bar with `prefix` on the screen (the first line that has it); None when
/// there is none or it is not drawn completely yet.
fn try_bar_counts(screen: &[String], prefix: &str) -> Option<(u64, u64)> {
    let line = screen.iter().find(|l| l.contains(&format!("{prefix} [")))?;
    let after = &line[line.find("] ")? + 2..];
    let (a, b) = after.split_whitespace().next()?.split_once('/')?;
    Some((a.parse().ok()?, b.parse().ok()?))
}

/// `pos/len` of the bar with `prefix` on the final screen.
fn bar_counts(screen: &[String], prefix: &str) -> (u64, u64) {
    try_bar_counts(screen, prefix)
        .unwrap_or_else(|| panic!("no complete {prefix} bar:\n{}", screen.join("\n")))
}

#[test]
fn the_screen_model_follows_cursor_movement_and_erasing() {
    // A bar drawn, redrawn in place, and a line printed above it after clearing it.
    let text = "a [=> ] 1/2\r\n\x1b[1A\r\x1b[2Ka [==] 2/2\r\nsummary\r\n";
    assert_eq!(render(text), ["a [==] 2/2", "summary"]);
    // Moving up over printed lines and erasing them makes them vanish (what the bug did).
    let text = "bar 3/3\r\nline 1\r\nline 2\r\n\x1b[2A\r\x1b[Jbar 3/3\r\nnew 1/1\r\n";
    assert_eq!(render(text), ["bar 3/3", "bar 3/3", "new 1/1"]);
    assert_eq!(render("\x1b[1mbold\x1b[0m x"), ["bold x"]);
    // A full row wraps at the next character, not at the end of the row.
    let full = "x".repeat(WIDTH);
    assert_eq!(render(&format!("{full}\r\nnext")), [full.as_str(), "next"]);
    assert_eq!(render(&format!("{full}next")), [full.as_str(), "next"]);
}

/// `grp train --config` (a file holding `config`) on a pseudo-terminal, in a temp dir: the dir
/// and the final screen; the run must succeed.
fn train_on_pty(config: &str) -> (tempfile::TempDir, Vec<String>) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("config.toml");
    std::fs::write(&cfg, config).unwrap();
    let out = tmp.path().join("run");
    let run = spawn_on_pty(
        tmp.path(),
        &["train", "--config", s(&cfg), "--out", s(&out)],
    );
    let (code, screen) = run.finish();
    assert_eq!(code, Some(0), "{}", screen.join("\n"));
    (tmp, screen)
}

#[test]
fn train_in_a_terminal_keeps_its_summary_lines_and_draws_each_bar_once() {
    let (tmp, screen) = train_on_pty(SMALL_CONFIG);
    let text = screen.join("\n");
    for part in [
        "trained hip and knee on",
        "torque fit of the final models",
        "imitation: gap",
        "wrote ",
    ] {
        assert_eq!(
            count(&screen, part),
            1,
            "{part:?} not once on the screen:\n{text}"
        );
    }
    for prefix in [
        "demonstrations",
        "hip episodes",
        "knee episodes",
        "evaluation",
    ] {
        assert_eq!(
            count(&screen, &format!("{prefix} [")),
            1,
            "the {prefix} bar is not on the screen exactly once:\n{text}"
        );
    }
    // The bars of the training stay above its summary, the evaluation's bar below it.
    let at = |part: &str| screen.iter().position(|l| l.contains(part)).unwrap();
    assert!(at("knee episodes [") < at("trained hip and knee"), "{text}");
    assert!(
        at("torque fit of the final models") < at("evaluation ["),
        "{text}"
    );
    assert!(at("evaluation [") < at("imitation: gap"), "{text}");
    assert_eq!(bar_counts(&screen, "hip episodes"), (3, 3));
    assert_eq!(bar_counts(&screen, "knee episodes"), (3, 3));
    // Three episodes, no segmentation round yet: the segment RMSE of each joint.
    assert!(count(&screen, "segment RMSE") >= 2, "{text}");
    assert_fits_80_columns(&screen, tmp.path());
}

/// Every line of the screen fits 80 columns (issue 32: bar lines of 102–140 columns and table
/// rows of 88 wrapped in an 80-column terminal), but those that name a file (whose path is as
/// long as it is).
fn assert_fits_80_columns(screen: &[String], dir: &Path) {
    let dir = dir.to_str().expect("a UTF-8 temporary directory");
    for line in screen.iter().filter(|l| !l.contains(dir)) {
        assert!(
            line.chars().count() <= 80,
            "{} columns:\n{line}\nin\n{}",
            line.chars().count(),
            screen.join("\n")
        );
    }
}

/// A training that runs every stage in seconds: 120 episodes segmented every 20, three rounds,
/// short split refits, so that the merge, the split, the calibration and the switch choice all
/// run (each retires, splits or changes something at seed 5).
const STAGED_CONFIG: &str = "\
seed = 5

[scenario]
train_swings = 6
test_swings = 4

[hip]
layers = 4
episodes = 120
segment_every = 20
segment_rounds = 3
split_refit_episodes = 50

[knee]
layers = 4
episodes = 120
segment_every = 20
segment_rounds = 3
split_refit_episodes = 50
";

#[test]
fn every_stage_of_train_has_a_bar_that_ends_and_every_line_fits_80_columns() {
    let (tmp, screen) = train_on_pty(STAGED_CONFIG);
    let text = screen.join("\n");
    // Each stage's bar (or spinner) once, in the order the stages ran, each at its end.
    let at = |part: &str| {
        let found: Vec<usize> = (0..screen.len())
            .filter(|&i| screen[i].contains(part))
            .collect();
        assert_eq!(found.len(), 1, "{part:?} not once on the screen:\n{text}");
        found[0]
    };
    let order = [
        "demonstrations [",
        "segmentation [",
        "hip episodes [",
        "knee episodes [",
        "merge ",
        "split [",
        "calibration ",
        "switch choice [",
        "trained hip and knee",
        "evaluation [",
    ];
    for w in order.windows(2) {
        assert!(at(w[0]) < at(w[1]), "{:?} before {:?}:\n{text}", w[0], w[1]);
    }
    assert_eq!(bar_counts(&screen, "segmentation"), (3, 3), "{text}");
    assert_eq!(bar_counts(&screen, "hip episodes"), (120, 120), "{text}");
    let (done, work) = bar_counts(&screen, "split");
    assert_eq!(done, work, "{text}");
    let (done, work) = bar_counts(&screen, "switch choice");
    assert_eq!(done, work, "{text}");
    for part in [
        "retired ",
        "made ",
        "changed ",
        "re-chose ",
        "live in each joint",
    ] {
        assert!(count(&screen, part) >= 1, "no {part:?}:\n{text}");
    }
    // No estimate of hours or days after the stages that paused the episodes.
    assert!(!text.contains("eta ") || !text.contains("h)"), "{text}");
    assert_fits_80_columns(&screen, tmp.path());
}

#[test]
fn ctrl_c_in_a_terminal_leaves_the_bars_at_the_counts_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("long.toml");
    std::fs::write(
        &cfg,
        "[scenario]\ntrain_swings = 6\ntest_swings = 4\n[hip]\nlayers = 3\nepisodes = 1000000\n[knee]\nlayers = 3\nepisodes = 1000000\n",
    )
    .unwrap();
    let out = tmp.path().join("run");
    let run = spawn_on_pty(
        tmp.path(),
        &["train", "--config", s(&cfg), "--out", s(&out)],
    );
    // Wait until both learners have drawn a few episodes.
    let started = Instant::now();
    loop {
        let screen = run.screen();
        let drawn = |p: &str| try_bar_counts(&screen, p).is_some_and(|(pos, _)| pos >= 3);
        if drawn("hip episodes") && drawn("knee episodes") {
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(90),
            "no progress after 90 s:\n{}",
            screen.join("\n")
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let st = Command::new("kill")
        .args(["-INT", &run.child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(st.success());
    let (code, screen) = run.finish();
    let text = screen.join("\n");
    assert_eq!(code, Some(130), "{text}");
    // "interrupted: kept the models as trained so far (hip A of B episodes, knee C of D episodes)"
    let flat = text.replace('\n', "");
    let msg = &flat[flat.find("interrupted:").expect("no interruption message")..];
    let said = |joint: &str| -> (u64, u64) {
        let from = msg
            .find(&format!("{joint} "))
            .unwrap_or_else(|| panic!("no {joint} count in the message:\n{text}"));
        let words: Vec<&str> = msg[from..].split_whitespace().skip(1).take(3).collect();
        (words[0].parse().unwrap(), words[2].parse().unwrap())
    };
    let (hip, knee) = (said("hip"), said("knee"));
    assert!(hip.0 < hip.1 && knee.0 < knee.1, "{text}");
    assert_eq!(bar_counts(&screen, "hip episodes"), hip, "{text}");
    assert_eq!(bar_counts(&screen, "knee episodes"), knee, "{text}");
    for part in [
        "hip episodes [",
        "knee episodes [",
        "interrupt: stopping after the current episode",
        "trained hip and knee",
    ] {
        assert_eq!(
            count(&screen, part),
            1,
            "{part:?} not once on the screen:\n{text}"
        );
    }
}

/// `grp sweep`'s bar says how many cells run while they run (issue 32: "0/6 done, 0 running"
/// stood for 61 s while two cells ran), shows the elapsed time and no estimate, and ends at
/// every cell done.
#[test]
fn the_sweep_bar_shows_its_running_cells_and_ends_with_all_done() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("small.toml");
    std::fs::write(&cfg, SMALL_CONFIG).unwrap();
    let out = tmp.path().join("sweep");
    let run = spawn_on_pty(
        tmp.path(),
        &[
            "sweep",
            "--config",
            s(&cfg),
            "--set",
            "seed=1,2,3",
            "--threads",
            "2",
            "--out",
            s(&out),
        ],
    );
    // While the cells run, the bar says so.
    let started = Instant::now();
    let mut saw_running = false;
    while started.elapsed() < Duration::from_secs(60) {
        let screen = run.screen();
        if screen.iter().any(|l| {
            l.contains("cells [") && (l.contains(" 1 running") || l.contains(" 2 running"))
        }) {
            saw_running = true;
            break;
        }
        if screen.iter().any(|l| l.starts_with("swept ")) {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let (code, screen) = run.finish();
    let text = screen.join("\n");
    assert_eq!(code, Some(0), "{text}");
    assert!(saw_running, "the bar never showed a running cell:\n{text}");
    assert_eq!(count(&screen, "cells ["), 1, "{text}");
    assert_eq!(bar_counts(&screen, "cells"), (3, 3), "{text}");
    let bar = screen.iter().find(|l| l.contains("cells [")).unwrap();
    assert!(
        bar.contains("done, 0 running") && !bar.contains("eta"),
        "{bar}"
    );
    assert_fits_80_columns(&screen, tmp.path());
}
