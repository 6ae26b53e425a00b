"""The label file's fast path: a million rows read and written in about a second.

:func:`read_fast` parses a label file with Apache Arrow's CSV reader (strict whole numbers,
correctly rounded floats) and checks every row with vectorised rules that accept a subset of
what :func:`~tuilabel.core.labels.parse_labels` accepts, giving the same labels; a file it
is not sure of (a bad row, quotes, a lone CR, blank cells, an unusual header …) gets
``None`` and goes to the row-by-row reader, which reads it or names its bad lines exactly as
always. :func:`format_fast` writes the text
:func:`~tuilabel.core.labels.format_labels` writes, byte for byte, from arrays.
"""

from __future__ import annotations

import contextlib
import gc
from itertools import chain

import numpy as np

from .labels import (
    DECISIONS,
    KNOWN_COLUMNS,
    MAX_FRAME,
    MAX_POINTS,
    SOURCES,
    FrameLabel,
    Labels,
    PathLabel,
    format_number,
    frame_box,
    inside_frame,
)

_INT_COLUMNS = ("frame", "path", "point", "pid")


def read_fast(text: str, header: list[str], size_wh: tuple[int, int] | None) -> Labels | None:
    """The labels of a label file's ``text`` (``header``: its first line's cells, lower
    case, stripped), or None where the row-by-row reader must decide."""
    if '"' in text or len(set(header)) != len(header) or not all(header):
        return None
    if "0x" in text or "0X" in text:  # Arrow reads hexadecimal whole numbers; we do not
        return None
    if "\r" in text:
        text = text.replace("\r\n", "\n")
        if "\r" in text:
            return None
    import pyarrow as pa
    import pyarrow.csv as pacsv

    types = {c: pa.int64() for c in _INT_COLUMNS if c in header}
    types.update({c: pa.float64() for c in ("x", "y") if c in header})
    types.update({c: pa.string() for c in header if c not in types})
    data = text.encode("utf-8")
    # One block: one chunk per column, handed to numpy without a copy (37 blocks of the
    # default size cost 0.32 s a million rows to join; one block parses 0.1 s slower).
    block = min(len(data) + 1, 2**31 - 1)
    try:
        table = pacsv.read_csv(
            pa.py_buffer(data),
            read_options=pacsv.ReadOptions(column_names=header, skip_rows=1, block_size=block),
            # No cell is null: an empty whole number or coordinate is an error here, and
            # the row-by-row reader names it.
            convert_options=pacsv.ConvertOptions(
                column_types=types, null_values=[], strings_can_be_null=False
            ),
        )
    except (pa.ArrowInvalid, pa.ArrowTypeError, OverflowError):
        return None  # a row of fields too many or too few, a cell not a number, ...
    if table.num_rows == 0:
        return None
    # The numbers, for numpy (text columns are read by their distinct values below).
    cols = {c: _numbers(table.column(c)) for c in (*_INT_COLUMNS, "x", "y") if c in header}
    extra_columns = tuple(c for c in header if c not in KNOWN_COLUMNS)
    frame, path, point = cols["frame"], cols["path"], cols["point"]
    x, y = cols["x"], cols["y"]
    ok = (
        (frame >= 0).all()
        and (frame <= MAX_FRAME).all()
        and (path >= 0).all()
        and (path <= 999).all()
        and (point >= 0).all()
        and (point < MAX_POINTS).all()
        and np.isfinite(x).all()
        and np.isfinite(y).all()
    )
    if not ok:
        return None
    if size_wh is not None:
        x0, x1, y0, y1 = frame_box(size_wh)
        if not ((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)).all():
            return None
    source = _codes(table.column("source"), SOURCES, "manual") if "source" in header else None
    if "source" in header and source is None:
        return None
    decided = _codes(table.column("decided"), DECISIONS, "") if "decided" in header else None
    if "decided" in header and decided is None:
        return None
    pid = cols.get("pid")
    if pid is not None and ((pid < 0).any() or (pid > 2**31 - 1).any()):
        return None
    width = None
    if "width" in header:
        width = _widths(table.column("width"))
        if width is None:
            return None

    order = np.lexsort((point, path, frame))
    frame, path, point, x, y = frame[order], path[order], point[order], x[order], y[order]
    same = (frame[1:] == frame[:-1]) & (path[1:] == path[:-1])
    if (same & (point[1:] == point[:-1])).any():
        return None  # a duplicate row
    ids = pid[order] if pid is not None else point
    starts = np.flatnonzero(np.concatenate([[True], ~same]))
    ends = np.append(starts[1:], len(frame))
    group = np.repeat(np.arange(len(starts)), ends - starts)
    # Ids repeated within a path: the row-by-row reader names them.
    by_id = np.lexsort((ids, group))
    if ((group[by_id][1:] == group[by_id][:-1]) & (ids[by_id][1:] == ids[by_id][:-1])).any():
        return None
    decisions: dict[int, str] | None = None
    if decided is not None:
        decided = decided[order]
        fstart = np.flatnonzero(np.concatenate([[True], frame[1:] != frame[:-1]]))
        first = np.repeat(decided[fstart], np.diff(np.append(fstart, len(frame))))
        if (first != decided).any():
            return None  # a frame decided two ways
        decisions = {
            f: DECISIONS[code - 1]
            for f, code in zip(frame[fstart].tolist(), decided[fstart].tolist(), strict=True)
            if code > 0
        }
    src = source[order] if source is not None else np.zeros(len(frame), np.int64)
    path_src = _path_sources(src, starts)
    path_width = _first_width(width[order], starts) if width is not None else None

    g_frame, g_path = frame[starts].tolist(), path[starts].tolist()
    widths = (
        [None if np.isnan(w) else float(w) for w in path_width.tolist()]
        if path_width is not None
        else [None] * len(starts)
    )
    names = [SOURCES[i] for i in path_src]
    with _no_gc():  # a million new objects: the collector would scan them again and again
        labels = _assemble(x, y, ids, starts, ends, names, widths, g_frame, g_path, decisions)
        if extra_columns:
            cells = [np.array(table.column(c).to_pylist(), object)[order] for c in extra_columns]
            some = np.zeros(len(frame), bool)
            for v in cells:
                some |= v != ""
            keys = zip(frame[some].tolist(), path[some].tolist(), ids[some].tolist(), strict=True)
            rows = zip(*(v[some].tolist() for v in cells), strict=True)
            labels.extra = dict(zip(keys, rows, strict=True))
            labels.extra_columns = extra_columns
    return labels


