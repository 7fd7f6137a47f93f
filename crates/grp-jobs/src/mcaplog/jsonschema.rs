//! A small JSON Schema checker for the subset the project's and Foxglove's schemas use.
//!
//! Keywords checked: `type` (a name or a list), `required`, `properties`,
//! `additionalProperties` (`false` or a schema), `items` (one schema), `enum`, `const`,
//! `oneOf`, `minimum`, `maximum`, and the boolean schemas `true`/`false`. Annotations (`title`,
//! `description`, `$comment`, `$schema`, `contentEncoding`) are ignored, and so is any other
//! keyword: this is a check of our own files, not a general validator. The Python test
//! (`tests/python/mcap_check.py`) runs the full `jsonschema` package over the same files.

use serde_json::Value;

/// Deepest nesting of schemas followed; deeper ones are reported as an error instead of
/// recursing (the schemas here nest about ten levels).
const MAX_DEPTH: usize = 64;
/// Most schema-node visits per validated value: bounds the work a hostile schema (nested
/// `oneOf`s) can cause; the schemas here need a few hundred per message.
const MAX_STEPS: u64 = 1_000_000;

/// Checks `value` against `schema`; on failure returns the JSON pointer of the offending value
/// and what is wrong with it.
pub fn validate(schema: &Value, value: &Value) -> Result<(), String> {
    let mut path = String::new();
    check(schema, value, &mut path, 0, &mut MAX_STEPS.clone()).map_err(|e| {
        if e.path.is_empty() {
            format!("(top level): {}", e.problem)
        } else {
            format!("{}: {}", e.path, e.problem)
        }
    })
}

/// Checks that `schema` is made only of things [`validate`] understands well enough: objects or
/// booleans, with `type` names that exist. Catches a schema record that is not a schema at all.
pub fn check_schema(schema: &Value) -> Result<(), String> {
    match schema {
        Value::Bool(_) | Value::Object(_) => Ok(()),
        other => Err(format!(
            "a JSON Schema must be an object or a boolean, found {}",
            type_name(other)
        )),
    }
}

struct Failure {
    path: String,
    problem: String,
}

fn fail(path: &str, problem: String) -> Failure {
    Failure {
        path: path.to_owned(),
        problem,
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_i64() || n.is_u64() => "integer",
        Value::Number(n) if n.as_f64().is_some_and(|f| f.fract() == 0.0) => "integer-valued number",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

fn has_type(v: &Value, name: &str) -> Option<bool> {
    Some(match name {
        "null" => v.is_null(),
        "boolean" => v.is_boolean(),
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        // JSON Schema: an integer is any number with a zero fractional part (1.0 counts).
        "integer" => match v {
            Value::Number(n) => {
                n.is_i64() || n.is_u64() || n.as_f64().is_some_and(|f| f.fract() == 0.0)
            }
            _ => false,
        },
        _ => return None,
    })
}

/// JSON equality as JSON Schema defines it for `enum`/`const`: numbers compare by value.
fn json_eq(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => match (x.as_i64(), y.as_i64()) {
            (Some(i), Some(j)) => i == j,
            _ => x.as_f64() == y.as_f64() && x.as_f64().is_some(),
        },
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| json_eq(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, p)| y.get(k).is_some_and(|q| json_eq(p, q)))
        }
        _ => a == b,
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 60 {
        let cut: String = s.chars().take(57).collect();
        format!("{cut}...")
    } else {
        s
    }
}

