"""Labeling statistics from schema files: the thesis's Tables 3.2, 3.3, 3.5–3.7."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.errors import TuilabelError
from ..core.frames import walk_project
from ..core.schema import ISSUES, SchemaRow, read_schema
from .plots import new_axes, save_figure


@dataclass
class AnnotatorStats:
    annotator: str
    minutes: np.ndarray  # label time per video
    #: Frames labeled per video: what a second per frame divides by, so that a video
    #: labeled half way is not half the cost a frame.
    labeled: np.ndarray
    issues: list[tuple[str, ...]]
    #: Keys pressed per video (NaN where the schema row did not count them).
    keys: np.ndarray | None = None
    #: Each video's frames (0 where the row did not say).
    frames: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.minutes)


def load_rows(paths: list[Path]) -> list[SchemaRow]:
    """The rows of the schema files named, a folder standing for every ``schema.csv`` in
    it and its subfolders (a project's tree, each folder keeping its own)."""
    rows: list[SchemaRow] = []
    for p in map(Path, paths):
        if not p.exists():
            raise TuilabelError(f"{p}: no such schema file")
        if p.is_dir():
            found = [d / "schema.csv" for d, files in walk_project(p) if "schema.csv" in files]
            if not found:
                raise TuilabelError(f"{p}: no schema.csv in this folder or its subfolders")
            for f in found:
                rows += read_schema(f)
        else:
            rows += read_schema(p)
    if not rows:
        raise TuilabelError(f"{', '.join(map(str, paths))}: no rows")
    return rows


def by_annotator(rows: list[SchemaRow]) -> list[AnnotatorStats]:
    groups: dict[str, list[SchemaRow]] = {}
    for r in rows:
        groups.setdefault(r.annotator, []).append(r)
    return [
        AnnotatorStats(
            a,
            np.array([r.active_seconds / 60 for r in rs]),
            np.array([r.labeled_frames for r in rs]),
            [r.issues for r in rs],
            np.array([np.nan if r.keys is None else r.keys for r in rs], float),
            np.array([r.frames for r in rs], int),
        )
        for a, rs in sorted(groups.items())
    ]


def pearson2(x: np.ndarray) -> float:
    """Pearson's second (median) skewness: 3 (mean - median) / s, s the sample sd (eq. 3.1)."""
    s = float(np.std(x, ddof=1)) if len(x) > 1 else math.nan
    return 3 * (float(np.mean(x)) - float(np.median(x))) / s if s else math.nan


def fisher_pearson(x: np.ndarray) -> float:
    """(1/n) Σ (x - mean)³ / s³ with s the *sample* sd, as the thesis defines it (eq. 3.2)."""
    s = float(np.std(x, ddof=1)) if len(x) > 1 else math.nan
    return float(np.mean((x - np.mean(x)) ** 3)) / s**3 if s else math.nan


def progress_table(stats: list[AnnotatorStats]) -> pd.DataFrame:
    """How far each annotator is with the videos they opened: the videos labeled to the
    end, the frames labeled of those videos' frames (a team's progress over a project)."""
    rows = []
    for s in stats:
        frames = s.frames if s.frames is not None else np.zeros(s.n, int)
        total = int(np.sum(frames))
        rows.append(
            {
                "annotator": s.annotator,
                "videos": s.n,
                "to_the_end": int(np.sum((frames > 0) & (s.labeled >= frames))),
                "frames_labeled": int(np.sum(s.labeled)),
                "frames": total,
                "labeled_pct": 100.0 * float(np.sum(s.labeled)) / total if total else math.nan,
            }
        )
    return pd.DataFrame(rows)


def time_table(stats: list[AnnotatorStats]) -> pd.DataFrame:
    """Table 3.2 (minutes per video) with seconds per frame labeled, and keys per frame
    labeled over the videos whose rows counted keys (NaN where none did). A video labeled
    to the end: its frames; one labeled half way: the half."""
    rows = []
    for s in stats:
        m = s.minutes
        rows.append(
            {
                "annotator": s.annotator,
                "videos": s.n,
                "mean_min": float(np.mean(m)),
                "median_min": float(np.median(m)),
                "sd_min": float(np.std(m, ddof=1)) if s.n > 1 else math.nan,
                "min_min": float(np.min(m)),
                "max_min": float(np.max(m)),
                "seconds_per_frame": float(np.sum(m) * 60 / max(1, np.sum(s.labeled))),
                "keys_per_frame": _keys_per_frame(s),
            }
        )
    return pd.DataFrame(rows)


def _keys_per_frame(s: AnnotatorStats) -> float:
    counted = ~np.isnan(s.keys) if s.keys is not None else np.zeros(s.n, bool)
    if not counted.any():
        return math.nan
    return float(np.sum(s.keys[counted]) / max(1, np.sum(s.labeled[counted])))


def skew_table(stats: list[AnnotatorStats]) -> pd.DataFrame:
    """Table 3.3."""
    return pd.DataFrame(
        [
            {
                "annotator": s.annotator,
                "pearson2": pearson2(s.minutes),
                "fisher_pearson": fisher_pearson(s.minutes),
            }
            for s in stats
        ]
    )


def issue_table(stats: list[AnnotatorStats]) -> pd.DataFrame:
    """Tables 3.5–3.6: % of each annotator's videos with each issue, and with none."""
    out = []
    for s in stats:
        row = {"annotator": s.annotator}
        for key, name in ISSUES.items():
            row[name] = 100.0 * sum(key in i for i in s.issues) / max(1, s.n)
        row["No Issues"] = 100.0 * sum(not i for i in s.issues) / max(1, s.n)
        out.append(row)
    return pd.DataFrame(out)


def issue_time_table(stats: list[AnnotatorStats]) -> pd.DataFrame:
    """Table 3.7: mean minutes for videos with no issue, any issue, and each issue
    (NaN — printed "NA" — where an annotator never reported it)."""
    groups = ["No Issues", "With Any Issues"] + [f"Has {name}" for name in ISSUES.values()]
    table = {"group": groups}
    for s in stats:
        col = []
        for g in groups:
            if g == "No Issues":
                sel = [not i for i in s.issues]
            elif g == "With Any Issues":
                sel = [bool(i) for i in s.issues]
            else:
                key = next(k for k, n in ISSUES.items() if f"Has {n}" == g)
                sel = [key in i for i in s.issues]
            sel = np.array(sel, bool)
            col.append(float(np.mean(s.minutes[sel])) if sel.any() else math.nan)
        table[s.annotator] = col
    return pd.DataFrame(table)


def _time_range(values: np.ndarray) -> tuple[float, float] | None:
    """The histogram's range for label times: their own, but for one distinct time a unit
    range from 0 at the lowest (numpy and matplotlib centre one on it: negative minutes)."""
    if len(values) and values.min() == values.max():
        lo = max(0.0, float(values[0]) - 0.5)
        return lo, lo + 1.0
    return None


def ascii_histogram(values: np.ndarray, bins: int = 10, width: int = 40) -> str:
    """Label times (minutes) as text bars (see :func:`_time_range`)."""
    values = np.asarray(values, float)
    counts, edges = np.histogram(values, bins=bins, range=_time_range(values))
    top = max(1, counts.max())
    lines = []
    for c, lo, hi in zip(counts, edges[:-1], edges[1:], strict=True):
        lines.append(f"{lo:6.2f}-{hi:6.2f} min | {'#' * int(round(c / top * width))} {c}")
    return "\n".join(lines)


def histogram_png(path: Path, stats: AnnotatorStats, bins: int = 10) -> None:
    fig, ax = new_axes()
    minutes = np.asarray(stats.minutes, float)
    ax.hist(minutes, bins=bins, range=_time_range(minutes), color="#1f77b4", edgecolor="white")
    ax.axvline(np.mean(stats.minutes), color="#d62728", ls="--", lw=1, label="mean")
    ax.axvline(np.median(stats.minutes), color="#2ca02c", ls=":", lw=1, label="median")
    ax.set_xlabel("label time per video (min)")
    ax.set_ylabel("videos")
    ax.set_title(f"Labeling time distribution: {stats.annotator}")
    ax.legend()
    save_figure(fig, path)


def fmt_table(df: pd.DataFrame, digits: int = 2) -> str:
    return df.to_string(index=False, na_rep="NA", float_format=lambda v: f"{v:.{digits}f}")
