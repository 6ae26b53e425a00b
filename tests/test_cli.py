"""``tuilabel track`` end to end, and its one-line errors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tuilabel.cli import main
from tuilabel.core.labels import FrameLabel, Labels, read_labels, write_labels
from tuilabel.core.store import journal_path


@pytest.fixture
def labeled(tmp_path, noise_video):
    f = tmp_path / "drift.labels.csv"
    write_labels(f, Labels({0: FrameLabel.single([(160, 200), (170, 150), (175, 100)])}))
    return noise_video, f


def test_track_forward_writes_tracked_frames(labeled, capsys):
    video, f = labeled
    assert main(["track", str(video), "--labels", str(f), "--frames", "12"]) == 0
    out = capsys.readouterr().out
    assert "tracked 12 frame(s) from 0 to 12" in out
    lab = read_labels(f)
    assert sorted(lab.frames) == list(range(13))
    assert {lab[i].source for i in range(1, 13)} == {"tracked"}
    # The texture drifts (0.8, 1.5) px per frame: so do the points (mp4v, so roughly).
    d = lab[12].paths[0].xy - lab[0].paths[0].xy
    assert d[1:] == pytest.approx(np.tile([0.8 * 12, 1.5 * 12], (2, 1)), abs=0.6)
    assert not journal_path(f).exists()


def test_track_to_keyframe_blends(labeled, capsys):
    video, f = labeled
    lab = read_labels(f)
    moved = lab[0].paths[0].xy + [0.8 * 20 + 3, 1.5 * 20]
    lab.set(20, FrameLabel.single(moved))
    write_labels(f, lab)
    assert main(["track", str(video), "--labels", str(f), "--to", "20"]) == 0
    out = capsys.readouterr().out
    assert "blended frames 1..19: 19 blended" in out
    after = read_labels(f)
    assert after[10].paths[0].source == "blended" and after[20].is_keyframe
    # The correction (3 px right) weighs (f - j) / (k - j): 0.2 at frame 4, 0.8 at frame 16
    # (swapped weights would give 2.4 and 0.6 px).
    for f_, w in ((4, 0.2), (10, 0.5), (16, 0.8)):
        shift = after[f_].paths[0].xy[1:] - lab[0].paths[0].xy[1:]
        assert shift[:, 0] == pytest.approx(0.8 * f_ + 3 * w, abs=0.6), f_


def test_stop_event_is_printed(tmp_path, capsys):
    from conftest import noise_frames, write_video

    frames = noise_frames(20)
    for k in range(8, 20):
        frames[k] = np.full_like(frames[k], 100)
    video = write_video(tmp_path / "cut.mp4", frames)
    f = tmp_path / "l.csv"
    write_labels(f, Labels({0: FrameLabel.single([(160, 200), (170, 150)])}))
    assert main(["track", str(video), "--labels", str(f), "--frames", "15"]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("stop "))
    assert "frame=8" in line and "reason=" in line
    assert max(read_labels(f).frames) == 7


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--from", "5"], "frame 5 of"),
        (["--to", "3"], "frame 3 of"),
        (["--frames", "0"], "--frames: value '0': expected a whole number in [1, 1000000]"),
        (["--from", "999"], "outside the video's frames 0..39"),
        (["--win-size", "4"], "win_size must be an odd number"),
        (["--fb-threshold", "nan"], "argument --fb-threshold: value 'nan' is not finite"),
        # No abbreviations: "--n" would otherwise be taken for --no-fb-check, quietly.
        (["--n"], "unrecognized arguments: --n"),
        (["--n", "80"], "unrecognized arguments: --n 80"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(labeled, capsys, args, message):
    video, f = labeled
    before = f.read_bytes()
    assert main(["track", str(video), "--labels", str(f), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tuilabel: error:") and message in err and "\n" not in err
    assert f.read_bytes() == before


def test_bad_label_file_is_left_alone(labeled, capsys):
    video, f = labeled
    f.write_text("frame,path,point,x,y,source\n0,0,0,12,abc,manual\n")
    before = f.read_bytes()
    assert main(["track", str(video), "--labels", str(f)]) == 2
    assert "line 2: y 'abc' is not a number" in capsys.readouterr().err
    assert f.read_bytes() == before


def test_missing_video(tmp_path, capsys):
    assert main(["track", str(tmp_path / "none.mp4"), "--labels", str(tmp_path / "l.csv")]) == 2
    assert "no such file or folder" in capsys.readouterr().err


def test_help_lists_subcommands():
    out = subprocess.run(
        [sys.executable, "-m", "tuilabel", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "track" in out


def test_track_robust_and_thesis_flags(labeled, capsys):
    video, f = labeled
    assert main(["track", str(video), "--labels", str(f), "--frames", "8", "--robust"]) == 0
    assert len(read_labels(f)) == 9
    assert main(["track", str(video), "--labels", str(f), "--thesis", "--robust"]) == 2
    assert "exclude each other" in capsys.readouterr().err


def test_blend_from_a_tracked_frame_after_an_earlier_keyframe(labeled, capsys):
    # Keyframe 0, tracked 1-30, then frame 30 corrected; blending from 15 (a tracked frame
    # after keyframe 0: no keyframe between 15 and 30) blends 16..29 only.
    video, f = labeled
    assert main(["track", str(video), "--labels", str(f), "--frames", "30"]) == 0
    lab = read_labels(f)
    tracked = {k: lab[k].paths[0].xy.copy() for k in (10, 16, 29)}
    lab.set(30, FrameLabel.single(lab[30].paths[0].xy + [3, 0]))
    write_labels(f, lab)
    capsys.readouterr()
    assert main(["track", str(video), "--labels", str(f), "--from", "15", "--to", "30"]) == 0
    assert "blended frames 16..29: 14 blended" in capsys.readouterr().out
    after = read_labels(f)
    assert after[10].paths[0].source == "tracked"  # before F: untouched
    assert np.array_equal(after[10].paths[0].xy, tracked[10])
    for k, w in ((16, 1 / 15), (29, 14 / 15)):  # weights (f - 15) / (30 - 15)
        assert after[k].paths[0].source == "blended"
        shift = after[k].paths[0].xy[:, 0] - tracked[k][:, 0]
        assert shift == pytest.approx(np.full(3, 3 * w), abs=0.5), k
    # A keyframe strictly between F and K is refused, and named.
    lab = read_labels(f)
    lab.set(20, lab[20].with_source("manual"))
    write_labels(f, lab)
    assert main(["track", str(video), "--labels", str(f), "--from", "15", "--to", "30"]) == 2
    assert "frame 20 between 15 and 30 is a keyframe" in capsys.readouterr().err


def test_track_uses_the_labelers_tracker_unless_told(labeled, capsys):
    from tuilabel.cli import build_parser
    from tuilabel.cli.track import track_config
    from tuilabel.core.lk import TrackConfig

    video, f = labeled
    parse = build_parser().parse_args
    base = ["track", str(video), "--labels", str(f)]
    assert track_config(parse(base)) == TrackConfig.robust()
    assert track_config(parse([*base, "--tracker", "points"])) == TrackConfig()
    assert track_config(parse([*base, "--thesis"])) == TrackConfig.thesis()
    assert track_config(parse([*base, "--tracker", "thesis", "--thesis"])) == TrackConfig.thesis()


def test_a_two_path_file_goes_through_every_command(tmp_path, noise_video, capsys):
    """A fork, and a frame where path 0 has ended and path 1 goes on: track, agree, sweep,
    overlay, export (every format), CVAT import: each reads it, and each file written
    reads back with both paths in their places."""
    from tuilabel.core.labels import PathLabel

    left = [(100.0, 230.0), (105.0, 170.0), (90.0, 120.0)]
    right = [(120.0, 230.0), (150.0, 170.0), (200.0, 125.0)]
    lab = Labels(
        {
            0: FrameLabel((PathLabel.from_xy(left), PathLabel.from_xy(right, [0, 1, 2]))),
            20: FrameLabel((PathLabel((), ()), PathLabel.from_xy(right, [0, 1, 2]))),
        }
    )
    a = tmp_path / "drift.ann.labels.csv"
    write_labels(a, lab)
    argv = ["track", str(noise_video), "--labels", str(a), "--from", "0", "--frames", "10"]
    assert main(argv) == 0
    got = read_labels(a)
    assert all(len(got[f].paths) == 2 for f in range(11))
    assert len(got[20].paths) == 2 and len(got[20].paths[0]) == 0
    b = tmp_path / "drift.bob.labels.csv"
    write_labels(b, got)
    capsys.readouterr()
    assert main(["agree", str(a), str(b), "--per-path"]) == 0
    out = capsys.readouterr().out
    assert "mean IoU 1.0000 over 12 frames" in out
    assert "per path: mean IoU 1.0000 over 23 paired path(s); unpaired: 0 of A's, 0 of B's" in out
    assert main(["sweep", str(a), str(b), "--widths", "100:300:100", "--per-path"]) == 0
    assert "knee: none found" in capsys.readouterr().out  # IoU 1 at every width: flat
    assert main(["overlay", str(noise_video), str(a), str(b), "-o", str(tmp_path / "o.mp4")]) == 0
    for fmt in ("masks", "coco", "yolo", "cvat"):
        extra = ["--instances"] if fmt == "masks" else []
        out_dir = tmp_path / f"ds-{fmt}"
        argv = ["export", str(noise_video), str(a), "-o", str(out_dir), "--format", fmt]
        assert main(argv + extra) == 0
    assert (tmp_path / "ds-masks" / "instances" / "drift" / "000020.png").exists()
    xml = tmp_path / "ds-cvat" / "annotations" / "drift.xml"
    back = tmp_path / "back.labels.csv"
    assert main(["import", str(xml), "-o", str(back), "--video", str(noise_video)]) == 0
    again = read_labels(back)
    assert sorted(again.frames) == sorted(got.frames)
    for f in got.frames:
        assert [p.ids for p in again[f].paths] == [p.ids for p in got[f].paths]
        for p, q in zip(again[f].paths, got[f].paths, strict=True):
            assert np.allclose(p.xy.reshape(-1, 2), q.xy.reshape(-1, 2), atol=1e-3)
