"""Inputs the size people bring: an hour of video, label files of a million rows, 4K HEVC.

    python bench/scale.py [--walk ../shared/data/walks/path-walk-a.mp4] [--minutes 60]
                          [--no-4k] [--keep DIR]

Makes its inputs itself in a temporary folder (removed at the end, unless ``--keep``), with
``ffmpeg`` from the PATH or the static one of ``imageio-ffmpeg`` (``pip install -e
".[bench]"``):

* ``long.mp4``: the walk looped to ``--minutes`` by stream copy (no re-encoding);
* ``long.a.labels.csv``: ten points on every frame of it (~1.08 M rows an hour), written by
  our writer; ``long.b.labels.csv`` the same lines moved a few pixels (a second annotator);
* ``walk4k.mp4``: 320 frames of the walk scaled to 3840x2160, H.265 (libx265 ultrafast).

Prints (issue 26's targets in brackets): reading and writing the million rows [< 1.5 s,
< 1 s]; the labeler on the hour, every frame labeled, to its first frame and to its exit
after ``q``, in a pseudo-terminal [< 2 s, < 1 s]; ``tuilabel track --frames 30`` near the
start, the middle and the end [< 3 s]; ``tuilabel agree`` of the two files [< 10 s]; and at
4K: OpenCV's decode rate, a seek, and the labeler's forward and backward steps. The peak
memory (RSS) of every command is printed with it [< 2 GB]. Times are wall-clock on a shared
machine: read the figures as a range, and run it twice.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from render import SYNC_END, Pty  # noqa: E402

from tuilabel.core.labels import FrameLabel, Labels, PathLabel, read_labels, write_labels  # noqa: E402

WALK = ROOT.parent / "shared" / "data" / "walks" / "path-walk-a.mp4"


def ffmpeg() -> str:
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg
    except ImportError:
        sys.exit("bench/scale.py needs ffmpeg: on the PATH, or pip install -e '.[bench]'")
    return imageio_ffmpeg.get_ffmpeg_exe()


def run(
    cmd: list[str], cwd: Path | None = None
) -> tuple[float, float, subprocess.CompletedProcess]:
    """(seconds, peak RSS in MiB, the result) of one command."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t0
    out, err = proc.stdout.read(), proc.stderr.read()
    proc.returncode = os.waitstatus_to_exitcode(status)
    done = subprocess.CompletedProcess(cmd, proc.returncode, out.decode(), err.decode())
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {done.returncode}: {done.stderr[-500:]}")
    return seconds, usage.ru_maxrss / 1024, done


def make_long(walk: Path, minutes: float, out: Path) -> int:
    import cv2

    cap = cv2.VideoCapture(str(walk))
    n, fps = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)), cap.get(cv2.CAP_PROP_FPS)
    cap.release()
    loops = int(np.ceil(minutes * 60 * fps / n))
    subprocess.run(
        [ffmpeg(), "-v", "error", "-y", "-stream_loop", str(loops - 1), "-i", str(walk),
         "-c", "copy", "-an", str(out)],
        check=True,
    )  # fmt: skip
    cap = cv2.VideoCapture(str(out))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    return frames


def label_every_frame(frames: int, size_wh: tuple[int, int], shift: float = 0.0) -> Labels:
    """Ten points on every frame: a line that sways across the frame, as a path does."""
    w, h = size_wh
    f = np.arange(frames)[:, None]
    ys = np.linspace(h - 1, 0.3 * h, 10)[None, :].repeat(frames, 0)
    xs = w / 2 + 0.2 * w * np.sin(f / 90.0) * (1 - ys / h) + shift + 3 * np.sin(f / 7.0)
    xy = np.round(np.stack([xs, ys], axis=2), 3)
    ids = tuple(range(10))
    return Labels(
        {
            i: FrameLabel((PathLabel(tuple(map(tuple, xy[i])), ids, "tracked"),))
            for i in range(frames)
        }
    )


def timed(fn, repeat: int = 3) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def labeler_open_and_quit(video: Path, labels: Path, size=(160, 45)) -> tuple[float, float]:
    """Seconds from starting the labeler to its first frame drawn, and from ``q`` to its
    exit (saved), in a pseudo-terminal."""
    cmd = [sys.executable, "-m", "tuilabel", "label", str(video), "--labels", str(labels),
           "--annotator", "bench", "--render", "halfblock"]  # fmt: skip
    t0 = time.perf_counter()
    term = Pty(cmd, size, video.parent)
    got, first = b"", None
    deadline = t0 + 120
    while time.perf_counter() < deadline and first is None:
        data = term.read(1.0)
        got += data
        if SYNC_END in got and b"frame " in got:
            first = time.perf_counter() - t0
    term.drain(quiet=0.5)
    t1 = time.perf_counter()
    os.write(term.fd, b"q")
    term.proc.wait(timeout=60)
    quit_s = time.perf_counter() - t1
    os.close(term.fd)
    return first if first is not None else float("nan"), quit_s


