"""The label file: round trips, every validation error, atomic writes, the edit journal."""

from __future__ import annotations

import os

import numpy as np
import pytest

from tuilabel.core.errors import LabelFileError, OutputError
from tuilabel.core.labels import (
    FrameLabel,
    Labels,
    PathLabel,
    copy_previous,
    format_labels,
    read_labels,
    write_labels,
)
from tuilabel.core.store import LabelStore, journal_path

HEADER = "frame,path,point,x,y,source\n"


def _labels() -> Labels:
    lab = Labels()
    lab.set(0, FrameLabel.single([(640.25, 700), (630.5, 500.125), (620, 300)]))
    lab.set(1, FrameLabel.single([(641, 699), (631, 499)], ids=[0, 1], source="tracked"))
    lab.set(
        5,
        FrameLabel(
            (
                PathLabel.from_xy([(100, 700), (120, 400)], [3, 7], "blended", width=250),
                PathLabel.from_xy([(900, 710), (880, 420), (860, 300)], source="copied"),
            )
        ),
    )
    return lab


def test_round_trip(tmp_path):
    f = tmp_path / "a.csv"
    lab = _labels()
    write_labels(f, lab)
    back = read_labels(f, (1280, 720))
    assert back.frames == lab.frames
    assert back.keyframes() == [0, 5]  # manual and copied make keyframes; tracked does not
    assert f.read_text().splitlines()[0] == "frame,path,point,x,y,source,pid,width"


def test_coordinates_keep_three_decimals(tmp_path):
    f = tmp_path / "a.csv"
    write_labels(f, Labels({0: FrameLabel.single([(1.23456, 2.0004), (3, 4)])}))
    (x, y), _ = read_labels(f)[0].paths[0].points
    assert (x, y) == (1.235, 2.0)


def test_five_column_file_reads_as_manual(tmp_path):
    f = tmp_path / "old.csv"
    f.write_text("frame,path,point,x,y\n3,0,1,10,20\n3,0,0,11,30\n")
    lab = read_labels(f)
    path = lab[3].paths[0]
    assert path.points == ((11.0, 30.0), (10.0, 20.0))  # ordered by point
    assert path.ids == (0, 1) and path.source == "manual"


def test_empty_file_and_header_only_are_unlabeled(tmp_path):
    (tmp_path / "e.csv").write_text("")
    (tmp_path / "h.csv").write_text(HEADER)
    assert len(read_labels(tmp_path / "e.csv")) == 0
    assert len(read_labels(tmp_path / "h.csv")) == 0


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("0,0,0,abc,5,manual\n", "line 2: x 'abc' is not a number"),
        ("0,0,0,1,nan,manual\n", "line 2: y 'nan' is not a finite number"),
        ("-1,0,0,1,5,manual\n", "line 2: frame -1 is negative"),
        ("0,0,x,1,5,manual\n", "line 2: point 'x' is not a whole number"),
        ("0,0,0,1,5,guessed\n", "line 2: source 'guessed' is not one of"),
        ("0,0,10,1,5,manual\n", "line 2: point 10: a path has at most 10 points"),
        ("0,0,0,1,5,manual\n0,0,0,2,6,manual\n", "line 3: duplicate of line 2"),
        ("0,0,0,5000,5,manual\n", "line 2: point (5000, 5) lies outside the 1280x720 frame"),
        ("0,0,0,1\n", "line 2: 4 fields, expected 6"),
    ],
)
def test_each_validation_error_names_the_line(tmp_path, rows, message):
    f = tmp_path / "bad.csv"
    f.write_text(HEADER + rows)
    with pytest.raises(LabelFileError) as e:
        read_labels(f, (1280, 720))
    text = str(e.value)
    assert message in text and str(f) in text
    assert "\n" not in text


def test_points_just_outside_the_frame_are_accepted(tmp_path):
    f = tmp_path / "edge.csv"
    f.write_text(HEADER + "0,0,0,-3,722,tracked\n0,0,1,1283,300,tracked\n")
    assert len(read_labels(f, (1280, 720))[0].paths[0]) == 2


