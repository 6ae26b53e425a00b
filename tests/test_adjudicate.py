"""Adjudication: the mean line, worst-first order, the consensus file and its ``decided``
column, the adjudicator's keys (Pilot), and ``agree --worst``."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import noise_frames
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tui_helpers import SAMPLE, listed, wait_idle

from tuilabel.cli import main
from tuilabel.core.agreement import shapely_areas
from tuilabel.core.consensus import (
    consensus_start,
    fit_line,
    frame_ious,
    mean_frame,
    mean_path,
    simplify_line,
)
from tuilabel.core.errors import BadRowsError
from tuilabel.core.frames import ArrayFrames
from tuilabel.core.geometry import PathShape, project_to_polyline
from tuilabel.core.labels import (
    FrameLabel,
    Labels,
    PathLabel,
    format_labels,
    parse_labels,
    read_labels,
    write_labels,
)
from tuilabel.core.schema import read_schema
from tuilabel.core.store import LabelStore, journal_path, load_labels
from tuilabel.tui.adjudication import AdjudicationScreen, AdjudicationSession, AdjudicatorApp
from tuilabel.tui.session import Settings

SIZE_WH = (320, 240)


def _path(points, source="manual", ids=None):
    return PathLabel.from_xy(points, ids, source)


# --------------------------------------------------------------------------- the mean line


def test_mean_path_matches_points_by_arc_length_hand_worked():
    # A: two points; B: three, its middle one halfway along. B gives the fractions
    # (0, 0.5, 1); A at those is (0,100), (0,50), (0,0); halfway: x = 5.
    a = _path([(0, 100), (0, 0)])
    b = _path([(10, 100), (10, 60), (10, 0)], ids=(4, 5, 6))
    m = mean_path(a, b)
    # B's middle point is at fraction 0.4 of its length (40 of 100 px): A there is y = 60.
    assert m.points == ((5.0, 100.0), (5.0, 60.0), (5.0, 0.0))
    assert m.source == "manual" and len(set(m.ids)) == 3
    assert mean_path(a, b.with_source("tracked")).source == "blended"


def test_mean_path_is_symmetric_in_its_points():
    a = _path([(100, 230), (120, 150), (150, 90)])
    b = _path([(110, 230), (126, 140), (160, 80)])
    assert mean_path(a, b).xy == pytest.approx(mean_path(b, a).xy)
    # Points of as many fractions: near the line through the points' midpoints.
    near = project_to_polyline(mean_path(a, b).xy, (a.xy + b.xy) / 2).distance
    assert near.max() < 3


def test_mean_path_keeps_both_lines_bends():
    # A bends at (50, 50), B at (60, 40), at other fractions of their lengths: a mean at
    # A's fractions alone would cut B's bend (and the other way round).
    a = _path([(0, 100), (50, 50), (50, 0)])
    b = _path([(10, 100), (10, 90), (60, 40), (60, 0)])
    m = mean_path(a, b).xy
    assert len(m) == 5 and m[0] == pytest.approx((5, 100)) and m[-1] == pytest.approx((55, 0))
    many = _path([(x, 100 - 5 * x) for x in range(10)])
    other = _path([(x + 3, 100 - 5 * x - 2) for x in range(10)])
    assert len(mean_path(many, other)) <= 10


def test_simplify_line_keeps_the_farthest_points_first():
    line = np.array([(0, 0), (1, 0.01), (2, 0), (3, 5), (4, 0)], float)
    assert simplify_line(line, 3).tolist() == [[0, 0], [3, 5], [4, 0]]
    assert simplify_line(line, 2).tolist() == [[0, 0], [4, 0]]


def test_fit_line_straddles_a_bend_instead_of_cutting_it():
    # A quarter circle of 40 points, fitted with 4: the chords of points on the arc lie
    # inside it (every spot of the arc on one side); the fit's cross it (smaller error).
    ang = np.linspace(0, np.pi / 2, 40)
    arc = np.stack([100 * np.cos(ang), 100 * np.sin(ang)], axis=1)
    fit = fit_line(arc, 4)
    assert len(fit) == 4 and fit[0] == pytest.approx(arc[0]) and fit[-1] == pytest.approx(arc[-1])
    on_arc = simplify_line(arc, 4)
    r_fit = np.hypot(*fit[1:-1].T)
    assert np.all(r_fit > 100)  # inner points pushed outside the circle
    far = project_to_polyline(arc, fit).distance.max()
    assert far < project_to_polyline(arc, on_arc).distance.max()


def test_mean_frame_pairs_paths_by_overlap_and_keeps_lone_ones():
    shape = PathShape.for_size(SIZE_WH)
    left = _path([(60, 239), (70, 120)])
    right = _path([(260, 239), (250, 120)])
    a = FrameLabel((left, right))
    b = FrameLabel((right.with_source("tracked"),))  # B drew only the right-hand path
    m = mean_frame(a, b, shape)
    assert m.paths[0] == left  # A's lone path, as it is
    assert m.paths[1].xy == pytest.approx(right.xy) and m.paths[1].source == "blended"
    assert mean_frame(None, b, shape) == b and mean_frame(a, None, shape) == a
    assert mean_frame(None, None, shape) is None


def test_frame_ious_match_exact_polygon_areas():
    shape = PathShape.for_size(SIZE_WH)
    la, lb = Labels(), Labels()
    rng = np.random.default_rng(3)
    for f in range(6):
        x = rng.uniform(80, 240, 2)
        la.set(f, FrameLabel.single([(x[0], 239), (x[0] + 10, 100)]))
        lb.set(f, FrameLabel.single([(x[1], 239), (x[1] - 10, 110)]))
    lb.set(6, FrameLabel.single([(100, 239), (120, 120)]))  # B only: 0
    ious = frame_ious(la, lb, shape)
    assert sorted(ious) == list(range(7)) and ious[6] == 0.0
    for f in range(6):
        aa, ab, inter = shapely_areas([la[f].paths[0].xy], [lb[f].paths[0].xy], shape)
        assert ious[f] == pytest.approx(inter / (aa + ab - inter), abs=1e-6)


def test_consensus_start_covers_every_frame_and_decides_by_threshold():
    shape = PathShape.for_size(SIZE_WH)
    la, lb, out = Labels(), Labels(), Labels()
    same = FrameLabel.single([(160, 239), (160, 100)])
    la.set(0, same)
    lb.set(0, same)  # IoU 1
    la.set(1, same)
    lb.set(1, FrameLabel.single([(60, 239), (60, 100)]))  # far apart
    la.set(2, same)  # A only
    ious = frame_ious(la, lb, shape)
    edits, decided = consensus_start(la, lb, out, ious, 0.9, shape)
    assert sorted(edits) == [0, 1, 2]
    assert decided == {0: "auto", 1: None, 2: None}
    out.update(edits, decided)
    # Resumed with a stricter threshold: frame 0's auto decision is taken back; a
    # person's decision stays whatever the threshold.
    out.decide(1, "b")
    edits, decided = consensus_start(la, lb, out, ious, 1.01, shape)
    assert edits == {} and decided == {0: None}


# --------------------------------------------------------------------------- the file


def _consensus() -> Labels:
    labels = Labels()
    labels.set(0, FrameLabel.single([(10, 200), (20, 100)]))
    labels.set(1, FrameLabel((_path([(10, 200)]), _path([(200, 200), (210, 90)]))))
    labels.set(2, FrameLabel.single([(30, 200)]))
    labels.decide(0, "a")
    labels.decide(1, "edited")
    return labels  # frame 2 undecided


def test_decided_column_reads_back_and_old_files_have_none():
    labels = _consensus()
    text = format_labels(labels)
    assert text.splitlines()[0].endswith(",decided")
    back = parse_labels(text, "c.csv", SIZE_WH)
    assert back.decided == {0: "a", 1: "edited"} and back.with_decided
    assert format_labels(back) == text
    plain = Labels({0: labels[0]})
    assert "decided" not in format_labels(plain)
    assert not parse_labels(format_labels(plain), "p.csv", SIZE_WH).with_decided


def test_bad_decided_values_are_refused_with_their_line():
    text = format_labels(_consensus())
    lines = text.splitlines()
    bad = lines[:]
    bad[1] = bad[1].rsplit(",", 1)[0] + ",maybe"
    with pytest.raises(BadRowsError, match=r"c.csv: 1 bad row\(s\): line 2: decided 'maybe'"):
        parse_labels("\n".join(bad) + "\n", "c.csv", SIZE_WH)
    split = lines[:]
    split[2] = split[2].rsplit(",", 1)[0] + ",b"  # frame 0's second row says b, its first a
    with pytest.raises(BadRowsError, match=r"line 3: decided 'b' but line 2 \(frame 0\) says"):
        parse_labels("\n".join(split) + "\n", "c.csv", SIZE_WH)


def test_decisions_are_journaled_replayed_and_undone_with_the_frame(tmp_path):
    p = tmp_path / "c.labels.csv"
    write_labels(p, _consensus())
    store = LabelStore(p, SIZE_WH, lock=True)
    store.commit({2: FrameLabel.single([(40, 200)])}, {2: "b", 0: None})
    store.close_journal()  # a crash: the journal is all there is
    back, _ = load_labels(p, SIZE_WH)
    assert back.decided == {1: "edited", 2: "b"} and back[2].paths[0].points == ((40.0, 200.0),)
    store = LabelStore(p, SIZE_WH, lock=True)  # folds the journal into the file
    assert read_labels(p, SIZE_WH).decided == {1: "edited", 2: "b"}
    store.close()


def test_a_huge_commit_is_journaled_in_lines_the_reader_takes(tmp_path):
    p = tmp_path / "c.labels.csv"
    store = LabelStore(p, (1280, 720), lock=True)
    line = FrameLabel.single([(600.125 + i, 719 - 60 * i) for i in range(10)])
    edits = {f: line for f in range(20_000)}
    store.commit(edits, {f: "auto" for f in range(20_000)})
    assert len(journal_path(p).read_bytes().splitlines()) > 3
    store.close_journal()
    back, notes = load_labels(p, (1280, 720))
    assert len(back) == 20_000 and len(back.decided) == 20_000
    assert not [n for n in notes if "skipped" in n]


# --------------------------------------------------------------------------- the session


def _labels(seed: int, n: int, jitter: float) -> Labels:
    rng = np.random.default_rng(seed)
    out = Labels()
    for f in range(n):
        x = 160 + 40 * np.sin(f / 5) + rng.normal(0, jitter)
        out.set(f, FrameLabel.single([(x, 239), (x + 5, 170), (x + 15, 110)]))
    return out


def _session(tmp_path, a: Labels, b: Labels, below=0.9, name="c.labels.csv"):
    src = ArrayFrames(noise_frames(30, size_wh=SIZE_WH))
    store = LabelStore(tmp_path / name, SIZE_WH, lock=True)
    return AdjudicationSession(
        src, store, "carol.adjudication", "v.mp4", tmp_path / "schema.csv",
        Settings(blend=False), a=a, b=b, below=below,
    )  # fmt: skip


def test_session_visits_worst_first_and_takes_each_choice(tmp_path):
    a, b = _labels(0, 30, 1.0), _labels(1, 30, 1.0)
    b.set(7, FrameLabel.single([(40, 239), (45, 120)]))  # far from A: the worst frame
    s = _session(tmp_path, a, b, below=0.95)
    order = [f for f in s.order if f not in s.labels.decided]
    assert s.frame == 7 == order[0]
    assert s.take("b") and s.labels[7] == b[7] and s.labels.decided[7] == "b"
    f = s.next_worst(1)
    assert f == order[1]
    s.goto(f)
    assert s.take("a") and s.labels[f] == a[f]
    assert s.take("mean") and s.labels.decided[f] == "mean"
    s.cursor = np.array([100.0, 60.0])
    assert s.add_point() and s.labels.decided[f] == "edited"
    s.undo()
    assert s.labels.decided[f] == "mean"
    s.undo()
    s.undo()  # back to the undecided mean
    assert f not in s.labels.decided and s.labels[f] == mean_frame(a[f], b[f], s.shape)
    assert s.left() == len(order) - 1
    s.save()
    back = read_labels(tmp_path / "c.labels.csv", SIZE_WH)
    assert set(back.frames) == set(range(30)) and back.decided[7] == "b"
    s.store.close()


def test_taking_a_side_that_has_no_path_is_refused(tmp_path):
    a, b = _labels(0, 10, 0.5), _labels(1, 10, 0.5)
    b.set(3, None)
    s = _session(tmp_path, a, b)
    s.goto(3)
    assert not s.take("b") and "has no path on frame 3" in s.last_message
    assert s.take("mean") and s.labels[3] == a[3]
    s.store.close()


def test_tracking_in_a_consensus_stops_before_a_persons_decision(tmp_path):
    a, b = _labels(0, 30, 0.5), _labels(1, 30, 0.5)
    s = _session(tmp_path, a, b, below=0.0)  # every frame auto
    s.goto(12)
    s.take("b")
    s.goto(5)
    req = s.track_request()
    assert 12 in req.stop_at
    s.store.close()


ACTIONS = st.lists(
    st.one_of(
        st.tuples(st.just("take"), st.sampled_from(["a", "b", "mean"])),
        st.tuples(st.just("goto"), st.integers(0, 14)),
        st.tuples(st.just("worst"), st.sampled_from([1, -1])),
        st.tuples(st.just("point"), st.integers(0, 319)),
        st.tuples(st.just("delete"), st.just(0)),
        st.tuples(st.just("undo"), st.just(0)),
        st.tuples(st.just("redo"), st.just(0)),
        st.tuples(st.just("reopen"), st.just(0)),
    ),
    max_size=25,
)


def _frames(draw_seed: int, n: int, missing: set[int]) -> Labels:
    out = _labels(draw_seed, n, 8.0)
    for f in missing:
        out.set(f, None)
    return out


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    seeds=st.tuples(st.integers(0, 5), st.integers(0, 5)),
    only_a=st.sets(st.integers(0, 14), max_size=4),
    only_b=st.sets(st.integers(0, 14), max_size=4),
    below=st.sampled_from([0.0, 0.5, 0.9, 1.0]),
    actions=ACTIONS,
)
def test_consensus_always_reads_back_and_covers_every_labeled_frame(
    tmp_path_factory, seeds, only_a, only_b, below, actions
):
    """Whatever the adjudicator does, OUT (saved, or left as file + journal by a crash)
    is read by our reader and covers every frame A or B labeled (a side's frames gone: only
    the other labeled them)."""
    tmp = tmp_path_factory.mktemp("adj")
    a = _frames(seeds[0], 15, only_b - only_a)
    b = _frames(seeds[1] + 10, 15, only_a - only_b)
    labeled = set(a.frames) | set(b.frames)
    s = _session(tmp, a, b, below)
    for what, arg in actions:
        if what == "take":
            s.take(arg)
        elif what == "goto":
            s.goto(arg)
        elif what == "worst":
            f = s.next_worst(arg)
            if f is not None:
                s.goto(f)
        elif what == "point":
            s.cursor = np.array([float(arg), 150.0])
            s.add_point()
        elif what == "delete":
            s.delete_point()
        elif what == "undo":
            s.undo()
        elif what == "redo":
            s.redo()
        elif what == "reopen":  # a crash, then the adjudicator opens it again
            s.store.close_journal()
            s = _session(tmp, a, b, below)
        crashed, _ = load_labels(tmp / "c.labels.csv", SIZE_WH)
        assert format_labels(crashed) == format_labels(s.labels)  # the same file, to 1/1000 px
    s.save()
    s.store.close()
    out = read_labels(tmp / "c.labels.csv", SIZE_WH)
    covered = set(out.frames)
    # Deleting every point of a frame is the one way to leave it: a file cannot hold a
    # frame decided empty; reopening puts the mean back.
    emptied = labeled - covered
    assert all(f not in out.decided for f in emptied)
    reopened = _session(tmp, a, b, below)
    assert set(reopened.labels.frames) >= labeled
    assert set(read_labels(tmp / "c.labels.csv", SIZE_WH).frames) >= labeled
    assert all(how in ("a", "b", "mean", "edited", "auto") for how in out.decided.values())
    reopened.store.close()


# --------------------------------------------------------------------------- the app


@pytest.fixture
def trail(tmp_path) -> Path:
    for name in ("trail.mp4", "trail.alice.labels.csv", "trail.bob.labels.csv"):
        shutil.copy(SAMPLE / name, tmp_path / name)
    return tmp_path


def _app(folder: Path, below: float = 0.9) -> AdjudicatorApp:
    return AdjudicatorApp(
        folder / "trail.mp4",
        folder / "trail.alice.labels.csv",
        folder / "trail.bob.labels.csv",
        None,
        "carol",
        below,
    )


async def test_adjudication_opens_on_the_worst_frame_not_where_a_labeling_stopped(trail):
    """The labeler opens a video labeled in part where its labeling stopped; a consensus of
    two files that label the first half only is a video labeled in part too, but the
    adjudicator opens on the worst frame still to decide, and says nothing of a stop."""
    from tuilabel.core.labels import Labels, write_labels

    for who in ("alice", "bob"):
        f = trail / f"trail.{who}.labels.csv"
        lab = read_labels(f)
        write_labels(f, Labels({i: lab[i] for i in lab.frames if i < 60}))
    for _ in range(2):  # begun, and opened again on the consensus file it wrote
        app = _app(trail, below=0.8)
        async with app.run_test(size=(160, 50)) as pilot:
            s = app.session
            assert max(s.labels.frames) == 59 and s.frame == s.pending()[0]
            assert "last labeled before the first unlabeled" not in s.last_message
            await pilot.press("q")
            await pilot.pause()
    assert (trail / "trail.consensus.labels.csv").exists()


async def test_adjudicator_keys_worst_first_choose_edit_undo_quit_and_resume(trail):
    alice = read_labels(trail / "trail.alice.labels.csv")
    bob = read_labels(trail / "trail.bob.labels.csv")
    out = trail / "trail.consensus.labels.csv"
    app = _app(trail, below=0.8)
    async with app.run_test(size=(160, 50)) as pilot:
        screen = app.screen
        assert isinstance(screen, AdjudicationScreen)
        s = app.session
        worst = s.order[0]
        assert s.frame == worst and s.ious[worst] == min(s.ious.values())
        await pilot.press("1")
        assert s.labels[worst] == alice[worst] and s.labels.decided[worst] == "a"
        await pilot.press("n")
        second = s.frame
        assert s.ious[second] >= s.ious[worst] and second not in s.labels.decided
        await pilot.press("2")
        assert s.labels[second] == bob[second]
        await pilot.press("n", "3")
        third = s.frame
        assert s.labels.decided[third] == "mean"
        await pilot.press("n", "right_curly_bracket")  # an edit: the undecided mean shifted
        fourth = s.frame
        assert s.labels.decided[fourth] == "edited" and s.labels[fourth].source == "manual"
        await pilot.press("u")
        assert fourth not in s.labels.decided
        await pilot.press("t")  # tracking from the fourth frame, as the labeler does
        await wait_idle(pilot, screen)
        assert "IoU" in str(screen.query_one("#status").render())
        await pilot.press("q")
        await pilot.pause()
    back = read_labels(out)
    assert back.decided[worst] == "a" and back.decided[second] == "b"
    assert set(back.frames) >= set(alice.frames) | set(bob.frames)
    auto = {f for f, how in back.decided.items() if how == "auto"}
    assert auto == {f for f, v in s.ious.items() if v >= 0.8} - set(
        f for f, how in back.decided.items() if how != "auto"
    )
    rows = read_schema(trail / "schema.csv")
    row = next(r for r in rows if r.annotator == "carol.adjudication")
    assert row.keys is not None and row.keys >= 8
    # Reopened: resumed where it was, on the worst frame still undecided.
    app = _app(trail, below=0.8)
    async with app.run_test(size=(160, 50)) as pilot:
        s = app.session
        assert s.labels.decided[worst] == "a"
        assert s.frame == next(f for f in s.order if f not in s.labels.decided)
        await pilot.press("q")
        await pilot.pause()


def test_adjudicate_refuses_an_out_that_is_a_or_b_and_missing_inputs(trail, capsys):
    args = ["adjudicate", str(trail / "trail.mp4"), str(trail / "trail.alice.labels.csv")]
    assert main([*args, str(trail / "nope.csv")]) == 2
    assert "nope.csv: no such label file" in capsys.readouterr().err
    b = str(trail / "trail.bob.labels.csv")
    assert main([*args, b, "-o", b]) == 2
    err = capsys.readouterr().err
    assert "is B's label file" in err and len(err.strip().splitlines()) == 1
    assert read_labels(trail / "trail.bob.labels.csv")  # untouched


async def test_videos_nobody_may_write_are_adjudicated_with_out_elsewhere(
    trail, tmp_path_factory, monkeypatch, capsys
):
    """The schema row goes beside OUT: with the videos on a share nobody may write, the
    default OUT is one line naming the way out (-o), and with -o in a folder one can write,
    the consensus file, its journal and the adjudication's row all go there, nothing beside
    the video (the row went beside the video, so such a share had no way out). (Run as root,
    os.access is told the folder is read-only.)"""
    import os

    real = os.access
    monkeypatch.setattr(
        "tuilabel.tui.app.os.access", lambda p, mode: Path(p) != trail and real(p, mode)
    )
    args = ["adjudicate", *(str(trail / n) for n in ("trail.mp4", "trail.alice.labels.csv"))]
    args.append(str(trail / "trail.bob.labels.csv"))
    assert main(args) == 2
    assert capsys.readouterr().err.strip() == (
        f"tuilabel: error: {trail}: not writable, and the consensus file "
        "trail.consensus.labels.csv, with the adjudication's row of schema.csv, is written "
        "there; -o OUT puts the "
        "consensus file and the adjudication's row in a folder you can write"
    )
    before = sorted(p.name for p in trail.iterdir())
    mine = tmp_path_factory.mktemp("mine")
    out = mine / "trail.consensus.labels.csv"
    app = AdjudicatorApp(
        trail / "trail.mp4",
        trail / "trail.alice.labels.csv",
        trail / "trail.bob.labels.csv",
        out,
        "carol",
    )
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.press("1", "q")
        await pilot.pause()
    assert sorted(p.name for p in trail.iterdir()) == before
    assert sorted(p.name for p in mine.iterdir()) == ["schema.csv", "trail.consensus.labels.csv"]
    (row,) = read_schema(mine / "schema.csv")
    assert (row.annotator, row.video) == ("carol.adjudication", "trail.mp4")
    assert read_labels(out).decided


def _walks(root: Path, labeled_by: dict[str, tuple[str, ...]]) -> dict[str, Path]:
    """The sample's trail.mp4 in dated folders, each with the named annotators' files."""
    videos = {}
    for day, names in labeled_by.items():
        (root / day).mkdir(parents=True)
        shutil.copy(SAMPLE / "trail.mp4", root / day / "trail.mp4")
        for n in names:
            shutil.copy(SAMPLE / f"trail.{n}.labels.csv", root / day / f"trail.{n}.labels.csv")
        videos[day] = root / day / "trail.mp4"
    return videos


@pytest.mark.parametrize("out", [False, True])
async def test_adjudicate_a_folder_lists_the_videos_both_labeled_and_opens_each(tmp_path, out):
    """``adjudicate FOLDER --annotators alice bob``: the videos of the folder's tree that
    both labeled (not one that only alice did), each opened on its own consensus file
    beside it (or in -o's tree), its row in the schema.csv beside that; the list's
    "decided" column reads the consensus files, and ctrl+n goes on to the next video with
    frames to decide. The same decisions as adjudicating the video by its files."""
    root = tmp_path / "walks"
    videos = _walks(
        root, {"06-01": ("alice", "bob"), "06-02": ("alice",), "06-03": ("alice", "bob")}
    )
    dest = tmp_path / "consensus" if out else None
    app = AdjudicatorApp(root, None, None, dest, "carol", 0.8, names=("alice", "bob"))
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert [str(table.get_row_at(i)[0]) for i in range(table.row_count)] == [
            "06-01/trail.mp4",
            "06-03/trail.mp4",
        ]
        assert [str(c.label) for c in table.ordered_columns][2] == "decided"
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, AdjudicationScreen)
        s = app.session
        assert s.source.path == videos["06-01"] and s.title == "06-01/trail.mp4"
        worst = s.order[0]
        await pilot.press("1", "ctrl+n")  # one decision, then the next video to decide
        await pilot.pause()
        assert app.session.source.path == videos["06-03"]
        await pilot.press("2", "ctrl+l")
        await pilot.pause()
        entries = app.video_entries()
        await pilot.press("q")
        await pilot.pause()
    for day, how in (("06-01", "a"), ("06-03", "b")):
        folder = dest / day if out else root / day
        got = read_labels(folder / "trail.consensus.labels.csv")
        assert got.decided[worst] == how
        (row,) = read_schema(folder / "schema.csv")
        assert (row.annotator, row.video) == ("carol.adjudication", "trail.mp4")
    assert not (root / "06-02" / "trail.consensus.labels.csv").exists()
    assert not (out and (root / "06-01" / "trail.consensus.labels.csv").exists())
    # The list's share decided: the consensus's frames with a decision, read back.
    for e in entries:
        got = read_labels((dest or root) / e.path.parent.name / "trail.consensus.labels.csv")
        assert e.labeled == pytest.approx(len(got.decided) / len(got.frames))
        assert 0 < e.labeled < 1
    # The same decision as the file-by-file adjudication makes of the same key.
    single = tmp_path / "single"
    single.mkdir()
    for name in ("trail.mp4", "trail.alice.labels.csv", "trail.bob.labels.csv"):
        shutil.copy(SAMPLE / name, single / name)
    app = _app(single, below=0.8)
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.press("1", "q")
        await pilot.pause()
    one = read_labels(single / "trail.consensus.labels.csv")
    first = read_labels((dest or root) / "06-01" / "trail.consensus.labels.csv")
    assert one.decided == first.decided and one.frames == first.frames


async def test_adjudicate_a_folder_reads_the_consensus_files_behind_the_list(tmp_path, monkeypatch):
    """The list shows at once: the consensus files, read for the share decided, are read
    in the background ("…" meanwhile), as the labeler's list reads its label files."""
    import threading

    import tuilabel.tui.adjudication as adj

    root = tmp_path / "walks"
    videos = _walks(root, {"06-01": ("alice", "bob"), "06-02": ("alice", "bob")})
    for v in videos.values():  # a consensus begun: its frames, none of them decided
        shutil.copy(v.parent / "trail.alice.labels.csv", v.parent / "trail.consensus.labels.csv")
    gate, readers = threading.Event(), []
    real = adj.read_labels

    def slow(p, *a):
        readers.append(threading.current_thread())
        gate.wait(10)
        return real(p, *a)

    monkeypatch.setattr(adj, "read_labels", slow)
    app = AdjudicatorApp(root, None, None, None, "carol", 0.8, names=("alice", "bob"))
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert [str(table.get_row_at(i)[2]) for i in range(2)] == ["…", "…"]
        gate.set()
        rows = await listed(pilot, app, slice(2, 3))
        assert [row[2] for row in rows] == ["0%", "0%"]
        await pilot.press("q")
    assert readers and threading.main_thread() not in readers


def test_adjudicate_a_folder_says_in_one_line_what_it_needs(tmp_path, capsys):
    """A folder with label files given, or no --annotators; --from without --annotators;
    a folder where no video has both files: each one line, nothing written."""
    root = tmp_path / "walks"
    _walks(root, {"06-01": ("alice",)})
    a = str(root / "06-01" / "trail.alice.labels.csv")
    cases = [
        ([str(root)], "a folder of videos; name the two annotators with --annotators"),
        ([str(root), a, a], "a folder of videos; name the two annotators with --annotators"),
        ([str(root), "--from", str(root)], "--from DIR is where --annotators' files are"),
        (
            [str(root), "--annotators", "alice", "bob"],
            "no video in it or its subfolders has both alice's and bob's label files",
        ),
        (
            [str(root / "06-01" / "trail.mp4"), "--annotators", "alice", "bob"],
            "trail.bob.labels.csv: no such label file",
        ),
    ]
    for args, says in cases:
        assert main(["adjudicate", *args]) == 2
        err = capsys.readouterr().err
        assert says in err and len(err.strip().splitlines()) == 1, (args, err)
    assert sorted(p.name for p in (root / "06-01").iterdir()) == [
        "trail.alice.labels.csv",
        "trail.mp4",
    ]


async def test_adjudicate_a_folder_refuses_two_videos_of_one_name(tmp_path):
    """trail.mov beside trail.mp4 would take the same A's and B's files: the list says so
    and opening one is refused, as the labeler refuses it."""
    root = tmp_path / "walks"
    videos = _walks(root, {"06-01": ("alice", "bob")})
    shutil.copy(videos["06-01"], videos["06-01"].with_suffix(".mov"))
    app = AdjudicatorApp(root, None, None, None, "carol", names=("alice", "bob"))
    entries = app.video_entries()
    assert [e.error for e in entries] == [
        "shares its label file with trail.mp4",
        "shares its label file with trail.mov",
    ]
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        assert app.session is None and not isinstance(app.screen, AdjudicationScreen)
        await pilot.press("q")
    assert not (root / "06-01" / "trail.consensus.labels.csv").exists()


async def test_adjudicate_by_names_reads_the_files_from_another_folder(tmp_path):
    """``adjudicate VIDEO --annotators alice bob --from DIR``: the files as the labeler's
    --out DIR left them, the video on its own (read-only) share."""
    videos = _walks(tmp_path / "share", {"06-01": ()})
    labels = tmp_path / "labels" / "06-01"
    labels.mkdir(parents=True)
    for n in ("alice", "bob"):
        shutil.copy(SAMPLE / f"trail.{n}.labels.csv", labels / f"trail.{n}.labels.csv")
    out = tmp_path / "c.labels.csv"
    app = AdjudicatorApp(
        videos["06-01"], None, None, out, "carol", names=("alice", "bob"), labels_dir=labels
    )
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.press("2", "q")
        await pilot.pause()
    assert app.a_path == labels / "trail.alice.labels.csv"
    assert "b" in read_labels(out).decided.values()


def test_agree_worst_lists_the_lowest_iou_frames_in_order(trail, capsys, tmp_path):
    a, b = str(trail / "trail.alice.labels.csv"), str(trail / "trail.bob.labels.csv")
    per = tmp_path / "per.csv"
    assert main(["agree", a, b, "--worst", "4", "--per-frame", str(per)]) == 0
    text = capsys.readouterr().out
    table = text.split("worst frame(s):\n")[1].splitlines()
    import pandas as pd

    expect = pd.read_csv(per).sort_values(["iou", "frame"]).head(4)
    got = [(int(r.split()[1]), float(r.split()[2])) for r in table[1:5]]
    assert got == [(int(f), round(v, 4)) for f, v in zip(expect.frame, expect.iou, strict=True)]
