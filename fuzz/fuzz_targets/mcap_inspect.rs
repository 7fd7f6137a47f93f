//! MCAP inspection of arbitrary bytes (`grp inspect`'s checker): `inspect_bytes` returns a
//! report or an error saying what is damaged, never panics or hangs.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(report) = grp_jobs::mcaplog::inspect_bytes(std::path::Path::new("fuzz.mcap"), data) {
        let _ = report.to_string();
    }
});
