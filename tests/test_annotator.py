"""The simulated annotator: its keystroke counts are real keys, replayable in the labeler."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pytest

from tuilabel.core.frames import ArrayFrames, open_frames
from tuilabel.core.labels import FrameLabel, read_labels
from tuilabel.core.lk import TrackConfig
from tuilabel.core.store import LabelStore
from tuilabel.synth import TrailWalk, WalkSpec, write_walk
from tuilabel.synth.annotator import (
    JUMP_CELLS,
    Habits,
    SimulatedAnnotator,
    _axis_plan,
    cell_px,
    compare_with_truth,
)
from tuilabel.tui.session import Session, Settings


def _fewest_presses(d: int, cell: int) -> int:
    """Breadth-first search over the steps +-jump, +-cell, +-1: an independent count."""
    steps = (JUMP_CELLS * cell, cell, 1)
    seen, queue = {0: 0}, deque([0])
    while queue:
        x = queue.popleft()
        if x == d:
            return seen[x]
        for s in steps:
            for y in (x + s, x - s):
                if abs(y) <= abs(d) + JUMP_CELLS * cell and y not in seen:
                    seen[y] = seen[x] + 1
                    queue.append(y)
    raise AssertionError("unreachable")


@pytest.mark.parametrize("cell", [8, 4, 1])
def test_cursor_plans_are_the_fewest_presses(cell):
    for d in range(-130, 131):
        plan = _axis_plan(d, cell)
        assert plan[0] * JUMP_CELLS * cell + plan[1] * cell + plan[2] == d
        assert sum(map(abs, plan)) == _fewest_presses(d, cell), d


def test_cursor_plans_stay_inside_the_frame():
    # From x=1270 to 1279 in a 1280-wide frame: never jump past the edge and come back.
    plan = _axis_plan(9, 8, at=1270, size=1280)
    assert plan == (0, 1, 1)
    assert 1270 + plan[0] * 40 + plan[1] * 8 <= 1279


WALK = WalkSpec(seconds=2.0, size_wh=(640, 360), seed=4, curves=True, glare=True)


@pytest.fixture(scope="module")
def labeled_walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk")
    files = write_walk(WALK, out, "w")
    truth = read_labels(files.truth)
    dense = TrailWalk(WALK).dense_truth()
    with open_frames(files.video) as src:
        ann = SimulatedAnnotator(Habits(seed=4), TrackConfig.robust(), dense)
        labels, effort = ann.label(src, truth)
    return ann, labels, effort, truth, dense


def _replay(session: Session, keys: tuple[str, ...], cell: int) -> None:
    steps = {"ctrl+": JUMP_CELLS * cell, "": cell, "shift+": 1}
    dirs = {"left": (-1, 0), "right": (1, 0), "up": (0, -1), "down": (0, 1)}
    for key in keys:
        mod, _, name = key.rpartition("+")
        mod = mod + "+" if mod else ""
        if name in dirs:
            dx, dy = dirs[name]
            session.move(dx * steps[mod], dy * steps[mod])
        elif key == "e":
            assert session.extend_point(), session.last_message
        elif key == "m":
            assert session.insert_point(), session.last_message
        elif key in ("left_curly_bracket", "right_curly_bracket"):
            assert session.shift_line(cell if key.startswith("right") else -cell)
        elif key == "tab":
            session.grab(1)
        elif key == "shift+tab":
            session.grab(-1)
        elif key == "enter":
            session.release()
        elif key == "c":
            pass  # the copied path is put on the frame by the test
        else:
            raise AssertionError(f"the annotator pressed a key the labeler lacks: {key}")


@pytest.fixture(scope="module")
def labeled_real_walk():
    """The first 121 frames of path-walk-a with truth, labeled with seed 0 (its lines drift
    across as a whole: the annotator shifts them)."""
    import importlib.util

    from conftest import shared

    from tuilabel.core.labels import Labels

    video = shared("walks", "path-walk-a.mp4")
    spec = importlib.util.spec_from_file_location(
        "bench_effort", Path(__file__).resolve().parents[1] / "bench" / "effort.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    truth, dense = bench.real_truth("path-walk-a")
    first = min(truth.frames)
    span = Labels({f - first: truth[f] for f in truth.frames if f - first <= 120})
    with open_frames(video) as v:
        src = bench.FrameSpan(v, first, first + 120)
        ann = SimulatedAnnotator(
            Habits(seed=0), TrackConfig.robust(), {f - first: d for f, d in dense.items()}
        )
        labels, effort = ann.label(src, span)
    return ann, labels, effort, src.info.size_wh


def _replay_every_keyframe(ann, labels, effort, size_wh, tmp_path) -> set[str]:
    """Each keyframe's keys pressed in a labeling session: exactly the annotator's points.
    Returns the keys pressed."""
    assert len(ann.edits) == effort.keyframes >= 1
    w, h = size_wh
    counted = 0
    for edit in ann.edits:
        store = LabelStore(tmp_path / f"r{edit.frame}.a.labels.csv", size_wh)
        store.lock()
        frames = ArrayFrames([np.zeros((h, w, 3), np.uint8)])
        session = Session(frames, store, "a", "v.mp4", tmp_path / "schema.csv", Settings())
        if edit.start is not None:
            store.commit({0: FrameLabel((edit.start,))})
        session.cursor = edit.cursor.copy()
        _replay(session, edit.keys, cell_px(size_wh))
        got = session.current_path().xy
        assert got.shape == edit.points.shape
        np.testing.assert_allclose(got, edit.points, atol=1e-6)
        np.testing.assert_allclose(labels[edit.frame].paths[0].xy, edit.points, atol=1e-6)
        counted += len(edit.keys)
        store.close()
    # Beyond the edits: one 't' per track, 'g' + frame number + enter per correction.
    assert effort.keystrokes >= counted + effort.track_presses
    return {k for edit in ann.edits for k in edit.keys}


def test_every_keyframe_replays_in_the_labeler_to_the_same_points(labeled_walk, tmp_path):
    """The keys the annotator counts, pressed in a real labeling session, make exactly the
    points it labeled: the keystroke figures of the benchmark are keys a person can press."""
    ann, labels, effort, _, _ = labeled_walk
    _replay_every_keyframe(ann, labels, effort, WALK.size_wh, tmp_path)


@pytest.mark.realdata
def test_keyframes_on_a_real_walk_replay_with_the_line_shift_keys(labeled_real_walk, tmp_path):
    """On real footage the annotator shifts drifted lines across ('{' '}'); those keys
    replay in the labeler to the same points as well."""
    pressed = _replay_every_keyframe(*labeled_real_walk, tmp_path)
    assert pressed & {"left_curly_bracket", "right_curly_bracket"}, pressed
    ann, _, effort, _ = labeled_real_walk
    assert effort.lines_shifted >= 1


@pytest.mark.parametrize("lay", [0, 3, 6, 10])
def test_a_person_who_lays_n_points_inserts_them_in_the_longest_segments(lay):
    """A straight three-point line on a straight trail cuts no bend: mending only what
    drifted leaves it as it is; a person who lays N points inserts ('m') in the longest
    segment, one by one, each nudged onto the trail, until the line has N (at most ten)."""
    from tuilabel.core.labels import Labels
    from tuilabel.synth.annotator import Effort, _Keys

    line = np.column_stack([np.full(50, 300.0), np.linspace(359, 100, 50)])  # x = 300
    pts = np.array([[300.0, 359.0], [300.0, 300.0], [300.0, 100.0]])
    ann = SimulatedAnnotator(Habits(seed=1, noise_px=0.0, lay_points=lay))
    effort = Effort()
    keys = _Keys(pts[-1], effort, (640, 360))
    out, ids = ann._insert(pts, [0, 1, 2], line, Labels(), keys, effort)
    want = max(3, lay)
    assert len(out) == len(ids) == want and len(set(ids)) == want
    assert keys.log.count("m") == want - 3
    assert np.all(np.diff(out[:, 1]) < 0)  # still in order up the trail
    np.testing.assert_allclose(out[:, 0], 300.0, atol=1.0)  # on the trail (to a pixel)
    if lay == 6:  # 59 and 200 px segments: the long one is split, then its halves...
        np.testing.assert_allclose(out[:, 1], [359, 300, 250, 200, 150, 100], atol=1.0)


def test_a_line_that_starts_well_up_its_trail_is_corrected():
    """On the trail, in order, ten points up to the trail's far end: a line that starts 80 px
    up the trail from where it enters the view (a polygon missing its widest part) is
    corrected; one that starts 20 px up is not (coverage 60 px at either end)."""
    trail = np.column_stack([np.full(10, 300.0), np.linspace(359, 100, 10)])
    truth = FrameLabel.single(trail)
    ann = SimulatedAnnotator(Habits(seed=0))
    for start, fix in ((359 - 80, True), (359 - 20, False)):
        drawn = np.column_stack([np.full(5, 300.0), np.linspace(start, 100, 5)])
        assert ann._needs_fix(FrameLabel.single(drawn), truth, 0) is fix, start


def test_labels_follow_the_truth(labeled_walk):
    ann, labels, effort, truth, dense = labeled_walk
    q = compare_with_truth(labels, truth, WALK.size_wh, dense)
    assert q["labeled_frames"] == len(truth.frames)
    assert q["mean_iou"] > 0.85 and q["mean_error_px"] < ann.habits.tolerance_px
