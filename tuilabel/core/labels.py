"""Path labels and the label file.

A label is, per frame, one or more paths; a path is an ordered list of up to ten points
(x, y in source pixels, origin top-left), the first nearest the camera. The file is CSV, one row
per point::

    frame,path,point,x,y,source,pid[,width]

``pid`` is a point's stable identity (tracking, blending and undo match points by it);
``width`` an optional per-path max width. A file with only the first five columns reads too
(``source`` defaults to manual, ``pid`` to the point's position).

Writes are atomic (temp file in the same folder, flush + fsync, rename). :class:`LabelStore`
adds an edit journal beside the file, so that a crash loses no committed edit: each edit is
appended and fsynced before the call returns, and the next load replays it.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import LabelFileError, LabelLockedError

MAX_POINTS = 10
SOURCES = ("manual", "tracked", "blended", "copied", "truth")
#: Sources that make a frame a keyframe: a person put the points there.
KEYFRAME_SOURCES = frozenset({"manual", "copied"})
REQUIRED_COLUMNS = ("frame", "path", "point", "x", "y")
COLUMNS = ("frame", "path", "point", "x", "y", "source", "pid")
#: How far (fraction of the frame's width/height) a point may lie outside the frame.
OUTSIDE_MARGIN_FRAC = 0.02
#: At most this many bad rows are named in one error message.
MAX_REPORTED_ERRORS = 5


@dataclass(frozen=True)
class PathLabel:
    """One path: points ordered from the camera outwards, each with a stable id."""

    points: tuple[tuple[float, float], ...]
    ids: tuple[int, ...]
    source: str = "manual"
    width: float | None = None

    def __post_init__(self) -> None:
        if len(self.points) != len(self.ids):
            raise ValueError(f"{len(self.points)} points but {len(self.ids)} ids")
        if len(self.points) > MAX_POINTS:
            raise ValueError(f"a path has at most {MAX_POINTS} points, got {len(self.points)}")
        if len(set(self.ids)) != len(self.ids):
            raise ValueError(f"point ids must be unique within a path, got {self.ids}")
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {', '.join(SOURCES)}; got {self.source!r}")

    @classmethod
    def from_xy(
        cls,
        points_xy: Iterable[Iterable[float]] | np.ndarray,
        ids: Iterable[int] | None = None,
        source: str = "manual",
        width: float | None = None,
    ) -> PathLabel:
        pts = tuple((float(x), float(y)) for x, y in np.asarray(points_xy, float).reshape(-1, 2))
        pid = tuple(int(i) for i in ids) if ids is not None else tuple(range(len(pts)))
        return cls(pts, pid, source, width)

    @property
    def xy(self) -> np.ndarray:
        """The points as an (N, 2) float array in x, y order."""
        return np.array(self.points, dtype=float).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.points)

    def with_source(self, source: str) -> PathLabel:
        return replace(self, source=source)


@dataclass(frozen=True)
class FrameLabel:
    """The paths of one frame."""

    paths: tuple[PathLabel, ...]

    @classmethod
    def single(cls, points_xy, ids=None, source: str = "manual") -> FrameLabel:
        return cls((PathLabel.from_xy(points_xy, ids, source),))

    @property
    def is_keyframe(self) -> bool:
        """True when a person placed (or copied) the points of any path here."""
        return any(p.source in KEYFRAME_SOURCES for p in self.paths)

    @property
    def source(self) -> str:
        """The frame's source: a keyframe source if any path has one, else the first path's."""
        for p in self.paths:
            if p.source in KEYFRAME_SOURCES:
                return p.source
        return self.paths[0].source if self.paths else "manual"

    def with_source(self, source: str) -> FrameLabel:
        return FrameLabel(tuple(p.with_source(source) for p in self.paths))

    def __len__(self) -> int:
        return len(self.paths)


@dataclass
class Labels:
    """All the labels of one video: frame index -> FrameLabel. Frames absent are unlabeled."""

    frames: dict[int, FrameLabel] = field(default_factory=dict)

    def __getitem__(self, idx: int) -> FrameLabel:
        return self.frames[idx]

    def get(self, idx: int) -> FrameLabel | None:
        return self.frames.get(idx)

    def __contains__(self, idx: int) -> bool:
        return idx in self.frames

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[int]:
        return iter(sorted(self.frames))

    def set(self, idx: int, label: FrameLabel | None) -> None:
        if label is None or not label.paths:
            self.frames.pop(idx, None)
        else:
            self.frames[int(idx)] = label

    def update(self, edits: Mapping[int, FrameLabel | None]) -> None:
        for idx, label in edits.items():
            self.set(idx, label)

    def keyframes(self) -> list[int]:
        return sorted(i for i, f in self.frames.items() if f.is_keyframe)

    def previous_keyframe(self, idx: int) -> int | None:
        """The nearest keyframe strictly before ``idx``."""
        before = [i for i, f in self.frames.items() if i < idx and f.is_keyframe]
        return max(before) if before else None

    def previous_labeled(self, idx: int) -> int | None:
        """The nearest labeled frame strictly before ``idx``."""
        before = [i for i in self.frames if i < idx]
        return max(before) if before else None

    def next_point_id(self, path_idx: int = 0) -> int:
        """An id no point of path ``path_idx`` has used in any frame."""
        used = [
            max(f.paths[path_idx].ids)
            for f in self.frames.values()
            if len(f.paths) > path_idx and f.paths[path_idx].ids
        ]
        return max(used) + 1 if used else 0

    def copy(self) -> Labels:
        return Labels(dict(self.frames))


def copy_previous(labels: Labels, idx: int) -> FrameLabel | None:
    """The points of the nearest labeled frame before ``idx``, marked ``copied``.

    Returns None when no frame before ``idx`` is labeled.
    """
    prev = labels.previous_labeled(idx)
    if prev is None:
        return None
    return labels[prev].with_source("copied")


# --------------------------------------------------------------------------- reading


def _fmt(v: float) -> str:
    s = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _parse_rows(
    text: str,
    name: str,
    size_wh: tuple[int, int] | None,
) -> Labels:
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        return Labels()
    header = [h.strip().lower() for h in header]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise LabelFileError(
            f"{name}:1: header lacks column(s) {', '.join(missing)}; expected "
            f"{','.join(COLUMNS)} (got {','.join(header) or 'an empty line'})"
        )
    col = {c: header.index(c) for c in header if c}
    errors: list[str] = []
    n_errors = 0
    seen: dict[tuple[int, int, int], int] = {}
    # (frame, path) -> list of (point, x, y, source, pid, width)
    rows: dict[tuple[int, int], list[tuple[int, float, float, str, int | None, float | None]]]
    rows = {}

    def bad(line: int, msg: str) -> None:
        nonlocal n_errors
        n_errors += 1
        if len(errors) < MAX_REPORTED_ERRORS:
            errors.append(f"line {line}: {msg}")

    for line_no, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) < len(header):
            bad(line_no, f"{len(row)} fields, expected {len(header)} ({','.join(header)})")
            continue

        def cell(c: str, _row=row) -> str:
            return _row[col[c]].strip()

        try:
            vals = {}
            for c in ("frame", "path", "point"):
                raw = cell(c)
                try:
                    vals[c] = int(raw)
                except ValueError:
                    raise _RowError(f"{c} {raw!r} is not a whole number") from None
                if vals[c] < 0:
                    raise _RowError(f"{c} {vals[c]} is negative")
            xy = []
            for c in ("x", "y"):
                raw = cell(c)
                try:
                    v = float(raw)
                except ValueError:
                    raise _RowError(f"{c} {raw!r} is not a number") from None
                if not math.isfinite(v):
                    raise _RowError(f"{c} {raw!r} is not a finite number")
                xy.append(v)
            source = cell("source").lower() if "source" in col and cell("source") else "manual"
            if source not in SOURCES:
                raise _RowError(f"source {source!r} is not one of {', '.join(SOURCES)}")
            pid = None
            if "pid" in col and cell("pid"):
                try:
                    pid = int(cell("pid"))
                except ValueError:
                    raise _RowError(f"pid {cell('pid')!r} is not a whole number") from None
            width = None
            if "width" in col and cell("width"):
                try:
                    width = float(cell("width"))
                except ValueError:
                    raise _RowError(f"width {cell('width')!r} is not a number") from None
                if not math.isfinite(width) or width < 0:
                    raise _RowError(f"width {cell('width')!r} must be a number >= 0")
        except _RowError as e:
            bad(line_no, str(e))
            continue
        f, p, i = vals["frame"], vals["path"], vals["point"]
        if i >= MAX_POINTS:
            bad(line_no, f"point {i}: a path has at most {MAX_POINTS} points (0..{MAX_POINTS - 1})")
            continue
        if size_wh is not None:
            w, h = size_wh
            mx, my = OUTSIDE_MARGIN_FRAC * w, OUTSIDE_MARGIN_FRAC * h
            x, y = xy
            if not (-mx <= x <= w - 1 + mx and -my <= y <= h - 1 + my):
                bad(line_no, f"point ({_fmt(x)}, {_fmt(y)}) lies outside the {w}x{h} frame")
                continue
        key = (f, p, i)
        if key in seen:
            bad(line_no, f"duplicate of line {seen[key]} (frame {f}, path {p}, point {i})")
            continue
        seen[key] = line_no
        rows.setdefault((f, p), []).append((i, xy[0], xy[1], source, pid, width))

    if n_errors:
        more = f"; and {n_errors - len(errors)} more" if n_errors > len(errors) else ""
        raise LabelFileError(f"{name}: {n_errors} bad row(s): " + "; ".join(errors) + more)

    by_frame: dict[int, dict[int, PathLabel]] = {}
    for (f, p), pts in rows.items():
        pts.sort()
        ids = [pid if pid is not None else i for i, _, _, _, pid, _ in pts]
        if len(set(ids)) != len(ids):
            raise LabelFileError(f"{name}: frame {f}, path {p}: point ids repeat ({ids})")
        sources = {s for *_, s, _, _ in pts}
        source = next((s for s in ("manual", "copied") if s in sources), pts[0][3])
        widths = [w for *_, w in pts if w is not None]
        path = PathLabel(
            tuple((x, y) for _, x, y, *_ in pts), tuple(ids), source, widths[0] if widths else None
        )
        by_frame.setdefault(f, {})[p] = path
    labels = Labels()
    for f, paths in by_frame.items():
        labels.frames[f] = FrameLabel(tuple(paths[p] for p in sorted(paths)))
    return labels


class _RowError(Exception):
    pass


def read_labels(path: str | os.PathLike[str], size_wh: tuple[int, int] | None = None) -> Labels:
    """Read and validate a label file.

    ``size_wh`` (the video's size) enables the check that points lie inside the frame.
    Raises LabelFileError naming the file and the first bad lines.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise LabelFileError(f"{p}: no such label file") from None
    except IsADirectoryError:
        raise LabelFileError(f"{p}: is a folder, expected a label CSV file") from None
    except PermissionError:
        raise LabelFileError(f"{p}: permission denied") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise LabelFileError(f"{p}: not a text CSV file (byte {e.start} is not UTF-8)") from None
    if "\x00" in text:
        raise LabelFileError(f"{p}: not a text CSV file (contains NUL bytes)")
    return _parse_rows(text, str(p), size_wh)


def format_labels(labels: Labels) -> str:
    """The CSV text of ``labels`` (rows sorted by frame, path, point)."""
    with_width = any(p.width is not None for f in labels.frames.values() for p in f.paths)
    cols = COLUMNS + (("width",) if with_width else ())
    out = [",".join(cols)]
    for f in sorted(labels.frames):
        for p_idx, path in enumerate(labels.frames[f].paths):
            wcol = ("," + ("" if path.width is None else _fmt(path.width))) if with_width else ""
            for i, ((x, y), pid) in enumerate(zip(path.points, path.ids, strict=True)):
                out.append(f"{f},{p_idx},{i},{_fmt(x)},{_fmt(y)},{path.source},{pid}{wcol}")
    return "\n".join(out) + "\n"


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` so that the file is either the old one or the new one, whole.

    Temp file in the same folder, flush + fsync, rename over the target, fsync the folder.
    """
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes 0600 files: keep the old file's mode, or give a new one the usual.
        os.chmod(tmp, p.stat().st_mode & 0o777 if p.exists() else 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(folder)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    try:
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def write_labels(path: str | os.PathLike[str], labels: Labels) -> None:
    """Write ``labels`` atomically to ``path``."""
    atomic_write_text(path, format_labels(labels))


# --------------------------------------------------------------------------- journal


def _frame_to_json(label: FrameLabel | None) -> object:
    if label is None:
        return None
    return [
        {
            "xy": [list(pt) for pt in p.points],
            "ids": list(p.ids),
            "source": p.source,
            "width": p.width,
        }
        for p in label.paths
    ]


def _frame_from_json(obj: object) -> FrameLabel | None:
    if obj is None:
        return None
    assert isinstance(obj, list)
    return FrameLabel(
        tuple(
            PathLabel(
                tuple((float(x), float(y)) for x, y in p["xy"]),
                tuple(int(i) for i in p["ids"]),
                p.get("source", "manual"),
                p.get("width"),
            )
            for p in obj
        )
    )


def journal_path(label_path: str | os.PathLike[str]) -> Path:
    p = Path(label_path)
    return p.with_name(p.name + ".journal")


class LabelStore:
    """A label file with an edit journal: every committed edit is on disk before it returns.

    ``commit(edits)`` appends one JSON line to ``<file>.journal`` and fsyncs it; ``save()``
    writes the whole file atomically and then drops the journal. Opening a store whose journal
    survived a crash replays it (``recovered`` counts the edits), and a torn last line (a crash
    mid-append) is ignored.
    """

    def __init__(self, path: str | os.PathLike[str], size_wh: tuple[int, int] | None = None):
        self.path = Path(path)
        self.journal = journal_path(self.path)
        self.labels = read_labels(self.path, size_wh) if self.path.exists() else Labels()
        self.recovered = 0
        if self.journal.exists():
            self.recovered = self._replay()
        self._jfh: io.TextIOWrapper | None = None
        self.locked = False

    def _replay(self) -> int:
        n = 0
        with open(self.journal, encoding="utf-8") as fh:
            for line_no, line in enumerate(fh, start=1):
                if not line.endswith("\n"):
                    break  # torn final append: the edit never returned, so it was not committed
                try:
                    entry = json.loads(line)
                    edits = {int(k): _frame_from_json(v) for k, v in entry["frames"].items()}
                except (ValueError, KeyError, TypeError, AssertionError) as e:
                    raise LabelFileError(
                        f"{self.journal}:{line_no}: unreadable journal entry ({e}); the label "
                        "file was left untouched, move the journal away to open it without"
                    ) from None
                self.labels.update(edits)
                n += 1
        return n

    def lock(self) -> None:
        """Hold an exclusive lock on the journal for this process's lifetime (until close).

        A second labeler on the same label file is refused. The lock is the OS's (flock): it
        writes no file of its own and dies with the process, so a crash leaves no stale lock.
        """
        if self._jfh is not None and self.locked:
            return
        if self._jfh is None:
            self._jfh = open(self.journal, "a", encoding="utf-8")
        if sys.platform == "win32":  # pragma: no cover - no flock there
            self.locked = True
            return
        import fcntl

        try:
            fcntl.flock(self._jfh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._jfh.close()
            self._jfh = None
            raise LabelLockedError(
                f"{self.path}: already open in another labeler session (it holds the lock on "
                f"{self.journal.name}); close that session first"
            ) from None
        self.locked = True

    def commit(self, edits: Mapping[int, FrameLabel | None]) -> None:
        """Apply ``edits`` (frame -> label, None to clear) and make them durable."""
        if not edits:
            return
        payload = {"frames": {str(k): _frame_to_json(v) for k, v in edits.items()}}
        line = json.dumps(payload, separators=(",", ":")) + "\n"
        if self._jfh is None:
            self._jfh = open(self.journal, "a", encoding="utf-8")
        self._jfh.write(line)
        self._jfh.flush()
        os.fsync(self._jfh.fileno())
        self.labels.update(edits)

    def save(self) -> None:
        """Write the label file atomically, then drop the journal it now contains.

        While locked, the journal is emptied rather than removed, so the lock stays held.
        """
        write_labels(self.path, self.labels)
        if self.locked and self._jfh is not None:
            self._jfh.flush()
            self._jfh.truncate(0)
            os.fsync(self._jfh.fileno())
            return
        self.close_journal()
        self.journal.unlink(missing_ok=True)
        _fsync_dir(self.path.parent if str(self.path.parent) else Path("."))

    def close(self) -> None:
        """Release the lock; an empty journal is removed first."""
        if self._jfh is not None and self.locked:
            self._jfh.flush()
            if os.fstat(self._jfh.fileno()).st_size == 0:
                self.journal.unlink(missing_ok=True)
        self.close_journal()

    def close_journal(self) -> None:
        if self._jfh is not None:
            self._jfh.close()
            self._jfh = None
        self.locked = False