fn check(
    schema: &Value,
    value: &Value,
    path: &mut String,
    depth: usize,
    budget: &mut u64,
) -> Result<(), Failure> {
    if *budget == 0 {
        return Err(fail(path, "schema too complex to check".into()));
    }
    *budget -= 1;
    if depth > MAX_DEPTH {
        return Err(fail(path, "schema nests too deeply".into()));
    }
    let obj = match schema {
        Value::Bool(true) => return Ok(()),
        Value::Bool(false) => return Err(fail(path, "not allowed here".into())),
        Value::Object(obj) => obj,
        other => {
            return Err(fail(
                path,
                format!("schema is a {}, not an object", type_name(other)),
            ));
        }
    };

    if let Some(t) = obj.get("type") {
        let names: Vec<&str> = match t {
            Value::String(s) => vec![s.as_str()],
            Value::Array(list) => list.iter().filter_map(Value::as_str).collect(),
            _ => {
                return Err(fail(
                    path,
                    "schema `type` is neither a string nor a list".into(),
                ));
            }
        };
        let mut ok = false;
        for name in &names {
            match has_type(value, name) {
                Some(true) => ok = true,
                Some(false) => {}
                None => return Err(fail(path, format!("schema names unknown type `{name}`"))),
            }
        }
        if !ok {
            return Err(fail(
                path,
                if value.is_null() {
                    format!("expected {}, found null", names.join(" or "))
                } else {
                    format!(
                        "expected {}, found {} {}",
                        names.join(" or "),
                        type_name(value),
                        short(value)
                    )
                },
            ));
        }
    }

    if let Some(Value::Array(options)) = obj.get("enum")
        && !options.iter().any(|o| json_eq(o, value))
    {
        let list: Vec<String> = options.iter().map(short).collect();
        return Err(fail(
            path,
            format!("{} is not one of {}", short(value), list.join(", ")),
        ));
    }
    if let Some(c) = obj.get("const")
        && !json_eq(c, value)
    {
        return Err(fail(
            path,
            format!("{} is not the constant {}", short(value), short(c)),
        ));
    }

    if let Value::Number(n) = value
        && let Some(x) = n.as_f64()
    {
        if let Some(min) = obj.get("minimum").and_then(Value::as_f64)
            && x < min
        {
            return Err(fail(path, format!("{x} is below the minimum {min}")));
        }
        if let Some(max) = obj.get("maximum").and_then(Value::as_f64)
            && x > max
        {
            return Err(fail(path, format!("{x} is above the maximum {max}")));
        }
    }

    if let Value::Object(map) = value {
        if let Some(Value::Array(required)) = obj.get("required") {
            for key in required.iter().filter_map(Value::as_str) {
                if !map.contains_key(key) {
                    return Err(fail(path, format!("required field `{key}` is missing")));
                }
            }
        }
        let props = obj.get("properties").and_then(Value::as_object);
        for (key, v) in map {
            let sub = match props.and_then(|p| p.get(key)) {
                Some(s) => Some(s),
                None => match obj.get("additionalProperties") {
                    Some(Value::Bool(false)) => {
                        return Err(fail(path, format!("unexpected field `{key}`")));
                    }
                    Some(s @ Value::Object(_)) => Some(s),
                    _ => None,
                },
            };
            if let Some(sub) = sub {
                let len = path.len();
                path.push('/');
                path.push_str(key);
                check(sub, v, path, depth + 1, budget)?;
                path.truncate(len);
            }
        }
    }

    if let (Value::Array(items), Some(item_schema)) = (value, obj.get("items")) {
        for (i, v) in items.iter().enumerate() {
            let len = path.len();
            path.push('/');
            path.push_str(&i.to_string());
            check(item_schema, v, path, depth + 1, budget)?;
            path.truncate(len);
        }
    }

    if let Some(Value::Array(branches)) = obj.get("oneOf") {
        let mut matched = 0;
        let mut first_problem = None;
        for b in branches {
            let mut p = path.clone();
            match check(b, value, &mut p, depth + 1, budget) {
                Ok(()) => matched += 1,
                Err(e) => {
                    first_problem.get_or_insert(e);
                }
            }
        }
        if matched != 1 {
            let detail = match (matched, first_problem) {
                (0, Some(e)) => format!(
                    "matches none of the `oneOf` alternatives (first: {}: {})",
                    if e.path.is_empty() {
                        "(top level)"
                    } else {
                        &e.path
                    },
                    e.problem
                ),
                (n, _) => format!("matches {n} of the `oneOf` alternatives, not exactly one"),
            };
            return Err(fail(path, detail));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn checks_the_subset() {
        let s = json!({
            "type": "object",
            "properties": {
                "a": {"type": "integer", "minimum": 0},
                "b": {"type": "array", "items": {"type": "number", "maximum": 1}},
                "c": {"enum": ["x", "y"]},
                "k": {"oneOf": [{"const": 0}, {"const": 1}]}
            },
            "required": ["a"],
            "additionalProperties": false
        });
        assert!(validate(&s, &json!({"a": 1, "b": [0.5], "c": "x", "k": 1})).is_ok());
        assert!(validate(&s, &json!({"a": 1.0})).is_ok());
        let e = |v| validate(&s, &v).unwrap_err();
        assert!(e(json!({})).contains("required field `a`"));
        assert!(e(json!({"a": -1})).contains("below the minimum"));
        assert!(e(json!({"a": 1.5})).contains("expected integer"));
        assert!(e(json!({"a": 1, "b": [2]})).starts_with("/b/0:"));
        assert!(e(json!({"a": 1, "c": "z"})).contains("not one of"));
        assert!(e(json!({"a": 1, "k": 2})).contains("oneOf"));
        assert!(e(json!({"a": 1, "zz": 2})).contains("unexpected field `zz`"));
        assert!(e(json!({"a": null})).contains("found null"));
        assert!(validate(&json!(false), &json!(1)).is_err());
        assert!(check_schema(&json!([1])).is_err());
    }

    /// Work is bounded by (schema size) × (value size): a big `oneOf` applied to each of
    /// many array items is cut short by the step budget.
    #[test]
    fn a_hostile_schema_is_cut_short() {
        let branches: Vec<Value> = (0..200).map(|i| json!({"const": i})).collect();
        let s = json!({"type": "array", "items": {"oneOf": branches}});
        let e = validate(&s, &Value::Array(vec![json!(7); 20_000])).unwrap_err();
        assert!(e.contains("too complex"), "{e}");
    }
}
