//! The number formats of the claims and the report. Every number is formatted from
//! [`Results`](super::Results) with one of these helpers, so that the report shows exactly
//! what `results.json` holds.

/// Two decimals (N·m, degrees, fractions).
pub fn two_decimals(v: f64) -> String {
    format!("{v:.2}")
}

/// Three decimals (times in s, responsibilities).
pub fn three_decimals(v: f64) -> String {
    format!("{v:.3}")
}

/// [`two_decimals`], or "—" when there is no value.
pub(super) fn two_decimals_or_dash(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), two_decimals)
}

pub(super) fn list(v: &[f64], f: fn(f64) -> String) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.iter().map(|&x| f(x)).collect::<Vec<_>>().join(", ")
    }
}

pub(super) fn layer_list(v: &[usize]) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

pub(super) fn times_list(v: &[f64]) -> String {
    const SHOWN: usize = 8;
    let mut s = list(&v[..v.len().min(SHOWN)], three_decimals);
    if v.len() > SHOWN {
        s.push_str(", …");
    }
    s
}
