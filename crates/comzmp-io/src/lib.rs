//! # comzmp-io
//!
//! Reading and writing the files comzmp works with, converting to SI on read:
//!
//! - [`c3d`]: C3D files, every processor and storage format, read into SI units; written as Intel
//!   float files.
//! - [`forceplate`]: force plates (types 1 to 4) to force, moment, COP and free moment in the lab frame,
//!   and the net COP of several plates.
//! - [`inspect`]: what a recording holds and what to watch out for (`comzmp inspect`).
//! - [`phase_csv`]: phase-plane CSV files (`x,xd` states in m and m/s; loci with optional `label` and
//!   `trial` columns), with errors that name the file, the line and the fix.
//! - [`table`]: OpenSim `.sto`/`.mot` and `.trc` files and delimited text (CSV, TSV, white space) with
//!   units in the header or given per column, converted to SI.
//! - [`process`]: a trial's recording to the COM/ZMP state trajectory (filtered, differentiated,
//!   valid start).
//! - [`recording`]: a recording on disk by its kind (C3D or table), checked before it is read, and
//!   the plates of a C3D file with their notes and warnings.
//! - [`region_file`]: the JSON summary of a stable region (`comzmp region --json`).
//! - [`session`]: the session manifest (subject, lab axes, COM source, plates, filter, trials).
//! - [`pipeline`]: the session pipeline of `comzmp identify` as library calls (process, group by
//!   condition, identify, diagnose, bootstrap, assess) and its result files.
//! - [`simulated`]: simulated trials (from `comzmp_core::protocol`) as C3D files with sensor noise.
//! - [`printable`]: text from files made safe for a terminal; [`read_input`]: input files read
//!   whole, never a device, a FIFO or a file over 4 GiB; [`same_file`] and [`file_identity`]: one
//!   notion of "the same file" for inputs, outputs and manifests.
//! - [`atomic`]: outputs written atomically (temporary file in the target folder, then rename), never
//!   over an input.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III (the loci of COM in the phase plane).

pub mod atomic;
pub mod batch;
pub mod c3d;
pub mod forceplate;
pub mod import;
pub mod inspect;
pub mod phase_csv;
pub mod pipeline;
pub mod process;
pub mod recording;
pub mod region_file;
pub mod session;
pub mod simulated;
pub mod sway;
pub mod table;
mod wide;

/// The memory of `v`, taken out of it and emptied, with room for `n` values: how the `_into`
/// functions ([`c3d::read_c3d_into`], [`forceplate::plate_loads_into`], ...) reuse a caller's
/// buffers.
pub(crate) fn emptied<T>(v: &mut Vec<T>, n: usize) -> Vec<T> {
    let mut v = std::mem::take(v);
    v.clear();
    v.reserve_exact(n);
    v
}

/// The largest input file read (bytes): a C3D file of an hour at 2 kHz with 64 analog channels is
/// under 2 GiB; anything larger is a mistake (a disk image, a device) that would exhaust memory.
pub const MAX_INPUT_BYTES: u64 = 4 << 30;

/// Read an input file whole, refusing what is not a regular file (a device such as `/dev/zero`
/// would grow without end, a FIFO would block until a writer appears) and files over
/// [`MAX_INPUT_BYTES`].
pub fn read_input(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let len = check_input(path)?;
    let mut bytes = Vec::with_capacity(len as usize);
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// The message of an error and of each of its sources, joined by ": " (sources whose text the
/// message already holds are left out).
pub fn error_text(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let c = s.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
        source = s.source();
    }
    text
}

/// The identity of a file path: its canonical path where it exists, else the path with `.` and
/// `..` resolved. Computed once per path, it finds duplicates in linear time.
pub fn file_identity(p: &std::path::Path) -> std::path::PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let mut out = std::path::PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir if out.file_name().is_some() => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// True when two paths name the same file ([`file_identity`]).
pub fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    file_identity(a) == file_identity(b)
}

/// What [`read_input`] checks before reading: the path is a regular file of at most
/// [`MAX_INPUT_BYTES`]; its length in bytes.
pub fn check_input(path: &std::path::Path) -> std::io::Result<u64> {
    use std::io::{Error, ErrorKind};
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "it is a folder, not a file: give one file",
        ));
    }
    if !meta.is_file() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "not a regular file (a device or a FIFO): copy the recording to a file first",
        ));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!(
                "{} bytes, over the {} GiB comzmp reads",
                meta.len(),
                MAX_INPUT_BYTES >> 30
            ),
        ));
    }
    Ok(meta.len())
}

/// [`read_input`] as UTF-8 text.
pub fn read_input_text(path: &std::path::Path) -> std::io::Result<String> {
    String::from_utf8(read_input(path)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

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
