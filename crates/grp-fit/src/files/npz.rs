//! NumPy `.npz` (what `numpy.savez` and `savez_compressed` write): a zip of `.npy` arrays.
//!
//! Each name given to `--obs` / `--act` is an array: one of N values is one column, one of
//! N × k values is k columns `name[0]` … `name[k-1]`. Without names, `observations` (else
//! `obs`) and `actions` (else `act`). Episodes: the per-row array `--episode` names, else an
//! array `episode` (N values, as a CSV episode column), else `episode_starts` (each episode's
//! first row, from 0, increasing) or `lengths` (each episode's rows, summing to N), else one
//! episode. float64, float32 and integer arrays; object (pickled) arrays are refused.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use npyz::{DType, NpyFile, Order, TypeChar};
use zip::ZipArchive;

use super::{Columns, FileError, MAX_ARRAY_BYTES, Role, RowKind, Table, key_of, label_of, resolve};

const NUMBERS: &str = "arrays must be float64, float32 or integers, of 1 or 2 dimensions";

fn corrupt(path: &Path, detail: impl ToString) -> FileError {
    FileError::Corrupt {
        path: path.to_path_buf(),
        format: "NPZ",
        detail: detail.to_string(),
    }
}

/// An array read as f64, with its shape (rows, columns; columns 1 for a 1-D array).
struct Array {
    values: Vec<f64>,
    rows: usize,
    columns: usize,
    two_d: bool,
}

struct Archive<'p> {
    path: &'p Path,
    zip: ZipArchive<File>,
    /// Array names (member names without `.npy`).
    names: Vec<String>,
}

impl Archive<'_> {
    fn array(&mut self, role: Role, name: &str) -> Result<Array, FileError> {
        let path = self.path;
        let mut member = self
            .zip
            .by_name(&format!("{name}.npy"))
            .map_err(|e| corrupt(path, format!("member {name}.npy: {e}")))?;
        if member.size() > MAX_ARRAY_BYTES {
            return Err(corrupt(
                path,
                format!(
                    "member {name}.npy declares {} bytes, more than the {} MiB read",
                    member.size(),
                    MAX_ARRAY_BYTES >> 20
                ),
            ));
        }
        let mut bytes = Vec::new();
        (&mut member)
            .take(MAX_ARRAY_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| corrupt(path, format!("member {name}.npy: {e}")))?;
        let npy = NpyFile::new(&bytes[..])
            .map_err(|e| corrupt(path, format!("member {name}.npy: {e}")))?;
        let wrong = |found: String| FileError::ColumnType {
            path: path.to_path_buf(),
            role,
            column: name.to_string(),
            found,
            need: NUMBERS,
        };
        let shape = npy.shape().to_vec();
        let DType::Plain(ty) = npy.dtype() else {
            return Err(wrong("a structured array".to_string()));
        };
        let size = ty.num_bytes().unwrap_or(0) as u64;
        let supported = matches!(
            (ty.type_char(), size),
            (TypeChar::Float, 4 | 8) | (TypeChar::Int | TypeChar::Uint, 1 | 2 | 4 | 8)
        );
        if !supported || shape.len() > 2 {
            return Err(wrong(format!("of dtype {ty} and shape {shape:?}")));
        }
        // Bound what the header claims by the bytes there are before anything is allocated.
        let count = shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d));
        if count
            .and_then(|c| c.checked_mul(size))
            .is_none_or(|b| b > bytes.len() as u64)
        {
            return Err(corrupt(
                path,
                format!("member {name}.npy: shape {shape:?} is larger than its data"),
            ));
        }
        let (rows, columns) = (
            shape.first().copied().unwrap_or(1) as usize,
            shape.get(1).copied().unwrap_or(1) as usize,
        );
        let fortran = npy.order() == Order::Fortran;
        let read = |e: std::io::Error| corrupt(path, format!("member {name}.npy: {e}"));
        macro_rules! as_f64 {
            ($t:ty) => {
                npy.into_vec::<$t>()
                    .map_err(read)?
                    .into_iter()
                    .map(|v| v as f64)
                    .collect::<Vec<f64>>()
            };
        }
        let mut values = match (ty.type_char(), size) {
            (TypeChar::Float, 8) => npy.into_vec::<f64>().map_err(read)?,
            (TypeChar::Float, _) => as_f64!(f32),
            (TypeChar::Int, 1) => as_f64!(i8),
            (TypeChar::Int, 2) => as_f64!(i16),
            (TypeChar::Int, 4) => as_f64!(i32),
            (TypeChar::Int, _) => as_f64!(i64),
            (TypeChar::Uint, 1) => as_f64!(u8),
            (TypeChar::Uint, 2) => as_f64!(u16),
            (TypeChar::Uint, 4) => as_f64!(u32),
            (_, _) => as_f64!(u64),
        };
        if fortran && shape.len() == 2 {
            values = (0..rows * columns)
                .map(|i| values[(i % columns) * rows + i / columns])
                .collect();
        }
        Ok(Array {
            values,
            rows,
            columns,
            two_d: shape.len() == 2,
        })
    }

    fn has(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }

    /// A per-row array of one column (episode keys, labels, starts, lengths).
    fn one_column(&mut self, role: Role, name: &str) -> Result<Vec<f64>, FileError> {
        let a = self.array(role, name)?;
        if a.two_d && a.columns != 1 {
            return Err(FileError::ColumnType {
                path: self.path.to_path_buf(),
                role,
                column: name.to_string(),
                found: format!("of shape ({}, {})", a.rows, a.columns),
                need: "give a 1-D array, one value per row (or per episode)",
            });
        }
        Ok(a.values)
    }
}

