"""The project's exceptions: one base class, precise subclasses, one-line messages."""

from __future__ import annotations


class TuilabelError(Exception):
    """Base class of every error tuilabel reports to a user.

    The message is a single line that names the file, line or value at fault and what was
    expected. The CLI prints it and exits non-zero; the TUI shows it and stays usable.
    """


class FrameSourceError(TuilabelError):
    """A video or image folder cannot be opened (missing, not a video, empty, ...)."""


class FrameDecodeError(FrameSourceError):
    """One frame of an otherwise readable source failed to decode."""

    def __init__(self, path: object, frame_idx: int, detail: str) -> None:
        self.path = path
        self.frame_idx = frame_idx
        self.detail = detail
        super().__init__(f"{path}: frame {frame_idx} failed to decode ({detail})")

    def __reduce__(self):  # a worker process's error must reach the parent whole
        return type(self), (self.path, self.frame_idx, self.detail)


class LabelFileError(TuilabelError):
    """A label file is malformed; the message lists the first bad lines."""


class BadRowsError(LabelFileError):
    """A label file whose header is sound but some rows are not: the rest can be read once
    those rows are set aside (:func:`tuilabel.core.store.set_aside_bad_rows`)."""

    def __init__(self, message: str, n_rows: int, file: str = "") -> None:
        super().__init__(message)
        self.n_rows = n_rows
        self.file = file

    def __reduce__(self):
        return type(self), (str(self), self.n_rows, self.file)


class TrackingError(TuilabelError):
    """A tracking request cannot run (no points on the start frame, bad range, ...)."""


class LabelLockedError(LabelFileError):
    """The label file is open in another labeler session."""


class LabelFileChangedError(LabelFileError):
    """The label file changed on disk underneath a session that holds edits for it."""


class OutputError(TuilabelError):
    """An output cannot be written (full disk, no permission, it is one of the inputs)."""


class HintsFileError(TuilabelError):
    """A frame hints file (``tuilabel hints -o``'s CSV) has a row that is not one."""
