"""Labeler drawing speed, end to end: the real command in a pseudo-terminal.

    python bench/render.py [--steps 120] [--video sample_data/trail.mp4]
                           [--only halfblock|sixel|full]

Half blocks: for each terminal size (160x45 and 240x67 cells) it starts ``tuilabel label
--render halfblock`` in a pty of that size (TERM=xterm-256color, COLORTERM=truecolor).
Sixel: ``tuilabel label`` (``--render auto``) in a pty that answers the probe as xterm started
as a VT340 does (DA1 with 4, 256 colour registers; replies recorded from xterm 397), with
8x16-pixel cells and a size whose frame view holds a 640x360 picture.

It answers Textual's query for synchronized output, places a path, then presses ``.`` (next
frame) and ``l`` (cursor right) --steps times each. A key's time runs from writing it to the
pty until the end of the screen update it caused (the synchronized-update end sequence, which
comes after the sixel image in the same update), so it covers key parsing, our rendering and
encoding, Textual's compositor and the escape codes; bytes are what the app wrote for that
update. Prints median and p90 per key. Targets (issue 10): half blocks, a frame step under
40 ms median at 160x45 and under 90 ms at 240x67; sixel at 640x360, a frame step under 60 ms,
a cursor move under 25 ms, at most 160 KiB per frame. ``full`` (issue 27): half blocks and
sixel in a 200x50-cell terminal of 7x14-px cells, where the sixel frame picture is 1162x672
(targets: a sixel step at most 1.5x the half-block step, at most 200 KiB).
"""

from __future__ import annotations

import argparse
import fcntl
import os
import pty
import re
import select
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import termios
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SYNC_END = b"\x1b[?2026l"
SYNC_QUERY = b"\x1b[?2026$p"
SYNC_REPLY = b"\x1b[?2026;2$y"  # "mode known, reset": the app may use it


DA1_QUERY = b"\x1b[c"
DSR_QUERY = b"\x1b[6n"  # cursor position report
XTERM_SIXEL = b"\x1b[?1;0;256S\x1b[?2;0;1000;1000S\x1b[?63;1;2;4;6;9;15;16;22;28c"


class Pty:
    def __init__(
        self,
        cmd: list[str],
        size: tuple[int, int],
        cwd: Path,
        cell_px: tuple[int, int] = (0, 0),
        reply: bytes = b"",
    ) -> None:
        master, slave = pty.openpty()
        cols, rows = size
        px = struct.pack("HHHH", rows, cols, cols * cell_px[0], rows * cell_px[1])
        fcntl.ioctl(slave, termios.TIOCSWINSZ, px)
        self.reply = reply
        env = {**os.environ, "TERM": "xterm-256color", "COLORTERM": "truecolor"}
        self.proc = subprocess.Popen(
            cmd, stdin=slave, stdout=slave, stderr=slave, cwd=cwd, env=env, start_new_session=True
        )
        os.close(slave)
        self.fd = master

    def read(self, timeout: float) -> bytes:
        r, _, _ = select.select([self.fd], [], [], timeout)
        if not r:
            return b""
        try:
            data = os.read(self.fd, 1 << 20)
        except OSError:
            return b""
        if SYNC_QUERY in data:
            os.write(self.fd, SYNC_REPLY)
        if self.reply and DA1_QUERY in data:
            os.write(self.fd, self.reply)
        for _ in range(data.count(DSR_QUERY)):  # as every terminal does
            os.write(self.fd, b"\x1b[1;1R")
        return data

    def drain(self, quiet: float = 0.3, limit: float = 30.0) -> bytes:
        """Read until the app has been quiet for ``quiet`` seconds."""
        out, end = b"", time.monotonic() + limit
        while time.monotonic() < end:
            data = self.read(quiet)
            if not data:
                break
            out += data
        return out

    def key(self, k: bytes, settle: float = 0.02) -> tuple[float, int]:
        """Press ``k``; (ms until its update was written, bytes written)."""
        t0 = time.perf_counter()
        os.write(self.fd, k)
        got, t_end, deadline = b"", None, t0 + 10
        while time.perf_counter() < deadline:
            data = self.read(settle if t_end else 5.0)
            if not data:
                if t_end is not None:
                    break
                continue
            tail = got[-len(SYNC_END) :]
            got += data
            if SYNC_END in tail + data:  # the sequence may straddle two reads
                t_end = time.perf_counter()
        if t_end is None:
            raise RuntimeError(f"no screen update after key {k!r}")
        return (t_end - t0) * 1000, len(got)

    def close(self) -> None:
        os.write(self.fd, b"q")
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        os.close(self.fd)


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def measure(
    video: Path,
    size: tuple[int, int],
    steps: int,
    sixel: bool = False,
    cell_px: tuple[int, int] | None = None,
) -> dict[str, tuple]:
    cmd = [sys.executable, "-m", "tuilabel", "label", str(video), "--annotator", "bench"]
    if sixel:
        cell = cell_px or CELL_PX
        # xterm's answer, with a graphics geometry as large as the window (its default
        # 1000x1000 would cap a full-screen picture).
        geometry = b"\x1b[?2;0;%d;%dS" % (size[0] * cell[0], size[1] * cell[1])
        reply = XTERM_SIXEL.replace(b"\x1b[?2;0;1000;1000S", geometry)
        term = Pty(cmd, size, video.parent, cell, reply)
    else:
        term = Pty(cmd + ["--render", "halfblock"], size, video.parent)
    try:
        start = term.drain(quiet=1.0)
        if sixel:
            m = re.search(rb'\x1bP0;1;0q"1;1;(\d+);(\d+)', start)
            if not m:
                raise RuntimeError("the app drew no sixel picture: did the probe fail?")
            print(f"sixel picture {int(m.group(1))}x{int(m.group(2))} pixels")
        for k in b"  kkkk kkkk ":  # three points: the overlay is drawn on every frame
            term.key(bytes([k]))
        term.drain()
        out = {}
        for key, name in ((b".", "frame step"), (b"l", "cursor move")):
            times, sizes = [], []
            for i in range(steps):
                if key == b"l" and i % 30 == 29:
                    for _ in range(29):
                        term.key(b"h")
                ms, nbytes = term.key(key)
                times.append(ms)
                sizes.append(nbytes)
            out[name] = (statistics.median(times), pct(times, 0.9), statistics.median(sizes))
        return out
    finally:
        term.close()


