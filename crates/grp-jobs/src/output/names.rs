//! The staging directories of this process, so that errors name the output the user gave.

use std::path::Path;

/// Every staging directory of this process (its path and its output's), for [`in_user_terms`].
static STAGED: std::sync::Mutex<Vec<(String, String)>> = std::sync::Mutex::new(Vec::new());

pub(super) fn register_staging(staging: &Path, target: &Path) {
    if let Ok(mut v) = STAGED.lock() {
        v.push((staging.display().to_string(), target.display().to_string()));
        // Nested stagings first (a sweep's cell inside the sweep's), so that the longer
        // path is replaced before its prefix.
        v.sort_by_key(|(s, _)| std::cmp::Reverse(s.len()));
    }
}

/// Forgets a staging directory once it was moved (into place, or aside under a name an error
/// gives): a message naming it then means it.
pub(super) fn unregister_staging(staging: &Path) {
    let staging = staging.display().to_string();
    if let Ok(mut v) = STAGED.lock() {
        v.retain(|(s, _)| *s != staging);
    }
}

/// `msg` with every staging directory of this process replaced by the output it assembles:
/// an error while writing `.run.tmp-1234/model.json` names `run/model.json`, the path the
/// user gave (the staging is an implementation detail, and is gone once the run fails).
pub fn in_user_terms(msg: &str) -> String {
    let mut out = msg.to_string();
    if let Ok(v) = STAGED.lock() {
        for (staging, target) in v.iter() {
            if out.contains(staging.as_str()) {
                out = out.replace(staging.as_str(), target);
            }
        }
    }
    out
}
