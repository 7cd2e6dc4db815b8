//! The library's errors as the Python exceptions of `comzmp._errors` (defined in Python, because
//! each is also a standard exception: `FileError` is an `OSError`, the others `ValueError`s).
//! Messages are the library's, with every cause in the chain (as the command line prints them).

use comzmp_io::c3d::C3dError;
use comzmp_io::pipeline::PipelineError;
use comzmp_io::process::ProcessError;
use comzmp_io::recording::RecordingError;
use comzmp_io::session::SessionError;
use pyo3::PyErr;

/// The exception classes of `comzmp._errors`.
mod py {
    pyo3::import_exception!(comzmp._errors, FileError);
    pyo3::import_exception!(comzmp._errors, FormatError);
    pyo3::import_exception!(comzmp._errors, SessionError);
    pyo3::import_exception!(comzmp._errors, SettingError);
    pyo3::import_exception!(comzmp._errors, DataError);
}
use py::{DataError, FileError, FormatError, SessionError as PySessionError, SettingError};

/// The message of an error and of each of its sources, joined by ": " (sources whose text the
/// message already holds are left out).
pub fn chain(e: &dyn std::error::Error) -> String {
    comzmp_io::error_text(e)
}

/// A setting out of its range.
pub fn setting(message: impl Into<String>) -> PyErr {
    SettingError::new_err(message.into())
}

/// Data that cannot give what was asked.
pub fn data(message: impl Into<String>) -> PyErr {
    DataError::new_err(message.into())
}

/// A file that cannot be read or written.
pub fn file(message: impl Into<String>) -> PyErr {
    FileError::new_err(message.into())
}

/// C3D reading errors.
pub fn c3d(e: C3dError) -> PyErr {
    match &e {
        C3dError::Io { .. } => FileError::new_err(chain(&e)),
        C3dError::Malformed { .. } => FormatError::new_err(chain(&e)),
    }
}

/// Recording errors (opening, C3D, plates, tables).
pub fn recording(e: RecordingError) -> PyErr {
    match e {
        RecordingError::NotFound { .. } | RecordingError::Unreadable { .. } => {
            FileError::new_err(chain(&e))
        }
        RecordingError::C3d(c) => c3d(c),
        RecordingError::Plate(_) | RecordingError::Table(_) => FormatError::new_err(chain(&e)),
        RecordingError::Plates { .. } => DataError::new_err(chain(&e)),
    }
}

/// Sway errors: settings out of range, or data that cannot give the measures.
pub fn sway(e: comzmp_core::sway::SwayError, file: &str) -> PyErr {
    let message = format!("{file}: {}", chain(&e));
    match e {
        comzmp_core::sway::SwayError::Setting(_) | comzmp_core::sway::SwayError::Filter(_) => {
            SettingError::new_err(message)
        }
        _ => DataError::new_err(message),
    }
}

/// Errors reading a COP trajectory: the recording's, or COP columns and axes not named.
pub fn sway_file(e: comzmp_io::sway::SwayFileError) -> PyErr {
    match e {
        comzmp_io::sway::SwayFileError::Recording(r) => recording(r),
        e @ comzmp_io::sway::SwayFileError::Axes { .. } => SettingError::new_err(chain(&e)),
    }
}

/// Manifest errors.
pub fn session(e: SessionError) -> PyErr {
    match &e {
        SessionError::Read { .. } => FileError::new_err(chain(&e)),
        _ => PySessionError::new_err(chain(&e)),
    }
}

/// Manifest errors of a session built from a dict: the manifest made of it follows the message
/// (its lines are the ones the message names).
pub fn session_from_dict(e: &SessionError, text: &str) -> PyErr {
    PySessionError::new_err(format!(
        "{}\n(the manifest made from the dict:)\n{text}",
        chain(e)
    ))
}

/// Processing errors of one trial.
fn process(e: &ProcessError, message: String) -> PyErr {
    match e {
        ProcessError::C3d(C3dError::Io { .. }) => FileError::new_err(message),
        ProcessError::C3d(_) | ProcessError::Plate(_) => FormatError::new_err(message),
        _ => DataError::new_err(message),
    }
}

/// Pipeline errors (processing, identification, settings).
pub fn pipeline(e: PipelineError) -> PyErr {
    let message = chain(&e);
    match &e {
        PipelineError::Trial { source, .. } => process(source, message),
        PipelineError::Identify { .. } => DataError::new_err(message),
        PipelineError::Setting(_) => SettingError::new_err(message),
    }
}

/// Writing errors.
pub fn write(e: comzmp_io::atomic::WriteError) -> PyErr {
    FileError::new_err(chain(&e))
}
