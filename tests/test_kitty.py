"""The labeler in a real kitty (kitty graphics) under Xvfb: Mesa's software OpenGL, keys by
xdotool, screenshots by ImageMagick.

Asserted in pixels, as for xterm (tests/test_xterm.py): the frame where the layout puts it,
exact (kitty shows our RGB as sent); the side panel and the status row the same pixels as a
half-block run given the same keys in the same kitty (the panel had turned dark red and kept
old text under new when pictures lay under the text); the loupe drawn from the first frame
on; a frame step; help opened and closed, the picture back.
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
from xvfb import labeler_script, settled, video_frame, window_size, xvfb

from tuilabel.tui.overlay import Fit, frame_image
from tuilabel.tui.widgets import STATUS_ROWS

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ("Xvfb", "kitty", "xdotool", "import")
missing = [t for t in TOOLS if shutil.which(t) is None]
pytestmark = pytest.mark.skipif(
    bool(missing),
    reason=f"needs {', '.join(missing)} (Debian: xvfb, kitty, xdotool, imagemagick)",
)
SIDE = 34  # LabelScreen #side width
LOUPE_ROWS = 16  # Loupe height
SCREEN = (1400, 900)
WINDOW = (1300, 800)
KEYS = ["space", *["Up"] * 5, "space", *["Up"] * 5, "space", *["Up"] * 4, "space"]


@pytest.fixture(scope="module")
def display():
    yield from xvfb(SCREEN, 140, 190)


class Kitty:
    """A kitty window running the labeler with ``render``."""

    def __init__(self, display: str, tmp: Path, render: str) -> None:
        self.env = {**os.environ, "DISPLAY": display, "LIBGL_ALWAYS_SOFTWARE": "1"}
        for var in ("TMUX", "KITTY_WINDOW_ID", "TERM"):
            self.env.pop(var, None)
        tmp.mkdir(parents=True, exist_ok=True)
        self.video = tmp / "trail.mp4"
        shutil.copy(ROOT / "sample_data" / "trail.mp4", self.video)
        run, self.winsize = labeler_script(tmp, f"{self.video} --annotator kt --render {render}")
        self.proc = subprocess.Popen(
            ["kitty", "--config", "NONE", "-o", f"initial_window_width={WINDOW[0]}",
             "-o", f"initial_window_height={WINDOW[1]}", "-o", "remember_window_size=no",
             "-o", "font_size=10", "-o", "window_padding_width=0", "-o", "cursor_blink_interval=0",
             "-o", "background=#000000", "-o", "foreground=#ffffff", str(run)],
            env=self.env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
        self.window = ""

    def layout(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """((columns, rows), (cell width, cell height)) once the labeler has started."""
        cols, rows, xpix, ypix = window_size(
            self.winsize, self.proc, "kitty (no OpenGL?)", timeout=15
        )
        if not xpix or not ypix:
            pytest.skip("kitty reported no window size in pixels")
        found = subprocess.run(
            ["xdotool", "search", "--class", "kitty"], env=self.env, capture_output=True, text=True
        ).stdout.split()
        self.window = found[-1] if found else ""
        return (cols, rows), (xpix // cols, ypix // rows)

    def settled(self, timeout: float = 25.0, ready=None) -> np.ndarray:
        return settled(self.env, timeout, ready, every=0.3)

    def key(self, *names: str) -> None:
        target = ["--window", self.window] if self.window else []
        for name in names:
            subprocess.run(["xdotool", "key", *target, name], env=self.env, check=True)
            time.sleep(0.08)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.key("q")
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()


def _box(fit: Fit) -> tuple[int, int, int, int]:
    """Bottom-left of the image: far from the cursor, the horizon and the points placed."""
    ox, oy = fit.offset
    iw, ih = fit.image_wh
    return ox + 4, oy + int(ih * 0.62), ox + int(iw * 0.3), oy + int(ih * 0.95)


def _origin(shot, want, box) -> tuple[int, int] | None:
    """Where kitty's text area starts on the screen: the offset at which the expected
    pixels of ``box`` match exactly (None: nowhere near where the layout puts them)."""
    for dy in range(0, 9):
        for dx in range(0, 9):
            if np.array_equal(_region(shot, box, (dx, dy)), _region(want, box)):
                return dx, dy
    return None


def _region(img, box, origin=(0, 0)):
    x0, y0, x1, y1 = box
    dx, dy = origin
    return img[y0 + dy : y1 + dy, x0 + dx : x1 + dx]


def _panel(shot, size, cell, origin) -> np.ndarray:
    """The side panel under the loupe, and the footer's row (no renderer name, no clock)."""
    (cols, rows), (cw, ch), (dx, dy) = size, cell, origin
    above = rows - 1 - STATUS_ROWS  # the rows above the status bar and the footer
    info = shot[dy + LOUPE_ROWS * ch : dy + above * ch, dx + (cols - SIDE) * cw : dx + cols * cw]
    footer = shot[dy + (rows - 1) * ch : dy + rows * ch, dx : dx + (cols - SIDE) * cw]
    return np.concatenate([info.reshape(-1, 3), footer.reshape(-1, 3)])


