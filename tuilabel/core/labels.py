"""Path labels and the label file.

A label is, per frame, one or more paths; a path is an ordered list of up to ten points
(x, y in source pixels, origin top-left), the first nearest the camera. The file is CSV, one row
per point::

    frame,path,point,x,y,source,pid[,width][,decided]

``pid`` is a point's stable identity (tracking, blending and undo match points by it);
``width`` an optional per-path max width; ``decided`` (a consensus file, made by
``tuilabel adjudicate``) how each frame was decided: one of :data:`DECISIONS`, the same on
every row of a frame, empty where not yet decided. A file with only the first five columns reads too
(``source`` defaults to manual, ``pid`` to the point's position).

Writes are atomic (temp file in the same folder, flush + fsync, rename). :class:`LabelStore`
adds an edit journal beside the file, so that a crash loses no committed edit: each edit is
appended and fsynced before the call returns, and the next load replays it.
"""

from __future__ import annotations

import bisect
import csv
import io
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import BadRowsError, LabelFileError, OutputError
from .values import show

MAX_POINTS = 10
SOURCES = ("manual", "tracked", "blended", "copied", "truth")
#: Sources that make a frame a keyframe: a person put the points there.
KEYFRAME_SOURCES = frozenset({"manual", "copied"})
#: How a consensus file's frame was decided: A's paths, B's, their mean line, edited by the
#: adjudicator, or the mean taken without a person (the two agreed well enough).
DECISIONS = ("a", "b", "mean", "edited", "auto")
REQUIRED_COLUMNS = ("frame", "path", "point", "x", "y")
COLUMNS = ("frame", "path", "point", "x", "y", "source", "pid")
#: The columns the reader knows; any other is a team's own, kept as it is.
KNOWN_COLUMNS = COLUMNS + ("width", "decided")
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

    @classmethod
    def trusted(
        cls,
        points: tuple[tuple[float, float], ...],
        ids: tuple[int, ...],
        source: str,
        width: float | None,
    ) -> PathLabel:
        """A path from a reader that has already checked every rule of ``__post_init__``
        (counts, unique ids, source) for a whole file at once: five times quicker."""
        obj = object.__new__(cls)
        d = obj.__dict__
        d["points"], d["ids"], d["source"], d["width"] = points, ids, source, width
        return obj

    @property
    def xy(self) -> np.ndarray:
        """The points as an (N, 2) float array in x, y order."""
        return np.array(self.points, dtype=float).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.points)

    def with_source(self, source: str) -> PathLabel:
        return replace(self, source=source)


#: A path's place in a frame where it has no points (it ended, or was deleted, while a path
#: after it goes on): path numbers are identities across frames. It carries no source.
EMPTY_PATH = PathLabel((), (), "tracked")


@dataclass(frozen=True)
class FrameLabel:
    """The paths of one frame."""

    paths: tuple[PathLabel, ...]

    @classmethod
    def single(cls, points_xy, ids=None, source: str = "manual") -> FrameLabel:
        return cls((PathLabel.from_xy(points_xy, ids, source),))

    @classmethod
    def placed(cls, paths: Iterable[PathLabel | None]) -> FrameLabel | None:
        """Paths by number (None or empty: :data:`EMPTY_PATH` keeps the place), none trailing
        empty; None when no path has points (the frame is unlabeled)."""
        out = [EMPTY_PATH if p is None or len(p) == 0 else p for p in paths]
        while out and len(out[-1]) == 0:
            out.pop()
        return cls(tuple(out)) if out else None

    @property
    def drawn(self) -> dict[int, PathLabel]:
        """The paths with points, by number."""
        return {i: p for i, p in enumerate(self.paths) if len(p)}

    @property
    def is_keyframe(self) -> bool:
        """True when a person placed (or copied) the points of any path here (an empty path,
        holding an ended path's place, has no source of its own)."""
        return any(p.points and p.source in KEYFRAME_SOURCES for p in self.paths)

    @property
    def source(self) -> str:
        """The frame's source: a keyframe source if any path has one, else the first path's
        (paths with points)."""
        full = list(self.drawn.values())
        for p in full:
            if p.source in KEYFRAME_SOURCES:
                return p.source
        return full[0].source if full else "manual"

    def with_source(self, source: str) -> FrameLabel:
        """Every path with points marked ``source`` (an empty one, a place, is left as is)."""
        return FrameLabel(tuple(p.with_source(source) if len(p) else p for p in self.paths))

    def __len__(self) -> int:
        return len(self.paths)


