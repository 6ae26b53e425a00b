"""Propagation, the thesis's boundary rules, stop reasons, and the backward blend."""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import known_motion_frames, known_positions, noise_frames, shared, trail_photo

import tuilabel.core.track as track_mod
from tuilabel.core.errors import FrameDecodeError, TrackingError
from tuilabel.core.frames import ArrayFrames, open_frames
from tuilabel.core.geometry import project_to_polyline
from tuilabel.core.labels import (
    FrameLabel,
    Labels,
    PathLabel,
    read_labels,
    unreadable_rows,
    write_labels,
)
from tuilabel.core.lk import TrackConfig
from tuilabel.core.track import (
    BY_ARC,
    BY_ARC_HELD,
    BY_ID,
    CANCELLED,
    DECODE,
    END,
    FB_ERROR,
    KEYFRAME,
    LOST,
    NO_POINTS,
    SAME_HEIGHT,
    TrackGeometry,
    apply_boundary_rules,
    backward_blend,
    blend_path,
    blend_paths,
    blend_tracks,
    blend_weights,
    clamp_to_side,
    propagate,
    slide_to_row,
)
from tuilabel.synth.annotator import compare_with_truth

GEOM = TrackGeometry((1280, 720), horizon=150, bottom_margin=12, side_margin=12)
CFG = TrackConfig()


# --------------------------------------------------------------------------- rules


def test_geometry_scales_with_frame_size():
    g = TrackGeometry.for_size((1280, 720))
    assert g.horizon == 150 and g.y_max == pytest.approx(720 - 1 - 11.5)
    small = TrackGeometry.for_size((640, 360))
    assert small.horizon == 75
    assert small.bottom_margin >= CFG.win_size / 2  # the LK window stays inside


def test_slide_first_point_along_the_line_eq_2_1_to_2_4():
    # Line through (100, 730) and (200, 630): slope -1, intercept 830; at y = 707 x = 123.
    p = slide_to_row(np.array([100.0, 730.0]), np.array([200.0, 630.0]), 707.0)
    assert p == pytest.approx([123.0, 707.0])
    # A vertical line keeps x (eq. 2.3 would divide by a zero slope).
    assert slide_to_row(np.array([50.0, 800.0]), np.array([50.0, 500.0]), 707.0) == pytest.approx(
        [50.0, 707.0]
    )


def test_clamp_last_point_along_its_segment_eq_2_5_to_2_6():
    # Segment from (1200, 400) to (1300, 300): slope -1; at x = 1267, y = 333.
    p = clamp_to_side(np.array([1200.0, 400.0]), np.array([1300.0, 300.0]), 1267.0)
    assert p == pytest.approx([1267.0, 333.0])


def _rules(points, ok=None, fb=None, ids=None):
    pts = np.array(points, float)
    ok = np.ones(len(pts), bool) if ok is None else np.array(ok)
    ids = tuple(range(len(pts))) if ids is None else ids
    return apply_boundary_rules(pts, ids, ok, GEOM, CFG, None if fb is None else np.array(fb))


@pytest.mark.parametrize(
    ("points", "ok", "fb", "expect_xy", "expect_ids", "failed", "same"),
    [
        # All inside: untouched.
        (
            [(640, 700), (630, 500), (620, 300)],
            None,
            None,
            [(640, 700), (630, 500), (620, 300)],
            (0, 1, 2),
            (),
            False,
        ),
        # First point below the margin (y_max = 707) slides up its line, even if LK lost it.
        (
            [(640, 719), (640, 500)],
            [False, True],
            None,
            [(640, 707), (640, 500)],
            (0, 1),
            (),
            False,
        ),
        # Last point beyond the right margin (x_max = 1267) is clamped along its segment.
        (
            [(640, 700), (1200, 400), (1300, 300)],
            [True, True, False],
            None,
            [(640, 700), (1200, 400), (1267, 333)],
            (0, 1, 2),
            (),
            False,
        ),
        # A point above the horizon is dropped with its id.
        (
            [(640, 700), (630, 400), (620, 140)],
            None,
            None,
            [(640, 700), (630, 400)],
            (0, 1),
            (),
            False,
        ),
        # A middle point LK lost is a failure at its position.
        (
            [(640, 700), (630, 500), (620, 300)],
            [True, False, True],
            None,
            [(640, 700), (630, 500), (620, 300)],
            (0, 1, 2),
            ((1, LOST),),
            False,
        ),
        # Forward-backward error above 2 px is a failure too.
        (
            [(640, 700), (630, 500), (620, 300)],
            None,
            [0.1, 0.2, 3.5],
            [(640, 700), (630, 500), (620, 300)],
            (0, 1, 2),
            ((2, FB_ERROR),),
            False,
        ),
        # First and second points at the same height: readjust.
        (
            [(640, 600), (700, 600.5), (620, 300)],
            None,
            None,
            [(640, 600), (700, 600.5), (620, 300)],
            (0, 1, 2),
            (),
            True,
        ),
        # Sliding the first point onto the second one's row is "same height" too.
        ([(640, 730), (700, 707)], None, None, None, (0, 1), (), True),
    ],
)
def test_boundary_rules(points, ok, fb, expect_xy, expect_ids, failed, same):
    res = _rules(points, ok, fb)
    if expect_xy is not None:
        assert res.points_xy == pytest.approx(np.array(expect_xy, float))
    assert res.ids == expect_ids
    assert tuple((pos, reason) for pos, reason, _ in res.failed) == failed
    assert res.same_height == same


def test_dropped_point_keeps_identity_of_the_rest():
    res = _rules([(640, 700), (630, 140), (620, 300)], ids=(4, 9, 2))
    assert res.ids == (4, 2)


# --------------------------------------------------------------------------- propagation


@pytest.fixture(scope="module")
def photo():
    return trail_photo()


@pytest.fixture(scope="module")
def walk(photo):
    return ArrayFrames(known_motion_frames(photo, 30))


@pytest.fixture(scope="module")
def texture():
    """A textured 30-frame clip made here: for tests that need frames, not the photo."""
    return ArrayFrames(noise_frames(30, size_wh=(640, 480)))


def _line(n=6, x=320.0, y0=440.0, y1=250.0):
    ys = np.linspace(y0, y1, n)
    return FrameLabel.single(np.column_stack([np.full(n, x) + np.linspace(0, 30, n), ys]))


def test_propagation_follows_known_motion(photo, walk):
    start = _line()
    run = propagate(walk, 0, start, 20, CFG)
    assert run.stop is None and sorted(run.frames) == list(range(1, 21))
    for k in (5, 20):
        path = run.frames[k].paths[0]
        assert path.source == "tracked" and path.ids == start.paths[0].ids
        truth = known_positions(start.paths[0].xy, k, photo.shape[1::-1])
        err = np.linalg.norm(path.xy - truth, axis=1)
        assert np.median(err) < 0.3 and err.max() < 1.0, (k, err)


