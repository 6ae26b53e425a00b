"""Inputs the size people bring: an hour of video, label files of a million rows, 4K HEVC.

    python bench/scale.py [--walk ../shared/data/walks/path-walk-a.mp4] [--minutes 60]
                          [--no-4k] [--keep DIR]

Makes its inputs itself in a temporary folder (removed at the end, unless ``--keep``), with
``ffmpeg`` from the PATH or the static one of ``imageio-ffmpeg`` (``pip install -e
".[bench]"``):

* ``long.mp4``: the walk looped to ``--minutes`` by stream copy (no re-encoding);
* ``long.a.labels.csv``: ten points on every frame of it (~1.08 M rows an hour), written by
  our writer; ``long.b.labels.csv`` the same lines moved a few pixels (a second annotator);
* ``walk4k.mp4``: 320 frames of the walk scaled to 3840x2160, H.265 (libx265 ultrafast);
* ``project/``: ``--tree`` links to the walk (100) in dated folders of ten, the first of
  each folder labeled on every frame.

Prints (issue 26's targets in brackets): reading and writing the million rows [< 1.5 s,
< 1 s]; the labeler on the hour, every frame labeled, to its first frame and to its exit
after ``q``, in a pseudo-terminal [< 2 s, < 1 s]; ``tuilabel track --frames 30`` near the
start, the middle and the end [< 3 s]; ``tuilabel agree`` of the two files [< 10 s]; and at
4K: OpenCV's decode rate, a seek, the robust tracker's cost per frame against 1280x720 on
the same walk [<= 2x], and the labeler's forward and backward steps. The peak
memory (RSS) of every command is printed with it [< 2 GB]. First (``--only-tree`` alone),
the labeler's video list of the project: at start, and on each return from a video. Times
are wall-clock on a shared machine: read the figures as a range, and run it twice.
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

from tuilabel.core.frames import FrameSource, VideoInfo  # noqa: E402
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


def labeler_open_and_quit(
    video: Path, labels: Path, size=(160, 45), edit: bytes = b""
) -> tuple[float, float]:
    """Seconds from starting the labeler to its first frame drawn, and from ``q`` to its
    exit (saved), in a pseudo-terminal; ``edit``: keys pressed before ``q``."""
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
    for k in edit:
        term.key(bytes([k]))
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
    ap.add_argument(
        "--tree",
        type=int,
        default=100,
        metavar="N",
        help="a project of N videos in folders of ten (links to the walk); 0: skip it",
    )
    ap.add_argument("--only-tree", action="store_true", help="the project's figures alone")
    args = ap.parse_args()
    tmp = args.keep or Path(tempfile.mkdtemp(prefix="tuilabel-scale-"))
    tmp.mkdir(parents=True, exist_ok=True)
    tuilabel = [sys.executable, "-m", "tuilabel"]
    try:
        if args.tree and not args.only_4k:
            tree(args, tmp)
        if args.only_tree:
            return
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
    half = tmp / "long.half.labels.csv"  # labeled in a first sitting: opens where it stopped
    write_labels(half, Labels({f: labels.frames[f] for f in range(frames // 2)}))
    first, _ = labeler_open_and_quit(long, half)
    print(f"labeler, the first half labeled: first frame (frame {frames // 2 - 1}, a seek) "
          f"{first:.2f} s [< 2]")  # fmt: skip
    first, quit_s = labeler_open_and_quit(long, a_path, edit=b"g54000\rx")
    print(f"labeler, a point deleted at frame 54000: q {quit_s:.2f} s [< 1] (the file saved)")
    for start in (1000, frames // 2, frames - 40):
        s, rss, done = run(tuilabel + ["track", str(long), "--labels", str(a_path),
                                       "--from", str(start), "--frames", "30"])  # fmt: skip
        print(f"track --from {start} --frames 30: {s:.2f} s [< 3], peak RSS {rss:.0f} MiB")
    s, rss, done = run(tuilabel + ["agree", str(a_path), str(b_path), "--size",
                                   f"{size[0]}x{size[1]}"])  # fmt: skip
    mean = done.stdout.strip().splitlines()[-1]
    print(f"agree of the two files: {s:.2f} s [< 10], peak RSS {rss:.0f} MiB ({mean})")


def tree(args, tmp: Path) -> None:
    """A project of ``--tree`` videos in dated folders of ten, a tenth of them labeled by
    three annotators: the labeler's video list of one of them (the others' files in its
    "others" column) at start, and on each return from a video."""
    import cv2

    from tuilabel.tui.app import make_app

    root = tmp / "project"
    cap = cv2.VideoCapture(str(args.walk))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    cap.release()
    labels = label_every_frame(frames, size)
    n = args.tree
    for i in range(n):
        day = root / f"2026-06-{i // 10 + 1:02d}"
        day.mkdir(parents=True, exist_ok=True)
        video = day / f"GX01{i % 10:04d}.MP4"
        try:
            os.link(args.walk, video)
        except OSError:
            shutil.copy(args.walk, video)
        if i % 10 == 0:  # one's own file, and two others' (the list's "others")
            for who in ("scale", "alice", "bob"):
                write_labels(day / f"{video.stem}.{who}.labels.csv", labels)
    os.environ["XDG_CACHE_HOME"] = str(tmp / "cache")  # (the figures kept between starts)
    t0 = time.perf_counter()
    app = make_app(root, "scale")
    app.video_entries(wait=False)  # what the list shows at once, the frames to count
    t1 = time.perf_counter()
    first = app.video_entries()  # ... and once its background count is done
    t2 = time.perf_counter()
    again = timed(app.video_entries)
    t3 = time.perf_counter()
    shown = make_app(root, "scale").video_entries(wait=False)  # the next start
    t4 = time.perf_counter()
    assert not any(e.pending for e in shown)
    labeled = sum(1 for e in first if e.labeled and len(e.others) == 2)
    print(
        f"project of {len(first)} videos in {n // 10 + (n % 10 > 0)} folders ({labeled} labeled "
        f"every frame by three annotators, one the list's own): the list shown {t1 - t0:.2f} "
        f"s, its frames counted {t2 - t0:.2f} s "
        f"[< 0.5 a hundred videos, then in the background]; on each return {again:.3f} s [< 0.1]; "
        f"the next start shows every figure in {t4 - t3:.2f} s"
    )


def transcode(walk: Path, out: Path, size: str, codec: str, gop: int | None) -> Path:
    """The walk scaled to ``size`` (W:H) in ``codec`` (libx264 veryfast or libx265
    ultrafast), a keyframe every ``gop`` frames (None: the encoder's default, 250)."""
    opts = ["-preset", "veryfast"] if codec == "libx264" else [
        "-preset", "ultrafast", "-x265-params", "log-level=error"]  # fmt: skip
    if gop:
        opts += ["-g", str(gop), "-keyint_min", str(gop), "-sc_threshold", "0"]
        if codec == "libx265":
            opts[opts.index("log-level=error")] = f"log-level=error:keyint={gop}:min-keyint={gop}"
    subprocess.run(
        [ffmpeg(), "-v", "error", "-y", "-i", str(walk), "-vf", f"scale={size}", "-c:v", codec,
         *opts, "-an", "-frames:v", "320", str(out)],
        check=True,
    )  # fmt: skip
    return out


def seeks(video: Path, label: str) -> None:
    """A fresh frame source reads one frame far from the last: the deepest frame of each
    group of pictures (just before a keyframe) and eight frames at random. The labeler's
    source (PyAV, keyframe-exact) against OpenCV's seek, in the same run."""
    from tuilabel.core.avframes import AvVideoFrames
    from tuilabel.core.frames import VideoFrames

    with AvVideoFrames(video, cache_bytes=0) as src:
        keys, n = src.keyframes(), len(src)
    deep = [k - 1 for k in keys[1:]] + [n - 1]
    rng = np.random.default_rng(0)
    targets = sorted(set(deep[:4] + [int(t) for t in rng.integers(1, n, 8)]))
    times: dict[str, list[float]] = {"pyav": [], "opencv": []}
    for t in targets:
        for name, cls in (("pyav", AvVideoFrames), ("opencv", VideoFrames)):
            with cls(video, cache_bytes=0) as src:
                if name == "pyav":
                    src.keyframes()  # the index, built when the labeler opens
                t0 = time.perf_counter()
                src.read(t)
                times[name].append(time.perf_counter() - t0)
    gop = np.diff(keys + [n]).max()
    a, c = np.array(times["pyav"]), np.array(times["opencv"])
    print(f"{label}: seek (groups of up to {gop} frames; {len(targets)} frames, the deepest "
          f"of each group among them): median {np.median(a):.2f} s, max {a.max():.2f} s; "
          f"OpenCV's seek median {np.median(c):.2f} s, max {c.max():.2f} s; "
          f"ratio of medians {np.median(a / c):.2f}")  # fmt: skip


def labeler_goto(video: Path, frame: int, size=(160, 45)) -> float:
    """Seconds from the Enter of ``g FRAME`` to that frame drawn, in the labeler."""
    cmd = [sys.executable, "-m", "tuilabel", "label", str(video), "--annotator", "bench",
           "--render", "halfblock"]  # fmt: skip
    term = Pty(cmd, size, video.parent)
    try:
        term.drain(quiet=2.0, limit=60)
        for ch in f"g{frame}".encode():
            term.key(bytes([ch]))
        term.drain(quiet=0.3)
        t0 = time.perf_counter()
        os.write(term.fd, b"\r")
        got, want = b"", f"frame {frame}/".encode()
        while time.perf_counter() - t0 < 60:
            got += term.read(1.0)
            if want in got and SYNC_END in got[got.index(want) :]:
                return time.perf_counter() - t0
        return float("nan")
    finally:
        term.close()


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
    tracking_4k(args.walk, k4, tmp)
    fwd, back = steps_4k(k4)
    print(f"4K in the labeler (160x45, half blocks): forward step {fwd:.0f} ms [< 100], "
              f"step back {back:.0f} ms [< 60] (300 frames each way)")  # fmt: skip
    # Seeks [< 1 s at 1080p, < 2 s at 4K]: camera-like groups of pictures (1 s at 30 fps)
    # and the encoders' default (250 frames, longer than any file here but the last group).
    seeks(k4, "4K HEVC, encoder's default GOP")
    deep = deepest_frame(k4)
    print(
        f"4K HEVC in the labeler: g {deep} Enter, to the frame drawn: "
        f"{labeler_goto(k4, deep):.2f} s (the deepest frame of the first group)"
    )
    for size, codec, name in (("1920:1080", "libx264", "1080p H.264"),
                              ("3840:2160", "libx265", "4K HEVC")):  # fmt: skip
        for gop in (30, None):
            if codec == "libx265" and gop is None:
                continue  # the file above
            clip = transcode(args.walk, tmp / f"seek-{codec}-{gop}.mp4", size, codec, gop)
            seeks(clip, f"{name}, GOP {gop or 'default'}")
            clip.unlink()


class _Grays(FrameSource):
    """Gray frames held in memory (a decoder's work done beforehand)."""

    def __init__(self, grays: list[np.ndarray], fps: float) -> None:
        super().__init__(cache_bytes=0)
        h, w = grays[0].shape
        self.path, self._grays = Path("<memory>"), grays
        self.info = VideoInfo(len(grays), fps, (w, h))

    def _decode(self, idx: int) -> np.ndarray:
        return self._grays[idx]


def tracking_4k(walk: Path, k4: Path, tmp: Path, rounds: int = 3, frames: int = 125) -> None:
    """The robust tracker's cost per frame at 4K and at 1280x720 on the same walk, from
    the walk's truth lines (bench/truth, scaled) every 30 frames, 30 frames a run as ``t``
    does, in the same run, taking turns: on frames decoded beforehand (the tracker's own
    cost), then as ``tuilabel track`` reads them (the decoder on its own thread). And how far
    each size's tracked lines lie from the truth, in the walk's own pixels."""
    import dataclasses

    from effort import real_truth

    from tuilabel.core.frames import open_frames
    from tuilabel.core.geometry import project_to_polyline
    from tuilabel.core.lk import TrackConfig
    from tuilabel.core.track import propagate

    hd = transcode(walk, tmp / "walk720.mp4", "1280:720", "libx264", 30)
    truth, dense = real_truth(walk.stem)
    cfg = TrackConfig.robust()
    sizes = {"720p": hd, "4K": k4}
    memory: dict[str, tuple[FrameSource, int]] = {}
    for name, video in sizes.items():
        with open_frames(video, cache_bytes=0, gray_only=True) as src:
            n = min(src.info.frame_count, frames)  # 4K gray: 8.3 MB a frame
            grays = [src.gray(i).copy() for i in range(n)]
            memory[name] = (_Grays(grays, src.info.fps), src.info.size_wh[0])
    starts = [k for k in range(min(truth.frames), n - 31, 30) if k in truth.frames]

    def one(source, scale: float, ks: list[int], config) -> tuple[float, list[float]]:
        spent, tracked, errors = 0.0, 0, []
        for k in ks:
            p = truth[k].paths[0]
            line = FrameLabel((PathLabel(tuple(map(tuple, p.xy * scale)), p.ids, "manual"),))
            t0 = time.perf_counter()
            run = propagate(source, k, line, 30, config)
            spent += time.perf_counter() - t0
            tracked += max(1, len(run.frames))
            for g, lab in run.frames.items():
                if g in dense and len(lab.paths[0]):
                    errors.append(
                        project_to_polyline(lab.paths[0].xy / scale, dense[g]).distance.mean()
                    )
        return spent / tracked, errors

    full = dataclasses.replace(cfg, work_size=0)
    per: dict[str, list[float]] = {}
    errs: dict[str, list[float]] = {}
    for _ in range(rounds):
        for name, (source, w) in memory.items():
            ms, e = one(source, w / 848, starts, cfg)
            per.setdefault(name, []).append(ms)
            errs[name] = e
            if name == "4K":
                ms, e = one(source, w / 848, starts, full)
                per.setdefault("4K full", []).append(ms)
                errs["4K full"] = e
        for name, video in sizes.items():
            with open_frames(video, gray_only=True) as src:
                ms, _ = one(src, memory[name][1] / 848, starts, cfg)
            per.setdefault(f"{name} decoding", []).append(ms)
    med = {k: statistics.median(v) * 1000 for k, v in per.items()}
    level = cfg.work_level((3840, 2160))
    print(
        f"tracking (robust, {rounds} rounds taking turns, median): frames in memory 720p "
        f"{med['720p']:.2f} ms/frame, 4K {med['4K']:.2f} ms/frame (on level {level}, "
        f"960x540) = {med['4K'] / med['720p']:.2f}x [<= 2x]; 4K at full resolution "
        f"{med['4K full']:.2f} ms/frame = {med['4K full'] / med['720p']:.2f}x; decoding "
        f"as they go: 720p {med['720p decoding']:.1f}, 4K {med['4K decoding']:.1f} ms/frame"
    )
    far = ", ".join(
        f"{k} {np.mean(v):.2f} (p95 {np.percentile(v, 95):.2f})" for k, v in errs.items()
    )
    print(f"  mean distance of the tracked points from the truth (walk px, 848 wide): {far}")
    hd.unlink()


def deepest_frame(video: Path) -> int:
    """The deepest frame of the video's first group of pictures (one before the second
    keyframe, or the last frame)."""
    from tuilabel.core.avframes import AvVideoFrames

    with AvVideoFrames(video, cache_bytes=0) as src:
        keys = src.keyframes()
        return keys[1] - 1 if len(keys) > 1 else len(src) - 1


if __name__ == "__main__":
    main()