@dataclass
class Labels:
    """All the labels of one video: frame index -> FrameLabel. Frames absent are unlabeled.

    A consensus file (``with_decided``) also says, per frame, how it was decided
    (``decided``: frame -> one of :data:`DECISIONS`; a frame absent is not decided yet)."""

    frames: dict[int, FrameLabel] = field(default_factory=dict)
    decided: dict[int, str] = field(default_factory=dict)
    with_decided: bool = False
    #: A file's own further columns (a team's flags or notes), in their order, and their
    #: cells by point: (frame, path, pid) -> the row's cells. Every rewrite keeps them for
    #: the points still there; a new point's are empty.
    extra_columns: tuple[str, ...] = ()
    extra: dict[tuple[int, int, int], tuple[str, ...]] = field(default_factory=dict)
    #: Edits through :meth:`set` so far (the keyframe list is kept until the next one).
    _version: int = field(default=0, repr=False, compare=False)
    _keyframes: tuple[object, list[int]] = field(default=(None, []), repr=False, compare=False)
    _next_id: tuple[object, int, int] = field(default=(None, 0, 0), repr=False, compare=False)
    _decisions: int = field(default=0, repr=False, compare=False)  # decide() calls so far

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

    def state(self) -> tuple:
        """Changes whenever :meth:`set` or :meth:`decide` does anything (a store that
        wrote or read these labels in this state need not write them again)."""
        return (*self._key(), self._decisions, self.with_decided, self.extra_columns)

    def _key(self) -> tuple[int, int, int]:
        """What the kept keyframes and next id are valid for (direct writes to ``frames``,
        as the readers make while building, change the count)."""
        return (self._version, len(self.frames), id(self.frames))

    def set(self, idx: int, label: FrameLabel | None) -> None:
        was = self._key()
        if label is None or not label.paths:
            self.frames.pop(idx, None)
            self.decided.pop(idx, None)  # no rows left to say it
        else:
            self.frames[int(idx)] = label
        self._version += 1
        now = self._key()
        if self._keyframes[0] == was:  # kept up to date, not made again: one edit, O(log n)
            kf = self._keyframes[1]
            at = bisect.bisect_left(kf, idx)
            there = at < len(kf) and kf[at] == idx
            if label is not None and label.is_keyframe and idx in self.frames:
                if not there:
                    kf.insert(at, int(idx))
            elif there:
                del kf[at]
            self._keyframes = (now, kf)
        key, path_idx, value = self._next_id
        if key == was:  # an id once used stays used: the highest can only grow
            if label is not None and len(label.paths) > path_idx and label.paths[path_idx].ids:
                value = max(value, max(label.paths[path_idx].ids) + 1)
            self._next_id = (now, path_idx, value)

    def decide(self, idx: int, how: str | None) -> None:
        """Mark frame ``idx`` decided ``how`` (one of :data:`DECISIONS`; None: undecided);
        the labels become a consensus file's."""
        if how is not None and how not in DECISIONS:
            raise ValueError(f"decided must be one of {', '.join(DECISIONS)}; got {how!r}")
        self.with_decided = True
        self._decisions += 1
        if how is None or idx not in self.frames:
            self.decided.pop(idx, None)
        else:
            self.decided[int(idx)] = how

    def update(
        self,
        edits: Mapping[int, FrameLabel | None],
        decided: Mapping[int, str | None] | None = None,
    ) -> None:
        for idx, label in edits.items():
            self.set(idx, label)
        for idx, how in (decided or {}).items():
            self.decide(idx, how)

    def keyframes(self) -> list[int]:
        """The keyframes, in order (kept up to date by :meth:`set`: the status line asks
        on every key, and an hour of video has 100,000 frames)."""
        key = self._key()
        if self._keyframes[0] != key:
            self._keyframes = (key, sorted(i for i, f in self.frames.items() if f.is_keyframe))
        return list(self._keyframes[1])

    def first_with_several_paths(self) -> int | None:
        """The first frame holding two paths or more (with points): the schema's two_paths."""
        several = [i for i, f in self.frames.items() if len(f.paths) >= 2 and len(f.drawn) >= 2]
        return min(several) if several else None

    def previous_keyframe(self, idx: int) -> int | None:
        """The nearest keyframe strictly before ``idx``."""
        before = [i for i, f in self.frames.items() if i < idx and f.is_keyframe]
        return max(before) if before else None

    def previous_labeled(self, idx: int) -> int | None:
        """The nearest labeled frame strictly before ``idx``."""
        before = [i for i in self.frames if i < idx]
        return max(before) if before else None

    def next_point_id(self, path_idx: int = 0) -> int:
        """An id no point of path ``path_idx`` has used in any frame (the highest kept
        between edits, as the keyframes are)."""
        key = self._key()
        if self._next_id[:2] != (key, path_idx):
            used = [
                max(f.paths[path_idx].ids)
                for f in self.frames.values()
                if len(f.paths) > path_idx and f.paths[path_idx].ids
            ]
            self._next_id = (key, path_idx, max(used) + 1 if used else 0)
        return self._next_id[2]

    def copy(self) -> Labels:
        return Labels(
            dict(self.frames),
            dict(self.decided),
            self.with_decided,
            self.extra_columns,
            dict(self.extra),
        )


