"""The labeler in a real terminal: xterm as a VT340 (sixel, 256 colour registers) under Xvfb,
driven by xdotool, looked at through ImageMagick's screenshots.

What a user sees is asserted in pixels: the frame where the layout puts it, pixel-exact to the
source frame in the fixed palette; a frame step shows the next frame; a point placed and moved
shows its dot where it went; the help dialog covers the picture and, once closed, the picture
is back; the status bar's row is intact and nothing has scrolled (an image one row too low
would scroll xterm's screen and shift everything by a cell).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from xvfb import labeler_script, screenshot, settled, video_frame, window_size, xvfb

from tuilabel.tui import sixel
from tuilabel.tui.overlay import POINT, SELECTED, Fit, frame_image
from tuilabel.tui.widgets import PREVIEW_STILL_SECONDS, STATUS_ROWS

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ("Xvfb", "xterm", "xdotool", "import")
missing = [t for t in TOOLS if shutil.which(t) is None]
pytestmark = pytest.mark.skipif(
    bool(missing),
    reason=f"needs {', '.join(missing)} (Debian: xvfb, xterm, xdotool, imagemagick)",
)
COLS, ROWS = 160, 45
SIDE = 34  # LabelScreen #side width
SCREEN = (1100, 700)


@pytest.fixture(scope="module")
def display():
    yield from xvfb(SCREEN, 90, 140)


#: The sixel terminals the drawing test runs in: xterm as a VT340, and mlterm (a sixel
#: terminal of its own lineage: its sixel scrolling, palette and cursor after an image are
#: its own code).
SIXEL_TERMINALS = {
    "xterm": lambda run: [
        "xterm", "-ti", "vt340", "-bg", "black", "-fg", "white",
        "-xrm", "XTerm*numColorRegisters: 256", "-geometry", f"{COLS}x{ROWS}+0+0", "-e", run,
    ],
    "mlterm": lambda run: [
        "mlterm", "--bg=black", "--fg=white", "--sb=false", "--fontsize=12",
        f"--geometry={COLS}x{ROWS}+0+0", "-e", run,
    ],
}  # fmt: skip


class XTerm:
    def __init__(self, display: str, tmp: Path, program: str = "xterm") -> None:
        self.env = {**os.environ, "DISPLAY": display}
        self.env.pop("TMUX", None)
        self.video = tmp / "trail.mp4"
        shutil.copy(ROOT / "sample_data" / "trail.mp4", self.video)
        cfg = tmp / "config.toml"
        cfg.write_text("[settings]\nfine_palette_seconds = 0\n")  # the fixed palette only
        run, self.winsize = labeler_script(tmp, f"{self.video} --annotator xt --config {cfg}")
        self.program = program
        self.proc = subprocess.Popen(
            SIXEL_TERMINALS[program](str(run)),
            env=self.env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    def shot(self) -> np.ndarray:
        return screenshot(self.env)

    def settled(self, timeout: float = 20.0, ready=None) -> np.ndarray:
        """A screenshot once the screen has stopped changing (and ``ready(shot)`` holds):
        two alike more than PREVIEW_STILL_SECONDS apart, so that a picture sent as a preview
        has been sent again at full resolution."""
        return settled(self.env, timeout, ready, every=PREVIEW_STILL_SECONDS + 0.2)

    def key(self, *names: str) -> None:
        for name in names:
            subprocess.run(["xdotool", "key", name], env=self.env, check=True)
            time.sleep(0.05)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.key("q")
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()


@pytest.fixture
def xterm(display, tmp_path):
    term = XTerm(display, tmp_path)
    yield term
    term.close()


@pytest.fixture(params=list(SIXEL_TERMINALS))
def sixel_term(request, display, tmp_path):
    if shutil.which(request.param) is None:
        pytest.skip(f"needs {request.param} (Debian: {request.param})")
    term = XTerm(display, tmp_path, request.param)
    yield term
    term.close()


def _layout(term: XTerm):
    cols, rows, xpix, ypix = window_size(term.winsize, term.proc, f"{term.program} (no font?)")
    assert (cols, rows) == (COLS, ROWS)
    cw, ch = xpix // cols, ypix // rows
    view = ((COLS - SIDE) * cw, (ROWS - 1 - STATUS_ROWS) * ch)
    return (cw, ch), view


def _find_origin(shot: np.ndarray, want: np.ndarray, box) -> tuple[int, int] | None:
    x0, y0, x1, y1 = box
    for dy in range(0, 6):
        for dx in range(0, 6):
            if np.array_equal(shot[y0 + dy : y1 + dy, x0 + dx : x1 + dx], want[y0:y1, x0:x1]):
                return dx, dy
    return None


def _origin(shot: np.ndarray, want: np.ndarray, box) -> tuple[int, int]:
    """Where the terminal's text area starts in the screenshot (xterm's border): the offset at
    which the expected pixels of ``box`` (x0, y0, x1, y1 in picture pixels) match exactly."""
    found = _find_origin(shot, want, box)
    if found is not None:
        return found
    Image.fromarray(shot).save("/tmp/xterm-failed.png")
    raise AssertionError(
        "the frame's pixels are nowhere near where the layout puts them "
        "(screenshot: /tmp/xterm-failed.png)"
    )


def _expected(term: XTerm, k: int, fit: Fit) -> np.ndarray:
    return sixel.shown_fixed(frame_image(video_frame(term.video, k), fit))


def _sample_box(fit: Fit) -> tuple[int, int, int, int]:
    """Bottom-left of the image: far from the cursor, the horizon and the points we place."""
    ox, oy = fit.offset
    iw, ih = fit.image_wh
    return ox + 4, oy + int(ih * 0.62), ox + int(iw * 0.3), oy + int(ih * 0.95)


def _dots(shot, origin, fit) -> np.ndarray:
    """Pixels of the frame area in the colour of a point (placed or grabbed)."""
    dx, dy = origin
    vw, vh = fit.view_wh
    area = shot[dy : dy + vh, dx : dx + vw]
    mask = np.zeros(area.shape[:2], bool)
    for colour in (POINT, SELECTED):
        want = sixel.shown_fixed(np.array([[colour]], np.uint8))[0, 0]
        mask |= (area == want).all(axis=-1)
    return np.argwhere(mask)


def test_labeler_draws_sixel_frames_in_xterm(sixel_term):
    xterm = sixel_term
    (cw, ch), view = _layout(xterm)
    fit = Fit((1280, 720), view)
    box = _sample_box(fit)
    want = _expected(xterm, 0, fit)
    shot = xterm.settled(ready=lambda s: _find_origin(s, want, box) is not None)
    origin = _origin(shot, want, box)
    dx, dy = origin
    assert dy <= 4, "the screen scrolled"

    def region(img, b):
        x0, y0, x1, y1 = b
        return img[y0 + dy : y1 + dy, x0 + dx : x1 + dx]

    # The status bar (the rows above the footer): text on the panel colour, not picture.
    rows = slice(dy + (ROWS - 1 - STATUS_ROWS) * ch, dy + (ROWS - 1) * ch)
    status = shot[rows, dx : dx + COLS * cw]
    colours, counts = np.unique(status.reshape(-1, 3), axis=0, return_counts=True)
    panel = colours[np.argmax(counts)]
    assert counts.max() > 0.5 * status.shape[0] * status.shape[1]
    assert panel.tolist() != [0, 0, 0]

    # A frame step: the next frame, exact, at the same place.
    xterm.key("period")
    shot = xterm.settled()
    np.testing.assert_array_equal(
        region(shot, box), _expected(xterm, 1, fit)[box[1] : box[3], box[0] : box[2]]
    )
    assert (status == shot[rows, dx : dx + COLS * cw]).mean() > 0.8

    # A point placed, grabbed and moved up: its dot goes with it.
    xterm.key("space")
    shot = xterm.settled()
    before = _dots(shot, origin, fit)
    assert len(before)
    xterm.key("Tab", *["k"] * 6, "Return")
    shot = xterm.settled()
    after = _dots(shot, origin, fit)
    assert len(after)
    moved = before[:, 0].mean() - after[:, 0].mean()
    # Six presses up, each one cell's width of the frame (the arrow keys' step).
    assert 5 * cw <= moved <= 7 * cw, moved

    # Help covers the picture; closed, the picture is back, exact.
    xterm.key("question")
    shot = xterm.settled()
    centre = (view[0] // 2, view[1] // 2)
    pic_now = _expected(xterm, 1, fit)
    cx, cy = centre
    covered = shot[dy + cy - 20 : dy + cy + 20, dx + cx - 20 : dx + cx + 20]
    assert not np.array_equal(covered, pic_now[cy - 20 : cy + 20, cx - 20 : cx + 20])
    xterm.key("Escape")
    shot = xterm.settled()
    np.testing.assert_array_equal(region(shot, box), pic_now[box[1] : box[3], box[0] : box[2]])
    assert _origin(shot, pic_now, box) == origin  # nothing scrolled


#: Queries written to the labeler's own tty: xterm answers each into the labeler's input,
#: as a terminal does that answers twice, or after the probe's deadline.
QUERIES = {
    "DA1": b"\x1b[c",
    "DSR status": b"\x1b[5n",
    "DSR cursor": b"\x1b[6n",
    "DECRQM 2026": b"\x1b[?2026$p",
    "XTSMGRAPHICS": b"\x1b[?1;1;0S",
    "CSI 14 t": b"\x1b[14t",
    "XTVERSION": b"\x1b[>0q",
    "OSC 11": b"\x1b]11;?\x1b\\",
}


def test_replies_xterm_sends_at_any_time_are_not_taken_for_keys(xterm):
    """xterm's answers to every kind of query, arriving while the labeler runs, change
    nothing: no screen opens (q still quits), no key is lost or added (the schema counts
    the two keys pressed), and the label file holds just the point placed."""
    _layout(xterm)
    xterm.settled()
    labeler = subprocess.run(
        ["pgrep", "-P", str(xterm.proc.pid)], capture_output=True, text=True, check=True
    ).stdout.split()[0]
    tty = os.readlink(f"/proc/{labeler}/fd/0")
    with open(tty, "wb", buffering=0) as out:
        for query in QUERIES.values():
            out.write(query)
            time.sleep(0.05)
    xterm.settled()
    xterm.key("space", "q")
    xterm.proc.wait(timeout=15)
    from tuilabel.core.labels import read_labels
    from tuilabel.core.schema import read_schema

    labels = read_labels(xterm.video.parent / "trail.xt.labels.csv")
    assert sorted(labels.frames) == [0] and len(labels[0].paths[0]) == 1
    (row,) = read_schema(xterm.video.parent / "schema.csv")
    assert row.keys == 2
