//! The fuzz targets' entry points (`fuzz/fuzz_targets/*.rs`) fed a few thousand seeded random
//! and mutated inputs each, as a plain test that runs everywhere without cargo-fuzz or a
//! nightly compiler: model-file loading (`grp_core::Grp::from_json`,
//! `grp_jobs::model_file::ModelPair::from_json`), config parsing (`RunConfig::from_toml` +
//! `validate`) and MCAP inspection (`grp_jobs::mcaplog::inspect_bytes`) must return, never
//! panic, whatever the bytes; and every mutation of a valid model file must be rejected or
//! load to a model that writes itself back unchanged.

use std::path::Path;

use grp_core::{Grp, GrpConfig};
use grp_jobs::config::RunConfig;
use grp_jobs::mcaplog::{inspect_bytes, write_sample};
use grp_jobs::model_file::ModelPair;

/// SplitMix64: a seeded generator with no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Tokens that steer a mutation towards interesting JSON / TOML.
const TOKENS: &[&str] = &[
    "null",
    "NaN",
    "1e999",
    "-1e999",
    "-0",
    "0",
    "1",
    "-1",
    "18446744073709551616",
    "4294967295",
    "1e308",
    "\"\"",
    "[]",
    "{}",
    "true",
    "\"maxabs\"",
    "\"softmax\"",
    "nan",
    "inf",
    "-inf",
    "[hip]",
    "[scenario]",
    "layers = 100000000000",
    "inputs = 0",
    "episodes = 0",
    "dt_s = 1e-300",
    "\u{0}",
    "é",
    "\\u0000",
];

/// One random change of `base`: flipped bytes, a deleted or duplicated slice, an inserted
/// token, or a truncation.
fn mutate(rng: &mut Rng, base: &[u8]) -> Vec<u8> {
    let mut b = base.to_vec();
    for _ in 0..1 + rng.below(3) {
        if b.is_empty() {
            b.extend_from_slice(TOKENS[rng.below(TOKENS.len())].as_bytes());
            continue;
        }
        let at = rng.below(b.len());
        match rng.below(6) {
            0 => b[at] ^= 1 << rng.below(8),
            1 => b[at] = rng.next() as u8,
            2 => {
                let len = rng.below(32).min(b.len() - at);
                b.drain(at..at + len);
            }
            3 => {
                let len = rng.below(64).min(b.len() - at);
                let piece = b[at..at + len].to_vec();
                let to = rng.below(b.len());
                b.splice(to..to, piece);
            }
            4 => {
                // Replace the number or word under `at` with a token.
                let end = (at..b.len())
                    .find(|&i| b",]}\n ".contains(&b[i]))
                    .unwrap_or(b.len());
                let token = TOKENS[rng.below(TOKENS.len())].as_bytes();
                b.splice(at..end, token.iter().copied());
            }
            _ => b.truncate(at),
        }
    }
    b
}

fn random_bytes(rng: &mut Rng) -> Vec<u8> {
    (0..rng.below(512)).map(|_| rng.next() as u8).collect()
}

fn model_pair_json() -> String {
    let cfg = |layers| {
        GrpConfig {
            layers,
            ..GrpConfig::default()
        }
        .validate()
        .unwrap()
    };
    ModelPair {
        scenario: RunConfig::default().scenario,
        hip: Grp::new(&cfg(1), 1),
        knee: Grp::new(&cfg(3), 2),
    }
    .to_json()
}

#[test]
fn model_files_never_panic() {
    let pair = model_pair_json();
    let loaded = ModelPair::from_json(&pair).expect("a written model loads");
    assert_eq!(loaded.to_json(), pair);
    let single = loaded.knee.to_json();
    Grp::from_json(&single).expect("a written grp-core model loads");
    let mut rng = Rng(20_260_001);
    let mut accepted = 0;
    for i in 0..3000 {
        let bytes = match i % 4 {
            0 => random_bytes(&mut rng),
            1 | 2 => mutate(&mut rng, pair.as_bytes()),
            _ => mutate(&mut rng, single.as_bytes()),
        };
        let text = String::from_utf8_lossy(&bytes);
        let _ = Grp::from_json(&text);
        if let Ok(m) = ModelPair::from_json(&text) {
            // Only changes the hash does not cover (whitespace, key order) may load.
            assert_eq!(m.content_hash(), loaded.content_hash(), "{text}");
            accepted += 1;
        }
    }
    assert!(accepted < 1500, "{accepted} mutated files loaded");
}

#[test]
fn configs_never_panic() {
    let full = RunConfig::default().to_toml();
    assert!(RunConfig::from_toml(&full).unwrap().validate().is_ok());
    let mut rng = Rng(20_260_002);
    for i in 0..3000 {
        let bytes = if i % 5 == 0 {
            random_bytes(&mut rng)
        } else {
            mutate(&mut rng, full.as_bytes())
        };
        if let Ok(cfg) = RunConfig::from_toml(&String::from_utf8_lossy(&bytes)) {
            let _ = cfg.validate();
        }
    }
}

#[test]
fn mcap_inspection_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sample.mcap");
    write_sample(&path, 2, 4).unwrap();
    let valid = std::fs::read(&path).unwrap();
    assert!(inspect_bytes(Path::new("x.mcap"), &valid).is_ok());
    let mut rng = Rng(20_260_003);
    for i in 0..3000 {
        let bytes = match i % 3 {
            0 => random_bytes(&mut rng),
            1 => {
                let mut b = b"\x89MCAP0\r\n".to_vec();
                b.extend(random_bytes(&mut rng));
                b.extend_from_slice(b"\x89MCAP0\r\n");
                b
            }
            _ => mutate(&mut rng, &valid),
        };
        let _ = inspect_bytes(Path::new("x.mcap"), &bytes);
    }
}