CELL_PX = (8, 16)
#: A full-screen terminal: 200x50 cells of 7x14 px; the frame view is 166x48 cells,
#: a 1162x672-px picture.
FULL_SIZE, FULL_CELL_PX = (200, 50), (7, 14)
#: Terminal size for the sixel run: the frame view is 80x23 cells = 640x368 pixels.
SIXEL_SIZE = (114, 25)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=120)
    ap.add_argument("--video", type=Path, default=ROOT / "sample_data" / "trail.mp4")
    ap.add_argument("--only", choices=("halfblock", "sixel", "full"))
    args = ap.parse_args()
    runs = []
    if args.only in (None, "halfblock"):
        runs += [
            ("half blocks", (160, 45), False, 40, 17),
            ("half blocks", (240, 67), False, 90, 17),
        ]
    if args.only in (None, "sixel"):
        runs += [("sixel", SIXEL_SIZE, True, 60, 25)]
    if args.only in (None, "full"):
        # Issue 27: 200x50 cells of 7x14 px (1400x700), the frame picture 1162x672; the
        # half-block step in the same terminal is the yardstick (sixel <= 1.5x, <= 200 KiB).
        runs += [
            ("half blocks", FULL_SIZE, False, None, None),
            ("sixel", FULL_SIZE, True, None, None),
        ]
    full_steps = {}
    for label, size, sixel, step_goal, move_goal in runs:
        with tempfile.TemporaryDirectory() as tmp:
            video = Path(tmp) / args.video.name
            shutil.copy(args.video, video)
            cell = FULL_CELL_PX if size == FULL_SIZE else None
            res = measure(video, size, args.steps, sixel, cell)
        for name, (med, p90, nbytes) in res.items():
            goal = step_goal if name == "frame step" else move_goal
            target = f" (target < {goal} ms median)" if goal else ""
            print(
                f"{label} {size[0]}x{size[1]} {name:11s}: median {med:6.1f} ms, p90 "
                f"{p90:6.1f} ms{target}; {nbytes / 1024:6.1f} KiB written per update"
            )
        if size == FULL_SIZE:
            full_steps[sixel] = res["frame step"]
    if len(full_steps) == 2:
        (hb, _, _), (sx, _, sx_bytes) = full_steps[False], full_steps[True]
        print(
            f"full screen: sixel step / half-block step = {sx / hb:.2f} (target <= 1.5), "
            f"{sx_bytes / 1024:.1f} KiB (target <= 200)"
        )


if __name__ == "__main__":
    main()
