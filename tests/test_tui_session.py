"""The labeling session's logic, without a UI: edits, undo/redo, attention, time, files."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import noise_frames

from tuilabel.core.frames import ArrayFrames
from tuilabel.core.labels import FrameLabel, read_labels
from tuilabel.core.lk import TrackConfig
from tuilabel.core.schema import read_schema
from tuilabel.core.store import LabelStore
from tuilabel.core.track import backward_blend, propagate
from tuilabel.tui.session import (
    ActiveTimer,
    Session,
    Settings,
    check_annotator,
    default_label_path,
    files_by_annotator,
    resume_frame,
)


@pytest.fixture
def session(tmp_path):
    src = ArrayFrames(noise_frames(40, size_wh=(320, 240)))
    store = LabelStore(tmp_path / "v.a.labels.csv", (320, 240))
    store.lock()
    s = Session(src, store, "a", "v.mp4", tmp_path / "schema.csv", Settings())
    yield s
    store.close()


def _place(s, points):
    for x, y in points:
        s.cursor = np.array([x, y], float)
        assert s.add_point()


def test_points_are_appended_with_fresh_ids_and_make_a_keyframe(session):
    _place(session, [(160, 220), (165, 150), (170, 90)])
    path = session.current_path()
    assert path.points == ((160.0, 220.0), (165.0, 150.0), (170.0, 90.0))
    assert path.ids == (0, 1, 2) and session.current().is_keyframe
    req = session.track_request()
    session.apply_track(propagate(session.source, 0, req.label, 5, session.config, session.geom))
    session.delete_point()  # at frame 5; no point grabbed: the last one goes
    _place(session, [(175, 60)])
    # Id 2 lives on in frames 0..4: a new point must not take it, or blends would mix them.
    assert session.current_path().ids == (0, 1, 3)


def test_eleventh_point_is_refused(session):
    _place(session, [(160, 230 - 10 * i) for i in range(10)])
    session.cursor = np.array([10.0, 10.0])
    assert not session.add_point()
    assert "at most 10" in session.last_message and len(session.current_path()) == 10


def test_grab_move_release_and_drag_is_one_undo_step(session):
    _place(session, [(160, 220), (165, 150)])
    session.grab(1)  # tab: first point
    assert session.grabbed == 0 and tuple(session.cursor) == (160.0, 220.0)
    session.grab(1)
    assert session.grabbed == 1
    for _ in range(5):
        session.move(1, 0)
    assert session.current_path().points[1] == (170.0, 150.0)
    session.release()
    session.undo()
    assert session.current_path().points[1] == (165.0, 150.0)  # the whole drag, at once
    session.redo()
    assert session.current_path().points[1] == (170.0, 150.0)


def test_a_click_grabs_the_point_under_it_or_adds_one_and_a_drag_is_one_undo_step(session):
    """The mouse's session side: a click within reach of a point grabs it (the nearest; of
    another path, that path becomes the active one); elsewhere it adds a point there, at
    the far end, grabbed; a drag moves the grabbed point inside the frame, one undo step."""
    assert session.click((160, 220), reach=6) == "add"
    assert session.click((165, 150), reach=6) == "add"
    path = session.current_path()
    assert path.points == ((160.0, 220.0), (165.0, 150.0)) and session.grabbed == 1
    assert session.click((158, 224), reach=6) == "grab"  # 4.5 px from point 0
    assert session.grabbed == 0 and tuple(session.cursor) == (160.0, 220.0)
    assert len(session.current_path()) == 2
    for x in (170, 180, 400):  # past the right edge: held on the frame's last column
        assert session.drag((x, 225))
    assert session.current_path().points[0] == (319.0, 225.0)
    session.undo()
    assert session.current_path().points[0] == (160.0, 220.0)  # the whole drag, at once
    assert session.click((200, 100), reach=6) == "add"  # far from every point: added
    assert session.current_path().points[-1] == (200.0, 100.0) and session.grabbed == 2
    assert session.new_path()  # path 1, its first point at the cursor
    session.cursor = np.array([60.0, 200.0])
    assert session.add_point() and session.path_idx == 1
    assert session.click((161, 151), reach=6) == "grab"  # path 0's point 1
    assert (session.path_idx, session.grabbed) == (0, 1)
    session.release()
    assert not session.drag((10, 10))  # nothing grabbed: a drag does nothing


def _mend_by_mouse_and_blend(s, reach: float) -> list[float]:
    """A line laid by clicks from the frame's lowest cell, tracked 20 frames, its first point
    dragged across along that cell at frame 20, the blend run: each frame's first row."""
    for xy in ((160, 234), (165, 150), (170, 90)):  # 234: the middle of the lowest cell
        assert s.click(xy, reach) == "add"
    req = s.track_request()
    s.apply_track(propagate(s.source, req.start, req.label, 20, s.config, s.geom))
    assert s.click(s.current_path().points[0], reach) == "grab"
    assert s.drag((150, 234), reach)
    s.release()
    s.goto(0)
    s.apply_blend(backward_blend(s.source, s.labels, s.take_blend(), s.config, s.geom))
    return [s.labels[f].paths[0].points[0][1] for f in range(21)]


