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
