"""Frame hints: the measures, the flags against each video's own level, the flags against the
generator's truth, and ``tuilabel hints``."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import noise_frames

from tuilabel.core import hints as H
from tuilabel.core.frames import ArrayFrames, open_frames
from tuilabel.synth import WalkSpec, write_walk


def _m(frame, sharp=100.0, glare=0.0, spots=0):
    return H.FrameMeasure(frame, sharp, glare, spots, 0.5, 0.0)


def test_flags_are_judged_against_the_videos_own_level():
    ms = [_m(i, glare=0.30, spots=8) for i in range(40)]  # a white sky, clouds: all along
    ms[10] = _m(10, sharp=40.0, glare=0.30, spots=8)  # blurred: 0.4 of the median
    ms[20] = _m(20, sharp=70.0, glare=0.30, spots=8)  # 0.7: not blurred enough
    ms[30] = _m(30, glare=0.33, spots=8)  # glare 0.03 above its level
    ms[31] = _m(31, glare=0.30, spots=15)  # 7 more spots than usual
    flags = {h.frame: h.flags for h in H.judge(ms) if h.flags}
    assert flags == {10: ("motion_blur",), 30: ("glare",), 31: ("bright_spots",)}
    assert H.suggested_issues(H.judge(ms)) == []  # one frame each: not an issue of the video


def test_measures_see_blur_saturation_and_shift():
    frames = noise_frames(3, size_wh=(640, 360), drift=(4.0, 0.0))
    sharp = H.Measurer((640, 360))
    m0 = sharp.measure(0, frames[0])
    m1 = sharp.measure(1, frames[1])
    assert m1.motion_px == pytest.approx(4.0, abs=0.6)  # the texture moved 4 px
    blurred = cv2.blur(frames[2], (9, 1))
    m2 = sharp.measure(2, blurred)
    assert m2.sharpness < 0.5 * m0.sharpness
    bright = frames[0].copy()
    bright[20:120, 100:300] = 255  # one large saturated region: 200x100 of 640x360
    m3 = H.Measurer((640, 360)).measure(0, bright)
    assert m3.glare == pytest.approx(200 * 100 / (640 * 360), rel=0.1) and m3.bright_spots == 0


@pytest.fixture(scope="module")
def troubled(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hints")
    spec = WalkSpec(seconds=4, size_wh=(1280, 720), seed=21, glare=True, blur=True)
    return write_walk(spec, tmp, "w")


def test_flags_find_the_generators_glare_and_blur(troubled):
    """On a walk not used to choose the thresholds: the frames where the generator's blur is
    5 px or longer, or its glare strength 0.5 or more, and only those."""
    with open(troubled.camera, newline="") as fh:
        cam = {int(r["frame"]): r for r in csv.DictReader(fh)}
    with open_frames(troubled.video) as src:
        hints = H.video_hints(src)
    blur = {h.frame for h in hints if "motion_blur" in h.flags}
    glare = {h.frame for h in hints if "glare" in h.flags}
    true_blur = {f for f, r in cam.items() if float(r["blur_px"]) >= 5}
    true_glare = {f for f, r in cam.items() if float(r["glare"]) >= 0.5}
    assert true_blur and true_glare
    for got, want in ((blur, true_blur), (glare, true_glare)):
        assert len(got & want) / len(got) >= 0.9 and len(got & want) / len(want) >= 0.9


def test_hints_command_writes_one_row_per_frame(troubled, tmp_path):
    out = tmp_path / "h.csv"
    r = subprocess.run(
        [sys.executable, "-m", "tuilabel", "hints", str(troubled.video), "-o", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "the frames suggest: motion_blur, glare" in r.stdout
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(H.COLUMNS) and len(rows) == 120
    assert rows[0]["motion_px"] == "" and rows[1]["motion_px"] != ""
    for row in rows:
        assert set(filter(None, row["flags"].split(";"))) <= set(H.FLAGS)
    r = subprocess.run(
        [sys.executable, "-m", "tuilabel", "hints", str(troubled.video), "-o", str(troubled.video)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and "is also an input" in r.stderr


def test_a_frame_that_fails_to_decode_is_left_out():
    class Broken(ArrayFrames):
        def _decode(self, idx):
            if idx == 2:
                from tuilabel.core.errors import FrameDecodeError

                raise FrameDecodeError("x", idx, "bad")
            return super()._decode(idx)

    hints = H.video_hints(Broken(noise_frames(5, size_wh=(160, 120))))
    assert [h.frame for h in hints] == [0, 1, 3, 4]
    assert np.isnan(hints[2].motion_px)  # no motion across the gap


# --------------------------------------------------------------------------- kept hints

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def _hint_lists(draw):
    """Hints as ``tuilabel hints`` writes them: values at the row's precision."""
    frames = sorted(draw(st.sets(st.integers(0, 10**6), max_size=8)))
    out = []
    for f in frames:
        motion = draw(
            st.one_of(st.just(float("nan")), st.integers(0, 10**5).map(lambda v: v / 100))
        )
        flags = tuple(x for x in H.FLAGS if draw(st.booleans()))
        out.append(
            H.FrameHint(
                f,
                draw(st.integers(0, 10**8)) / 100,
                draw(st.integers(0, 10**5)) / 1000,
                draw(st.integers(0, 10**4)) / 10**4,
                draw(st.integers(0, 10**4)),
                draw(st.integers(0, 1000)) / 1000,
                motion,
                flags,
            )
        )
    return out


@settings(max_examples=60, deadline=None)
@given(_hint_lists())
def test_hints_files_read_back_as_written(tmp_path_factory, hints):
    """What `tuilabel hints -o` and the labeler's cache write, read_hints reads back."""
    f = tmp_path_factory.mktemp("h") / "h.csv"
    f.write_text(H.format_hints(hints))
    back = H.read_hints(f)
    assert [h.row() for h in back] == [h.row() for h in hints]
    assert [h.flags for h in back] == [h.flags for h in hints]


def test_the_command_s_hints_file_reads_back(tmp_path):
    """`tuilabel hints -o` of the sample clip reads back as the pass measured it."""
    clip = Path(__file__).resolve().parents[1] / "sample_data" / "trail.mp4"
    out = tmp_path / "h.csv"
    r = subprocess.run([sys.executable, "-m", "tuilabel", "hints", str(clip), "-o", str(out)],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    with open_frames(clip) as src:
        direct = H.video_hints(src)
    back = H.read_hints(out)
    assert [h.row() for h in back] == [h.row() for h in direct] and any(h.flags for h in back)


@pytest.mark.parametrize(
    ("line", "says"),
    [
        ("3,1.00,1.000,0.0000,0,0.500,,haze", "flags 'haze', expected some of motion_blur"),
        ("3,1.00,1.000,0.0000,0,0.500", "6 fields, expected 8"),
        ("3,x,1.000,0.0000,0,0.500,,", "could not convert string to float: 'x'"),
        ("1,1.00,1.000,0.0000,0,0.500,,", "frame 1 after frame 2"),
        ("3,nan,1.000,0.0000,0,0.500,,", "a measure that is not a finite number"),
    ],
)
def test_a_hints_file_row_that_is_not_one_is_named_by_line(tmp_path, line, says):
    f = tmp_path / "h.csv"
    f.write_text(",".join(H.COLUMNS) + "\n2,1.00,1.000,0.0000,0,0.500,,glare\n" + line + "\n")
    with pytest.raises(H.HintsFileError, match=rf"h\.csv:3: .*{says[:20]}"):
        H.read_hints(f)
