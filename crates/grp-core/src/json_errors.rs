//! Messages for JSON files that say where and why (issue 14: a negative `layers` was reported
//! as `invalid value: integer -5, expected usize` without the field; NaN, Infinity and a UTF-8
//! byte order mark were all called "truncated").

use serde::de::DeserializeOwned;
use serde_json::Value;

/// What is wrong with `text`, which serde_json could not parse (`e`): a UTF-8 byte order
/// mark, a non-JSON number (`NaN`, `Infinity`) with the key it is the value of, an end before
/// the JSON is complete (truncated), or the syntax error with its line and column.
pub fn json_syntax_cause(text: &str, e: &serde_json::Error) -> String {
    if text.starts_with('\u{feff}') {
        return "the file starts with a UTF-8 byte order mark (BOM), which JSON does not allow: \
                save it without one (as UTF-8 without BOM)"
            .to_string();
    }
    let (line, column) = (e.line(), e.column());
    if let Some(l) = text.lines().nth(line.saturating_sub(1)) {
        let at = column.saturating_sub(1).min(l.len());
        let rest = l.get(at..).unwrap_or("").trim_start_matches(['-', '+']);
        for token in ["NaN", "Infinity", "inf", "nan"] {
            if rest.starts_with(token) {
                // The last quoted key before the value: on a minified file the line is the
                // whole file, so only the key itself is quoted, not what precedes it.
                let key = l
                    .get(..at)
                    .and_then(|head| head.rsplit_once(':'))
                    .and_then(|(k, _)| k.trim_end().strip_suffix('"'))
                    .and_then(|k| k.rfind('"').map(|i| &k[i + 1..]))
                    .filter(|k| !k.is_empty() && k.len() <= 100)
                    .map(|k| format!(" (the value of `{k}`)"))
                    .unwrap_or_default();
                return format!(
                    "line {line}, column {column}{key}: `{token}` is not a JSON number (JSON has \
                     no NaN or infinity): the value was written by another tool or edited; \
                     give a finite number"
                );
            }
        }
    }
    if e.classify() == serde_json::error::Category::Eof {
        return format!(
            "the JSON ends before it is complete (line {line}, column {column}): the file is \
             truncated (an interrupted copy or write?)"
        );
    }
    format!("not valid JSON: {e}")
}

/// Parses `text` as JSON, refusing an object that gives a key twice (serde_json would keep
/// the last value silently, so a file edited by hand could load with another value than the
/// one its reader saw). The error is the cause, as [`json_syntax_cause`] says it, or the
/// duplicate key's path with its line and column.
pub fn parse_unique(text: &str) -> Result<Value, String> {
    use serde::de::DeserializeSeed;
    let mut de = serde_json::Deserializer::from_str(text);
    let parsed = Unique {
        path: String::new(),
    }
    .deserialize(&mut de)
    .and_then(|v| de.end().map(|()| v));
    parsed.map_err(|e| {
        if e.classify() == serde_json::error::Category::Data {
            e.to_string()
        } else {
            json_syntax_cause(text, &e)
        }
    })
}

/// A JSON value being read at `path`, refusing duplicate keys.
struct Unique {
    path: String,
}

impl Unique {
    fn at(&self, key: &str) -> Unique {
        Unique {
            path: if self.path.is_empty() {
                key.to_string()
            } else {
                format!("{}.{key}", self.path)
            },
        }
    }
}

impl<'de> serde::de::DeserializeSeed<'de> for Unique {
    type Value = Value;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for Unique {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(v.into())
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(v.into())
    }
    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number))
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(4096));
        while let Some(x) = seq.next_element_seed(Unique {
            path: format!("{}[{}]", self.path, v.len()),
        })? {
            v.push(x);
        }
        Ok(Value::Array(v))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut m = serde_json::Map::new();
        while let Some(key) = map.next_key::<String>()? {
            let inner = self.at(&key);
            if m.contains_key(&key) {
                return Err(serde::de::Error::custom(format!(
                    "duplicate key `{}`: a JSON object gives each key once (the file was edited \
                     or written by another tool); remove one of the two",
                    inner.path
                )));
            }
            let v = map.next_value_seed(inner)?;
            m.insert(key, v);
        }
        Ok(Value::Object(m))
    }
}

