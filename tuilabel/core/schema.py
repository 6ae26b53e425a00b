"""The schema file: per (annotator, video), the labeling time and the issues met.

One CSV per dataset folder, one row per (annotator, video)::

    annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes,keys

``issues`` is a ``;``-separated list of the keys in :data:`ISSUES` (the thesis's Table 3.4
categories), empty for none. ``keys`` is the number of keys pressed in the labeler on the
video, empty where it was not counted (rows written before the column, files without it).
Rows are updated in place and the file is written atomically.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass, replace
from pathlib import Path

from .errors import LabelFileError
from .labels import MAX_FRAME, atomic_write_text, csv_rows, read_text_file
from .locking import lock_folder
from .values import BadValue, number, show

COLUMNS = (
    "annotator",
    "video",
    "frames",
    "labeled_frames",
    "keyframes",
    "active_seconds",
    "issues",
    "notes",
    "keys",
)
#: Issue key -> the thesis's name for it (Table 3.4).
ISSUES = {
    "curves": "Curves",
    "glare": "Glare",
    "motion_blur": "Motion blur",
    "open_area": "Open area",
    "obstructions": "Obstructions",
    "fov": "FoV issues",
    "dead_end": "Dead ends",
    "bright_spots": "Bright spots",
    "short_path": "Short path",
    "narrow_path": "Narrow path",
    "two_paths": "Two paths",
}
TWO_PATHS = "two_paths"  # ticked for the annotator when a frame holds two paths
SCHEMA_NAME = "schema.csv"
MAX_FRAMES = MAX_FRAME + 1
#: Active time of one video is at most this (ten years: a larger number is a broken file).
MAX_SECONDS = 3.2e8
#: Keys pressed on one video is at most this (a hundred a second for ten years).
MAX_KEYS = 32_000_000_000


class SchemaError(LabelFileError):
    """A schema file is malformed."""


@dataclass(frozen=True)
class SchemaRow:
    annotator: str
    video: str
    frames: int = 0
    labeled_frames: int = 0
    keyframes: int = 0
    active_seconds: float = 0.0
    issues: tuple[str, ...] = ()
    notes: str = ""
    keys: int | None = None  # keys pressed in the labeler on this video (None: not counted)

    def __post_init__(self) -> None:
        # Text fields as the reader gives them back (it strips cells): what we write, we read.
        for name in ("annotator", "video", "notes"):
            object.__setattr__(self, name, getattr(self, name).strip())
        if self.keys is not None and not (
            isinstance(self.keys, int) and 0 <= self.keys <= MAX_KEYS
        ):  # the reader refuses such a count: never write it
            raise ValueError(f"keys {self.keys!r}: expected a whole number in [0, {MAX_KEYS}]")
        unknown = [i for i in self.issues if i not in ISSUES]
        if unknown:
            raise ValueError(f"unknown issue(s) {', '.join(unknown)}; expected {', '.join(ISSUES)}")

    @property
    def key(self) -> tuple[str, str]:
        return self.annotator, self.video

    @property
    def untouched(self) -> bool:
        """A video opened and left: no frame labeled, no issue, no note. The labeler keeps
        no such row (older ones wrote them); its seconds would be a video labeled in no
        time."""
        return not (self.labeled_frames or self.issues or self.notes)

    def with_issue(self, issue: str, on: bool) -> SchemaRow:
        """This row with ``issue`` switched on or off (order kept as in :data:`ISSUES`)."""
        have = set(self.issues) | {issue} if on else set(self.issues) - {issue}
        return replace(self, issues=tuple(k for k in ISSUES if k in have))


def schema_path(folder: str | os.PathLike[str]) -> Path:
    return Path(folder) / SCHEMA_NAME


def read_schema(path: str | os.PathLike[str]) -> list[SchemaRow]:
    """Read and validate a schema file; a missing file is an empty schema."""
    p = Path(path)
    if not p.exists():
        return []
    try:
        text = read_text_file(p, "schema file")
    except LabelFileError as e:
        raise SchemaError(str(e)) from None
    return parse_schema(text, p)


def parse_schema(text: str, p: Path) -> list[SchemaRow]:
    """The rows of a schema file's ``text`` (``p`` names it in errors)."""
    reader = csv_rows(text, str(p), SchemaError)
    header = [h.strip().lower() for h in next(reader, (1, []))[1]]
    if not header:
        return []
    missing = [c for c in COLUMNS[:2] if c not in header]
    if missing:
        raise SchemaError(
            f"{p}:1: header lacks column(s) {', '.join(missing)}; expected {','.join(COLUMNS)}"
            f" (got {show(','.join(header))})"
        )
    col = {c: i for i, c in enumerate(header)}
    rows: list[SchemaRow] = []
    seen: dict[tuple[str, str], int] = {}
    for line, raw in reader:
        if not raw or all(not c.strip() for c in raw):
            continue

        def get(name: str, default: str = "", _raw=raw) -> str:
            i = col.get(name)
            return _raw[i].strip() if i is not None and i < len(_raw) else default

        try:
            ints = {
                name: int(number(get(name, "0") or "0", name, lo=0, hi=MAX_FRAMES, integer=True))
                for name in ("frames", "labeled_frames", "keyframes")
            }
            secs = float(
                number(get("active_seconds", "0") or "0", "active_seconds", lo=0, hi=MAX_SECONDS)
            )
            issues = tuple(i.strip() for i in get("issues").split(";") if i.strip())
            keys = get("keys")
            n_keys = int(number(keys, "keys", lo=0, hi=MAX_KEYS, integer=True)) if keys else None
            row = SchemaRow(
                get("annotator"),
                get("video"),
                ints["frames"],
                ints["labeled_frames"],
                ints["keyframes"],
                secs,
                issues,
                get("notes"),
                n_keys,
            )
        except (ValueError, BadValue) as e:
            raise SchemaError(f"{p}:{line}: {e}") from None
        if not row.annotator or not row.video:
            raise SchemaError(f"{p}:{line}: annotator and video must not be empty")
        if row.key in seen:
            raise SchemaError(
                f"{p}:{line}: duplicate of line {seen[row.key]} ({row.annotator}, {row.video})"
            )
        seen[row.key] = line
        rows.append(row)
    return rows