def _jolting(photo, n=24, amp=12.0, period=18.0):
    """Frames of the photo's centre shifted down by amp * sin(2 pi k / period) px: a camera
    jolting up and down, accelerating all the time; and those shifts."""
    h, w = photo.shape[:2]
    x0, y0 = (w - 640) // 2, (h - 480) // 2
    dy = amp * np.sin(2 * np.pi * np.arange(n) / period)
    frames = []
    for k in range(n):
        m = np.float64([[1, 0, 0.3 * k], [0, 1, dy[k]]])
        moved = cv2.warpAffine(photo, m, (w, h), flags=cv2.INTER_CUBIC)
        frames.append(np.ascontiguousarray(moved[y0 : y0 + 480, x0 : x0 + 640]))
    return ArrayFrames(frames), dy


def test_a_point_tracked_right_under_a_jolt_is_not_called_lost(photo):
    """A camera jolting 10 px up and down every 10 frames: the way back starts as far from
    home as the forward guess missed (3.7 px at frame 3), where one pyramid level stopped
    partway (4.5 px) and the run stopped with fb_error on a point tracked right. The ladder
    settles it: all 39 frames tracked, on the truth."""
    clip, dy = _jolting(photo, n=40, amp=10.0, period=10.0)
    start = _line(n=8)
    run = propagate(clip, 0, start, 39, CFG)
    assert run.stop is None, run.stop
    for k in (3, 20, 39):
        truth = start.paths[0].xy + [0.3 * k, dy[k]]
        assert np.linalg.norm(run.frames[k].paths[0].xy - truth, axis=1).max() < 0.3, k


def test_progress_and_cancel(texture):
    seen = []
    calls = {"n": 0}

    def cancel():
        calls["n"] += 1
        return calls["n"] > 4

    run = propagate(
        texture, 0, _line(), 20, CFG, progress=lambda d, t: seen.append((d, t)), cancel=cancel
    )
    assert run.stop.reason == CANCELLED and sorted(run.frames) == [1, 2, 3, 4]
    assert seen[0] == (0, 20) and seen[-1] == (4, 20)


def test_stops_before_a_keyframe_and_at_the_end(texture):
    run = propagate(texture, 0, _line(), 20, CFG, stop_at={7})
    assert run.stop.reason == KEYFRAME and run.stop.frame == 7 and run.last_frame == 6
    run = propagate(texture, 25, _line(), 20, CFG)
    assert run.stop.reason == END and run.last_frame == 29


def test_stops_where_the_scene_goes_blank(photo):
    frames = known_motion_frames(photo, 10)
    for k in range(6, 10):
        frames[k] = np.full_like(frames[k], 90)
    run = propagate(ArrayFrames(frames), 0, _line(), 9, CFG)
    assert run.stop.frame == 6 and run.stop.reason in (LOST, FB_ERROR)
    assert run.last_frame == 5 and run.stop.point is not None
    # The thesis tracker stops there too, on LK status alone or later: never earlier.
    thesis = propagate(ArrayFrames(frames), 0, _line(), 9, TrackConfig.thesis())
    assert thesis.last_frame >= 5


def test_first_point_slides_along_the_line_as_the_camera_walks_on():
    # Texture moving straight down 3 px a frame: the bottom point reaches the margin and
    # must stay there, sliding along the line, while the others descend.
    frames = noise_frames(40, size_wh=(320, 240), drift=(0.0, 3.0))
    src = ArrayFrames(frames)
    geom = TrackGeometry.for_size((320, 240))
    start = FrameLabel.single([(160, 200), (170, 150), (180, 100)])
    run = propagate(src, 0, start, 30, CFG, geom)
    ys0 = [run.frames[f].paths[0].points[0][1] for f in sorted(run.frames)]
    assert max(ys0) <= geom.y_max + 1e-6
    assert len(run.frames) >= 10  # it kept going after reaching the margin
    later = run.frames[max(run.frames)].paths[0].xy
    assert later[0, 1] == pytest.approx(geom.y_max)
    # The slid point lies on the line through the (moved) first two points: with the
    # texture moving straight down, x drifts toward the second point's side.
    assert later[0, 0] > 160.5


def test_same_height_stop_names_the_second_point():
    frames = noise_frames(80, size_wh=(320, 240), drift=(0.0, 4.0))
    geom = TrackGeometry.for_size((320, 240))
    start = FrameLabel.single([(160, 215), (165, 190), (170, 120)])
    run = propagate(ArrayFrames(frames), 0, start, 70, CFG, geom)
    assert run.stop is not None and run.stop.reason == SAME_HEIGHT
    assert run.stop.point == 1 and run.stop.pid == 1


def test_a_distant_path_may_run_sideways_until_it_comes_down_to_the_bottom():
    """A trail seen across a clearing: its line starts mid-frame and runs sideways, the first
    two points at one height. Not the bottom rule's business while it is distant; once the
    walker's motion brings its first point down to the bottom it is an ordinary path, and
    the thesis's rule stops it there, as it would have stopped an ordinary path at once."""
    frames = ArrayFrames(noise_frames(40, size_wh=(320, 240), drift=(0.0, 2.0)))
    geom = TrackGeometry.for_size((320, 240))
    sideways = [(120, 212), (200, 212), (230, 150)]
    run = propagate(frames, 0, FrameLabel.single(sideways), 30, CFG, geom)
    assert run.stop is not None and run.stop.reason == SAME_HEIGHT
    # 2 px a frame: the first point passes the bottom margin (y_max 228.5) at frame 9.
    assert run.stop.frame == 9 and sorted(run.frames) == list(range(1, 9))
    assert all(len(lab.paths[0]) == 3 for lab in run.frames.values())
    # The same line starting on the bottom is an ordinary path: stopped at once.
    ordinary = [(120, geom.y_max), (200, geom.y_max), (230, 150)]
    run = propagate(frames, 0, FrameLabel.single(ordinary), 30, CFG, geom)
    assert run.stop is not None and run.stop.reason == SAME_HEIGHT and run.stop.frame == 1


def test_boundary_rules_leave_a_distant_path_level_but_not_one_at_the_bottom():
    geom = TrackGeometry.for_size((320, 240))
    level = np.array([(120.0, 150.0), (200.0, 150.0), (230.0, 120.0)])
    ok = np.ones(3, bool)
    assert not apply_boundary_rules(level, (0, 1, 2), ok, geom, CFG, distant=True).same_height
    assert apply_boundary_rules(level, (0, 1, 2), ok, geom, CFG).same_height
    down = level + [0, geom.y_max - 150 + 3]  # its first point past the bottom margin
    res = apply_boundary_rules(down, (0, 1, 2), ok, geom, CFG, distant=True)
    assert res.points_xy[0, 1] == pytest.approx(geom.y_max) and res.same_height


