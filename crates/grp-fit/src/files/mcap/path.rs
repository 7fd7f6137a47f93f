//! Field paths into a JSON message: `a.b[2].c`, optionally after a topic (`/topic.a.b`).

use std::path::Path;

use serde_json::Value;

use super::super::{FileError, Role};

/// One step of a path.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// A field as given, parsed.
#[derive(Clone, Debug)]
pub(super) struct FieldPath {
    pub role: Role,
    /// As given on the command line (the column's name).
    pub given: String,
    /// The topic it names, if it names one.
    pub topic: Option<String>,
    steps: Vec<Step>,
}

/// A field's value in one message.
#[derive(Clone, Debug)]
pub(super) enum Extracted {
    Number(f64),
    Array(Vec<f64>),
    Text(String),
    /// Not on this message's topic (filled in from the other topic's message).
    Missing,
}

impl Extracted {
    /// How many columns it fills.
    pub fn width(&self) -> usize {
        match self {
            Extracted::Number(_) => 1,
            Extracted::Array(a) => a.len(),
            _ => 0,
        }
    }
}

impl FieldPath {
    pub fn parse(path: &Path, role: Role, given: &str) -> Result<FieldPath, FileError> {
        let bad = |why: &'static str| FileError::FieldSyntax {
            path: path.to_path_buf(),
            role,
            field: given.to_string(),
            why,
        };
        let (topic, rest) = if given.starts_with('/') {
            let last_slash = given.rfind('/').unwrap_or(0);
            match given[last_slash..].find('.') {
                Some(dot) => (
                    Some(given[..last_slash + dot].to_string()),
                    &given[last_slash + dot + 1..],
                ),
                None => return Err(bad("a topic must be followed by .field")),
            }
        } else {
            (None, given)
        };
        let mut steps = Vec::new();
        for part in rest.split('.') {
            let (key, mut idx) = match part.find('[') {
                Some(b) => (&part[..b], &part[b..]),
                None => (part, ""),
            };
            if key.is_empty() {
                return Err(bad("every . must be followed by a key"));
            }
            steps.push(Step::Key(key.to_string()));
            while !idx.is_empty() {
                let close = idx.find(']').ok_or_else(|| bad("a [ without its ]"))?;
                let i = idx[1..close]
                    .parse::<usize>()
                    .map_err(|_| bad("an index must be a non-negative integer"))?;
                steps.push(Step::Index(i));
                idx = &idx[close + 1..];
                if !idx.is_empty() && !idx.starts_with('[') {
                    return Err(bad("only [i] may follow ]"));
                }
            }
        }
        Ok(FieldPath {
            role,
            given: given.to_string(),
            topic,
            steps,
        })
    }

    /// The field's value in `msg` (read at `at`, for messages).
    pub fn extract(&self, path: &Path, at: &str, msg: &Value) -> Result<Extracted, FileError> {
        let mut v = msg;
        let mut so_far = String::new();
        for step in &self.steps {
            let next = match step {
                Step::Key(k) => v.get(k.as_str()),
                Step::Index(i) => v.get(*i),
            };
            let Some(next) = next else {
                return Err(FileError::MissingColumn {
                    path: path.to_path_buf(),
                    role: self.role,
                    column: format!("{} ({at})", self.given),
                    available: available(&so_far, v),
                });
            };
            match step {
                Step::Key(k) if so_far.is_empty() => so_far.push_str(k),
                Step::Key(k) => so_far.push_str(&format!(".{k}")),
                Step::Index(i) => so_far.push_str(&format!("[{i}]")),
            }
            v = next;
        }
        let bad = |why| FileError::BadValue {
            path: path.to_path_buf(),
            at: at.to_string(),
            column: self.given.clone(),
            value: v.to_string(),
            why,
        };
        Ok(match (self.role, v) {
            (_, Value::Number(n)) => {
                Extracted::Number(n.as_f64().ok_or_else(|| bad("is not a number"))?)
            }
            (Role::Episode, Value::String(s)) => Extracted::Text(s.clone()),
            (Role::Obs | Role::Act, Value::Array(a)) => Extracted::Array(
                a.iter()
                    .map(|x| x.as_f64())
                    .collect::<Option<Vec<f64>>>()
                    .ok_or_else(|| bad("is not an array of numbers"))?,
            ),
            (Role::Labels, _) => return Err(bad("is not an integer label")),
            (Role::Episode, _) => return Err(bad("is neither a number nor text")),
            _ => return Err(bad("is neither a number nor an array of numbers")),
        })
    }
}

/// The paths one level below `prefix`, for a message about a missing field.
fn available(prefix: &str, v: &Value) -> Vec<String> {
    let join = |k: String| {
        if prefix.is_empty() {
            k
        } else {
            format!("{prefix}{k}")
        }
    };
    match v {
        Value::Object(m) => m
            .keys()
            .map(|k| {
                if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                }
            })
            .collect(),
        Value::Array(a) => vec![join(format!("[0..{}]", a.len()))],
        _ => vec![format!("{prefix} (a value, not an object)")],
    }
}
