//! The native part of the `comzmp` Python package (`comzmp._native`): thin bindings of the
//! library calls the command line makes, numpy arrays in and out. The Python layer
//! (`python/comzmp`) gives them their documented, typed interface, and the exceptions.
//!
//! # Why `deny` and not the workspace's `forbid` of unsafe code
//! PyO3's macros (`#[pyclass]`, `#[pymethods]`, `#[pyfunction]`, `#[pymodule]`) expand to FFI
//! glue that must be `unsafe` and that allows itself the lint; `forbid` cannot be allowed, so this
//! crate denies unsafe code instead: none is written here by hand.
//!
//! # The GIL
//! Every call that reads files, processes, identifies, simulates or classifies more than a
//! handful of states runs with the interpreter detached (`Python::detach`), so other Python threads
//! run meanwhile.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, "Identification of a controller of lateral standing balance"
//! (the paper in `../shared/paper`), sections II-IV.

mod arrays;
mod c3d;
mod errors;
mod filter;
mod region;
mod session;
mod simulate;
mod sway;

use pyo3::prelude::*;

/// comzmp's native module; import `comzmp` instead.
#[pymodule]
#[pyo3(name = "_native")]
mod native {
    #[pymodule_export]
    use super::c3d::{C3dParameters, cop, read_c3d};
    #[pymodule_export]
    use super::filter::butter_filtfilt;
    #[pymodule_export]
    use super::region::StableRegion;
    #[pymodule_export]
    use super::session::{NativeResults, ProcessedTrial, Session, identify};
    #[pymodule_export]
    use super::simulate::simulate;
    #[pymodule_export]
    use super::sway::{sway, sway_measures};

    use pyo3::prelude::*;

    /// The version of comzmp (the Rust workspace's).
    #[pyfunction]
    fn version() -> &'static str {
        env!("CARGO_PKG_VERSION")
    }
}
