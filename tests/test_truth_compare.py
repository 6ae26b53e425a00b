"""bench/truth_compare.py: two readings of the real walks' truth, the differences it prints
and the sheet a person decides by."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _script():
    spec = importlib.util.spec_from_file_location("truth_compare", BENCH / "truth_compare.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rows(ys, left, right):
    ys = np.asarray(ys, float)
    left, right = np.broadcast_to(left, ys.shape), np.broadcast_to(right, ys.shape)
    return np.column_stack([ys, (left + right) / 2, left, right])


def test_differences_are_other_minus_base_on_the_rows_both_have():
    """Base edges 300/560 on three rows; the other reading 292/575 on two of them and a row
    of its own: left -8, right +15, centre +3.5 (the median over the two shared rows)."""
    mod = _script()
    base = _rows([478.5, 470.5, 462.5], 300.0, 560.0)
    other = _rows([478.5, 470.5, 100.5], 292.0, 575.0)
    other[2, 1:] = 0.0  # a row base does not have: not counted
    assert mod.differences(base, other) == pytest.approx([-8.0, 15.0, 3.5])
    assert mod.differences(base, _rows([10.5], 1.0, 2.0)) is None


def test_furthest_apart_takes_the_largest_edge_difference_and_spaces_the_frames():
    """Frames 10 and 11 differ most, but neighbours look alike: 10 is taken, 11 is not, and
    the next largest at least 5 frames off (30, then 0) follow, in frame order."""
    mod = _script()
    diffs = {f: np.array([0.0, 1.0, 0.0]) for f in range(40)}
    diffs[10], diffs[11] = np.array([-20.0, 2.0, 0.0]), np.array([-19.0, 2.0, 0.0])
    diffs[30], diffs[0] = np.array([3.0, 12.0, 0.0]), np.array([0.0, -6.0, 0.0])
    assert mod.furthest_apart(diffs, 3) == [0, 10, 30]
    assert mod.furthest_apart(diffs, 3, spacing=1) == [10, 11, 30]


def test_sheet_draws_both_readings_where_they_are_at_twice_the_size():
    """A gray 100x80 frame: base edges at x 20 and 80, the other's at 14 and 86 over the
    lower half. On the sheet (rows 40-79 at 2x) the base's left edge is cyan at x 40, the
    other's magenta at x 28; the paving between the lines stays gray."""
    mod = _script()
    frame = np.full((80, 100, 3), 128, np.uint8)
    ys = np.arange(40.5, 80, 8.0)
    base, other = {7: _rows(ys, 20.0, 80.0)}, {7: _rows(ys, 14.0, 86.0)}
    img = mod.sheet(lambda f: frame.copy(), base, other, [7], cols=1)
    assert img.shape == (80, 200, 3)
    y = 2 * (70 - 40)  # a row well below the tile's label
    b, g, r = (int(v) for v in img[y, 40])
    assert b > 200 and g > 200 and r < 100  # cyan (BGR 255, 255, 0)
    b, g, r = (int(v) for v in img[y, 28])
    assert b > 200 and r > 200 and g < 100  # magenta
    assert tuple(int(v) for v in img[y, 70]) == (128, 128, 128)  # between edge and centre


def test_a_reading_compared_with_itself_differs_nowhere(tmp_path):
    """The committed truth against a copy of itself: every frame, zero on every edge."""
    mod = _script()
    name = "path-walk-a"
    base = mod.read_centre(BENCH / "truth" / f"{name}.centre.csv")
    assert len(base) > 200
    for rows in base.values():
        assert mod.differences(rows, rows.copy()) == pytest.approx([0.0, 0.0, 0.0])


def test_a_bad_row_is_named_by_file_and_line(tmp_path):
    mod = _script()  # its reader is bench/walk_truth.py's, beside the writer
    path = tmp_path / "w.centre.csv"
    path.write_text("frame,y,x,left,right\n0,478.5,452.3,304.8,599.8\n1,470.5,oops,1,2\n")
    with pytest.raises(SystemExit, match=r"w\.centre\.csv:3: expected frame,y,x,left,right"):
        mod.read_centre(path)