/// Deserialises `value` as `T`; an error names the path of the value to blame
/// (`config.layers`, `layers[0].generator[3]`; serde's own message for a wrong value, `invalid
/// value: integer -5, expected usize`, does not say where). `Err((path, message))`, the path
/// `None` when the top level is to blame (e.g. a key missing there).
pub fn from_value_at<T: DeserializeOwned>(value: Value) -> Result<T, (Option<String>, String)> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let path = (path != ".").then_some(path);
        (path, e.into_inner().to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct Inner {
        layers: usize,
        name: String,
    }

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct Outer {
        config: Inner,
        weights: Vec<Vec<f64>>,
    }

    #[test]
    fn the_bad_field_is_named() {
        let at = |v: Value| from_value_at::<Outer>(v).err().map(|(path, _)| path);
        let file = serde_json::json!({"config": {"layers": -5, "name": "b"}, "weights": [[1.0]]});
        assert_eq!(at(file), Some(Some("config.layers".into())));
        let file = serde_json::json!({"config": {"layers": 2, "name": "b"}, "weights": [[1.0], [2.0, "x"]]});
        assert_eq!(at(file), Some(Some("weights[1][1]".into())));
        let (path, msg) = from_value_at::<Outer>(serde_json::json!({"weights": []})).unwrap_err();
        assert_eq!(path, None);
        assert!(msg.contains("missing field `config`"), "{msg}");
        let ok = serde_json::json!({"config": {"layers": 1, "name": "a"}, "weights": [[0.0]]});
        assert!(from_value_at::<Outer>(ok).is_ok());
    }

    #[test]
    fn a_duplicate_key_is_refused_by_its_path_and_the_rest_parses_as_serde_json_does() {
        let e =
            parse_unique("{\"hip\": {\"layers\": 3, \"mu\": 1e-3, \"layers\": 4}}").unwrap_err();
        assert!(
            e.contains("duplicate key `hip.layers`") && e.contains("line 1"),
            "{e}"
        );
        let e = parse_unique("{\"a\": [{\"x\": 1}, {\"x\": 1, \"x\": 2}]}").unwrap_err();
        assert!(e.contains("duplicate key `a[1].x`"), "{e}");
        let text =
            "{\"a\": [1, -2, 3.25, 1e300, 18446744073709551615, null, true, \"s\"], \"b\": {}}";
        assert_eq!(
            parse_unique(text).unwrap(),
            serde_json::from_str::<Value>(text).unwrap()
        );
        // Syntax errors keep their causes.
        assert!(
            parse_unique("{\"a\": [1, 2")
                .unwrap_err()
                .contains("truncated")
        );
        assert!(parse_unique("{\"a\": NaN}").unwrap_err().contains("`NaN`"));
        assert!(
            parse_unique("{} x")
                .unwrap_err()
                .starts_with("not valid JSON")
        );
    }

    #[test]
    fn syntax_causes_are_told_apart() {
        let cause = |t: &str| json_syntax_cause(t, &serde_json::from_str::<Value>(t).unwrap_err());
        let c = cause("{\n  \"dt_s\": NaN\n}");
        assert!(
            c.contains("`NaN` is not a JSON number") && c.contains("`dt_s`"),
            "{c}"
        );
        // A minified file is one line: the key is named, the rest of the file is not quoted.
        let minified = format!(
            "{{\"format\":\"grp-pair\",\"pad\":\"{}\",\"scenario\":{{\"dt_s\":NaN}}}}",
            "x".repeat(1400)
        );
        let c = cause(&minified);
        assert!(c.contains("(the value of `dt_s`)") && c.len() < 300, "{c}");
        let c = cause("{\"a\": -Infinity}");
        assert!(c.contains("`Infinity`") && c.contains("`a`"), "{c}");
        let c = cause("\u{feff}{}");
        assert!(
            c.contains("byte order mark") && !c.contains("truncated"),
            "{c}"
        );
        let c = cause("{\"a\": [1, 2");
        assert!(c.contains("truncated"), "{c}");
        let c = cause("{\"a\" 1}");
        assert!(
            c.starts_with("not valid JSON") && !c.contains("truncated"),
            "{c}"
        );
    }
}
