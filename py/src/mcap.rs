//! Reading the CLI's MCAP logs: `grp inspect`'s checker validates the file and hands over every
//! message it parsed, which is decoded here into its topic's columns (one numpy array per
//! field), with no Python object per message and no second parse of the file.
//!
//! The flattening rules (the docstring of `grp_model.read_mcap`): nested objects become dotted
//! names; a non-empty list of flat objects becomes one column per field, named by the field
//! alone at the top level when that name is free (the union of the topic's top-level keys),
//! else `list.field`; every other value is a leaf. A column's type comes from all its values:
//! bool (all present and bool), int64 (all present and integers), float64 (numbers, absent =
//! NaN), str (all present and strings), 2-D float64 (lists of numbers, NaN-padded), else an
//! object array holding each row's value as JSON text (`None` where absent).

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

use grp_jobs::mcaplog::{LogError, inspect_with};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

use crate::errors::{input_err, log_err, mcap_err, no_panic};

/// One value of one column in one message.
#[derive(Debug)]
enum Cell {
    /// Absent, or JSON `null`.
    Missing,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    /// A list of numbers (and nulls): a candidate row of a 2-D column.
    Numbers(Vec<Option<f64>>),
    /// Anything else (a deeper list, an integer outside i64), kept as its JSON text (what an
    /// object column holds, and far lighter than a tree of values kept until the end).
    Raw(String),
}

impl Cell {
    fn of(v: Value) -> Cell {
        match v {
            Value::Null => Cell::Missing,
            Value::Bool(b) => Cell::Bool(b),
            Value::Number(n) => {
                if n.is_f64() {
                    Cell::Float(n.as_f64().unwrap_or(f64::NAN))
                } else if let Some(i) = n.as_i64() {
                    Cell::Int(i)
                } else {
                    Cell::Raw(n.to_string())
                }
            }
            Value::String(s) => Cell::Str(s),
            Value::Array(a) if a.iter().all(|x| number(x).is_some()) => {
                Cell::Numbers(a.iter().filter_map(number).collect())
            }
            other => Cell::Raw(other.to_string()),
        }
    }

    /// The cell as JSON text (for an object column).
    fn push_json(&self, out: &mut String) {
        match self {
            Cell::Missing => out.push_str("null"),
            Cell::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
            Cell::Int(i) => out.push_str(&i.to_string()),
            Cell::Float(x) => out.push_str(&Value::from(*x).to_string()),
            Cell::Str(s) => out.push_str(&Value::from(s.as_str()).to_string()),
            Cell::Numbers(v) => {
                out.push('[');
                for (i, x) in v.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    match x {
                        Some(x) => out.push_str(&Value::from(*x).to_string()),
                        None => out.push_str("null"),
                    }
                }
                out.push(']');
            }
            Cell::Raw(r) => out.push_str(r),
        }
    }
}

/// Where a column's name comes from: a path, or a field of a top-level list of flat objects
/// (named by the field alone when no top-level key has that name).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Key {
    Path(String),
    TopListField { list: String, field: String },
}

/// The columns of one topic while its messages are read.
#[derive(Default)]
struct TopicCols {
    times: Vec<u64>,
    top: std::collections::BTreeSet<String>,
    index: HashMap<Key, usize>,
    /// In order of first appearance.
    cols: Vec<(Key, Vec<Cell>)>,
}

fn is_scalar(v: &Value) -> bool {
    !matches!(v, Value::Array(_) | Value::Object(_))
}

fn is_flat_object(v: &Value) -> bool {
    matches!(v, Value::Object(o) if o.values().all(is_scalar))
}

impl TopicCols {
    fn set(&mut self, key: Key, cell: Cell) {
        let row = self.times.len() - 1;
        let i = match self.index.get(&key) {
            Some(&i) => i,
            None => {
                let i = self.cols.len();
                self.index.insert(key.clone(), i);
                self.cols.push((key, Vec::new()));
                i
            }
        };
        let col = &mut self.cols[i].1;
        while col.len() < row {
            col.push(Cell::Missing);
        }
        if col.len() == row {
            col.push(cell);
        } else {
            // The same name twice in one message (a later value wins, as in a dict).
            col[row] = cell;
        }
    }