def test_a_click_or_drag_in_the_lowest_cell_puts_the_point_on_the_bottom_row(session):
    """The middle of the frame's lowest cell is not its bottom row (239 here): a path's
    first point left there would start above the bottom, a distant path, whose polygon
    leaves the bottom rows out and whose backward track lifts it off the bottom over the
    blended frames (seen on the real walks: 70 px up over 30 frames). Within a cell of the
    bottom row, a click, a drag and a path's first point go on it; higher up, they stay."""
    rows = _mend_by_mouse_and_blend(session, reach=10)
    assert rows == [239.0] * 21  # held on the bottom row at both keyframes and between
    assert session.click((100, 228), reach=10) == "add"  # 11 px up: not the lowest cell
    assert session.current_path().points[-1] == (100.0, 228.0)
    session.goto(30)
    session.cursor = np.array([100.0, 233.0])
    assert session.add_point(reach=10)  # a path's first point, by the keys
    assert session.current_path().points[0] == (100.0, 239.0)
    session.cursor = np.array([120.0, 233.0])
    assert session.add_point(reach=10)  # not its first: where the cursor is
    assert session.current_path().points[1] == (120.0, 233.0)


def test_without_the_snap_a_mend_above_the_bottom_row_lifts_the_blended_line(session):
    """What the snap prevents (pixel-exact pointing, reach 0): the first point at row 234
    at frame 20 is carried up, off the bottom row, over the frames blended before it."""
    rows = _mend_by_mouse_and_blend(session, reach=0)
    assert rows[0] == 234.0 and rows[20] == 234.0
    assert min(rows[5:20]) < 239.0 - 2.0


def test_undo_redo_of_tracking(session):
    _place(session, [(160, 220), (165, 150), (170, 90)])
    req = session.track_request()
    run = propagate(session.source, req.start, req.label, 10, session.config, session.geom)
    session.apply_track(run)
    assert session.frame == 10 and len(session.labels) == 11
    session.undo()
    assert len(session.labels) == 1
    session.redo()
    assert len(session.labels) == 11


def test_copy_previous(session):
    _place(session, [(160, 220), (165, 150)])
    session.goto(5)
    assert session.copy_previous()
    assert session.current().source == "copied"
    assert session.current_path().points == session.labels[0].paths[0].points


def test_attention_frames_are_stops_and_gaps(session):
    _place(session, [(160, 220), (165, 150)])
    session.goto(3)
    _place(session, [(160, 220), (165, 150)])
    assert session.attention_frames() == [1, 4]
    session.frame = 1
    assert session.next_attention(1) == 4 and session.next_attention(-1) is None


def test_blend_is_due_when_leaving_an_edited_keyframe(session):
    _place(session, [(160, 220), (165, 150)])
    assert session.take_blend() is None  # the first keyframe has nothing to blend to
    session.goto(8)
    _place(session, [(160, 220), (165, 150)])
    assert session.take_blend() == 8
    assert session.take_blend() is None  # taken once


def test_active_timer_pauses_when_idle():
    now = [0.0]
    t = ActiveTimer(idle=60, start=10.0, clock=lambda: now[0])
    for dt in (0, 5, 5, 100, 2):  # a 100 s pause does not count
        now[0] += dt
        t.tick()
    assert t.total == pytest.approx(10 + 5 + 5 + 2)


def test_save_writes_labels_and_schema_row(session, tmp_path):
    _place(session, [(160, 220), (165, 150)])
    session.toggle_issue("glare", True)
    session.set_notes("sun low\nover the ridge")
    session.timer.total = 42.0
    session.save()
    row = read_schema(tmp_path / "schema.csv")[0]
    assert (row.annotator, row.video, row.frames, row.labeled_frames, row.keyframes) == (
        "a",
        "v.mp4",
        40,
        1,
        1,
    )
    assert row.issues == ("glare",) and row.notes == "sun low over the ridge"
    assert row.active_seconds == 42.0
    assert read_labels(tmp_path / "v.a.labels.csv")[0] == session.labels[0]


