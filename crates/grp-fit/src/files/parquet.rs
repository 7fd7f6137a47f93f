//! Parquet, through its Arrow reader: top-level columns by name, float64, float32 and integer
//! columns as numbers; the episode column may also be text; nulls are refused. Only the named
//! columns are decoded.

use std::fs::File;
use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::types::{
    Float32Type, Float64Type, Int8Type, Int16Type, Int32Type, Int64Type, UInt8Type, UInt16Type,
    UInt32Type, UInt64Type,
};
use arrow_array::{Array, ArrayRef};
use arrow_schema::DataType;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use super::{Columns, FileError, Role, RowKind, Table, key_of, label_of, resolve};

const NUMBERS: &str = "observation, action and label columns must be float64, float32 or integers";

pub(super) fn read(path: &Path, cols: &Columns) -> Result<Table, FileError> {
    // The Parquet decoder is a large body of foreign code fed with the file's bytes: a panic
    // in it on a damaged file is reported as damage, not as a crash of the caller.
    match std::panic::catch_unwind(|| read_unguarded(path, cols)) {
        Ok(r) => r,
        Err(_) => Err(corrupt(path, "the decoder failed on the file's contents")),
    }
}

fn corrupt(path: &Path, detail: impl ToString) -> FileError {
    FileError::Corrupt {
        path: path.to_path_buf(),
        format: "Parquet",
        detail: detail.to_string(),
    }
}

/// One named column: its role, its name and its place in the projected batches.
struct Wanted {
    role: Role,
    name: String,
}

fn read_unguarded(path: &Path, cols: &Columns) -> Result<Table, FileError> {
    let file = File::open(path).map_err(|source| FileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| corrupt(path, e))?;
    let schema = builder.schema().clone();
    let names: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
    let obs = resolve(path, Role::Obs, &cols.obs, &names)?;
    let act = resolve(path, Role::Act, &cols.act, &names)?;
    let mut wanted: Vec<Wanted> = Vec::new();
    for (role, list) in [(Role::Obs, &obs), (Role::Act, &act)] {
        wanted.extend(list.iter().map(|n| Wanted {
            role,
            name: n.clone(),
        }));
    }
    let one = |role, name: &Option<String>| -> Result<Option<String>, FileError> {
        let Some(name) = name else { return Ok(None) };
        Ok(resolve(path, role, std::slice::from_ref(name), &names)?
            .into_iter()
            .next())
    };
    let episode = one(Role::Episode, &cols.episode)?;
    let label = one(Role::Labels, &cols.labels)?;
    for (role, name) in [(Role::Episode, &episode), (Role::Labels, &label)] {
        wanted.extend(name.iter().map(|name| Wanted {
            role,
            name: name.clone(),
        }));
    }
    for w in &wanted {
        let field = schema
            .field_with_name(&w.name)
            .map_err(|e| corrupt(path, e))?;
        let dt = field.data_type();
        let ok = numeric(dt) || (w.role == Role::Episode && text(dt));
        if !ok {
            return Err(FileError::ColumnType {
                path: path.to_path_buf(),
                role: w.role,
                column: w.name.clone(),
                found: dt.to_string(),
                need: if w.role == Role::Episode {
                    "an episode column must be of integers, floats or text"
                } else {
                    NUMBERS
                },
            });
        }
    }
    let indices: Vec<usize> = names
        .iter()
        .enumerate()
        .filter(|(_, n)| wanted.iter().any(|w| w.name == **n))
        .map(|(i, _)| i)
        .collect();
    let mask = ProjectionMask::roots(builder.parquet_schema(), indices);
    let reader = builder
        .with_projection(mask)
        .build()
        .map_err(|e| corrupt(path, e))?;
    let mut table = Table::new(obs, act, RowKind::Row);
    let (mut keys, mut labels) = (Vec::new(), Vec::new());
    let mut first_row = 0usize;
    for batch in reader {
        let batch = batch.map_err(|e| corrupt(path, e))?;
        let rows = batch.num_rows();
        let column = |name: &str| -> Result<&ArrayRef, FileError> {
            batch
                .column_by_name(name)
                .ok_or_else(|| corrupt(path, format!("column {name:?} missing from a batch")))
        };
        let null = |name: &str, r: usize| FileError::BadValue {
            path: path.to_path_buf(),
            at: format!("row {}", first_row + r),
            column: name.to_string(),
            value: "null".to_string(),
            why: "is missing",
        };
        let column_numbers = |name: &str| -> Result<Vec<f64>, FileError> {
            let a = column(name)?;
            let v = numbers(a.as_ref()).unwrap_or_default();
            match (0..rows).find(|&r| a.is_null(r)) {
                Some(r) => Err(null(name, r)),
                None => Ok(v),
            }
        };
        // Row-major: observations then actions of each row.
        for (names, out) in [
            (&table.obs_names, &mut table.obs),
            (&table.act_names, &mut table.act),
        ] {
            let columns = names
                .iter()
                .map(|n| column_numbers(n))
                .collect::<Result<Vec<_>, _>>()?;
            for r in 0..rows {
                out.extend(columns.iter().map(|c| c[r]));
            }
        }
        if let Some(name) = &episode {
            let a = column(name)?;
            if let Some(r) = (0..rows).find(|&r| a.is_null(r)) {
                return Err(null(name, r));
            }
            match numbers(a.as_ref()) {
                Some(v) => keys.extend(v.into_iter().map(key_of)),
                None => keys.extend(texts(a.as_ref())),
            }
        }
        if let Some(name) = &label {
            for (r, v) in column_numbers(name)?.into_iter().enumerate() {
                labels.push(label_of(v).ok_or_else(|| FileError::BadValue {
                    path: path.to_path_buf(),
                    at: format!("row {}", first_row + r),
                    column: name.clone(),
                    value: v.to_string(),
                    why: "is not an integer label",
                })?);
            }
        }
        first_row += rows;
    }
    if let Some(name) = episode {
        table.episode = Some((name, keys));
    }
    if label.is_some() {
        table.labels = Some(labels);
    }
    Ok(table)
}

