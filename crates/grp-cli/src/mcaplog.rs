//! MCAP logs (placeholder).
