//! Demonstration files (`docs/fit-files.md`): CSV, Parquet, NumPy `.npz` and MCAP with JSON
//! messages, read into [`Demos`] by [`read_demos`] (the `files` feature; the wheel leaves it
//! off and links none of these readers).
//!
//! Every format is read into the same intermediate: per row, the observation and action values
//! in the order of [`Columns::obs`] and [`Columns::act`], an optional episode key and label, and
//! where the row is in the file (a CSV line, a table row, an MCAP message). Episodes are then
//! cut where the episode key changes; a key that comes back after another episode is an error
//! (rows of one episode must be consecutive), so that a file shuffled by mistake is refused
//! rather than learned as many short episodes. Every error names the file, and the row and
//! column where there is one, and says how to fix it.
//!
//! ```no_run
//! use grp_fit::files::{Columns, read_demos};
//! let cols = Columns {
//!     obs: vec!["x".into(), "v".into()],
//!     act: vec!["u".into()],
//!     episode: Some("run".into()),
//!     ..Columns::default()
//! };
//! let demos = read_demos(std::path::Path::new("demos.csv"), &cols)?;
//! println!("{} episodes", demos.episodes().len());
//! # Ok::<(), grp_fit::files::FileError>(())
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

use crate::demos::{DemoError, Demos, Episode};

mod csv;
mod mcap;
mod npz;
mod parquet;

#[cfg(test)]
mod tests;

/// The file extensions [`read_demos`] reads, in the order its messages list them.
pub const EXTENSIONS: [&str; 4] = ["csv", "parquet", "npz", "mcap"];

/// Largest single array (NumPy `.npy` member) or MCAP record read (bytes): 1 GiB. A larger
/// declared size is refused before it is allocated.
pub const MAX_ARRAY_BYTES: u64 = 1 << 30;

/// Which columns (CSV, Parquet), arrays (`.npz`) or message fields (MCAP) hold what.
///
/// A name ending in `*` stands for every column whose name starts with what precedes it, in
/// the file's order (CSV, Parquet and `.npz` names; not MCAP fields).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Columns {
    /// Observation columns, in the order the model sees them.
    pub obs: Vec<String>,
    /// Action columns, in the order of the model's outputs.
    pub act: Vec<String>,
    /// The column whose value tells the episode: consecutive rows with the same value are one
    /// episode. `None`: the whole file is one episode (`.npz`: see `docs/fit-files.md`).
    pub episode: Option<String>,
    /// A column of integer labels (the expert's phase) to score the layers against.
    pub labels: Option<String>,
    /// MCAP only: the topic whose messages are the rows (default: the topic of the first
    /// observation field when it names one, `/topic.field`).
    pub topic: Option<String>,
}

/// Which flag a column was given to, for messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// `--obs`.
    Obs,
    /// `--act`.
    Act,
    /// `--episode`.
    Episode,
    /// `--labels`.
    Labels,
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Role::Obs => "--obs",
            Role::Act => "--act",
            Role::Episode => "--episode",
            Role::Labels => "--labels",
        })
    }
}

