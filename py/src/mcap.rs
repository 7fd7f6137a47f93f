//! Reading the CLI's MCAP logs: validated by `grp inspect`'s checker, then the JSON messages of
//! each topic are handed to Python (which flattens them into numpy arrays).

use std::collections::BTreeMap;
use std::path::PathBuf;

use grp_cli::mcaplog::inspect_bytes;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::errors::{input_err, log_err, mcap_err, no_panic};

/// Per topic: the log times (ns) and the messages as the text of one JSON array.
type Topics = BTreeMap<String, (Vec<u64>, String)>;

fn messages(bytes: &[u8], topics: Option<&[String]>) -> Result<Topics, String> {
    let stream = mcap::MessageStream::new(bytes).map_err(|e| format!("cannot read: {e}"))?;
    let mut out = Topics::new();
    for (i, msg) in stream.enumerate() {
        let msg = msg.map_err(|e| format!("message {i}: {e}"))?;
        let topic = &msg.channel.topic;
        if let Some(t) = topics
            && !t.iter().any(|t| t == topic)
        {
            continue;
        }
        let text = std::str::from_utf8(&msg.data)
            .map_err(|e| format!("message {i} on {topic}: not UTF-8 JSON: {e}"))?;
        let entry = out
            .entry(topic.clone())
            .or_insert_with(|| (Vec::new(), String::from("[")));
        if !entry.0.is_empty() {
            entry.1.push(',');
        }
        entry.0.push(msg.log_time);
        entry.1.push_str(text);
    }
    for v in out.values_mut() {
        v.1.push(']');
    }
    Ok(out)
}

/// `read_mcap_raw(path, topics=None)` → {topic: (log_time_ns array, JSON text of the list of
/// messages)}. The file first passes `grp inspect`'s checks (magic, CRCs, indexes, bounded
/// chunk sizes, schemas, every message); damage raises `McapError` with `kind`. The check is
/// not optional: the mcap crate's reader trusts the sizes written in the file, and a damaged
/// size makes it try to allocate without bound (an abort, not a panic).
#[pyfunction]
#[pyo3(signature = (path, topics=None))]
pub fn read_mcap_raw<'py>(
    py: Python<'py>,
    path: PathBuf,
    topics: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let bytes = grp_cli::input::read_capped(&path, grp_cli::input::Kind::Mcap, Some(mcap::MAGIC))
        .map_err(|e| input_err(py, "McapError", e))?;
    no_panic(py, "read_mcap", || {
        py.detach(|| inspect_bytes(&path, &bytes).map(|_| ()))
            .map_err(|e| log_err(py, &e))
    })?;
    let found = no_panic(py, "read_mcap", || {
        py.detach(|| messages(&bytes, topics.as_deref()))
            .map_err(|e| mcap_err(py, None, format!("{}: {e}", path.display())))
    })?;
    let d = PyDict::new(py);
    for (topic, (times, text)) in found {
        let t = PyTuple::new(
            py,
            [
                PyArray1::from_vec(py, times).into_any(),
                text.into_pyobject(py)?.into_any(),
            ],
        )?;
        d.set_item(topic, t)?;
    }
    Ok(d)
}