fn numeric(dt: &DataType) -> bool {
    use DataType::*;
    matches!(
        dt,
        Float64 | Float32 | Int8 | Int16 | Int32 | Int64 | UInt8 | UInt16 | UInt32 | UInt64
    )
}

fn text(dt: &DataType) -> bool {
    matches!(
        dt,
        DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View
    )
}

/// The values of a numeric array as f64 (integers beyond 2^53 rounded), `None` for another type.
fn numbers(a: &dyn Array) -> Option<Vec<f64>> {
    macro_rules! each {
        ($t:ty) => {
            a.as_primitive::<$t>()
                .values()
                .iter()
                .map(|&v| v as f64)
                .collect()
        };
    }
    Some(match a.data_type() {
        DataType::Float64 => a.as_primitive::<Float64Type>().values().to_vec(),
        DataType::Float32 => each!(Float32Type),
        DataType::Int8 => each!(Int8Type),
        DataType::Int16 => each!(Int16Type),
        DataType::Int32 => each!(Int32Type),
        DataType::Int64 => each!(Int64Type),
        DataType::UInt8 => each!(UInt8Type),
        DataType::UInt16 => each!(UInt16Type),
        DataType::UInt32 => each!(UInt32Type),
        DataType::UInt64 => each!(UInt64Type),
        _ => return None,
    })
}

/// The values of a text array.
fn texts(a: &dyn Array) -> Vec<String> {
    let rows = 0..a.len();
    match a.data_type() {
        DataType::Utf8 => rows
            .map(|r| a.as_string::<i32>().value(r).to_string())
            .collect(),
        DataType::LargeUtf8 => rows
            .map(|r| a.as_string::<i64>().value(r).to_string())
            .collect(),
        DataType::Utf8View => rows
            .map(|r| a.as_string_view().value(r).to_string())
            .collect(),
        _ => Vec::new(),
    }
}
