"""The Keystroke-Level Model's estimate of a person's time, worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from tuilabel.core.labels import PathLabel
from tuilabel.synth.annotator import Effort, Habits, SimulatedAnnotator, _Keys
from tuilabel.synth.timemodel import K_SKILLED, R_REACTION, Operators, estimate


def test_the_issues_own_table_worked_by_hand():
    """Issue 25's table per 100 frames: 67 keys (18.76 s), 2.97 keyframes + 3.51 points
    moved (8.748 s), 100 frames watched at 30 fps (3.333 s): 30.84 s, 0.308 s a frame;
    at K = 0.20, 13.4 s of keys: 0.255 s a frame. Counted over 10,000 frames."""
    t = estimate(10_000, 6_700, 297 + 351, 0, 10_000 / 30)
    assert t.keys_s == pytest.approx(1876.0)
    assert t.mental_s == pytest.approx(874.8)
    assert t.watching_s == pytest.approx(333.333, abs=1e-3)
    assert t.per_frame == pytest.approx(0.308413, abs=1e-6)
    assert t.thesis_ratio == pytest.approx(0.31 / 0.308413, abs=1e-4)
    skilled = estimate(10_000, 6_700, 648, 0, 10_000 / 30, Operators(K_SKILLED))
    assert skilled.per_frame == pytest.approx((1340 + 874.8 + 333.333) / 10_000, abs=1e-6)
    # Pointing: a click is a P and (counted by the caller) a K.
    assert estimate(1, 1, 0, 1, 0.0).total_s == pytest.approx(1.1 + 0.28)


def test_watching_counts_the_playback_speed():
    e = Effort(frames=120)
    e.watch(60, 30.0, 2.0)  # 60 frames at 2x: one second
    e.watch(30, 30.0, 0.5)  # 30 at half speed: two
    assert e.watched_frames == 90 and e.watched_s == pytest.approx(3.0)
    assert e.time().watching_s == pytest.approx(3.0)


def test_a_review_stops_a_simple_reaction_late_and_rewinds_by_the_setting():
    """The Model Human Processor's simple reaction (100 + 70 + 70 ms) at 30 fps: 'p' comes
    7 frames (7.2) after the drifted frame at 1x, 14 (14.4) at 2x; a stop_rewind set to it
    lands back on that frame; the stop never passes the run's last frame, the rewind never
    goes before the review's first."""
    assert R_REACTION == pytest.approx(0.100 + 0.070 + 0.070)
    ann = SimulatedAnnotator(Habits(stop_rewind_s=0.0))
    assert ann._stop(40, 30, 60, R_REACTION, 30.0, 1.0) == (47, 47)
    assert ann._stop(40, 30, 60, R_REACTION, 30.0, 2.0) == (54, 54)
    assert ann._stop(40, 30, 50, R_REACTION, 30.0, 2.0) == (50, 50)  # the run ends first
    rewinds = SimulatedAnnotator(Habits())  # stop_rewind set to their reaction
    assert Habits().stop_rewind_s == Habits().reaction_s == R_REACTION
    assert rewinds._stop(40, 30, 60, R_REACTION, 30.0, 2.0) == (54, 40)
    assert rewinds._stop(32, 30, 60, R_REACTION, 30.0, 1.0) == (39, 32)
    assert rewinds._stop(31, 30, 34, R_REACTION, 30.0, 2.0) == (34, 30)  # not before 30


def test_negative_counts_are_refused():
    with pytest.raises(ValueError):
        estimate(10, -1, 0, 0, 0.0)


SIZE = (640, 360)  # one cell: 5 px
TRAIL = np.column_stack([np.full(60, 300.0), np.linspace(359, 60, 60)])  # x = 300


def _mend(xy: np.ndarray, shift: bool = True):
    ann = SimulatedAnnotator(Habits(seed=0, noise_px=0.0, shift_lines=shift))
    effort = Effort()
    keys = _Keys(xy[-1], effort, SIZE)
    old = PathLabel.from_xy(xy, list(range(len(xy))), "tracked")
    pts, _ = ann._mend(old, TRAIL, keys, effort, respace=False)
    return pts, keys.log, effort


def test_a_line_drifted_across_as_a_whole_is_shifted_back_not_moved_point_by_point():
    """Four points 10 px (two cells) right of a straight trail: '{' twice brings them all
    back (2 keys, one decision) instead of four grabs and moves."""
    ys = np.array([359.0, 280.0, 200.0, 120.0])
    pts, log, effort = _mend(np.column_stack([np.full(4, 310.0), ys]))
    assert log == ["left_curly_bracket"] * 2
    assert effort.lines_shifted == 1 and effort.points_moved == 0 and effort.decisions == 1
    np.testing.assert_allclose(pts, np.column_stack([np.full(4, 300.0), ys]))
    # Without the habit, each point is grabbed and moved: more keys, four decisions.
    _, log, effort = _mend(np.column_stack([np.full(4, 310.0), ys]), shift=False)
    assert effort.points_moved == 4 and len(log) > 2


def test_a_drifted_far_end_is_shifted_from_the_grabbed_point_on():
    """Points 0 and 1 on the trail, 2 and 3 15 px right: grab point 2 (shift+tab twice from
    nothing grabbed) and '{' three times; points 0 and 1 are left as they were."""
    xy = np.array([[300.0, 359.0], [300.0, 280.0], [315.0, 200.0], [315.0, 120.0]])
    pts, log, effort = _mend(xy)
    assert log == ["shift+tab"] * 2 + ["left_curly_bracket"] * 3
    np.testing.assert_allclose(pts[:, 0], 300.0)
    assert effort.points_moved == 0


def test_one_point_off_is_moved_alone():
    """Only point 2 off: moving it costs less than any shift (which would move the others
    off the trail)."""
    xy = np.array([[300.0, 359.0], [300.0, 280.0], [312.0, 200.0], [300.0, 120.0]])
    pts, log, effort = _mend(xy)
    assert not {"left_curly_bracket", "right_curly_bracket"} & set(log)
    assert effort.points_moved == 1 and effort.lines_shifted == 0
    np.testing.assert_allclose(pts[:, 0], 300.0, atol=0.5)
