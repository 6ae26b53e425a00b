"""Labeler drawing speed, end to end: the real command in a pseudo-terminal.

    python bench/render.py [--steps 120] [--video sample_data/trail.mp4]

For each terminal size (160x45 and 240x67 cells) it starts ``tuilabel label`` in a pty of that
size (TERM=xterm-256color, COLORTERM=truecolor), answers Textual's query for synchronized
output, places a path, then presses ``.`` (next frame) and ``l`` (cursor right) --steps times
each. A key's time runs from writing it to the pty until the end of the screen update it
caused (the synchronized-update end sequence), so it covers key parsing, our rendering,
Textual's compositor and the escape codes; bytes are what the app wrote for that update.
Prints median and p90 per key. Targets: a frame step under 50 ms median at 160x45 and under
120 ms at 240x67; a cursor move under 17 ms.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import pty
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


class Pty:
    def __init__(self, cmd: list[str], size: tuple[int, int], cwd: Path) -> None:
        master, slave = pty.openpty()
        cols, rows = size
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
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


def measure(video: Path, size: tuple[int, int], steps: int) -> dict[str, tuple]:
    cmd = [sys.executable, "-m", "tuilabel", "label", str(video), "--annotator", "bench"]
    term = Pty(cmd, size, video.parent)
    try:
        term.drain(quiet=1.0)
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=120)
    ap.add_argument("--video", type=Path, default=ROOT / "sample_data" / "trail.mp4")
    args = ap.parse_args()
    for size, target in (((160, 45), 50), ((240, 67), 120)):
        with tempfile.TemporaryDirectory() as tmp:
            video = Path(tmp) / args.video.name
            shutil.copy(args.video, video)
            res = measure(video, size, args.steps)
        for name, (med, p90, nbytes) in res.items():
            goal = target if name == "frame step" else 17
            print(
                f"{size[0]}x{size[1]} {name:11s}: median {med:6.1f} ms, p90 {p90:6.1f} ms "
                f"(target < {goal} ms median); {nbytes / 1024:6.1f} KiB written per update"
            )


if __name__ == "__main__":
    main()
