"""A save that copies the unchanged frames' rows from the file as read (core/splice.py):
checked against writing the file whole, which it must equal byte for byte when the file was
ours, and against the reader, which must read it as the labels, whatever was changed."""

from __future__ import annotations

import hypothesis.strategies as st
from hypothesis import given, settings
from test_properties import frame_labels, labels_strategy

from tuilabel.core import store as store_mod
from tuilabel.core.labels import FrameLabel, Labels, PathLabel, format_labels, parse_labels
from tuilabel.core.splice import changed_frames, frame_spans, splice
from tuilabel.core.store import LabelStore

edits_strategy = st.dictionaries(
    st.integers(0, 10**6), st.none() | frame_labels, min_size=0, max_size=5
)


def _spliced(
    labels: Labels, edits: dict, decided: dict | None = None
) -> tuple[bytes | None, Labels]:
    raw = format_labels(labels).encode()
    read = parse_labels(raw.decode(), "old.csv", None)
    before, before_decided = dict(read.frames), dict(read.decided)
    read.update(edits, decided or {})
    spans = frame_spans(raw)
    assert spans is not None  # our own files can always be spliced
    changed = changed_frames(before, before_decided, read)
    return splice(raw, spans, read, changed, None), read


@settings(max_examples=150, deadline=None)
@given(labels_strategy, edits_strategy, st.data())
def test_a_spliced_file_is_the_file_written_whole(labels, edits, data):
    # Existing frames edited too, not only new ones.
    for f in list(labels.frames)[: data.draw(st.integers(0, 3))]:
        edits[f] = data.draw(st.none() | frame_labels)
    got, now = _spliced(labels, edits)
    whole = format_labels(now).encode()
    if got is None:  # only when the header must change (a width column comes or goes)
        assert whole.split(b"\n", 1)[0] != format_labels(labels).split("\n", 1)[0].encode()
        return
    assert got == whole


def test_decisions_changed_alone_are_spliced_in():
    labels = Labels({f: _frame(f) for f in range(30)}, with_decided=True)
    labels.decided.update({3: "a", 4: "b"})
    got, now = _spliced(labels, {}, {4: "edited", 10: "auto", 3: None})
    assert got == format_labels(now).encode()
    assert parse_labels(got.decode(), "x", None).decided == {4: "edited", 10: "auto"}


def _frame(f: int, dx: float = 0.0) -> FrameLabel:
    pts = tuple((100.0 + f + dx, 400.0 - 30 * i) for i in range(4))
    return FrameLabel((PathLabel(pts, (0, 1, 2, 3), "tracked"),))


def test_rows_nobody_changed_keep_their_bytes(tmp_path, monkeypatch):
    """A file written by another tool (numbers as it writes them, a team's column): the
    store's save after one edit rewrites that frame's rows and copies every other row."""
    monkeypatch.setattr(store_mod, "SPLICE_MIN_BYTES", 0)
    rows = ["frame,path,point,x,y,source,pid,note"]
    for f in range(50):
        for i in range(4):
            rows.append(f"{f},0,{i},{100 + f}.50,{400 - 30 * i}.00,tracked,{i},n{f}")
    path = tmp_path / "v.labels.csv"
    path.write_text("\n".join(rows) + "\n")
    store = LabelStore(path, lock=True)
    store.commit({20: _frame(20, 5.0), 60: _frame(60)})
    store.save()
    store.close()
    got = path.read_text().split("\n")
    assert got[0] == rows[0]
    old_20 = [r for r in rows[1:] if r.startswith("20,")]
    assert [r for r in got if r.startswith("20,")] != old_20
    assert [r for r in got if not r.startswith(("20,", "60,"))] == [
        r for r in rows if not r.startswith("20,")
    ] + [""]
    assert any(r.startswith("60,0,0,160,400,") for r in got)  # a new frame, at the end
    back = LabelStore(path).labels
    assert back.frames[20] == _frame(20, 5.0) and back.extra[(5, 0, 2)] == ("n5",)
    assert back.extra.get((20, 0, 1)) == ("n20",)  # the team's cell kept for the edited frame


def test_files_that_cannot_be_copied_by_lines_are_written_whole(tmp_path):
    head = "frame,path,point,x,y,source,pid\n"
    assert frame_spans(head.encode()) is not None
    for text in [
        head + "1,0,0,1,2,manual,0\r\n",  # CRLF
        head + '1,0,0,1,2,"manual",0\n',  # quotes
        head + "2,0,0,1,2,manual,0\n1,0,0,1,2,manual,0\n",  # frames not ascending
        head + "1,0,0,1,2,manual,0",  # no final newline
    ]:
        assert frame_spans(text.encode()) is None, text