@contextlib.contextmanager
def _no_gc():
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _assemble(x, y, ids, starts, ends, names, widths, g_frame, g_path, decisions):
    """The labels from the sorted rows' groups (one group a path); ``decisions``: a
    consensus file's, by frame (None: not one)."""
    xy = list(zip(x.tolist(), y.tolist(), strict=True))
    id_list = ids.tolist()
    by_frame: dict[int, dict[int, PathLabel]] = {}
    new = PathLabel.trusted
    made = [
        new(tuple(xy[a:b]), tuple(id_list[a:b]), names[g], widths[g])
        for g, (a, b) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True))
    ]
    labels = Labels(with_decided=decisions is not None)
    if len(set(g_frame)) == len(g_frame) and not any(g_path):  # one path a frame, path 0
        labels.frames = {f: FrameLabel((p,)) for f, p in zip(g_frame, made, strict=True)}
    else:
        for f, p, lab in zip(g_frame, g_path, made, strict=True):
            by_frame.setdefault(f, {})[p] = lab
        for f, paths in by_frame.items():
            labels.frames[f] = FrameLabel.placed(paths.get(p) for p in range(max(paths) + 1))
    labels.decided = decisions or {}
    return labels


def _categories(column) -> tuple[list[str], np.ndarray]:
    """A text column as its distinct values and each row's index into them."""
    encoded = column.dictionary_encode().combine_chunks()
    return encoded.dictionary.to_pylist(), _numbers(encoded.indices)


def _numbers(column) -> np.ndarray:
    """A column of whole numbers or floats with no empty cell, as a read-only numpy array
    over Arrow's own buffer. (pyarrow's ``to_numpy`` imports pandas, 0.2 s of every
    start-up that reads a label file, for nothing here.)"""
    import pyarrow as pa

    arr = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    if arr.null_count:
        raise ValueError("a column with empty cells")  # read with null_values=[]: never
    dtype = np.dtype(f"{'f' if pa.types.is_floating(arr.type) else 'i'}{arr.type.bit_width // 8}")
    return np.frombuffer(
        arr.buffers()[1], dtype, count=len(arr), offset=arr.offset * dtype.itemsize
    )


def _codes(column, allowed: tuple[str, ...], empty: str) -> np.ndarray | None:
    """Each cell's index in ``allowed`` (an empty cell is ``empty``; for ``decided``,
    0 is empty and 1.. the decisions), or None when a cell is none of them."""
    values, codes = _categories(column)
    table = []
    for c in values:
        v = c.strip().lower()
        if empty == "":  # decided: 0 undecided, then DECISIONS from 1
            if v and v not in allowed:
                return None
            table.append(allowed.index(v) + 1 if v else 0)
        else:
            v = v or empty
            if v not in allowed:
                return None
            table.append(allowed.index(v))
    return np.asarray(table, np.int64)[codes] if table else codes.astype(np.int64)


def _widths(column) -> np.ndarray | None:
    """Per-row widths (NaN where empty), or None where a cell is not a number >= 0."""
    values, codes = _categories(column)
    table = []
    for c in values:
        v = c.strip()
        if not v:
            table.append(np.nan)
            continue
        try:
            w = float(v)
        except ValueError:
            return None
        if not np.isfinite(w) or w < 0:
            return None
        table.append(w)
    return np.asarray(table, float)[codes] if table else np.full(len(codes), np.nan)


