"""The exceptions comzmp raises: one base class, `Error`, and subclasses that are also the standard
exception a caller would catch (`OSError` for files, `ValueError` for values). Every message names
the file, the item and the fix, as the command line does."""


class Error(Exception):
    """Base class of every error comzmp raises."""


class FileError(Error, OSError):
    """A file or folder cannot be read or written (missing, a folder, not writable, an input that
    an output would overwrite)."""


class FormatError(Error, ValueError):
    """A file reads but is not a valid recording (a malformed C3D, a table without its columns, a
    force plate described wrongly)."""


class SessionError(Error, ValueError):
    """A session manifest (or the dict given to `Session.from_dict`) is invalid: an unknown key, a
    value out of range, a trial that names no file."""


class SettingError(Error, ValueError):
    """An argument is out of its range or of the wrong kind (a method that does not exist, a cutoff
    above Nyquist, an empty phase-plane box)."""


class DataError(Error, ValueError):
    """The data cannot give what was asked: a trial too short to filter, a condition that cannot be
    identified, plates that cannot be combined."""
