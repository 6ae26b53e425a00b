"""Whole labeling sessions driven through Textual's Pilot, checked on the files they leave."""

from __future__ import annotations

import re
import shutil
import time
from pathlib import Path

import pytest
from tui_helpers import listed, sample_copy, wait_hints, wait_idle

from tuilabel.core.errors import LabelFileError, LabelLockedError
from tuilabel.core.labels import read_labels
from tuilabel.core.schema import read_schema
from tuilabel.core.store import journal_path
from tuilabel.tui.app import make_app
from tuilabel.tui.keymap import Config
from tuilabel.tui.screens import LabelScreen

SIZE = (160, 50)
#: For the sessions that look at the view where a track ends: 't' does not play its frames
#: back by itself (review_after_track is on by default).
NO_REVIEW = Config({}, {"review_after_track": False})


@pytest.fixture
def video(tmp_path):
    return sample_copy(tmp_path)


async def _place_three(pilot):
    # Cursor starts at 80% height, centre; the coarse step is one view pixel (~10 px).
    await pilot.press(
        "space", "k", "k", "k", "k", "k", "space", "k", "k", "k", "k", "k", "k", "k", "space"
    )


async def test_full_session(video, tmp_path):
    app = make_app(video, "tester", config=NO_REVIEW)
    async with app.run_test(size=SIZE) as pilot:
        screen = app.screen
        assert isinstance(screen, LabelScreen)
        await _place_three(pilot)
        s = app.session
        first = s.labels[0].paths[0]
        assert len(first) == 3 and first.source == "manual"
        # Every committed edit is in the journal before the next key.
        assert journal_path(s.store.path).stat().st_size > 0
        await pilot.press("t")
        await wait_idle(pilot, screen)
        assert s.frame > 5 and all(s.labels[f].source == "tracked" for f in range(1, s.frame))
        tracked_to = s.frame
        # Correct a later frame: go to frame 12, grab the far point, move it right.
        await pilot.press("g", "1", "2", "enter")
        await pilot.pause()
        assert s.frame == 12
        before = s.labels[12].paths[0].points[2]
        tracked = {f: s.labels[f].paths[0].points[2][0] for f in (3, 9)}
        await pilot.press("tab", "tab", "tab", "l", "l", "enter")
        after = s.labels[12].paths[0].points[2]
        assert after[0] > before[0] + 5 and s.labels[12].is_keyframe
        # Leaving the corrected frame runs the backward blend in the background.
        await pilot.press("full_stop")
        await wait_idle(pilot, screen)
        assert s.labels[6].paths[0].source == "blended"
        # The correction reaches back by (f - j) / (k - j): a quarter at frame 3, three
        # quarters at frame 9 (swapped weights would give the reverse).
        delta = after[0] - before[0]
        for f, w in ((3, 0.25), (9, 0.75)):
            moved = s.labels[f].paths[0].points[2][0] - tracked[f]
            assert moved == pytest.approx(w * delta, abs=0.15 * delta), (f, moved, delta)
        # Undo the blend, then the drag.
        await pilot.press("u")
        assert s.labels[6].paths[0].source == "tracked"
        await pilot.press("u")
        assert s.labels[12].paths[0].points[2] == pytest.approx(before)
        # Tag issues: curves (first) and motion blur (third), and a note; the frames'
        # suggestions (glare, bright spots: the sample's sun) come pre-ticked and are kept.
        await wait_hints(pilot)
        assert app.session.suggested == ("glare", "bright_spots")
        await pilot.press("i")
        await pilot.pause()
        await pilot.press("space", "down", "down", "space", "tab")
        await pilot.press(*"muddy")
        await pilot.press("enter")
        await pilot.pause()
        await pilot.press("q")
        await pilot.pause()
    labels = read_labels(tmp_path / "trail.tester.labels.csv")
    assert labels[0].is_keyframe and len(labels[0].paths[0]) == 3
    assert max(labels.frames) >= tracked_to
    assert not journal_path(tmp_path / "trail.tester.labels.csv").exists()
    row = read_schema(tmp_path / "schema.csv")[0]
    assert (row.annotator, row.video, row.frames) == ("tester", "trail.mp4", 120)
    assert row.issues == ("curves", "glare", "motion_blur", "bright_spots")
    assert row.notes == "muddy"
    assert row.labeled_frames == len(labels) and row.active_seconds >= 0


async def test_a_crash_loses_no_committed_edit(video, tmp_path):
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await _place_three(pilot)
        # The app goes away without saving (as on a crash: no quit, no save).
        app.session.store.close_journal()
        app.session = None
    label_file = tmp_path / "trail.tester.labels.csv"
    assert not label_file.exists()
    app2 = make_app(video, "tester")
    assert app2.session.store.recovered == 3
    assert len(app2.session.labels[0].paths[0]) == 3
    app2.session.store.close()


async def test_second_session_on_the_same_file_is_refused(video):
    app = make_app(video, "tester")
    try:
        with pytest.raises(LabelLockedError, match=r"is open in this process, pid \d+; close it"):
            make_app(video, "tester")
        other = make_app(video, "someone_else")  # another annotator's file: fine
        other.session.store.close()
    finally:
        app.session.store.close()


async def test_bad_label_file_is_reported_and_left_alone(video, tmp_path):
    bad = tmp_path / "trail.tester.labels.csv"
    bad.write_text("frame,path,point,x,y\n0,0,0,1,oops\n")
    with pytest.raises(LabelFileError, match="line 2: y 'oops' is not a number"):
        make_app(video, "tester")
    assert bad.read_text() == "frame,path,point,x,y\n0,0,0,1,oops\n"


async def test_too_small_a_terminal_shows_a_message(video):
    """The message says, whole (wrapped in the frame view's 26 columns), how big the
    terminal must be; the loupe shrinks into the side panel rather than drawing over the
    status bar and the footer (at 16 rows it did, below 19 rows)."""
    app = make_app(video, "tester")
    async with app.run_test(size=(60, 14)) as pilot:
        await pilot.pause()
        text = " ".join(
            "".join(seg.text for seg in app.screen.view.render_line(y)._segments).strip()
            for y in range(app.screen.view.size.height)
        )
        assert "terminal too small (60x14): the labeler needs at least 74x15" in " ".join(
            text.split()
        )
        side, loupe = app.screen.query_one("#side").region, app.screen.query_one("#loupe")
        assert side.contains_region(loupe.region) and loupe.size.height >= 4
        await pilot.press("space", "q")  # still usable
    assert app.return_code in (0, None)


async def test_cursor_move_refreshes_only_the_rows_it_touched(video):
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        view = app.screen.view
        view.render_line(0)  # render once
        calls = []
        real = view.refresh

        def spy(*regions, **kw):
            calls.append(regions)
            return real(*regions, **kw)

        view.refresh = spy
        await pilot.press("l")
        assert calls and all(regions for regions in calls)
        rows = sum(r.height for regions in calls for r in regions)
        assert rows <= 10  # a few rows, not the whole frame
        await pilot.press("q")


