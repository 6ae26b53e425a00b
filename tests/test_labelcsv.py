"""The label file's fast path (a million rows in about a second): the same labels, the same
text and the same errors as the row-by-row reader and writer, on files big enough to take it."""

from __future__ import annotations

import numpy as np
import pytest

from tuilabel.core import labels as labels_mod
from tuilabel.core.errors import BadRowsError, LabelFileError
from tuilabel.core.labels import (
    FAST_MIN_FRAMES,
    FrameLabel,
    Labels,
    PathLabel,
    format_labels,
    format_slow,
    parse_labels,
    read_labels,
    write_labels,
)
from tuilabel.core.store import LabelStore

SIZE = (1280, 720)


def _big(n_frames: int = FAST_MIN_FRAMES + 500, seed: int = 0) -> Labels:
    rng = np.random.default_rng(seed)
    out = Labels()
    for f in range(0, 2 * n_frames, 2):  # every other frame: gaps too
        paths = []
        for p in range(1 + (f % 7 == 0)):  # now and then two paths
            n = int(rng.integers(1, 11))
            xy = np.stack([rng.uniform(-20, 1299, n), rng.uniform(-10, 729, n)], axis=1).round(3)
            width = None if f % 5 else round(float(rng.uniform(50, 400)), 3)
            ids = rng.permutation(40)[:n]
            src = ("manual", "tracked", "blended", "copied")[(f + p) % 4]
            paths.append(PathLabel.from_xy(xy, ids, src, width))
        if f % 11 == 0:
            paths.insert(0, None)  # path 0 ended here: path 1 keeps its number
        out.set(f, FrameLabel.placed(paths))
        if f % 3 == 0:
            out.decide(f, ("a", "b", "mean", "edited", "auto")[f % 5])
    return out


def _slow_parse(text, monkeypatch, size=SIZE, bad_rows=None):
    monkeypatch.setattr(labels_mod, "FAST_MIN_BYTES", 10**12)
    try:
        return parse_labels(text, "big.csv", size, bad_rows)
    finally:
        monkeypatch.undo()


def test_fast_path_writes_the_row_writers_text_and_reads_it_back_the_same(tmp_path, monkeypatch):
    labels = _big()
    text = format_labels(labels)
    assert len(text) > labels_mod.FAST_MIN_BYTES  # the fast path, both ways
    assert text == format_slow(labels)
    fast = parse_labels(text, "big.csv", SIZE)
    slow = _slow_parse(text, monkeypatch)
    assert fast.frames == slow.frames == labels.frames
    assert fast.decided == slow.decided == labels.decided and fast.with_decided
    write_labels(tmp_path / "big.labels.csv", labels)
    assert read_labels(tmp_path / "big.labels.csv", SIZE).frames == labels.frames


@pytest.mark.parametrize(
    "bad, why",
    [
        ("25000,0,0,1e3,5,manual,0", None),  # a number the fast path leaves to the reader: fine
        ("25000,0,0,12,5,manual", "6 fields, expected 7"),
        ("25000,0,0,12,5,manual,0,,", None),  # more fields than the header: read
        ("25000,0,0,12,nan,manual,0", "not a finite number"),
        ("25000,0,0,9000,5,manual,0", "outside the 1280x720 frame"),
        ("1e3,0,0,12,5,manual,0", "not a whole number"),
        ("25000,0,0,12,5,walked,0", "source"),
        ("25000,0,12,12,5,manual,0", "at most 10 points"),
    ],
)
def test_a_bad_row_in_a_big_file_gets_the_row_readers_error(bad, why, monkeypatch):
    labels = Labels({f: FrameLabel.single([(600.5, 700), (610, 400)]) for f in range(20_000)})
    lines = format_labels(labels).splitlines()
    lines.insert(5000, bad)
    text = "\n".join(lines) + "\n"
    if why is None:
        assert len(parse_labels(text, "big.csv", SIZE)) == 20_001  # frame 25000 too
        return
    with pytest.raises(BadRowsError) as fast:
        parse_labels(text, "big.csv", SIZE)
    with pytest.raises(BadRowsError) as slow:
        _slow_parse(text, monkeypatch)
    assert str(fast.value) == str(slow.value)
    assert "line 5001" in str(fast.value) and why in str(fast.value)