@pytest.mark.parametrize(
    ("x", "y", "ok"),
    [
        (-25.6, 300, True),  # 2 % of 1280 outside the left edge: accepted
        (-25.7, 300, False),
        (1279 + 25.6, 300, True),
        (1279 + 25.7, 300, False),
        (640, -14.4, True),  # 2 % of 720 above the top
        (640, -14.5, False),
        (640, 719 + 14.4, True),
        (640, 719 + 14.5, False),
    ],
)
def test_outside_the_frame_margin_is_two_percent(tmp_path, x, y, ok):
    f = tmp_path / "m.csv"
    f.write_text(HEADER + f"0,0,0,{x},{y},tracked\n")
    if ok:
        assert read_labels(f, (1280, 720))[0].paths[0].points == ((x, y),)
    else:
        with pytest.raises(LabelFileError, match="lies outside the 1280x720 frame"):
            read_labels(f, (1280, 720))


def test_commit_is_on_disk_before_it_returns(tmp_path, monkeypatch):
    f = tmp_path / "a.csv"
    store = LabelStore(f, lock=True)
    synced = []
    real = os.fsync

    def spy(fd):
        synced.append(os.fstat(fd).st_size)  # the journal's size when it was synced
        real(fd)

    monkeypatch.setattr(os, "fsync", spy)
    store.commit({3: FrameLabel.single([(10, 700), (20, 500)])})
    monkeypatch.setattr(os, "fsync", real)
    size = journal_path(f).stat().st_size
    assert size > 0 and synced == [size]  # fsynced once, after the whole line was written
    store.close_journal()


def test_first_bad_rows_reported_and_rest_counted(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text(HEADER + "".join(f"{i},0,0,x,1,manual\n" for i in range(9)))
    with pytest.raises(LabelFileError) as e:
        read_labels(f)
    text = str(e.value)
    assert "9 bad row(s)" in text and "line 2:" in text and "line 6:" in text
    assert "line 7:" not in text and "and 4 more" in text


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"x,y\n1,2\n", "header lacks column(s) frame, path, point"),
        (b"\xff\xfe\x00garbage", "not a text CSV file"),
    ],
)
def test_unreadable_files(tmp_path, content, message):
    f = tmp_path / "weird.csv"
    f.write_bytes(content)
    with pytest.raises(LabelFileError) as e:
        read_labels(f)
    assert message in str(e.value)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(LabelFileError, match="no such label file"):
        read_labels(tmp_path / "nope.csv")
    with pytest.raises(LabelFileError, match="is a folder"):
        read_labels(tmp_path)


def test_repeated_pids_in_a_path_are_an_error(tmp_path):
    f = tmp_path / "pid.csv"
    f.write_text("frame,path,point,x,y,source,pid\n0,0,0,1,2,manual,4\n0,0,1,1,3,manual,4\n")
    with pytest.raises(LabelFileError, match="point ids repeat"):
        read_labels(f)


def test_path_rejects_more_than_ten_points():
    with pytest.raises(ValueError, match="at most 10"):
        PathLabel.from_xy([(i, i) for i in range(11)])


def test_atomic_write_keeps_old_file_when_writing_fails(tmp_path, monkeypatch):
    f = tmp_path / "a.csv"
    write_labels(f, _labels())
    before = f.read_bytes()

    def boom(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OutputError) as e:
        write_labels(f, Labels({9: FrameLabel.single([(1, 2), (3, 4)])}))
    # The message names the user's file, never our temp file.
    assert str(e.value) == f"{f}: cannot write (No space left on device); the old file is unchanged"
    assert f.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]  # no temp file left behind


def test_journal_recovers_committed_edits_after_a_crash(tmp_path):
    f = tmp_path / "a.csv"
    write_labels(f, _labels())
    store = LabelStore(f, (1280, 720))
    store.commit({2: FrameLabel.single([(10, 700), (20, 500)])})
    store.commit({0: None})  # clearing a frame is an edit too
    # Crash: the process dies without save() (its lock dies with it); the CSV is the old one.
    store.close_journal()
    assert 2 not in read_labels(f)
    again = LabelStore(f, (1280, 720))
    assert again.recovered == 2
    assert 2 in again.labels and 0 not in again.labels
    again.lock()  # a writer: under the lock the journal is folded into the file
    assert again.recovered == 2 and 2 in again.labels and 0 not in again.labels
    again.save()
    again.close()
    assert not journal_path(f).exists()
    assert sorted(read_labels(f).frames) == [1, 2, 5]