def copy_previous(labels: Labels, idx: int) -> FrameLabel | None:
    """The points of the nearest labeled frame before ``idx``, marked ``copied``.

    Returns None when no frame before ``idx`` is labeled.
    """
    prev = labels.previous_labeled(idx)
    if prev is None:
        return None
    return labels[prev].with_source("copied")


# --------------------------------------------------------------------------- reading

#: The largest frame index a label may name (a frame count fits a 32-bit int).
MAX_FRAME = 2**31 - 2


def format_number(v: float) -> str:
    """A coordinate or width as label files (and our CVAT export) write it: 1/1000 px."""
    s = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


class RowError(Exception):
    """One bad row or journal entry; the message says what is wrong with it."""


def whole_number(raw: object, name: str, hi: int) -> int:
    """A non-negative whole number up to ``hi`` from a CSV cell or a JSON value."""
    if isinstance(raw, bool) or not isinstance(raw, int | str):
        raise RowError(f"{name} {show(raw)} is not a whole number")
    if isinstance(raw, str):
        digits = raw.strip()
        if not digits.lstrip("+-").isdigit() or not digits.isascii():
            raise RowError(f"{name} {show(raw)} is not a whole number")
        if len(digits) > 12:
            raise RowError(f"{name} {show(raw)} is too large (at most {hi})")
        raw = int(digits)
    if raw < 0:
        raise RowError(f"{name} {raw} is negative")
    if raw > hi:
        raise RowError(f"{name} {raw} is too large (at most {hi})")
    return raw


def _real(raw: object, name: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float | str):
        raise RowError(f"{name} {show(raw)} is not a number")
    try:
        v = float(raw)
    except (ValueError, OverflowError):
        raise RowError(f"{name} {show(raw)} is not a number") from None
    if not math.isfinite(v):
        raise RowError(f"{name} {show(raw)} is not a finite number")
    return v