pub(super) fn read(path: &Path, cols: &Columns) -> Result<Table, FileError> {
    let file = File::open(path).map_err(|source| FileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let zip = ZipArchive::new(file).map_err(|e| corrupt(path, e))?;
    let names: Vec<String> = zip
        .file_names()
        .filter_map(|n| {
            n.ok()
                .and_then(|n| n.strip_suffix(".npy").map(str::to_string))
        })
        .collect();
    let mut ar = Archive { path, zip, names };
    let default = |given: &[String], first: &str, second: &str| -> Vec<String> {
        if !given.is_empty() {
            return given.to_vec();
        }
        let name = if ar.has(first) || !ar.has(second) {
            first
        } else {
            second
        };
        vec![name.to_string()]
    };
    let obs = resolve(
        path,
        Role::Obs,
        &default(&cols.obs, "observations", "obs"),
        &ar.names,
    )?;
    let act = resolve(
        path,
        Role::Act,
        &default(&cols.act, "actions", "act"),
        &ar.names,
    )?;
    let (mut obs_names, mut act_names) = (Vec::new(), Vec::new());
    let (mut obs_arrays, mut act_arrays) = (Vec::new(), Vec::new());
    for (role, list, out_names, out_arrays) in [
        (Role::Obs, &obs, &mut obs_names, &mut obs_arrays),
        (Role::Act, &act, &mut act_names, &mut act_arrays),
    ] {
        for name in list {
            let a = ar.array(role, name)?;
            if a.two_d {
                out_names.extend((0..a.columns).map(|k| format!("{name}[{k}]")));
            } else {
                out_names.push(name.clone());
            }
            out_arrays.push((name.clone(), a));
        }
    }
    let rows = obs_arrays.first().map_or(0, |(_, a)| a.rows);
    let ragged = |what: &str, name: &str, len: usize| FileError::Ragged {
        path: path.to_path_buf(),
        detail: format!(
            "{what} {name:?} has {len} rows, {:?} has {rows}",
            obs_arrays.first().map_or("", |(n, _)| n.as_str())
        ),
    };
    for (name, a) in obs_arrays.iter().chain(&act_arrays) {
        if a.rows != rows {
            return Err(ragged("array", name, a.rows));
        }
    }
    let mut table = Table::new(obs_names, act_names, RowKind::Row);
    for (arrays, out) in [(&obs_arrays, &mut table.obs), (&act_arrays, &mut table.act)] {
        for r in 0..rows {
            for (_, a) in arrays.iter() {
                out.extend_from_slice(&a.values[r * a.columns..(r + 1) * a.columns]);
            }
        }
    }
    if let Some(name) = &cols.labels {
        let name = resolve(path, Role::Labels, std::slice::from_ref(name), &ar.names)?.remove(0);
        let v = ar.one_column(Role::Labels, &name)?;
        if v.len() != rows {
            return Err(ragged("labels", &name, v.len()));
        }
        let labels = v.iter().enumerate().map(|(r, &x)| {
            label_of(x).ok_or_else(|| FileError::BadValue {
                path: path.to_path_buf(),
                at: format!("row {r}"),
                column: name.clone(),
                value: x.to_string(),
                why: "is not an integer label",
            })
        });
        table.labels = Some(labels.collect::<Result<_, _>>()?);
    }
    let episode = match &cols.episode {
        Some(name) => {
            Some(resolve(path, Role::Episode, std::slice::from_ref(name), &ar.names)?.remove(0))
        }
        None => ar.has("episode").then(|| "episode".to_string()),
    };
    if let Some(name) = episode {
        let v = ar.one_column(Role::Episode, &name)?;
        if v.len() != rows {
            return Err(ragged("episode", &name, v.len()));
        }
        table.episode = Some((name, v.into_iter().map(key_of).collect()));
    } else if ar.has("episode_starts") {
        let v = ar.one_column(Role::Episode, "episode_starts")?;
        table.starts = Some(starts(path, "episode_starts", &v, rows, false)?);
    } else if let Some(name) = ["lengths", "episode_lengths"]
        .into_iter()
        .find(|n| ar.has(n))
    {
        let v = ar.one_column(Role::Episode, name)?;
        table.starts = Some(starts(path, name, &v, rows, true)?);
    }
    Ok(table)
}

/// Episode starts from `episode_starts` (`lengths` false) or `lengths` (true), checked.
fn starts(
    path: &Path,
    name: &str,
    v: &[f64],
    rows: usize,
    lengths: bool,
) -> Result<Vec<usize>, FileError> {
    let bad = |why: String| FileError::Ragged {
        path: path.to_path_buf(),
        detail: format!("{name}: {why} (for {rows} rows)"),
    };
    let ints: Vec<usize> = v
        .iter()
        .map(|&x| label_of(x).and_then(|i| usize::try_from(i).ok()))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("not all non-negative integers".to_string()))?;
    if ints.is_empty() {
        return Err(bad("empty".to_string()));
    }
    let starts: Vec<usize> = if lengths {
        let mut s = Vec::with_capacity(ints.len());
        let mut at = 0usize;
        for &l in &ints {
            s.push(at);
            at = at.saturating_add(l);
        }
        if ints.contains(&0) {
            return Err(bad("a length is 0".to_string()));
        }
        if at != rows {
            return Err(bad(format!("the lengths sum to {at}")));
        }
        s
    } else {
        if ints[0] != 0 || ints.windows(2).any(|w| w[1] <= w[0]) || ints[ints.len() - 1] >= rows {
            return Err(bad(
                "starts must begin at 0 and increase, each below the row count".to_string(),
            ));
        }
        ints
    };
    Ok(starts)
}
