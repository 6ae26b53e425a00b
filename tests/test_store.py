"""Nothing lost: the writer's lock, a journal that heals, files changed underneath a session."""

from __future__ import annotations

import json
import threading

import pytest

from tuilabel.cli import main
from tuilabel.core.errors import LabelFileChangedError, LabelFileError, LabelLockedError
from tuilabel.core.labels import FrameLabel, Labels, read_labels, write_labels
from tuilabel.core.schema import SchemaRow, read_schema, update_schema
from tuilabel.core.store import LabelStore, journal_path, load_labels, rejected_path

SIZE = (320, 240)


def _line(x: float = 160.0) -> FrameLabel:
    return FrameLabel.single([(x, 230), (x + 5, 150), (x + 8, 100)])


def _entry(frame: int, xy, **path) -> str:
    p = {"xy": xy, "ids": list(range(len(xy))), "source": "manual", "width": None} | path
    return json.dumps({"frames": {str(frame): [p]}})


@pytest.fixture
def labeled(tmp_path, noise_video):
    f = tmp_path / "drift.qa.labels.csv"
    write_labels(f, Labels({0: _line()}))
    return noise_video, f


# --------------------------------------------------------------------------- the lock


def test_track_beside_an_open_labeler_is_refused_and_loses_nothing(labeled, capsys):
    video, f = labeled
    labeler = LabelStore(f, SIZE, lock=True)  # what the labeler holds while it is open
    labeler.commit({0: _line(170)})
    before, journal = f.read_bytes(), journal_path(f).read_bytes()
    assert main(["track", str(video), "--labels", str(f), "--frames", "5"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"tuilabel: error: {f}: is open in this process, pid ")
    assert "\n" not in err
    assert f.read_bytes() == before and journal_path(f).read_bytes() == journal
    labeler.save()  # the labeler's q: its edit is saved, nothing of track's is mixed in
    labeler.close()
    assert read_labels(f)[0] == _line(170) and sorted(read_labels(f).frames) == [0]
    assert not journal_path(f).exists()
    # Free again: track runs, and leaves no journal behind.
    assert main(["track", str(video), "--labels", str(f), "--frames", "5"]) == 0
    assert sorted(read_labels(f).frames) == list(range(6)) and not journal_path(f).exists()


def test_a_writer_that_lost_the_race_for_a_removed_journal_locks_the_new_one(tmp_path):
    f = tmp_path / "a.csv"
    a = LabelStore(f, lock=True)
    a.close()  # removes the empty journal while locked
    b = LabelStore(f, lock=True)
    with pytest.raises(LabelLockedError):
        LabelStore(f, lock=True)
    b.close()


def test_outputs_that_are_an_open_label_file_are_refused(labeled, tmp_path, capsys):
    video, f = labeled
    other = tmp_path / "other.labels.csv"
    write_labels(other, Labels({0: _line(150)}))
    labeler = LabelStore(f, SIZE, lock=True)
    before = f.read_bytes()
    assert main(["agree", str(other), str(tmp_path / "drift.csv"), "--per-frame", str(f)]) == 2
    assert main(["agree", str(other), str(other), "--per-frame", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}: is open in this process" in err and f.read_bytes() == before
    labeler.close()


def test_over_nfs_who_holds_a_label_file_is_told_and_a_journal_still_guards_it(
    labeled, nfs_locks, capsys
):
    """Over NFS an exclusive flock needs the file open to write. The look at who holds a
    journal took one on the file opened to read: EBADF, so with anyone's journal in the
    folder the video list failed, and a command's output check with it. The look is a
    shared lock now; the writer's own lock is as it was."""
    from tuilabel.core.locking import held_by

    video, f = labeled
    labeler = LabelStore(f, SIZE, lock=True)
    labeler.commit({0: _line(170)})
    holder, size = held_by(journal_path(f))
    assert holder.startswith("this process, pid ") and size > 0
    assert main(["track", str(video), "--labels", str(f), "--frames", "5"]) == 2
    assert f"{f}: is open in this process" in capsys.readouterr().err
    labeler.close()
    left = f.with_name("left.qa.labels.csv")  # a crash's journal: edits, no holder
    journal_path(left).write_text(_entry(0, [[160, 230], [165, 150]]) + "\n")
    assert held_by(journal_path(left)) == (None, journal_path(left).stat().st_size)
    assert main(["agree", str(f), str(f), "--per-frame", str(left)]) == 2
    assert "has unsaved labeling edits" in capsys.readouterr().err


def test_a_look_at_the_lock_does_not_refuse_the_writer(tmp_path, monkeypatch):
    """Each showing of a teammate's video list looks at every journal's lock (a moment's
    lock of its own). A labeler opening the video in that moment was refused, "is open in
    a labeler", naming the teammate's list; now it tries again for a moment."""
    import fcntl
    import os
    import time

    import tuilabel.core.locking as locking

    monkeypatch.setattr(locking, "_LOOK_S", 5.0)  # (a busy machine: no race with the timer)
    f = tmp_path / "a.labels.csv"
    journal_path(f).write_text("")
    fd = os.open(journal_path(f), os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)  # the look, as it is taken
    threading.Timer(0.05, os.close, [fd]).start()  # and let go of
    t = time.monotonic()
    LabelStore(f, lock=True).close()
    assert time.monotonic() - t >= 0.04


# --------------------------------------------------------------------------- the journal


def test_a_torn_tail_is_cut_before_the_next_append(tmp_path):
    f = tmp_path / "a.csv"
    s = LabelStore(f, lock=True)
    s.commit({4: _line()})
    s.close_journal()  # crash
    with open(journal_path(f), "a") as fh:
        fh.write('{"frames": {"5": [{"xy": [[1, 2')  # a crash mid-append
    s = LabelStore(f, lock=True)  # the next session
    assert any("torn last line" in n for n in s.notices)
    s.commit({6: _line(100)})
    s.close_journal()  # crash again
    again = LabelStore(f, lock=True)  # opens: no refusal, nothing lost
    assert sorted(again.labels.frames) == [4, 6] and not any("bad" in n for n in again.notices)
    again.close()


def test_a_bad_line_in_the_middle_is_moved_aside_and_later_edits_kept(tmp_path):
    f = tmp_path / "a.csv"
    lines = [
        _entry(1, [[10, 200], [20, 100]]),
        "this is not json",
        _entry(2, [[11, 200], [21, 100]]),
    ]
    journal_path(f).write_text("\n".join(lines) + "\n")
    s = LabelStore(f, SIZE, lock=True)
    assert sorted(s.labels.frames) == [1, 2]
    assert any("skipped 1 bad line(s) (line 2: not JSON" in n for n in s.notices)
    assert rejected_path(f).read_text() == "this is not json\n"
    assert sorted(read_labels(f).frames) == [1, 2]  # folded into the file at once
    s.close()
    assert not journal_path(f).exists()


@pytest.mark.parametrize(
    ("line", "why"),
    [
        (_entry(1, [[float("nan"), 200]]), "x nan is not a finite number"),
        (_entry(1, [[1e309, 200]]), "is not a finite number"),
        (_entry(-3, [[10, 200]]), "frame -3 is negative"),
        (_entry(1, [[5000, 200]]), "point (5000, 200) lies outside the 320x240 frame"),
        (_entry(1, [[10, 200]], width="abc"), "width 'abc' is not a number"),
        (_entry(1, [[10, 200]], source="guess"), "source 'guess' is not one of"),
        (_entry(1, [[10, 200], [11, 100]], ids=[3, 3]), "point ids repeat"),
        (_entry(10**20, [[10, 200]]), "too large"),
        (json.dumps({"frames": []}), 'expected {"frames": {...}}'),
        (json.dumps([1, 2]), 'expected {"frames": {...}}'),
        (json.dumps({"frames": {"1": [{"xy": [[1, 2, 3]], "ids": [0]}]}}), "expected [x, y]"),
        (json.dumps({"frames": {"1": [{"xy": [[1, 2]], "ids": [0, 1]}]}}), "of one length"),
        (json.dumps({"frames": {"1": "x"}}), "expected a list of paths"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        (b"\xff\xfe{}".decode("latin-1"), "not"),
    ],
)
def test_every_replayed_entry_passes_the_readers_checks(tmp_path, labeled, capsys, line, why):
    video, f = labeled
    good = _entry(3, [[100, 230], [105, 150]])
    raw = line.encode("latin-1") if line.startswith("\xff") else line.encode()
    journal_path(f).write_bytes(raw + b"\n" + good.encode() + b"\n")
    labels, notes = load_labels(f, SIZE)  # readers: replayed without writing
    assert sorted(labels.frames) == [0, 3] and any(why in n for n in notes), notes
    # The next track folds the good entry in and the bad one aside; the file stays readable.
    assert main(["track", str(video), "--labels", str(f), "--frames", "2"]) == 0
    assert why in capsys.readouterr().err
    assert 3 in read_labels(f, SIZE) and rejected_path(f).read_bytes() == raw + b"\n"


# --------------------------------------------------------------------------- changed on disk


def test_a_file_changed_underneath_is_not_overwritten_and_the_edits_survive(tmp_path):
    f = tmp_path / "a.csv"
    write_labels(f, Labels({0: _line()}))
    s = LabelStore(f, SIZE, lock=True)
    s.commit({5: _line(100)})
    write_labels(f, Labels({0: _line(), 9: _line(50)}))  # another program rewrites it
    changed = f.read_bytes()
    with pytest.raises(LabelFileChangedError, match="changed on disk while open here"):
        s.save()
    s.close()
    assert f.read_bytes() == changed and journal_path(f).exists()
    again = LabelStore(f, SIZE, lock=True)  # the next start says so and keeps both
    assert any("changed on disk after its journal was written" in n for n in again.notices)
    assert sorted(again.labels.frames) == [0, 5, 9]
    again.close()


def test_schema_writers_for_two_annotators_keep_both_rows(tmp_path):
    path = tmp_path / "schema.csv"

    def work(name: str) -> None:
        for i in range(25):
            update_schema(path, SchemaRow(name, "v.mp4", 100, i, 1, float(i)))

    threads = [threading.Thread(target=work, args=(n,)) for n in ("alice", "bob")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    rows = {r.annotator: r for r in read_schema(path)}
    assert set(rows) == {"alice", "bob"}
    assert rows["alice"].labeled_frames == rows["bob"].labeled_frames == 24


def test_a_save_that_the_reader_would_refuse_is_not_written(tmp_path):
    f = tmp_path / "a.csv"
    write_labels(f, Labels({0: _line()}))
    before = f.read_bytes()
    s = LabelStore(f, SIZE, lock=True)
    s.labels.set(4, FrameLabel.single([(-246, 230), (160, 150)]))  # a tracker's stray point
    with pytest.raises(LabelFileError, match=r"frame 4 path 0 point 0: \(-246, 230\) lies outside"):
        s.save()
    s.close()
    assert f.read_bytes() == before


# --------------------------------------------------------------------------- bad rows set aside

BAD = (
    "frame,path,point,x,y,source,pid\n"
    "0,0,0,10,90,manual,0\n"
    "0,0,1,12,40,manual,1\n"
    "1,0,0,-50,90,tracked,0\n"  # outside a 100x100 frame
    "1,0,1,12,40,tracked,1\n"
    "2,0,0,10,90,manual,3\n"  # frame 2's path repeats id 3: set aside whole
    "2,0,1,11,60,manual,3\n"
    "3,0,0,10,90,manual\n"  # a field short
    "3,0,0,10,91,manual,0\n"
)


def _rows(text: str) -> list[list[str]]:
    import csv
    import io

    return [r for r in csv.reader(io.StringIO(text)) if r][1:]


def test_bad_rows_set_aside_lose_nothing(tmp_path):
    """Every row of the file ends up either in the rewritten file (as the reader reads it)
    or, verbatim with its line and the reason, in the side file; a second set-aside writes a
    second side file."""
    f = tmp_path / "v.a.labels.csv"
    f.write_text(BAD)
    with pytest.raises(LabelFileError, match="2 bad row"):
        LabelStore(f, (100, 100), lock=True)  # without asking: refused, file untouched
    assert f.read_text() == BAD and not journal_path(f).exists()
    store = LabelStore(f, (100, 100), lock=True, set_aside=True)
    store.close()
    side = tmp_path / "v.a.labels.csv.bad-rows.csv"
    assert store.set_aside_to == side and "4 bad row(s) set aside" in store.notices[0]
    aside = _rows(side.read_text())
    assert [r[0] for r in aside] == ["4", "6", "7", "8"]
    assert aside[2][1].startswith("frame 2, path 0: point ids repeat")
    kept = read_labels(f, (100, 100))
    assert sorted(kept.frames) == [0, 1, 3] and kept[1].paths[0].ids == (1,)

    def key(r):  # frame, x, y: the rewritten file numbers a path's points afresh
        return (r[0], float(r[3]), float(r[4]))

    back = sorted(key(r) for r in [r[2:] for r in aside] + _rows(f.read_text()))
    assert back == sorted(key(r) for r in _rows(BAD))
    # Another bad row later: a new side file, the first one untouched.
    first = side.read_text()
    f.write_text(f.read_text() + "9,0,0,1e9,5,manual,0\n")
    LabelStore(f, (100, 100), lock=True, set_aside=True).close()
    assert side.read_text() == first
    assert "1e9" in (tmp_path / "v.a.labels.csv.bad-rows.2.csv").read_text()


def test_a_bad_header_is_not_set_aside(tmp_path):
    f = tmp_path / "v.a.labels.csv"
    f.write_text("frame,x,y\n0,1,2\n")
    with pytest.raises(LabelFileError, match="header lacks"):
        LabelStore(f, (100, 100), lock=True, set_aside=True)
    assert f.read_text() == "frame,x,y\n0,1,2\n"
    assert not list(tmp_path.glob("*.bad-rows*"))


def test_a_store_with_nothing_changed_does_not_write_its_file_again(tmp_path):
    """Opened, looked at, quit: the file is left as it is (an hour's file takes a second to
    write); any edit, an undo included, or a decision makes the next save write (a new file,
    renamed over the old: a new inode)."""
    p = tmp_path / "v.a.labels.csv"
    write_labels(p, Labels({0: _line(), 3: _line(100)}))

    def stamp():
        st = p.stat()
        return st.st_ino, st.st_mtime_ns

    before = stamp()
    s = LabelStore(p, (320, 240), lock=True)
    s.save()
    assert stamp() == before
    s.commit({4: _line()})
    s.commit({4: None})  # and undone: the same labels, but edited: written
    s.save()
    assert stamp() != before
    before = stamp()
    s.save()
    assert stamp() == before
    s.labels.decide(0, "a")  # a consensus decision, set directly
    s.save()
    assert stamp() != before and "decided" in p.read_text().splitlines()[0]
    s.close()


def test_a_video_opened_and_left_unlabeled_gets_no_label_file(tmp_path):
    """No file and nothing labeled (a video opened, looked at, left; or a point placed and
    undone): the save writes no file of a header alone, and leaves no journal. Once a frame
    is labeled the file is written, and reads back."""
    p = tmp_path / "v.a.labels.csv"
    s = LabelStore(p, SIZE, lock=True)
    s.save()
    s.commit({4: _line()})
    s.commit({4: None})
    s.save()
    s.close()
    assert not p.exists() and not journal_path(p).exists()
    s = LabelStore(p, SIZE, lock=True)
    s.commit({2: _line()})
    s.save()
    s.close()
    assert sorted(read_labels(p, SIZE).frames) == [2] and not journal_path(p).exists()