def test_points_rising_past_the_horizon_are_dropped():
    frames = noise_frames(60, size_wh=(320, 240), drift=(0.0, -3.0))
    geom = TrackGeometry.for_size((320, 240))
    start = FrameLabel.single([(160, 200), (165, 120), (170, 70)])
    run = propagate(ArrayFrames(frames), 0, start, 40, CFG, geom)
    counts = [len(run.frames[f].paths[0]) for f in sorted(run.frames)]
    assert counts[0] == 3 and min(counts) < 3
    assert all(y >= geom.horizon for f in run.frames.values() for _, y in f.paths[0].points)
    assert run.stop is None or run.stop.reason == NO_POINTS


def test_decode_error_stops_cleanly(texture):
    class Broken(ArrayFrames):
        def _decode(self, idx):
            if idx == 4:
                raise FrameDecodeError(self.path, idx, "corrupt")
            return super()._decode(idx)

    src = Broken([texture.read(i) for i in range(10)])
    run = propagate(src, 0, _line(), 9, CFG)
    assert run.stop.reason == DECODE and run.stop.frame == 4 and run.last_frame == 3


def test_no_points_is_an_error(texture):
    with pytest.raises(TrackingError, match="no points"):
        propagate(texture, 0, FrameLabel(()), 5)


def test_two_paths_track_together(texture):
    two = FrameLabel((_line().paths[0], PathLabel.from_xy([(500, 440), (480, 300)], [5, 6])))
    run = propagate(texture, 0, two, 5, CFG)
    assert run.stop is None
    assert [len(p) for p in run.frames[5].paths] == [6, 2]
    assert run.frames[5].paths[1].ids == (5, 6)


# --------------------------------------------------------------------------- blend


@pytest.mark.parametrize(
    ("f", "j", "k", "wf", "wb"),
    [(1, 0, 4, 0.75, 0.25), (2, 0, 4, 0.5, 0.5), (3, 0, 4, 0.25, 0.75), (15, 10, 20, 0.5, 0.5)],
)
def test_blend_weights_eq_2_8(f, j, k, wf, wb):
    assert blend_weights(f, j, k) == pytest.approx((wf, wb))


def test_blend_matches_points_by_identity():
    fwd = PathLabel.from_xy([(0, 700), (10, 500), (20, 300), (30, 200)], [0, 1, 2, 3], "tracked")
    # At the new keyframe point 1 was deleted and point 7 added between 2 and 3.
    bwd = PathLabel.from_xy([(4, 700), (24, 300), (50, 250), (34, 200)], [0, 2, 7, 3], "tracked")
    out = blend_paths(fwd, bwd, 0.75, 0.25)
    assert out.ids == (0, 1, 2, 7, 3)
    assert out.xy == pytest.approx(
        np.array([(1.0, 700.0), (10.0, 500.0), (21.0, 300.0), (50.0, 250.0), (31.0, 200.0)])
    )
    assert out.source == "blended"


def test_blend_tracks_uses_what_reached_each_frame():
    p = PathLabel.from_xy([(0, 700), (0, 500)], source="tracked")
    q = PathLabel.from_xy([(8, 700), (8, 500)], source="tracked")
    fwd = {1: FrameLabel((p,)), 2: FrameLabel((p,))}  # forward stopped after frame 2
    bwd = {2: FrameLabel((q,)), 3: FrameLabel((q,))}  # backward lost everything before 2
    out = blend_tracks(fwd, bwd, 0, 5)
    assert out[1].paths[0].points[0] == (0.0, 700.0) and out[1].paths[0].source == "tracked"
    assert out[2].paths[0].points[0][0] == pytest.approx(8 * 2 / 5)
    assert out[3].paths[0].points[0] == (8.0, 700.0)
    assert out[4] is None  # neither track: the gap shows


def _vertical(x, ids=(0, 1, 2), top=300.0):
    ys = np.linspace(479.0, top, len(ids))
    return FrameLabel((PathLabel.from_xy(np.column_stack([np.full(len(ids), x), ys]), ids),))


def test_lines_apart_counts_only_where_both_lines_reach():
    a = np.array([(100.0, 479.0), (100.0, 300.0)])
    b = np.array([(107.0, 479.0), (107.0, 400.0), (160.0, 200.0)])  # goes on, off to the side
    # b's top point (y=200) lies above a's span of rows: not counted. a's top point
    # (100, 300) lies within b's span; its nearest spot on b is on the segment
    # (107, 400)-(160, 200), worked out here by hand.
    seg = np.array([160.0 - 107.0, 200.0 - 400.0])
    rel = np.array([100.0 - 107.0, 300.0 - 400.0])
    t = rel @ seg / (seg @ seg)
    by_hand = float(np.linalg.norm(rel - t * seg))
    assert track_mod._lines_apart(a, b) == pytest.approx(max(7.0, by_hand))
    assert track_mod._lines_apart(a, a) == 0.0


def test_a_backward_track_that_goes_astray_is_not_blended_in():
    """Forward drifts 1 px a frame (the person corrects 10 px at k = 10); the backward track
    is right near k but from frame 4 back runs off 60 px: frames 1..4 keep the forward track,
    and the blend's ramp starts at 4, so nothing jumps."""
    j, k = 0, 10
    fwd = {f: _vertical(200.0 + f) for f in range(1, k)}
    bwd = {f: _vertical(210.0 if f > 4 else 270.0) for f in range(1, k)}
    astray = track_mod.backward_astray(fwd, bwd, j, k, 480)
    assert list(astray) == [0] and astray[0][0] == 4 and astray[0][1] == pytest.approx(66.0)
    out = blend_tracks(fwd, bwd, j, k, since={0: 4})
    for f in range(1, 5):
        assert out[f].paths[0].xy[:, 0] == pytest.approx(200.0 + f)
    for f in range(5, k):
        wb = (f - 4) / (k - 4)
        assert out[f].paths[0].xy[:, 0] == pytest.approx((1 - wb) * (200.0 + f) + wb * 210.0)
    # Tracks that close in towards j, as the blend assumes, are blended all the way.
    good = {f: _vertical(210.0) for f in range(1, k)}
    assert track_mod.backward_astray(fwd, good, j, k, 480) == {}


def test_backward_blend_says_where_the_backward_track_went_astray(monkeypatch, walk):
    j, k = 0, 10
    labels = Labels({j: _vertical(200.0), k: _vertical(210.0)})  # manual: keyframes
    runs = {
        1: track_mod.TrackRun(frames={f: _vertical(200.0 + f) for f in range(1, k)}),
        -1: track_mod.TrackRun(
            frames={f: _vertical(210.0 if f > 4 else 270.0) for f in range(1, k)},
            start=k,
            direction=-1,
        ),
    }
    monkeypatch.setattr(track_mod, "propagate", lambda *a, direction=1, **kw: runs[direction])
    res = backward_blend(walk, labels, k, CFG)
    assert res.astray == {0: (4, pytest.approx(66.0))}
    assert "backward track left the forward one by 66 px at frame 4" in res.how
    assert "frames 1..4 keep the forward track" in res.how
    assert res.edits[3].paths[0].xy[:, 0] == pytest.approx(203.0)