def check_point(
    frame: object,
    path: object,
    point: object,
    x: object,
    y: object,
    source: object = "manual",
    pid: object = None,
    width: object = None,
    size_wh: tuple[int, int] | None = None,
) -> tuple[int, int, int, float, float, str, int | None, float | None]:
    """One point of a label, checked as the reader checks a CSV row; returns it parsed.

    Text (a CSV cell) or numbers (a journal entry) are taken alike. Raises :class:`RowError`.
    """
    f = whole_number(frame, "frame", MAX_FRAME)
    p = whole_number(path, "path", 999)
    i = whole_number(point, "point", 10**6)
    fx, fy = _real(x, "x"), _real(y, "y")
    if not isinstance(source, str):
        raise RowError(f"source {show(source)} is not one of {', '.join(SOURCES)}")
    src = source.strip().lower() or "manual"
    if src not in SOURCES:
        raise RowError(f"source {show(src)} is not one of {', '.join(SOURCES)}")
    ident = None if pid is None or pid == "" else whole_number(pid, "pid", 2**31 - 1)
    wd = None
    if width is not None and width != "":
        try:
            wd = _real(width, "width")
        except RowError:
            raise RowError(f"width {show(width)} is not a number") from None
        if wd < 0:
            raise RowError(f"width {show(width)} must be a number >= 0")
    if i >= MAX_POINTS:
        raise RowError(f"point {i}: a path has at most {MAX_POINTS} points (0..{MAX_POINTS - 1})")
    if size_wh is not None:
        x0, x1, y0, y1 = frame_box(size_wh)
        if not (x0 <= fx <= x1 and y0 <= fy <= y1):
            raise RowError(f"point {outside_text(fx, fy, size_wh)}")
    return f, p, i, fx, fy, src, ident, wd


def frame_box(size_wh: tuple[int, int]) -> tuple[float, float, float, float]:
    """``(x_min, x_max, y_min, y_max)`` a point may take in a ``size_wh`` frame: the pixels,
    and :data:`OUTSIDE_MARGIN_FRAC` of the size beyond them."""
    w, h = size_wh
    mx, my = OUTSIDE_MARGIN_FRAC * w, OUTSIDE_MARGIN_FRAC * h
    return -mx, w - 1 + mx, -my, h - 1 + my


def inside_frame(xy: np.ndarray, size_wh: tuple[int, int]) -> np.ndarray:
    """Which of the points ``xy`` (N, 2) lie where the reader takes them (:func:`frame_box`);
    NaN fails every comparison, so it is outside."""
    x0, x1, y0, y1 = frame_box(size_wh)
    xy = np.asarray(xy, float).reshape(-1, 2)
    return (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)


def outside_text(x: float, y: float, size_wh: tuple[int, int]) -> str:
    return (
        f"({format_number(x)}, {format_number(y)}) lies outside the {size_wh[0]}x{size_wh[1]} frame"
    )


def unreadable_rows(labels: Labels, size_wh: tuple[int, int] | None) -> list[str]:
    """Points of ``labels`` the reader would refuse for a ``size_wh`` frame (outside
    :func:`frame_box`, or not finite), at most a few, worded as the reader words them; empty
    when the file we would write reads back. (Counts, ids and sources are held to the
    reader's rules by :class:`PathLabel` itself.)"""
    out: list[str] = []
    if size_wh is None:
        return out
    for f in sorted(labels.frames):
        for p_idx, path in enumerate(labels.frames[f].paths):
            xy = path.xy
            for i in np.flatnonzero(~inside_frame(xy, size_wh)):
                out.append(f"frame {f} path {p_idx} point {i}: {outside_text(*xy[i], size_wh)}")
                if len(out) >= MAX_REPORTED_ERRORS:
                    return out
        if not 0 <= f <= MAX_FRAME:
            out.append(f"frame {f} is out of range")
    return out


def assemble_path(
    pts: list[tuple[int, float, float, str, int | None, float | None]],
) -> PathLabel:
    """One path from its checked points (point index, x, y, source, pid, width); raises
    :class:`RowError` when ids repeat."""
    pts = sorted(pts, key=lambda r: r[0])
    ids = [pid if pid is not None else i for i, _, _, _, pid, _ in pts]
    if len(set(ids)) != len(ids):
        raise RowError(f"point ids repeat ({ids})")
    sources = {s for *_, s, _, _ in pts}
    source = next((s for s in ("manual", "copied") if s in sources), pts[0][3])
    widths = [w for *_, w in pts if w is not None]
    return PathLabel(
        tuple((x, y) for _, x, y, *_ in pts), tuple(ids), source, widths[0] if widths else None
    )