def test_label_path_and_annotator_names(tmp_path):
    assert default_label_path(tmp_path / "walk.mp4", "ann") == tmp_path / "walk.ann.labels.csv"
    assert check_annotator("j.doe-2") == "j.doe-2"
    with pytest.raises(Exception, match="part of a file name"):
        check_annotator("a,b")


@pytest.mark.parametrize(
    ("names", "stem", "longer", "expected"),
    [
        # as the labeler names them; a dotted annotator name is whole
        (
            ["walk.bob.labels.csv", "walk.alice.labels.csv", "walk.j.doe.labels.csv"],
            "walk",
            [],
            {
                "alice": "walk.alice.labels.csv",
                "bob": "walk.bob.labels.csv",
                "j.doe": "walk.j.doe.labels.csv",
            },
        ),
        # another video's, a plain CSV, the truth, schema.csv, no annotator, a bad name
        (
            [
                "walker.bob.labels.csv",
                "walk.csv",
                "walk.truth.csv",
                "schema.csv",
                "walk.labels.csv",
                "walk..labels.csv",
                "walk.a,b.labels.csv",
            ],
            "walk",
            [],
            {},
        ),
        # walk.v2.mp4 beside walk.mp4: its files are its own, not walk's annotator "v2.bob"
        (
            ["walk.v2.bob.labels.csv", "walk.bob.labels.csv"],
            "walk",
            ["walk", "walk.v2"],
            {"bob": "walk.bob.labels.csv"},
        ),
        # ... and walk.v2's are found by its own stem
        (
            ["walk.v2.bob.labels.csv", "walk.bob.labels.csv"],
            "walk.v2",
            ["walk", "walk.v2"],
            {"bob": "walk.v2.bob.labels.csv"},
        ),
    ],
)
def test_the_label_files_of_a_video_by_annotator(names, stem, longer, expected):
    assert files_by_annotator(names, stem, longer) == expected


@pytest.mark.parametrize(
    ("labeled", "count", "expected"),
    [
        (range(100), 100, 0),  # done: from the start
        (range(40), 100, 39),  # labeled to 39 in a first sitting: on at 39
        ([*range(10), *range(50, 60)], 100, 9),  # two runs: the first one's end
        ([5], 100, 5),  # one keyframe
        (range(20, 100), 100, 20),  # labeled from 20 to the end: done, from its start
        ([0, 2], 3, 0),  # frame 1 unlabeled right after frame 0
    ],
)
def test_a_video_opens_again_where_its_labeling_stopped(labeled, count, expected):
    assert resume_frame(labeled, count) == expected


def test_frame_label_single_roundtrip_identity():
    lab = FrameLabel.single([(1, 2), (3, 4)], ids=[5, 9])
    assert lab.paths[0].ids == (5, 9)


def test_extend_starts_on_the_bottom_row_then_continues_the_line(session):
    session.cursor = np.array([150.0, 100.0])
    assert session.extend_point()  # empty frame: the bottom row below the cursor
    assert session.current_path().points == ((150.0, 239.0),)
    assert session.grabbed == 0
    session.move(10, 0)  # the arrows adjust the new point
    assert session.current_path().points == ((160.0, 239.0),)
    assert session.extend_point()  # one point: straight up (239 - 50) / 7 px (horizon 50)
    x, y = session.current_path().points[1]
    assert (x, y) == pytest.approx((160.0, 239.0 - 189.0 / 7))
    assert session.grabbed == 1 and tuple(session.cursor) == pytest.approx((x, y))
    assert session.extend_point()  # two points: the same step again
    assert session.current_path().points[2] == pytest.approx((160.0, 239.0 - 2 * 189.0 / 7))
    assert session.current_path().ids == (0, 1, 2) and session.current().is_keyframe


def test_extend_refuses_at_the_horizon_and_at_ten_points(session):
    _place(session, [(160, 200), (160, 50)])
    assert not session.extend_point() and "horizon" in session.last_message
    session.undo()
    session.undo()
    _place(session, [(160, 230 - 10 * i) for i in range(10)])
    assert not session.extend_point() and "at most 10" in session.last_message