def test_backward_blend_between_keyframes(photo, walk):
    size = photo.shape[1::-1]
    start = _line()
    truth0 = start.paths[0].xy
    labels = Labels({0: start})
    k = 16
    # The annotator corrects frame k: the truth there, shifted 4 px right.
    corrected = known_positions(truth0, k, size) + [4.0, 0.0]
    labels.set(k, FrameLabel.single(corrected))
    res = backward_blend(walk, labels, k, CFG)
    assert res.j == 0 and sorted(res.edits) == list(range(1, k))
    for f in (1, 8, 15):
        got = res.edits[f].paths[0]
        assert got.source == "blended"
        # Forward track ~ truth; backward track ~ truth + 4 px: blended by (f - j)/(k - j).
        expect = known_positions(truth0, f, size) + [4.0 * f / k, 0.0]
        assert np.abs(got.xy - expect).max() < 0.6, f


def test_backward_blend_point_added_and_deleted(photo, walk):
    size = photo.shape[1::-1]
    start = _line(4)
    labels = Labels({0: start})
    at_k = known_positions(start.paths[0].xy, 10, size)
    # Delete point 1, add a new point (id 9) between points 2 and 3.
    new_pt = (at_k[2] + at_k[3]) / 2
    pts = np.array([at_k[0], at_k[2], new_pt, at_k[3]])
    labels.set(10, FrameLabel((PathLabel.from_xy(pts, [0, 2, 9, 3]),)))
    res = backward_blend(walk, labels, 10, CFG)
    mid = res.edits[5].paths[0]
    assert mid.ids == (0, 1, 2, 9, 3)
    fwd_only = mid.xy[1]
    assert np.linalg.norm(fwd_only - known_positions(start.paths[0].xy, 5, size)[1]) < 0.6


def test_backward_blend_needs_a_keyframe_and_skips_neighbours(texture):
    labels = Labels({0: _line(), 1: _line()})
    assert backward_blend(texture, labels, 1, CFG).edits == {}
    labels.set(3, _line().with_source("tracked"))
    with pytest.raises(TrackingError, match="not a manual keyframe"):
        backward_blend(texture, labels, 3, CFG)


# --------------------------------------------------------------------------- robust tracker


def test_robust_tracker_follows_the_ground_where_point_lk_stops():
    from tuilabel.synth import TrailWalk, WalkSpec
    from tuilabel.synth.annotator import distance_to_polyline, resample

    spec = WalkSpec(seconds=1.4, size_wh=(640, 360), seed=7, curves=True)
    walk = TrailWalk(spec)
    src = ArrayFrames([walk.frame(k) for k in range(spec.n_frames)])
    dense = {k: walk.truth_line(k, n_points=300) for k in range(spec.n_frames)}
    start = FrameLabel.single(resample(dense[0], 7))
    robust = propagate(src, 0, start, 40, TrackConfig.robust())
    assert robust.stop is None and len(robust.frames) == 40
    err = np.concatenate(
        [distance_to_polyline(robust.frames[k].paths[0].xy[1:-1], dense[k]) for k in range(1, 41)]
    )
    assert np.median(err) < 1.5, np.median(err)  # the inner points stay on the trail
    # The thesis's rule stops where the second point comes down to the first one's height;
    # the robust tracker drops the first point there and goes on.
    plain = propagate(src, 0, start, 40, TrackConfig())
    assert plain.stop is not None and plain.last_frame < 40
    assert len(robust.frames[40].paths[0]) < 7


def test_robust_tracker_stops_when_the_ground_is_lost():
    frames = noise_frames(12, size_wh=(320, 240))
    for k in range(6, 12):
        frames[k] = np.full_like(frames[k], 120)
    run = propagate(
        ArrayFrames(frames),
        0,
        FrameLabel.single([(160, 230), (165, 150)]),
        10,
        TrackConfig.robust(),
    )
    assert run.stop.frame == 6 and run.stop.reason == LOST
    assert "ground" in run.stop.detail


def test_bottom_rule_drop_makes_the_second_point_the_first():
    from dataclasses import replace

    cfg = replace(CFG, bottom_rule="drop")
    res = apply_boundary_rules(
        np.array([(640, 700), (650, 700.5), (660, 400)], float),
        (4, 5, 6),
        np.ones(3, bool),
        GEOM,
        cfg,
    )
    assert res.ids == (5, 6) and not res.same_height


def test_blend_past_ten_points_keeps_shared_then_forward_points():
    fwd = PathLabel.from_xy([(0, 700 - 50 * i) for i in range(8)], range(8), "tracked")
    bwd = PathLabel.from_xy(
        [(4, 700 - 50 * i) for i in range(4, 8)] + [(9, 300), (9, 280), (9, 260), (9, 240)],
        [4, 5, 6, 7, 20, 21, 22, 23],
        "tracked",
    )
    out = blend_paths(fwd, bwd, 0.5, 0.5)
    assert len(out) == 10
    assert set(out.ids) == set(range(8)) | {20, 21}  # two of the four carried-back dropped


def test_robust_tracker_reacquires_after_one_bad_frame():
    frames = noise_frames(14, size_wh=(320, 240), drift=(0.5, 1.0))
    frames[6] = np.full_like(frames[6], 250)  # a glare-white frame
    start = FrameLabel.single([(160, 230), (165, 150), (170, 100)])
    run = propagate(ArrayFrames(frames), 0, start, 12, TrackConfig.robust())
    assert run.stop is None and sorted(run.frames) == list(range(1, 13))
    # Frame 6 is interpolated between its neighbours; frame 12 is where the drift says.
    p5, p6, p7 = (run.frames[k].paths[0].xy for k in (5, 6, 7))
    assert p6 == pytest.approx((p5 + p7) / 2, abs=0.05)
    assert run.frames[12].paths[0].xy[1:] == pytest.approx(
        start.paths[0].xy[1:] + [6.0, 12.0], abs=0.5
    )


def test_after_jumping_a_bad_frame_the_next_step_is_predicted_per_frame():
    """Past a glare-white frame the robust tracker re-acquires the ground two frames on; the
    velocity it hands the next step (and a run that continues it) is the motion of one
    frame, not of the two it jumped."""
    frames = noise_frames(9, size_wh=(320, 240), drift=(0.5, 1.0))
    frames[6] = np.full_like(frames[6], 250)
    start = FrameLabel.single([(160, 230), (165, 150), (170, 100)])
    run = propagate(ArrayFrames(frames), 0, start, 7, TrackConfig.robust())
    assert sorted(run.frames) == list(range(1, 8))  # 6 interpolated, 7 re-acquired: the end
    for (_, pid), v in run.velocity.items():
        if pid != 0:  # (the anchored first point slides along the bottom row)
            assert v == pytest.approx([0.5, 1.0], abs=0.15), (pid, v)