def csv_error_text(e: csv.Error) -> str:
    """What Python's csv module says, in words for the person whose file it is."""
    if "field larger than field limit" in str(e):
        return f"a field is longer than {csv.field_size_limit()} characters; not a label CSV"
    return f"not CSV ({e})"


def csv_rows(
    text: str, name: str, error: type[Exception] = LabelFileError
) -> Iterator[tuple[int, list[str]]]:
    """``(line number, cells)`` of CSV ``text``, lone CRs ending lines too; the csv module's
    errors (a huge field, a broken quote) as one-line ``error`` naming ``name`` and the line."""
    reader = csv.reader(io.StringIO(text, newline=None))
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as e:
            raise error(f"{name}:{reader.line_num}: {csv_error_text(e)}") from None
        yield reader.line_num, row


@dataclass(frozen=True)
class BadRow:
    """A row the reader refused: its line, its fields as read, and why."""

    line: int
    fields: tuple[str, ...]
    reason: str


def parse_labels(
    text: str,
    name: str,
    size_wh: tuple[int, int] | None,
    bad_rows: list[BadRow] | None = None,
) -> Labels:
    """The labels in ``text``; raises :class:`BadRowsError` naming the bad rows, or with
    ``bad_rows`` given, collects them there and reads the rest (a frame's path whose points
    clash, e.g. repeated ids, is set aside whole)."""
    # Universal newlines: a lone CR (an old Mac, a broken editor) ends a line like LF does.
    reader = csv_rows(text, name)
    first = text[: text.find("\n") + 1]
    _, header = next(csv_rows(text if not first or '"' in first else first, name), (1, None))
    if header is None:
        return Labels()
    header = [h.strip().lower() for h in header]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        got = show(",".join(header)) if any(header) else "an empty line"
        raise LabelFileError(
            f"{name}:1: header lacks column(s) {', '.join(missing)}; expected "
            f"{','.join(COLUMNS)} (got {got})"
        )
    if bad_rows is None and len(text) >= FAST_MIN_BYTES:
        from .labelcsv import read_fast

        fast = read_fast(text, header, size_wh)
        if fast is not None:
            return fast
    next(reader, None)  # the header, read above
    col = {c: header.index(c) for c in header if c}
    extra_columns = tuple(dict.fromkeys(c for c in header if c and c not in KNOWN_COLUMNS))
    extra: dict[tuple[int, int, int], tuple[str, ...]] = {}
    errors: list[str] = []
    n_errors = 0
    seen: dict[tuple[int, int, int], int] = {}
    rows: dict[tuple[int, int], list[tuple[int, float, float, str, int | None, float | None]]]
    rows = {}

    lines_of: dict[tuple[int, int], list[tuple[int, tuple[str, ...]]]] = {}
    decided_at: dict[int, tuple[str | None, int]] = {}  # frame -> (decided, first line)

    def bad(line: int, msg: str, fields=()) -> None:
        nonlocal n_errors
        n_errors += 1
        if len(errors) < MAX_REPORTED_ERRORS:
            errors.append(f"line {line}: {msg}")
        if bad_rows is not None:
            bad_rows.append(BadRow(line, tuple(fields), msg))

    for line_no, row in reader:
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) < len(header):
            bad(line_no, f"{len(row)} fields, expected {len(header)} ({','.join(header)})", row)
            continue

        def cell(c: str, _row=row) -> str:
            return _row[col[c]].strip() if c in col else ""

        try:
            f, p, i, x, y, source, pid, width = check_point(
                cell("frame"),
                cell("path"),
                cell("point"),
                cell("x"),
                cell("y"),
                cell("source"),
                cell("pid"),
                cell("width"),
                size_wh,
            )
        except RowError as e:
            bad(line_no, str(e), row)
            continue
        try:
            how = check_decided(cell("decided"))
        except RowError as e:
            bad(line_no, str(e), row)
            continue
        if f in decided_at and decided_at[f][0] != how:
            was, at = decided_at[f]
            bad(
                line_no,
                f"decided {show(how or '')} but line {at} (frame {f}) says {show(was or '')}: "
                "a frame is decided one way",
                row,
            )
            continue
        key = (f, p, i)
        if key in seen:
            bad(line_no, f"duplicate of line {seen[key]} (frame {f}, path {p}, point {i})", row)
            continue
        seen[key] = line_no
        decided_at.setdefault(f, (how, line_no))
        if extra_columns:
            cells = tuple(row[col[c]] for c in extra_columns)
            if any(cells):
                extra[(f, p, pid if pid is not None else i)] = cells
        rows.setdefault((f, p), []).append((i, x, y, source, pid, width))
        lines_of.setdefault((f, p), []).append((line_no, tuple(row)))

    if n_errors and bad_rows is None:
        more = f"; and {n_errors - len(errors)} more" if n_errors > len(errors) else ""
        raise BadRowsError(
            f"{name}: {n_errors} bad row(s): " + "; ".join(errors) + more, n_errors, name
        )

    by_frame: dict[int, dict[int, PathLabel]] = {}
    for (f, p), pts in rows.items():
        try:
            by_frame.setdefault(f, {})[p] = assemble_path(pts)
        except RowError as e:
            if bad_rows is None:
                n = len(lines_of[(f, p)])
                raise BadRowsError(f"{name}: frame {f}, path {p}: {e}", n, name) from None
            for line_no, fields in lines_of[(f, p)]:
                bad_rows.append(BadRow(line_no, fields, f"frame {f}, path {p}: {e}"))
    for f in [f for f, paths in by_frame.items() if not paths]:
        del by_frame[f]
    labels = Labels(with_decided="decided" in col, extra_columns=extra_columns, extra=extra)
    for f, paths in by_frame.items():
        # Path numbers are identities across frames: a frame without path 0 but with path 1
        # (path 0 lost there, or not yet drawn) keeps path 1 in its place, after an empty one.
        labels.frames[f] = FrameLabel.placed(paths.get(p) for p in range(max(paths) + 1))
        how = decided_at.get(f, (None, 0))[0]
        if how is not None:
            labels.decided[f] = how
    return labels