async def test_project_mode_lists_videos_and_survives_a_broken_one(tmp_path):
    sample_copy(tmp_path)
    (tmp_path / "broken.mp4").write_text("not a video")
    app = make_app(tmp_path, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert table.row_count == 2
        await wait_hints(pilot)  # the video list's suggestions, found in the background
        suggested = [table.get_row_at(i)[-1] for i in range(2)]
        assert suggested == ["?", "glare, bright_spots"]  # broken.mp4, trail.mp4
        await pilot.press("enter")  # broken.mp4 sorts first: an error, not a crash
        await pilot.pause()
        assert app.session is None
        await pilot.press("down", "enter")
        await pilot.pause()
        assert isinstance(app.screen, LabelScreen) and app.session.video_name == "trail.mp4"
        await pilot.press("space", "ctrl+l")
        await pilot.pause()
        assert app.session is None
        await pilot.press("q")
    assert read_labels(tmp_path / "trail.tester.labels.csv")[0].is_keyframe


def _shown(widget) -> str:
    """What of a widget's text is on screen: its rows, each cut where its region is clipped
    (by the screen's edge or its container's)."""
    geometry = widget.screen.find_widget(widget)
    seen = geometry.region.intersection(geometry.clip)
    x0 = seen.x - geometry.region.x
    rows = [widget.render_line(y).text[x0 : x0 + seen.width] for y in range(seen.height)]
    return " ".join(r.strip() for r in rows)


async def test_titles_of_the_video_list_and_the_issues_dialog_wrap_whole(tmp_path):
    """Their one-line titles were cut off at the edge: the video list's at 80 columns
    ("... ctrl+l bac"), the issues dialog's at any width, its box being 60 wide ("...,
    tab to notes, e": how to save was never seen); in a short terminal the dialog ran past
    the screen."""
    from textual.widgets import Label

    from tuilabel.tui.screens import IssuesScreen

    sample_copy(tmp_path)
    app = make_app(tmp_path, "tester")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert _shown(app.screen.query_one(Label)).endswith("ctrl+l back here)")
        await pilot.press("enter")
        await pilot.pause()
        await pilot.press("i")
        await pilot.pause()
        assert isinstance(app.screen, IssuesScreen)
        title = _shown(app.screen.query_one(Label))
        assert title.startswith("Issues met") and title.endswith("esc saves)")
        # The smallest terminal the labeler takes: the list gives up rows, the title and
        # the notes stay on screen (they ran off it, the dialog being 22 rows).
        await pilot.resize_terminal(74, 15)
        await pilot.pause()
        title = _shown(app.screen.query_one(Label))
        assert title.startswith("Issues met") and title.endswith("esc saves)")
        notes = app.screen.query_one("Input")
        assert notes.region.y >= 0 and notes.region.bottom <= 15 - 1
        await pilot.press("escape", "q")


async def test_the_help_box_fits_a_terminal_narrower_than_it(video):
    """The help box was 80 columns wide at any width: at 74 its right edge and the ends of
    the descriptions were off the screen. Now it narrows, and its descriptions wrap inside."""
    from textual.containers import Vertical
    from textual.widgets import DataTable

    from tuilabel.tui.screens import HelpScreen

    app = make_app(video, "tester")
    async with app.run_test(size=(74, 15)) as pilot:
        await pilot.press("question_mark")
        await pilot.pause()
        assert isinstance(app.screen, HelpScreen)
        box = app.screen.query_one(Vertical)
        assert box.region.x >= 0 and box.region.right <= 74
        table = app.screen.query_one(DataTable)
        assert sum(c.get_render_width(table) for c in table.columns.values()) <= box.size.width
        await pilot.press("escape", "q")


async def test_keys_are_remappable(video, tmp_path):
    from tuilabel.tui.keymap import load_config

    cfg = tmp_path / "config.toml"
    cfg.write_text(
        '[keys]\nadd_point = "a"\n\n[settings]\ntrack_frames = 5\nreview_after_track = false\n'
    )
    app = make_app(video, "tester", config=load_config(cfg))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("a", "k", "k", "k", "a", "t")
        await wait_idle(pilot, app.screen)
        assert app.session.frame == 5 and len(app.session.labels[0].paths[0]) == 2
        await pilot.press("q")


async def test_ctrl_arrows_jump_five_cells(video):
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        x0 = app.session.cursor[0]
        await pilot.press("l")
        step = app.session.cursor[0] - x0
        await pilot.press("ctrl+right")
        assert app.session.cursor[0] - x0 == pytest.approx(6 * step)
        await pilot.press("q")


async def test_extend_and_insert_keys_build_a_line(video):
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        s = app.session
        x0 = s.cursor[0]
        # e: first point on the bottom row below the cursor; e e: on up the line; l nudges
        # the grabbed (last) point one cell right.
        await pilot.press("e", "e", "e", "l")
        path = s.labels[0].paths[0]
        h = s.info.size_wh[1]
        assert len(path) == 3 and path.points[0] == (x0, h - 1.0)
        assert path.points[1][0] == pytest.approx(x0) and path.points[2][0] > x0
        assert path.points[2][1] < path.points[1][1] < path.points[0][1]
        # shift+tab grabs the last point, shift+tab again the second; m splits the segment
        # after it, and the new point is grabbed.
        await pilot.press("enter", "shift+tab", "shift+tab", "m")
        path = s.labels[0].paths[0]
        assert len(path) == 4 and s.grabbed == 2
        mid = [(a + b) / 2 for a, b in zip(path.points[1], path.points[3], strict=True)]
        assert path.points[2] == pytest.approx(tuple(mid))
        await pilot.press("q")


async def test_the_simulated_annotator_counts_the_labelers_cursor_step(video):
    """bench/effort.py counts cursor keys with cell_px(): the step of a 160x45 terminal."""
    from tuilabel.synth.annotator import cell_px

    app = make_app(video, "tester")
    async with app.run_test(size=(160, 45)) as pilot:
        await pilot.pause()
        assert app.screen._coarse() == cell_px(app.session.info.size_wh)
        await pilot.press("q")


async def test_status_bar_shows_the_frames_source_and_names_as_written(tmp_path):
    # A bracketed file name and the [source] tag are plain text, not markup to be eaten.
    import shutil

    from tui_helpers import SAMPLE

    from tuilabel.tui.widgets import StatusBar

    video = tmp_path / "walk [draft].mp4"
    shutil.copy(SAMPLE / "trail.mp4", video)
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        status = app.screen.query_one(StatusBar)
        assert "[unlabeled]" in str(status.visual)
        await pilot.press("e")
        assert "[manual]" in str(status.visual)
        info = str(app.screen.query_one("#info").visual)
        assert "walk [draft].mp4" in info
        await pilot.press("q")


async def test_the_last_message_has_a_row_of_its_own_on_the_status_bar(video):
    """Why tracking stopped or what a key did is on the status bar's second row, whole,
    where the first row is full: appended to the first row at 160 columns, "no other path
    on this frame (+ starts one)" was cut off after "no other path"."""
    from tuilabel.tui.widgets import StatusBar

    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await pilot.press("s")
        await pilot.pause()
        status = app.screen.query_one(StatusBar)
        first, second = (status.render_line(y).text.strip() for y in (0, 1))
        assert first.startswith("frame 0/119") and "keyframes 0" in first
        assert second == "no other path on this frame (+ starts one)"
        await pilot.press("q")


async def test_how_frames_are_drawn_is_said_on_the_second_row_until_the_first_key(video):
    """The renderer is the first row's least needed field, gone in a narrow terminal: at
    start the second row says it, whole, with its reason."""
    from tuilabel.tui.probe import Choice
    from tuilabel.tui.widgets import StatusBar

    app = make_app(video, "tester", render=Choice("halfblock", "the terminal did not answer"))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        status = app.screen.query_one(StatusBar)
        assert "half blocks" not in status.render_line(0).text
        second = status.render_line(1).text.strip()
        assert second == "pictures: half blocks (the terminal did not answer)"
        await pilot.press("l")
        assert status.render_line(1).text.strip() == ""
        await pilot.press("q")


def test_status_fields_drop_the_least_needed_first_and_keep_their_order():
    """A hand-worked fit: the highest rank goes first, of equal ranks the rightmost; rank 0
    stays even where it alone is too wide; empty fields take no separator."""
    from tuilabel.tui.widgets import fit_fields

    fields = [(0, "frame 1"), (2, "aa"), (1, ""), (0, "ready"), (2, "bb"), (3, "cccc")]
    whole = "frame 1 | aa | ready | bb | cccc"
    assert fit_fields(fields, len(whole)) == whole
    assert fit_fields(fields, len(whole) - 1) == "frame 1 | aa | ready | bb"  # rank 3 first
    assert fit_fields(fields, 25) == "frame 1 | aa | ready | bb"
    assert fit_fields(fields, 24) == "frame 1 | aa | ready"  # then the rightmost rank 2
    assert fit_fields(fields, 17) == "frame 1 | ready"
    assert fit_fields(fields, 3) == "frame 1 | ready"  # rank 0 stays; the bar cuts it


async def test_at_80_columns_the_status_row_keeps_the_active_path_and_the_state(video):
    """At 80 columns the first row's fields were cut off in their order after "play 1x":
    with two paths on the frame the active path's number was lost. Now the least needed
    fields go first (renderer, blend, width, ...), the frame, the state, the keyframes and
    the active path stay, and a wider terminal gets the others back."""
    from tuilabel.tui.widgets import StatusBar

    app = make_app(video, "tester", config=NO_REVIEW)
    async with app.run_test(size=(80, 24)) as pilot:
        s = app.session
        await _place_three(pilot)
        await pilot.press(*"llllllll", "plus", *"kkkkk", "space")
        assert s.path_idx == 1
        status = app.screen.query_one(StatusBar)
        first = status.render_line(0).text.rstrip()
        assert len(first) <= 80 and "…" not in first
        for words in ("frame 0/119", "keyframes 1", "| ready", "path 1 (2 on frame)"):
            assert words in first, (words, first)
        assert "blend" not in first
        await pilot.resize_terminal(200, 40)
        await pilot.pause()
        first = status.render_line(0).text
        for words in ("path 1 (2 on frame)", "blend on", "tester 0:", "width"):
            assert words in first, (words, first)
        await pilot.press("q")


async def test_review_plays_the_last_track_and_stops_at_its_end(video):
    app = make_app(video, "tester", config=NO_REVIEW)
    async with app.run_test(size=SIZE) as pilot:
        screen = app.screen
        s = app.session
        await pilot.press("r")
        assert "nothing tracked" in s.last_message
        await pilot.press("e", "e", "e", "enter", "t")
        await wait_idle(pilot, screen)
        end = s.frame
        assert s.last_run == (0, end) and end > 10
        seen = []
        goto = s.goto
        s.goto = lambda f: (seen.append(f), goto(f))
        await pilot.press("r")  # the pilot may return only when the playback is over
        # From the run's start, forwards only (a loaded machine drops frames: the count of
        # frames shown depends on the clock, their order does not).
        assert seen[0] == 0 and seen == sorted(seen) and set(seen) <= set(range(end + 1))
        waited = 0.0
        while screen._play_timer is not None and waited < 10:
            await pilot.pause(0.1)
            waited += 0.1
        assert screen._play_timer is None and s.frame == end  # stopped at the run's end
        await pilot.press("q")


async def test_two_paths_made_switched_tracked_deleted_and_saved(video, tmp_path):
    """'+' starts a second path at the cursor, 's' switches, '[' ']' set the active path's
    width, 't' tracks both, 'D' deletes the active one on a frame, 'u' brings it back; the
    file saved holds both paths in their places, and the schema ticks two_paths."""
    app = make_app(video, "tester", config=NO_REVIEW)
    async with app.run_test(size=SIZE) as pilot:
        screen = app.screen
        s = app.session
        await _place_three(pilot)  # path 0, up the middle
        await pilot.press(*"llllllll", "plus")  # path 1 starts right of it
        assert s.path_idx == 1 and len(s.labels[0].paths) == 2
        await pilot.press(*"kkkkk", "space", *"kkkkkk", "space")
        assert [len(p) for p in s.labels[0].paths] == [3, 3]
        assert "path 1 (2 on frame)" in str(screen.query_one("StatusBar").render())
        await pilot.press("right_square_bracket")  # the active path, path 1, wider
        assert s.labels[0].paths[1].width is not None and s.labels[0].paths[0].width is None
        await pilot.press("s")
        assert s.path_idx == 0
        await pilot.press("s")
        assert s.path_idx == 1
        await pilot.press("t")
        await wait_idle(pilot, screen)
        end = s.frame
        assert end > 5
        assert all(len([p for p in s.labels[f].paths if len(p)]) == 2 for f in range(1, end))
        assert s.labels[end].paths[1].width == s.labels[0].paths[1].width  # goes on with it
        await pilot.press("D")  # path 1 deleted on this frame
        assert [len(p) for p in s.labels[end].paths] == [3]
        await pilot.press("u")
        assert [len(p) for p in s.labels[end].paths] == [3, 3]
        assert s.path_idx == 0  # the deletion left path 0 active
        await pilot.press("D")  # path 0 goes: path 1 keeps its place
        assert len(s.labels[end].paths[0]) == 0 and len(s.labels[end].paths[1]) == 3
        assert "two_paths" in s.schema_row.issues
        await pilot.press("q")
        await pilot.pause()
    saved = read_labels(tmp_path / "trail.tester.labels.csv")
    assert [len(p) for p in saved[0].paths] == [3, 3]
    assert len(saved[end].paths[0]) == 0 and saved[end].paths[1].ids == saved[0].paths[1].ids
    row = read_schema(tmp_path / "schema.csv")[0]
    assert "two_paths" in row.issues


async def test_line_shift_keys_move_the_line_or_its_far_part(video):
    """'}' '}' shift the whole line right by two cells (nothing grabbed); with point 1
    grabbed, '{' shifts points 1 and 2 left by a cell and the cursor stays on point 1; 'u'
    undoes each run of presses as one step."""
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        s = app.session
        screen = app.screen
        await _place_three(pilot)
        cell = screen._coarse()
        placed = s.current_path().xy.copy()
        await pilot.press("right_curly_bracket", "right_curly_bracket")
        got = s.current_path().xy
        assert got[:, 0] == pytest.approx(placed[:, 0] + 2 * cell)
        assert got[:, 1] == pytest.approx(placed[:, 1])  # across only
        assert s.current().is_keyframe
        await pilot.press("tab", "tab", "left_curly_bracket")
        got = s.current_path().xy
        assert got[0, 0] == pytest.approx(placed[0, 0] + 2 * cell)
        assert got[1:, 0] == pytest.approx(placed[1:, 0] + cell)
        assert s.cursor == pytest.approx(got[1])
        assert "point 1 grabbed" in str(screen.query_one("#status").render())
        await pilot.press("u")
        assert s.current_path().xy[:, 0] == pytest.approx(placed[:, 0] + 2 * cell)
        await pilot.press("u")
        assert s.current_path().xy == pytest.approx(placed)
        await pilot.press("q")


async def test_playback_speed_keys_and_the_review_after_track(video):
    """'=' and '-' step the playback speed, shown in the status bar; by default
    (review_after_track) 't' plays back what it tracked from the run's start by itself, at
    that speed; any key but p and the speed keys stops a playback at once ('.' steps on
    from where it stopped)."""
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        s = app.session
        screen = app.screen
        status = screen.query_one("#status")
        assert "play 1x" in str(status.render())
        await pilot.press("equals_sign", "equals_sign")
        assert s.settings.playback_speed == 2.0 and "play 2x" in str(status.render())
        await pilot.press("minus", "minus", "minus")
        assert s.settings.playback_speed == 0.5 and "play 0.5x" in str(status.render())
        await pilot.press("e", "e", "e", "t")
        await wait_idle(pilot, screen)
        end = s.last_run[1]
        assert end > 10
        # The review is on: from frame 0 (at half speed it is far from done).
        assert screen._play_timer is not None and s.frame < end
        await pilot.pause(0.3)
        at = s.frame
        await pilot.press("full_stop")
        # (a frame may have played between reading it and the key: at 0.5x, one in 67 ms)
        assert screen._play_timer is None and s.frame in (at + 1, at + 2)
        await pilot.press("q")


async def test_p_stopping_a_review_goes_back_by_the_stop_rewind(video):
    """With stop_rewind, 'p' stopping a review goes back that much playback (seconds times
    the frame rate times the speed), no further than where the review began; other keys
    stop where they are; without it, 'p' stops where it is."""
    settings = {"review_after_track": True, "stop_rewind": 1.0, "playback_speed": 0.25}
    app = make_app(video, "tester", config=Config({}, settings))
    async with app.run_test(size=SIZE) as pilot:
        s, screen = app.session, app.screen
        back = round(1.0 * s.info.fps * 0.25)
        assert back >= 5
        await pilot.press("e", "e", "e", "t")
        await wait_idle(pilot, screen)
        start, end = s.last_run
        assert screen._play_timer is not None and end - start > back + 2
        while s.frame < start + back + 2:  # a frame every 0.13 s at 0.25x
            await pilot.pause(0.05)
        at = s.frame
        await pilot.press("p")
        assert screen._play_timer is None
        assert at - back <= s.frame <= at - back + 1  # (a frame may have played meanwhile)
        assert "back (stop_rewind)" in s.last_message
        # Right after the review began: back to its first frame, not before it.
        await pilot.press("r")
        await pilot.pause(0.15)
        await pilot.press("p")
        assert s.frame == start
        # Any other key stops where it is ('.' one on from there).
        await pilot.press("r")
        while s.frame < start + back + 2:
            await pilot.pause(0.05)
        at = s.frame
        await pilot.press("full_stop")
        assert screen._play_timer is None and at + 1 <= s.frame <= at + 2
        await pilot.press("q")


async def test_keys_pressed_are_saved_in_the_schema(video):
    """Every key of the labeler counts, the go-to prompt's digits too; the count goes on
    from the schema's row when the video is opened again."""
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("space", "k", "space", "g", "3", "enter", "q")
        await pilot.pause()
    (row,) = read_schema(video.parent / "schema.csv")
    assert row.keys == 7
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("full_stop", "q")
        await pilot.pause()
    (row,) = read_schema(video.parent / "schema.csv")
    assert row.keys == 9


async def test_go_to_counts_one_key_and_takes_the_digits_typed_right_after(video):
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        s = app.session
        before = s.keys_pressed
        await pilot.press("g", "5", "0", "enter")
        await pilot.pause()
        assert s.frame == 50 and s.keys_pressed == before + 4
        await pilot.press("g", "escape", "full_stop")
        await pilot.pause()
        assert s.frame == 51
        await pilot.press("q")
        await pilot.pause()


async def test_stepping_back_draws_from_the_views_own_cache_and_the_loupe_stays_exact(video):
    """A frame seen at this size is drawn again without the decoder (at 4K the frame cache
    holds ~20 frames; this one holds hundreds); the loupe still shows the source pixels, from
    those kept around the cursor, the same as from the decoded frame."""
    import numpy as np

    from tuilabel.tui.overlay import loupe_image
    from tuilabel.tui.widgets import Loupe

    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        screen = app.screen
        await pilot.press(*["full_stop"] * 4)
        await pilot.pause()
        assert screen.view.frame_bgr is not None  # decoded: a frame not seen before
        seen = len(screen.view.views)
        await pilot.press("comma", "comma")
        await pilot.pause()
        s = app.session
        assert s.frame == 2 and screen.view.frame_bgr is None  # drawn from the view cache
        assert len(screen.view.views) == seen
        loupe = screen.query_one(Loupe)
        got = loupe._loupe_image()
        decoded = s.source.read(2)
        want = loupe_image(decoded, s.cursor, (loupe.size.width, loupe.size.height * 2),
                           Loupe.ZOOM, [], None)  # fmt: skip
        np.testing.assert_array_equal(got, want)
        # The cursor far from where the frame was seen: the loupe decodes it, still exact.
        await pilot.press(*["l"] * 40)
        await pilot.pause()
        got = loupe._loupe_image()
        want = loupe_image(decoded, s.cursor, (loupe.size.width, loupe.size.height * 2),
                           Loupe.ZOOM, [], None)  # fmt: skip
        np.testing.assert_array_equal(got, want)
        await pilot.press("q")
        await pilot.pause()


async def test_tracking_goes_on_after_a_review_that_plays_to_its_end(video, tmp_path):
    """By default (keep_tracking), a review after 't' that plays to the run's end with no
    key pressed is followed by the next N frames, tracked and reviewed in turn, with no key
    counted; 'p' stops it (a review stopped by a key does not go on). With keep_tracking
    off, one 't' tracks N frames and its review rests on their end."""
    settings = {"track_frames": 5, "playback_speed": 4.0, "stop_rewind": 0.0}
    app = make_app(video, "tester", config=Config({}, settings))
    async with app.run_test(size=SIZE) as pilot:
        s, screen = app.session, app.screen
        await pilot.press("e", "e", "e", "t")
        pressed = s.keys_pressed
        waited = 0.0
        while (s.last_run is None or s.last_run[0] < 10) and waited < 20:
            await pilot.pause(0.05)
            waited += 0.05
        assert s.last_run[0] >= 10 and s.keys_pressed == pressed  # two runs on, no key
        await pilot.press("p")
        await wait_idle(pilot, screen)
        while screen._play_timer is not None:
            await pilot.pause(0.05)
        stopped = s.last_run
        await pilot.pause(0.5)
        assert s.last_run == stopped  # stopped by a key: it does not go on
        await pilot.press("q")
    (tmp_path / "fresh").mkdir()  # (the video above opens again where its labeling stopped)
    fresh = sample_copy(tmp_path / "fresh")
    app = make_app(fresh, "tester", config=Config({}, {**settings, "keep_tracking": False}))
    async with app.run_test(size=SIZE) as pilot:
        s, screen = app.session, app.screen
        await pilot.press("e", "e", "e", "t")
        await wait_idle(pilot, screen)
        while screen._play_timer is not None:
            await pilot.pause(0.05)
        await pilot.pause(0.3)
        assert s.last_run == (0, 5) and s.frame == 5 and not screen.busy
        await pilot.press("q")


async def test_a_video_labeled_in_part_opens_again_where_its_labeling_stopped(video, tmp_path):
    """A long walk is labeled in sittings: it opened again on its first frame, the person
    to find by hand where they were (a 20-minute walk half done: frame 18000). It opens on
    the last labeled frame before the first unlabeled one, and says so; a video labeled to
    the end opens on its start."""
    settings = {"track_frames": 9, "keep_tracking": False, "review_after_track": False}
    app = make_app(video, "tester", config=Config({}, settings))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("e", "e", "e", "t")
        await wait_idle(pilot, app.screen)
        last = max(app.session.labels.frames)
        await pilot.press("q")
    assert last == 9
    app = make_app(video, "tester", config=Config({}, settings))
    async with app.run_test(size=SIZE) as pilot:
        assert app.session.frame == 9
        status = str(app.screen.query_one("#status").render())
        assert "on frame 9, the last labeled before the first unlabeled" in status
        await pilot.press("q")
    done = tmp_path / "done"
    done.mkdir()
    from tui_helpers import SAMPLE

    for name in ("trail.mp4", "trail.alice.labels.csv"):
        shutil.copy(SAMPLE / name, done / name)
    app = make_app(done / "trail.mp4", "alice")
    async with app.run_test(size=SIZE) as pilot:
        assert app.session.frame == 0
        await pilot.press("q")


async def test_a_review_watched_with_no_key_counts_as_active_time(video):
    """The active time pauses after idle_seconds without a key, but a person watching the
    review after 't' (or a tracking that goes on by itself) is at work: the frames played
    back keep the clock going. Here the clock runs ten times fast, so the review's 30
    frames (23 tracked, at half speed: 1.5 s) are 15 s on it, three times its idle_seconds:
    with no key pressed, they count."""
    settings = {"track_frames": 30, "playback_speed": 0.5, "keep_tracking": False}
    app = make_app(video, "tester", config=Config({}, settings))
    async with app.run_test(size=SIZE) as pilot:
        s, screen = app.session, app.screen
        t0 = time.monotonic()

        def fast() -> float:
            return (time.monotonic() - t0) * 10

        s.timer.clock, s.timer.idle = fast, 5.0
        await pilot.press("e", "e", "e", "t")
        pressed, start, before = s.keys_pressed, fast(), s.timer.total
        await wait_idle(pilot, screen)
        while screen._play_timer is not None:
            await pilot.pause(0.05)
        watched = fast() - start
        assert s.last_run == (0, 23) and s.keys_pressed == pressed and watched > 2 * 5.0
        assert s.timer.total - before > 0.5 * watched
        await pilot.press("q")


async def test_the_active_time_counts_the_look_before_the_first_key_and_after_the_last(
    video, tmp_path
):
    """A person who opens a video looks at its frame before the first key (where does the
    path go?) and at the last frame before 'q': both are labeling time. Here: a look of
    0.6 s, one key (a point placed), 0.6 s more, then 'q'; without the ticks at the
    opening and at 'q' the schema said 0 s (a single key has no gap to count)."""
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause(0.6)
        await pilot.press("space")
        await pilot.pause(0.6)
        await pilot.press("q")
        await pilot.pause()
    row = read_schema(tmp_path / "schema.csv")[0]
    assert row.keys == 2 and row.active_seconds >= 1.1, row


async def test_a_video_opened_and_left_leaves_no_label_file_and_no_schema_row(video, tmp_path):
    """Opening a video to look at it and leaving (q) leaves no trace: no label file of a
    header alone, no schema row of seconds looked (Table 3.2 would count it a video labeled
    in no time). An issue ticked is kept, with its row; so are a label and its row."""
    labels, schema = tmp_path / "trail.tester.labels.csv", tmp_path / "schema.csv"
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("full_stop", "full_stop", "q")
        await pilot.pause()
    assert not labels.exists() and not journal_path(labels).exists()
    assert not schema.exists()
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        # The frames' suggestions known (they come pre-ticked; before, whether they were
        # depended on how far the hints pass had got when 'i' was pressed).
        await wait_hints(pilot)
        await pilot.press("i")
        await pilot.pause()
        await pilot.press("space", "tab", "enter")  # curves, the first issue; the notes: done
        await pilot.pause()
        await pilot.press("q")
        await pilot.pause()
    assert not labels.exists()
    (row,) = read_schema(schema)
    kept = ("curves", "glare", "bright_spots")  # ticked, and the two suggestions kept
    assert row.labeled_frames == 0 and row.issues == kept
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("space", "q")
        await pilot.pause()
    (row,) = read_schema(schema)
    assert len(read_labels(labels)) == 1 == row.labeled_frames and row.issues == kept


async def test_out_puts_the_label_files_and_the_schema_in_a_folder_of_their_own(video, tmp_path):
    """--out DIR (videos one can read but not write): the label file and schema.csv go in
    DIR, made if need be, and nothing beside the video; the project's list reads them there."""
    out = tmp_path / "mine" / "labels"
    app = make_app(video, "tester", out=out)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("space", "q")
        await pilot.pause()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "trail.mp4"]
    assert len(read_labels(out / "trail.tester.labels.csv")) == 1
    (row,) = read_schema(out / "schema.csv")
    assert (row.video, row.labeled_frames) == ("trail.mp4", 1)
    app = make_app(tmp_path, "tester", out=out)
    (entry,) = app.video_entries()
    assert entry.labeled == pytest.approx(1 / 120)


