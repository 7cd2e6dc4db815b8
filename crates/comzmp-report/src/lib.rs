//! comzmp-report (placeholder crate root, filled below).
