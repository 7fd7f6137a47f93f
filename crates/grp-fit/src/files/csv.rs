//! CSV: a header row of column names, then one row per time step. Numbers as Rust and Python
//! write them (`1.5`, `-2e-3`, `NaN` is read and refused as not finite); the episode column may
//! hold any text.

use std::path::Path;

use super::{Columns, FileError, Role, RowKind, Table, label_of, resolve};

pub(super) fn read(path: &Path, cols: &Columns) -> Result<Table, FileError> {
    let corrupt = |e: ::csv::Error| match e.kind() {
        ::csv::ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => FileError::Ragged {
            path: path.to_path_buf(),
            detail: format!(
                "line {} has {len} field(s), the header {expected_len}",
                pos.as_ref().map_or(0, |p| p.line())
            ),
        },
        _ => FileError::Corrupt {
            path: path.to_path_buf(),
            format: "CSV",
            detail: e.to_string(),
        },
    };
    let mut reader = ::csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .map_err(|e| match e.into_kind() {
            ::csv::ErrorKind::Io(source) => FileError::Io {
                path: path.to_path_buf(),
                source,
            },
            kind => FileError::Corrupt {
                path: path.to_path_buf(),
                format: "CSV",
                detail: format!("{kind:?}"),
            },
        })?;
    let header: Vec<String> = reader
        .headers()
        .map_err(corrupt)?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let obs = resolve(path, Role::Obs, &cols.obs, &header)?;
    let act = resolve(path, Role::Act, &cols.act, &header)?;
    let one = |role, name: &Option<String>| -> Result<Option<(String, usize)>, FileError> {
        let Some(name) = name else { return Ok(None) };
        let n = resolve(path, role, std::slice::from_ref(name), &header)?;
        let name = n.into_iter().next().unwrap_or_default();
        let i = header.iter().position(|h| *h == name).unwrap_or(0);
        Ok(Some((name, i)))
    };
    let episode = one(Role::Episode, &cols.episode)?;
    let labels = one(Role::Labels, &cols.labels)?;
    let index = |names: &[String]| -> Vec<usize> {
        names
            .iter()
            .map(|n| header.iter().position(|h| h == n).unwrap_or(0))
            .collect()
    };
    let (obs_i, act_i) = (index(&obs), index(&act));
    let mut table = Table::new(obs, act, RowKind::Line);
    let mut keys = Vec::new();
    let mut label_values = Vec::new();
    let mut record = ::csv::StringRecord::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(corrupt(e)),
        }
        let line = record.position().map_or(0, |p| p.line());
        let bad = |column: &str, value: &str, why| FileError::BadValue {
            path: path.to_path_buf(),
            at: format!("line {line}"),
            column: column.to_string(),
            value: value.to_string(),
            why,
        };
        let field = |i: usize| record.get(i).unwrap_or("").trim();
        for (ids, names, out) in [
            (&obs_i, &table.obs_names, &mut table.obs),
            (&act_i, &table.act_names, &mut table.act),
        ] {
            for (&i, name) in ids.iter().zip(names) {
                let s = field(i);
                if s.is_empty() {
                    return Err(bad(name, s, "is empty (a missing value)"));
                }
                out.push(
                    s.parse::<f64>()
                        .map_err(|_| bad(name, s, "is not a number"))?,
                );
            }
        }
        if let Some((_, i)) = &episode {
            keys.push(field(*i).to_string());
        }
        if let Some((name, i)) = &labels {
            let s = field(*i);
            let v = s
                .parse::<i64>()
                .ok()
                .or_else(|| s.parse::<f64>().ok().and_then(label_of))
                .ok_or_else(|| bad(name, s, "is not an integer label"))?;
            label_values.push(v);
        }
        table.tags.push(line);
    }
    if let Some((name, _)) = episode {
        table.episode = Some((name, keys));
    }
    if labels.is_some() {
        table.labels = Some(label_values);
    }
    Ok(table)
}