def test_anchored_first_point_is_slid_down_from_above_too():
    from dataclasses import replace

    cfg = replace(CFG, anchor_bottom=True)
    pts = np.array([(640, 690), (650, 590), (660, 400)], float)
    # Not anchored: the thesis's rule leaves a first point above the bottom margin alone.
    assert apply_boundary_rules(pts, (0, 1, 2), np.ones(3, bool), GEOM, cfg).points_xy[0] == (
        pytest.approx([640, 690])
    )
    res = apply_boundary_rules(pts, (0, 1, 2), np.ones(3, bool), GEOM, cfg, anchored=True)
    # Along the line through (640, 690) and (650, 590) down to y_max = 707: x = 638.3.
    assert res.points_xy[0] == pytest.approx([638.3, 707.0])
    # First two points nearly level: the line through the second and third is used.
    level = np.array([(640, 705), (700, 700), (720, 600)], float)
    res = apply_boundary_rules(level, (0, 1, 2), np.ones(3, bool), GEOM, cfg, anchored=True)
    assert res.points_xy[0] == pytest.approx([698.6, 707.0])


def test_backward_blend_keeps_the_line_on_the_bottom_row():
    """Forwards, the first point of a walked path sits on the bottom row (the line's end, not a
    ground spot); tracked backwards from a later keyframe it must stay there too, or the blend
    of the two pulls the line's end up off the bottom of the image."""
    from tuilabel.synth import TrailWalk, WalkSpec
    from tuilabel.synth.annotator import distance_to_polyline, resample

    spec = WalkSpec(seconds=1.4, size_wh=(640, 360), seed=5)
    walk = TrailWalk(spec)
    src = ArrayFrames([walk.frame(k) for k in range(spec.n_frames)])
    dense = {k: walk.truth_line(k, n_points=300) for k in range(spec.n_frames)}
    cfg = TrackConfig.robust()
    xy = resample(dense[0], 6)
    xy[0, 1] = 359.0  # on the bottom row
    labels = Labels()
    labels.set(0, FrameLabel((PathLabel.from_xy(xy, range(6), "manual"),)))
    # The keyframe at 40: the path tracked there, its points nudged 3 px across.
    fwd = propagate(src, 0, labels[0], 40, cfg).frames[40].paths[0]
    labels.set(40, FrameLabel((PathLabel.from_xy(fwd.xy + (3.0, 0.0), fwd.ids, "manual"),)))
    assert len(fwd) >= 3 and fwd.xy[0, 1] == pytest.approx(359.0)
    res = backward_blend(src, labels, 40, cfg)
    for f in range(1, 40):
        xy = res.edits[f].paths[0].xy
        assert xy[0, 1] == pytest.approx(359.0), f
        assert distance_to_polyline(xy, dense[f]).max() < 6.0, f


def test_backward_pass_drops_an_anchor_extrapolated_too_far():
    """Backwards, the ground near the bottom was behind the camera at the keyframe: once the
    anchor's first segment spans more than 30 % of the height it is dropped, not guessed."""
    from tuilabel.core.track import ANCHOR_MAX_SPAN
    from tuilabel.synth import TrailWalk, WalkSpec
    from tuilabel.synth.annotator import resample

    spec = WalkSpec(seconds=2.0, size_wh=(640, 360), seed=5)
    walk = TrailWalk(spec)
    src = ArrayFrames([walk.frame(k) for k in range(spec.n_frames)])
    k = spec.n_frames - 1
    xy = resample(walk.truth_line(k, n_points=300), 6)
    xy[0, 1] = 359.0
    start = FrameLabel((PathLabel.from_xy(xy, range(6), "manual"),))
    run = propagate(src, k, start, k, TrackConfig.robust(), direction=-1, drop_lost=True)
    dropped = [d for d in run.dropped if d[3] == "anchor"]
    assert len(dropped) == 1 and dropped[0][2] == 0
    at = dropped[0][0]
    for f, lab in run.frames.items():
        p = lab.paths[0]
        if f > at:  # kept while the first segment was short enough, on the bottom row
            assert p.ids[0] == 0 and p.xy[0, 1] == pytest.approx(359.0)
            assert p.xy[0, 1] - p.xy[1, 1] <= ANCHOR_MAX_SPAN * 360
        else:
            assert 0 not in p.ids


# --------------------------------------------------------------------------- inside the frame


def test_anchor_slid_along_a_sideways_first_segment_stops_at_the_side():
    """Issue 9: a first point on the bottom row whose first segment runs nearly sideways,
    slid back to the bottom row, would land far outside the frame (x = -246): it stops at
    the side, on the line through the first two points, and says so."""
    # Points 0-1 rise 15 px over 200 px to the right: their line meets the bottom row
    # (707) at x = 300 - 32 * 200 / 15 = -127, left of the frame.
    pts = np.array([(100.0, 690.0), (300.0, 675.0), (320.0, 600.0), (340.0, 500.0)])
    res = apply_boundary_rules(pts, (7, 8, 9, 10), np.ones(4, bool), GEOM, CFG, anchored=True)
    w = GEOM.size_wh[0]
    assert 0 <= res.points_xy[0, 0] <= w - 1 and res.points_xy[0, 1] <= GEOM.y_max
    # At the left side, on the line through the first two points: y by hand.
    assert res.points_xy[0] == pytest.approx((0.0, 675 + 300 * 15 / 200))
    assert res.points_xy[1, 1] < res.points_xy[0, 1]  # below the second point: in order
    assert res.changes == ((7, "held"),)
    assert res.ids == (7, 8, 9, 10)


def test_a_point_leaving_by_the_side_cuts_the_line_there():
    """A point along the line that left by a side (the path turning out of view): the line
    ends at the side, on the segment that left; the points beyond go, reported."""
    pts = np.array([(600.0, 700.0), (900.0, 500.0), (1400.0, 400.0), (1350.0, 300.0)])
    res = apply_boundary_rules(pts, (0, 1, 2, 3), np.ones(4, bool), GEOM, CFG)
    assert res.ids == (0, 1, 2)
    assert res.points_xy[-1, 0] == GEOM.size_wh[0] - 1
    # on the segment from point 1 to point 2: y from the slope
    slope = (400 - 500) / (1400 - 900)
    assert res.points_xy[-1, 1] == pytest.approx(500 + slope * (1279 - 900))
    assert res.changes == ((3, "side"),)


def test_tracking_off_the_side_keeps_every_written_point_inside_the_frame():
    """The robust (ground) tracker moves every point with the ground, lost or not: with the
    camera panning the whole line leaves by the left, and no frame it writes holds a point
    the reader would refuse."""
    frames = noise_frames(40, size_wh=(320, 240), drift=(-6.0, 0.0))  # texture moves left
    start = FrameLabel.single([(40, 239), (30, 200), (20, 150), (12, 100)])
    for cfg in (TrackConfig.robust(), TrackConfig()):
        run = propagate(ArrayFrames(frames), 0, start, 38, cfg)
        assert run.frames, cfg
        labels = Labels(dict(run.frames))
        assert unreadable_rows(labels, (320, 240)) == []
        assert any(reason in ("side", "outside") for *_, reason in run.dropped) or run.held


