//! A recording on disk, whatever its format: its kind by extension, the checks before reading
//! (never a folder, a device, a FIFO or a file too large), the reading itself, and the plates of a
//! C3D file with the notes and warnings a user should read. What `comzmp inspect`, `cop` and
//! `convert` open goes through here.

use crate::c3d::{C3d, C3dError};
use crate::forceplate::{
    PlateError, PlateOptions, PlateSignals, common_vertical_axis, plate_count, plate_info,
    plate_signals,
};
use crate::inspect::TableKind;
use crate::table::{Table, TableError, TextSpec, read_storage, read_text, read_trc};
use std::path::Path;

/// The kinds of recording, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `.c3d`.
    C3d,
    /// A table: OpenSim `.trc`, `.mot`/`.sto`, or delimited text (any other extension).
    Table(TableKind),
}

impl Kind {
    /// The kind of `path` by its extension (case-insensitive).
    pub fn of(path: &Path) -> Self {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("c3d") => Kind::C3d,
            Some("trc") => Kind::Table(TableKind::Trc),
            Some("mot") | Some("sto") => Kind::Table(TableKind::Storage),
            _ => Kind::Table(TableKind::Text),
        }
    }
}

/// Why a recording cannot be opened; each names the file and the fix.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The path names no file.
    #[error("{file}: no such file; check the path")]
    NotFound {
        /// The path given.
        file: String,
    },
    /// The path is not a regular file, or cannot be read.
    #[error("{file}: {reason}")]
    Unreadable {
        /// The path given.
        file: String,
        /// What is wrong and what to do.
        reason: String,
    },
    /// A C3D file that does not read.
    #[error(transparent)]
    C3d(#[from] C3dError),
    /// A plate the file does not describe, or describes wrongly.
    #[error(transparent)]
    Plate(#[from] PlateError),
    /// A table that does not read.
    #[error(transparent)]
    Table(#[from] TableError),
    /// The plates asked for are not in the file, or cannot be combined.
    #[error("{file}: {problem}")]
    Plates {
        /// The file.
        file: String,
        /// What is wrong and what to do.
        problem: String,
    },
}

/// Refuse at once what cannot be a recording: a missing path, a folder, a device, a FIFO or a file
/// too large ([`crate::check_input`], the readers' own check).
pub fn check(path: &Path) -> Result<(), RecordingError> {
    let file = path.display().to_string();
    match crate::check_input(path) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(RecordingError::NotFound { file })
        }
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => Err(RecordingError::Unreadable {
            file,
            reason: e.to_string(),
        }),
        Err(e) => Err(RecordingError::Unreadable {
            file,
            reason: format!("cannot read: {e}"),
        }),
    }
}

/// Read a table file of `kind` (`spec` applies to delimited text).
pub fn read_table(path: &Path, kind: TableKind, spec: &TextSpec) -> Result<Table, RecordingError> {
    let file = path.display().to_string();
    let text = crate::read_input_text(path).map_err(|e| RecordingError::Unreadable {
        file: file.clone(),
        reason: format!("cannot read ({e}); check the path"),
    })?;
    Ok(match kind {
        TableKind::Trc => read_trc(&text, &file)?,
        TableKind::Storage => read_storage(&text, &file)?,
        TableKind::Text => read_text(&text, &file, spec)?,
    })
}

/// The signals of some plates of a C3D file, with what the user should read about them.
#[derive(Debug, Clone)]
pub struct Plates {
    /// `(plate number, signals)`, in the order asked for.
    pub signals: Vec<(usize, PlateSignals)>,
    /// Notes: a baseline taken under load and therefore not subtracted.
    pub notes: Vec<String>,
    /// Warnings: a plate that never carries the load for a COP.
    pub warnings: Vec<String>,
}

impl Plates {
    /// The lab's vertical axis (0 x, 1 y, 2 z) which every plate's normal lies along, for a net
    /// COP; refused (naming the file) when they lie in different planes.
    pub fn vertical_axis(&self, file: &str) -> Result<usize, RecordingError> {
        common_vertical_axis(self.signals.iter().map(|(k, s)| (*k, s.vertical_axis))).map_err(
            |problem| RecordingError::Plates {
                file: file.to_string(),
                problem,
            },
        )
    }
}

/// The signals of plates `numbers` (1-based; empty: every plate) of `c`, named `file` in messages.
/// Refused: a file without plates, a plate it does not have.
pub fn plates_of(
    c: &C3d,
    file: &str,
    numbers: &[usize],
    opts: &PlateOptions,
) -> Result<Plates, RecordingError> {
    let list: Vec<usize> = if numbers.is_empty() {
        (1..=plate_count(c)).collect()
    } else {
        numbers.to_vec()
    };
    if list.is_empty() {
        return Err(RecordingError::Plates {
            file: file.to_string(),
            problem: "the file describes no force platforms".into(),
        });
    }
    let (mut notes, mut warnings, mut signals) = (vec![], vec![], vec![]);
    for &k in &list {
        let info = plate_info(c, k, file)?;
        let s = plate_signals(c, &info, opts);
        notes.extend(s.baseline.skipped_note(k, "--zero as-specified"));
        if !s.cop_m.iter().any(|p| p[0].is_finite()) {
            warnings.push(format!(
                "plate {k} never carries {} N or more: its COP is NaN throughout (check --plates, or lower --min-fz-n)",
                opts.min_fz_n
            ));
        }
        signals.push((k, s));
    }
    Ok(Plates {
        signals,
        notes,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kind_comes_from_the_extension_whatever_its_case() {
        assert_eq!(Kind::of(Path::new("a/T01.C3D")), Kind::C3d);
        assert_eq!(Kind::of(Path::new("m.trc")), Kind::Table(TableKind::Trc));
        for f in ["grf.mot", "com.Sto"] {
            assert_eq!(Kind::of(Path::new(f)), Kind::Table(TableKind::Storage));
        }
        for f in ["quiet.txt", "x.csv", "noext"] {
            assert_eq!(Kind::of(Path::new(f)), Kind::Table(TableKind::Text));
        }
    }

    #[test]
    fn a_missing_path_and_a_folder_are_refused_by_name_before_reading() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("none.c3d");
        let e = check(&missing).unwrap_err();
        assert!(matches!(e, RecordingError::NotFound { .. }), "{e}");
        assert!(e.to_string().contains("none.c3d: no such file"), "{e}");
        let e = check(dir.path()).unwrap_err();
        assert!(e.to_string().contains("it is a folder"), "{e}");
        let e = read_table(&missing, TableKind::Text, &TextSpec::default()).unwrap_err();
        assert!(e.to_string().contains("none.c3d: cannot read"), "{e}");
    }

    #[test]
    fn plates_of_different_planes_have_no_common_vertical() {
        assert_eq!(common_vertical_axis([]), Ok(2));
        assert_eq!(common_vertical_axis([(1, 1), (2, 1)]), Ok(1));
        let e = common_vertical_axis([(1, 2), (2, 2), (3, 0)]).unwrap_err();
        assert!(
            e.contains("plates 1 and 3") && e.contains("along lab z and x"),
            "{e}"
        );
    }
}
