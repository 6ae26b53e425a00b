"""Properties of the readers: whatever the bytes, only our own one-line errors; whatever we
write, we read back. ``TUILABEL_FUZZ_EXAMPLES`` raises the example count (bench/fuzz.py)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tuilabel.core.errors import TuilabelError
from tuilabel.core.labels import (
    MAX_POINTS,
    FrameLabel,
    Labels,
    PathLabel,
    read_labels,
    write_labels,
)
from tuilabel.core.schema import ISSUES, SchemaRow, read_schema, write_schema
from tuilabel.core.store import LabelStore, journal_path, load_labels, scan_journal

EXAMPLES = int(os.environ.get("TUILABEL_FUZZ_EXAMPLES", "60"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
SIZE = (640, 360)

# --------------------------------------------------------------------------- strategies

coord_x = st.floats(-12, 651, allow_nan=False).map(lambda v: round(v, 3))
coord_y = st.floats(-7, 366, allow_nan=False).map(lambda v: round(v, 3))


@st.composite
def path_labels(draw) -> PathLabel:
    n = draw(st.integers(1, MAX_POINTS))
    pts = [(draw(coord_x), draw(coord_y)) for _ in range(n)]
    ids = draw(st.lists(st.integers(0, 10**6), min_size=n, max_size=n, unique=True))
    source = draw(st.sampled_from(("manual", "tracked", "blended", "copied")))
    width = draw(st.none() | st.floats(0, 5000).map(lambda v: round(v, 3)))
    return PathLabel(tuple(pts), tuple(ids), source, width)


frame_labels = st.lists(path_labels(), min_size=1, max_size=3).map(lambda ps: FrameLabel(tuple(ps)))
labels_strategy = st.dictionaries(st.integers(0, 10**6), frame_labels, max_size=6).map(Labels)
# Text made of what label files are made of, so the fuzz reaches past the header.
csv_alphabet = st.sampled_from(list("0123456789,.-+e\n\r\"' xyzframepathointsourcedmanul\x00\xff"))
label_text = st.one_of(
    st.text(csv_alphabet, max_size=300).map(lambda t: "frame,path,point,x,y,source,pid\n" + t),
    st.text(max_size=200),
)


def _same_labels(a: Labels, b: Labels, atol: float = 1e-9) -> bool:
    if sorted(a.frames) != sorted(b.frames):
        return False
    for f in a.frames:
        for pa, pb in zip(a[f].paths, b[f].paths, strict=True):
            if pa.ids != pb.ids or pa.width != pb.width:
                return False
            if not np.allclose(pa.xy, pb.xy, atol=atol, rtol=0):
                return False
            # A frame's source is its strongest; each path keeps its own.
            if pa.source != pb.source:
                return False
    return True


_TMP_ROOT = tempfile.TemporaryDirectory(prefix="tuilabel-prop-")  # removed at exit


def _tmp() -> Path:
    """A fresh folder per example, under one that is removed when the tests end."""
    return Path(tempfile.mkdtemp(dir=_TMP_ROOT.name))


# --------------------------------------------------------------------------- label files


@FUZZ
@given(st.one_of(label_text.map(lambda t: t.encode("utf-8", "surrogatepass")), st.binary()))
def test_label_reader_raises_only_our_errors(data):
    f = _tmp() / "x.labels.csv"
    f.write_bytes(data)
    try:
        labels = read_labels(f, SIZE)
    except TuilabelError as e:
        assert "\n" not in str(e) and str(f) in str(e)
        return
    write_labels(f, labels)  # whatever we accepted, we write and read back the same
    back = read_labels(f, SIZE)
    assert _same_labels(back, labels)
    assert back.extra_columns == labels.extra_columns
    live = {(fr, p, pid) for fr, lab in labels.frames.items() for p, path in enumerate(lab.paths)
            for pid in path.ids}  # fmt: skip
    assert back.extra == {k: v for k, v in labels.extra.items() if k in live}


@FUZZ
@given(labels_strategy)
def test_what_we_write_we_read_back(labels):
    f = _tmp() / "x.labels.csv"
    write_labels(f, labels)
    assert _same_labels(read_labels(f, SIZE), labels)


@FUZZ
@given(labels_strategy, st.sampled_from([1, 2, 3]))
def test_a_turned_file_reads_back_in_the_size_shown_and_turns_back(labels, turns):
    """tuilabel turn's labels: any file of the stored frames, turned, is one the reader
    takes at the size the video is shown, and turned the rest of the way round it is the
    file as it was."""
    from tuilabel.core.turn import turn_labels, turned_size

    shown = turned_size(SIZE, turns)
    f = _tmp() / "turned.labels.csv"
    turned = turn_labels(labels, turns, SIZE)
    write_labels(f, turned)
    assert _same_labels(read_labels(f, shown), turned, atol=1e-6)
    assert _same_labels(turn_labels(turned, 4 - turns, shown), labels, atol=1e-6)


# --------------------------------------------------------------------------- the journal


@FUZZ
@given(st.lists(st.dictionaries(st.integers(0, 50), st.none() | frame_labels, max_size=3),
                min_size=1, max_size=6), st.data())  # fmt: skip
def test_a_crash_anywhere_in_the_journal_keeps_a_prefix_of_the_edits(edits, data):
    f = _tmp() / "x.labels.csv"
    store = LabelStore(f, SIZE, lock=True)
    states = [store.labels.copy()]
    for e in edits:
        store.commit(e)
        states.append(store.labels.copy())
    store.close_journal()  # a crash
    raw = journal_path(f).read_bytes()
    cut = data.draw(st.integers(0, len(raw)))
    journal_path(f).write_bytes(raw[:cut])  # ... at any byte of the last write
    again = LabelStore(f, SIZE, lock=True)
    assert any(_same_labels(again.labels, s) for s in states)
    again.close()
    if f.exists():
        assert _same_labels(read_labels(f, SIZE), again.labels)  # folded: one we read


@FUZZ
@given(st.binary(max_size=400), st.text(max_size=200))
def test_any_journal_opens_and_leaves_a_readable_file(junk, text):
    f = _tmp() / "x.labels.csv"
    write_labels(f, Labels({1: FrameLabel.single([(10, 300), (20, 200)])}))
    journal_path(f).write_bytes(junk + b"\n" + text.encode("utf-8", "surrogatepass") + b"\n")
    scan_journal(journal_path(f).read_bytes(), SIZE)  # never raises
    store = LabelStore(f, SIZE, lock=True)
    store.close()
    assert 1 in read_labels(f, SIZE)  # journal lines never destroy what the file held


# --------------------------------------------------------------------------- schema


schema_rows = st.builds(
    SchemaRow,
    annotator=st.from_regex(r"[A-Za-z0-9][A-Za-z0-9._-]{0,10}", fullmatch=True),
    video=st.from_regex(r"[A-Za-z0-9][A-Za-z0-9 ._,-]{0,15}", fullmatch=True),
    frames=st.integers(0, 10**6),
    labeled_frames=st.integers(0, 10**6),
    keyframes=st.integers(0, 10**5),
    active_seconds=st.integers(0, 10**7).map(lambda v: v / 10),
    issues=st.lists(st.sampled_from(list(ISSUES)), unique=True).map(
        lambda xs: tuple(k for k in ISSUES if k in xs)
    ),
    notes=st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=30).map(str.strip),
    keys=st.none() | st.integers(0, 10**9),
)


@FUZZ
@given(st.lists(schema_rows, max_size=5, unique_by=lambda r: r.key))
def test_schema_round_trip(rows):
    f = _tmp() / "schema.csv"
    write_schema(f, rows)
    assert read_schema(f) == rows


@FUZZ
@given(st.one_of(st.binary(max_size=300), label_text.map(lambda t: t.encode("utf-8", "replace"))))
def test_schema_reader_raises_only_our_errors(data):
    f = _tmp() / "schema.csv"
    f.write_bytes(b"annotator,video,frames,labeled_frames,keyframes,active_seconds\n" + data)
    try:
        rows = read_schema(f)
    except TuilabelError as e:
        assert "\n" not in str(e)
        return
    write_schema(f, rows)
    assert read_schema(f) == rows


# --------------------------------------------------------------------------- config


toml_values = st.one_of(
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=10),
)


@FUZZ
@given(st.dictionaries(st.sampled_from(["track_frames", "skip_frames", "idle_seconds", "blend",
                                        "max_width", "width_step", "truecolor", "other"]),
                       toml_values, max_size=4))  # fmt: skip
def test_config_settings_are_checked_or_refused_in_one_line(settings_):
    from tuilabel.tui.keymap import load_config
    from tuilabel.tui.session import Settings

    def toml(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if v != v else ("inf" if v > 0 else "-inf") if abs(v) == float("inf") \
                else repr(v)  # fmt: skip
        if isinstance(v, str):
            return '"' + v.encode("unicode_escape").decode().replace('"', '\\"') + '"'
        return str(v)

    f = _tmp() / "c.toml"
    f.write_text("[settings]\n" + "".join(f"{k} = {toml(v)}\n" for k, v in settings_.items()))
    try:
        cfg = load_config(f)
    except TuilabelError as e:
        assert "\n" not in str(e)
        return
    s = Settings()
    for k, v in cfg.settings.items():
        setattr(s, k, v)
    assert s.track_frames >= 1 and s.skip_frames >= 1 and s.idle_seconds > 0
    assert s.max_width is None or 10 <= s.max_width <= 100_000


# --------------------------------------------------------------------------- labeling sequences

SEQ_SIZE = (160, 120)
SEQ_FRAMES = 14


def _moving_texture(seed: int, dx: float, dy: float, zoom: float) -> list[np.ndarray]:
    """Smooth random texture moved by a random affine motion per frame."""
    import cv2

    rng = np.random.default_rng(seed)
    w, h = SEQ_SIZE
    big = cv2.GaussianBlur((rng.random((3 * h, 3 * w)) * 255).astype(np.uint8), (0, 0), 1.5)
    out = []
    for k in range(SEQ_FRAMES):
        s = 1 + zoom * k
        m = np.float32([[s, 0, -w * s + dx * k], [0, s, -h * s + dy * k]])
        out.append(cv2.cvtColor(cv2.warpAffine(big, m, (w, h)), cv2.COLOR_GRAY2BGR))
    return out


inside_x = st.floats(0, SEQ_SIZE[0] - 1, allow_nan=False)
inside_y = st.floats(0, SEQ_SIZE[1] - 1, allow_nan=False)
operations = st.one_of(
    st.tuples(st.just("add"), inside_x, inside_y, st.floats(0, 20)),  # reach: the bottom row
    st.tuples(st.just("extend")),
    st.tuples(st.just("insert")),
    st.tuples(st.just("grab"), st.sampled_from([1, -1])),
    st.tuples(st.just("move"), st.floats(-40, 40), st.floats(-40, 40)),
    st.tuples(st.just("delete")),
    st.tuples(st.just("copy")),
    st.tuples(st.just("goto"), st.integers(0, SEQ_FRAMES - 1)),
    st.tuples(st.just("track")),
    st.tuples(st.just("undo")),
    st.tuples(st.just("redo")),
    st.tuples(st.just("new_path"), inside_x, inside_y, st.floats(0, 20)),  # distant ones too
    st.tuples(st.just("switch_path"), st.sampled_from([1, -1])),
    st.tuples(st.just("delete_path")),
    st.tuples(st.just("width"), st.sampled_from([1, -1])),
    st.tuples(st.just("shift"), st.floats(-400, 400)),  # '{' '}', past the sides too
    # the mouse: a click (grab or add), a drag, anywhere (off the frame too)
    st.tuples(st.just("click"), st.floats(-50, 210), st.floats(-50, 170), st.floats(1, 30)),
    st.tuples(st.just("drag"), st.floats(-50, 210), st.floats(-50, 170), st.floats(0, 30)),
)


@FUZZ
@given(
    ops=st.lists(operations, min_size=1, max_size=30),
    motion=st.tuples(st.floats(-9, 9), st.floats(-9, 9), st.floats(-0.01, 0.03), st.integers(0, 3)),
    tracker=st.sampled_from(["robust", "points", "thesis"]),
)
def test_any_labeling_sequence_leaves_files_our_reader_reads(ops, motion, tracker):
    """Edits, tracks (any tracker, any motion: off the sides, over the bottom, into the
    distance), blends on leaving an edited keyframe, undo/redo: after each step the journal
    replays, and at the end the saved label file reads back (inside the frame, in full), or,
    where nothing is labeled, no file was made."""
    from tuilabel.core.frames import ArrayFrames
    from tuilabel.core.lk import TrackConfig
    from tuilabel.core.track import backward_blend, propagate
    from tuilabel.tui.session import Session, Settings

    dx, dy, zoom, seed = motion
    config = {
        "robust": TrackConfig.robust(),
        "points": TrackConfig(),
        "thesis": TrackConfig.thesis(),
    }[tracker]
    folder = _tmp()
    path = folder / "v.a.labels.csv"
    store = LabelStore(path, SEQ_SIZE)
    store.lock()
    src = ArrayFrames(_moving_texture(seed, dx, dy, zoom))
    s = Session(src, store, "a", "v.mp4", folder / "schema.csv", Settings(track_frames=6), config)

    def blend_if_due() -> None:
        k = s.take_blend()
        if k is not None:
            s.apply_blend(backward_blend(src, s.labels, k, s.config, s.geom))

    try:
        for op in ops:
            name, *args = op
            if name == "add":
                s.cursor = np.array(args[:2], float)
                s.add_point(reach=args[2])
            elif name == "move":
                s.move(*args)
            elif name == "new_path":
                s.cursor = np.array(args[:2], float)
                s.new_path(reach=args[2])
            elif name == "width":
                s.change_width(*args)
            elif name == "click":
                s.click(args[:2], reach=args[2])
            elif name == "drag":
                s.drag(args[:2], reach=args[2])
            elif name == "goto":
                blend_if_due()
                s.goto(args[0])
            elif name == "track":
                blend_if_due()
                req = s.track_request()
                if req is not None:
                    run = propagate(
                        src, req.start, req.label, req.n_frames, s.config, s.geom,
                        stop_at=req.stop_at, velocity=req.velocity,
                    )  # fmt: skip
                    s.apply_track(run)
            else:
                getattr(s, {"extend": "extend_point", "insert": "insert_point", "grab": "grab",
                            "delete": "delete_point", "copy": "copy_previous", "undo": "undo",
                            "redo": "redo", "switch_path": "switch_path",
                            "delete_path": "delete_path",
                            "shift": "shift_line"}[name])(*args)  # fmt: skip
            # The journal, replayed as a crash would leave it, reads back into what we hold.
            replayed, _ = load_labels(path, SEQ_SIZE)
            assert _same_labels(replayed, s.labels, atol=6e-4)
        blend_if_due()
        s.save()
        if not len(s.labels):  # nothing labeled in a new file: none written, none read
            assert not path.exists()
        else:  # (the file holds coordinates to 1/1000 px)
            assert _same_labels(read_labels(path, SEQ_SIZE), s.labels, atol=6e-4)
    finally:
        store.close()


# --------------------------------------------------------------------------- CVAT round trip


@FUZZ
@given(labels_strategy)
def test_cvat_export_reads_back_as_the_same_labels(labels):
    """Any label file, exported as CVAT for video 1.1 and imported again, is the same labels
    (points to the file's 1/1000 px, ids, sources, widths, frames)."""
    from tuilabel.tools.formats import cvat_video_xml, read_cvat

    n = max(labels.frames, default=0) + 1
    f = _tmp() / "v.xml"
    f.write_text(cvat_video_xml(labels, "v", n, SIZE))
    back = read_cvat(f, n, SIZE).labels
    assert _same_labels(back, labels, atol=6e-4)


# --------------------------------------------------------------------------- the fast path


def _header(text: str) -> list[str]:
    """The header as the reader takes it (its first row, universal newlines)."""
    from tuilabel.core.labels import csv_rows

    try:
        first = next(csv_rows(text, "x.csv"), (1, []))[1]
    except TuilabelError:
        return []
    return [h.strip().lower() for h in first]


MUTATIONS = st.sampled_from(
    ["none", "cell", "drop_field", "extra_field", "dup_line", "spaces", "crlf", "blank",
     "decided", "bad_decided", "width", "empty_pid", "plus", "big_frame", "team_column"]
)  # fmt: skip
TOKENS = st.sampled_from(["", " ", "x", "-1", "1e3", "nan", "inf", "3.5", "+2", "10",
                          "99999999999999", "MANUAL", " tracked ", "copied", "auto", "0x10",
                          "1_0", "-0"])  # fmt: skip


@st.composite
def label_files(draw) -> str:
    """A label file we wrote, then perhaps one thing done to it (as people and tools do)."""
    from tuilabel.core.labels import format_slow

    labels = draw(labels_strategy)
    text = format_slow(labels)
    lines = text.rstrip("\n").split("\n")
    what = draw(MUTATIONS)
    i = draw(st.integers(1, max(1, len(lines) - 1))) if len(lines) > 1 else 0
    if what == "cell" and i:
        cells = lines[i].split(",")
        cells[draw(st.integers(0, len(cells) - 1))] = draw(TOKENS)
        lines[i] = ",".join(cells)
    elif what == "drop_field" and i:
        lines[i] = lines[i].rsplit(",", 1)[0]
    elif what == "extra_field" and i:
        lines[i] += ",7"
    elif what == "dup_line" and i:
        lines.insert(i, lines[i])
    elif what == "spaces" and i:
        lines[i] = lines[i].replace(",", " , ", 1)
    elif what == "crlf":
        return "\r\n".join(lines) + "\r\n"
    elif what == "blank" and i:
        lines.insert(i, draw(st.sampled_from(["", ",,,,,,", "  "])))
    elif what in ("decided", "bad_decided"):
        lines[0] += ",decided"
        for k in range(1, len(lines)):
            frame = lines[k].split(",")[0]
            how = ["a", "b", "mean", "", "auto"][hash(frame) % 5]
            if what == "bad_decided" and k == i:
                how = draw(st.sampled_from(["maybe", "A", "b", "edited"]))
            lines[k] += "," + how
    elif what == "width" and "width" not in lines[0]:
        lines[0] += ",width"
        lines[1:] = [
            ln + "," + draw(st.sampled_from(["", "100", "-3", "x", "0"])) for ln in lines[1:]
        ]
    elif what == "empty_pid" and i:
        cells = lines[i].split(",")
        cells[6] = ""
        lines[i] = ",".join(cells)
    elif what == "plus" and i:
        lines[i] = "+" + lines[i]
    elif what == "big_frame" and i:
        lines[i] = "2147483647" + lines[i][lines[i].index(",") :]
    elif what == "team_column":
        lines[0] += ",note,Checked"
        lines[1:] = [ln + "," + draw(st.sampled_from(["ok", "", "x y", '"a,b"'])) + ",1"
                     for ln in lines[1:]]  # fmt: skip
    return "\n".join(lines) + "\n"


@FUZZ
@given(st.one_of(label_files(), label_text))
def test_fast_reader_reads_exactly_what_the_row_reader_reads(text):
    """Where the fast path answers, its labels are the row-by-row reader's, to the bit; it
    never accepts a file the row-by-row reader refuses (that one names the bad lines)."""
    from tuilabel.core.labelcsv import read_fast
    from tuilabel.core.labels import parse_labels

    if "\x00" in text:
        return
    try:
        slow = parse_labels(text, "x.csv", SIZE)  # small: the row-by-row reader
    except TuilabelError:
        slow = None
    header = _header(text) if text.strip() else []
    if not header or not {"frame", "path", "point", "x", "y"} <= set(header):
        return
    fast = read_fast(text, header, SIZE)
    if fast is None:
        return
    assert slow is not None, "the fast path accepted a file the reader refuses"
    assert fast.frames == slow.frames
    assert fast.decided == slow.decided and fast.with_decided == slow.with_decided
    assert fast.extra_columns == slow.extra_columns and fast.extra == slow.extra


half = st.integers(-10_000, 600_000).map(lambda k: k / 1000 + 0.0005)  # printf's edge
any_x = st.one_of(coord_x, st.floats(-12, 651, allow_nan=False), half.filter(lambda v: v < 651))


@st.composite
def raw_labels(draw) -> Labels:
    out = Labels()
    for f in draw(st.lists(st.integers(0, 10**6), max_size=6, unique=True)):
        paths = []
        for _ in range(draw(st.integers(1, 3))):
            n = draw(st.integers(0, 4))
            pts = tuple((draw(any_x), draw(coord_y)) for _ in range(n))
            w = draw(st.none() | st.floats(0, 5000))
            paths.append(
                PathLabel(pts, tuple(range(n)), draw(st.sampled_from(("manual", "tracked"))), w)
            )
        lab = FrameLabel.placed(paths)
        if lab is not None:
            out.set(f, lab)
            if draw(st.booleans()):
                out.decide(f, draw(st.sampled_from(("a", "b", "mean", "edited", "auto"))))
    return out


@FUZZ
@given(raw_labels())
def test_fast_writer_writes_the_row_writers_text(labels):
    from tuilabel.core.labelcsv import format_fast
    from tuilabel.core.labels import format_slow

    assert format_fast(labels) == format_slow(labels)