def test_store_refuses_to_write_a_big_file_with_a_point_the_reader_refuses(tmp_path):
    path = tmp_path / "big.labels.csv"
    labels = Labels({f: FrameLabel.single([(600.5, 700), (610, 400)]) for f in range(5000)})
    write_labels(path, labels)
    store = LabelStore(path, SIZE, lock=True)
    store.commit({4000: FrameLabel.single([(5000.0, 100.0)])})
    before = path.read_bytes()
    with pytest.raises(LabelFileError, match="frame 4000 path 0 point 0: .* outside"):
        store.save()
    assert path.read_bytes() == before
    store.close_journal()


# --------------------------------------------------------------------------- a team's columns

TEAM = (
    "frame,path,point,x,y,source,pid,occluded,Note\n"
    '0,0,0,600,700,manual,0,yes,"muddy, slippery"\n'
    "0,0,1,610,400,manual,1,,\n"
    "1,0,0,601,700,tracked,0,no,\n"
    '1,0,1,611,400,tracked,1,,"said ""stop"""\n'
)


def test_a_teams_columns_survive_the_labelers_save_in_their_order(tmp_path):
    path = tmp_path / "v.a.labels.csv"
    path.write_text(TEAM)
    store = LabelStore(path, SIZE, lock=True)
    # An edit: frame 1's first point moved, a point added on frame 0.
    lab = store.labels[1].paths[0]
    moved = PathLabel(((590.0, 700.0), lab.points[1]), lab.ids, "manual")
    store.commit({1: FrameLabel((moved,))})
    old = store.labels[0].paths[0]
    store.commit({0: FrameLabel((PathLabel(old.points + ((620.0, 300.0),), (0, 1, 2)),))})
    store.save()
    store.close()
    text = path.read_text()
    assert text.splitlines()[0] == "frame,path,point,x,y,source,pid,occluded,note"
    back = read_labels(path, SIZE)
    assert back.extra[(0, 0, 0)] == ("yes", "muddy, slippery")
    assert back.extra[(1, 0, 1)] == ("", 'said "stop"')
    assert back.extra[(1, 0, 0)] == ("no", "")  # the moved point keeps its flags
    assert (0, 0, 2) not in back.extra  # the new point has none
    assert text.splitlines()[3] == "0,0,2,620,300,manual,2,,"


def test_a_teams_columns_survive_tuilabel_track(tmp_path, noise_video):
    from tuilabel.cli import main

    labels = noise_video.with_name("drift.a.labels.csv")
    labels.write_text(
        "frame,path,point,x,y,source,pid,flag\n"
        "0,0,0,160,230,manual,0,keep me\n0,0,1,165,150,manual,1,\n0,0,2,170,90,manual,2,x\n"
    )
    assert main(["track", str(noise_video), "--labels", str(labels), "--frames", "5"]) == 0
    back = read_labels(labels)
    assert back.extra_columns == ("flag",) and len(back) == 6
    assert back.extra[(0, 0, 0)] == ("keep me",) and back.extra[(0, 0, 2)] == ("x",)
    assert all(back.extra.get((f, 0, 0)) is None for f in range(1, 6))


def test_a_big_file_with_a_teams_columns_reads_as_the_row_reader_reads_it(monkeypatch):
    lines = ["frame,path,point,x,y,source,pid,flag"]
    lines += [f"{f},0,{i},{600 + i}.5,{700 - 50 * i},tracked,{i},{'ok' if f % 3 else ''}"
              for f in range(20_000) for i in range(2)]  # fmt: skip
    text = "\n".join(lines) + "\n"
    fast = parse_labels(text, "big.csv", SIZE)
    slow = _slow_parse(text, monkeypatch)
    assert fast.extra_columns == slow.extra_columns == ("flag",)
    assert fast.extra == slow.extra and len(fast.extra) == 2 * sum(f % 3 > 0 for f in range(20_000))
    assert format_labels(fast) == text