def steps_4k(video: Path, size=(160, 45), n: int = 300) -> tuple[float, float]:
    """Median ms of a forward step ('.') over fresh frames, then of a step back (',') over
    the same ``n`` frames (more than the ~20 4K frames the decoder's cache holds)."""
    cmd = [sys.executable, "-m", "tuilabel", "label", str(video), "--annotator", "bench",
           "--render", "halfblock"]  # fmt: skip
    term = Pty(cmd, size, video.parent)
    try:
        term.drain(quiet=1.5, limit=60)
        fwd = [term.key(b".")[0] for _ in range(n)]
        back = [term.key(b",")[0] for _ in range(n)]
        return statistics.median(fwd), statistics.median(back)
    finally:
        term.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--walk", type=Path, default=WALK)
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--no-4k", action="store_true", help="skip the 4K HEVC figures")
    ap.add_argument("--only-4k", action="store_true", help="the 4K HEVC figures alone")
    ap.add_argument("--keep", type=Path, help="make the inputs here and keep them")
    args = ap.parse_args()
    tmp = args.keep or Path(tempfile.mkdtemp(prefix="tuilabel-scale-"))
    tmp.mkdir(parents=True, exist_ok=True)
    tuilabel = [sys.executable, "-m", "tuilabel"]
    try:
        if not args.only_4k:
            hour(args, tmp, tuilabel)
        if not args.no_4k:
            four_k(args, tmp)
    finally:
        if args.keep is None:
            shutil.rmtree(tmp, ignore_errors=True)


def hour(args, tmp: Path, tuilabel: list[str]) -> None:
    """The hour of video and its million-row label files."""
    long = tmp / "long.mp4"
    frames = make_long(args.walk, args.minutes, long)
    import cv2

    cap = cv2.VideoCapture(str(long))
    size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    cap.release()
    print(f"long video: {frames} frames ({args.minutes:g} min), {size[0]}x{size[1]}")
    a_path, b_path = tmp / "long.a.labels.csv", tmp / "long.b.labels.csv"
    labels = label_every_frame(frames, size)
    rows = sum(len(p) for f in labels.frames.values() for p in f.paths)
    w = timed(lambda: write_labels(a_path, labels))
    write_labels(b_path, label_every_frame(frames, size, shift=6.0))
    r = timed(lambda: read_labels(a_path, size))
    mb = a_path.stat().st_size / 1e6
    print(f"label file: {rows} rows, {mb:.1f} MB")
    print(f"  read + check  {r:6.2f} s   [< 1.5 s a million rows: {r * 1e6 / rows:.2f} s]")
    print(f"  write         {w:6.2f} s   [< 1 s a million rows: {w * 1e6 / rows:.2f} s]")

    first, quit_s = labeler_open_and_quit(long, a_path)
    print(f"labeler, every frame labeled: first frame {first:.2f} s [< 2], q {quit_s:.2f} s [< 1]")
    for start in (1000, frames // 2, frames - 40):
        s, rss, done = run(tuilabel + ["track", str(long), "--labels", str(a_path),
                                       "--from", str(start), "--frames", "30"])  # fmt: skip
        print(f"track --from {start} --frames 30: {s:.2f} s [< 3], peak RSS {rss:.0f} MiB")
    s, rss, done = run(tuilabel + ["agree", str(a_path), str(b_path), "--size",
                                   f"{size[0]}x{size[1]}"])  # fmt: skip
    mean = done.stdout.strip().splitlines()[-1]
    print(f"agree of the two files: {s:.2f} s [< 10], peak RSS {rss:.0f} MiB ({mean})")


def four_k(args, tmp: Path) -> None:
    """320 frames of the walk at 3840x2160, H.265: decode, seek, the labeler's steps."""
    import cv2

    k4 = tmp / "walk4k.mp4"
    subprocess.run(
            [ffmpeg(), "-v", "error", "-y", "-i", str(args.walk), "-vf", "scale=3840:2160",
             "-c:v", "libx265", "-preset", "ultrafast", "-x265-params", "log-level=error",
             "-frames:v", "320", str(k4)],
            check=True,
        )  # fmt: skip
    cap = cv2.VideoCapture(str(k4))
    t0 = time.perf_counter()
    for _ in range(60):
        cap.read()
    fps = 60 / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    cap.set(cv2.CAP_PROP_POS_FRAMES, 140)
    cap.read()
    seek = time.perf_counter() - t0
    cap.release()
    print(f"4K HEVC: decode {fps:.1f} frames/s, seek to frame 140 {seek:.2f} s")
    fwd, back = steps_4k(k4)
    print(f"4K in the labeler (160x45, half blocks): forward step {fwd:.0f} ms [< 100], "
              f"step back {back:.0f} ms [< 60] (300 frames each way)")  # fmt: skip


if __name__ == "__main__":
    main()
