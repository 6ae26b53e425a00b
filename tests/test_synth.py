"""The trail-walk generator: geometry of its truth, determinism, the files it writes."""

from __future__ import annotations

import numpy as np
import pytest

from tuilabel.cli import main
from tuilabel.core.frames import open_frames
from tuilabel.core.labels import read_labels
from tuilabel.synth import TrailWalk, WalkSpec

SPEC = WalkSpec(seconds=2.0, size_wh=(640, 360), seed=3, curves=True, obstacles=True)


@pytest.fixture(scope="module")
def walk():
    return TrailWalk(SPEC)


def test_truth_lies_on_the_rendered_trail_band(walk):
    on_band, total = 0, 0
    for k in range(0, SPEC.n_frames, 7):
        _, mask = walk.render(k)
        line = walk.truth_line(k)
        assert line is not None and 2 <= len(line) <= 10
        # First point on the bottom row, the rest rising towards the horizon row.
        assert line[0, 1] == pytest.approx(359, abs=0.01)
        assert np.all(np.diff(line[:, 1]) < 0) and line[-1, 1] > walk.label_horizon
        for x, y in line[:-1]:  # the last point is at the far end, a pixel or two wide
            total += 1
            on_band += mask[int(round(y)), int(round(min(x, 639)))] > 0
    assert on_band / total > 0.95


def test_truth_follows_the_camera_motion(walk):
    # The camera walks on: a fixed point of the trail comes closer, i.e. lower in the image.
    pose0, pose1 = walk.pose(0), walk.pose(10)
    p = np.array([[float(walk.trail_x(6.0)), 0.0, 6.0]])
    y0 = walk.project(pose0, p)[0][0, 1]
    y1 = walk.project(pose1, p)[0][0, 1]
    assert y1 > y0 + 5
    assert pose1.z == pytest.approx(10 / 30 * 1.3)


def test_deterministic_for_a_seed():
    a = TrailWalk(SPEC).frame(12)
    b = TrailWalk(SPEC).frame(12)
    c = TrailWalk(WalkSpec(**{**SPEC.__dict__, "seed": 4})).frame(12)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_troubles_mark_their_frames():
    w = TrailWalk(WalkSpec(seconds=3, size_wh=(320, 180), seed=1, glare=True, blur=True))
    glare = np.nonzero(w.glare_strength > 0.5)[0]
    blur = np.nonzero(w.blur_length > 8)[0]
    assert len(glare) > 3 and len(blur) > 3
    k = int(glare[len(glare) // 2])
    plain = TrailWalk(WalkSpec(seconds=3, size_wh=(320, 180), seed=1)).frame(k)
    assert w.frame(k).mean() > plain.mean() + 20  # glare brightens the frame
    # Blur takes the fine texture away: less high-frequency energy.
    import cv2

    kb = int(blur[len(blur) // 2])
    sharp = TrailWalk(WalkSpec(seconds=3, size_wh=(320, 180), seed=1)).frame(kb)
    assert cv2.Laplacian(w.frame(kb), cv2.CV_32F).var() < cv2.Laplacian(sharp, cv2.CV_32F).var()


def test_ground_is_textured_enough_to_track(walk):
    import cv2

    gray = cv2.cvtColor(walk.frame(0), cv2.COLOR_BGR2GRAY)
    corners = cv2.goodFeaturesToTrack(gray[200:], 500, 0.01, 5)
    assert corners is not None and len(corners) > 200


def test_synth_command_writes_video_truth_and_camera(tmp_path, capsys):
    args = [
        "synth",
        "-o",
        str(tmp_path),
        "--seconds",
        "1",
        "--size",
        "320x180",
        "--seed",
        "2",
        "--curves",
        "--glare",
        "--name",
        "w",
    ]
    assert main(args) == 0
    assert "wrote" in capsys.readouterr().out
    src = open_frames(tmp_path / "w.mp4")
    assert src.info.frame_count == 30 and src.info.size_wh == (320, 180)
    truth = read_labels(tmp_path / "w.truth.csv", (320, 180))
    assert len(truth) == 30
    assert {p.source for f in truth.frames.values() for p in f.paths} == {"truth"}
    cam = (tmp_path / "w.camera.csv").read_text().splitlines()
    assert cam[0].startswith("frame,time_s,x_m,height_m,z_m,yaw_deg") and len(cam) == 31


@pytest.mark.parametrize("size", ["12x", "101x100", "8x8"])
def test_synth_rejects_bad_sizes(tmp_path, capsys, size):
    assert main(["synth", "-o", str(tmp_path), "--size", size]) == 2
    assert f"size {size!r}" in capsys.readouterr().err


def test_synth_rejects_bad_duration(tmp_path, capsys):
    assert main(["synth", "-o", str(tmp_path), "--seconds", "0"]) == 2
    err = capsys.readouterr().err
    assert "argument --seconds: value '0': expected a number in (0, 3600]" in err
    assert not list(tmp_path.iterdir())


def test_a_fork_walk_has_a_branch_seen_far_off_first_then_from_the_bottom(tmp_path):
    spec = WalkSpec(seconds=4.0, size_wh=(640, 360), seed=4, fork=True)
    walk = TrailWalk(spec)
    on_band = total = 0
    distant = from_bottom = 0
    for k in range(0, spec.n_frames, 6):
        _, mask = walk.render(k)
        main_line, branch = walk.truth_line(k), walk.branch_line(k)
        assert main_line is not None
        if branch is None:
            continue
        if branch[0, 1] < 359 - 1:
            distant += 1  # its first point is the fork, on the trail's centre line
            from tuilabel.core.geometry import project_to_polyline

            assert project_to_polyline(branch[:1], main_line).distance[0] < 3.0
        else:
            from_bottom += 1
        for x, y in branch[:-1]:
            total += 1
            on_band += mask[int(round(y)), int(round(min(x, 639)))] > 0
    assert distant >= 5 and from_bottom >= 3  # seen in the distance, then from the bottom
    assert on_band / total > 0.95
    # Without --fork: no branch.
    plain = TrailWalk(WalkSpec(seconds=4.0, size_wh=(640, 360), seed=4))
    assert plain.branch_line(30) is None
    assert (
        main(
            [
                "synth",
                "-o",
                str(tmp_path),
                "--seconds",
                "2",
                "--size",
                "320x180",
                "--fork",
                "--name",
                "f",
            ]
        )
        == 0
    )
    truth = read_labels(tmp_path / "f.truth.csv", (320, 180))
    assert max(len(f.paths) for f in truth.frames.values()) == 2