def test_blend_of_a_replaced_line_blends_lines_by_arc_length():
    """Issue 9: the keyframe laid a new line (no point id shared): the frames between get
    one line, the new one's ids, each point between the old line's point at the same arc
    fraction and the new one's — never the two point sets mixed and cut to ten."""
    fwd = PathLabel.from_xy([(400, 719), (420, 500), (440, 300), (450, 200)], range(4), "tracked")
    bwd = PathLabel.from_xy(
        [(500, 719), (505, 610), (510, 500), (515, 390), (520, 280)], range(100, 105), "tracked"
    )
    out, how = blend_path(fwd, bwd, 0.25, 0.75)
    assert how == BY_ARC and out.ids == tuple(range(100, 105)) and out.source == "blended"

    # Independent check: each backward point's fraction of its line's length, and the
    # forward line's point at that fraction, by np.interp over the cumulative lengths.
    def cum(xy):
        return np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])

    fr = cum(bwd.xy) / cum(bwd.xy)[-1]
    cf = cum(fwd.xy)
    expect_f = [
        np.array([np.interp(t * cf[-1], cf, fwd.xy[:, 0]), np.interp(t * cf[-1], cf, fwd.xy[:, 1])])
        for t in fr
    ]
    assert out.xy == pytest.approx(0.25 * np.array(expect_f) + 0.75 * bwd.xy, abs=1e-6)
    assert (np.diff(out.xy[:, 1]) < 0).all()  # still one line going up, in order


def test_a_line_on_the_bottom_row_lends_its_first_point_to_one_that_stops_short():
    """Blended as lines, the forward line starts on the bottom row (719) and the backward
    one 120 px above it (its anchor dropped, carried back too far): the blend starts on the
    bottom row at the forward line's first point, the rest as before, one line in order."""
    fwd = PathLabel.from_xy([(400, 719), (420, 500), (440, 300)], [0, 1, 2], "tracked")
    bwd = PathLabel.from_xy([(470, 599), (480, 450), (490, 300)], [101, 102, 103], "tracked")
    out, how = blend_path(fwd, bwd, 0.5, 0.5, bottom=719.0)
    assert how == BY_ARC_HELD and out.ids == (0, 101, 102, 103)
    assert out.xy[0] == pytest.approx([400, 719])
    # By hand: the backward line lent the point becomes (400,719) (470,599) (480,450)
    # (490,300), 138.9 + 149.3 + 150.3 = 438.6 px long; its second point sits at 0.3168 of
    # that, where the forward line (219.9 + 201.0 px) is 133.2 px along its first segment.
    lent = np.array([(400, 719), (470, 599), (480, 450), (490, 300)], float)
    cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(lent, axis=0), axis=1))])
    fcum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(fwd.xy, axis=0), axis=1))])
    at = cum / cum[-1] * fcum[-1]
    pf = np.column_stack([np.interp(at, fcum, fwd.xy[:, 0]), np.interp(at, fcum, fwd.xy[:, 1])])
    assert out.xy == pytest.approx(0.5 * pf + 0.5 * lent, abs=1e-6)
    assert (np.diff(out.xy[:, 1]) < 0).all()
    # Either way round; and not without the bottom row, nor when both reach it.
    out, _ = blend_path(bwd, fwd, 0.5, 0.5, bottom=719.0)
    assert out.xy[0] == pytest.approx([400, 719]) and len(out) == 3
    assert blend_path(fwd, bwd, 0.5, 0.5)[0].xy[0] == pytest.approx([435, 659])
    both = PathLabel.from_xy([(500, 719), (505, 400)], [7, 8], "tracked")
    assert blend_path(fwd, both, 0.5, 0.5, bottom=719.0)[0].ids == (7, 8)
    assert blend_path(fwd, both, 0.5, 0.5, bottom=719.0)[1] == BY_ARC


def _real_truth(name: str) -> tuple[Labels, dict[int, np.ndarray]]:
    """A real walk's committed truth (bench/truth/): its lines, and its dense centre lines
    (bottom first) by frame, read by the benchmark's own reader."""
    bench = Path(__file__).resolve().parents[1] / "bench"
    spec = importlib.util.spec_from_file_location("bench_effort_truth", bench / "effort.py")
    effort = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(effort)
    return effort.real_truth(name, bench / "truth")


def test_a_new_line_blended_on_a_real_walk_reaches_the_bottom_row():
    """Issue 9's case on path-walk-a: frame 100's ten points, frame 180 laid anew (new ids),
    the frames between blended. The backward pass drops its anchor past 0.3 of the height
    (frame 131); before, the blend then lifted the line's start off the bottom row in 31
    frames (up to 56 px; mean IoU with the truth 0.90, 0.70 on the worst 5 %)."""
    video = shared("walks", "path-walk-a.mp4")
    truth, dense = _real_truth("path-walk-a")
    labels = Labels()
    labels.set(100, FrameLabel.placed([PathLabel.from_xy(truth[100].paths[0].xy, range(10))]))
    new = PathLabel.from_xy(truth[180].paths[0].xy, range(100, 110))
    labels.set(180, FrameLabel.placed([new]))
    config = TrackConfig.robust()
    with open_frames(video) as src:
        res = backward_blend(src, labels, 180, config)
        size = src.info.size_wh
    assert sorted(res.edits) == list(range(101, 180))
    # The summary says how many lines were blended from the bottom row (frames 101..131,
    # where the backward track had dropped its anchor), and how many as plain lines.
    assert "48 line(s) by arc length, 31 line(s) by arc length from the bottom row" in res.how
    assert any(what == "anchor" for _, _, _, what in res.backward.dropped)
    starts = np.array([lab.paths[0].xy[0, 1] for lab in res.edits.values()])
    assert (starts >= size[1] - 1 - 2.0).all(), np.flatnonzero(starts < size[1] - 3) + 101
    frames = [f for f in res.edits if f in truth.frames]
    q = compare_with_truth(
        Labels({f: res.edits[f] for f in frames}),
        Labels({f: truth[f] for f in frames}),
        size,
        {f: dense.get(f) for f in frames},
    )
    assert q["mean_iou"] > 0.95 and q["p5_iou"] > 0.9, q


def test_blend_by_id_that_would_fold_the_line_blends_by_arc_length():
    # Point 9 deleted at the keyframe keeps its forward spot (y 450); the kept point 1 moved
    # up to 380 there, so half-way it is at 440: by id the line would go 700, 440, 450, 340
    # — back down, then up. It is blended as a line instead.
    fwd = PathLabel.from_xy([(400, 700), (400, 500), (400, 450), (400, 380)], [0, 1, 9, 2])
    bwd = PathLabel.from_xy([(400, 700), (400, 380), (400, 300)], [0, 1, 2])
    out, how = blend_path(fwd, bwd, 0.5, 0.5)
    assert how == BY_ARC and out.ids == (0, 1, 2)
    assert (np.diff(out.xy[:, 1]) < 0).all()
    # Shared ids in another order: also as lines.
    bwd2 = PathLabel.from_xy([(400, 700), (400, 300), (400, 500)], [0, 2, 1])
    fwd2 = PathLabel.from_xy([(400, 700), (400, 500), (400, 300)], [0, 1, 2])
    assert blend_path(fwd2, bwd2, 0.5, 0.5)[1] == BY_ARC
    # The same ids in the same order: point by point (eq. 2.7).
    assert blend_path(fwd2, fwd2, 0.5, 0.5)[1] == BY_ID


