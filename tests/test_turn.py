"""Label files written on a rotated video's stored (sideways) frames: told, and turned."""

from __future__ import annotations

import numpy as np
import pytest
from test_avframes import _clip, _rotated
from tui_helpers import SAMPLE

from tuilabel.cli import main
from tuilabel.core.labels import FrameLabel, Labels, PathLabel, read_labels, write_labels
from tuilabel.core.turn import looks_stored, turn_labels, turn_xy, turned_size, upright_share
from tuilabel.tui.app import make_app


@pytest.mark.parametrize("turns", [0, 1, 2, 3])
def test_points_turn_as_numpy_turns_the_pixels(turns):
    """Every pixel (x, y) of a stored frame is pixel turn_xy(x, y) of the frame np.rot90
    turns (the readers turn a rotated video's frames so): checked on a frame whose
    pixels are all different."""
    w, h = 7, 4
    stored = np.arange(w * h).reshape(h, w)
    shown = np.rot90(stored, turns)
    assert shown.shape[::-1] == turned_size((w, h), turns)
    yy, xx = np.mgrid[0:h, 0:w]
    xy = np.column_stack([xx.ravel(), yy.ravel()]).astype(float)
    to = turn_xy(xy, turns, (w, h)).astype(int)
    assert (shown[to[:, 1], to[:, 0]] == stored[yy.ravel(), xx.ravel()]).all()
    # And by hand, a quarter turn: the stored frame's top-right corner goes to the top left.
    if turns == 1:
        assert turn_xy(np.array([[6.0, 0.0]]), 1, (w, h)).tolist() == [[0.0, 0.0]]


def _upright_lines(size_wh, frames=20) -> Labels:
    """Lines as a person lays them on the frame shown: from its bottom row upwards."""
    w, h = size_wh
    out = {}
    for f in range(frames):
        xs = w / 2 + np.array([0.0, 3, 5, 4]) + f * 0.5
        ys = np.array([h - 1, 0.7 * h, 0.5 * h, 0.3 * h])
        ids = (0, 1, 2, 3)
        out[f] = FrameLabel((PathLabel(tuple(zip(xs, ys, strict=True)), ids, "manual", 80.0),))
    return Labels(out)


@pytest.mark.parametrize("turns", [1, 2, 3])
def test_a_file_of_the_stored_frames_is_told_by_where_its_lines_start(turns):
    stored = (160, 96)
    shown = turned_size(stored, turns)
    upright = _upright_lines(shown)
    # The same lines in the stored frame's coordinates: what a labeler that showed the
    # stored frames wrote (the turn back is the rest of the full turn).
    as_stored = turn_labels(upright, 4 - turns, shown)
    assert upright_share(upright) == 1.0 and upright_share(as_stored) == 0.0
    assert looks_stored(as_stored, turns, stored)
    assert not looks_stored(upright, turns, stored)  # a file of the frames shown
    assert not looks_stored(as_stored, 0, stored)  # a video stored upright: never
    back = turn_labels(as_stored, turns, stored)
    for f in upright.frames:
        assert np.allclose(back[f].paths[0].xy, upright[f].paths[0].xy)
        assert back[f].paths[0].ids == upright[f].paths[0].ids
        assert back[f].paths[0].width == 80.0 and back[f].paths[0].source == "manual"


@pytest.fixture
def portrait(tmp_path):
    """A 96x160 portrait video, stored 160x96 with a quarter turn (a phone held upright)."""
    plain = _clip(tmp_path / "plain.mp4", "libx264", n=20)
    return _rotated(plain, tmp_path / "walk.mp4", 90)


def test_turn_writes_the_file_upright_and_the_labeler_opens_it(portrait, tmp_path, capsys):
    shown = (96, 160)  # stored 160x96
    old = tmp_path / "walk.alice.labels.csv"
    write_labels(old, turn_labels(_upright_lines(shown), 3, shown))  # as stored
    # The labeler refuses it, and says why and what to run, not "move the rows aside".
    with pytest.raises(Exception, match=r"fit this video's frames as they are stored \(160x96"):
        make_app(portrait, "alice")
    new = tmp_path / "walk.alice.upright.csv"
    assert main(["turn", str(old), "--video", str(portrait), "-o", str(new)]) == 0
    said = capsys.readouterr().out
    assert "1 quarter turn(s) counter-clockwise" in said
    assert "lines starting at the bottom of the frame: 0% as written, 100% turned" in said
    got = read_labels(new, shown)
    want = _upright_lines(shown)
    assert sorted(got.frames) == sorted(want.frames)
    for f in want.frames:
        assert np.allclose(got[f].paths[0].xy, want[f].paths[0].xy, atol=1e-3)
    old.rename(tmp_path / "walk.alice.sideways.csv")
    new.rename(old)
    app = make_app(portrait, "alice")  # opens, and has nothing to say of it
    assert not app.session.store.notices
    app.session.store.close()
    app.session.source.close()


