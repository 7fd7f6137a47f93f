//! The one error type of the crate.

/// Formats an optional index for messages (`?` when unknown).
fn opt(v: &Option<usize>) -> String {
    v.map_or_else(|| "?".to_owned(), |v| v.to_string())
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
        "exponent overflow at episode {}, sample {} (sequence {}, step {}), layer {layer} {unit}: \
         exponent {exponent:.4e} exceeds {bound}; weights left unchanged. Hint: {hint}",
        opt(.episode), opt(.sample), opt(.sequence), opt(.step)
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
        "non-finite {what} at episode {}, sample {}, layer {}; weights left unchanged. Hint: {hint}",
        opt(.episode), opt(.sample), opt(.layer)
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
    #[error("model file has format_version {found}; this build reads version {supported} only")]
    UnsupportedVersion {
        /// Version found (as written in the file).
        found: String,
        /// The version this build reads.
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