/// Why a demonstration file could not be read, naming the file (and row and column) and
/// saying what to do.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The extension is not one of [`EXTENSIONS`].
    #[error(
        "{}: unknown file type {ext:?}; demonstration files are .csv, .parquet, .npz or .mcap \
         (docs/fit-files.md)",
        path.display()
    )]
    UnknownExtension {
        /// The file.
        path: PathBuf,
        /// Its extension (empty when it has none).
        ext: String,
    },
    /// The file is damaged or not of the format its extension says.
    #[error("{} is not a readable {format} file ({detail}): is it complete and of that format?", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// `CSV`, `Parquet`, `NPZ` or `MCAP`.
        format: &'static str,
        /// What the reader said.
        detail: String,
    },
    /// No column was given for a role that needs one.
    #[error("{}: no {role} column given; name them with {role} (the file has: {})", path.display(), list(available))]
    NoColumns {
        /// The file.
        path: PathBuf,
        /// The flag.
        role: Role,
        /// The columns the file has.
        available: Vec<String>,
    },
    /// A named column is not in the file.
    #[error(
        "{}: no column {column:?} (given to {role}); the file has: {}",
        path.display(),
        list(available)
    )]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The flag it was given to.
        role: Role,
        /// The name given.
        column: String,
        /// The columns (arrays, fields, topics) the file has.
        available: Vec<String>,
    },
    /// A column of a type that cannot be read as numbers (or labels as integers).
    #[error("{}: column {column:?} ({role}) is {found}; {need}", path.display())]
    ColumnType {
        /// The file.
        path: PathBuf,
        /// The flag it was given to.
        role: Role,
        /// The column.
        column: String,
        /// Its type.
        found: String,
        /// What it must be.
        need: &'static str,
    },
    /// A value that is not a number (or, for labels, not an integer), or missing.
    #[error("{}, {at}, column {column:?}: {value:?} {why}; fix or drop the row", path.display())]
    BadValue {
        /// The file.
        path: PathBuf,
        /// Where: `line 12`, `row 11`, `message 11 (log time … ns)`.
        at: String,
        /// The column.
        column: String,
        /// The value as written.
        value: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// NaN or ±inf.
    #[error("{}, {at}, column {column:?}: {value} is not finite; clean or drop the row", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Where.
        at: String,
        /// The column.
        column: String,
        /// The value.
        value: f64,
    },
    /// Columns or arrays of different lengths, or an array field whose length changes.
    #[error("{}: {detail}; give every column one value per row", path.display())]
    Ragged {
        /// The file.
        path: PathBuf,
        /// Which lengths differ.
        detail: String,
    },
    /// The rows of an episode are not consecutive.
    #[error(
        "{}, {at}: episode {value} (column {column:?}) comes back after other episodes; sort \
         the rows by episode or give each episode its own value",
        path.display()
    )]
    EpisodeReappears {
        /// The file.
        path: PathBuf,
        /// Where it comes back.
        at: String,
        /// The episode column.
        column: String,
        /// Its value.
        value: String,
    },
    /// An episode of one row.
    #[error(
        "{}, {at}: episode {value} has 1 row; an episode needs at least 2: drop it or join it to \
         its neighbour",
        path.display()
    )]
    OneRowEpisode {
        /// The file.
        path: PathBuf,
        /// Where the row is.
        at: String,
        /// The episode's value (its index when the file has no episode column).
        value: String,
    },
    /// A field path that does not parse (MCAP).
    #[error("{}: field {field:?} (given to {role}): {why}; write fields as a.b[2].c or /topic.a.b", path.display())]
    FieldSyntax {
        /// The file.
        path: PathBuf,
        /// The flag it was given to.
        role: Role,
        /// The field as given.
        field: String,
        /// What is wrong.
        why: &'static str,
    },
    /// No topic to read the rows from (MCAP).
    #[error(
        "{}: which topic's messages are the rows? Give --topic or name the topic in the first          --obs field (/topic.field); the file has: {}",
        path.display(),
        list(available)
    )]
    NoTopic {
        /// The file.
        path: PathBuf,
        /// Its topics.
        available: Vec<String>,
    },
    /// A topic that is not in the file (MCAP).
    #[error("{}: no topic {topic:?}; the file has: {}", path.display(), list(available))]
    MissingTopic {
        /// The file.
        path: PathBuf,
        /// The topic named.
        topic: String,
        /// Its topics.
        available: Vec<String>,
    },
    /// No row at all.
    #[error("{}: no rows; a demonstration needs at least one episode of 2 rows", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// What [`Demos::new`] refused (episode numbers are 0-based in the order of the file).
    #[error("{}: {source}", path.display())]
    Demos {
        /// The file.
        path: PathBuf,
        /// The check that failed.
        #[source]
        source: DemoError,
    },
}

fn list(names: &[String]) -> String {
    const SHOWN: usize = 40;
    if names.is_empty() {
        return "nothing".to_string();
    }
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(|n| n.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(", … ({} in all)", names.len()));
    }
    s
}

/// Reads the demonstrations in `path`, of the type its extension says ([`EXTENSIONS`]), with
/// the columns `cols` names.
pub fn read_demos(path: &Path, cols: &Columns) -> Result<Demos, FileError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let table = match ext.as_str() {
        "csv" => csv::read(path, cols)?,
        "parquet" => parquet::read(path, cols)?,
        "npz" => npz::read(path, cols)?,
        "mcap" => mcap::read(path, cols)?,
        _ => {
            return Err(FileError::UnknownExtension {
                path: path.to_path_buf(),
                ext,
            });
        }
    };
    table.into_demos(path)
}

/// The topics of an MCAP file's channels, in the order they first appear.
pub fn mcap_topics(path: &Path) -> Result<Vec<String>, FileError> {
    mcap::topics(path)
}

/// Expands `name*` globs against the file's columns and checks that every name exists.
fn resolve(
    path: &Path,
    role: Role,
    names: &[String],
    available: &[String],
) -> Result<Vec<String>, FileError> {
    let mut out = Vec::new();
    for name in names {
        if let Some(prefix) = name.strip_suffix('*') {
            let before = out.len();
            out.extend(available.iter().filter(|a| a.starts_with(prefix)).cloned());
            if out.len() > before {
                continue;
            }
        } else if available.contains(name) {
            out.push(name.clone());
            continue;
        }
        return Err(FileError::MissingColumn {
            path: path.to_path_buf(),
            role,
            column: name.clone(),
            available: available.to_vec(),
        });
    }
    if out.is_empty() && matches!(role, Role::Obs | Role::Act) {
        return Err(FileError::NoColumns {
            path: path.to_path_buf(),
            role,
            available: available.to_vec(),
        });
    }
    Ok(out)
}

