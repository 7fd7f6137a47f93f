//! Reading input files with a cap on what is read (issue 14: a 200 MB junk model file cost
//! gigabytes of memory before it was refused, a 200 MB TOML aborted at about 11 GB, and `grp
//! inspect /dev/zero` read until memory ran out).
//!
//! Every model and config file is read through [`read_capped`]: a regular file larger than its cap is
//! refused from its size before a byte is read, and anything else (a pipe, a device) is read
//! at most one byte past the cap. The caps are far above what `grp` writes: a model file of
//! the default pair is about 50 kB and one with 64 + 64 layers (the most a config allows)
//! under 2 MB; a config file is about 1.5 kB.

use std::io::Read;
use std::path::{Path, PathBuf};

/// Largest model file read (`--model`, `--controller`, `grp_model` loaders): 32 MiB.
pub const MAX_MODEL_FILE_BYTES: u64 = 32 << 20;
/// Largest run configuration read (`--config`): 1 MiB.
pub const MAX_CONFIG_FILE_BYTES: u64 = 1 << 20;
// MCAP logs have no cap: `grp inspect` and `grp_model.read_mcap` read them as a stream
// (`crate::mcaplog::inspect`), holding one record at a time.

/// Why an input file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be opened or read.
    #[error("cannot read {what} {}: {source}", path.display())]
    Io {
        /// What the file is (`model`, `config`, `MCAP log`).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than its cap.
    #[error(
        "{what} {} is {}, more than the {} a {what} file may have ({cap_name}): is it the right \
         file?",
        path.display(),
        size.map_or_else(|| "larger".to_string(), |s| format!("{s} bytes")),
        human(*cap)
    )]
    TooLarge {
        /// What the file is.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Its size, when the file system says it (a regular file).
        size: Option<u64>,
        /// The cap, bytes.
        cap: u64,
        /// The cap's name in this module (`MAX_MODEL_FILE_BYTES`, …).
        cap_name: &'static str,
    },
    /// The file is not UTF-8 text.
    #[error(
        "{what} {} is not UTF-8 text (invalid byte at offset {offset}): is it the right file?",
        path.display()
    )]
    NotText {
        /// What the file is.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The offset of the first invalid byte.
        offset: usize,
    },
}

fn human(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b.is_multiple_of(1 << 30) => format!("{} GiB", b >> 30),
        b if b >= 1 << 20 && b.is_multiple_of(1 << 20) => format!("{} MiB", b >> 20),
        b => format!("{b} bytes"),
    }
}

/// Which input, for messages and caps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A model file (JSON).
    Model,
    /// A run configuration (TOML).
    Config,
}

impl Kind {
    /// `(what, cap, cap name)`.
    fn cap(self) -> (&'static str, u64, &'static str) {
        match self {
            Kind::Model => ("model", MAX_MODEL_FILE_BYTES, "MAX_MODEL_FILE_BYTES"),
            Kind::Config => ("config", MAX_CONFIG_FILE_BYTES, "MAX_CONFIG_FILE_BYTES"),
        }
    }
}

/// The bytes of `path`, refusing a file past `kind`'s cap (see the module doc). With
/// `magic`, reading stops after the first `magic.len()` bytes if they differ from it (the
/// caller's own check then says what the file is not), so that e.g. `/dev/zero` given as an
/// MCAP log costs 8 bytes.
pub fn read_capped(path: &Path, kind: Kind, magic: Option<&[u8]>) -> Result<Vec<u8>, InputError> {
    let (what, cap, cap_name) = kind.cap();
    let io = |source| InputError::Io {
        what,
        path: path.to_owned(),
        source,
    };
    let too_large = |size| InputError::TooLarge {
        what,
        path: path.to_owned(),
        size,
        cap,
        cap_name,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::other(
            "it is a directory; give the file inside it",
        )));
    }
    if meta.is_file() && meta.len() > cap {
        return Err(too_large(Some(meta.len())));
    }
    let mut out = Vec::new();
    let mut reader = file.take(cap + 1);
    if let Some(magic) = magic {
        let mut head = vec![0u8; magic.len()];
        let mut got = 0;
        while got < head.len() {
            match reader.read(&mut head[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io(e)),
            }
        }
        head.truncate(got);
        if head != magic {
            return Ok(head);
        }
        out = head;
    }
    reader.read_to_end(&mut out).map_err(io)?;
    if out.len() as u64 > cap {
        return Err(too_large(meta.is_file().then_some(meta.len())));
    }
    Ok(out)
}

/// The text of `path` (UTF-8), through [`read_capped`].
pub fn read_text(path: &Path, kind: Kind) -> Result<String, InputError> {
    let bytes = read_capped(path, kind, None)?;
    String::from_utf8(bytes).map_err(|e| InputError::NotText {
        what: kind.cap().0,
        path: path.to_owned(),
        offset: e.utf8_error().valid_up_to(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_past_its_cap_is_refused_by_its_size_and_names_the_cap() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.toml");
        let f = std::fs::File::create(&p).unwrap();
        f.set_len(MAX_CONFIG_FILE_BYTES + 1).unwrap(); // sparse: no disk, no memory
        let e = read_text(&p, Kind::Config).unwrap_err().to_string();
        assert!(e.contains("1048577 bytes"), "{e}");
        assert!(
            e.contains("1 MiB") && e.contains("MAX_CONFIG_FILE_BYTES"),
            "{e}"
        );
        // At the cap it is read.
        f.set_len(MAX_CONFIG_FILE_BYTES).unwrap();
        assert_eq!(
            read_capped(&p, Kind::Config, None).unwrap().len() as u64,
            MAX_CONFIG_FILE_BYTES
        );
        // The wrong magic stops the read after it.
        let m = dir.path().join("junk.bin");
        std::fs::File::create(&m).unwrap().set_len(1 << 20).unwrap();
        assert_eq!(
            read_capped(&m, Kind::Model, Some(b"\x89MCAP0\r\n")).unwrap(),
            vec![0u8; 8]
        );
    }

    #[test]
    fn not_text_and_directories_say_so() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.json");
        std::fs::write(&p, b"{\"a\": \xff}").unwrap();
        let e = read_text(&p, Kind::Model).unwrap_err().to_string();
        assert!(e.contains("not UTF-8") && e.contains("offset 6"), "{e}");
        let e = read_text(dir.path(), Kind::Model).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        let e = read_text(&dir.path().join("none.json"), Kind::Model)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("cannot read model") && e.contains("No such file"),
            "{e}"
        );
    }
}
