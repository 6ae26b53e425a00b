"""A label file written again around its changes: the rows of the frames nobody changed are
copied from the file as read, byte for byte; only the changed frames are formatted.

Saving an hour's file (a million rows) after one edit, or after ``tuilabel track --frames
30``, otherwise formats and checks every row again (~1 s); here the cost is a byte copy of
the file plus the changed rows. It applies only where copying is exactly right: the file as
read has no quotes and no carriage returns (so that a line is a row), its rows come grouped
by frame in ascending order, and the header the new labels would be written with is the
file's own. Anything else, and :func:`splice` says None: the caller writes the file whole.
What it gives reads back as the labels (the copied rows were read by our reader, the new
ones come from the checked writer; tests/test_splice.py checks it against full writes).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .labels import FrameLabel, Labels, checked_text, header_line, written_columns


@dataclass(frozen=True)
class FrameSpans:
    """Where each frame's rows are in a label file's bytes: the header's end, and per frame
    (ascending) the byte offsets of its first row and past its last row's newline."""

    header_end: int
    frames: np.ndarray
    starts: np.ndarray
    ends: np.ndarray


def frame_spans(raw: bytes) -> FrameSpans | None:
    """The frames' byte spans in ``raw`` (a label file's bytes, no BOM), or None where rows
    cannot be copied as lines (quotes, carriage returns, frames not grouped ascending, no
    final newline)."""
    if not raw.endswith(b"\n") or b'"' in raw or b"\r" in raw:
        return None
    buf = np.frombuffer(raw, np.uint8)
    newlines = np.flatnonzero(buf == 10)
    starts = np.concatenate([[0], newlines[:-1] + 1])  # each line's first byte
    rows = starts[1:]
    if len(rows) == 0:
        return FrameSpans(int(newlines[0]) + 1, np.zeros(0, np.int64), rows, rows)
    # The frame number: the digits before each row's first comma.
    commas = np.flatnonzero(buf == 44)
    first = commas[np.minimum(np.searchsorted(commas, rows), len(commas) - 1)]
    width = first - rows
    if len(commas) == 0 or (width <= 0).any() or (width > 9).any() or (first > newlines[1:]).any():
        return None
    frame = np.zeros(len(rows), np.int64)
    for k in range(int(width.max())):
        has = width > k
        digit = buf[rows[has] + k].astype(np.int64) - 48
        if ((digit < 0) | (digit > 9)).any():
            return None
        frame[has] = frame[has] * 10 + digit
    if (np.diff(frame) < 0).any():
        return None
    new = np.ones(len(frame), bool)
    new[1:] = frame[1:] != frame[:-1]
    first_row = np.flatnonzero(new)
    ends = np.append(rows[first_row[1:]], len(raw))
    return FrameSpans(int(rows[0]), frame[first_row], rows[first_row], ends)


def changed_frames(
    before: Mapping[int, FrameLabel],
    before_decided: Mapping[int, str],
    labels: Labels,
) -> list[int]:
    """Frames whose label or decision is not the one in ``before`` (labels are immutable:
    an unchanged frame holds the very object that was read)."""
    out = []
    for f in set(before) | set(labels.frames):
        old, new = before.get(f), labels.frames.get(f)
        if old is not new and old != new:
            out.append(f)
        elif before_decided.get(f) != labels.decided.get(f):
            out.append(f)
    return sorted(out)


def splice(
    raw: bytes,
    spans: FrameSpans,
    labels: Labels,
    changed: list[int],
    size_wh: tuple[int, int] | None,
) -> bytes | None:
    """The new file: ``raw`` with the rows of ``changed`` frames replaced by ``labels``'
    (removed where a frame has no label now), or None when it must be written whole (the
    header would differ, or a changed frame's rows are ones the reader refuses)."""
    header = raw[: spans.header_end]
    sub = Labels(
        {f: labels.frames[f] for f in changed if f in labels.frames},
        {f: labels.decided[f] for f in changed if f in labels.decided},
        with_decided=labels.with_decided or bool(labels.decided),
        extra_columns=labels.extra_columns,
        extra={k: v for k, v in labels.extra.items() if k[0] in set(changed)}
        if labels.extra
        else {},
    )
    columns = written_columns(labels)
    if header_line(labels, columns).encode() != header:
        return None
    text = checked_text(sub, size_wh, columns)
    if text is None:
        return None
    new = text.encode("utf-8")
    new_rows = frame_spans(new)
    if new_rows is None:
        return None
    # Old rows up to each changed frame, its new rows, and so on; the rest of the old file.
    out, at = [header], spans.header_end
    old_pos = np.searchsorted(spans.frames, changed)
    new_pos = np.searchsorted(new_rows.frames, changed)
    for f, i, j in zip(changed, old_pos.tolist(), new_pos.tolist(), strict=True):
        if i < len(spans.frames) and spans.frames[i] == f:
            cut, resume = int(spans.starts[i]), int(spans.ends[i])
        else:  # a frame the file did not have: its rows go before the next frame's
            cut = resume = int(spans.starts[i]) if i < len(spans.frames) else len(raw)
        out.append(raw[at:cut])
        if j < len(new_rows.frames) and new_rows.frames[j] == f:
            out.append(new[int(new_rows.starts[j]) : int(new_rows.ends[j])])
        at = max(at, resume)
    out.append(raw[at:])
    return b"".join(out)
