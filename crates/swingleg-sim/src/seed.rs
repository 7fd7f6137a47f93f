//! How a seed (any `u64`) is written to and read from TOML and JSON files.
//!
//! TOML integers are signed 64-bit, so a seed of 2⁶³ or more has no TOML integer. Such a seed is
//! written as a decimal string (`seed = "9223372036854775808"`), in JSON files too so that one
//! rule holds for every file; smaller seeds stay integers, so existing files are unchanged.
//! Either form is read back, and a string that is not a decimal `u64` is refused with the range.
//! Use it as `#[serde(with = "swingleg_sim::seed")]` (and `#[schemars(with = "u64")]`).

use serde::{Deserializer, Serializer, de};

/// Writes `seed` as an integer below 2⁶³, as a decimal string from 2⁶³ on.
pub fn serialize<S: Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
    if i64::try_from(*seed).is_ok() {
        s.serialize_u64(*seed)
    } else {
        s.collect_str(seed)
    }
}

/// Reads a seed written as an integer in `0..=2⁶⁴−1` or as a decimal string of one.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    d.deserialize_any(SeedVisitor)
}

/// What a seed must be, for the messages.
pub const EXPECTED: &str = "a seed: an integer in 0..=18446744073709551615 (from \
                            9223372036854775808 on, write it as a string, e.g. \
                            \"9223372036854775808\": TOML integers stop at 2^63 - 1)";

struct SeedVisitor;

impl de::Visitor<'_> for SeedVisitor {
    type Value = u64;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(EXPECTED)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
        Ok(v)
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
        u64::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<u64, E> {
        let t = v.trim();
        if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
            return Err(E::invalid_value(de::Unexpected::Str(v), &self));
        }
        t.parse::<u64>()
            .map_err(|_| E::invalid_value(de::Unexpected::Str(v), &self))
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    struct S {
        #[serde(with = "super")]
        seed: u64,
    }

    #[test]
    fn every_u64_round_trips_through_json_and_small_seeds_stay_integers() {
        for seed in [0, 1, i64::MAX as u64, 1 << 63, u64::MAX] {
            let json = serde_json::to_string(&S { seed }).unwrap();
            assert_eq!(
                serde_json::from_str::<S>(&json).unwrap().seed,
                seed,
                "{json}"
            );
        }
        assert_eq!(
            serde_json::to_string(&S { seed: 7 }).unwrap(),
            r#"{"seed":7}"#
        );
        assert_eq!(
            serde_json::to_string(&S { seed: 1 << 63 }).unwrap(),
            r#"{"seed":"9223372036854775808"}"#
        );
        // A number past i64 in JSON (as an older grp or another tool wrote it) is read too.
        assert_eq!(
            serde_json::from_str::<S>(r#"{"seed":18446744073709551615}"#)
                .unwrap()
                .seed,
            u64::MAX
        );
    }

    #[test]
    fn a_bad_seed_names_the_range_and_the_string_form() {
        for bad in [
            r#"{"seed":-1}"#,
            r#"{"seed":"x"}"#,
            r#"{"seed":"18446744073709551616"}"#,
        ] {
            let e = serde_json::from_str::<S>(bad).unwrap_err().to_string();
            assert!(
                e.contains("0..=18446744073709551615") && e.contains("string"),
                "{e}"
            );
        }
    }
}