    fn walk(&mut self, obj: serde_json::Map<String, Value>, prefix: &str) {
        for (k, v) in obj {
            let name = format!("{prefix}{k}");
            match v {
                Value::Object(o) => self.walk(o, &format!("{name}.")),
                Value::Array(a) if !a.is_empty() && a.iter().all(is_flat_object) => {
                    let mut fields: Vec<String> = Vec::new();
                    for e in &a {
                        if let Value::Object(o) = e {
                            for f in o.keys() {
                                if !fields.iter().any(|x| x == f) {
                                    fields.push(f.clone());
                                }
                            }
                        }
                    }
                    for f in fields {
                        let list: Vec<Value> = a
                            .iter()
                            .map(|e| e.get(&f).cloned().unwrap_or(Value::Null))
                            .collect();
                        let key = if prefix.is_empty() {
                            Key::TopListField {
                                list: name.clone(),
                                field: f,
                            }
                        } else {
                            Key::Path(format!("{name}.{f}"))
                        };
                        self.set(key, Cell::of(Value::Array(list)));
                    }
                }
                other => self.set(Key::Path(name), Cell::of(other)),
            }
        }
    }

    fn push(&mut self, time: u64, msg: Value) -> Result<(), &'static str> {
        let Value::Object(obj) = msg else {
            return Err("a message is not a JSON object");
        };
        self.times.push(time);
        self.top.extend(obj.keys().cloned());
        self.walk(obj, "");
        Ok(())
    }

    /// The columns by final name, in order of first appearance.
    fn finish(self) -> (Vec<u64>, Vec<(String, Vec<Cell>)>) {
        let n = self.times.len();
        let mut out: Vec<(String, Vec<Cell>)> = Vec::new();
        for (key, mut cells) in self.cols {
            cells.resize_with(n, || Cell::Missing);
            let name = match key {
                Key::Path(p) => p,
                Key::TopListField { list, field } => {
                    if self.top.contains(&field) {
                        format!("{list}.{field}")
                    } else {
                        field
                    }
                }
            };
            match out.iter_mut().find(|(n, _)| *n == name) {
                Some((_, prev)) => {
                    for (p, c) in prev.iter_mut().zip(cells) {
                        if !matches!(c, Cell::Missing) {
                            *p = c;
                        }
                    }
                }
                None => out.push((name, cells)),
            }
        }
        (self.times, out)
    }
}

type Decoded = BTreeMap<String, (Vec<u64>, Vec<(String, Vec<Cell>)>)>;

/// Checks the file with `grp inspect`'s checker and decodes every message it hands over
/// (parsed once, in log order) into its topic's columns. Damage is a `LogError`; a message
/// that is not a JSON object is the `Err(String)`.
fn decode(
    path: &std::path::Path,
    topics: Option<&[String]>,
) -> Result<Result<Decoded, String>, LogError> {
    let mut acc: BTreeMap<String, TopicCols> = BTreeMap::new();
    let mut bad: Option<String> = None;
    let mut sink = |topic: &str, time: u64, value: Value| {
        if bad.is_some() || topics.is_some_and(|t| !t.iter().any(|t| t == topic)) {
            return;
        }
        let cols = match acc.get_mut(topic) {
            Some(c) => c,
            None => acc.entry(topic.to_owned()).or_default(),
        };
        if let Err(e) = cols.push(time, value) {
            bad = Some(format!("{topic}: message {}: {e}", cols.times.len() + 1));
        }
    };
    inspect_with(path, &mut sink)?;
    if let Some(e) = bad {
        return Ok(Err(e));
    }
    Ok(Ok(acc.into_iter().map(|(t, c)| (t, c.finish())).collect()))
}

fn number(v: &Value) -> Option<Option<f64>> {
    match v {
        Value::Null => Some(None),
        Value::Number(n) => Some(Some(n.as_f64().unwrap_or(f64::NAN))),
        _ => None,
    }
}

