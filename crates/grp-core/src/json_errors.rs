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
                let key = l
                    .get(..at)
                    .and_then(|head| head.rsplit_once(':'))
                    .and_then(|(k, _)| {
                        k.trim()
                            .trim_start_matches([',', '{'])
                            .trim()
                            .strip_prefix('"')
                    })
                    .and_then(|k| k.strip_suffix('"'))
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
    fn syntax_causes_are_told_apart() {
        let cause = |t: &str| json_syntax_cause(t, &serde_json::from_str::<Value>(t).unwrap_err());
        let c = cause("{\n  \"dt_s\": NaN\n}");
        assert!(
            c.contains("`NaN` is not a JSON number") && c.contains("`dt_s`"),
            "{c}"
        );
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