def _two_cards(root: Path) -> list[Path]:
    """Two days' walks, each card's first video named GX010001.mp4 (as GoPro names them)."""
    import shutil

    from tui_helpers import SAMPLE

    videos = [root / day / "GX010001.mp4" for day in ("2026-06-01", "2026-06-02")]
    for v in videos:
        v.parent.mkdir(parents=True)
        shutil.copy(SAMPLE / "trail.mp4", v)
    return videos


@pytest.mark.parametrize("out", [False, True])
async def test_a_project_lists_the_videos_of_its_subfolders_each_with_its_own_files(tmp_path, out):
    """Walks kept in dated folders are one project: the list names each video by its path
    below the project's folder, and each folder keeps its own label files and schema.csv,
    as when opened by itself, so two cards' GX010001.mp4 do not share a label file or a
    schema row (with --out, the same tree below DIR). ctrl+n goes on into the next folder."""
    root = tmp_path / "walks"
    first, second = _two_cards(root)
    dest = tmp_path / "labels" if out else None
    app = make_app(root, "tester", out=dest)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        names = [str(table.get_row_at(i)[0]) for i in range(table.row_count)]
        assert names == ["2026-06-01/GX010001.mp4", "2026-06-02/GX010001.mp4"]
        await pilot.press("enter")
        await pilot.pause()
        assert app.session.source.path == first
        await pilot.press("space", "ctrl+n")  # the next unfinished: the other folder's
        await pilot.pause()
        assert app.session.source.path == second
        info = str(app.screen.query_one("#info").render())
        assert info.startswith("2026-06-02/GX010001.mp4")  # which card's, on the screen too
        await pilot.press("space", "full_stop", "space", "q")
        await pilot.pause()
    for video, labeled in ((first, 1), (second, 2)):
        folder = dest / video.parent.name if out else video.parent
        assert len(read_labels(folder / "GX010001.tester.labels.csv")) == labeled
        (row,) = read_schema(folder / "schema.csv")
        assert (row.video, row.labeled_frames) == ("GX010001.mp4", labeled)
    # Nothing at the top, and (with --out) nothing beside the videos.
    assert not (root / "schema.csv").exists()
    beside = sorted(p.name for p in first.parent.iterdir())
    assert beside == (
        ["GX010001.mp4"] if out else ["GX010001.mp4", "GX010001.tester.labels.csv", "schema.csv"]
    )
    entries = make_app(root, "tester", out=dest).video_entries()
    assert [e.labeled for e in entries] == pytest.approx([1 / 120, 2 / 120])


