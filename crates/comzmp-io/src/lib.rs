//! # comzmp-io
//!
//! Reading and writing the files comzmp works with, converting to SI on read:
//!
//! - [`c3d`]: C3D files, every processor and storage format, read into SI units; written as Intel
//!   float files.
//! - [`forceplate`]: force plates (types 1 to 4) to force, moment, COP and free moment in the lab frame,
//!   and the net COP of several plates.
//! - [`phase_csv`]: phase-plane CSV files (`x,xd` states in m and m/s; loci with optional `label` and
//!   `trial` columns), with errors that name the file, the line and the fix.
//! - [`table`]: OpenSim `.sto`/`.mot` and `.trc` files and delimited text (CSV, TSV, white space) with
//!   units in the header or given per column, converted to SI.
//! - [`process`]: a trial's recording to the COM/ZMP state trajectory (filtered, differentiated,
//!   valid start).
//! - [`session`]: the session manifest (subject, lab axes, COM source, plates, filter, trials).
//! - [`simulated`]: simulated trials (from `comzmp_core::protocol`) as C3D files with sensor noise.
//! - [`printable`]: text from files made safe for a terminal.
//! - [`atomic`]: outputs written atomically (temporary file in the target folder, then rename), never
//!   over an input.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III (the loci of COM in the phase plane).

pub mod atomic;
pub mod c3d;
pub mod forceplate;
pub mod phase_csv;
pub mod process;
pub mod session;
pub mod simulated;
pub mod table;

/// `s` with every control character other than newline written as an escape (`\u{1b}` for ESC):
/// labels, units and parameter names come from files, and an escape sequence in one must not
/// reach a terminal or a CSV header raw.
pub fn printable(s: &str) -> std::borrow::Cow<'_, str> {
    if !s.chars().any(|c| c.is_control() && c != '\n') {
        return std::borrow::Cow::Borrowed(s);
    }
    std::borrow::Cow::Owned(
        s.chars()
            .map(|c| {
                if c.is_control() && c != '\n' {
                    c.escape_unicode().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect(),
    )
}