def check_decided(raw: object) -> str | None:
    """A ``decided`` cell (or journal value): one of :data:`DECISIONS`, or None when empty."""
    if raw is None or raw == "":
        return None
    if not isinstance(raw, str) or raw.strip().lower() not in DECISIONS:
        raise RowError(f"decided {show(raw)} is not one of {', '.join(DECISIONS)} (or empty)")
    return raw.strip().lower()


def read_text_file(p: Path, what: str) -> str:
    """The UTF-8 text of ``p`` (a BOM dropped), or one-line errors naming ``p``."""
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise LabelFileError(f"{p}: no such {what}") from None
    except IsADirectoryError:
        raise LabelFileError(f"{p}: is a folder, expected a {what}") from None
    except PermissionError:
        raise LabelFileError(f"{p}: permission denied") from None
    except OSError as e:
        raise LabelFileError(f"{p}: cannot read ({e.strerror or e})") from None
    kind = "text XML file" if "XML" in what else "text CSV file"
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise LabelFileError(f"{p}: not a {kind} (byte {e.start} is not UTF-8)") from None
    if "\x00" in text:
        raise LabelFileError(f"{p}: not a {kind} (contains NUL bytes)")
    return text


def read_labels(path: str | os.PathLike[str], size_wh: tuple[int, int] | None = None) -> Labels:
    """Read and validate a label file.

    ``size_wh`` (the video's size) enables the check that points lie inside the frame.
    Raises LabelFileError naming the file and the first bad lines.
    """
    p = Path(path)
    return parse_labels(read_text_file(p, "label file"), str(p), size_wh)