def test_the_video_list_opens_a_video_or_reads_a_label_file_again_only_once_changed(
    tmp_path, monkeypatch
):
    """The list is shown again on every return from a video: a tree of a hundred videos
    took 1.6 s to open them all each time (for their frame counts), a long video's label
    file 0.2 s to read. Now each is worked out again only when its file changed, and the
    figures stay right when it does."""
    import tuilabel.tui.app as app_mod
    from tuilabel.core.labels import FrameLabel, Labels, write_labels

    root = tmp_path / "walks"
    first, second = _two_cards(root)
    opened, read = [], []
    real_open, real_read = app_mod.open_frames, app_mod.read_labels
    monkeypatch.setattr(
        app_mod, "open_frames", lambda p, **kw: opened.append(p) or real_open(p, **kw)
    )
    monkeypatch.setattr(app_mod, "read_labels", lambda p, *a: read.append(p) or real_read(p, *a))
    labels = first.parent / "GX010001.tester.labels.csv"
    write_labels(labels, Labels({0: FrameLabel.single([[640.0, 719], [600, 400]])}))
    app = make_app(root, "tester")
    before = [e.labeled for e in app.video_entries()]
    assert sorted(opened) == [first, second] and read == [labels]
    assert [e.labeled for e in app.video_entries()] == before == [1 / 120, 0.0]
    assert len(opened) == 2 and len(read) == 1  # nothing opened or read again
    lab = real_read(labels)
    lab.set(5, FrameLabel.single([[640.0, 719], [600, 400]]))
    write_labels(labels, lab)  # another size: read again
    assert [e.labeled for e in app.video_entries()] == [2 / 120, 0.0]
    assert len(opened) == 2 and len(read) == 2


