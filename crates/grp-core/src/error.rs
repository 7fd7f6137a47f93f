//! The one error type of the crate.

/// Where in training something happened, for messages: "at episode 3, sample 17 (sequence 2,
/// step 40)", only the parts that are known, or "outside training" when none is.
fn at(
    episode: &Option<usize>,
    sample: &Option<usize>,
    sequence: &Option<usize>,
    step: &Option<usize>,
) -> String {
    let mut parts = Vec::new();
    if let Some(e) = episode {
        parts.push(format!("episode {e}"));
    }
    if let Some(s) = sample {
        parts.push(format!("sample {s}"));
    }
    let mut out = if parts.is_empty() {
        String::new()
    } else {
        format!("at {}", parts.join(", "))
    };
    match (sequence, step) {
        (Some(q), Some(t)) => out.push_str(&format!(" (sequence {q}, step {t})")),
        (Some(q), None) => out.push_str(&format!(" (sequence {q})")),
        _ => {}
    }
    if out.is_empty() {
        "outside training".to_owned()
    } else {
        out.trim_start().to_owned()
    }
}

/// Everything that can go wrong in `grp-core`. Every message says what to do about it.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum GrpError {
    /// A configuration field is out of range.
    #[error("invalid config: `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// Field name as spelled in the config.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What the valid range is.
        reason: String,
    },
    /// Training data are malformed (shapes, non-finite values, empty).
    #[error("invalid data{}: {reason}", .sequence.map(|s| format!(" (sequence {s})")).unwrap_or_default())]
    InvalidData {
        /// Index of the offending sequence, when one is to blame.
        sequence: Option<usize>,
        /// What is wrong and how to fix it.
        reason: String,
    },
    /// An exponent `s_i = Σ_{j≠i} W_ij x_j` exceeded [`crate::MAX_EXPONENT`]. Weights unchanged.
    #[error(
        "exponent overflow {}, layer {layer} {unit}: exponent {exponent:.4e} exceeds {bound}; \
         weights left unchanged. Hint: {hint}",
        at(.episode, .sample, .sequence, .step)
    )]
    Overflow {
        /// 0-based episode index (None outside training).
        episode: Option<usize>,
        /// 0-based index of the sample within the episode, in processing order (None outside training).
        sample: Option<usize>,
        /// Index of the sequence in the training data (None for direct `update` calls or inference).
        sequence: Option<usize>,
        /// Time step within that sequence.
        step: Option<usize>,
        /// 0-based layer index.
        layer: usize,
        /// `"generator"` or `"rp"`.
        unit: &'static str,
        /// The offending exponent (may be NaN).
        exponent: f64,
        /// The bound it broke.
        bound: f64,
        /// What to try.
        hint: &'static str,
    },
    /// A value that must be finite is not (input, output, weight, γ).
    #[error(
        "non-finite {what} {}{}; weights left unchanged. Hint: {hint}",
        at(.episode, .sample, &None, &None),
        .layer.map(|l| format!(", layer {l}")).unwrap_or_default()
    )]
    NonFinite {
        /// What became non-finite.
        what: String,
        /// 0-based episode index, when training.
        episode: Option<usize>,
        /// 0-based sample index within the episode, when training.
        sample: Option<usize>,
        /// 0-based layer index, when one is to blame.
        layer: Option<usize>,
        /// What to try.
        hint: &'static str,
    },
    /// A model file could not be read (not JSON, wrong field types, inconsistent content).
    #[error("model file: {reason}")]
    ModelFile {
        /// What is wrong.
        reason: String,
    },
    /// A model file of a format version this build does not read.
    #[error(
        "model file has format_version {found}; this build reads versions 1 to {supported} \
         (a newer grp wrote it? upgrade grp)"
    )]
    UnsupportedVersion {
        /// Version found (as written in the file).
        found: String,
        /// The newest version this build reads.
        supported: u32,
    },
    /// A slice or array has the wrong length.
    #[error("shape mismatch: {what}: expected length {expected}, found {found}")]
    ShapeMismatch {
        /// Which value.
        what: String,
        /// Expected length.
        expected: usize,
        /// Found length.
        found: usize,
    },
    /// A model file's content does not match its `content_hash`: it was edited or corrupted.
    #[error(
        "model file content hash mismatch: stored {stored}, computed {computed}; \
         the file was edited or corrupted — regenerate it instead of editing it by hand"
    )]
    HashMismatch {
        /// Hash written in the file.
        stored: String,
        /// Hash of the content as read.
        computed: String,
    },
}
