"""The committed truth of the real walks (bench/truth/): readable by our own reader, made by
bench/walk_truth.py as it says, and consistent with itself."""

from __future__ import annotations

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
    return _script().read_centre(TRUTH / f"{name}.centre.csv")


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


def test_bottom_extrapolation_is_how_far_the_fit_stands_off_the_scanned_edges():
    """A hand-made path 100 rows tall (half size), its edges straight but for the right one
    hooked in by 8 half-px over the bottom three rows (a leaf over it): the robust fit keeps
    the straight edge (the hook is its outliers), and the bottom rows' extrapolation is the
    hook, doubled to source pixels; a path whose scanned edges are the straight lines has
    none to speak of."""
    mod = _script()
    rows = list(range(239, 139, -1))  # half size, bottom first
    lo = [100 + 0.2 * (239 - y) for y in rows]
    hi = [300 - 0.2 * (239 - y) for y in rows]
    straight = mod.frame_truth(rows, [(round(a), round(b)) for a, b in zip(lo, hi, strict=True)])
    hooked_hi = [b - (8 if i < 3 else 0) for i, b in enumerate(hi)]
    hooked = mod.frame_truth(
        rows, [(round(a), round(b)) for a, b in zip(lo, hooked_hi, strict=True)]
    )
    assert straight.bottom_extrapolation() < 1.5  # the scanned runs are whole pixels
    assert hooked.bottom_extrapolation() == pytest.approx(16.0, abs=1.5)
    # The truth itself follows the fit, not the hook: its right edge on the bottom row.
    assert hooked.right[0] == pytest.approx(straight.right[0], abs=1.0)
    assert hooked.raw_right[0] == pytest.approx(straight.raw_right[0] - 16.0, abs=0.01)


def test_boundary_edges_move_a_run_stopped_at_a_shaded_border_to_the_paving_s_boundary():
    """A hand-made row: pavement (130) over source x 300-539, its border a shade darker (90)
    over 540-559, verges (40) either side. The colour model's run stopped at the shade, at
    539.5: ``--edges boundary`` moves that end to the border's outer step (between pixels 559
    and 560: 559.5) and leaves the left end, already on its step, where it is; a border
    wider than the search (a step 30 px out) leaves the end alone too."""
    mod = _script()
    gray = np.full((480, 848), 40, np.uint8)
    gray[:, 300:540], gray[:, 540:560] = 130, 90
    rows = [200, 180]  # half size; source rows 400.5, 360.5
    lo, hi = np.array([150.0, 150.0]), np.array([270.0, 270.0])  # source 299.5 and 539.5
    new_lo, new_hi = mod.boundary_edges(mod.x_gradient(gray), rows, lo, hi)
    assert new_lo * 2 - 0.5 == pytest.approx([299.5, 299.5], abs=0.05)
    assert new_hi * 2 - 0.5 == pytest.approx([559.5, 559.5], abs=0.05)
    wide = np.full((480, 848), 40, np.uint8)
    wide[:, 300:540], wide[:, 540:570] = 130, 128  # no step within 24 px of 539.5
    wide[:, 570:] = 40
    _, kept = mod.boundary_edges(mod.x_gradient(wide), rows, lo, hi)
    assert kept == pytest.approx(hi)


def test_boundary_truth_is_the_run_truth_moved_out_to_the_pavement_s_edges():
    """Walk a's first frames segmented both ways: the same rows (how far up the path is seen
    does not change), and the boundary edges stand on or outside the run's, never more than
    the search inside (the runs stop short of the paving's edge, not past it)."""
    video = shared("walks", "path-walk-a.mp4")
    mod = _script()
    run = mod.segment_walk(video, **mod.WALKS["path-walk-a"], limit=6)
    bnd = mod.segment_walk(video, **mod.WALKS["path-walk-a"], limit=6, boundary=True)
    assert run.keys() == bnd.keys() and run
    for f in run:
        assert np.array_equal(run[f].rows, bnd[f].rows)
        assert (bnd[f].raw_left <= run[f].raw_left + mod.BOUNDARY_IN + 0.5).all()
        assert (bnd[f].raw_right >= run[f].raw_right - mod.BOUNDARY_IN - 0.5).all()
        # and they do move out, on average, on this walk's shaded right border
        assert (bnd[f].raw_right - run[f].raw_right).mean() > 2.0
