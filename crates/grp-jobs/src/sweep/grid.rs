//! The grid of a sweep: its axes (`--set key=v1,v2`, a grid TOML file, a JSON grid from Python),
//! parsed and written back.

use super::*;

/// One swept key and its values, in the order given.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// A dotted key of `config.toml` (`knee.mu`), or several joined by `+`.
    pub key: String,
    /// The values, as TOML values.
    pub values: Vec<toml::Value>,
}

impl Axis {
    /// The dotted paths this axis sets (its key split at `+`).
    pub fn paths(&self) -> impl Iterator<Item = &str> {
        self.key.split('+').map(str::trim)
    }
}

pub(super) fn grid_err(msg: impl Into<String>) -> SweepError {
    SweepError::Grid(msg.into())
}

/// A value of `--set`: a TOML value (`1e-4`, `3`, `true`, `"softmax"`, `[1, 2]`), or else the
/// bare word as a string (`softmax`).
pub fn parse_value(v: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("x = {v}"))
        .ok()
        .and_then(|t| t.get("x").cloned())
        .unwrap_or_else(|| toml::Value::String(v.to_string()))
}

/// Parses `KEY=V1,V2,…` (values separated by commas, see [`parse_value`]).
pub fn parse_set(arg: &str) -> Result<Axis, SweepError> {
    let Some((key, values)) = arg.split_once('=') else {
        return Err(grid_err(format!(
            "--set {arg}: expected KEY=V1,V2,… (e.g. --set knee.mu=1e-4,3e-4)"
        )));
    };
    let key = key.trim();
    let values: Vec<&str> = values.split(',').map(str::trim).collect();
    if let Some(i) = values.iter().position(|v| v.is_empty()) {
        return Err(grid_err(format!(
            "--set {arg}: value {} of `{key}` is empty; give KEY=V1,V2,… without empty values",
            i + 1
        )));
    }
    Ok(Axis {
        key: key.to_string(),
        values: values.into_iter().map(parse_value).collect(),
    })
}

/// Parses a grid file: a TOML table of lists, `seed = [1, 2]`, `[knee]` / `mu = [1e-4, 3e-4]`
/// or `"knee.mu" = [1e-4, 3e-4]`. `what` names the file in errors.
pub fn parse_grid_toml(text: &str, what: &str) -> Result<Vec<Axis>, SweepError> {
    let table: toml::Table = toml::from_str(text).map_err(|e| {
        grid_err(format!(
            "{what}: {}",
            crate::config::toml_message(text, &e, None)
        ))
    })?;
    let mut axes = Vec::new();
    flatten(&table, "", what, &mut axes)?;
    Ok(axes)
}

pub(super) fn flatten(
    t: &toml::Table,
    prefix: &str,
    what: &str,
    out: &mut Vec<Axis>,
) -> Result<(), SweepError> {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten(sub, &key, what, out)?,
            toml::Value::Array(values) => out.push(Axis {
                key,
                values: values.clone(),
            }),
            other => {
                return Err(grid_err(format!(
                    "{what}: key `{key}` = {other}: a grid gives a list of values for each key, \
                     e.g. `{key} = [{other}]`"
                )));
            }
        }
    }
    Ok(())
}

/// The axes of a JSON object of lists (`{"knee.mu": [1e-4, 3e-4]}`), as the Python
/// `grp_model.sweep` passes its grid.
pub fn axes_from_json(grid: &serde_json::Value) -> Result<Vec<Axis>, SweepError> {
    let Some(obj) = grid.as_object() else {
        return Err(grid_err(
            "the grid must map keys to lists of values, e.g. {\"knee.mu\": [1e-4, 3e-4]}",
        ));
    };
    obj.iter()
        .map(|(key, v)| {
            let Some(values) = v.as_array() else {
                return Err(grid_err(format!(
                    "grid key `{key}`: {v} is not a list; give a list of values, e.g. [{v}]"
                )));
            };
            let values = values
                .iter()
                .map(|x| {
                    json_to_toml(x).ok_or_else(|| {
                        grid_err(format!(
                            "grid key `{key}`: {x} has no TOML equivalent (null?); give numbers, \
                             strings, booleans or lists of them"
                        ))
                    })
                })
                .collect::<Result<_, _>>()?;
            Ok(Axis {
                key: key.clone(),
                values,
            })
        })
        .collect()
}

pub(super) fn json_to_toml(v: &serde_json::Value) -> Option<toml::Value> {
    use serde_json::Value as J;
    Some(match v {
        J::Null => return None,
        J::Bool(b) => toml::Value::Boolean(*b),
        J::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => toml::Value::Integer(i),
            // An integer past TOML's i64 (a seed ≥ 2⁶³) goes as its decimal string, which the
            // seed fields read; made a float it would lose its low bits.
            (None, Some(u)) => toml::Value::String(u.to_string()),
            (None, None) => toml::Value::Float(n.as_f64()?),
        },
        J::String(s) => toml::Value::String(s.clone()),
        J::Array(a) => toml::Value::Array(a.iter().map(json_to_toml).collect::<Option<_>>()?),
        J::Object(o) => toml::Value::Table(
            o.iter()
                .map(|(k, v)| Some((k.clone(), json_to_toml(v)?)))
                .collect::<Option<_>>()?,
        ),
    })
}

pub(super) fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// The grid as a `--grid` file (one quoted dotted key per axis, in axis order): what a sweep
/// directory keeps as [`GRID_FILE`].
pub fn grid_toml(axes: &[Axis]) -> String {
    let mut s = String::from(
        "# The grid of this sweep: `grp sweep --grid grid.toml --config base.toml` runs it again.\n",
    );
    for a in axes {
        let mut t = toml::Table::new();
        t.insert(a.key.clone(), toml::Value::Array(a.values.clone()));
        s.push_str(&toml::to_string(&t).expect("a grid serialises to TOML"));
    }
    s
}
