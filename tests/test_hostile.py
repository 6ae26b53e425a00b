"""A hostile user's matrix: bad inputs over every subcommand.

Each case must end with exit status 2, exactly one line on stderr that starts with
``tuilabel: error:`` and says what is wrong, no traceback, and every file that was there
before byte-identical (sha256), with no label file, journal or output left behind.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
from tui_helpers import SAMPLE

from tuilabel.cli import main
from tuilabel.core.store import LabelStore

HEADER = "frame,path,point,x,y,source,pid\n"
GOOD_ROW = "0,0,0,640,700,manual,0\n0,0,1,650,500,manual,1\n"


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("hostile")
    for name in ("trail.mp4", "trail.alice.labels.csv", "trail.bob.labels.csv", "schema.csv"):
        shutil.copy(SAMPLE / name, d / name)
    (d / "table.csv").write_text("width,iou\n100,0.3\n200,0.5\n300,0.6\n400,0.62\n")
    return d


@dataclass(frozen=True)
class Case:
    argv: tuple[str, ...]  # {d}: the case's folder
    expect: str  # a part of the one-line message
    files: tuple[tuple[str, bytes], ...] = ()  # files the case writes first

    def __str__(self) -> str:
        return " ".join(self.argv)[:60]


def _bad_label_files() -> list[tuple[str, bytes, str]]:
    """(name, content, expected message) for label files a reader must refuse."""
    h = HEADER.encode()
    rows = [
        ("x abc", h + b"0,0,0,abc,5,manual,0\n", "x 'abc' is not a number"),
        ("y nan", h + b"0,0,0,1,nan,manual,0\n", "y 'nan' is not a finite number"),
        ("x inf", h + b"0,0,0,inf,5,manual,0\n", "x 'inf' is not a finite number"),
        ("neg frame", h + b"-1,0,0,1,5,manual,0\n", "frame -1 is negative"),
        ("1e20 frame", h + b"1e20,0,0,1,5,manual,0\n", "frame '1e20' is not a whole number"),
        ("huge frame", h + b"100000000000000000000,0,0,1,5,manual,0\n", "is too large"),
        ("point 10", h + b"0,0,10,1,5,manual,0\n", "a path has at most 10 points"),
        ("duplicate", h + b"0,0,0,1,5,manual,0\n0,0,0,2,6,manual,1\n", "duplicate of line 2"),
        ("outside", h + b"0,0,0,5000,5,manual,0\n", "lies outside the 1280x720 frame"),
        ("source", h + b"0,0,0,1,5,guessed,0\n", "source 'guessed' is not one of"),
        ("pid", h + b"0,0,0,1,5,manual,x\n", "pid 'x' is not a whole number"),
        ("width abc", b"frame,path,point,x,y,width\n0,0,0,1,5,abc\n", "width 'abc' is not"),
        ("width neg", b"frame,path,point,x,y,width\n0,0,0,1,5,-3\n", "must be a number >= 0"),
        ("repeat pid", h + b"0,0,0,1,5,manual,4\n0,0,1,1,3,manual,4\n", "point ids repeat"),
        ("fields", h + b"0,0,0,1\n", "4 fields, expected 7"),
        ("header", b"x,y\n1,2\n", "header lacks column(s) frame, path, point"),
        ("quoted nl", b'"fr\name",path,point,x,y\n', "header lacks column(s)"),
        ("not utf8", b"\xff\xfe\x00garbage", "not a text CSV file"),
        ("nul", h + b"0,0,0\x00,1,5,manual,0\n", "contains NUL bytes"),
        ("big field", h + b"0,0,0,1," + b"5" * 140_000 + b",manual,0\n", "longer than 131072"),
        ("bad quote", h + b'0,0,0,1,"5\n', "5 fields, expected 7"),
    ]
    return rows


def _cases() -> list[Case]:
    v, a, b = "{d}/trail.mp4", "{d}/trail.alice.labels.csv", "{d}/trail.bob.labels.csv"
    cases: list[Case] = []
    # Every bad label file through every command that reads labels.
    for name, content, msg in _bad_label_files():
        f = (("bad.labels.csv", content),)
        bad = "{d}/bad.labels.csv"
        cases += [
            Case(("track", v, "--labels", bad), msg, f),
            Case(("agree", bad, a), msg, f),
            Case(("sweep", a, bad, "--widths", "100,200,300"), msg, f),
            Case(("overlay", v, bad, "-o", "{d}/o.mp4"), msg, f),
            Case(("export", v, bad, "-o", "{d}/ds"), msg, f),
            Case(("turn", bad, "--video", v, "-o", "{d}/x.csv", "--turns", "2"), msg, f),
        ]
        if name == "header":
            cases.append(Case(("label", v, "--labels", bad), msg, f))
    # Flags: not numbers, not finite, out of range, excluding each other.
    track = ("track", v, "--labels", a)
    for flag, value, msg in [
        ("--frames", "0", "--frames: value '0'"),
        ("--frames", "-1", "--frames: value '-1'"),
        ("--frames", "abc", "--frames: value 'abc'"),
        ("--frames", "1e9", "--frames: value '1e9'"),
        ("--fb-threshold", "nan", "--fb-threshold: value 'nan' is not finite"),
        ("--fb-threshold", "inf", "--fb-threshold: value 'inf' is not finite"),
        ("--fb-threshold", "0", "--fb-threshold: value '0'"),
        ("--fb-threshold", "-2", "--fb-threshold: value '-2'"),
        ("--win-size", "4", "win_size must be an odd number"),
        ("--win-size", "1", "--win-size: value '1'"),
        ("--win-size", "1001", "--win-size: value '1001'"),
        ("--levels", "9", "--levels: value '9'"),
        ("--levels", "-1", "--levels: value '-1'"),
        ("--from", "-1", "--from: value '-1'"),
        ("--from", "abc", "--from: value 'abc'"),
        ("--from", "1e20", "--from: value '1e20'"),
        ("--from", "999", "outside the video's frames 0..119"),
        ("--to", "999", "outside the video's frames 0..119"),
        ("--to", "1", "is not a manual keyframe"),
        ("--tracker", "fast", "--tracker: invalid choice: 'fast'"),
    ]:
        cases.append(Case((*track, flag, value), msg))
    cases += [
        Case((*track, "--from", "20", "--to", "37"), "frame 29 between 20 and 37 is a keyframe"),
        Case((*track, "--from", "40", "--to", "37"), "--from 40 must come before --to 37"),
        Case((*track, "--thesis", "--robust"), "choose one tracker"),
        Case((*track, "--tracker", "points", "--thesis"), "choose one tracker"),
        Case((*track, "--frames", "5", "--to", "40"), "--frames and --to K exclude each other"),
        Case(("track", v, "--labels", "{d}/none.csv"), "none.csv: no such label file"),
        Case(("track", v, "--labels", "{d}/nofolder/x.csv"), "x.csv: no such label file"),
        Case(("track", "{d}/none.mp4", "--labels", a), "no such file or folder"),
        Case(("track", v, "--labels", "{d}"), "is a folder"),
        Case(("track", v), "the following arguments are required: --labels"),
    ]
    for cmd in ("agree", "sweep"):
        for flag, value, msg in [
            ("--horizon", "-50", "--horizon: value '-50'"),
            ("--horizon", "nan", "--horizon: value 'nan' is not finite"),
            ("--horizon", "5000", "--horizon 5000: expected a row of the 1280x720 frame"),
            ("--size", "12x", "size '12x' is not WIDTHxHEIGHT"),
            ("--empty", "maybe", "--empty: invalid choice"),
        ]:
            cases.append(Case((cmd, a, b, flag, value), msg))
    for flag, value, msg in [
        ("--width", "0", "--width: value '0'"),
        ("--width", "-5", "--width: value '-5'"),
        ("--width", "nan", "--width: value 'nan' is not finite"),
        ("--width", "inf", "--width: value 'inf' is not finite"),
    ]:
        cases += [
            Case(("agree", a, b, flag, value), msg),
            Case(("overlay", v, a, "-o", "{d}/o.mp4", flag, value), msg),
            Case(("export", v, a, "-o", "{d}/ds", flag, value), msg),
        ]
    for widths, msg in [
        ("100,inf,300", "width 'inf' is not finite"),
        ("100,nan", "width 'nan' is not finite"),
        ("100:600:0.00001", "50000001 widths; at most 1000"),
        ("600:100:25", "HI 100 is below LO 600"),
        ("100:600:0", "width '0'"),
        ("abc", "width 'abc'"),
        ("0,100", "width '0'"),
        ("1:2:3:4", "LO:HI:STEP"),
        (",".join(["5"] * 1001), "1001 widths; at most 1000"),
    ]:
        cases.append(Case(("sweep", a, b, "--widths", widths), msg))
    cases += [
        Case(("agree", "{d}/none.csv", b), "no such label file or folder"),
        Case(("agree", a, "{d}"), "give two label files, or two folders"),
        Case(("overlay", v, a), "give -o OUT.mp4 or --frames DIR"),
        Case(("overlay", v, a, "-o", "{d}/o.mp4", "--frames", "{d}/fr"), "one of them"),
        Case(("overlay", v, a, "{d}/none.csv", "-o", "{d}/o.mp4"), "none.csv: no such label file"),
        Case(("overlay", v, "{d}/none.csv", "--frames", "{d}/fr"), "none.csv: no such label file"),
        Case(("export", v, a, "-o", "{d}/ds", "--workers", "0"), "--workers: value '0'"),
        Case(("export", v, a, "-o", "{d}/ds", "--workers", "abc"), "--workers: value 'abc'"),
        Case(("export", v, a, "-o", "{d}/ds", "--image-format", "gif"), "invalid choice"),
        Case(("export", "{d}/none.mp4", a, "-o", "{d}/ds"), "no such video or folder"),
    ]
    # Outputs that are inputs.
    cases += [
        Case(("overlay", v, a, "-o", v), "trail.mp4: is also an input"),
        Case(("overlay", v, a, b, "-o", b), "trail.bob.labels.csv: is also an input"),
        Case(("overlay", v, a, "--frames", "{d}/trail.mp4"), "is also an input"),
        Case(("agree", a, b, "--per-frame", a), "trail.alice.labels.csv: is also an input"),
        Case(("agree", a, b, "--per-frame", "{d}/../{D}/trail.bob.labels.csv"), "an input"),
        Case(("sweep", a, b, "-o", b), "trail.bob.labels.csv: is also an input"),
        Case(("sweep", a, b, "--plot", a), "trail.alice.labels.csv: is also an input"),
        Case(("sweep", a, b, "-o", "{d}/s.csv", "--plot", "{d}/s.csv"), "name the same file"),
        Case(("export", v, a, "-o", a), "is also an input"),
        Case(("export", v, a, "-o", v), "is also an input"),
        Case(
            ("stats", "{d}/time.csv", "-o", "{d}"),
            "time.csv: is also an input",
            (("time.csv", (SAMPLE / "schema.csv").read_bytes()),),
        ),  # fmt: skip
        Case(("stats", "{d}/schema.csv", "-o", "{d}/schema.csv"), "is also an input"),
    ]
    # The formats: export --format, import of CVAT XML, hints.
    hand = (Path(__file__).resolve().parent / "data" / "cvat-video-hand.xml").read_bytes()
    cases += [
        Case(("export", v, a, "-o", "{d}/ds", "--format", "png"), "--format: invalid choice"),
        Case(("export", v, a, "-o", a, "--format", "cvat"), "is also an input"),
        Case(("import", "{d}/none.xml", "-o", "{d}/x.csv"), "no such CVAT XML file"),
        Case(("import", v, "-o", "{d}/x.csv"), "not a text XML file"),
        Case(("import", "{d}", "-o", "{d}/x.csv"), "is a folder, expected a CVAT XML file"),
        Case(("import", "{d}/c.xml", "-o", "{d}/x.csv"), "c.xml:1: not XML",
             (("c.xml", b"<annotations><track></annotations>"),)),
        Case(("import", "{d}/c.xml", "-o", "{d}/x.csv"), "not CVAT XML (the root is <a>",
             (("c.xml", b"<a/>"),)),
        Case(("import", "{d}/c.xml", "-o", "{d}/x.csv"), "a DOCTYPE is not CVAT XML",
             (("c.xml", b'<!DOCTYPE a [<!ENTITY b "c">]><annotations/>'),)),
        Case(("import", "{d}/c.xml", "-o", "{d}/x.csv", "--video", v),
             "frame 500 is outside the video",
             (("c.xml", hand.replace(b'frame="1" outside="0" occluded="0" keyframe="1"',
                                     b'frame="500" outside="0" occluded="0" keyframe="1"', 1)),)),
        Case(("import", "{d}/c.xml", "-o", "{d}/x.csv", "--video", v),
             "point (2000, 719) lies outside the 1280x720 frame",
             (("c.xml", hand.replace(b"640.00,719.00", b"2000,719", 1)),)),
        Case(("import", "{d}/c.xml", "-o", "{d}/x.csv"), "points 'a,b' are not x,y",
             (("c.xml", hand.replace(b'points="640.00,719.00;650.50,500.25;660.00,300.00"',
                                     b'points="a,b"', 1)),)),
        Case(("import", "{d}/c.xml", "-o", a), "exists; tuilabel import writes only new",
             (("c.xml", hand),)),
        Case(("turn", "{d}/none.csv", "--video", v, "-o", "{d}/x.csv"), "no such label file"),
        Case(("turn", a, "--video", "{d}/none.mp4", "-o", "{d}/x.csv"), "no such file or folder"),
        Case(("turn", a, "--video", v, "-o", "{d}/x.csv"), "its frames are stored upright"),
        Case(("turn", a, "--video", v, "-o", "{d}/x.csv", "--turns", "1"),
             "1 quarter turn(s) of its stored 1280x720 frames would not fit it"),
        Case(("turn", a, "--video", v, "-o", "{d}/x.csv", "--turns", "4"),
             "--turns: invalid choice"),
        Case(("turn", a, "--video", v, "-o", a, "--turns", "2"), "is also an input"),
        Case(("turn", a, "--video", v, "-o", b, "--turns", "2"),
             "exists; tuilabel turn writes only new label files"),
        Case(("hints", "{d}/none.mp4"), "no such file or folder"),
        Case(("hints", v, "-o", v), "is also an input"),
        Case(("hints", v, "-o", "{d}"), "is a folder; -o names the CSV file"),
    ]  # fmt: skip
    # Schema files and knee tables.
    sh = b"annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes\n"
    for row, msg in [
        (b"a,v,10,1,1,1e308,,\n", "active_seconds '1e308'"),
        (b"a,v,10,1,1,nan,,\n", "active_seconds 'nan' is not finite"),
        (b"a,v,10,1,1,-2,,\n", "active_seconds '-2'"),
        (b"a,v,x,1,1,2,,\n", "frames 'x'"),
        (b"a,v,1e20,1,1,2,,\n", "frames '1e20'"),
        (b"a,v,10,1,1,2,sunburn,\n", "unknown issue(s) sunburn"),
        (b",v,10,1,1,2,,\n", "annotator and video must not be empty"),
        (b"a,v,10,1,1,2,,\na,v,10,1,1,2,,\n", "duplicate of line 2"),
        (b"a,v,10,1,1,2,," + b"n" * 140_000 + b"\n", "longer than 131072"),
        (b"a,v,10,1,1,\xff,,\n", "not a text CSV file"),
    ]:
        cases.append(Case(("stats", "{d}/s.csv"), msg, (("s.csv", sh + row),)))
    cases += [
        Case(("stats", "{d}/none.csv"), "no such schema file"),
        Case(("stats", "{d}/s.csv"), "header lacks column(s)", (("s.csv", b"x,y\n"),)),
    ]
    for table, msg in [
        (b"w,iou\n100,nan\n200,0.5\n300,0.6\n", "IoU 'nan' is not finite"),
        (b"w,iou\ninf,0.1\n200,0.5\n300,0.6\n", "width 'inf' is not finite"),
        (b"w,iou\n100,0.1\n\xff200,0.5\n300,0.6\n", "not a text CSV file"),
        (b"w,iou\n100,0.1\n200,2\n300,0.6\n", "IoU '2'"),
        (b"w,iou\n100,0.1\n200,0.5\n", "a knee needs at least 3 rows"),
        (b"w,iou\n100\n200,0.5\n300,0.6\n", "expected two numbers"),
        (b"w,iou\n100,0.1\n200,0.5\n300,abc\n", "IoU 'abc'"),
    ]:
        cases.append(Case(("knee", "{d}/k.csv"), msg, (("k.csv", table),)))
    cases.append(Case(("knee", "{d}/none.csv"), "no such table"))
    # The generator.
    out = ("synth", "-o", "{d}/walks", "--seconds", "0.2")
    for flag, value, msg in [
        ("--bitrate", "nan", "--bitrate: value 'nan' is not finite"),
        ("--bitrate", "0", "--bitrate: value '0'"),
        ("--bitrate", "-1", "--bitrate: value '-1'"),
        ("--seed", "-1", "--seed: value '-1'"),
        ("--seed", "abc", "--seed: value 'abc'"),
        ("--seed", "1e30", "--seed: value '1e30'"),
        ("--name", "../x", "--name: name '../x'"),
        ("--name", "a/b", "--name: name 'a/b'"),
        ("--name", "..", "--name: name '..'"),
        ("--name", ".hidden", "--name: name '.hidden'"),
        ("--seconds", "0", "--seconds: value '0'"),
        ("--seconds", "inf", "--seconds: value 'inf' is not finite"),
        ("--fps", "0", "--fps: value '0'"),
        ("--fps", "nan", "--fps: value 'nan' is not finite"),
        ("--size", "8x8", "size '8x8'"),
        ("--size", "101x100", "size '101x100'"),
    ]:
        cases.append(Case((*out, flag, value), msg))
    # The labeler, before it starts: config, paths, names.
    for toml, msg in [
        (b'[settings]\ntrack_frames = "abc"\n', "track_frames = 'abc': expected a number"),
        (b"[settings]\ntrack_frames = 0\n", "track_frames 0"),
        (b"[settings]\ntrack_frames = 1.5\n", "track_frames 1.5"),
        (b"[settings]\nmax_width = -300\n", "max_width -300"),
        (b"[settings]\nidle_seconds = nan\n", "idle_seconds nan is not finite"),
        (b"[settings]\nskip_frames = inf\n", "skip_frames inf: expected a whole number"),
        (b'[settings]\nblend = "yes"\n', "blend = 'yes': expected true or false"),
        (b"[settings]\nspeed = 3\n", "unknown key(s) speed"),
        (b'[keys]\nfly = "f"\n', "unknown binding id(s) fly"),
        (b"[keys]\nquit = 3\n", "must be a string of key names"),
        (b"settings = 3\n", "must be tables"),
        (b"[settings\n", "not valid TOML"),
        (b"\xff\xfe", "not UTF-8"),
    ]:
        cases.append(Case(("label", v, "--config", "{d}/c.toml"), msg, (("c.toml", toml),)))
    big = sh + b"a,v,10,1,1,2,," + b"n" * 140_000 + b"\n"
    cases += [
        Case(("label", v), "schema.csv:2: a field is longer than", (("schema.csv", big),)),
        Case(("label", v), "schema.csv:1: header lacks", (("schema.csv", b"x\n"),)),
        Case(("label", v, "--config", "{d}/none.toml"), "no such config file"),
        Case(("label", v, "--config", "{d}"), "is a folder"),
        Case(("label", "{d}/none.mp4"), "no such video"),
        Case(("label", v, "--annotator", "a b"), "annotator 'a b'"),
        Case(("label", v, "--annotator", "../x"), "annotator '../x'"),
        Case(("label", v, "--labels", "{d}/nofolder/x.csv"), "the folder"),
        Case(("label", v, "--render", "sixel"), "--render sixel"),
        Case(("label", v, "--render", "ascii"), "--render: invalid choice"),
        Case(("nosuch",), "invalid choice: 'nosuch'"),
    ]
    return cases


CASES = _cases()


def _digests(*folders: Path) -> dict[str, str]:
    out = {}
    for folder in folders:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def test_the_matrix_is_large():
    assert len(CASES) >= 150, len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[f"{i:03d}" for i in range(len(CASES))])
def test_bad_input_gives_one_line_and_changes_nothing(case, base, tmp_path, capsys):
    d = tmp_path / "case"
    d.mkdir()
    for name in ("trail.mp4", "trail.alice.labels.csv", "trail.bob.labels.csv", "schema.csv"):
        os.link(base / name, d / name)  # hard links: the case may not change the originals
    (d / "table.csv").write_bytes((base / "table.csv").read_bytes())
    for name, content in case.files:
        (d / name).unlink(missing_ok=True)  # never write through a hard link to the originals
        (d / name).write_bytes(content)
    before = _digests(d, base)
    argv = [a.replace("{d}", str(d)).replace("{D}", d.name) for a in case.argv]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, (argv, err)
    lines = err.rstrip("\n").split("\n")
    assert len(lines) == 1 and lines[0].startswith("tuilabel: error:"), err
    assert case.expect in lines[0], (case.expect, lines[0])
    assert "Traceback" not in err
    assert _digests(d, base) == before  # every input byte-identical, nothing added
    assert sorted(p.name for p in d.iterdir()) == sorted(
        {"trail.mp4", "trail.alice.labels.csv", "trail.bob.labels.csv", "schema.csv"}
        | {"table.csv"}
        | {n for n, _ in case.files}
    )


def test_a_locked_label_file_is_refused_by_every_writer(base, tmp_path, capsys):
    d = tmp_path
    for name in ("trail.mp4", "trail.alice.labels.csv", "trail.bob.labels.csv"):
        shutil.copy(base / name, d / name)
    a = d / "trail.alice.labels.csv"
    holder = LabelStore(a, (1280, 720), lock=True)
    try:
        before = _digests(d)
        for argv in (
            ["track", str(d / "trail.mp4"), "--labels", str(a), "--frames", "3"],
            ["agree", str(d / "trail.bob.labels.csv"), str(d / "trail.bob.labels.csv"),
             "--per-frame", str(a)],
            ["sweep", str(d / "trail.bob.labels.csv"), str(d / "trail.bob.labels.csv"),
             "--widths", "100,200,300", "-o", str(a)],
        ):  # fmt: skip
            assert main(argv) == 2
            err = capsys.readouterr().err.strip()
            assert f"{a}: is open in this process, pid {os.getpid()}" in err and "\n" not in err
        assert _digests(d) == before
    finally:
        holder.close()


def test_journal_of_unsaved_edits_is_not_overwritten_by_an_output(base, tmp_path, capsys):
    for name in ("trail.alice.labels.csv", "trail.bob.labels.csv"):
        shutil.copy(base / name, tmp_path / name)
    out = tmp_path / "crashed.labels.csv"
    out.write_text(HEADER + GOOD_ROW)
    edit = {"frames": {"3": [{"xy": [[1, 2]], "ids": [0], "source": "manual", "width": None}]}}
    (tmp_path / "crashed.labels.csv.journal").write_text(json.dumps(edit) + "\n")
    a, b = tmp_path / "trail.alice.labels.csv", tmp_path / "trail.bob.labels.csv"
    assert main(["agree", str(a), str(b), "--per-frame", str(out)]) == 2
    assert "has unsaved labeling edits in crashed.labels.csv.journal" in capsys.readouterr().err
    assert out.read_text() == HEADER + GOOD_ROW


def test_a_label_file_with_lone_cr_line_ends_reads(base, tmp_path, capsys):
    f = tmp_path / "cr.labels.csv"
    f.write_bytes((HEADER + GOOD_ROW).replace("\n", "\r").encode())
    a = base / "trail.alice.labels.csv"
    assert main(["agree", str(f), str(a)]) == 0
    assert "mean IoU" in capsys.readouterr().out


def test_every_error_crosses_a_process_boundary_whole():
    """Export workers send their errors to the parent by pickling: each must arrive whole
    (a FrameDecodeError that could not be rebuilt broke the pool: BrokenProcessPool)."""
    import pickle

    from tuilabel.core import errors

    made = [
        errors.FrameDecodeError("walk.mp4", 7, "truncated"),
        errors.TuilabelError("x"),
        errors.LabelFileError("a.csv:3: bad"),
        errors.LabelLockedError("a.csv: is open"),
        errors.OutputError("o.csv: cannot write"),
        errors.LabelFileChangedError("a.csv: changed"),
    ]
    for e in made:
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e)
