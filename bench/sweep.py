"""The width sweep at the thesis's scale: 21 widths x 260,169 frames of simulated labels.

    python bench/sweep.py [--frames 260169] [--sample 400]

Simulates two annotators' lines for every frame (up to 10 points from the bottom row up
towards the horizon, the second annotator's a noisy copy; a few in ten fold back in y, some
run off the frame's sides), then times:

* tuilabel's exact vectorised integration (``tuilabel.core.agreement.frame_areas``) over
  all frames and the 21 widths 100:600:25;
* a plain per-frame, per-width shapely loop (build both polygons, intersect) on --sample
  frames, in the same run, extrapolated per frame-width;

and checks that both give the same areas (largest difference printed; must be < 1e-6).
Targets: the full sweep under 60 s, and at least 20x faster than the shapely loop.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tuilabel.core.agreement import frame_areas, shapely_areas  # noqa: E402
from tuilabel.core.geometry import PathShape  # noqa: E402

SIZE = (1280, 720)
HORIZON = 150.0


def simulate(n: int, seed: int = 0) -> list:
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(n):
        k = int(rng.integers(4, 11))
        ys = np.sort(rng.uniform(160, 715, k))[::-1]
        ys[0] = 719
        x0 = rng.normal(640, 150)
        xs = x0 + np.cumsum(rng.normal(0, 45, k))
        a = np.column_stack([xs, ys])
        b = a + rng.normal(0, 12, a.shape)
        b[:, 1] = np.clip(b[:, 1], 0, 719)
        if i % 25 == 0:  # a line that curves back down: exact polygons needed
            b[-1, 1] = b[-2, 1] + 30
        else:
            b = b[np.argsort(-b[:, 1])]
        frames.append(([a], [b]))
    return frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=260_169)
    ap.add_argument("--sample", type=int, default=400)
    args = ap.parse_args()
    widths = np.arange(100, 601, 25, dtype=float)
    t = time.perf_counter()
    frames = simulate(args.frames)
    print(f"simulated {args.frames} frames in {time.perf_counter() - t:.1f} s")

    t = time.perf_counter()
    res = frame_areas(frames, widths, SIZE, HORIZON)
    t_fast = time.perf_counter() - t
    ious = res.iou().mean(axis=0)

    sample = frames[: args.sample]
    t = time.perf_counter()
    ref = np.zeros((len(sample), len(widths), 3))
    for i, (a, b) in enumerate(sample):
        for j, w in enumerate(widths):
            ref[i, j] = shapely_areas(a, b, PathShape(SIZE, HORIZON, float(w)))
    t_ref = time.perf_counter() - t
    ours = np.stack(
        [res.area_a[: len(sample)], res.area_b[: len(sample)], res.inter[: len(sample)]], axis=-1
    )
    worst = float(np.abs(ours - ref).max())
    per_ref = t_ref / (len(sample) * len(widths))
    per_fast = t_fast / (args.frames * len(widths))
    print(
        f"exact vectorised sweep: {args.frames} frames x {len(widths)} widths in "
        f"{t_fast:.1f} s (target < 60 s)"
    )
    print(
        f"shapely loop on {len(sample)} frames: {per_ref * 1e6:.1f} us per frame-width, "
        f"i.e. ~{per_ref * args.frames * len(widths):.0f} s for the full sweep"
    )
    print(
        f"speed-up: {per_ref / per_fast:.0f}x (target >= 20x); "
        f"largest area difference {worst:.2e} px^2 (must be < 1e-6)"
    )
    print("IoU by width: " + ", ".join(f"{w:g}:{i:.4f}" for w, i in zip(widths, ious, strict=True)))


if __name__ == "__main__":
    main()