@pytest.mark.parametrize("out", [False, True])
async def test_the_video_list_shows_who_else_labels_each_video_and_how_far(tmp_path, out):
    """A team splits a project's videos (and labels some twice, for their agreement): the
    list says whose label files each video has besides the person's own, and the share of
    frames each labels, beside the video or in the --out folder (a team shares either)."""
    from tuilabel.core.labels import FrameLabel, Labels, write_labels

    root = tmp_path / "walks"
    first, second = _two_cards(root)
    dest = tmp_path / "labels" if out else None

    def labeled(n: int) -> Labels:
        return Labels({f: FrameLabel.single([[640.0, 719], [600, 400]]) for f in range(n)})

    where = (dest / first.parent.name) if out else first.parent
    where.mkdir(parents=True, exist_ok=True)
    write_labels(where / "GX010001.alice.labels.csv", labeled(120))
    write_labels(second.parent / "GX010001.bob.labels.csv", labeled(30))  # beside, always
    (second.parent / "GX010001.carol.labels.csv").write_text("not a label file\n")
    # An adjudication's consensus file is no annotator's (its list shows how far it is).
    write_labels(second.parent / "GX010001.consensus.labels.csv", labeled(60))
    write_labels(second.parent / "GX010001.tester.labels.csv", labeled(12))  # one's own
    app = make_app(root, "tester", out=dest)
    entries = app.video_entries()
    assert [e.others for e in entries][0] == (("alice", 1.0, False, False),)
    (bob, carol) = entries[1].others
    assert bob == ("bob", 0.25, False, False)
    assert carol.who == "carol" and carol.share != carol.share  # NaN
    assert entries[1].labeled == (0.0 if out else 0.1)  # with --out, one's own is there
    async with app.run_test(size=SIZE) as pilot:
        rows = await listed(pilot, app, slice(1, 4))  # (worked out behind the list)
        table = app.screen.query_one("DataTable")
        labels = [str(c.label) for c in table.ordered_columns]
        assert labels[:4] == ["video", "frames", "labeled", "others"]
        assert rows[0][1:4] == ["120", "0%", "alice 100%"]
        assert rows[1][1:4] == ["120", "0%" if out else "10%", "bob 25%, carol ?"]
        await pilot.press("q")
    alice = make_app(first.parent, "alice", out=where if out else None)
    assert alice.video_entries()[0].others == ()  # her own file is not another's
    async with alice.run_test(size=SIZE) as pilot:
        await pilot.pause()
        table = alice.screen.query_one("DataTable")
        assert "others" not in [str(c.label) for c in table.ordered_columns]
        await pilot.press("q")


async def test_a_video_opened_says_who_else_labels_it_and_how_far(tmp_path):
    """ctrl+n opens the next video this annotator has not finished, which a teammate may
    have labeled to the end meanwhile: the status bar says who else labels the video
    opened, and how far (the list's others column, in a sentence), before where the
    labeling stopped; a video nobody else labels says nothing of it."""
    from tuilabel.core.labels import FrameLabel, Labels, write_labels

    first, second = _two_cards(tmp_path / "walks")

    def labeled(n: int) -> Labels:
        return Labels({f: FrameLabel.single([[640.0, 719], [600, 400]]) for f in range(n)})

    write_labels(first.parent / "GX010001.bob.labels.csv", labeled(120))  # all 120 frames
    write_labels(first.parent / "GX010001.carol.labels.csv", labeled(30))
    (first.parent / "GX010001.dan.labels.csv").write_text("not a label file\n")
    write_labels(first.parent / "GX010001.tester.labels.csv", labeled(12))  # one's own
    app = make_app(tmp_path / "walks", "tester")
    async with app.run_test(size=SIZE) as pilot:
        await listed(pilot, app, slice(1, 4))
        await pilot.press("down", "enter")  # the second card's: nobody else labels it
        await pilot.pause()
        assert app.session.source.path == second
        assert "also labeled" not in app.session.last_message
        await pilot.press("ctrl+n")  # on to the first card's, unfinished by tester
        await pilot.pause()
        assert app.session.source.path == first
        assert app.session.last_message == (
            "also labeled by bob (to the end), carol 25%, dan (a file that does not read); "
            "on frame 11, the last labeled before the first unlabeled: t tracks on "
            "(g 0: the start)"
        )
        status = app.screen.query_one("#status")
        assert "also labeled by bob (to the end)" in str(status.render())
        await pilot.press("q")