def test_blend_summary_says_how_and_what_was_shared(photo, walk):
    labels = Labels({0: _line(), 16: _line()})
    k_line = labels[16].paths[0]
    labels.set(
        16,
        FrameLabel(
            (PathLabel(k_line.points, tuple(100 + i for i in range(len(k_line))), "manual"),)
        ),
    )
    res = backward_blend(walk, labels, 16, TrackConfig())
    assert res.edits
    assert "by arc length" in res.how and f"shares 0 of {len(k_line)} point ids" in res.how
    assert all(v is None or v.paths[0].ids == labels[16].paths[0].ids for v in res.edits.values())


# --------------------------------------------------------------------------- local ground fit


def test_local_offsets_reproduce_a_shift_and_a_centred_affine_field():
    from tuilabel.core.ground import local_offsets

    rng = np.random.default_rng(3)
    src = rng.uniform(0, 800, (200, 2))
    pts = np.array([[400.0, 300.0], [120.0, 450.0]])
    shift = np.tile([1.5, -0.75], (len(src), 1))
    assert local_offsets(pts, src, shift) == pytest.approx(np.tile([1.5, -0.75], (2, 1)))
    # An affine field sampled symmetrically about the point: the intercept is the field at
    # the point, whatever the (ridge-shrunk) slopes.
    grid = np.array([(400 + dx, 300 + dy) for dx in (-40, -20, 20, 40) for dy in (-30, 30)], float)
    field = (grid - [400, 300]) @ np.array([[0.01, 0.002], [-0.003, 0.02]]) + [0.4, -0.2]
    assert local_offsets(pts[:1], grid, field)[0] == pytest.approx([0.4, -0.2], abs=1e-9)


def test_local_offsets_without_ridge_are_weighted_least_squares(monkeypatch):
    """Independent check: numpy's lstsq on the same k nearest, weighted, solves each point."""
    import tuilabel.core.ground as ground

    monkeypatch.setattr(ground, "RIDGE", 0.0)
    rng = np.random.default_rng(5)
    src = rng.uniform(0, 600, (80, 2))
    resid = rng.normal(0, 1, (80, 2))
    pts = rng.uniform(100, 500, (4, 2))
    got = ground.local_offsets(pts, src, resid)
    for p, g in zip(pts, got, strict=True):
        d = np.linalg.norm(src - p, axis=1)
        idx = np.argsort(d)[: ground.NEIGHBOURS]
        scale = np.median(d[idx]) + 1.0
        w = np.sqrt(1.0 / (1.0 + (d[idx] / scale) ** 2))
        a = np.c_[(src[idx] - p) / scale, np.ones(len(idx))]
        coef, *_ = np.linalg.lstsq(a * w[:, None], resid[idx] * w[:, None], rcond=None)
        assert g == pytest.approx(coef[2], abs=1e-9)


def _verges_and_paving(left_shift: int, edge_shift: int):
    """Two 320x240 frames: textured verges (x < 140, x >= 240) either side of smooth paving.
    In the second the left verge and the far part of the right one (x >= 280) have moved
    ``left_shift`` px right, the right verge's strip along the paving ``edge_shift`` px (the
    ground is not one plane there): the paving's edges are at 140 + left_shift and
    240 + edge_shift, its centre moved by their mean."""
    rng = np.random.default_rng(11)
    import cv2

    tex = cv2.GaussianBlur(rng.uniform(0, 255, (240, 340)).astype(np.float32), (0, 0), 1.2)
    tex = np.clip((tex - tex.mean()) * 4 + 128, 0, 255).astype(np.uint8)
    one, two = np.full((240, 320), 128, np.uint8), np.full((240, 320), 128, np.uint8)
    one[:, :140], one[:, 240:] = tex[:, 10:150], tex[:, 250:330]
    two[:, : 140 + left_shift] = tex[:, 10 - left_shift : 150]
    two[:, 240 + edge_shift : 280] = tex[:, 250 : 290 - edge_shift]
    two[:, 280:] = tex[:, 290 - left_shift : 330 - left_shift]
    return one, two


def test_row_probes_are_the_nearest_texture_on_either_side_along_the_row():
    from tuilabel.core.ground import row_probes

    one, _ = _verges_and_paving(0, 0)
    half = one[::2, ::2].copy()
    pts = np.array([[190.0, 200.0], [190.0, 120.0], [60.0, 120.0]])
    probes, owner = row_probes(half, pts, 21)
    # The third point stands on the left verge: texture on its right only past the paving,
    # on its left right beside it; it has probes too, the first two the paving's edges.
    k = len(owner)
    assert list(owner) == [0, 1, 2] and len(probes) == 2 * k
    for i in (0, 1):
        assert 130 <= probes[i, 0] <= 146 and 234 <= probes[k + i, 0] <= 250
        assert probes[i, 1] == probes[k + i, 1] == pytest.approx(pts[i, 1], abs=1.0)
    flat = np.full_like(half, 128)
    flat[:, :70] = half[:, :70]  # texture on the left only
    assert len(row_probes(flat, pts[:2], 21)[1]) == 0


def test_a_point_on_smooth_paving_moves_with_the_edges_of_its_row():
    """The verges move 1 px, but the right one's strip along the paving 3 px: RANSAC keeps
    the verges' motion, the strip's features are its outliers, and only the probes at the
    paving's edges can say where the centre went (2 px right, the mean of its edges')."""
    from tuilabel.core.ground import ground_step
    from tuilabel.core.lk import Pyramid

    one, two = _verges_and_paving(1, 3)
    pts = np.array([[190.0, 220.0], [190.0, 170.0], [190.0, 120.0]])
    cfg = TrackConfig.robust()
    step = ground_step(Pyramid(one, 3), Pyramid(two, 3), pts, None, None, cfg, 0.0)
    assert step.ok
    assert step.next_xy[:, 0] == pytest.approx(np.full(3, 192.0), abs=0.2)
    assert step.next_xy[:, 1] == pytest.approx(pts[:, 1], abs=0.35)


def test_a_coarser_pyramid_is_the_same_levels_halved():
    from tuilabel.core.lk import Pyramid, lk_track

    frames = noise_frames(2, size_wh=(320, 240), drift=(4.0, 2.0))
    a, b = (Pyramid(frames[i][..., 0].copy(), 3) for i in (0, 1))
    ha, hb = a.coarser(), b.coarser()
    assert ha.max_level == 2 and len(ha) == 3 and ha.size_wh == (160, 120)
    assert np.array_equal(ha[0], a[1]) and np.array_equal(ha[2], a[3])
    pts = np.array([[100.0, 60.0], [60.0, 80.0]])
    got, ok, _, _ = lk_track(ha, hb, pts, TrackConfig(max_level=2))
    assert ok.all() and got - pts == pytest.approx(np.tile([2.0, 1.0], (2, 1)), abs=0.15)
    # A frame too small for a pyramid still has a half-resolution level to offer.
    tiny = Pyramid(frames[0][:24, :40, 0].copy(), 3)
    assert tiny.max_level == 0 and tiny.coarser()[0].shape == (12, 20)


