"""Tracking accuracy: median end-point error of tracked points against ground-truth flow.

    python bench/accuracy.py [--data ../shared/data]

For each optical-flow pair in ``flow-gt/`` (Middlebury RubberWhale and Dimetrodon, MPI-Sintel
alley_1, two TartanAir pairs), tracks up to 300 well-textured points (Shi–Tomasi corners) from
the first image to the second and prints the median and 90th-percentile end-point error
(EPE, px) against the ground truth, for tuilabel's tracker (forward–backward check on, points
it rejects left out, with their share) and for OpenCV's full-frame calcOpticalFlowPyrLK with
the same window and levels. Then a known-motion sequence made from a trail photograph:
sub-pixel drift and a slow zoom over 30 frames, tracked frame to frame.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from flow import opencv_lk, read_flo, sample  # noqa: E402

from tuilabel.core.lk import Pyramid, TrackConfig, lk_track_fb  # noqa: E402

PAIRS = [
    ("RubberWhale", "frame10.png", "frame11.png", "flow10.flo"),
    ("Dimetrodon", "frame10.png", "frame11.png", "flow10.flo"),
    ("sintel-alley-1", "frame_0001.png", "frame_0002.png", "frame_0001.flo"),
    ("tartanair", "000380_left.png", "000381_left.png", "000380_000381_flow.npy"),
    ("tartanair", "000010_left.png", "000009_left.png", "000010_000009_flow.npy"),
]


def flow_pairs(data: Path, cfg: TrackConfig) -> None:
    print(
        f"{'pair':46s} {'points':>6s} {'ours med':>9s} {'p90':>6s} {'kept':>5s} "
        f"{'OpenCV med':>10s} {'p90':>6s}"
    )
    for name, fa, fb, flo in PAIRS:
        d = data / "flow-gt" / name
        if not d.exists():
            print(f"{name}: {d} not found, skipped")
            continue
        a = cv2.imread(str(d / fa), cv2.IMREAD_GRAYSCALE)
        b = cv2.imread(str(d / fb), cv2.IMREAD_GRAYSCALE)
        gt = read_flo(d / flo) if flo.endswith(".flo") else np.load(d / flo)
        pts = np.rint(cv2.goodFeaturesToTrack(a, 300, 0.01, 8).reshape(-1, 2)).astype(float)
        g = sample(gt, pts)
        valid = ~np.isnan(g).any(axis=1)
        res = lk_track_fb(Pyramid(a, cfg.max_level), Pyramid(b, cfg.max_level), pts, cfg)
        keep = valid & res.ok & (res.fb_error <= cfg.fb_threshold)
        epe = np.linalg.norm(res.next_xy - pts - g, axis=1)
        ref, st = opencv_lk(a, b, pts, cfg)
        epe_cv = np.linalg.norm(ref - pts - g, axis=1)[valid & st]
        label = f"{name}/{fa}->{fb}"
        print(
            f"{label:46s} {len(pts):6d} {np.median(epe[keep]):9.3f} "
            f"{np.percentile(epe[keep], 90):6.3f} {keep.mean():5.0%} "
            f"{np.median(epe_cv):10.3f} {np.percentile(epe_cv, 90):6.3f}"
        )


def known_motion(data: Path, cfg: TrackConfig) -> None:
    photo_path = data / "trail-stills" / "forest_clean.png"
    if not photo_path.exists():
        print(f"{photo_path} not found, known-motion sequence skipped")
        return
    from conftest import known_motion_frames, known_positions

    photo = cv2.resize(cv2.imread(str(photo_path)), (960, 720), interpolation=cv2.INTER_AREA)
    n = 30
    frames = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in known_motion_frames(photo, n)]
    pts0 = np.rint(cv2.goodFeaturesToTrack(frames[0], 200, 0.01, 10).reshape(-1, 2)).astype(float)
    inner = (pts0[:, 0] > 60) & (pts0[:, 0] < 580) & (pts0[:, 1] > 60) & (pts0[:, 1] < 420)
    pts0 = pts0[inner]
    pts, vel, alive = pts0.copy(), None, np.ones(len(pts0), bool)
    pyr = Pyramid(frames[0], cfg.max_level)
    for k in range(1, n):
        nxt = Pyramid(frames[k], cfg.max_level)
        res = lk_track_fb(pyr, nxt, pts, cfg, vel)
        alive &= res.ok & (res.fb_error <= cfg.fb_threshold)
        vel, pts, pyr = res.next_xy - pts, res.next_xy, nxt
    err = np.linalg.norm(pts - known_positions(pts0, n - 1, photo.shape[1::-1]), axis=1)[alive]
    print(
        f"known motion (drift 0.37,0.61 px/frame + 0.2%/frame zoom, {n} frames, "
        f"{alive.sum()}/{len(alive)} points kept): median error {np.median(err):.3f} px, "
        f"p90 {np.percentile(err, 90):.3f} px after {n - 1} frame-to-frame steps"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    args = ap.parse_args()
    cfg = TrackConfig()
    flow_pairs(args.data, cfg)
    known_motion(args.data, cfg)


if __name__ == "__main__":
    main()