def _path_sources(src: np.ndarray, starts: np.ndarray) -> list[int]:
    """A path's source, as the row-by-row reader has it: manual if any point says so,
    else copied if any does, else its first point's."""
    manual, copied = SOURCES.index("manual"), SOURCES.index("copied")
    any_manual = np.maximum.reduceat((src == manual).astype(np.int8), starts)
    any_copied = np.maximum.reduceat((src == copied).astype(np.int8), starts)
    out = np.where(any_manual > 0, manual, np.where(any_copied > 0, copied, src[starts]))
    return out.tolist()


def _first_width(width: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Each path's first width given (by point order), NaN where none is."""
    idx = np.arange(len(width))
    have = np.where(np.isnan(width), len(width), idx)
    first = np.minimum.reduceat(have, starts)
    out = np.full(len(starts), np.nan)
    found = first < len(width)
    out[found] = width[first[found]]
    return out


# --------------------------------------------------------------------------- writing


def format_fast(
    labels: Labels,
    size_wh: tuple[int, int] | None = None,
    columns: tuple[str, ...] | None = None,
) -> str | None:
    """:func:`~tuilabel.core.labels.format_labels`'s text, from arrays; None when, with
    ``size_wh``, a point lies where the reader would refuse it (or a frame number).
    ``columns`` as :func:`~tuilabel.core.labels.checked_text` takes them."""
    from .labels import header_line, written_columns

    cols = columns or written_columns(labels)
    with_width, with_decided = "width" in cols, "decided" in cols
    head = header_line(labels, cols)  # no further columns: the fast path is not used then
    frames = labels.frames
    with _no_gc():
        items = [
            (f, p_idx, path)
            for f in sorted(frames)
            for p_idx, path in enumerate(frames[f].paths)
            if path.points
        ]
    if not items:
        return head
    g_frame = [f for f, _, _ in items]
    g_path = [p for _, p, _ in items]
    g_n = [len(path.points) for _, _, path in items]
    g_src = [path.source for _, _, path in items]
    g_tail = [""] * len(items)
    if with_width or with_decided:
        g_tail = [
            ("," + ("" if path.width is None else format_number(path.width)) if with_width else "")
            + ("," + labels.decided.get(f, "") if with_decided else "")
            for f, _, path in items
        ]
    total = sum(g_n)
    flat = chain.from_iterable(chain.from_iterable(path.points for _, _, path in items))
    xy = np.fromiter(flat, float, count=2 * total).reshape(-1, 2)
    pids = np.fromiter(chain.from_iterable(path.ids for _, _, path in items), np.int64, total)
    n = np.asarray(g_n)
    starts = np.concatenate([[0], np.cumsum(n)[:-1]])
    point = np.arange(total) - np.repeat(starts, n)
    if size_wh is not None:
        frames = np.asarray(g_frame, np.int64)
        if not inside_frame(xy, size_wh).all() or (frames < 0).any() or (frames > MAX_FRAME).any():
            return None
    # Bytes throughout (numpy's string ufuncs join fixed-width byte strings in C).
    before = np.repeat(
        np.array([f"{f},{p},".encode() for f, p in zip(g_frame, g_path, strict=True)]), n
    )
    src = np.repeat(np.array([("," + v + ",").encode() for v in g_src]), n)
    after = np.repeat(np.array([t.encode() for t in g_tail]), n)
    add = np.strings.add
    row = add(before, _ints(point))
    row = add(add(row, b","), _coords(xy[:, 0]))
    row = add(add(row, b","), _coords(xy[:, 1]))
    row = add(add(add(row, src), _ints(pids)), after)
    with _no_gc():  # a million byte strings, freed at once: nothing for the collector
        return head + b"\n".join(row.tolist()).decode() + "\n"


def _ints(v: np.ndarray) -> np.ndarray:
    """Whole numbers as byte strings, by a table of the values present."""
    lo, hi = int(v.min()), int(v.max())
    if hi - lo > 4 * len(v) + 1024:
        return np.array([str(i).encode() for i in v.tolist()])
    table = np.array([str(i).encode() for i in range(lo, hi + 1)])
    return table[v - lo]


_FRACTIONS = np.array([("." + f"{i:03d}".rstrip("0")).encode() if i else b"" for i in range(1000)])


def _coords(v: np.ndarray) -> np.ndarray:
    """Coordinates as :func:`~tuilabel.core.labels.format_number` writes them (thousandths,
    trailing zeros dropped, no ``-0``), as byte strings. Values within a hair of a
    half-thousandth, where the product's rounding could differ from printf's, are formatted
    by it."""
    scaled = v * 1000.0
    q = np.rint(scaled)
    near_half = np.abs(np.abs(scaled - np.floor(scaled)) - 0.5) < 1e-6
    big = np.abs(q) >= 2**52
    mag = np.abs(q).astype(np.int64)
    whole, frac = np.divmod(mag, 1000)
    out = np.strings.add(_ints(whole), _FRACTIONS[frac])
    neg = (q < 0) & (mag > 0)
    if neg.any():
        out = np.where(neg, np.strings.add(b"-", out), out)
    odd = np.flatnonzero(near_half | big)
    if len(odd):
        out = out.astype(object)
        for i in odd.tolist():
            out[i] = format_number(float(v[i])).encode()
        out = out.astype(bytes)
    return out