def test_insert_splits_the_grabbed_segment_or_the_nearest(session):
    _place(session, [(160, 220), (170, 150), (180, 80)])
    session.grab(1)  # tab: the first point
    assert session.insert_point()
    path = session.current_path()
    assert path.points[1] == (165.0, 185.0) and path.ids == (0, 3, 1, 2)
    assert session.grabbed == 1
    session.move(-5, 0)
    assert session.current_path().points[1] == (160.0, 185.0)
    session.release()
    session.cursor = np.array([190.0, 110.0])  # nearest the segment (170,150)-(180,80)
    assert session.insert_point()
    assert session.current_path().points[3] == (175.0, 115.0)
    assert session.current_path().ids == (0, 3, 1, 4, 2)
    session.undo()
    assert session.current_path().ids == (0, 3, 1, 2)


def test_insert_needs_two_points(session):
    _place(session, [(160, 220)])
    assert not session.insert_point() and "two points" in session.last_message


def test_a_track_that_keeps_points_in_the_frame_says_so(session):
    """The robust tracker with the line leaving by the left: the status line says what went."""
    from tuilabel.core.frames import ArrayFrames
    from tuilabel.core.lk import TrackConfig

    session.source = ArrayFrames(noise_frames(40, size_wh=(320, 240), drift=(-6.0, 0.0)))
    _place(session, [(40, 239), (30, 200), (20, 150), (12, 100)])
    req = session.track_request()
    run = propagate(session.source, req.start, req.label, 30, TrackConfig.robust())
    session.apply_track(run)
    assert "left the frame by a side" in session.last_message


def test_two_paths_is_ticked_when_a_frame_first_holds_two_paths_and_may_be_unticked(
    session, tmp_path
):
    _place(session, [(100, 230), (110, 150)])
    assert "two_paths" not in session.schema_row.issues
    session.path_idx = 1  # a second path on the same frame
    _place(session, [(220, 230), (230, 150)])
    assert "two_paths" in session.schema_row.issues
    assert "frame 0 has two paths: issue two_paths ticked" in session.last_message
    session.toggle_issue("two_paths", False)  # the annotator disagrees: their call
    session.frame = 5
    session.path_idx = 0
    _place(session, [(100, 230), (110, 150)])
    session.path_idx = 1
    _place(session, [(220, 230), (230, 150)])
    assert "two_paths" not in session.schema_row.issues
    session.save()
    assert "two_paths" not in read_schema(tmp_path / "schema.csv")[0].issues


def test_a_video_first_opened_with_two_path_labels_gets_two_paths(tmp_path):
    from tuilabel.core.labels import Labels, PathLabel, write_labels

    lab = Labels()
    lab.set(
        3,
        FrameLabel(
            (
                PathLabel.from_xy([(100, 230), (110, 150)]),
                PathLabel.from_xy([(220, 230), (230, 150)], [5, 6]),
            )
        ),
    )
    write_labels(tmp_path / "v.a.labels.csv", lab)  # e.g. imported from CVAT
    src = ArrayFrames(noise_frames(10, size_wh=(320, 240)))
    store = LabelStore(tmp_path / "v.a.labels.csv", (320, 240))
    store.lock()
    try:
        s = Session(src, store, "a", "v.mp4", tmp_path / "schema.csv", Settings())
        assert "two_paths" in s.schema_row.issues
        s.save()
        assert "two_paths" in read_schema(tmp_path / "schema.csv")[0].issues
    finally:
        store.close()


def test_a_path_that_ends_while_the_other_goes_on_is_a_stop_for_n(tmp_path):
    frames = noise_frames(20, size_wh=(320, 240), drift=(0.0, 1.0))
    for f in frames[6:]:
        f[:, 190:] = 128  # the right path runs onto a blank patch at frame 6
    store = LabelStore(tmp_path / "v.a.labels.csv", (320, 240))
    store.lock()
    try:
        s = Session(
            ArrayFrames(frames),
            store,
            "a",
            "v.mp4",
            tmp_path / "schema.csv",
            Settings(),
            config=TrackConfig(),
        )
        _place(s, [(80, 225), (85, 170), (90, 120)])
        s.path_idx = 1
        _place(s, [(250, 225), (245, 170), (240, 120)])
        req = s.track_request()
        s.apply_track(propagate(s.source, 0, req.label, 12, s.config, s.geom))
        assert "path ended at frame 6 path 1" in s.last_message
        assert 6 in s.stops and s.stops[6].path == 1
        assert s.frame == 12 and len(s.labels[12].paths) == 1  # path 0 tracked on
        s.save()
        assert len(read_labels(tmp_path / "v.a.labels.csv")[3].paths) == 2
    finally:
        store.close()


