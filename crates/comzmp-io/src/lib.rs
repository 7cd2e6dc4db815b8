//! comzmp-io (placeholder crate root, filled below).