#: From this many frames on, labels are read and written by the vectorised fast path
#: (:mod:`.labelcsv`): same labels, same text.
FAST_MIN_BYTES = 200_000
FAST_MIN_FRAMES = 2_000


def format_labels(labels: Labels) -> str:
    """The CSV text of ``labels`` (rows sorted by frame, path, point)."""
    text = checked_text(labels, None)
    assert text is not None
    return text


def checked_text(
    labels: Labels, size_wh: tuple[int, int] | None, columns: tuple[str, ...] | None = None
) -> str | None:
    """:func:`format_labels`, or None when a point lies where the reader refuses it in a
    ``size_wh`` frame (:func:`unreadable_rows` says which): checked on the way. ``columns``:
    those to write (default :func:`written_columns`; some of a file's frames, written with
    the whole file's)."""
    if len(labels.frames) >= FAST_MIN_FRAMES and not labels.extra_columns:
        from .labelcsv import format_fast

        return format_fast(labels, size_wh, columns)
    if unreadable_rows(labels, size_wh):
        return None
    return format_slow(labels, columns)


def written_columns(labels: Labels) -> tuple[str, ...]:
    """The columns ``labels`` are written with, before a file's own further ones: ``width``
    where a path has one, ``decided`` in a consensus file."""
    with_width = any(p.width is not None for f in labels.frames.values() for p in f.paths)
    with_decided = labels.with_decided or bool(labels.decided)
    return COLUMNS + (("width",) if with_width else ()) + (("decided",) if with_decided else ())


def header_line(labels: Labels, columns: tuple[str, ...] | None = None) -> str:
    """The first line of ``labels``' file, its newline included."""
    cols = (columns or written_columns(labels)) + tuple(map(quote_cell, labels.extra_columns))
    return ",".join(cols) + "\n"


def format_slow(labels: Labels, columns: tuple[str, ...] | None = None) -> str:
    """:func:`format_labels` row by row (the reference the fast path is tested against)."""
    cols = columns or written_columns(labels)
    with_width, with_decided = "width" in cols, "decided" in cols
    extras = labels.extra_columns
    out = [header_line(labels, cols)[:-1]]
    blank = "," * len(extras)
    for f in sorted(labels.frames):
        dcol = "," + labels.decided.get(f, "") if with_decided else ""
        for p_idx, path in enumerate(labels.frames[f].paths):
            wcol = (
                ("," + ("" if path.width is None else format_number(path.width)))
                if with_width
                else ""
            )
            tail = wcol + dcol
            for i, ((x, y), pid) in enumerate(zip(path.points, path.ids, strict=True)):
                more = ""
                if extras:
                    cells = labels.extra.get((f, p_idx, pid))
                    more = "," + ",".join(map(quote_cell, cells)) if cells else blank
                out.append(
                    f"{f},{p_idx},{i},{format_number(x)},{format_number(y)},{path.source},{pid}"
                    f"{tail}{more}"
                )
    return "\n".join(out) + "\n"


def quote_cell(text: str) -> str:
    """A cell as CSV writes it: quoted (quotes doubled) when it holds a comma, a quote or a
    line end, else as it is."""
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


def atomic_write_text(path: str | os.PathLike[str], text: str | bytes) -> None:
    """Write ``text`` (or UTF-8 bytes) to ``path`` so that the file is either the old one or
    the new one, whole.

    Temp file in the same folder, flush + fsync, rename over the target, fsync the folder.
    """
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    try:
        _atomic_write(p, folder, text)
    except OSError as e:  # name the file the user gave, not our temp file
        raise OutputError(
            f"{p}: cannot write ({e.strerror or e}); the old file is unchanged"
        ) from e
    fsync_dir(folder)


def _atomic_write(p: Path, folder: Path, text: str | bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text if isinstance(text, bytes) else text.encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes 0600 files: keep the old file's mode, or give a new one the usual.
        os.chmod(tmp, p.stat().st_mode & 0o777 if p.exists() else 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def fsync_dir(folder: Path) -> None:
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