def test_a_line_shift_after_the_grabbed_point_went_shifts_the_whole_line(tmp_path):
    """Point 1 grabbed, then 'c' copies a one-point line over it: the grab points past the
    line's end, and '}' shifts the whole line (found by the labeling property test)."""
    store = LabelStore(tmp_path / "v.a.labels.csv", (64, 48))
    store.lock()
    frames = ArrayFrames([np.zeros((48, 64, 3), np.uint8)] * 2)
    s = Session(frames, store, "a", "v.mp4", tmp_path / "schema.csv", Settings())
    store.commit({1: FrameLabel.single(np.array([[30.0, 47.0], [32.0, 30.0]]))})
    s.goto(1)
    s.grab(1)
    s.grab(1)  # point 1 grabbed
    store.commit({1: FrameLabel.single(np.array([[20.0, 47.0]]))})
    assert s.shift_line(5.0)
    assert s.current_path().xy.tolist() == [[25.0, 47.0]]
    store.close()


def test_tracking_goes_on_only_after_a_clean_run_from_its_end(session):
    """keep_tracking: after a run of all its N frames with nothing stopped, from the run's
    end, the next track follows its review; not after a run cut short by a keyframe ahead,
    not when the view has moved, not with the setting off. The simulated annotator counts
    its 't' presses by the same rule (``SimulatedAnnotator._goes_on``)."""
    from tuilabel.synth.annotator import Habits, SimulatedAnnotator

    ann = SimulatedAnnotator(Habits(track_frames=8))
    session.settings.track_frames = 8
    _place(session, [(160, 220), (165, 150), (170, 90)])
    req = session.track_request()
    run = propagate(session.source, req.start, req.label, 8, session.config, session.geom)
    session.apply_track(run)
    assert session.frame == 8 and session.tracking_goes_on() and ann._goes_on(run)
    session.goto(5)
    assert not session.tracking_goes_on()  # the view is not at the run's end
    session.goto(8)
    session.settings.keep_tracking = False
    assert not session.tracking_goes_on()
    assert not SimulatedAnnotator(Habits(track_frames=8, keep_tracking=False))._goes_on(run)
    session.settings.keep_tracking = True
    # A keyframe ahead at 12 cuts the next run short: no going on after it.
    session.goto(12)
    session.cursor = np.array([160.0, 220.0])
    assert session.add_point()
    session.goto(8)
    req = session.track_request()
    assert req.stop_at == [12]
    cut = propagate(
        session.source, 8, req.label, 8, session.config, session.geom, stop_at=req.stop_at
    )
    session.apply_track(cut)
    assert cut.stop is not None and session.frame == 11
    assert not session.tracking_goes_on() and not ann._goes_on(cut)


def test_leaving_a_video_closes_its_decoder_after_the_read_ahead_and_stops_it():
    """The labeler reads the next frames ahead in a worker thread. Leaving the video (q,
    ctrl+n, ctrl+l) closed the decoder at once, under a read in progress: PyAV's decode
    from a closed container killed the process (a segmentation fault, seen in a run of
    the suite). The close now waits for the read, and a read after it is refused in a
    line, which stops the worker."""
    import threading
    import time

    from tuilabel.core.errors import FrameSourceError
    from tuilabel.core.frames import ArrayFrames
    from tuilabel.tui.session import SharedFrames

    reading, done = threading.Event(), threading.Event()
    order = []

    class SlowDecoder(ArrayFrames):
        def _decode(self, idx):
            reading.set()
            done.wait(5)
            order.append("decoded")
            return super()._decode(idx)

        def close(self):
            order.append("closed")
            super().close()

    src = SharedFrames(SlowDecoder([np.zeros((8, 8, 3), np.uint8)] * 3))
    ahead = threading.Thread(target=src.read, args=(1,))
    ahead.start()
    assert reading.wait(5)
    leaving = threading.Thread(target=src.close)
    leaving.start()
    time.sleep(0.05)  # (the close, before: here already)
    done.set()
    ahead.join(5)
    leaving.join(5)
    assert order == ["decoded", "closed"]
    with pytest.raises(FrameSourceError, match="closed"):
        src.read(2)