def _half_blanked(blank_from: int, side: str):
    """Drifting texture whose right (or left) part goes blank from frame ``blank_from``."""
    frames = noise_frames(20, size_wh=(320, 240), drift=(0.0, 1.0))
    for f in frames[blank_from:]:
        if side == "right":
            f[:, 190:] = 128
        else:
            f[:, :130] = 128
    return ArrayFrames(frames)


def _two_paths():
    left = PathLabel.from_xy([(80, 225), (85, 170), (90, 120)], [0, 1, 2])
    right = PathLabel.from_xy([(250, 225), (245, 170), (240, 120)], [0, 1, 2])
    return FrameLabel((left, right))


@pytest.mark.parametrize("lost", [1, 0])
def test_a_path_lost_ends_there_while_the_others_go_on(lost, tmp_path):
    """Path ``lost`` runs onto a blank patch at frame 6: it ends there, listed as a stop of
    its own; the other is tracked on in its place (path numbers are identities), and the
    file written reads back the same."""
    src = _half_blanked(6, "right" if lost == 1 else "left")
    geom = TrackGeometry.for_size((320, 240))
    run = propagate(src, 0, _two_paths(), 12, CFG, geom)
    assert run.stop is None and sorted(run.frames) == list(range(1, 13))
    assert [(s.frame, s.path) for s in run.path_stops] == [(6, lost)]
    assert run.path_stops[0].reason in (LOST, FB_ERROR)
    other = 1 - lost
    for f in range(1, 6):
        assert [len(p) for p in run.frames[f].paths] == [3, 3]
    for f in range(6, 13):
        paths = run.frames[f].paths
        assert len(paths[other]) == 3 and (lost == 1 and len(paths) == 1 or len(paths[0]) == 0)
    labels = Labels(dict(run.frames))
    write_labels(tmp_path / "l.csv", labels)
    back = read_labels(tmp_path / "l.csv")  # numbers written to 0.001 px
    assert sorted(back.frames) == sorted(labels.frames)
    for f, lab in labels.frames.items():
        assert [(p.ids, p.source) for p in back[f].paths] == [(p.ids, p.source) for p in lab.paths]
        for p, q in zip(back[f].paths, lab.paths, strict=True):
            assert np.allclose(p.xy.reshape(-1, 2), q.xy.reshape(-1, 2), atol=6e-4)
    assert back[10].paths[other].ids == (0, 1, 2)
    # The only path lost: the run stops there, as ever.
    alone = FrameLabel((_two_paths().paths[lost],))
    one = propagate(src, 0, alone, 12, CFG, geom)
    assert one.stop is not None and one.stop.frame == 6 and one.path_stops == []


def test_a_label_file_keeps_path_numbers_where_a_frame_lacks_path_0(tmp_path):
    text = "frame,path,point,x,y,source,pid\n3,1,0,100,230,manual,0\n3,1,1,110,150,manual,1\n"
    (tmp_path / "l.csv").write_text(text)
    lab = read_labels(tmp_path / "l.csv")
    assert len(lab[3].paths) == 2 and len(lab[3].paths[0]) == 0
    assert lab[3].paths[1].points == ((100.0, 230.0), (110.0, 150.0))
    write_labels(tmp_path / "again.csv", lab)
    assert (tmp_path / "again.csv").read_text() == text


# --------------------------------------------------------------------------- big frames


@pytest.mark.parametrize(
    "size_wh, level",
    [((848, 480), 0), ((1280, 720), 0), ((1920, 1080), 1), ((2560, 1440), 1),
     ((2704, 1520), 1), ((3840, 2160), 2), ((2160, 3840), 2), ((7680, 4320), 3)],
)  # fmt: skip
def test_a_big_frame_is_tracked_on_the_pyramid_level_nearest_the_work_size(size_wh, level):
    """The level whose longer side is nearest 1280 px in ratio (a phone's portrait 4K as
    its landscape); the rules' margins keep the window inside the frame on that level."""
    assert CFG.work_level(size_wh) == level
    assert TrackConfig(work_size=0).work_level(size_wh) == 0
    assert TrackConfig.thesis().work_level(size_wh) == 0  # the thesis tracked full frames
    g = TrackGeometry.for_size(size_wh)
    assert g.bottom_margin >= CFG.win_size / 2 * 2**level
    assert g.side_margin >= CFG.win_size / 2 * 2**level
    with pytest.raises(ValueError, match="work_size"):
        TrackConfig(work_size=10)


@pytest.fixture(scope="module")
def sample_grays():
    """The bundled clip's first 40 frames, gray (1280x720), and its truth."""
    root = Path(__file__).resolve().parents[1] / "sample_data"
    with open_frames(root / "trail.mp4") as src:
        grays = [src.gray(i).copy() for i in range(40)]
    return grays, read_labels(root / "trail.truth.csv")


@pytest.mark.parametrize("name", ["points", "robust"])
def test_a_frame_tracked_on_a_coarser_level_moves_as_the_reduced_video(sample_grays, name):
    """A 1280x720 clip tracked on its half-resolution level (work size 640) is the clip
    reduced by cv2.pyrDown tracked at full resolution, its points twice as far out: with
    the point tracker to the bit where both go on, with the robust one within a pixel of
    the reduced clip (its rules count a few pixels in source pixels: the bottom row, the
    anchor's tolerance). Both stay on the truth (labels in source pixels)."""
    grays, truth = sample_grays
    base = TrackConfig.named(name)
    cfg = replace(base, work_size=640)
    big = ArrayFrames(grays)
    small = ArrayFrames([cv2.pyrDown(g) for g in grays])
    line = truth[0].paths[0]
    half = FrameLabel((PathLabel(tuple(map(tuple, line.xy / 2)), line.ids, "manual"),))
    a = propagate(big, 0, truth[0], 39, cfg)
    b = propagate(small, 0, half, 39, cfg)
    same = [f for f in sorted(set(a.frames) & set(b.frames))
            if a.frames[f].paths[0].ids == b.frames[f].paths[0].ids]  # fmt: skip
    assert len(same) >= (5 if name == "points" else 35)
    diff = max(float(np.abs(a.frames[f].paths[0].xy / 2 - b.frames[f].paths[0].xy).max())
               for f in same)  # fmt: skip
    assert diff < (1e-4 if name == "points" else 1.0), diff
    full = propagate(big, 0, truth[0], 39, replace(base, work_size=0))
    for run in (a, full):
        off = [project_to_polyline(run.frames[f].paths[0].xy, truth[f].paths[0].xy).distance.mean()
               for f in run.frames]  # fmt: skip
        assert np.mean(off) < 6.0, np.mean(off)
