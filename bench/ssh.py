"""The labeler over a real SSH link: key-to-screen times and playback frames per second.

    python bench/ssh.py [--steps 40] [--mbit 10] [--rtt 40] [--play-seconds 6]

Starts OpenSSH's server on 127.0.0.1 (throw-away keys, a high port) behind a relay that limits
the link to --mbit Mbit/s with --rtt ms round trip (``bench/sshlink.py``), then, with and
without ``ssh -C``, runs ``ssh -tt … tuilabel label sample_data/trail.mp4 --render halfblock``
in a 160x45 pty (TERM=xterm-256color; SSH does not forward COLORTERM, so the app uses 256
colours, as it would for a user). It places a path, then measures:

* frame step (``.``) and cursor move (``l``): from writing the key to the end of the screen
  update it caused, as seen by the ssh client (so both ways over the link);
* playback (``p``): frames drawn per second as they reach the client;
* a key pressed during playback (``p`` again, to stop): time until the status line says
  ``ready`` — frames are dropped by the clock, never queued behind the key.

Targets (issue 10) over 10 Mbit/s and 40 ms: frame step < 150 ms median, cursor move < 80 ms,
playback >= 10 frames/s with ``-C``; the key during playback answered within 150 ms.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from render import SYNC_END, Pty, pct  # noqa: E402
from sshlink import SshLink, missing  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def start(link: SshLink, video: Path, compress: bool, size=(160, 45)) -> Pty:
    remote = (
        f"cd {video.parent} && exec {sys.executable} -m tuilabel label {video.name} "
        "--annotator ssh --render halfblock"
    )
    term = Pty(link.command(remote, compress), size, ROOT)
    term.drain(quiet=2.0, limit=60)
    return term


def keys(term: Pty, key: bytes, n: int) -> tuple[float, float, float]:
    times, sizes = [], []
    for i in range(n):
        if key == b"l" and i % 30 == 29:
            for _ in range(29):
                term.key(b"h")
        ms, nbytes = term.key(key, settle=0.05)
        times.append(ms)
        sizes.append(nbytes)
    return statistics.median(times), pct(times, 0.9), statistics.median(sizes)


def playback(term: Pty, seconds: float) -> tuple[float, float]:
    """(frames per second reaching the client, ms from a key during playback to its answer)."""
    term.key(b"g", settle=0.05)  # go to frame 0, so that the clip lasts
    for k in b"0\r":
        term.key(bytes([k]), settle=0.05)
    term.drain(quiet=0.3)
    t0 = time.perf_counter()
    import os

    os.write(term.fd, b"p")
    frames, tail = 0, b""
    while time.perf_counter() - t0 < seconds:
        data = term.read(0.05)
        frames += (tail + data).count(SYNC_END) - tail.count(SYNC_END)
        tail = (tail + data)[-16:]
    fps = frames / (time.perf_counter() - t0)
    t1 = time.perf_counter()
    os.write(term.fd, b"p")  # stop: the answer is the status line saying "ready"
    got = b""
    while time.perf_counter() - t1 < 10:
        got += term.read(0.05)
        if b"ready" in got:
            break
    answer = (time.perf_counter() - t1) * 1000
    term.drain(quiet=0.5)
    return fps, answer


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--mbit", type=float, default=10.0)
    ap.add_argument("--rtt", type=float, default=40.0)
    ap.add_argument("--play-seconds", type=float, default=6.0)
    ap.add_argument(
        "--queue-kib",
        type=int,
        default=128,
        help="the link's buffer (a large one, e.g. 4096, is a bufferbloated link)",
    )
    args = ap.parse_args()
    why = missing()
    if why:
        sys.exit(f"bench/ssh.py: {why}")
    print(
        f"link: {args.mbit:g} Mbit/s, {args.rtt:g} ms round trip, {args.queue_kib} KiB buffer; "
        "160x45 cells, half blocks"
    )
    with SshLink(args.mbit, args.rtt, args.queue_kib) as link, tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / "trail.mp4"
        shutil.copy(ROOT / "sample_data" / "trail.mp4", video)
        for compress in (True, False):
            label = "ssh -C" if compress else "ssh   "
            term = start(link, video, compress)
            try:
                for k in b"  kkkk kkkk ":  # three points: the overlay is drawn on every frame
                    term.key(bytes([k]), settle=0.05)
                term.drain()
                step = keys(term, b".", args.steps)
                move = keys(term, b"l", args.steps)
                fps, answer = playback(term, args.play_seconds)
            finally:
                term.close()
            for name, (med, p90, nbytes), goal in (
                ("frame step", step, 150),
                ("cursor move", move, 80),
            ):
                print(
                    f"{label} {name:11s}: median {med:6.1f} ms, p90 {p90:6.1f} ms "
                    f"(target < {goal} ms); {nbytes / 1024:6.1f} KiB per update"
                )
            print(
                f"{label} playback   : {fps:5.1f} frames/s (target >= 10 with -C); a key "
                f"during playback answered in {answer:.0f} ms (target < 150)"
            )


if __name__ == "__main__":
    main()
