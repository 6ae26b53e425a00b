"""The committed truth of the real walks (bench/truth/): readable by our own reader, made by
bench/walk_truth.py as it says, and consistent with itself."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest
from conftest import shared

from tuilabel.core.labels import read_labels

BENCH = Path(__file__).resolve().parents[1] / "bench"
TRUTH = BENCH / "truth"
SIZE = (848, 480)


def _script():
    spec = importlib.util.spec_from_file_location("walk_truth", BENCH / "walk_truth.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _centre(name: str) -> dict[int, np.ndarray]:
    out: dict[int, list[list[float]]] = {}
    with open(TRUTH / f"{name}.centre.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            out.setdefault(int(r["frame"]), []).append(
                [float(r[k]) for k in ("y", "x", "left", "right")]
            )
    return {f: np.array(v) for f, v in out.items()}


@pytest.mark.parametrize("name", ["path-walk-a", "path-walk-b"])
def test_truth_files_read_back_and_agree_with_each_other(name):
    labels = read_labels(TRUTH / f"{name}.truth.csv", SIZE)  # inside the 848x480 frame
    centre = _centre(name)
    assert sorted(labels.frames) == sorted(centre)
    excluded = _script().EXCLUDED[name]
    for f in labels.frames:
        assert not any(a <= f <= b for a, b in excluded), f"frame {f} was excluded by eye"
        line = labels[f].paths[0].xy
        rows = centre[f]
        assert len(line) == 10 and labels[f].is_keyframe
        assert line[0, 1] == pytest.approx(rows[0, 0]) and line[0, 1] > SIZE[1] - 2
        # Every label point sits on the dense centre line (interpolated by row) and between
        # the path's edges.
        order = np.argsort(rows[:, 0])
        for x, y in line:
            cx = np.interp(y, rows[order, 0], rows[order, 1])
            lo = np.interp(y, rows[order, 0], rows[order, 2])
            hi = np.interp(y, rows[order, 0], rows[order, 3])
            assert abs(x - cx) < 3.0 and lo <= x <= hi


def test_the_script_makes_the_committed_truth():
    """Re-segmenting the first frames of walk a gives the committed centre line (the truth
    is what the documented method makes, not hand-edited)."""
    video = shared("walks", "path-walk-a.mp4")
    mod = _script()
    made = mod.segment_walk(video, **mod.WALKS["path-walk-a"], limit=20)
    committed = read_labels(TRUTH / "path-walk-a.truth.csv", SIZE)
    for f in range(20):
        got = mod.truth_line(made[f])
        assert got == pytest.approx(committed[f].paths[0].xy, abs=0.02)