/// How rows are numbered in a file's messages.
#[derive(Clone, Copy, Debug)]
enum RowKind {
    /// CSV: the tag is the 1-based line (the header is line 1).
    Line,
    /// Parquet, `.npz`: the tag is the 0-based row.
    Row,
    /// MCAP: the tag is the message's log time (ns); the message is counted from 0.
    Message,
}

/// Rows read from a file, before they are cut into episodes.
struct Table {
    obs_names: Vec<String>,
    act_names: Vec<String>,
    /// N · n, row-major.
    obs: Vec<f64>,
    /// N · J, row-major.
    act: Vec<f64>,
    /// Per row, the episode key, with the column's name.
    episode: Option<(String, Vec<String>)>,
    /// Per row, episode starts given as row indices (`.npz` `episode_starts`/`lengths`).
    starts: Option<Vec<usize>>,
    /// Per row, the label.
    labels: Option<Vec<i64>>,
    kind: RowKind,
    /// MCAP: the rows' topic.
    context: String,
    /// Per row, its tag (see [`RowKind`]); empty for [`RowKind::Row`], where it is the index.
    tags: Vec<u64>,
}

impl Table {
    fn new(obs_names: Vec<String>, act_names: Vec<String>, kind: RowKind) -> Table {
        Table {
            obs_names,
            act_names,
            obs: Vec::new(),
            act: Vec::new(),
            episode: None,
            starts: None,
            labels: None,
            kind,
            context: String::new(),
            tags: Vec::new(),
        }
    }

    fn rows(&self) -> usize {
        self.obs.len() / self.obs_names.len().max(1)
    }

    fn at(&self, row: usize) -> String {
        match self.kind {
            RowKind::Line => format!("line {}", self.tags[row]),
            RowKind::Row => format!("row {row}"),
            RowKind::Message => format!(
                "message {row} on {} (log time {} ns)",
                self.context, self.tags[row]
            ),
        }
    }

    /// Checks the values, cuts the rows into episodes and hands them to [`Demos::new`].
    fn into_demos(self, path: &Path) -> Result<Demos, FileError> {
        let rows = self.rows();
        if rows == 0 {
            return Err(FileError::Empty {
                path: path.to_path_buf(),
            });
        }
        for (values, names) in [(&self.obs, &self.obs_names), (&self.act, &self.act_names)] {
            let width = names.len();
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(FileError::NonFinite {
                    path: path.to_path_buf(),
                    at: self.at(i / width),
                    column: names[i % width].clone(),
                    value: values[i],
                });
            }
        }
        let (starts, keys) = self.episode_starts(path)?;
        let (n, j) = (self.obs_names.len(), self.act_names.len());
        let mut episodes = Vec::with_capacity(starts.len());
        for (e, &s) in starts.iter().enumerate() {
            let end = starts.get(e + 1).copied().unwrap_or(rows);
            if end - s == 1 {
                return Err(FileError::OneRowEpisode {
                    path: path.to_path_buf(),
                    at: self.at(s),
                    value: keys[e].clone(),
                });
            }
            episodes.push(Episode {
                observations: self.obs[s * n..end * n].to_vec(),
                actions: self.act[s * j..end * j].to_vec(),
                labels: self.labels.as_ref().map(|l| l[s..end].to_vec()),
            });
        }
        Demos::new(self.obs_names, self.act_names, episodes).map_err(|source| FileError::Demos {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The first row of each episode and the episode's name for messages.
    fn episode_starts(&self, path: &Path) -> Result<(Vec<usize>, Vec<String>), FileError> {
        if let Some(starts) = &self.starts {
            let keys = (0..starts.len()).map(|e| e.to_string()).collect();
            return Ok((starts.clone(), keys));
        }
        let Some((column, values)) = &self.episode else {
            return Ok((vec![0], vec!["0".to_string()]));
        };
        let mut starts = vec![0];
        let mut keys = vec![values[0].clone()];
        let mut seen = std::collections::HashSet::from([values[0].as_str()]);
        for (r, v) in values.iter().enumerate().skip(1) {
            if *v != values[r - 1] {
                if !seen.insert(v.as_str()) {
                    return Err(FileError::EpisodeReappears {
                        path: path.to_path_buf(),
                        at: self.at(r),
                        column: column.clone(),
                        value: v.clone(),
                    });
                }
                starts.push(r);
                keys.push(v.clone());
            }
        }
        Ok((starts, keys))
    }
}

/// A label from a float: it must be an integer.
fn label_of(v: f64) -> Option<i64> {
    (v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15).then_some(v as i64)
}

/// A float written as an episode key: integral floats as integers (`3.0` and `3` are the same
/// episode).
fn key_of(v: f64) -> String {
    match label_of(v) {
        Some(i) => i.to_string(),
        None => v.to_string(),
    }
}