def test_labeler_draws_kitty_pictures_and_clean_text_in_a_real_kitty(display, tmp_path):
    half = Kitty(display, tmp_path / "half", "halfblock")
    try:
        size, cell = half.layout()
        half.settled()
        half.key(*KEYS)
        half_shot = half.settled()
    finally:
        half.close()
    term = Kitty(display, tmp_path / "kitty", "kitty")
    try:
        size2, cell2 = term.layout()
        assert (size2, cell2) == (size, cell)
        (cols, rows), (cw, ch) = size, cell
        fit = Fit((1280, 720), ((cols - SIDE) * cw, (rows - 1 - STATUS_ROWS) * ch))
        box = _box(fit)
        want = frame_image(video_frame(term.video, 0), fit)
        shot = term.settled(ready=lambda s: _origin(s, want, box) is not None)
        # The frame, exact, where the layout puts it.
        origin = _origin(shot, want, box)
        if origin is None:
            Image.fromarray(shot).save("/tmp/kitty-failed.png")
        assert origin is not None, (
            "the frame is not where the layout puts it (/tmp/kitty-failed.png)"
        )
        # The loupe is drawn from the first frame on (it was black until the first edit).
        dx, dy = origin
        loupe = shot[dy + ch : dy + (LOUPE_ROWS - 1) * ch,
                     dx + (cols - SIDE + 2) * cw : dx + (cols - 2) * cw]  # fmt: skip
        assert loupe.std() > 10 and loupe.mean() > 40
        term.key(*KEYS)
        shot = term.settled()
        # The panel's text and colours as the half-block run has them, pixel for pixel.
        same = (_panel(shot, size, cell, origin) == _panel(half_shot, size, cell, origin)).all(-1)
        if same.mean() < 0.999:
            Image.fromarray(shot).save("/tmp/kitty-failed.png")
            Image.fromarray(half_shot).save("/tmp/kitty-halfblock.png")
        assert same.mean() >= 0.999, f"{100 * (1 - same.mean()):.2f} % of the panel differs"
        # A frame step: the next frame, exact.
        term.key("period")
        want1 = frame_image(video_frame(term.video, 1), fit)
        shot = term.settled(ready=lambda s: _origin(s, want1, box) == origin)
        assert _origin(shot, want1, box) == origin
        # Help covers the picture; closed, the picture is back, exact, where it was.
        term.key("question")
        shot = term.settled()
        assert _origin(shot, want1, box) is None
        term.key("Escape")
        shot = term.settled(ready=lambda s: _origin(s, want1, box) == origin)
        assert _origin(shot, want1, box) == origin
    finally:
        term.close()