async def test_a_video_opened_by_itself_says_who_else_labels_it(tmp_path):
    """``tuilabel label walk.mp4`` beside a teammate's file: said on the status bar, by
    name (no other's file is read at start-up: a long walk's takes a second), with how
    far once the figure is kept from an earlier count (the video list's)."""
    from tuilabel.core.labels import FrameLabel, Labels, write_labels

    video = sample_copy(tmp_path)
    line = FrameLabel.single([[640.0, 719], [600, 400]])
    write_labels(tmp_path / "trail.bob.labels.csv", Labels({f: line for f in range(60)}))
    app = make_app(video, "tester")
    assert app.session.last_message == "also labeled by bob"
    app.session.store.close()
    app.session.source.close()
    make_app(tmp_path, "tester").video_entries()  # the list's count, kept for next time
    app = make_app(video, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert app.session.last_message == "also labeled by bob 50%"
        await pilot.press("q")


@pytest.mark.parametrize("nfs", [False, True])
async def test_ctrl_u_goes_to_the_next_video_no_one_else_labels_or_has_open(tmp_path, nfs, request):
    """A team splitting a project: ctrl+n took each of them to the first video they had
    not finished, all to the same one. ctrl+u passes over the videos another annotator
    has labeled frames of, or has open in a labeler now (only a journal yet: nothing
    saved), which the list shows ("carol 0% open"). ``nfs``: with flock as over NFS,
    where the list failed as soon as anyone's journal was in the project."""
    if nfs:
        request.getfixturevalue("nfs_locks")
    from tuilabel.core.labels import FrameLabel, Labels, write_labels
    from tuilabel.core.locking import lock_file, unlock
    from tuilabel.core.store import journal_path

    root = tmp_path / "walks"
    first, second = _two_cards(root)
    third, fourth = (root / day / "GX010001.mp4" for day in ("2026-06-03", "2026-06-04"))
    for v in (third, fourth):
        v.parent.mkdir()
        shutil.copy(first, v)
    line = FrameLabel.single([[640.0, 719], [600, 400]])
    write_labels(first.parent / "GX010001.bob.labels.csv", Labels({f: line for f in range(30)}))
    held = lock_file(journal_path(second.parent / "GX010001.carol.labels.csv"))  # open now
    # A journal whose lock is not seen held: a crash's, or a labeler on another machine
    # over a share that keeps locks to each machine (sshfs). Taken too, but not "open".
    journal_path(third.parent / "GX010001.dan.labels.csv").write_text("")
    try:
        app = make_app(root, "tester")
        async with app.run_test(size=SIZE, notifications=True) as pilot:
            rows = await listed(pilot, app, slice(1, 4))
            assert [row[3] for row in rows] == ["bob 25%", "carol 0% open", "dan 0%", ""]
            await pilot.press("ctrl+u")  # from the list: the first that no one else has
            await pilot.pause()
            assert app.session.source.path == fourth
            await pilot.press("ctrl+l")
            await pilot.pause()  # back in the list, its cursor on the video left
            assert app.screen.query_one("DataTable").cursor_row == 3
            await pilot.press("up", "enter")  # dan's, from the list
            await pilot.pause()
            assert app.session.source.path == third
            await pilot.press("ctrl+u")  # fourth is tester's now: after third, round to it
            await pilot.pause()
            assert app.session.source.path == fourth
            await pilot.press("ctrl+u")  # none left: said, and the video stays open
            await pilot.pause()
            assert app.session.source.path == fourth
            assert [n.message for n in app._notifications][-1].startswith(
                "every video you have not labeled to the end, others label or have open"
            )
            await pilot.press("ctrl+n")  # one's own next unfinished, whoever else has it
            await pilot.pause()
            assert app.session.source.path == first
            await pilot.press("ctrl+n")
            await pilot.pause()
            assert app.session.source.path == second
            assert app.session.last_message.startswith("also labeled by carol 0% (open now)")
            await pilot.press("q")
    finally:
        unlock(held)


async def test_ctrl_u_claims_the_video_and_looks_again_two_pressing_it_at_once_get_two(tmp_path):
    """Two people pressing ctrl+u in the same second both found the same video free in
    their lists, and both opened it. Now the video is claimed (its file's lock, from the
    second look until its journal is made) and looked at again: one that another labeler
    is claiming, or that someone has opened since the list was read, is passed over."""
    from tuilabel.core.locking import lock_file, try_lock, unlock
    from tuilabel.core.store import journal_path

    root = tmp_path / "walks"
    first, second = _two_cards(root)
    app = make_app(root, "tester")
    async with app.run_test(size=SIZE, notifications=True) as pilot:
        await listed(pilot, app, slice(1, 2))
        read = app.video_entries()  # the list as read: both free
        app.video_entries = lambda wait=True: read
        claim = try_lock(first)  # another labeler is claiming the first right now
        assert claim is not None
        try:
            await pilot.press("ctrl+u")
            await pilot.pause()
            assert app.session.source.path == second
        finally:
            unlock(claim)
        again = try_lock(second)  # (released once open: its journal is there)
        assert again is not None
        unlock(again)
        held = lock_file(journal_path(first.parent / "GX010001.bob.labels.csv"))
        try:  # bob opened the first after the list was read
            await pilot.press("ctrl+u")
            await pilot.pause()
            assert app.session.source.path == second  # not the first: still the second
            assert [n.message for n in app._notifications][-1] == app.NONE_FREE
            await pilot.press("q")
        finally:
            unlock(held)


def test_the_video_list_keeps_its_figures_for_the_next_start(tmp_path, monkeypatch, own_cache):
    """Each start worked out every figure afresh (every video opened, every label file
    read: seconds for a season, the columns "…" meanwhile). Now a start finds those of the
    files that did not change in the cache folder: nothing opened or read again, the same
    figures; a file that changed, a kept figure that does not read back, or a cache folder
    that cannot be written, are worked out afresh."""
    import tuilabel.tui.app as app_mod
    from tuilabel.core.labels import FrameLabel, Labels, write_labels

    root = tmp_path / "walks"
    first, second = _two_cards(root)
    line = FrameLabel.single([[640.0, 719], [600, 400]])
    mine = first.parent / "GX010001.tester.labels.csv"
    write_labels(mine, Labels({f: line for f in range(12)}))
    write_labels(second.parent / "GX010001.alice.labels.csv", Labels({0: line}))
    opened, read = [], []
    real_open, real_read = app_mod.open_frames, app_mod.read_labels
    monkeypatch.setattr(
        app_mod, "open_frames", lambda p, **kw: opened.append(p) or real_open(p, **kw)
    )
    monkeypatch.setattr(app_mod, "read_labels", lambda p, *a: read.append(p) or real_read(p, *a))

    def figures():
        return [(e.frames, e.labeled, e.others) for e in make_app(root, "tester").video_entries()]

    want = [(120, 0.1, ()), (120, 0.0, (("alice", 1 / 120, False, False),))]
    assert figures() == want and len(opened) == 2 and len(read) == 2
    opened.clear(), read.clear()
    assert figures() == want and opened == [] and read == []  # the next start: kept
    write_labels(mine, Labels({f: line for f in range(24)}))  # changed: read afresh
    assert figures()[0][1] == pytest.approx(0.2) and read == [mine] and opened == []
    for f in (own_cache / "tuilabel" / "counts").iterdir():
        f.write_text("{not json")  # kept figures that do not read back: worked out again
    read.clear()
    assert figures()[1:] == want[1:] and len(opened) == 2 and len(read) == 2
    import shutil

    shutil.rmtree(own_cache / "tuilabel" / "counts")
    (own_cache / "tuilabel" / "counts").write_text("")  # (root writes any folder)
    write_labels(mine, Labels({0: line}))  # a cache that cannot be written: no error
    assert figures()[0][1] == pytest.approx(1 / 120)
    assert figures()[0][1] == pytest.approx(1 / 120)


async def test_a_camera_folder_of_videos_and_photos_lists_its_videos(tmp_path):
    """A GoPro's 100GOPRO keeps the photos taken on a walk beside its videos: the folder
    opened as a sequence of its photos, the videos out of reach. It is a folder of videos
    (the photos are not frames of a walk); a folder of images alone is still one video."""
    import shutil

    import cv2
    import numpy as np
    from tui_helpers import SAMPLE

    card = tmp_path / "100GOPRO"
    card.mkdir()
    shutil.copy(SAMPLE / "trail.mp4", card / "GX010001.MP4")
    for name in ("GOPR0002.JPG", "GOPR0003.JPG"):
        cv2.imwrite(str(card / name), np.full((48, 64, 3), 90, np.uint8))
    app = make_app(card, "tester")
    assert app.project and [e.name for e in app.video_entries()] == ["GX010001.MP4"]
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        assert app.session.source.path == card / "GX010001.MP4"
        assert app.session.info.frame_count == 120
        await pilot.press("q")
    (card / "GX010001.MP4").unlink()
    photos = make_app(card, "tester")
    assert not photos.project  # images alone: a sequence of frames, as before


async def test_the_list_says_which_folders_of_images_it_does_not_list(tmp_path):
    """A card's time-lapse, a walk's photos: folders of images and no video are not listed
    as videos (which of them is a sequence to label, the person knows), and were left out
    unsaid; the list's summary names them. An export's dataset inside the project (its
    images/ folders) is no folder of walks and is not named."""
    import cv2
    import numpy as np

    root = tmp_path / "walks"
    _two_cards(root)
    frame = np.zeros((8, 8, 3), np.uint8)
    for folder in ("2026-06-01/timelapse", "2026-06-02/photos", "dataset/images/GX010001"):
        (root / folder).mkdir(parents=True)
        for i in range(3):
            cv2.imwrite(str(root / folder / f"{i:06d}.jpg"), frame)
    (root / "dataset" / "manifest.csv").write_text("video,frame,image,mask,mask_area\n")
    app = make_app(root, "tester")
    async with app.run_test(size=(200, 30)) as pilot:
        await listed(pilot, app, slice(1, 3))
        summary = str(app.screen.query_one("#summary").render())
        assert summary.endswith(
            "; not listed, folders of images: 2026-06-01/timelapse/ and 1 more (tuilabel "
            "label FOLDER labels one as a video)"
        )
        assert [str(r[0]) for r in await listed(pilot, app, slice(1, 3))] == [
            "2026-06-01/GX010001.mp4",
            "2026-06-02/GX010001.mp4",
        ]
        await pilot.press("q")


def test_the_list_summary_counts_videos_frames_and_time_by_hand():
    """Done by hand: one video labeled to the end (300 frames), one a third (600 -> 200),
    one that does not open, one not counted yet, one whose label file is not read yet;
    active 1:00:00 + 30:05 + 0 + 0 + 0."""
    from tuilabel.tui.screens import VideoEntry, list_summary

    entries = [
        VideoEntry(Path("a.mp4"), "a.mp4", 300, 1.0, 3600.0, ()),
        VideoEntry(Path("b.mp4"), "b.mp4", 600, 1 / 3, 1805.0, ()),
        VideoEntry(Path("c.mp4"), "c.mp4", 0, 0.0, 0.0, (), error="cannot open"),
        VideoEntry(Path("d.mp4"), "d.mp4", 0, None, 0.0, (), pending=True),
        # counted, its label file not read yet: not among the frames until it is
        VideoEntry(Path("e.mp4"), "e.mp4", 450, None, 0.0, (), pending=True),
    ]
    assert list_summary(entries) == (
        " 1 of 5 videos labeled to the end; 500 of 900 frames labeled (56%); 1:30:05 active; "
        "working out the figures of 2 video(s)…"
    )
    assert list_summary([], "decided") == (
        " 0 of 0 videos decided to the end; 0 of 0 frames decided; 0:00 active"
    )


async def test_the_video_list_shows_at_once_and_counts_the_frames_behind(tmp_path, monkeypatch):
    """A project's first showing opened every video for its frame count before the list
    appeared (2.6 s for a hundred), and read its label files: now the names show at once,
    the frames and the labeled share as "…", filled in by a background count, the cursor
    left where the person moved it."""
    import threading

    import tuilabel.tui.app as app_mod
    from tuilabel.core.labels import FrameLabel, Labels, write_labels

    root = tmp_path / "walks"
    first, second = _two_cards(root)
    line = FrameLabel.single([[640.0, 719], [600, 400]])
    write_labels(first.parent / "GX010001.tester.labels.csv", Labels({f: line for f in range(12)}))
    gate = threading.Event()
    real_open, real_read = app_mod.open_frames, app_mod.read_labels

    def slow_open(p, **kw):
        gate.wait(10)  # a slow share: no video opens until the test says so
        return real_open(p, **kw)

    readers = []

    def slow_read(p, *a):
        readers.append(threading.current_thread())
        gate.wait(10)  # nor does a label file read (a long walk's: a second)
        return real_read(p, *a)

    monkeypatch.setattr(app_mod, "open_frames", slow_open)
    monkeypatch.setattr(app_mod, "read_labels", slow_read)
    app = make_app(root, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert [str(table.get_row_at(i)[1]) for i in range(2)] == ["…", "…"]
        assert [str(table.get_row_at(i)[2]) for i in range(2)] == ["…", "…"]
        summary = app.screen.query_one("#summary")
        assert str(summary.render()).endswith("working out the figures of 2 video(s)…")
        await pilot.press("down")
        gate.set()
        rows = await listed(pilot, app, slice(1, 3))
        table = app.screen.query_one("DataTable")
        assert [row[1] for row in rows] == ["120", "120"]
        assert [row[2] for row in rows] == ["10%", "0%"]
        assert table.cursor_row == 1
        assert str(summary.render()) == (
            " 0 of 2 videos labeled to the end; 12 of 240 frames labeled (5%); 0:00 active"
        )
        assert readers and threading.main_thread() not in readers  # read behind the list
        await pilot.press("enter")
        await pilot.pause()
        assert app.session.source.path == second
        await pilot.press("q")


async def test_a_long_video_list_scrolls_under_its_title(tmp_path):
    """Forty videos at 80x24: the table scrolls in the room under the title (the whole
    screen scrolled, the title out of sight, and with it how to open a video)."""
    import os

    from textual.widgets import Label
    from tui_helpers import SAMPLE

    for i in range(40):
        day = tmp_path / f"day{i // 10}"
        day.mkdir(exist_ok=True)
        os.link(SAMPLE / "trail.mp4", day / f"GX01{i:04d}.mp4")
    app = make_app(tmp_path, "tester")
    # No suggestions pass: its CPU in the process holds up each of the Pilot's presses
    # (which waits for the process to idle) by a quarter of a second.
    app.hint_cache.update({str(v): [] for v in app.videos})
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        for _ in range(39):
            await pilot.press("down")
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert table.cursor_row == 39 and table.region.bottom <= 24 - 1  # above the footer
        assert _shown(app.screen.query_one(Label)).startswith("Videos (enter opens")
        await pilot.press("q")


async def test_slash_finds_videos_by_a_part_of_their_name(tmp_path):
    """'/' and a part of a name (any case): the list holds the videos whose path below
    the project holds it, enter goes back to the list to open one, esc shows every video.
    The hidden find box never takes the keys meant for the list (it had the focus first)."""
    import os

    from tui_helpers import SAMPLE

    for i in range(12):
        day = tmp_path / f"2026-06-{i // 4 + 1:02d}"
        day.mkdir(exist_ok=True)
        os.link(SAMPLE / "trail.mp4", day / f"GX01{i:04d}.mp4")
    app = make_app(tmp_path, "tester")
    app.hint_cache.update({str(v): [] for v in app.videos})  # (see the scrolling test)

    def names() -> list[str]:
        table = app.screen.query_one("DataTable")
        return [str(table.get_row_at(i)[0]) for i in range(table.row_count)]

    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert len(names()) == 12 and app.focused is app.screen.query_one("DataTable")
        await pilot.press("slash", "0", "6", "-", "0", "2", "enter", "down", "enter")
        await pilot.pause()
        assert app.session.title == "2026-06-02/GX010005.mp4"
        await pilot.press("ctrl+l")
        await pilot.pause()
        assert names() == [f"2026-06-02/GX01{i:04d}.mp4" for i in range(4, 8)]
        summary = str(app.screen.query_one("#summary").render())
        assert summary.startswith(" 4 of 12 videos hold '06-02' (esc: all); 0 of 4 videos")
        await pilot.press("escape")
        await pilot.pause()
        assert len(names()) == 12
        await pilot.press("slash", "g", "x", "0", "1", "0", "0", "1", "1")  # any case
        await pilot.pause()
        assert names() == ["2026-06-03/GX010011.mp4"]
        await pilot.press("escape", "q")
        await pilot.pause()
    assert app.return_code == 0


async def test_typing_a_name_to_find_lets_the_suggestions_pass_go_on(tmp_path, monkeypatch):
    """Each letter typed after '/' shows the list anew: that began the suggestions pass
    again, and the video it was on from its first frame (a long 4K video: minutes), so
    while a person looked for a video the pass got nowhere."""
    import threading

    import tuilabel.tui.screens as screens_mod

    _two_cards(tmp_path / "walks")
    started, gate = [], threading.Event()

    def slow_pass(video, cancel):
        started.append(video)
        while not gate.is_set() and not cancel():
            gate.wait(0.02)
        return []

    monkeypatch.setattr(screens_mod, "video_hints_kept", slow_pass)
    app = make_app(tmp_path / "walks", "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await pilot.press("slash", "0", "6", "-", "0")
        await pilot.pause()
        assert len(started) == 1  # the first video's pass, not begun again four times
        await pilot.press("r")
        await pilot.pause()
        assert len(started) == 1
        gate.set()
        await wait_hints(pilot)
        assert len(started) == 2  # then the second video's
        await pilot.press("escape", "q")


async def test_a_video_whose_pass_failed_stays_marked_through_a_reload(tmp_path, monkeypatch):
    """A video that does not open says "?" in the suggested column: a reload of the list
    while the pass went on with the next video showed it as still to come ("…") for good
    (seen as a flaky test, the list's frame count reloading it)."""
    import threading

    import tuilabel.tui.screens as screens_mod
    from tuilabel.core.errors import TuilabelError

    sample_copy(tmp_path)
    (tmp_path / "broken.mp4").write_text("not a video")
    gate = threading.Event()

    def pass_(video, cancel):
        if video.name == "broken.mp4":
            raise TuilabelError("cannot open")
        while not gate.is_set() and not cancel():
            gate.wait(0.02)
        return []

    monkeypatch.setattr(screens_mod, "video_hints_kept", pass_)
    app = make_app(tmp_path, "tester")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await pilot.press("r")
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert [str(table.get_row_at(i)[-1]) for i in range(2)] == ["?", "…"]
        gate.set()
        await wait_hints(pilot)
        table = app.screen.query_one("DataTable")
        assert [str(table.get_row_at(i)[-1]) for i in range(2)] == ["?", ""]
        await pilot.press("q")


async def test_the_list_says_which_folder_it_cannot_read(tmp_path, monkeypatch):
    """A folder of the project one may not read: the list shows the others and says which
    (once, not on every reload); its videos were left out unsaid. (As root, refused by the
    walk's scandir.)"""
    import os

    first, second = _two_cards(tmp_path / "walks")
    real = os.scandir

    def scandir(path="."):
        if Path(path) == second.parent:
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    app = make_app(tmp_path / "walks", "tester")
    app.hint_cache.update({str(first): []})
    async with app.run_test(size=SIZE, notifications=True) as pilot:
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert [str(table.get_row_at(i)[0]) for i in range(table.row_count)] == [
            "2026-06-01/GX010001.mp4"
        ]
        said = [n.message for n in app._notifications]
        assert said == [f"{second.parent}: cannot read this folder; its videos are not listed"]
        await pilot.press("r")
        await pilot.pause()
        assert len(list(app._notifications)) == 1
        await pilot.press("q")


async def test_two_videos_of_one_name_are_refused_not_given_one_label_file(tmp_path):
    """walk.mov beside walk.mp4: label files are named by the stem, so the two would share
    walk.NAME.labels.csv and each video's labels would open on the other. The list says so,
    opening either is one line, and --labels opens one with a file of its own."""
    from tuilabel.core.errors import TuilabelError

    mp4 = sample_copy(tmp_path)
    mov = tmp_path / "trail.mov"
    mov.write_bytes(mp4.read_bytes())
    app = make_app(tmp_path, "tester")
    entries = app.video_entries()
    assert [(e.name, e.error) for e in entries] == [
        ("trail.mov", "shares its label file with trail.mp4"),
        ("trail.mp4", "shares its label file with trail.mov"),
    ]
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        assert app.session is None and not isinstance(app.screen, LabelScreen)
        await pilot.press("q")
    with pytest.raises(
        TuilabelError,
        match=r"trail\.mov beside it is another video of the same name.*"
        r"share the label file trail\.tester\.labels\.csv; rename one, or name it with --labels",
    ):
        make_app(mp4, "tester")
    own = tmp_path / "trail-mp4.tester.labels.csv"
    app = make_app(mp4, "tester", labels=str(own))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("space", "q")
        await pilot.pause()
    assert len(read_labels(own)) == 1
    assert not (tmp_path / "trail.tester.labels.csv").exists()
    # An image folder trail/ beside trail.mp4 would take trail.NAME.labels.csv too.
    import cv2
    import numpy as np

    mov.unlink()
    (tmp_path / "trail").mkdir()
    cv2.imwrite(str(tmp_path / "trail" / "0001.png"), np.zeros((48, 64, 3), np.uint8))
    for opened, other in ((mp4, "trail"), (tmp_path / "trail", "trail.mp4")):
        with pytest.raises(TuilabelError, match=rf": {re.escape(other)} beside it is another"):
            make_app(opened, "tester")


def test_a_folder_the_labeler_cannot_write_is_one_line_before_it_opens(
    video, tmp_path, monkeypatch
):
    """The label file and schema.csv go beside the video: where that folder is not
    writable, one line says so (and how to put them elsewhere) before the session opens,
    not a refused save at 'q' after the work. (Run as root, os.access is told the folder is
    read-only.)"""
    import os

    from tuilabel.core.errors import TuilabelError

    real = os.access
    elsewhere = tmp_path / "w"
    elsewhere.mkdir()
    monkeypatch.setattr(
        "tuilabel.tui.app.os.access", lambda p, mode: Path(p) != tmp_path and real(p, mode)
    )
    with pytest.raises(TuilabelError) as e:
        make_app(video, "tester")
    assert str(e.value) == (
        f"{tmp_path}: not writable, and the label file trail.tester.labels.csv is written "
        "there; --out DIR puts the label files and schema.csv in a folder you can write"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trail.mp4", "w"]  # no journal
    with pytest.raises(TuilabelError, match="not writable, and schema.csv is written there"):
        make_app(video, "tester", labels=str(elsewhere / "x.csv"))  # the schema: beside it
    monkeypatch.undo()
    with pytest.raises(TuilabelError, match="x.csv: the folder .*nowhere does not exist"):
        make_app(video, "tester", labels=str(tmp_path / "nowhere" / "x.csv"))
    monkeypatch.setattr(
        "tuilabel.tui.app.os.access", lambda p, mode: Path(p) != tmp_path and real(p, mode)
    )
    make_app(video, "tester", out=tmp_path / "out").close_session()  # elsewhere: it opens
    (tmp_path / "file").write_text("")
    with pytest.raises(TuilabelError, match="--out .*file: is a file, not a folder"):
        make_app(video, "tester", out=tmp_path / "file")


async def test_ctrl_q_saves_and_quits_as_q_does(video, tmp_path):
    """Textual's own quit key (ctrl+q; the palette's Quit runs the same action) left the
    edits in the journal only: no label file and no schema row, the session's time lost."""
    out = tmp_path / "mine"
    app = make_app(video, "tester", out=out)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("e", "e", "ctrl+q")
        await pilot.pause()
    assert not app.is_running
    assert sorted(p.name for p in out.iterdir()) == ["schema.csv", "trail.tester.labels.csv"]
    assert len(read_labels(out / "trail.tester.labels.csv")[0].paths[0]) == 2
    (row,) = read_schema(out / "schema.csv")
    assert row.keys == 2 and row.labeled_frames == 1


async def test_the_command_palette_runs_the_labelers_actions_by_name(video):
    """ctrl+p lists the labeler's own actions by what they do, with their keys as the
    config maps them (it had only Textual's: keys, quit, screenshot, theme): typing
    "track forward" and enter tracks as 't' does."""
    from textual.command import CommandPalette

    config = Config({"track": "T"}, {"review_after_track": False})
    app = make_app(video, "tester", config=config)
    async with app.run_test(size=SIZE) as pilot:
        s = app.session
        screen = app.screen
        await _place_three(pilot)
        commands = {c.title: c.help for c in app.get_system_commands(screen)}
        assert commands["track forward N frames"] == "keys: T"
        assert commands["start another path, its first point at the cursor"] == "keys: +"
        assert commands["Quit"] == "save and quit, as q does"
        await pilot.press("ctrl+p")
        await pilot.pause()
        assert isinstance(app.screen, CommandPalette)
        await pilot.press(*"track forward")
        from textual.command import CommandList

        hits = app.screen.query_one(CommandList)
        for _ in range(100):  # the palette searches in the background: wait for its hit
            await pilot.pause(0.05)
            if hits.option_count and hits.highlighted is not None:
                break
        assert "track forward" in str(hits.get_option_at_index(hits.highlighted).prompt)
        await pilot.press("enter")
        await pilot.pause()
        assert app.screen is screen
        await wait_idle(pilot, screen)
        assert s.labels.keyframes() == [0] and len(s.labels) > 1  # tracked on
        await pilot.press("q")


def test_a_folder_of_nothing_readable_says_what_it_has_and_what_is_read(tmp_path):
    """A folder of iPhone photos (HEIC) was "no videos (...) and no images in this
    folder": now the line names the image suffixes read, what the folder has, and for HEIC
    what to do."""
    from tuilabel.core.errors import TuilabelError

    (tmp_path / "IMG_0001.HEIC").write_bytes(b"")
    with pytest.raises(TuilabelError) as e:
        make_app(tmp_path, "tester")
    line = str(e.value)
    assert "\n" not in line and "no images (.png, .jpg" in line
    assert line.endswith(
        "; it has .HEIC files; HEIC photos: convert them to JPEG first (heif-convert)"
    )


async def test_help_and_quit_are_in_the_footer_at_80_columns(video):
    """A newcomer in an 80x24 terminal sees how to get help and how to leave: '? help' and
    'q quit' are among the footer's first keys (last, they were past its right edge)."""
    from textual.widgets._footer import FooterKey

    app = make_app(video, "tester")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        shown = {k.description: k.region for k in app.screen.query(FooterKey)}
        for what in ("help", "quit"):
            region = shown[what]
            assert region.width and region.right <= 80 - len("^p palette"), (what, region)
        await pilot.press("q")


async def test_the_mouse_adds_grabs_and_drags_points_and_the_wheel_steps(video):
    """Where the terminal reports the mouse: a click on the frame adds a point at the
    active path's far end, in the cell under the pointer (drawn back into that cell; in
    the frame's lowest cell, on its bottom row); a click on a point grabs it; a drag moves
    it, undone in one step; the wheel steps a frame; each click counts as a key; the label
    file reads back."""
    from textual import events

    app = make_app(video, "tester", config=NO_REVIEW)
    async with app.run_test(size=SIZE) as pilot:
        s, screen = app.session, app.screen
        view = screen.view
        fit = view.fit()
        cells = [(60, 40), (58, 30), (55, 22)]  # bottom to far, in the frame view's cells
        for c in cells:
            await pilot.click("#frame", offset=c)
        path = s.current_path()
        assert len(path) == 3 and s.keys_pressed == 3
        drawn = fit.to_view(path.xy)  # where the overlay draws them: in the cells clicked
        for (cx, cy), (vx, vy) in zip(cells, drawn, strict=True):
            assert cx <= vx < cx + 1 and 2 * cy <= vy < 2 * cy + 2
        assert path.xy[0, 1] > path.xy[1, 1] > path.xy[2, 1]
        first = path.points[1]
        await pilot.click("#frame", offset=cells[1])  # on point 1: grabbed, none added
        assert s.grabbed == 1 and len(s.current_path()) == 3
        await pilot.mouse_down("#frame", offset=cells[1])
        for dx in (1, 3, 5):
            await pilot.hover("#frame", offset=(cells[1][0] + dx, cells[1][1]))
        await pilot.mouse_up("#frame", offset=(cells[1][0] + 5, cells[1][1]))
        moved = s.current_path().points[1]
        assert moved[0] > first[0] + 4 * s.info.size_wh[0] / fit.image_wh[0]
        assert s.keys_pressed == 5  # four clicks and a press; hovering is no key
        await pilot.press("u")  # the whole drag, one step
        assert s.current_path().points[1] == first
        await pilot._post_mouse_events([events.MouseScrollDown], "#frame", (40, 20))
        await pilot.pause()
        assert s.frame == 1
        lowest = (fit.offset[1] + fit.image_wh[1] - 1) // 2  # the frame's lowest cell row
        await pilot.click("#frame", offset=(60, lowest))
        assert s.current_path().points[0][1] == s.info.size_wh[1] - 1  # on the bottom row
        await pilot.press("u")
        await pilot._post_mouse_events([events.MouseScrollUp], "#frame", (40, 20))
        await pilot.pause()
        assert s.frame == 0
        await pilot.press("q")
    back = read_labels(video.with_name("trail.tester.labels.csv"))
    line = back[0].paths[0]
    assert len(line) == 3 and line.points[1] == pytest.approx(first, abs=1e-3)


async def test_the_help_screen_shows_every_binding_in_full_down_to_the_last(video):
    """Every key's and mouse gesture's description is on the help screen whole (a long one
    wraps in a taller row; they ran past the box's right edge), and the table scrolls to
    its last row inside the box (at the box's full height under its title line, its bottom
    line is under the border)."""
    import textwrap

    from textual.widgets import DataTable

    from tuilabel.tui.keymap import KEYS, MOUSE

    app = make_app(video, "tester", config=NO_REVIEW)
    async with app.run_test(size=(160, 30)) as pilot:
        await pilot.press("question_mark")
        await pilot.pause()
        table = app.screen.query_one(DataTable)
        keys_w, width = [c.width for c in table.columns.values()]
        assert keys_w + width + 2 * len(table.columns) <= table.size.width - 2  # a scroll bar
        shown = {}
        for row in table.ordered_rows:
            what = str(table.get_row(row.key)[1]).removeprefix("[b]").removesuffix("[/b]")
            shown[what] = row.height
            assert row.height >= len(textwrap.wrap(what, width))  # every line of it shown
        for description in [k.description for k in KEYS] + [what for _, what in MOUSE]:
            assert description in shown
        assert max(shown.values()) > 1  # the long ones do wrap
        for _ in range(table.row_count):
            await pilot.press("down")
        await pilot.pause()
        assert table.cursor_row == table.row_count - 1 and table.scroll_y == table.max_scroll_y
        box = table.parent.content_region
        assert table.region.y + table.region.height <= box.y + box.height
        await pilot.press("escape", "q")