def test_torn_last_journal_line_is_ignored(tmp_path):
    f = tmp_path / "a.csv"
    store = LabelStore(f)
    store.commit({4: FrameLabel.single([(10, 700), (20, 500)])})
    with open(journal_path(f), "a") as fh:
        fh.write('{"frames": {"5": [{"xy": [[1, 2')  # crash mid-append
    again = LabelStore(f)
    assert again.recovered == 1 and sorted(again.labels.frames) == [4]


def test_bad_label_file_is_never_overwritten(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text(HEADER + "0,0,0,oops,1,manual\n")
    before = f.read_bytes()
    with pytest.raises(LabelFileError):
        LabelStore(f)
    assert f.read_bytes() == before


def test_copy_previous_takes_nearest_labeled_frame():
    lab = _labels()
    copied = copy_previous(lab, 4)
    assert copied is not None and copied.source == "copied" and copied.is_keyframe
    assert copied.paths[0].points == lab[1].paths[0].points
    assert copy_previous(lab, 0) is None


def test_next_point_id_never_reuses_an_id():
    lab = _labels()
    assert lab.next_point_id(0) == 8  # path 0 used ids up to 7 (frame 5)
    assert lab.next_point_id(1) == 3
    assert Labels().next_point_id() == 0


def test_format_is_sorted_and_stable():
    lab = _labels()
    text = format_labels(lab)
    assert text == format_labels(Labels(dict(reversed(list(lab.frames.items())))))
    assert text.splitlines()[1] == "0,0,0,640.25,700,manual,0,"


def test_new_files_get_the_usual_permissions(tmp_path):
    f = tmp_path / "new.csv"
    write_labels(f, _labels())
    mask = os.umask(0)
    os.umask(mask)
    assert f.stat().st_mode & 0o777 == 0o666 & ~mask
    os.chmod(f, 0o640)
    write_labels(f, _labels())  # an existing file keeps its mode
    assert f.stat().st_mode & 0o777 == 0o640


def test_second_session_on_the_same_file_is_refused(tmp_path):
    from tuilabel.core.errors import LabelLockedError

    f = tmp_path / "a.csv"
    first = LabelStore(f)
    first.lock()
    first.commit({1: FrameLabel.single([(1, 2), (3, 4)])})
    second = LabelStore(f)  # reading is fine (and sees the journaled edit) ...
    assert 1 in second.labels
    with pytest.raises(LabelLockedError, match=r"a.csv: is open in this process, pid \d+"):
        second.lock()  # ... taking it over is not
    first.save()  # keeps the lock, empties the journal
    assert journal_path(f).exists() and journal_path(f).stat().st_size == 0
    with pytest.raises(LabelLockedError):
        LabelStore(f).lock()
    first.close()
    assert not journal_path(f).exists()
    third = LabelStore(f)
    third.lock()  # free again
    third.close()


def test_kept_keyframes_and_next_id_follow_every_edit():
    """Labels keeps its keyframe list and next point id between edits (an hour of video:
    100,000 frames a key); after any edits they equal those made afresh."""
    rng = np.random.default_rng(5)
    labels = Labels()
    labels.keyframes(), labels.next_point_id(0)
    for _ in range(400):
        f = int(rng.integers(0, 40))
        if rng.random() < 0.2:
            labels.set(f, None)
        else:
            n = int(rng.integers(1, 4))
            ids = rng.choice(60, n, replace=False)
            src = ("manual", "tracked", "copied", "blended")[int(rng.integers(0, 4))]
            labels.set(f, FrameLabel.single(rng.uniform(0, 100, (n, 2)), ids, src))
        fresh = Labels(dict(labels.frames))
        assert labels.keyframes() == fresh.keyframes()
        # The kept id may stay above the fresh one (an id once used is never reused).
        assert labels.next_point_id(0) >= fresh.next_point_id(0)
        used = {i for lab in labels.frames.values() for i in lab.paths[0].ids}
        assert labels.next_point_id(0) not in used