/// One column as a numpy array (see the module doc for the types).
fn column<'py>(
    py: Python<'py>,
    np: &Bound<'py, PyModule>,
    cells: Vec<Cell>,
) -> PyResult<Bound<'py, PyAny>> {
    let n = cells.len();
    let present = || cells.iter().filter(|c| !matches!(c, Cell::Missing));
    let complete = present().count() == n;
    if complete && n > 0 && present().all(|c| matches!(c, Cell::Bool(_))) {
        let v: Vec<bool> = cells
            .iter()
            .map(|c| matches!(c, Cell::Bool(true)))
            .collect();
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    if present().all(|c| matches!(c, Cell::Int(_) | Cell::Float(_))) {
        if complete && present().all(|c| matches!(c, Cell::Int(_))) {
            let v: Vec<i64> = cells
                .iter()
                .map(|c| if let Cell::Int(i) = c { *i } else { 0 })
                .collect();
            return Ok(PyArray1::from_vec(py, v).into_any());
        }
        let v: Vec<f64> = cells
            .iter()
            .map(|c| match c {
                Cell::Int(i) => *i as f64,
                Cell::Float(x) => *x,
                _ => f64::NAN,
            })
            .collect();
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    if complete && present().all(|c| matches!(c, Cell::Str(_))) {
        let list = PyList::new(
            py,
            cells
                .iter()
                .map(|c| if let Cell::Str(s) = c { s.as_str() } else { "" }),
        )?;
        let kw = PyDict::new(py);
        kw.set_item("dtype", "str")?;
        return np.getattr("array")?.call((list,), Some(&kw));
    }
    if present().all(|c| matches!(c, Cell::Numbers(_))) {
        let width = present()
            .map(|c| if let Cell::Numbers(a) = c { a.len() } else { 0 })
            .max()
            .unwrap_or(0);
        let mut v = vec![f64::NAN; n * width];
        for (row, c) in cells.iter().enumerate() {
            if let Cell::Numbers(a) = c {
                for (j, x) in a.iter().enumerate() {
                    if let Some(x) = x {
                        v[row * width + j] = *x;
                    }
                }
            }
        }
        return Ok(PyArray1::from_vec(py, v).reshape([n, width])?.into_any());
    }
    // Anything else (the scene's entities): each row's value as its JSON text (None where
    // absent), so that no Python object tree is built per message; `McapTopic.objects`
    // decodes a column on demand.
    let objs = cells
        .iter()
        .map(|c| {
            if matches!(c, Cell::Missing) {
                return py.None();
            }
            let mut text = String::new();
            c.push_json(&mut text);
            pyo3::types::PyString::new(py, &text).into_any().unbind()
        })
        .collect::<Vec<Py<PyAny>>>();
    Ok(PyArray1::from_vec(py, objs).into_any())
}

/// `read_mcap_columns(path, topics=None)` → {topic: {"log_time_ns": uint64 array, field:
/// array, ...}}, the columns of `grp_model.read_mcap`. The file first passes `grp inspect`'s
/// checks (magic, CRCs, indexes, bounded chunk sizes, schemas, every message); damage raises
/// `McapError` with `kind`. The messages are the checker's own (bounded) parse: the mcap
/// crate's reader, which trusts the sizes written in the file, is not used.
#[pyfunction]
#[pyo3(signature = (path, topics=None))]
pub fn read_mcap_columns<'py>(
    py: Python<'py>,
    path: PathBuf,
    topics: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let found = no_panic(py, "read_mcap", || {
        match py.detach(|| decode(&path, topics.as_deref())) {
            Err(LogError::Input(e)) => Err(input_err(py, "McapError", e)),
            Err(e) => Err(log_err(py, &e)),
            Ok(Err(e)) => Err(mcap_err(py, None, format!("{}: {e}", path.display()))),
            Ok(Ok(found)) => Ok(found),
        }
    })?;
    let np = py.import("numpy")?;
    let d = PyDict::new(py);
    no_panic(py, "read_mcap", || {
        for (topic, (times, cols)) in found {
            let t = PyDict::new(py);
            t.set_item("log_time_ns", PyArray1::from_vec(py, times))?;
            for (name, cells) in cols {
                t.set_item(name, column(py, &np, cells)?)?;
            }
            d.set_item(topic, t)?;
        }
        Ok(())
    })?;
    Ok(d)
}
