//! What [`inspect`](super::inspect) found: the per-topic counts, the swings and their time spans,
//! the metadata, and the report's text.

use super::*;

/// Messages of one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicStats {
    /// The topic.
    pub topic: String,
    /// Name of its schema.
    pub schema_name: String,
    /// Number of messages.
    pub message_count: u64,
    /// Log time of the first message (ns), if any.
    pub first_log_time_ns: Option<u64>,
    /// Log time of the last message (ns), if any.
    pub last_log_time_ns: Option<u64>,
}

/// The log-time span of one swing's messages (those with a `swing` field).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SwingSpan {
    /// Swing index.
    pub swing: u32,
    /// Earliest log time (ns).
    pub start_ns: u64,
    /// Latest log time (ns).
    pub end_ns: u64,
    /// Number of messages.
    pub message_count: u64,
}

/// What [`inspect`] found in a file that passed every check. `Display` prints a readable
/// report (summary, topics table, metadata, swings table).
#[derive(Debug, Clone, PartialEq)]
pub struct InspectReport {
    /// The file.
    pub path: PathBuf,
    /// Its size (bytes).
    pub file_size: u64,
    /// The header's profile.
    pub profile: String,
    /// The header's library (the writer).
    pub library: String,
    /// Number of chunks.
    pub chunk_count: u64,
    /// Number of messages.
    pub message_count: u64,
    /// Per-topic statistics, sorted by topic.
    pub topics: Vec<TopicStats>,
    /// Log times of the first and last message (ns), if any.
    pub time_range_ns: Option<(u64, u64)>,
    /// Metadata records in file order: name and entries.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// The `/swingleg/swing` messages, in file order.
    pub swings: Vec<SwingMsg>,
    /// Time spans of the swings, by swing index.
    pub swing_spans: Vec<SwingSpan>,
}

impl InspectReport {
    /// Statistics of `topic`, if the file has it.
    pub fn topic(&self, topic: &str) -> Option<&TopicStats> {
        self.topics.iter().find(|t| t.topic == topic)
    }

    /// Entries of the first metadata record named `name`.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }
}

pub(super) fn secs(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

pub(super) fn one_line(s: &str, max: usize) -> String {
    let first = s.lines().next().unwrap_or("");
    let mut out: String = first.chars().take(max).collect();
    if first.chars().count() > max || s.lines().nth(1).is_some() {
        out.push('…');
    }
    out
}

/// Hex digits of a controller's hash kept in the swings table (the full hash is in the
/// metadata and in `grp inspect --json`).
pub const SHORT_HASH_DIGITS: usize = 12;

/// `learned:<64 hex>` shortened to `learned:<12 hex>…` for the table; other names as they are.
pub fn short_controller(name: &str) -> String {
    match name.split_once(':') {
        Some((kind, hash))
            if hash.len() > SHORT_HASH_DIGITS && hash.chars().all(|c| c.is_ascii_hexdigit()) =>
        {
            format!("{kind}:{}…", &hash[..SHORT_HASH_DIGITS])
        }
        _ => name.to_string(),
    }
}

pub(super) fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.prec$}"))
}

impl fmt::Display for InspectReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file:     {}", self.path.display())?;
        writeln!(
            f,
            "size:     {} bytes, {} chunks, {} messages",
            self.file_size, self.chunk_count, self.message_count
        )?;
        writeln!(f, "writer:   {}", self.library)?;
        match self.time_range_ns {
            Some((a, b)) => writeln!(
                f,
                "time:     {} s .. {} s (log time; {:.3} s)",
                secs(a),
                secs(b),
                (b - a) as f64 * 1e-9
            )?,
            None => writeln!(f, "time:     (no messages)")?,
        }
        writeln!(
            f,
            "checks:   magic, CRCs, summary and indexes, schemas, every message: ok"
        )?;
        writeln!(f)?;
        let w = self
            .topics
            .iter()
            .map(|t| t.topic.len())
            .chain([5])
            .max()
            .unwrap_or(5);
        let sw = self
            .topics
            .iter()
            .map(|t| t.schema_name.len())
            .chain([6])
            .max()
            .unwrap_or(6);
        writeln!(
            f,
            "{:<w$}  {:<sw$}  {:>8}  {:>20}  {:>20}",
            "topic", "schema", "messages", "first (s)", "last (s)"
        )?;
        for t in &self.topics {
            writeln!(
                f,
                "{:<w$}  {:<sw$}  {:>8}  {:>20}  {:>20}",
                t.topic,
                t.schema_name,
                t.message_count,
                t.first_log_time_ns.map_or("-".into(), secs),
                t.last_log_time_ns.map_or("-".into(), secs),
            )?;
        }
        if !self.metadata.is_empty() {
            writeln!(f)?;
            writeln!(f, "metadata:")?;
            for (name, entries) in &self.metadata {
                writeln!(f, "  {name}:")?;
                for (k, v) in entries {
                    writeln!(f, "    {k} = {}", one_line(v, 64))?;
                }
            }
        }
        writeln!(f)?;
        writeln!(f, "swings: {}", self.swings.len())?;
        if !self.swings.is_empty() {
            let cw = self
                .swings
                .iter()
                .map(|s| short_controller(&s.controller).chars().count())
                .chain([10])
                .max()
                .unwrap_or(10);
            writeln!(
                f,
                "{:>5}  {:<cw$}  {:<9}  {:>9}  {:>9}  {:>9}  {:>8}  {:>8}  {:>10}",
                "swing",
                "controller",
                "outcome",
                "tgt (deg)",
                "end (deg)",
                "err (deg)",
                "hip v0",
                "knee v0",
                "duration s"
            )?;
            for s in &self.swings {
                writeln!(
                    f,
                    "{:>5}  {:<cw$}  {:<9}  {:>9.3}  {:>9}  {:>9}  {:>8.3}  {:>8.3}  {:>10.4}",
                    s.swing,
                    short_controller(&s.controller),
                    s.outcome.as_str(),
                    s.alpha_tgt_deg,
                    opt(s.alpha_end_deg, 3),
                    opt(s.error_deg, 3),
                    s.hip_velocity_rad_s,
                    s.knee_velocity_rad_s,
                    s.duration_s
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod short_name_tests {
    use super::short_controller;

    #[test]
    fn a_learned_hash_is_shortened_and_other_names_are_kept() {
        let hash = "0123456789abcdef".repeat(4);
        assert_eq!(
            short_controller(&format!("learned:{hash}")),
            "learned:0123456789ab…"
        );
        assert_eq!(short_controller("target"), "target");
        assert_eq!(short_controller("learned:abc"), "learned:abc");
        assert_eq!(
            short_controller("hip-1:not hex at all"),
            "hip-1:not hex at all"
        );
    }
}
