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

/// The path (`config.layers`, `layers[0].generator[3]`) of the first value of `file` that
/// makes deserialising it as `T` fail, found by putting the file's values one at a time into
/// `base`, a value that deserialises. serde's own error for a wrong value (`invalid value:
/// integer -5, expected usize`) does not say where it is. `None` if no single value is to
/// blame (e.g. a key missing).
pub fn locate_bad_field<T: DeserializeOwned>(file: &Value, base: &Value) -> Option<String> {
    let fails = |v: &Value| serde_json::from_value::<T>(v.clone()).is_err();
    if fails(base) {
        return None;
    }
    let mut cand = base.clone();
    let mut path: Vec<String> = Vec::new(); // JSON pointer segments
    let pointer = |path: &[String]| -> String { path.iter().map(|s| format!("/{s}")).collect() };
    let mut shown = String::new();
    loop {
        let here = pointer(&path);
        let f = file.pointer(&here)?.clone();
        let mut found = None;
        match (&f, cand.pointer(&here).cloned()) {
            (Value::Object(fm), Some(Value::Object(bm))) => {
                for (k, fv) in fm {
                    let Some(bv) = bm.get(k) else { continue };
                    set(&mut cand, &here, k, fv.clone());
                    let bad = fails(&cand);
                    set(&mut cand, &here, k, bv.clone());
                    if bad {
                        found = Some((k.clone(), format!(".{k}")));
                        break;
                    }
                }
            }
            (Value::Array(fa), Some(Value::Array(ba))) if !ba.is_empty() => {
                let elem = ba[0].clone();
                if let Some(n) = cand.pointer_mut(&here) {
                    *n = Value::Array(vec![elem.clone(); fa.len()]);
                }
                for (i, fv) in fa.iter().enumerate() {
                    let k = i.to_string();
                    set(&mut cand, &here, &k, fv.clone());
                    let bad = fails(&cand);
                    set(&mut cand, &here, &k, elem.clone());
                    if bad {
                        found = Some((k, format!("[{i}]")));
                        break;
                    }
                }
            }
            _ => {}
        }
        match found {
            Some((seg, show)) => {
                path.push(seg);
                shown.push_str(&show);
            }
            None => {
                return (!path.is_empty()).then(|| shown.trim_start_matches('.').to_string());
            }
        }
    }
}

/// `root[pointer][key] = v` for an object or (with a numeric key) an array at `pointer`.
fn set(root: &mut Value, pointer: &str, key: &str, v: Value) {
    match root.pointer_mut(pointer) {
        Some(Value::Object(m)) => {
            m.insert(key.to_string(), v);
        }
        Some(Value::Array(a)) => {
            if let Some(slot) = key.parse::<usize>().ok().and_then(|i| a.get_mut(i)) {
                *slot = v;
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct Inner {
        layers: usize,
        name: String,
    }

    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct Outer {
        config: Inner,
        weights: Vec<Vec<f64>>,
    }

    #[test]
    fn the_bad_field_is_named() {
        let base = serde_json::json!({"config": {"layers": 1, "name": "a"}, "weights": [[0.0]]});
        let file = serde_json::json!({"config": {"layers": -5, "name": "b"}, "weights": [[1.0]]});
        assert_eq!(
            locate_bad_field::<Outer>(&file, &base).as_deref(),
            Some("config.layers")
        );
        let file = serde_json::json!({"config": {"layers": 2, "name": "b"}, "weights": [[1.0], [2.0, "x"]]});
        assert_eq!(
            locate_bad_field::<Outer>(&file, &base).as_deref(),
            Some("weights[1][1]")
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