def test_a_half_turned_file_that_fits_is_said_on_opening(tmp_path):
    """A phone held the other way round stores its video upside down: every point of a
    file of the stored frames fits the frame shown, so nothing refused it; the labeler
    says so on opening (the lines start at the top)."""
    plain = _clip(tmp_path / "plain.mp4", "libx264", n=20)
    video = _rotated(plain, tmp_path / "walk.mp4", 180)
    size = (160, 96)
    old = tmp_path / "walk.alice.labels.csv"
    write_labels(old, turn_labels(_upright_lines(size), 2, size))
    app = make_app(video, "alice")
    try:
        (note,) = app.session.store.notices
        assert note.startswith("walk.alice.labels.csv: its lines start where this video's")
        assert f"tuilabel turn {old} --video {video} -o NEW" in note
    finally:
        app.session.store.close()
        app.session.source.close()


def test_turn_refuses_in_one_line(portrait, tmp_path, capsys):
    old = tmp_path / "walk.alice.labels.csv"
    write_labels(old, _upright_lines((96, 160)))
    taken = tmp_path / "taken.csv"
    taken.write_text("frame,path,point,x,y\n")

    def refused(*argv) -> str:
        assert main(["turn", *map(str, argv)]) == 2
        return capsys.readouterr().err

    assert "taken.csv: exists; tuilabel turn writes only new label files" in refused(
        old, "--video", portrait, "-o", taken
    )
    assert "is also an input" in refused(old, "--video", portrait, "-o", old)
    assert f"{tmp_path / 'none.csv'}: no such label file" in refused(
        tmp_path / "none.csv", "--video", portrait, "-o", tmp_path / "n.csv"
    )
    assert "nope.mp4: no such file" in refused(
        old, "--video", tmp_path / "nope.mp4", "-o", tmp_path / "n.csv"
    )
    plain = SAMPLE / "trail.mp4"
    assert "its frames are stored upright" in refused(
        old, "--video", plain, "-o", tmp_path / "n.csv"
    )
    # A file of the frames shown does not read at the stored size: named, nothing written.
    err = refused(old, "--video", portrait, "-o", tmp_path / "n.csv")
    assert err.startswith(f"tuilabel: error: {old}") and "outside the 160x96 frame" in err
    assert not (tmp_path / "n.csv").exists()
    assert "would not fit it" in refused(
        old, "--video", portrait, "-o", tmp_path / "n.csv", "--turns", "2"
    )


def test_export_says_which_label_files_look_written_on_the_stored_frames(tmp_path, capsys):
    """Nothing refuses a half-turned video's file of its stored frames (every point fits):
    its masks would lie upside down on the frames. export says so, naming the file and the
    command, and exports (a look at the lines, not a certainty); a file of the frames shown
    is exported with nothing said."""
    plain = _clip(tmp_path / "plain.mp4", "libx264", n=20)
    videos = tmp_path / "videos"
    videos.mkdir()
    for name in ("a", "b"):
        _rotated(plain, videos / f"{name}.mp4", 180)
    size = (160, 96)
    labels = tmp_path / "labels"
    labels.mkdir()
    write_labels(labels / "a.alice.labels.csv", turn_labels(_upright_lines(size), 2, size))
    write_labels(labels / "b.alice.labels.csv", _upright_lines(size))
    argv = ["export", str(videos), str(labels), "-o", str(tmp_path / "ds"), "--workers", "1"]
    assert main(argv) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(warned) == 1 and warned[0].startswith(
        "tuilabel: warning: a.alice.labels.csv: its lines start where this video's stored"
    )
    assert f"tuilabel turn {labels / 'a.alice.labels.csv'} --video" in warned[0]
    assert warned[0].endswith("; exported as it is")
    assert (tmp_path / "ds" / "manifest.csv").read_text().count("\n") == 1 + 2 * 20
