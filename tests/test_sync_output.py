"""Sixel with synchronized output (issue 27, item 5): a terminal that answers DECRQM 2026
(foot, WezTerm, Windows Terminal, iTerm2 do) gets each frame step's text and picture in one
synchronized update; one that does not answer gets the picture without the sequences."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import shutil
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SYNC_START, SYNC_END = b"\x1b[?2026h", b"\x1b[?2026l"
DECRQM_2026 = b"\x1b[?2026$p"
DA1 = b"\x1b[c"
#: xterm as a VT340 answers the probe so: 256 registers, a 1000x1000 limit, sixel in DA1.
SIXEL_TERMINAL = b"\x1b[?1;0;256S\x1b[?2;0;1000;1000S\x1b[?63;1;2;4;6;9;15;16;22;28c"
SIXEL_IMAGE = re.compile(rb"\x1bP[0-9;]*q")


class Terminal:
    """A pty that answers as a sixel terminal, and DECRQM 2026 if ``sync``."""

    def __init__(self, folder: Path, sync: bool) -> None:
        master, slave = pty.openpty()
        # 114x25 cells of 8x16 px: the frame view is 80x23 cells, a 640x368-px picture.
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 25, 114, 912, 400))
        env = {**os.environ, "TERM": "xterm-256color", "COLORTERM": "truecolor"}
        env.pop("TMUX", None)
        cmd = [sys.executable, "-m", "tuilabel", "label", "trail.mp4", "--annotator", "s"]
        self.proc = subprocess.Popen(
            cmd, cwd=folder, stdin=slave, stdout=slave, stderr=slave, env=env,
            start_new_session=True,
        )  # fmt: skip
        os.close(slave)
        self.fd, self.sync = master, sync

    def read(self, quiet: float = 0.6, limit: float = 30.0) -> bytes:
        """Everything the app writes until it has been quiet for ``quiet`` seconds."""
        out, end = b"", time.monotonic() + limit
        while time.monotonic() < end:
            r, _, _ = select.select([self.fd], [], [], quiet)
            if not r:
                break
            try:
                data = os.read(self.fd, 1 << 20)
            except OSError:
                break
            out += data
            if DA1 in data:
                os.write(self.fd, SIXEL_TERMINAL)
            if self.sync and DECRQM_2026 in data:
                os.write(self.fd, b"\x1b[?2026;2$y")  # known, and reset: it can be used
            for _ in range(data.count(b"\x1b[6n")):
                os.write(self.fd, b"\x1b[1;1R")
        return out

    def close(self) -> None:
        os.write(self.fd, b"q")
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        os.close(self.fd)


@pytest.fixture
def folder(tmp_path):
    shutil.copy(ROOT / "sample_data" / "trail.mp4", tmp_path / "trail.mp4")
    return tmp_path


def _updates(data: bytes) -> list[bytes]:
    """The synchronized updates in ``data``, each from its start to its end."""
    return re.findall(re.escape(SYNC_START) + rb".*?" + re.escape(SYNC_END), data, re.S)


@pytest.mark.parametrize("sync", [True, False], ids=["answers DECRQM 2026", "does not"])
def test_a_sixel_frame_step_is_one_synchronized_update_where_the_terminal_has_them(folder, sync):
    term = Terminal(folder, sync)
    try:
        start = term.read(quiet=1.5)
        assert SIXEL_IMAGE.search(start), "no sixel picture: the probe was not answered?"
        for _ in range(3):
            os.write(term.fd, b".")
            step = term.read()
            assert SIXEL_IMAGE.search(step), "a frame step sent no picture"
            if sync:
                # Text and picture in one update: nothing of the step outside it but the
                # position query that follows a frame (and nothing after the picture).
                updates = _updates(step)
                assert updates and any(SIXEL_IMAGE.search(u) for u in updates)
                outside = re.sub(
                    re.escape(SYNC_START) + rb".*?" + re.escape(SYNC_END), b"", step, flags=re.S
                )
                assert not SIXEL_IMAGE.search(outside)
                assert b"frame " in b"".join(u for u in updates if SIXEL_IMAGE.search(u))
            else:
                assert SYNC_START not in step and SYNC_END not in step
    finally:
        term.close()
