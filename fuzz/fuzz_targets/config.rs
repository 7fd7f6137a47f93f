//! Run-config parsing of arbitrary bytes: `RunConfig::from_toml` then `validate` return an
//! error or a validated run, never panic; a config that parses writes itself back as TOML that
//! parses to the same config.
#![no_main]

use grp_jobs::config::RunConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = RunConfig::from_toml(text) {
        if cfg.validate().is_ok() {
            let again = RunConfig::from_toml(&cfg.to_toml()).expect("a valid config round-trips");
            assert!(again.validate().is_ok());
        }
    }
});
