"""What the real-terminal tests share: an X display of their own (Xvfb), and screenshots of
it (ImageMagick's ``import``) taken until the screen has stopped changing."""

from __future__ import annotations

import io
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image


def free_display(first: int, last: int) -> int:
    """An X display number in ``first .. last`` that no server holds."""
    for n in range(first, last):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError("no free X display number")


def xvfb(screen_wh: tuple[int, int], first: int, last: int) -> Iterator[str]:
    """An Xvfb server for a module's tests (a fixture's body): yields ``:N``; skips where it
    does not start."""
    n = free_display(first, last)
    server = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", f"{screen_wh[0]}x{screen_wh[1]}x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    sock = Path(f"/tmp/.X11-unix/X{n}")
    for _ in range(100):
        if sock.exists():
            break
        time.sleep(0.05)
    else:
        server.kill()
        pytest.skip("Xvfb did not start")
    yield f":{n}"
    server.terminate()
    server.wait(timeout=10)


def screenshot(env: dict) -> np.ndarray:
    """The whole X screen, RGB."""
    png = subprocess.run(
        ["import", "-window", "root", "png:-"], env=env, capture_output=True, check=True
    ).stdout
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def settled(
    env: dict,
    timeout: float = 20.0,
    ready: Callable[[np.ndarray], bool] | None = None,
    every: float = 0.25,
) -> np.ndarray:
    """A screenshot once the screen has stopped changing (and ``ready(shot)`` holds)."""
    end = time.monotonic() + timeout
    last = screenshot(env)
    while time.monotonic() < end:
        time.sleep(every)
        now = screenshot(env)
        if np.array_equal(now, last) and (ready is None or ready(now)):
            return now
        last = now
    return last


def labeler_script(folder: Path, label_args: str) -> tuple[Path, Path]:
    """A script for a terminal to run: it writes the window's size (cells and pixels, as the
    labeler's probe reads it) to ``winsize.txt``, then runs ``tuilabel label label_args``.
    Returns (script, the size file)."""
    import sys

    root = Path(__file__).resolve().parents[1]
    winsize, run = folder / "winsize.txt", folder / "run.sh"
    py = sys.executable
    run.write_text(
        "#!/bin/sh\n"
        f"cd {root}\n"
        f'{py} -c "from tuilabel.tui.probe import window_pixels; '
        f'print(*window_pixels(0))" > {winsize}\n'
        f"exec {py} -m tuilabel label {label_args}\n"
    )
    run.chmod(0o755)
    return run, winsize


def window_size(winsize: Path, proc: subprocess.Popen, what: str, timeout: float = 10.0):
    """(columns, rows, width px, height px) the script wrote; skips the test (naming
    ``what``) when the terminal exits at once or does not run the script in time."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if winsize.exists() and winsize.read_text().strip():
            return tuple(int(v) for v in winsize.read_text().split())
        if proc.poll() is not None:
            pytest.skip(f"{what} exited at once (status {proc.returncode})")
        time.sleep(0.05)
    pytest.skip(f"{what} did not start its command within {timeout:g} s")


def video_frame(video: Path, k: int) -> np.ndarray:
    """Frame ``k`` of ``video`` as OpenCV decodes it (BGR)."""
    import cv2

    cap = cv2.VideoCapture(str(video))
    cap.set(cv2.CAP_PROP_POS_FRAMES, k)
    ok, bgr = cap.read()
    cap.release()
    assert ok
    return bgr
