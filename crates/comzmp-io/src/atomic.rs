//! Atomic output files: write to a temporary file beside the target, then rename over it, so a reader
//! never sees a half-written file and a failed run leaves the old file intact.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Errors of output writing.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The output path names one of the inputs.
    #[error("{path}: refusing to overwrite an input file; choose another output path")]
    WouldOverwriteInput {
        /// The output path.
        path: PathBuf,
    },
    /// The output could not be written.
    #[error("{path}: cannot write: {source}; check that the folder exists and is writable")]
    Io {
        /// The output path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Temporary files are created private (0600): give the output the usual 0644, or keep the
/// permissions of the file it replaces.
#[cfg(unix)]
fn set_output_permissions(file: &std::fs::File, path: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let perms = match std::fs::metadata(path) {
        Ok(m) => m.permissions(),
        Err(_) => std::fs::Permissions::from_mode(0o644),
    };
    file.set_permissions(perms)
}

#[cfg(not(unix))]
fn set_output_permissions(_file: &std::fs::File, _path: &Path) -> std::io::Result<()> {
    Ok(())
}

/// Write `bytes` to `path` atomically, refusing when `path` is one of `inputs`.
pub fn write_atomic(path: &Path, bytes: &[u8], inputs: &[&Path]) -> Result<(), WriteError> {
    if inputs.iter().any(|i| crate::same_file(path, i)) {
        return Err(WriteError::WouldOverwriteInput {
            path: path.to_path_buf(),
        });
    }
    let io = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    // The tempfile crate names its temporary file in its errors: report the cause alone (the
    // user asked for `path`, not for ".comzmp-xyz.tmp").
    let plain = |e: std::io::Error| io(std::io::Error::from(e.kind()));
    let mut tmp = tempfile::Builder::new()
        .prefix(".comzmp-")
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(plain)?;
    let tmp_path = tmp.path().to_path_buf();
    in_flight().push(tmp_path.clone());
    let result = (|| {
        tmp.write_all(bytes).map_err(io)?;
        tmp.as_file().sync_all().map_err(io)?;
        set_output_permissions(tmp.as_file(), path).map_err(io)?;
        tmp.persist(path).map_err(|e| io(e.error))?;
        Ok(())
    })();
    in_flight().retain(|p| *p != tmp_path);
    result
}

/// The temporary files being written now (removed when a write ends either way).
fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    static FILES: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    FILES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Remove the temporary files of writes still under way: for an interrupt handler, which ends
/// the process before their destructors run (an interrupted run left `.comzmp-*.tmp` files).
pub fn remove_in_flight() {
    for p in in_flight().drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_refuses_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a.txt");
        write_atomic(&out, b"one", &[]).unwrap();
        write_atomic(&out, b"two", &[]).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"two");
        let err = write_atomic(&out, b"three", &[out.as_path()]).unwrap_err();
        assert!(err.to_string().contains("refusing to overwrite"));
        assert_eq!(std::fs::read(&out).unwrap(), b"two");
        // No temporary file left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
