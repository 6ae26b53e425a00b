"""The schema file: per (annotator, video), the labeling time and the issues met.

One CSV per dataset folder, one row per (annotator, video)::

    annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes

``issues`` is a ``;``-separated list of the keys in :data:`ISSUES` (the thesis's Table 3.4
categories), empty for none. Rows are updated in place and the file is written atomically.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

from .errors import LabelFileError
from .labels import atomic_write_text

COLUMNS = (
    "annotator",
    "video",
    "frames",
    "labeled_frames",
    "keyframes",
    "active_seconds",
    "issues",
    "notes",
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
SCHEMA_NAME = "schema.csv"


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

    def __post_init__(self) -> None:
        unknown = [i for i in self.issues if i not in ISSUES]
        if unknown:
            raise ValueError(f"unknown issue(s) {', '.join(unknown)}; expected {', '.join(ISSUES)}")

    @property
    def key(self) -> tuple[str, str]:
        return self.annotator, self.video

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
        text = p.read_text(encoding="utf-8-sig")
    except (UnicodeDecodeError, IsADirectoryError, PermissionError) as e:
        raise SchemaError(f"{p}: cannot read the schema file ({e.__class__.__name__})") from None
    reader = csv.reader(io.StringIO(text))
    header = [h.strip().lower() for h in next(reader, [])]
    if not header:
        return []
    missing = [c for c in COLUMNS[:2] if c not in header]
    if missing:
        raise SchemaError(
            f"{p}:1: header lacks column(s) {', '.join(missing)}; expected {','.join(COLUMNS)}"
        )
    col = {c: i for i, c in enumerate(header)}
    rows: list[SchemaRow] = []
    seen: dict[tuple[str, str], int] = {}
    for line, raw in enumerate(reader, start=2):
        if not raw or all(not c.strip() for c in raw):
            continue

        def get(name: str, default: str = "", _raw=raw) -> str:
            i = col.get(name)
            return _raw[i].strip() if i is not None and i < len(_raw) else default

        try:
            ints = {}
            for name in ("frames", "labeled_frames", "keyframes"):
                ints[name] = int(get(name, "0") or 0)
                if ints[name] < 0:
                    raise ValueError(f"{name} {ints[name]} is negative")
            secs = float(get("active_seconds", "0") or 0)
            if not math.isfinite(secs) or secs < 0:
                raise ValueError(f"active_seconds {get('active_seconds')!r} must be >= 0")
            issues = tuple(i.strip() for i in get("issues").split(";") if i.strip())
            row = SchemaRow(
                get("annotator"),
                get("video"),
                ints["frames"],
                ints["labeled_frames"],
                ints["keyframes"],
                secs,
                issues,
                get("notes"),
            )
        except ValueError as e:
            msg = str(e)
            if msg.startswith("invalid literal"):
                msg = f"not a number ({msg.split(':', 1)[-1].strip()})"
            raise SchemaError(f"{p}:{line}: {msg}") from None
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
            ]
        )
    return out.getvalue()


def write_schema(path: str | os.PathLike[str], rows: list[SchemaRow]) -> None:
    atomic_write_text(path, format_schema(rows))


def update_schema(path: str | os.PathLike[str], row: SchemaRow) -> list[SchemaRow]:
    """Replace the row of (annotator, video) in place, or append it; write atomically."""
    rows = read_schema(path)
    for i, r in enumerate(rows):
        if r.key == row.key:
            rows[i] = row
            break
    else:
        rows.append(row)
    write_schema(path, rows)
    return rows


def find_row(rows: list[SchemaRow], annotator: str, video: str) -> SchemaRow | None:
    return next((r for r in rows if r.key == (annotator, video)), None)
