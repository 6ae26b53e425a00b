"""Tracking speed against decoding speed, measured in the same run.

    python bench/track.py [--frames 1500] [--rounds 3] [--chunk 30] [--keep] [--real DIR]

Makes a 1280x720 video of --frames frames (MPEG-4 Part 2 through OpenCV's writer; H.264 too
when OpenCV has an encoder for it) showing a textured scene under a slow, smooth camera
motion (pan, bob and zoom), then measures, alternately, for --rounds rounds:

* decode-only: read every frame and convert it to grayscale (what tracking must do anyway),
  the yardstick; and, for reference, decode-only of the luma plane alone (what ``tuilabel
  track`` reads, ``VideoFrames(gray_only=True)``: no conversion to BGR);
* propagation: ``tuilabel.core.track.propagate`` of 10 points with the forward-backward check
  on, over the same frames, --chunk frames at a time as the labeler's ``t`` key does
  (restarting from fresh points if tracking stops), twice: from BGR frames as the labeler
  reads them (its screen shows them), and from luma frames as ``tuilabel track`` reads them;
  the four take turns every --chunk frames, so all see the same machine load;
* the same propagation with OpenCV's full-frame ``calcOpticalFlowPyrLK`` (forward + backward),
  for reference.

Prints frames/s for each and the ratio propagation / decode-only for either reading.
Target: >= 0.8.

Then the same on a clip with harder motion (``hard``: a periodic warp, the camera rolling,
shearing and jolting up and down every 0.6 s), and, with the real walks found (``--real``,
default ``../shared/data/walks``), the labeler's tracker (``TrackConfig.robust()``) on each
walk from its truth lines (``bench/truth/``) against decode-only. Targets: the point tracker
>= 0.8x on both clips, the labeler's tracker >= 0.35x on the real walks.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tuilabel.core.frames import VideoFrames  # noqa: E402
from tuilabel.core.labels import FrameLabel  # noqa: E402
from tuilabel.core.track import TrackConfig, propagate  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
SIZE_WH = (1280, 720)


def texture(seed: int = 0, size_wh=(1600, 1000)) -> np.ndarray:
    """A multi-scale noise texture (leaf-litter-like), BGR uint8."""
    rng = np.random.default_rng(seed)
    w, h = size_wh
    acc = np.zeros((h, w), np.float32)
    for cell, amp in ((64, 0.35), (16, 0.3), (4, 0.25), (1, 0.1)):
        small = rng.random((h // cell + 2, w // cell + 2)).astype(np.float32)
        acc += (
            amp
            * cv2.resize(small, (w + 2 * cell, h + 2 * cell), interpolation=cv2.INTER_CUBIC)[
                cell : cell + h, cell : cell + w
            ]
        )
    g = np.clip(acc * 255, 0, 255).astype(np.uint8)
    tint = np.stack([g * 0.55, g * 0.8, g], axis=-1)
    return np.clip(tint, 0, 255).astype(np.uint8)


def make_video(path: Path, n_frames: int, fourcc: str, hard: bool = False) -> bool:
    tex = texture()
    th, tw = tex.shape[:2]
    w, h = SIZE_WH
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30.0, SIZE_WH)
    if not writer.isOpened():
        return False
    for i in range(n_frames):
        t = i / 30.0
        zoom = 1.0 + 0.04 * np.sin(2 * np.pi * t / 20)
        cx = tw / 2 + 60 * np.sin(2 * np.pi * t / 11)
        cy = th / 2 + 25 * np.sin(2 * np.pi * t / 0.9) + 30 * np.sin(2 * np.pi * t / 7)
        if hard:  # roll and shear swinging, and a jolt of 60 px up and down, every 0.6 s
            a = 0.05 * np.sin(2 * np.pi * t / 0.6)
            sh = 0.04 * np.sin(2 * np.pi * t / 0.6 + 1.0)
            cy += 60 * np.sin(2 * np.pi * t / 0.6)
            r = np.float32([[np.cos(a), -np.sin(a) + sh], [np.sin(a), np.cos(a)]]) * zoom
        else:
            r = np.float32([[zoom, 0], [0, zoom]])
        c = np.float32([w / 2, h / 2]) - r @ np.float32([cx, cy])
        m = np.hstack([r, c[:, None]]).astype(np.float32)
        writer.write(cv2.warpAffine(tex, m, SIZE_WH, flags=cv2.INTER_LINEAR))
    writer.release()
    return True


def start_points() -> FrameLabel:
    w, h = SIZE_WH
    ys = np.linspace(h - 40, 200, 10)
    xs = w / 2 + 80 * np.sin(np.linspace(0, 2, 10))
    return FrameLabel.single(np.column_stack([xs, ys]))


#: What :func:`interleaved` times, each over the same frames, in turn every chunk:
#: decode-only the plain way (BGR, then gray: the yardstick), decode-only of the luma plane
#: (``VideoFrames(gray_only=True)``), tracking on a BGR source (as the labeler's ``t`` does:
#: its screen wants the colour frames) and on a luma source (as ``tuilabel track`` does).
SIDES = ("decode", "luma", "labeler", "track")


def interleaved(
    path: Path, chunk: int, config: TrackConfig | None = None, lines=None
) -> tuple[dict[str, float], dict[str, int], str | None]:
    """The :data:`SIDES` over the same video, taking turns every ``chunk`` frames.

    Taking turns at a fine grain keeps a shared machine's drifting load from favouring any
    side; the order of the turns rotates from chunk to chunk. ``lines`` (frame ->
    FrameLabel): where to place the points at the start and after a stop (default
    :func:`start_points`). Returns (frames/s per side, stops per tracking side, the luma
    range the ``track`` side reads or None where it reads BGR).
    """
    config = config or TrackConfig()

    def place(f: int) -> FrameLabel:
        if lines is None:
            return start_points()
        return lines[min(lines, key=lambda g: abs(g - f))]

    sources = {
        "decode": VideoFrames(path, cache_bytes=0),
        "luma": VideoFrames(path, cache_bytes=0, gray_only=True),
        # 64 MiB keeps each chunk's start frame, as the labeler's cache does
        "labeler": VideoFrames(path, cache_bytes=64 * 1024 * 1024),
        "track": VideoFrames(path, cache_bytes=64 * 1024 * 1024, gray_only=True),
    }
    n = len(sources["decode"])
    luma_range = sources["track"].luma_range
    spent = dict.fromkeys(SIDES, 0.0)
    # label, velocity (carried from chunk to chunk, as for repeated 't'), stops
    state = {side: [place(0), None, 0] for side in ("labeler", "track")}
    for side in state:
        sources[side].gray(0)
    for k, start in enumerate(range(0, n - 1, chunk)):
        stop = min(start + chunk, n - 1)
        for side in SIDES[k % len(SIDES) :] + SIDES[: k % len(SIDES)]:
            src = sources[side]
            t = time.perf_counter()
            if side in ("decode", "luma"):
                for i in range(start + (start > 0), stop + 1):
                    src.gray(i)
            else:
                label, velocity, stops = state[side]
                f = start
                while f < stop:
                    run = propagate(src, f, label, stop - f, config, velocity=velocity)
                    if run.frames:
                        f = run.last_frame
                        label = run.frames[f]
                        velocity = run.velocity
                    if run.stop is not None:
                        stops += 1
                        f = run.stop.frame  # a person would re-place the points here
                        label = place(f)
                        velocity = None
                        if f <= stop:
                            src.gray(f)
                state[side] = [label, velocity, stops]
            spent[side] += time.perf_counter() - t
    for src in sources.values():
        src.close()
    fps = {s: n / spent[s] for s in SIDES}
    return fps, {s: v[2] for s, v in state.items()}, luma_range


def summary(
    name: str, what: str, rounds: list[dict[str, float]], target: float, luma: str | None
) -> str:
    """One line: tracking / decode-only for both tracking sides, median and every round."""

    def ratios(side: str, over: str) -> list[float]:
        return [r[side] / r[over] for r in rounds]

    def listed(xs: list[float]) -> str:
        return f"{statistics.median(xs):.2f} (rounds: {', '.join(f'{x:.2f}' for x in xs)})"

    how = (
        f"which reads {luma}-range luma only ({statistics.median(ratios('track', 'luma')):.2f}"
        " of a luma-only decode)"
        if luma
        else "which reads BGR here as the labeler does"
    )
    return (
        f"{name}: {what} / decode-only = {listed(ratios('labeler', 'decode'))} as the "
        f"labeler's t, {listed(ratios('track', 'decode'))} as tuilabel track, {how}; "
        f"target >= {target:.2f}"
    )


def opencv_full_frame(path: Path, cfg: TrackConfig) -> tuple[int, float]:
    cap = cv2.VideoCapture(str(path))
    pts = start_points().paths[0].xy.astype(np.float32).reshape(-1, 1, 2)
    kw = dict(
        winSize=(cfg.win_size, cfg.win_size),
        maxLevel=cfg.max_level,
        criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, cfg.max_iter, cfg.epsilon),
    )
    t = time.perf_counter()
    ok, frame = cap.read()
    prev = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    n = 1
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        nxt, st, _ = cv2.calcOpticalFlowPyrLK(prev, gray, pts, None, **kw)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(gray, prev, nxt, None, **kw)
        fb = np.linalg.norm((back - pts).reshape(-1, 2), axis=1)
        if st.all() and st2.all() and (fb < cfg.fb_threshold).all():
            pts = nxt
        else:
            pts = start_points().paths[0].xy.astype(np.float32).reshape(-1, 1, 2)
        prev = gray
        n += 1
    dt = time.perf_counter() - t
    cap.release()
    return n, dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=1500)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--chunk", type=int, default=30, help="frames per alternation (as 't')")
    ap.add_argument("--keep", action="store_true", help="reuse a video made by an earlier run")
    ap.add_argument(
        "--real", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/walks"
    )
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    cfg = TrackConfig()
    clips = (("mp4v", "MPEG-4 Part 2", False), ("avc1", "H.264", False))
    for fourcc, label, hard in clips + (("mp4v", "hard motion, MPEG-4 Part 2", True),):
        path = OUT / f"track-{fourcc}-{args.frames}{'-hard' if hard else ''}.mp4"
        if not (args.keep and path.exists()):
            t = time.perf_counter()
            if not make_video(path, args.frames, fourcc, hard):
                print(f"{label}: no encoder in this OpenCV build, skipped")
                continue
            print(
                f"made {path.name} ({label}, {args.frames} frames, "
                f"{path.stat().st_size / 1e6:.1f} MB) in {time.perf_counter() - t:.1f} s"
            )
        rounds, cv_ratios = [], []
        for r in range(args.rounds):
            fps, stops, luma = interleaved(path, args.chunk)
            n_cv, t_cv = opencv_full_frame(path, cfg)
            cv_fps = n_cv / t_cv
            rounds.append(fps)
            cv_ratios.append(cv_fps / fps["decode"])
            print(
                f"{label} round {r + 1}: decode-only {fps['decode']:7.1f} frames/s "
                f"(luma only {fps['luma']:7.1f}) | propagation (10 points, FB check) as the "
                f"labeler's t {fps['labeler']:7.1f} frames/s, {stops['labeler']} stops; as "
                f"tuilabel track {fps['track']:7.1f} frames/s, {stops['track']} stops | "
                f"OpenCV full-frame LK+FB {cv_fps:7.1f} frames/s"
            )
        print(
            summary(label, "propagation", rounds, 0.8, luma)
            + f"; full-frame OpenCV / decode-only = {statistics.median(cv_ratios):.2f}"
        )
    real(args.real, args.rounds, args.chunk)


def real(walks: Path, rounds: int, chunk: int) -> None:
    """The labeler's tracker on the real walks, from their truth lines, vs decode-only."""
    from tuilabel.core.labels import read_labels

    truth_dir = Path(__file__).resolve().parent / "truth"
    for name in ("path-walk-a", "path-walk-b"):
        video = walks / f"{name}.mp4"
        if not video.exists():
            print(f"{name}: {video} not found, skipped")
            continue
        lines = read_labels(truth_dir / f"{name}.truth.csv").frames
        results = []
        for r in range(rounds):
            fps, stops, luma = interleaved(video, chunk, TrackConfig.robust(), lines)
            results.append(fps)
            print(
                f"{name} round {r + 1}: decode-only {fps['decode']:7.1f} frames/s (luma only "
                f"{fps['luma']:7.1f}) | labeler's tracker (robust) as the labeler's t "
                f"{fps['labeler']:7.1f} frames/s ({1000 / fps['labeler']:.1f} ms/frame), "
                f"{stops['labeler']} stops; as tuilabel track {fps['track']:7.1f} frames/s "
                f"({1000 / fps['track']:.1f} ms/frame), {stops['track']} stops"
            )
        print(summary(name, "robust", results, 0.35, luma))


if __name__ == "__main__":
    main()