def format_schema(rows: list[SchemaRow]) -> str:
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(
            [
                r.annotator,
                r.video,
                r.frames,
                r.labeled_frames,
                r.keyframes,
                f"{r.active_seconds:.1f}",
                ";".join(r.issues),
                r.notes,
                "" if r.keys is None else r.keys,
            ]
        )
    return out.getvalue()


def write_schema(path: str | os.PathLike[str], rows: list[SchemaRow]) -> None:
    keys = [r.key for r in rows]
    if len(set(keys)) != len(keys):  # the reader refuses duplicates: never write them
        raise ValueError(f"schema rows repeat an (annotator, video): {keys}")
    atomic_write_text(path, format_schema(rows))


def update_schema(path: str | os.PathLike[str], row: SchemaRow) -> list[SchemaRow]:
    """Replace the row of (annotator, video) in place, or append it; write atomically.

    Several labelers (one per annotator) share a folder's schema file: the read, change and
    write happen under its lock, so no one's row is lost to another's write."""
    folder = Path(path).parent if str(Path(path).parent) else Path(".")
    fd = lock_folder(folder)
    try:
        rows = read_schema(path)
        for i, r in enumerate(rows):
            if r.key == row.key:
                rows[i] = row
                break
        else:
            rows.append(row)
        write_schema(path, rows)
    finally:
        os.close(fd)
    return rows


def find_row(rows: list[SchemaRow], annotator: str, video: str) -> SchemaRow | None:
    return next((r for r in rows if r.key == (annotator, video)), None)
