//! Writes a synthetic MCAP log over every channel (made-up motion, not a simulation), checks it
//! with `inspect`, and prints one summary line. For trying Foxglove's panels and for the
//! Python checker (`tests/python/mcap_check.py`).
//!
//! ```text
//! cargo run -p grp-jobs --example mcap_sample -- OUT.mcap [SWINGS=2] [STEPS=50]
//! ```
//! STEPS is at most 100 (steps of 10 ms within the default 1 s swing span).

use std::path::PathBuf;
use std::process::ExitCode;

use grp_jobs::mcaplog;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = args.first().map(PathBuf::from) else {
        eprintln!("usage: mcap_sample OUT.mcap [SWINGS=2] [STEPS=50]");
        return ExitCode::from(2);
    };
    let num = |i: usize, default: u32| -> Option<u32> {
        args.get(i).map_or(Some(default), |s| s.parse().ok())
    };
    let (Some(swings), Some(steps)) = (num(1, 2), num(2, 50)) else {
        eprintln!("mcap_sample: SWINGS and STEPS must be whole numbers");
        return ExitCode::from(2);
    };
    if steps > 100 {
        eprintln!("mcap_sample: STEPS must be at most 100");
        return ExitCode::from(2);
    }
    let result = mcaplog::write_sample(&out, swings, steps).and_then(|()| mcaplog::inspect(&out));
    match result {
        Ok(r) => {
            println!(
                "mcap_sample: wrote {}: {} messages on {} topics in {} chunks, {} swings, {} bytes",
                out.display(),
                r.message_count,
                r.topics.len(),
                r.chunk_count,
                r.swings.len(),
                r.file_size
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("mcap_sample: {e}");
            ExitCode::FAILURE
        }
    }
}
